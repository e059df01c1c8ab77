//! The ROS 2 conventions a user checks first, seen through rclpy: the world, the organizer and
//! the visualizer run (waiting for peers) in a private namespace while
//! tests/ros/conventions_probe.py looks at each as `ros2 topic info -v`, `ros2 param describe`,
//! `ros2 param set` and a type-description client would:
//!
//! - `~/get_type_description` answers for every message type of the node's endpoints when
//!   asked with the hash rosidl computes from the definition (tests/ros/type_hashes.py for
//!   pursuit_msgs, the wheels' and rosbags' for the standard types), and rosidl's own hash of
//!   the returned description is that hash;
//! - every parameter has a description and is read-only, and a set is refused as read-only;
//! - `world --print-type-hashes` prints the same hashes;
//! - what RustDDS 0.15.1 and ros2-client 0.12.1 do not let the nodes do (docs/UPSTREAM.md) is
//!   checked to be exactly that: the endpoints' type hash reads INVALID (no USER_DATA), never a
//!   wrong one, and ros2-client's /parameter_events writer is transient local.

mod common;

use common::Fleet;
use serde_json::Value;
use std::collections::BTreeMap;
use std::time::Duration;
use system_tests::{repo_root, ros_tests_enabled};

const NS: &str = "/conv";

#[test]
fn rclpy_sees_type_descriptions_parameter_descriptors_and_qos() {
    if !ros_tests_enabled("ros_conventions") {
        return;
    }
    let mut f = Fleet::new("conventions");
    let reference = f.path("type_hashes.json");
    f.python(
        "type_hashes",
        "type_hashes.py",
        &["--output".into(), reference.display().to_string()],
    );
    let s = f.wait("type_hashes", Duration::from_secs(120));
    assert!(s.success(), "type_hashes.py failed\n{}", f.context());
    let mut references = vec![reference.display().to_string()];
    let std_fixture = std::env::var("PURSUIT_STD_CDR_FIXTURE").ok();
    references.extend(std_fixture.clone());
    let hashes = reference_hashes(&references);

    f.node(
        "print_type_hashes",
        "world",
        &["--print-type-hashes".to_string()],
    );
    let s = f.wait("print_type_hashes", Duration::from_secs(30));
    assert!(
        s.success(),
        "world --print-type-hashes failed\n{}",
        f.context()
    );
    let printed: BTreeMap<String, String> = f
        .out("print_type_hashes")
        .lines()
        .map(|l| {
            let (t, h) = l.split_once(' ').expect("TYPE HASH");
            (t.to_string(), h.to_string())
        })
        .collect();
    for (t, h) in &hashes {
        assert_eq!(printed.get(t), Some(h), "--print-type-hashes for {t}");
    }
    assert!(printed.len() >= pursuit_msgs::MESSAGE_FILES.len());

    let scenario = repo_root().join("scenarios/small.toml");
    let args = |name: &str| -> Vec<String> {
        vec![
            "--scenario".into(),
            scenario.display().to_string(),
            "--join-timeout-s".into(),
            "120".into(),
            "--ros-args".into(),
            "-r".into(),
            format!("__ns:={NS}"),
            "-r".into(),
            format!("__node:={name}"),
        ]
    };
    for (name, bin) in [
        ("world", "world"),
        ("organizer", "organizer"),
        ("visualizer", "visualizer"),
    ] {
        f.node(name, bin, &args(name));
    }
    let mut probe_args: Vec<String> = vec!["--timeout".into(), "90".into()];
    for n in ["world", "organizer", "visualizer"] {
        probe_args.extend(["--node".into(), format!("{NS}/{n}")]);
    }
    for r in &references {
        probe_args.extend(["--reference".into(), r.clone()]);
    }
    f.python("probe", "conventions_probe.py", &probe_args);
    let status = f.wait("probe", Duration::from_secs(150));
    let report = f.out_json("probe");
    assert!(
        status.success() && report["ok"] == true,
        "conventions_probe: {report:#}\n{}",
        f.context()
    );
    for (node, r) in report["nodes"].as_object().unwrap() {
        check_node(node, r, &hashes, std_fixture.is_some());
    }
}

