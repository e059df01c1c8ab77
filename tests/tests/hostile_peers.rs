//! Hostile peers over real DDS (issue 11's list, docs/RELIABILITY.md "Hostile peers"): each
//! attack of `tests/ros/hostile.py`, an rclpy stranger in the run's namespace that copies the
//! run id from what it hears, lands in the middle of a paced run of the small scenario (each
//! on a fresh run in its own network namespace). The run must end as the in-process run does
//! (trajectory hash and result), every node must finish, and the node the attack was aimed at
//! must have counted and logged the rejection. The in-memory twin, `experiments/tests/
//! hostile.rs`, covers the same attacks without root in milliseconds.

mod common;

use common::{agent_names, assert_no_orphans, start_nodes, Episode, Fleet};
use std::time::Duration;
use system_tests::{assert_same_result, read_json, ros_tests_enabled};
use world::driver::reason;
use world::Case;

/// The attack lands on this tick or later, once the peer's writers have matched every
/// reader; at [`TICK_MS`] a tick the episode (32 ticks) lasts about 10 s, so it lands mid-run.
const AT_TICK: &str = "5";
const TICK_MS: &str = "300";

/// Each attack, and the (node, reason) lines it must leave.
const ATTACKS: &[(&str, &[(&str, &str)])] = &[
    ("inquiry_future", &[("pursuer_0", reason::NOT_BOUND)]),
    (
        "assignment_future",
        &[
            ("world", reason::NOT_BOUND),
            ("pursuer_1", reason::NOT_BOUND),
        ],
    ),
    ("assignment_flex", &[("world", reason::NOT_BOUND)]),
    ("state_future", &[("pursuer_2", reason::NOT_BOUND)]),
    (
        "state_finished",
        &[
            ("organizer", reason::NOT_BOUND),
            ("evader_0", reason::NOT_BOUND),
        ],
    ),
    ("state_teleport", &[("pursuer_3", reason::NOT_BOUND)]),
    (
        "result_forged",
        &[
            ("organizer", reason::NOT_BOUND),
            ("pursuer_4", reason::NOT_BOUND),
        ],
    ),
    // Refused before the world's first state, or after it as not the world's, whichever
    // comes first: when DDS hands a node the sample depends on discovery.
    (
        "result_stale",
        &[
            ("organizer", "result 1 for world rejected: "),
            ("evader_1", "result 1 for world rejected: "),
        ],
    ),
    ("moves_impersonate", &[("world", reason::NOT_BOUND)]),
    ("responses_impersonate", &[("organizer", reason::NOT_BOUND)]),
    ("moves_flood", &[("world", reason::NOT_BOUND)]),
];

fn no_ros_args(_: &str) -> Vec<String> {
    Vec::new()
}

fn attack(name: &str, episode: &Episode, expected: &world::EpisodeResult, lines: &[(&str, &str)]) {
    let mut f = Fleet::new(&format!("hostile-{name}"));
    let result_file = f.path("result.json");
    let s = &episode.scenario;
    let hostile_args = vec![
        "--attack".to_string(),
        name.to_string(),
        "--pursuers".to_string(),
        s.agents.pursuers.to_string(),
        "--evaders".to_string(),
        s.agents.evaders.to_string(),
        "--at-tick".to_string(),
        AT_TICK.to_string(),
        "--settle".to_string(),
        "1.5".to_string(),
    ];
    let stale = name == "result_stale";
    if stale {
        // On offer before any node of the run exists, as an earlier run's would be.
        f.python("hostile", "hostile.py", &hostile_args);
        std::thread::sleep(Duration::from_secs(1));
    }
    let world_extra = [
        "--result".to_string(),
        result_file.display().to_string(),
        "--tick-period-ms".to_string(),
        TICK_MS.to_string(),
    ];
    start_nodes(&mut f, episode, &[], &world_extra, &[], &no_ros_args);
    // A peer that starts before the nodes is matched by their readers only at its next
    // periodic announcement (seconds later), so the others start after them.
    if !stale {
        f.python("hostile", "hostile.py", &hostile_args);
    }
    let world = f.wait("world", Duration::from_secs(150));
    assert!(
        world.success(),
        "{name}: world failed: {world}\n{}",
        f.context()
    );
    let mut names = vec!["organizer".to_string()];
    names.extend(agent_names(episode));
    for n in &names {
        let status = f.wait(n, Duration::from_secs(60));
        assert!(
            status.success(),
            "{name}: {n} exited {status}\n{}",
            f.context()
        );
    }
    if stale {
        f.kill9("hostile");
        // Reaped before the namespace is checked for orphans (SIGKILL is not instant on a
        // loaded machine).
        f.wait("hostile", Duration::from_secs(10));
    } else {
        let status = f.wait("hostile", Duration::from_secs(120));
        let report = f.out_json("hostile");
        assert!(
            status.success() && report["ok"] == true && report["sent"].as_u64() > Some(0),
            "{name}: hostile.py: {report:#}\n{}",
            f.context()
        );
    }
    let result = read_json(&result_file);
    assert_eq!(
        result["trajectory_hash"],
        expected.trajectory_hash.as_str(),
        "{name} changed the episode: {result}\n{}",
        f.context()
    );
    assert_same_result(&result, expected, &episode.scenario);
    for (node, why) in lines {
        let log = f.log(node);
        assert!(
            log.lines().any(|l| l.contains(why)),
            "{name}: {node} logged no `{why}`:\n{log}"
        );
        assert!(
            log.contains("rejected samples: "),
            "{name}: {node} gave no totals:\n{log}"
        );
    }
    assert_no_orphans(&f);
}

#[test]
fn no_attack_of_a_stranger_changes_the_run() {
    if !ros_tests_enabled("hostile_peers::no_attack_of_a_stranger_changes_the_run") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, _) = episode.in_process();
    let only = std::env::var("PURSUIT_HOSTILE_ONLY").ok();
    for (name, lines) in ATTACKS {
        if only.as_deref().is_some_and(|o| o != *name) {
            continue;
        }
        attack(name, &episode, &expected.result, lines);
    }
}
