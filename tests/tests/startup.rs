//! A node process whose start stalls does not fail the launch: its start-up watch
//! (ros_node::startup) ends it with status 75 after the deadline, naming the stage, and
//! run_scenario.sh starts it again, which still joins within the join timeout. The stall is
//! injected (`PURSUIT_FAULT_STALL_STARTUP`: the first start of pursuer 1 blocks before its
//! DDS participant, as the one seen in the wild blocked before its node was up).

use experiments::run_episode;
use std::time::Duration;
use system_tests::{assert_same_result, read_json, repo_root, run_scenario_env, Scratch};
use world::Scenario;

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