/// Type name → RIHS01 hash, from the reference files.
fn reference_hashes(files: &[String]) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for file in files {
        let v = system_tests::read_json(std::path::Path::new(file));
        if let Some(types) = v["types"].as_object() {
            for (t, e) in types {
                out.insert(t.clone(), e["hash"].as_str().unwrap().to_string());
            }
        }
        for s in v["samples"].as_array().into_iter().flatten() {
            if let (Some(t), Some(h)) = (s["ros_type"].as_str(), s["type_hash"].as_str()) {
                out.insert(t.to_string(), h.to_string());
            }
        }
    }
    out
}

fn check_node(node: &str, r: &Value, hashes: &BTreeMap<String, String>, with_std: bool) {
    // Endpoints: the project's types, and a hash that is INVALID (RustDDS announces no
    // USER_DATA) or right, never wrong.
    let endpoints = r["endpoints"].as_array().unwrap();
    let mut types = std::collections::BTreeSet::new();
    for e in endpoints {
        let ty = e["type"].as_str().unwrap();
        let hash = e["type_hash"].as_str().unwrap();
        if let Some(want) = hashes.get(ty) {
            assert!(
                hash == "INVALID" || hash == want,
                "{node}: {} {ty} announces {hash}, not {want}",
                e["topic"]
            );
            types.insert(ty.to_string());
        }
    }
    assert!(
        types.iter().any(|t| t.starts_with("pursuit_msgs/")),
        "{node}: no pursuit_msgs endpoint in {endpoints:#?}"
    );

    // ~/get_type_description for each of them.
    let described = r["type_descriptions"].as_object().unwrap();
    for t in &types {
        if !with_std && !t.starts_with("pursuit_msgs/") {
            continue;
        }
        let d = &described[t];
        assert_eq!(d["successful"], true, "{node}: {t}: {d:#}");
        assert_eq!(d["returned_type"], t.as_str(), "{node}: {t}");
        assert_eq!(
            d["rosidl_hash"], hashes[t],
            "{node}: rosidl's hash of the description {t} returned"
        );
        if t.starts_with("pursuit_msgs/") {
            assert_eq!(d["description_equal"], true, "{node}: {t}: {d:#}");
            assert!(
                d["sources"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|s| s == t.as_str()),
                "{node}: {t} has no .msg source: {d:#}"
            );
        }
    }
    assert_eq!(
        r["bad_hash"]["failure_reason"], "Type not currently in use by this node",
        "{node}"
    );

    // Parameters: described, read-only, and a set refused as such.
    let params = r["parameters"].as_object().unwrap();
    assert!(params.len() >= 7, "{node}: {params:#?}");
    for (name, p) in params {
        let d = p["description"].as_str().unwrap();
        assert!(
            !d.is_empty() && !d.contains("not implemented"),
            "{node}: parameter {name} has no description: {p}"
        );
        assert_eq!(p["read_only"], true, "{node}: parameter {name}");
    }
    // Every node declares use_sim_time, a boolean, as an rclcpp node does.
    assert_eq!(
        params.get("use_sim_time").map(|p| p["type"].clone()),
        Some(Value::from(1)),
        "{node}: use_sim_time not declared as a boolean: {params:#?}"
    );
    assert_eq!(r["set"]["successful"], false, "{node}: {}", r["set"]);
    assert!(
        r["set"]["reason"].as_str().unwrap().contains("read-only"),
        "{node}: {}",
        r["set"]
    );

    // /parameter_events: ros2-client's own writer, transient local where rcl's is volatile
    // (docs/UPSTREAM.md); the nodes cannot reach it. When ros2-client makes it volatile, this
    // fails: drop the workaround note then.
    let events = r["parameter_events"].as_array().unwrap();
    assert_eq!(
        events.len(),
        1,
        "{node}: /parameter_events writers {events:#?}"
    );
    assert_eq!(
        events[0]["durability"], "transient_local",
        "{node}: /parameter_events durability changed: update docs/UPSTREAM.md"
    );
}
