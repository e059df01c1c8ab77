//! A paced run over DDS as a ROS user watches it: `run_scenario.sh --tick-period-ms 100` on
//! the small scenario while an rclpy node with `use_sim_time:=true` follows `/clock` in the
//! same namespace. The episode must take at least a period per tick of wall time and be the
//! in-process episode all the same; every `/clock` value must be a whole number of 0.1 s
//! steps, one step per tick, and the rclpy node's own clock must show it; after the end, a
//! late reader of `/pursuit/result` still gets the result while the world lingers. With
//! `use_sim_time:=true` on every node, the states' stamps and every /rosout record follow the
//! sim time.

mod common;

use common::{read_jsonl, Fleet};
use experiments::run_episode;
use std::time::{Duration, Instant};
use system_tests::{read_json, repo_root, ros_tests_enabled, run_scenario_in};
use world::{Case, Scenario};

const PERIOD_MS: u64 = 100;

/// The episode both tests run (the small scenario, AGRMF, seed 2): its file and the
/// in-process result.
fn small_agrmf_seed_2() -> (std::path::PathBuf, world::EpisodeResult) {
    let file = repo_root().join("scenarios/small.toml");
    let mut scenario = Scenario::load(&file).unwrap();
    scenario.organizer.case = Case::Agrmf;
    scenario.seed = 2;
    let want = run_episode(&scenario, None).unwrap().result;
    (file, want)
}

/// run_scenario.sh's flags for that episode paced at `period_ms`, then `extra`.
fn paced_args(file: &std::path::Path, period_ms: u64, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "--scenario",
        file.to_str().unwrap(),
        "--case",
        "AGRMF",
        "--seed",
        "2",
        "--tick-period-ms",
        &period_ms.to_string(),
    ]
    .map(String::from)
    .to_vec();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

#[test]
fn a_paced_run_drives_sim_time_and_keeps_its_result_readable() {
    if !ros_tests_enabled("sim_time") {
        return;
    }
    let (file, want) = small_agrmf_seed_2();

    let mut fleet = Fleet::new("sim-time");
    let clocks = fleet.path("clock.jsonl");
    fleet.python(
        "clock",
        "clock_listen.py",
        &["--output".into(), clocks.display().to_string()],
    );
    let result = fleet.path("result.json");
    let args = paced_args(
        &file,
        PERIOD_MS,
        &["--linger-s", "4", "--result", result.to_str().unwrap()],
    );
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let started = Instant::now();
    let (status, stdout, stderr) = run_scenario_in(&fleet.ns, &args, Duration::from_secs(240));
    let took = started.elapsed();
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}\n{}",
        fleet.context()
    );
    let got = read_json(&result);
    assert_eq!(
        got["trajectory_hash"], want.trajectory_hash,
        "pacing changes nothing"
    );
    let min = Duration::from_millis(PERIOD_MS * want.iterations);
    assert!(
        took >= min,
        "{} ticks in {took:?}, paced at {PERIOD_MS} ms",
        want.iterations
    );

    let s = fleet.wait("clock", Duration::from_secs(60));
    assert!(s.success(), "listener failed: {s}\n{}", fleet.context());
    let records = read_jsonl(&clocks);
    let (late, ticks) = records.split_last().expect("a result line");
    let step = PERIOD_MS * 1_000_000;
    let times: Vec<u64> = ticks.iter().map(|r| r["ns"].as_u64().unwrap()).collect();
    assert!(
        times.len() as u64 >= want.iterations / 2,
        "{} clock messages for {} ticks (best effort, some may be missed at the start)",
        times.len(),
        want.iterations
    );
    assert!(times.iter().all(|t| t % step == 0), "{times:?}");
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    // The final state's tick is the last sim time.
    assert_eq!(*times.last().unwrap(), want.iterations * step, "{times:?}");
    // The node's clock follows /clock through rclpy's own subscription: whenever read, it
    // shows a time the world sent (or none yet), never goes back, and ends on the last.
    let sent: std::collections::BTreeSet<u64> = times.iter().copied().collect();
    let shown: Vec<u64> = ticks
        .iter()
        .map(|r| r["node_ns"].as_u64().unwrap())
        .collect();
    assert!(
        shown
            .iter()
            .all(|t| *t == 0 || (t % step == 0 && *t <= *times.last().unwrap())),
        "the node's clock showed a time /clock never carried: {shown:?} against {sent:?}"
    );
    assert!(shown.windows(2).all(|w| w[1] >= w[0]), "{shown:?}");
    assert!(shown.iter().any(|t| sent.contains(t)), "{shown:?}");
    assert_eq!(late["final_node_ns"], *times.last().unwrap(), "{shown:?}");
    eprintln!("late result read {} s after asking", late["after_s"]);
    assert_eq!(
        late["result"], want.trajectory_hash,
        "a late reader of /pursuit/result while the world lingers"
    );
}

