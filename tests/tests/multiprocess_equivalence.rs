//! The same seed gives the same episode whether every agent runs in its own ROS 2 process
//! (over DDS, in a private network namespace) or all run in one process: equal trajectory hash,
//! iterations and flexibility, and equal traces line for line.

use experiments::run_episode;
use std::time::Duration;
use system_tests::{read_json, repo_root, run_scenario, Scratch};
use world::{Case, Scenario};

fn compare(scenario_file: &str, case: Case, seed: u64, limit: Duration) {
    let path = repo_root().join(scenario_file);
    let mut scenario = Scenario::load(&path).expect("shipped scenario");
    scenario.organizer.case = case;
    scenario.seed = seed;
    let mut in_process_trace = Vec::new();
    let expected = run_episode(&scenario, Some(&mut in_process_trace)).expect("in-process run");

    let dir = Scratch::new("equivalence");
    let result = dir.path("result.json");
    let trace = dir.path("trace.jsonl");
    let seed_text = seed.to_string();
    let (status, stdout, stderr) = run_scenario(
        &[
            "--scenario",
            path.to_str().unwrap(),
            "--case",
            case.name(),
            "--seed",
            &seed_text,
            "--result",
            result.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ],
        limit,
    );
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let got = read_json(&result);
    assert_eq!(got["case"], case.name());
    assert_eq!(got["seed"], seed);
    assert_eq!(
        got["missed_moves"], 0,
        "a node missed a tick deadline: {got}"
    );
    assert_eq!(
        got["iterations"], expected.iterations,
        "iterations differ: {got}"
    );
    assert_eq!(
        got["flexibility"], expected.flexibility,
        "flexibility differs: {got}"
    );
    assert_eq!(got["captured_all"], expected.captured_all);
    assert_eq!(
        got["trajectory_hash"],
        expected.trajectory_hash.as_str(),
        "trajectories differ"
    );
    let dds_trace = std::fs::read_to_string(&trace).expect("trace written");
    let in_process_trace = String::from_utf8(in_process_trace).unwrap();
    let a: Vec<serde_json::Value> = in_process_trace
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let b: Vec<serde_json::Value> = dds_trace
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(a.len(), b.len(), "trace lengths differ");
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "trace line {i} differs");
    }
}

#[test]
fn small_scenario_sofm_is_identical_over_dds() {
    compare(
        "scenarios/small.toml",
        Case::SofmAgrmf,
        3,
        Duration::from_secs(300),
    );
}

#[test]
fn small_scenario_agrmf_is_identical_over_dds() {
    compare(
        "scenarios/small.toml",
        Case::Agrmf,
        4,
        Duration::from_secs(300),
    );
}

/// The paper's full scenario: world, organizer, 33 pursuers and 9 evaders, 44 processes.
#[test]
fn paper_scenario_44_processes_matches_in_process() {
    compare(
        "scenarios/paper.toml",
        Case::SofmAgrmf,
        1,
        Duration::from_secs(900),
    );
}
