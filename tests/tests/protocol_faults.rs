//! Bad or missing input over real DDS, each test in its own namespace with the small scenario:
//! a hostile rclpy peer whose every message must be rejected (and the run stay bit for bit the
//! in-process run), a node that never joins, and an agent killed in the middle of the episode.

mod common;

use common::{assert_no_orphans, small_with_cap, start_nodes, Episode, Fleet};
use std::time::Duration;
use system_tests::{assert_same_result, netns_exists, read_json, ros_tests_enabled};
use world::Case;

fn no_ros_args(_: &str) -> Vec<String> {
    Vec::new()
}

/// The rejections each node must log for the injected faults, as (node, text): the peer
/// joined no role, so every fault is refused for its sender before its content is looked at
/// (docs/PROTOCOL.md, "Who speaks for a role"), the exact copies of real samples included.
/// One line per reason and writer a second: the first fault of each of the peer's writers.
const REJECTIONS: &[(&str, &str)] = &[
    (
        "organizer",
        "response 7000 for pursuer_0 rejected: not from the role's bound participant",
    ),
    (
        "organizer",
        "for world rejected: not from the role's bound participant",
    ),
    (
        "world",
        "for pursuer_0 rejected: not from the role's bound participant",
    ),
    (
        "world",
        "assignment 0 for organizer rejected: not from the role's bound participant",
    ),
    (
        "pursuer_0",
        "for world rejected: not from the role's bound participant",
    ),
    (
        "pursuer_0",
        "map 0 for organizer rejected: not from the role's bound participant",
    ),
    (
        "pursuer_0",
        "assignment 0 for organizer rejected: not from the role's bound participant",
    ),
    (
        "evader_1",
        "for world rejected: not from the role's bound participant",
    ),
];

/// A paced run of `episode` (`tick_ms` a tick) into which tests/ros/inject.py sends its faults
/// once the world's state reaches tick 3, so that they land in the middle of the episode.
/// Returns the fleet (logs) and the result file's JSON.
fn run_with_injection(
    tag: &str,
    episode: &Episode,
    tick_ms: u64,
    inject_extra: &[&str],
) -> (Fleet, serde_json::Value) {
    let mut f = Fleet::new(tag);
    let result_file = f.path("result.json");
    let trace_file = f.path("trace.jsonl");
    let world_extra = [
        "--result".to_string(),
        result_file.display().to_string(),
        "--trace".to_string(),
        trace_file.display().to_string(),
        "--tick-period-ms".to_string(),
        tick_ms.to_string(),
    ];
    let s = &episode.scenario;
    let mut args = vec![
        "--pursuers".to_string(),
        s.agents.pursuers.to_string(),
        "--evaders".to_string(),
        s.agents.evaders.to_string(),
        "--width".to_string(),
        s.world.width.to_string(),
        "--height".to_string(),
        s.world.height.to_string(),
        "--stand-in".to_string(),
        "5".to_string(),
        "--after-tick".to_string(),
        "3".to_string(),
        "--timeout".to_string(),
        "90".to_string(),
    ];
    args.extend(inject_extra.iter().map(|a| a.to_string()));
    start_nodes(&mut f, episode, &[], &world_extra, &[], &no_ros_args);
    f.python("inject", "inject.py", &args);
    let status = f.wait("inject", Duration::from_secs(150));
    let report = f.out_json("inject");
    assert!(
        status.success() && report["ok"] == true,
        "inject.py: {report:#}\n{}",
        f.context()
    );
    assert_eq!(
        report["sent"].as_array().map(Vec::len),
        Some(14),
        "faults sent: {report:#}"
    );
    let world = f.wait("world", Duration::from_secs(150));
    assert!(world.success(), "world failed: {world}\n{}", f.context());
    for (name, status) in f.wait_all(Duration::from_secs(60)) {
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);
    let result = read_json(&result_file);
    (f, result)
}

/// Nothing injected may count: the episode must be the in-process episode, with no missed
/// move, and every rejection is logged by the node that made it.
#[test]
fn injected_bad_messages_are_rejected_and_change_nothing() {
    if !ros_tests_enabled("protocol_faults::injected_bad_messages") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, expected_trace) = episode.in_process();
    let (f, result) = run_with_injection("faults-inject", &episode, 300, &[]);
    assert_eq!(
        result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "an injected message changed the episode: {result}\n{}",
        f.context()
    );
    assert_same_result(&result, &expected.result, &episode.scenario);
    let trace = common::read_jsonl(&f.path("trace.jsonl"));
    assert_eq!(
        trace, expected_trace,
        "the trace differs from the in-process trace"
    );

    for (node, text) in REJECTIONS {
        assert!(
            f.log(node).contains(text),
            "{node} did not log `{text}`:\n{}",
            f.log(node)
        );
    }
    // Every pursuer and evader refused the stranger's states, and counted them.
    for agent in ["pursuer_1", "pursuer_4", "evader_0"] {
        assert!(
            f.log(agent)
                .contains("for world rejected: not from the role's bound participant"),
            "{agent} did not reject the stranger's states:\n{}",
            f.log(agent)
        );
        assert!(f.log(agent).contains("rejected samples: "));
    }
    // The world's checks never saw the stranger's moves, and its totals count all seven
    // samples it refused (six moves and the assignment), of which it logged two lines.
    assert!(
        f.log("world").contains("0 rejected moves"),
        "the world's machine counted a stranger's move:\n{}",
        f.log("world")
    );
    assert!(
        f.log("world").contains("rejected samples: 7 in all"),
        "the world's totals:\n{}",
        f.log("world")
    );
}

