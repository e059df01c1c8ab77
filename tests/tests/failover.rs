//! Organizer failover over DDS (issue 11; docs/RELIABILITY.md, "Organizer failover"), inside
//! a network namespace: a paced run of the small scenario with `--failover-after-ms` (the
//! scenario key `organizer.failover_after_ms`, given to every node as a flag),
//! the organizer process killed with SIGKILL mid-episode. The world names pursuer 0 the
//! organizer of epoch 1, the organizer standing by in pursuer 0's process takes the role, and
//! every evader is captured. The organizer process is then started again: it joins as a
//! standby (its first state is a later tick's; a hello it says is refused as an impostor's), publishes no
//! round, and ends with the run. The test prints the ticks the failover cost.

mod common;

use common::{assert_no_orphans, start_nodes, Episode, Fleet};
use std::time::{Duration, Instant};
use system_tests::{netns_exists, read_json, ros_tests_enabled};
use world::driver::reason;
use world::Case;

/// The failover deadline of the test's scenario, and the world's per-tick deadline.
const FAILOVER_MS: u64 = 600;
const DEADLINE_MS: u64 = 2000;
const TICK_MS: u64 = 250;
/// The tick the kill follows.
const KILL_AFTER_TICK: u64 = 6;

fn no_ros_args(_: &str) -> Vec<String> {
    Vec::new()
}

/// The wall time of a log line `[LEVEL] [secs.nanos] [node]: ...`, in seconds.
fn time_of(line: &str) -> Option<f64> {
    let rest = line.split("] [").nth(1)?;
    rest.split(']').next()?.parse().ok()
}

/// The tick of a world log line `tick N: ...`.
fn tick_of(line: &str) -> Option<u64> {
    let rest = line.split("tick ").nth(1)?;
    rest.split(':').next()?.trim().parse().ok()
}

