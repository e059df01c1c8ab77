//! The world's checkpoint and resume over DDS (issue 11), in a network namespace: the world of
//! a paced run killed with SIGKILL mid-episode and started again with `--resume` on its
//! checkpoint ends the episode in the in-process trajectory, with the in-process trace (no
//! tick missing, none twice), in a run of one episode and in the second of a run of two; a
//! damaged checkpoint is refused with one line and exit 2.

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

/// What a run killed and resumed left: its result file and trace, and the fleet (for the
/// logs).
struct Resumed {
    fleet: Fleet,
    result: serde_json::Value,
    trace: Vec<serde_json::Value>,
}

/// A paced run of `episode` (with `common` flags for every node) whose world is killed with
/// SIGKILL once the trace has `kill_at` lines, then started again with `--resume` on its
/// checkpoint; every node must finish.
fn killed_and_resumed(tag: &str, episode: &Episode, common: &[&str], kill_at: usize) -> Resumed {
    let mut f = Fleet::new(tag);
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
        episode,
        common,
        &world_extra(false),
        &[],
        &no_ros_args,
    );
    wait_for_trace_lines(&mut f, &trace_file, kill_at);
    f.kill9("world");
    let killed = f.wait("world", Duration::from_secs(10));
    assert_eq!(killed.code(), None, "the world was not killed: {killed}");
    let mut args = episode.args(common);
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
    Resumed {
        result: read_json(&result_file),
        trace: common::read_jsonl(&trace_file),
        fleet: f,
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
    // Header and ticks 0..=5 traced: the world is at tick 6.
    let r = killed_and_resumed("checkpoint-kill", &episode, &[], 7);
    assert_eq!(
        r.result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "the resumed run left the trajectory: {}\n{}",
        r.result,
        r.fleet.context()
    );
    assert_same_result(&r.result, &expected.result, &episode.scenario);
    assert_eq!(
        r.trace, expected_trace,
        "the trace has a gap or a duplicate"
    );
}

/// A run of two episodes (`--episodes 2`) whose world is killed in the second: the resumed
/// world reports the first from its checkpoint and plays the second to its end; the result
/// file is the in-process experiment's, episode for episode, and the trace both episodes',
/// line for line.
#[test]
fn a_world_killed_in_the_second_episode_of_a_run_resumes() {
    if !ros_tests_enabled("checkpoint::a_world_killed_in_the_second_episode") {
        return;
    }
    let first = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let plan = world::plan::RunPlan::new(first.scenario.clone(), vec![Case::SofmAgrmf], 2)
        .expect("two episodes");
    let want = experiments::paper::run_paper(&plan, &|| {}).expect("in-process experiment");
    let mut expected_trace = Vec::new();
    for k in 0..2 {
        let e = Episode {
            scenario: plan.scenario(k),
            ..first.clone()
        };
        expected_trace.extend(e.in_process().1);
    }
    // The first episode's trace, the second's header and its ticks 0..=4: the world is at
    // the second episode's tick 5.
    let first_lines = expected_trace
        .iter()
        .skip(1)
        .position(|l| l["type"] == "episode")
        .expect("two headers")
        + 1;
    let r = killed_and_resumed(
        "checkpoint-kill-episodes",
        &first,
        &["--episodes", "2"],
        first_lines + 6,
    );
    let log = r.fleet.log("world_resumed");
    assert!(
        log.contains("resumed from a checkpoint: run id") && log.contains("episode 2 of 2"),
        "not resumed in the second episode:\n{log}"
    );
    let cases = r.result["cases"].as_array().expect("a paper report");
    assert_eq!(cases.len(), 1, "{}", r.result);
    assert_eq!(
        cases[0]["episodes_detail"],
        serde_json::to_value(&want.cases[0].episodes_detail).unwrap(),
        "{}",
        r.fleet.context()
    );
    assert_eq!(r.result["timing"].as_array().map(Vec::len), Some(2));
    assert_eq!(
        r.trace, expected_trace,
        "the trace has a gap or a duplicate"
    );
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
    std::fs::write(&bad, "pursuit-world-checkpoint 2 00\n00 {}\n").unwrap();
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