/// A pursuer that never starts: the world gives up at its join timeout, exits 1 and names
/// the missing node; the nodes that did start give up too (no first state) and nothing is
/// left running.
#[test]
fn a_node_that_never_joins_fails_the_start_naming_it() {
    if !ros_tests_enabled("protocol_faults::a_node_that_never_joins") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let mut f = Fleet::new("faults-join");
    let result_file = f.path("result.json");
    start_nodes(
        &mut f,
        &episode,
        &["--join-timeout-s", "5"],
        &["--result".to_string(), result_file.display().to_string()],
        &["pursuer_3"],
        &no_ros_args,
    );
    let world = f.wait("world", Duration::from_secs(60));
    assert_eq!(world.code(), Some(1), "world: {world}\n{}", f.context());
    let log = f.log("world");
    let error = log
        .lines()
        .find(|l| l.starts_with("world: "))
        .unwrap_or_else(|| panic!("no error line from the world:\n{log}"));
    assert!(
        error.contains("join timeout") && error.contains("no hello from pursuer_3"),
        "the error does not name the missing pursuer: {error}"
    );
    for other in [
        "organizer",
        "pursuer_0",
        "pursuer_2",
        "pursuer_4",
        "evader_1",
    ] {
        assert!(
            !error.contains(other),
            "the error names {other}, which did join: {error}"
        );
    }
    assert!(
        !result_file.exists(),
        "a result was written for an episode that never ran"
    );
    // The others waited for a first state as long as their join timeout allows, then left.
    for (name, status) in f.wait_all(Duration::from_secs(60)) {
        if name == "world" {
            continue;
        }
        assert_eq!(status.code(), Some(1), "{name}: {status}\n{}", f.context());
        assert!(
            f.log(&name)
                .contains("no world state within 5 s (join timeout)"),
            "{name} did not give the reason:\n{}",
            f.log(&name)
        );
    }
    assert_no_orphans(&f);
    let ns = f.ns.name().to_string();
    drop(f);
    assert!(!netns_exists(&ns), "namespace {ns} was not removed");
}

/// Where the kill tests stop the victim.
const KILL_AT: u64 = 5;
/// The world's per-tick deadline in the kill tests: every tick without the victim's move
/// waits this long.
const KILL_DEADLINE_MS: u64 = 400;

/// A run of the small scenario (capped at `max_iterations`, so it ends in bounded time
/// whatever the dead agent blocks) in which `victim` is killed with SIGKILL at tick
/// [`KILL_AT`]. Its moves go through an rclpy gate that keeps back everything from that tick on
/// and tells the test when the run is there, so the kill lands mid-episode however fast the
/// machine is. Returns the fleet after every process ended, and the result file's JSON.
fn run_with_kill(tag: &str, victim: &str, max_iterations: u64) -> (Fleet, serde_json::Value) {
    let mut f = Fleet::new(tag);
    let scenario = small_with_cap(&f.dir, max_iterations);
    let episode = Episode::new(&scenario, Case::SofmAgrmf, 3);
    let result_file = f.path("result.json");
    let held_file = f.path("held");
    let held_moves = "/held/moves";
    // The gate first, so it is matched when the victim's first move goes out.
    f.python(
        "gate",
        "relay.py",
        &[
            "--from",
            held_moves,
            "--to",
            "/pursuit/moves",
            "--type",
            "Move",
            "--hold-from-tick",
            &KILL_AT.to_string(),
            "--held-file",
            held_file.to_str().unwrap(),
            "--until-finished",
            "/pursuit/world_state",
            "--timeout",
            "300",
        ]
        .map(String::from),
    );
    let ros_args = |name: &str| {
        if name == victim {
            vec![
                "--ros-args".to_string(),
                "-r".to_string(),
                format!("pursuit/moves:={held_moves}"),
            ]
        } else {
            Vec::new()
        }
    };
    let deadline = KILL_DEADLINE_MS.to_string();
    start_nodes(
        &mut f,
        &episode,
        &["--deadline-ms", &deadline, "--join-timeout-s", "60"],
        &["--result".to_string(), result_file.display().to_string()],
        &[],
        &ros_args,
    );
    f.wait_for_file(&held_file, "gate", Duration::from_secs(90));
    assert!(
        f.status("world").is_none(),
        "the episode ended before tick {KILL_AT}\n{}",
        f.context()
    );
    f.kill9(victim);
    let killed = f.wait(victim, Duration::from_secs(10));
    assert_eq!(killed.code(), None, "{victim} was not killed: {killed}");

    let world = f.wait("world", Duration::from_secs(240));
    assert!(world.success(), "world: {world}\n{}", f.context());
    for (name, status) in f.wait_all(Duration::from_secs(60)) {
        if name == victim {
            continue;
        }
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);
    let result = read_json(&result_file);
    (f, result)
}