#[test]
fn a_killed_organizer_is_replaced_and_a_restarted_one_stands_by() {
    if !ros_tests_enabled("failover::a_killed_organizer_is_replaced") {
        return;
    }
    let mut f = Fleet::new("failover");
    // The shipped scenario, failover turned on by the flag every node is given.
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let failover = FAILOVER_MS.to_string();
    let result_file = f.path("result.json");
    let deadline = DEADLINE_MS.to_string();
    let tick = TICK_MS.to_string();
    start_nodes(
        &mut f,
        &episode,
        &[
            "--deadline-ms",
            &deadline,
            "--join-timeout-s",
            "60",
            "--failover-after-ms",
            &failover,
        ],
        &[
            "--result".to_string(),
            result_file.display().to_string(),
            "--tick-period-ms".to_string(),
            tick,
            "--progress-every".to_string(),
            "1".to_string(),
        ],
        &[],
        &no_ros_args,
    );
    // Mid-episode: the world has logged tick KILL_AFTER_TICK.
    let started = Instant::now();
    loop {
        let reached = f
            .log("world")
            .lines()
            .filter_map(tick_of)
            .any(|t| t >= KILL_AFTER_TICK);
        if reached {
            break;
        }
        if let Some(status) = f.status("world") {
            panic!("world ended ({status})\n{}", f.context());
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no tick {KILL_AFTER_TICK}\n{}",
            f.context()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    f.kill9("organizer");
    let killed = f.wait("organizer", Duration::from_secs(10));
    assert_eq!(killed.code(), None, "organizer was not killed: {killed}");
    // Started again, as a supervisor would: it must stand by, not fight.
    f.node(
        "organizer_again",
        "organizer",
        &episode.args(&["--deadline-ms", &deadline, "--failover-after-ms", &failover]),
    );

    let world = f.wait("world", Duration::from_secs(240));
    assert!(world.success(), "world: {world}\n{}", f.context());
    for (name, status) in f.wait_all(Duration::from_secs(90)) {
        if name == "organizer" {
            continue;
        }
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);
    let result = read_json(&result_file);
    assert_eq!(result["captured_all"], true, "{result}\n{}", f.context());

    let world_log = f.log("world");
    let epoch = world_log
        .lines()
        .find(|l| l.contains("epoch 1: pursuer_0 takes its role"))
        .unwrap_or_else(|| panic!("no epoch 1 in the world's log\n{}", f.context()));
    let epoch_tick = tick_of(epoch).expect("the epoch line names its tick");
    assert!(
        !world_log.contains("epoch 2"),
        "a second failover\n{world_log}"
    );
    assert!(
        f.log("pursuer_0")
            .contains("epoch 1: taking the organizer's role"),
        "{}",
        f.context()
    );
    for i in 0..episode.pursuers() {
        let log = f.log(&format!("pursuer_{i}"));
        assert!(
            log.contains("epoch 1: the organizer's role is pursuer_0's now"),
            "pursuer_{i}:\n{log}"
        );
    }
    let again = f.log("organizer_again");
    assert!(
        again.contains("standing by, not organizing"),
        "the restarted organizer did not stand by:\n{again}"
    );
    // It may have said no hello at all (a state can reach it before its links are up); one
    // it said is an impostor's, and it published no round: no pursuer refused one.
    for l in world_log
        .lines()
        .filter(|l| l.contains("hello for organizer"))
    {
        assert!(l.contains(reason::IMPOSTOR), "{l}");
    }
    // (The new organizer's first messages may reach a pursuer whose own wait is not over
    // yet: refused, then repaired by re-sending. Those come from pursuer 0's participant.)
    for i in 0..episode.pursuers() {
        let log = f.log(&format!("pursuer_{i}"));
        let successor = log
            .lines()
            .find_map(|l| l.split("pursuer_0's now (participant ").nth(1))
            .and_then(|rest| rest.get(..24))
            .unwrap_or_else(|| panic!("pursuer_{i} names no participant:\n{log}"))
            .to_string();
        let refused = format!("for organizer rejected: {}", reason::NOT_BOUND);
        let own = format!("]: pursuer_{i}: ");
        for l in log
            .lines()
            .filter(|l| l.contains(&own) && l.contains(&refused))
        {
            assert!(
                l.contains(&format!("(publisher {successor}")),
                "pursuer_{i} was sent a round by an organizer that is not pursuer 0's: {l}"
            );
        }
    }
    // Ticks lost: deadline ticks on which no pursuer moved.
    let still: Vec<u64> = world_log
        .lines()
        .filter(|l| l.contains("no move after"))
        .filter(|l| (0..episode.pursuers()).all(|i| l.contains(&format!("pursuer_{i}"))))
        .filter_map(tick_of)
        .collect();
    // Wall time of each tick: from the progress line of its opening to the next one (the
    // world logs `tick N: ...` with every tick at --progress-every 1).
    let opened: Vec<(u64, f64)> = world_log
        .lines()
        .filter(|l| l.contains("evaders captured, flexibility"))
        .filter_map(|l| Some((tick_of(l)?, time_of(l)?)))
        .collect();
    let lengths: Vec<(u64, f64)> = opened
        .windows(2)
        .map(|w| (w[0].0, (w[1].1 - w[0].1) * 1e3))
        .collect();
    let failover_tick_ms = lengths
        .iter()
        .find(|(t, _)| *t == epoch_tick)
        .map_or(f64::NAN, |(_, ms)| *ms);
    let mut others: Vec<f64> = lengths
        .iter()
        .filter(|(t, _)| *t != epoch_tick)
        .map(|(_, ms)| *ms)
        .collect();
    others.sort_by(f64::total_cmp);
    let median = others.get(others.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "the failover's tick {epoch_tick} took {failover_tick_ms:.0} ms of wall time, the \
         median tick {median:.0} ms (paced at {TICK_MS} ms)"
    );
    let (baseline, _) = episode.in_process();
    let iterations = result["iterations"].as_u64().unwrap_or(0);
    println!(
        "failover over DDS ({TICK_MS} ms ticks, failover after {FAILOVER_MS} ms, deadline \
         {DEADLINE_MS} ms): organizer killed after tick {KILL_AFTER_TICK}, epoch 1 at tick \
         {epoch_tick}; {} ticks with every pursuer standing still {still:?}; {iterations} \
         iterations against {} in process without the crash ({:+}); missed moves {}",
        still.len(),
        baseline.result.iterations,
        iterations as i64 - baseline.result.iterations as i64,
        result["missed_moves"]
    );
    let ns = f.ns.name().to_string();
    drop(f);
    assert!(!netns_exists(&ns), "namespace {ns} was not removed");
}
