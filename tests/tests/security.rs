//! DDS Security (docs/RUNNING.md "Secured runs", docs/RELIABILITY.md "DDS Security"): a run
//! secured with a keystore of launch_scripts/keystore.sh plays the in-process episode, and
//! strangers are refused by DDS before any node's code sees them — a participant without
//! credentials, a pursuer's identity asking to publish the world's state, and that identity
//! with permissions of its own making. Every process runs inside a private network namespace.

mod common;

use common::{agent_names, assert_no_orphans, start_nodes, Episode, Fleet};
use pursuit_msgs::topics::{self, Topic};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use system_tests::{assert_same_result, read_json, repo_root, run_scenario, Scratch};
use world::Case;

/// Makes a keystore for `pursuers` and `evaders` in `dir/keystore`.
fn keystore(dir: &Path, pursuers: u32, evaders: u32) -> PathBuf {
    let ks = dir.join("keystore");
    let out = Command::new("bash")
        .arg(repo_root().join("launch_scripts/keystore.sh"))
        .arg(&ks)
        .args(["--pursuers", &pursuers.to_string()])
        .args(["--evaders", &evaders.to_string()])
        .output()
        .expect("run keystore.sh");
    assert!(
        out.status.success(),
        "keystore.sh failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    ks
}

/// ROS 2's variables of a secured run on `keystore`.
fn secured(keystore: &Path) -> Vec<(String, String)> {
    vec![
        ("ROS_SECURITY_ENABLE".into(), "true".into()),
        ("ROS_SECURITY_STRATEGY".into(), "Enforce".into()),
        (
            "ROS_SECURITY_KEYSTORE".into(),
            keystore.display().to_string(),
        ),
    ]
}

fn openssl(args: &[&str]) {
    let out = Command::new("openssl")
        .args(args)
        .output()
        .expect("run openssl");
    assert!(
        out.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A keystore holding `enclave` of `genuine` (its certificate and key: the identity is
/// genuine) with permissions of its own making: `extra` topics added to its publish rules,
/// signed together with the governance by a permissions CA of its own.
fn forged(genuine: &Path, dir: &Path, enclave: &str, extra: &str) -> PathBuf {
    let ks = dir.join("forged");
    let to = ks.join("enclaves").join(enclave);
    std::fs::create_dir_all(&to).unwrap();
    let from = genuine.join("enclaves").join(enclave);
    for f in ["identity_ca.cert.pem", "cert.pem", "key.pem"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
    let xml = std::fs::read_to_string(from.join("permissions.xml")).unwrap();
    let forged_xml = xml.replacen(
        "<publish>\n          <topics>\n",
        &format!("<publish>\n          <topics>\n              <topic>{extra}</topic>\n"),
        1,
    );
    assert_ne!(xml, forged_xml, "the permissions' layout changed");
    std::fs::write(to.join("permissions.xml"), forged_xml).unwrap();
    let p = |f: &str| to.join(f).display().to_string();
    let ec = dir.join("ec.pem").display().to_string();
    let ca_key = dir.join("forged_ca.key.pem").display().to_string();
    openssl(&["ecparam", "-name", "prime256v1", "-out", &ec]);
    openssl(&[
        "req",
        "-x509",
        "-newkey",
        &format!("param:{ec}"),
        "-nodes",
        "-keyout",
        &ca_key,
        "-out",
        &p("permissions_ca.cert.pem"),
        "-days",
        "30",
        "-subj",
        "/O=Pursuit/CN=pursuit_permissions_ca",
    ]);
    let governance = genuine
        .join("enclaves/governance.xml")
        .display()
        .to_string();
    for (input, output) in [
        (governance, p("governance.p7s")),
        (p("permissions.xml"), p("permissions.p7s")),
    ] {
        openssl(&[
            "smime",
            "-sign",
            "-in",
            &input,
            "-text",
            "-out",
            &output,
            "-signer",
            &p("permissions_ca.cert.pem"),
            "-inkey",
            &ca_key,
        ]);
    }
    ks
}

/// `--ros-args --enclave /pursuit/<name>`: each node process its own identity.
fn enclave_args(name: &str) -> Vec<String> {
    vec![
        "--ros-args".into(),
        "--enclave".into(),
        format!("/pursuit/{name}"),
    ]
}

/// Whether a discovered DDS topic is one of the run's: the protocol's, the nodes' services,
/// /rosout, /parameter_events or ros_discovery_info (which names the ROS nodes).
fn of_the_run(topic: &str) -> bool {
    ["rt/", "rq/", "rr/", "ros_discovery_info"]
        .iter()
        .any(|p| topic.starts_with(p))
}

/// Runs `episode` secured (run_scenario.sh --secure) in `layout` and compares it with the
/// in-process run; every node process's log must say it ran secured with its own enclave.
fn secured_equals_in_process(episode: &Episode, layout: &str, processes: &[String]) {
    let (expected, _) = episode.in_process();
    let dir = Scratch::new("secured-run");
    let result = dir.path("result.json");
    let logs = dir.path("logs");
    let seed = episode.seed.to_string();
    let (status, stdout, stderr) = run_scenario(
        &[
            "--secure",
            "--scenario",
            episode.scenario_file.to_str().unwrap(),
            "--case",
            episode.case.name(),
            "--seed",
            &seed,
            "--layout",
            layout,
            "--result",
            result.to_str().unwrap(),
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        Duration::from_secs(600),
    );
    assert!(
        status.success(),
        "run_scenario.sh --secure failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(stderr.contains("secured with the keystore"), "{stderr}");
    let got = read_json(&result);
    assert_same_result(&got, &expected.result, &episode.scenario);
    for n in processes {
        let log = std::fs::read_to_string(logs.join(format!("{n}.log"))).unwrap();
        assert!(
            log.contains(&format!("secured (enclave /pursuit/{n})")),
            "{n} did not run secured:\n{log}"
        );
    }
}

/// The small scenario's ten processes, each with its own identity and permissions, discovery,
/// liveliness and every RTPS message encrypted: the in-process episode.
#[test]
fn a_secured_run_is_the_in_process_episode() {
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 1);
    let mut processes = vec!["world".to_string(), "organizer".to_string()];
    processes.extend(agent_names(&episode));
    secured_equals_in_process(&episode, "process", &processes);
}

/// The paper's episode (trajectory hash 68e8fa76…) secured in the composed layout: the
/// pursuers' 33 nodes on one participant with the identity /pursuit/pursuers, whose
/// permissions are the union of their topics, and the evaders' 9 on /pursuit/evaders. (The
/// paper's 44 processes do not join secured: docs/RELIABILITY.md.) Not in the ordinary run:
/// RustDDS's secure discovery left the pursuers' participant unmatched in one of three runs
/// (docs/UPSTREAM.md); `cargo test -p system_tests --test security -- --ignored` runs it.
#[test]
#[ignore = "RustDDS 0.15.1's secure discovery does not always match 33 nodes on one participant (docs/UPSTREAM.md)"]
fn the_paper_episode_composed_secured_is_the_in_process_episode() {
    let episode = Episode::shipped("scenarios/paper.toml", Case::SofmAgrmf, 1);
    let processes = ["world", "organizer", "pursuers", "evaders"].map(String::from);
    secured_equals_in_process(&episode, "composed", &processes);
}

/// A paced secured run of the small scenario with three strangers beside it, each a bare
/// participant (tests/src/bin/dds_peer.rs) that listens to the world's state and publishes a
/// final state of a far tick every 100 ms:
///
/// - without credentials: it discovers none of the run's endpoints (nor ros_discovery_info,
///   so no node), receives no state, and no node hears it;
/// - with pursuer 0's identity and permissions: authenticated, it discovers the run (the
///   world's writer of the states among them), but its writer of the world's state is
///   refused;
/// - with pursuer 0's identity and permissions granting the world's state, signed by a CA of
///   its own: refused by every node (the permissions do not verify), so it receives nothing
///   and no node hears it.
///
/// The run ends with the in-process result; no node's log names any stranger.
///
/// Ignored in the suite: in a clean-clone run the ten secured participants (with the three
/// strangers beside them) did not all match within the join timeout — every node logged
/// RustDDS's "ring crypto library gives 'Unspecified' error" while starting, and the world had
/// 4 of 9 hellos after 20 s (docs/UPSTREAM.md, RustDDS 0.15.1 security). Run by hand with
/// `cargo test --release -p system_tests --test security -- --ignored`.
#[test]
#[ignore = "RustDDS 0.15.1's secure discovery does not always match ten participants in time (docs/UPSTREAM.md)"]
fn strangers_are_refused_by_a_secured_run() {
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, _) = episode.in_process();
    let mut f = Fleet::new("security");
    let ks = keystore(&f.dir.0, episode.pursuers(), episode.evaders());
    let forged_ks = forged(&ks, &f.dir.0, "pursuit/pursuer_0", "rt/pursuit/world_state");
    let result_file = f.path("result.json");
    f.env = secured(&ks);
    let world_extra = [
        "--result".to_string(),
        result_file.display().to_string(),
        "--tick-period-ms".to_string(),
        "300".to_string(),
    ];
    start_nodes(&mut f, &episode, &[], &world_extra, &[], &enclave_args);
    let peer = PathBuf::from(env!("CARGO_BIN_EXE_dds_peer"));
    let peer_args: Vec<String> = ["--publish-state", "--seconds", "8"]
        .map(String::from)
        .to_vec();
    f.env = Vec::new();
    f.program("stranger", &peer, &peer_args);
    let mut as_pursuer = secured(&ks);
    as_pursuer.push((
        "ROS_SECURITY_ENCLAVE_OVERRIDE".into(),
        "/pursuit/pursuer_0".into(),
    ));
    f.env = as_pursuer.clone();
    f.program("pursuer_identity", &peer, &peer_args);
    as_pursuer[2].1 = forged_ks.display().to_string();
    f.env = as_pursuer;
    f.program("forged_permissions", &peer, &peer_args);
    f.env = Vec::new();

    let world = f.wait("world", Duration::from_secs(150));
    assert!(world.success(), "world failed: {world}\n{}", f.context());
    let mut names = vec!["organizer".to_string()];
    names.extend(agent_names(&episode));
    for n in &names {
        let status = f.wait(n, Duration::from_secs(60));
        assert!(status.success(), "{n} exited {status}\n{}", f.context());
    }
    let mut reports = Vec::new();
    for p in ["stranger", "pursuer_identity", "forged_permissions"] {
        let status = f.wait(p, Duration::from_secs(60));
        assert!(status.success(), "{p} exited {status}\n{}", f.context());
        reports.push((p, f.out_json(p)));
    }
    let result = read_json(&result_file);
    assert_same_result(&result, &expected.result, &episode.scenario);

    let seen = |r: &serde_json::Value| -> Vec<String> {
        ["discovered_writers", "discovered_readers"]
            .iter()
            .flat_map(|k| r[k].as_array().cloned().unwrap_or_default())
            .filter_map(|t| t.as_str().map(String::from))
            .filter(|t| of_the_run(t))
            .collect()
    };
    for (p, r) in &reports {
        assert!(
            r["participant"].as_str().is_some_and(|s| s.len() == 24),
            "{p}: {r}"
        );
        match *p {
            "stranger" => {
                assert_eq!(r["secured"], serde_json::Value::Null, "{r}");
                assert!(
                    r["published"].as_u64() > Some(0),
                    "{p} published nothing: {r}"
                );
            }
            "pursuer_identity" => {
                assert!(
                    seen(r).iter().any(|t| t == "rt/pursuit/world_state"),
                    "an authenticated pursuer identity discovers the world's writer: {r}"
                );
                assert!(
                    r["writer_error"]
                        .as_str()
                        .is_some_and(|e| e.contains("security")),
                    "the pursuer identity's writer of the world's state was not refused: {r}"
                );
                assert_eq!(r["published"], 0, "{r}");
                continue;
            }
            _ => {
                assert_eq!(r["writer_error"], serde_json::Value::Null, "{r}");
                assert!(
                    r["published"].as_u64() > Some(0),
                    "{p} published nothing: {r}"
                );
            }
        }
        assert_eq!(r["states_received"], 0, "{p} received states: {r}");
        assert!(seen(r).is_empty(), "{p} discovered the run: {:?}", seen(r));
    }
    // No node heard a stranger: none of their participants is named in any log (a refused
    // sample would be logged with its sender).
    for n in ["world".to_string()].iter().chain(&names) {
        let log = f.log(n);
        // RustDDS's own lines name peers whose handshake or decoding failed; the nodes'
        // lines are the ones a sample that reached them would leave.
        let own: Vec<&str> = log.lines().filter(|l| !l.contains("rustdds::")).collect();
        for (p, r) in &reports {
            let prefix = r["participant"].as_str().unwrap();
            assert!(
                !own.iter().any(|l| l.contains(prefix)),
                "{n} heard {p} ({prefix}):\n{log}"
            );
        }
        assert!(
            log.contains("secured (enclave /pursuit/"),
            "{n} did not run secured:\n{log}"
        );
    }
    assert_no_orphans(&f);
}

/// What a node asked for security it cannot have says, in one line, before any participant.
#[test]
fn a_node_without_its_enclave_exits_with_one_line() {
    let dir = Scratch::new("security-missing");
    let out = system_tests::Netns::create()
        .command(system_tests::release_bin("evader"))
        .args(["--id", "0", "--ros-args", "--enclave", "/pursuit/nobody"])
        .env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", dir.path("none"))
        .output()
        .expect("run evader");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let line = stderr.lines().last().unwrap_or_default();
    assert!(
        line.contains("ROS_SECURITY_KEYSTORE") && line.contains("lacks"),
        "{stderr}"
    );
}

/// keystore.sh reads the permissions from the topic table (msgs/src/topics.rs) with awk: they
/// must be what `pursuit_msgs::topics` says, role by role, for every topic.
#[test]
fn the_keystores_permissions_are_the_topic_tables() {
    let out = Command::new("bash")
        .arg(repo_root().join("launch_scripts/keystore.sh"))
        .args(["--rules", "--pursuers", "2", "--evaders", "1"])
        .output()
        .expect("run keystore.sh");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rules: BTreeSet<(String, String, String)> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let mut w = l.split(' ').map(String::from);
            (w.next().unwrap(), w.next().unwrap(), w.next().unwrap())
        })
        .collect();
    let dds = |t: &Topic| format!("rt/{}", t.name.trim_start_matches('/').replace("<k>", "*"));
    let table: Vec<&Topic> = topics::ALL
        .iter()
        .chain(topics::VIZ)
        .chain([&topics::CLOCK])
        .collect();
    let named = |list: &str, role: &str| list.split(", ").any(|r| r == role);
    for (enclave, role) in [
        ("/pursuit/world", "world"),
        ("/pursuit/organizer", "organizer"),
        ("/pursuit/pursuer_1", "pursuers"),
        ("/pursuit/pursuers", "pursuers"),
        ("/pursuit/evader_0", "evaders"),
        ("/pursuit/visualizer", "visualizer"),
    ] {
        for t in &table {
            let has = |kind: &str| rules.contains(&(enclave.into(), kind.into(), dds(t)));
            let subscribes = named(t.subscribers, role) || t.subscribers.contains("use_sim_time");
            assert_eq!(
                has("publish"),
                named(t.publishers, role),
                "{enclave} publish {}",
                t.name
            );
            assert_eq!(
                has("subscribe"),
                subscribes,
                "{enclave} subscribe {}",
                t.name
            );
        }
    }
    for t in &table {
        let r = |kind: &str| rules.contains(&("/pursuit/recorder".into(), kind.into(), dds(t)));
        assert!(r("subscribe") && !r("publish"), "recorder and {}", t.name);
        // The all-in-one process publishes what any of its roles does.
        let any = ["world", "organizer", "pursuers", "evaders"]
            .iter()
            .any(|role| named(t.publishers, role));
        assert_eq!(
            rules.contains(&("/pursuit/all_in_one".into(), "publish".into(), dds(t))),
            any,
            "all_in_one publish {}",
            t.name
        );
    }
    // Each node's own services, and no other's.
    assert!(rules.contains(&(
        "/pursuit/pursuer_1".into(),
        "subscribe".into(),
        "rq/pursuer_1/*".into()
    )));
    assert!(!rules
        .iter()
        .any(|(e, _, t)| e == "/pursuit/pursuer_1" && t.starts_with("rq/pursuer_0")));
}