/// An evader killed at tick 5: the world steps at each deadline without it, the episode still
/// ends, the result counts the missed moves, every other process exits and the namespace goes.
#[test]
fn an_agent_killed_mid_run_is_outlived_and_counted() {
    if !ros_tests_enabled("protocol_faults::an_agent_killed_mid_run") {
        return;
    }
    let victim = "evader_1";
    // At most 60 ticks at the deadline even if the dead evader were never caught.
    let (f, result) = run_with_kill("faults-kill", victim, 60);
    let missed = result["missed_moves"].as_u64().unwrap_or(0);
    assert!(missed > 0, "no missed moves counted: {result}");
    let wanted = format!("no move after {KILL_DEADLINE_MS} ms from {victim}");
    assert!(
        f.log("world").lines().any(|l| l.contains(&wanted)),
        "the world did not log the missing evader:\n{}",
        f.log("world")
    );
    let ns = f.ns.name().to_string();
    drop(f);
    assert!(!netns_exists(&ns), "namespace {ns} was not removed");
}

/// A pursuer killed mid-run: the organizer forms each later round without it once its
/// response is overdue (half the tick deadline), so the others keep moving and only the dead
/// pursuer's moves are missed, at most one per tick.
#[test]
fn a_dead_pursuer_does_not_stall_the_others() {
    if !ros_tests_enabled("protocol_faults::a_dead_pursuer_does_not_stall_the_others") {
        return;
    }
    let (f, result) = run_with_kill("faults-kill-pursuer", "pursuer_2", 30);
    let iterations = result["iterations"].as_u64().unwrap_or(0);
    let missed = result["missed_moves"].as_u64().unwrap_or(0);
    assert!(
        missed <= iterations,
        "{missed} missed moves in {iterations} ticks: the other pursuers stopped too ({result})\n{}",
        f.context()
    );
}

/// A WorldState that does not fit the scenario but says `finished`: every agent node has its
/// machine check the state before it ends on it, so the state is rejected like the same state
/// with `finished = false` and the episode is unchanged.
#[test]
fn a_malformed_finished_state_is_rejected() {
    if !ros_tests_enabled("protocol_faults::a_malformed_finished_state_is_rejected") {
        return;
    }
    // Six slow ticks: the faults land at tick 3, before the end.
    let dir = system_tests::Scratch::new("faults-finished-scenario");
    let episode = Episode::new(&small_with_cap(&dir, 6), Case::SofmAgrmf, 3);
    let (expected, _) = episode.in_process();
    let (f, result) = run_with_injection("faults-finished", &episode, 1_000, &["--finished"]);
    assert_eq!(
        result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "a malformed finished state changed the episode: {result}\n{}",
        f.context()
    );
    assert_same_result(&result, &expected.result, &episode.scenario);
}

/// A raw DDS peer's samples that do not decode (truncated CDR on the world's moves topic):
/// the world counts every one under "malformed", logs them at most a line a second (not one
/// per sample) with the totals at the end, and the episode is the in-process one.
#[test]
fn undecodable_samples_are_counted_and_logged_at_a_limited_rate() {
    if !ros_tests_enabled("protocol_faults::undecodable_samples") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, _) = episode.in_process();
    let mut f = Fleet::new("faults-malformed");
    let result_file = f.path("result.json");
    let world_extra = [
        "--result".to_string(),
        result_file.display().to_string(),
        "--tick-period-ms".to_string(),
        "200".to_string(),
    ];
    start_nodes(&mut f, &episode, &[], &world_extra, &[], &no_ros_args);
    f.python(
        "malformed",
        "malformed.py",
        &["--count", "1000"].map(String::from),
    );
    let status = f.wait("malformed", Duration::from_secs(120));
    let report = f.out_json("malformed");
    assert!(
        status.success() && report["ok"] == true,
        "malformed.py: {report:#}\n{}",
        f.context()
    );
    for (name, status) in f.wait_all(Duration::from_secs(150)) {
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);
    let result = read_json(&result_file);
    assert_eq!(
        result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "undecodable samples changed the episode: {result}\n{}",
        f.context()
    );
    let log = f.log("world");
    let lines = log
        .lines()
        .filter(|l| l.contains("a sample on pursuit/moves rejected: malformed (not decodable)"))
        .count();
    // The samples arrive within a second or two: a line for the first, at most one a second
    // after it.
    assert!(
        (1..=5).contains(&lines),
        "{lines} lines for the malformed samples:\n{log}"
    );
    let totals = log
        .lines()
        .find(|l| l.contains("rejected samples: "))
        .unwrap_or_else(|| panic!("no totals line:\n{log}"));
    assert!(totals.contains("malformed (not decodable)"), "{totals}");
    let counted: u64 = totals
        .split("rejected samples: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    // Reliable moves: each sample reaches the world's reader (a keep-last history may drop
    // a few under the burst; most must be counted).
    assert!(counted >= 500, "only {counted} counted: {totals}");
}
