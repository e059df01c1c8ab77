//! A paced run over DDS as a ROS user watches it: `run_scenario.sh --tick-period-ms 100` on
//! the small scenario while an rclpy node with `use_sim_time:=true` follows `/clock` in the
//! same namespace. The episode must take at least a period per tick of wall time and be the
//! in-process episode all the same; every `/clock` value must be a whole number of 0.1 s
//! steps, one step per tick, and the rclpy node's own clock must show it; after the end, a
//! late reader of `/pursuit/result` still gets the result while the world lingers.

mod common;

use common::{read_jsonl, Fleet};
use experiments::run_episode;
use std::time::{Duration, Instant};
use system_tests::{read_json, repo_root, ros_tests_enabled, run_scenario_in};
use world::{Case, Scenario};

const PERIOD_MS: u64 = 100;

#[test]
fn a_paced_run_drives_sim_time_and_keeps_its_result_readable() {
    if !ros_tests_enabled("sim_time") {
        return;
    }
    let file = repo_root().join("scenarios/small.toml");
    let mut scenario = Scenario::load(&file).unwrap();
    scenario.organizer.case = Case::Agrmf;
    scenario.seed = 2;
    let want = run_episode(&scenario, None).unwrap().result;

    let mut fleet = Fleet::new("sim-time");
    let clocks = fleet.path("clock.jsonl");
    fleet.python(
        "clock",
        "clock_listen.py",
        &["--output".into(), clocks.display().to_string()],
    );
    let result = fleet.path("result.json");
    let period = PERIOD_MS.to_string();
    let args = [
        "--scenario",
        file.to_str().unwrap(),
        "--case",
        "AGRMF",
        "--seed",
        "2",
        "--tick-period-ms",
        &period,
        "--linger-s",
        "4",
        "--result",
        result.to_str().unwrap(),
    ];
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
