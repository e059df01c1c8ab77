//! The role crates (world, organizer, pursuer, evader) are sans-I/O state machines: the DDS
//! plumbing, the async runtime and the command line live in `pursuit` (nodes/) and `ros_node`.
//! These tests hold that line in the dependency graph `cargo metadata` reads offline from the
//! lock file: through their normal dependencies (dev- and build-dependencies do not count) no
//! role crate reaches an I/O crate, and none depends on another role crate except on `world`,
//! the shared core. The graph is resolved for the host (for other platforms cargo would need
//! sources it has not downloaded), plus the workspace crates' own dependencies on every platform.

use serde_json::Value;
use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::Command;
use system_tests::repo_root;

/// The role crates.
const ROLES: &[&str] = &["world", "organizer", "pursuer", "evader"];

/// The role crate every other role crate may depend on.
const CORE: &str = "world";

/// Crates that do I/O (DDS, sockets, the async runtime, the command line) or exist for it.
const IO_CRATES: &[&str] = &["tokio", "rustdds", "ros2-client", "ros_node", "clap", "mio"];

/// A dependency graph by package name: each package's normal dependencies.
type Graph = BTreeMap<String, Vec<String>>;

/// Every way a role crate breaks the rules, each naming the path that leads there.
fn violations(graph: &Graph) -> Vec<String> {
    let mut found = Vec::new();
    for &role in ROLES {
        // Breadth first, so each offender is named with a shortest path to it.
        let mut parent: BTreeMap<&str, &str> = BTreeMap::new();
        let mut queue = VecDeque::from([role]);
        while let Some(pkg) = queue.pop_front() {
            for dep in graph.get(pkg).into_iter().flatten() {
                if dep == role || parent.contains_key(dep.as_str()) {
                    continue;
                }
                parent.insert(dep, pkg);
                queue.push_back(dep);
            }
        }
        for (&pkg, _) in parent.iter() {
            let io = IO_CRATES.contains(&pkg);
            let other_role = ROLES.contains(&pkg) && pkg != CORE;
            if !io && !other_role {
                continue;
            }
            let mut path = vec![pkg];
            while let Some(&up) = parent.get(path[path.len() - 1]) {
                path.push(up);
            }
            path.reverse();
            let what = if io {
                "the I/O crate"
            } else {
                "the role crate"
            };
            found.push(format!(
                "role crate `{role}` depends on {what} `{pkg}`: {}",
                path.join(" -> ")
            ));
        }
    }
    found
}

/// The workspace's dependency graph: for each package, the names of its normal dependencies as
/// resolved for the host, and for a workspace crate also those it declares for other platforms.
fn workspace_graph() -> Graph {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let manifest = repo_root().join("Cargo.toml");
    let out = Command::new(&cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--frozen",
            "--filter-platform",
        ])
        .arg(host_triple(Path::new(&cargo)))
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", cargo.to_string_lossy()));
    assert!(
        out.status.success(),
        "cargo metadata failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON");

    let packages = meta["packages"].as_array().expect("packages");
    let names: BTreeMap<&str, &str> = packages
        .iter()
        .map(|p| {
            (
                p["id"].as_str().expect("id"),
                p["name"].as_str().expect("name"),
            )
        })
        .collect();
    let mut graph = Graph::new();
    for node in meta["resolve"]["nodes"].as_array().expect("resolve.nodes") {
        let pkg = names[node["id"].as_str().expect("node id")];
        let deps = node["deps"].as_array().expect("deps").iter().filter(|d| {
            // `kind` is null for a normal dependency, "dev" or "build" otherwise.
            d["dep_kinds"]
                .as_array()
                .expect("dep_kinds")
                .iter()
                .any(|k| k["kind"].is_null())
        });
        let deps = deps.map(|d| names[d["pkg"].as_str().expect("dep pkg")].to_string());
        graph.entry(pkg.to_string()).or_default().extend(deps);
    }
    let members = meta["workspace_members"]
        .as_array()
        .expect("workspace_members");
    for p in packages.iter().filter(|p| members.contains(&p["id"])) {
        let declared = p["dependencies"].as_array().expect("dependencies").iter();
        let normal = declared.filter(|d| d["kind"].is_null());
        let deps = graph
            .entry(p["name"].as_str().expect("name").to_string())
            .or_default();
        for d in normal {
            let name = d["name"].as_str().expect("dependency name").to_string();
            if !deps.contains(&name) {
                deps.push(name);
            }
        }
    }
    graph
}

/// The platform the tests run on, from the rustc beside `cargo` (or on the path).
fn host_triple(cargo: &Path) -> String {
    let beside = cargo.with_file_name("rustc");
    let rustc = if beside.exists() {
        beside
    } else {
        PathBuf::from("rustc")
    };
    let out = Command::new(&rustc)
        .arg("-vV")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", rustc.display()));
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("host: "))
        .unwrap_or_else(|| panic!("no host line in `{} -vV`:\n{text}", rustc.display()))
        .to_string()
}

#[test]
fn role_crates_reach_no_io_crate_and_no_role_crate_but_world() {
    let graph = workspace_graph();
    for &role in ROLES {
        assert!(
            graph.contains_key(role),
            "role crate `{role}` is not in the workspace"
        );
    }
    // The graph is the one that matters: the nodes do reach DDS, and the role crates the core.
    assert!(
        graph["pursuit"].iter().any(|d| d == "ros_node"),
        "pursuit (nodes/) no longer depends on ros_node: is the graph read right?"
    );
    assert!(graph["pursuer"].iter().any(|d| d == CORE));
    let found = violations(&graph);
    assert!(
        found.is_empty(),
        "role crates must stay sans-I/O and depend on no role crate but `{CORE}` (docs/ARCHITECTURE.md, \
         \"Crates\"); move what needs the dependency to pursuit (nodes/) or experiments:\n  {}",
        found.join("\n  ")
    );
}

#[test]
fn violations_name_the_path_to_the_offender() {
    let graph: Graph = [
        ("pursuer", vec!["world", "organizer", "rand"]),
        ("organizer", vec!["world", "nalgebra"]),
        ("world", vec!["pursuit_msgs", "rand"]),
        ("evader", vec!["world", "helper"]),
        ("helper", vec!["tokio"]),
        ("tokio", vec!["mio"]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(
        violations(&graph),
        [
            "role crate `pursuer` depends on the role crate `organizer`: pursuer -> organizer",
            "role crate `evader` depends on the I/O crate `mio`: evader -> helper -> tokio -> mio",
            "role crate `evader` depends on the I/O crate `tokio`: evader -> helper -> tokio",
        ]
    );
}

/// The `.rs` files under `dir`, recursively.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// No globals either: the pursuers' memos live in a store their host makes
/// (`pursuer::MemoStore`), so no role crate's source declares a thread-local or a mutable
/// static.
#[test]
fn role_crates_declare_no_thread_local_or_mutable_static() {
    let mut found = Vec::new();
    for &role in ROLES {
        let mut files = Vec::new();
        sources(&repo_root().join(role).join("src"), &mut files);
        assert!(!files.is_empty(), "no sources of {role}");
        for f in files {
            let text = std::fs::read_to_string(&f).expect("a source file");
            for (n, line) in text.lines().enumerate() {
                let code = line.trim_start();
                if code.starts_with("//") {
                    continue;
                }
                if code.contains("thread_local!") || code.contains("static mut ") {
                    found.push(format!("{}:{}: {}", f.display(), n + 1, code));
                }
            }
        }
    }
    assert!(found.is_empty(), "globals in role crates: {found:#?}");
}
