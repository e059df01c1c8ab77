//! A node process whose start stalls does not fail the launch: its start-up watch
//! (ros_node::startup) ends it with status 75 after the deadline, naming the stage, and
//! run_scenario.sh starts it again, which still joins within the join timeout. The stall is
//! injected (`PURSUIT_FAULT_STALL_STARTUP`: the first start of pursuer 1 blocks before its
//! DDS participant, as the one seen in the wild blocked before its node was up). The system
//! tests' fleet does the same: a pursuer hosting the organizer standing by (organizer
//! failover) that blocks as its nodes' endpoints are made, as one seen in the failover test
//! did, is ended and started again, and the episode is the in-process one.

mod common;

use common::{assert_no_orphans, start_nodes, Episode, Fleet};
use experiments::run_episode;
use std::time::Duration;
use system_tests::{
    assert_same_result, read_json, repo_root, ros_tests_enabled, run_scenario_env, Scratch,
};
use world::{Case, Scenario};

#[test]
fn a_stalled_start_is_started_again_and_the_episode_is_the_same() {
    let path = repo_root().join("scenarios/small.toml");
    let scenario = Scenario::load(&path).expect("shipped scenario");
    let expected = run_episode(&scenario, None).expect("in-process run");

    let dir = Scratch::new("startup");
    let result = dir.path("result.json");
    let logs = dir.path("logs");
    let marker = dir.path("stalled-once");
    let fault = format!("pursuer_1:{}", marker.display());
    let (status, stdout, stderr) = run_scenario_env(
        &[
            "--scenario",
            path.to_str().unwrap(),
            "--result",
            result.to_str().unwrap(),
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        &[("PURSUIT_FAULT_STALL_STARTUP", &fault)],
        Duration::from_secs(180),
    );
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    assert!(marker.exists(), "the stall was never injected");
    let log = std::fs::read_to_string(logs.join("pursuer_1.log")).expect("pursuer_1's log");
    assert!(
        log.contains(
            "pursuer_1: start-up stalled for 20 s while creating its DDS participant; exiting \
             with status 75"
        ),
        "{log}"
    );
    assert!(
        log.contains("run_scenario.sh: pursuer_1 stalled at start-up; starting it again"),
        "{log}"
    );
    assert!(
        stderr.contains("started again after a stalled start: pursuer_1"),
        "{stderr}"
    );
    assert_same_result(&read_json(&result), &expected.result, &scenario);
}

#[test]
fn a_start_stalled_at_its_endpoints_is_started_again_by_the_fleet() {
    if !ros_tests_enabled("startup::a_start_stalled_at_its_endpoints") {
        return;
    }
    let mut f = Fleet::new("startup-endpoints");
    let text = std::fs::read_to_string(repo_root().join("scenarios/small.toml"))
        .expect("read scenarios/small.toml");
    let text = text.replace("[organizer]\n", "[organizer]\nfailover_after_ms = 5000\n");
    assert!(text.contains("failover_after_ms"));
    let scenario = f.path("small_failover.toml");
    std::fs::write(&scenario, text).expect("write the scenario");
    let episode = Episode::new(&scenario, Case::SofmAgrmf, 3);
    let (expected, _) = episode.in_process();
    let marker = f.path("stalled-once");
    f.env.push((
        "PURSUIT_FAULT_STALL_STARTUP".into(),
        format!("pursuer_0:{}", marker.display()),
    ));
    f.env
        .push(("PURSUIT_FAULT_STALL_STAGE".into(), "endpoints".into()));
    let result_file = f.path("result.json");
    let no_ros_args = |_: &str| Vec::new();
    start_nodes(
        &mut f,
        &episode,
        &["--join-timeout-s", "90"],
        &["--result".to_string(), result_file.display().to_string()],
        &[],
        &no_ros_args,
    );
    for (name, status) in f.wait_all(Duration::from_secs(180)) {
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);
    assert!(marker.exists(), "the stall was never injected");
    assert_eq!(f.restarts("pursuer_0"), 1, "{}", f.context());
    let log = f.log("pursuer_0");
    assert!(
        log.contains("while creating its DDS endpoints; exiting with status 75"),
        "{log}"
    );
    assert!(
        log.contains("fleet: pursuer_0 stalled at start-up; starting it again"),
        "{log}"
    );
    assert_same_result(
        &read_json(&result_file),
        &expected.result,
        &episode.scenario,
    );
}
