//! The world's checkpoint and resume over DDS (issue 11), in a network namespace: the world of
//! a paced run killed with SIGKILL mid-episode and started again with `--resume` on its
//! checkpoint ends the episode in the in-process trajectory, with the in-process trace (no
//! tick missing, none twice); a damaged checkpoint is refused with one line and exit 2.

mod common;

use common::{assert_no_orphans, start_nodes, Episode, Fleet};
use std::time::{Duration, Instant};
use system_tests::{assert_same_result, read_json, ros_tests_enabled};
use world::Case;

fn no_ros_args(_: &str) -> Vec<String> {
    Vec::new()
}

/// Waits until the trace file has `lines` lines (the world flushes it with each checkpoint).
fn wait_for_trace_lines(f: &mut Fleet, path: &std::path::Path, lines: usize) {
    let start = Instant::now();
    loop {
        let n = std::fs::read_to_string(path).map_or(0, |t| t.lines().count());
        if n >= lines {
            return;
        }
        assert!(
            f.status("world").is_none(),
            "the world ended before tick {lines}\n{}",
            f.context()
        );
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the trace did not reach {lines} lines\n{}",
            f.context()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_world_killed_mid_episode_resumes_from_its_checkpoint() {
    if !ros_tests_enabled("checkpoint::a_world_killed_mid_episode_resumes") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, expected_trace) = episode.in_process();
    assert!(expected.result.iterations > 10, "a long enough episode");
    let mut f = Fleet::new("checkpoint-kill");
    let result_file = f.path("result.json");
    let trace_file = f.path("trace.jsonl");
    let checkpoint = f.path("world.checkpoint");
    let world_extra = |resume: bool| {
        let mut a: Vec<String> = [
            "--result",
            result_file.to_str().unwrap(),
            "--trace",
            trace_file.to_str().unwrap(),
            "--tick-period-ms",
            "150",
        ]
        .map(String::from)
        .to_vec();
        a.push(if resume { "--resume" } else { "--checkpoint" }.to_string());
        a.push(checkpoint.display().to_string());
        a
    };
    start_nodes(
        &mut f,
        &episode,
        &[],
        &world_extra(false),
        &[],
        &no_ros_args,
    );
    // Header and ticks 0..=5 traced: the world is at tick 6.
    wait_for_trace_lines(&mut f, &trace_file, 7);
    f.kill9("world");
    let killed = f.wait("world", Duration::from_secs(10));
    assert_eq!(killed.code(), None, "the world was not killed: {killed}");
    let mut args = episode.args(&[]);
    args.extend(world_extra(true));
    f.node("world_resumed", "world", &args);
    let resumed = f.wait("world_resumed", Duration::from_secs(180));
    assert!(
        resumed.success(),
        "resumed world: {resumed}\n{}",
        f.context()
    );
    for (name, status) in f.wait_all(Duration::from_secs(60)) {
        if name != "world" {
            assert!(status.success(), "{name} exited {status}\n{}", f.context());
        }
    }
    assert_no_orphans(&f);
    let result = read_json(&result_file);
    assert_eq!(
        result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "the resumed run left the trajectory: {result}\n{}",
        f.context()
    );
    assert_same_result(&result, &expected.result, &episode.scenario);
    let trace = common::read_jsonl(&trace_file);
    assert_eq!(trace, expected_trace, "the trace has a gap or a duplicate");
    let log = f.log("world_resumed");
    assert!(
        log.contains("resumed from a checkpoint"),
        "the resumed world's log:\n{log}"
    );
    for node in ["organizer", "pursuer_0", "evader_1"] {
        assert!(
            f.log(node).contains("the world resumed at tick"),
            "{node} did not re-bind the resumed world:\n{}",
            f.log(node)
        );
    }
}

/// A damaged checkpoint (a foreign one: experiments/tests/checkpoint.rs): one line naming the fault, exit 2,
/// before any DDS.
#[test]
fn a_damaged_checkpoint_is_refused() {
    if !ros_tests_enabled("checkpoint::a_damaged_checkpoint_is_refused") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let mut f = Fleet::new("checkpoint-refused");
    let bad = f.path("bad.checkpoint");
    std::fs::write(&bad, "pursuit-world-checkpoint 1 00\n{}\n").unwrap();
    let mut args = episode.args(&[]);
    args.extend(["--resume".to_string(), bad.display().to_string()]);
    f.node("world", "world", &args);
    let status = f.wait("world", Duration::from_secs(30));
    assert_eq!(status.code(), Some(2), "{}", f.context());
    let log = f.log("world");
    let errors: Vec<&str> = log.lines().filter(|l| l.starts_with("world: ")).collect();
    assert_eq!(errors.len(), 1, "{log}");
    assert!(
        errors[0].contains("corrupt checkpoint"),
        "the line does not say why: {log}"
    );
}