/// Every node with `use_sim_time:=true` (`run_scenario.sh --use-sim-time`) stamps by the sim
/// time: an rclpy node with sim time sees every WorldState stamped tick x period in frame
/// `map` (repeats included), `ros2 topic delay`'s figure (its clock now minus the stamp) a
/// whole number of periods and around zero, and every node's /rosout records on the sim
/// timeline — the world's summary at the final tick's time, nothing stamped by the wall clock.
#[test]
fn with_use_sim_time_states_and_logs_are_stamped_by_the_sim_time() {
    if !ros_tests_enabled("sim_time") {
        return;
    }
    const PERIOD: u64 = 50;
    let (file, want) = small_agrmf_seed_2();

    let mut fleet = Fleet::new("sim-stamps");
    let out = fleet.path("stamps.jsonl");
    fleet.python(
        "stamps",
        "clock_listen.py",
        &[
            "--stamps".into(),
            "--output".into(),
            out.display().to_string(),
        ],
    );
    let result = fleet.path("result.json");
    let args = paced_args(
        &file,
        PERIOD,
        &["--use-sim-time", "--result", result.to_str().unwrap()],
    );
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, stdout, stderr) = run_scenario_in(&fleet.ns, &args, Duration::from_secs(240));
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}\n{}",
        fleet.context()
    );
    assert_eq!(read_json(&result)["trajectory_hash"], want.trajectory_hash);
    let s = fleet.wait("stamps", Duration::from_secs(60));
    assert!(s.success(), "listener failed: {s}\n{}", fleet.context());
    let records = read_jsonl(&out);
    let step = PERIOD * 1_000_000;
    let last = want.iterations * step;

    let states: Vec<&serde_json::Value> = records
        .iter()
        .filter(|r| r.get("state").is_some())
        .collect();
    // The listener starts with the run, so it may match the world after the first ticks.
    assert!(
        states.len() as u64 >= want.iterations / 2
            && states.iter().any(|r| r["state"] == want.iterations),
        "{} states for {} ticks, the final one among them",
        states.len(),
        want.iterations
    );
    let mut delays = Vec::new();
    for r in &states {
        let tick = r["state"].as_u64().unwrap();
        let stamp = r["stamp_ns"].as_u64().unwrap();
        assert_eq!(stamp, tick * step, "state of tick {tick}: {r}");
        assert_eq!(r["frame"], "map", "{r}");
        let delay = r["node_ns"].as_i64().unwrap() - stamp as i64;
        assert_eq!(
            delay % step as i64,
            0,
            "{r}: the clock and the stamp share the timeline"
        );
        delays.push(delay / step as i64);
    }
    delays.sort();
    let median = delays[delays.len() / 2];
    assert!(median.abs() <= 1, "delays in periods: {delays:?}");

    let logs: Vec<&serde_json::Value> = records
        .iter()
        .filter(|r| r.get("rosout").is_some())
        .collect();
    let names: std::collections::BTreeSet<&str> =
        logs.iter().map(|r| r["rosout"].as_str().unwrap()).collect();
    assert!(
        names.contains("world") && names.contains("organizer") && names.len() > 2,
        "/rosout heard from {names:?}"
    );
    for r in &logs {
        let stamp = r["stamp_ns"].as_u64().unwrap();
        assert!(
            stamp <= last && stamp % step == 0,
            "a /rosout record off the sim timeline (the last sim time is {last}): {r}"
        );
    }
    let summary = logs
        .iter()
        .find(|r| r["rosout"] == "world" && r["msg"].as_str().unwrap().starts_with("episode done"))
        .unwrap_or_else(|| panic!("no summary from the world among {} records", logs.len()));
    assert_eq!(summary["stamp_ns"], last, "{summary}");
}
