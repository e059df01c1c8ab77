//! The timed protocol (the drivers' joins, re-sends, deadlines and endings) on the in-memory
//! pump, in milliseconds and without root: lossy, duplicating and reordering networks must
//! end in the trajectory of the perfect one; a crashed agent is outlived; a node that never
//! joins is named. The network-namespace tests in `tests/` remain the end-to-end proof over
//! DDS.

use experiments::episode::{network_of, network_of_plan, run_episode, virtual_limit};
use experiments::network::{Conditions, NetworkRun};
use std::path::Path;
use std::time::{Duration, Instant};
use world::driver::{Ending, Level};
use world::plan::RunPlan;
use world::{Case, Scenario};

fn scenario(file: &str, case: Case, seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file);
    let mut s = Scenario::load(&path).expect("scenario");
    s.organizer.case = case;
    s.seed = seed;
    s
}

fn run(s: &Scenario, conditions: Conditions) -> NetworkRun {
    network_of(s, conditions, Instant::now())
        .run(virtual_limit(s))
        .expect("no trace to fail")
}

fn hash(run: &NetworkRun) -> &str {
    &run.report()
        .expect("the world finished")
        .result
        .trajectory_hash
}

fn every_agent_finished(run: &NetworkRun) {
    for (name, ending) in &run.endings {
        assert!(
            matches!(ending, Some(Ending::Finished)),
            "{name} ended {ending:?}"
        );
    }
}

#[test]
fn the_perfect_network_is_the_in_process_run() {
    let s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    let net = run(&s, Conditions::PERFECT);
    assert_eq!(
        hash(&net),
        run_episode(&s, None).unwrap().result.trajectory_hash
    );
    assert_eq!(net.logs_at(Level::Warn).count(), 0);
    assert_eq!(net.traffic.lost + net.traffic.duplicated, 0);
    every_agent_finished(&net);
}

/// The namespace test's small episode with three deliveries in a hundred lost.
#[test]
fn small_episode_survives_loss_with_the_same_trajectory() {
    let s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    let want = run(&s, Conditions::PERFECT);
    let lossy = run(&s, Conditions::lossy(0.03, 7));
    assert!(lossy.traffic.lost > 0, "{:?}", lossy.traffic);
    assert_eq!(hash(&lossy), hash(&want));
    let missed = lossy.report().unwrap().result.missed_moves;
    assert_eq!(missed, 0, "no move may miss its deadline");
    every_agent_finished(&lossy);
}

/// The namespace test's paper episode (44 nodes) with one delivery in a hundred lost.
#[test]
fn paper_episode_survives_loss_with_the_same_trajectory() {
    let s = scenario("scenarios/paper.toml", Case::SofmAgrmf, 1);
    let want = run(&s, Conditions::PERFECT);
    let lossy = run(&s, Conditions::lossy(0.01, 1));
    assert!(lossy.traffic.lost > 0);
    assert_eq!(hash(&lossy), hash(&want));
    every_agent_finished(&lossy);
}

/// Late, doubled and reordered deliveries, on every case and several seeds.
#[test]
fn delay_duplication_and_reordering_change_nothing() {
    let conditions = |seed| Conditions {
        loss: 0.02,
        duplicate: 0.05,
        latency: Duration::from_micros(300),
        jitter: Duration::from_millis(3),
        repair: Duration::from_millis(40),
        seed,
    };
    for case in Case::ALL {
        for seed in 1..=3 {
            let s = scenario("scenarios/small.toml", case, seed);
            let want = run(&s, Conditions::PERFECT);
            let rough = run(&s, conditions(seed * 31));
            assert!(rough.traffic.duplicated > 0);
            assert_eq!(hash(&rough), hash(&want), "{case} seed {seed}");
            let (a, b) = (
                &rough.report().unwrap().result,
                &want.report().unwrap().result,
            );
            assert_eq!(a.flexibility, b.flexibility, "{case} seed {seed}");
            assert_eq!(a.rounds, b.rounds, "{case} seed {seed}");
            every_agent_finished(&rough);
        }
    }
}

/// A pursuer killed mid-run: the world waits one deadline per tick for it, then plays on with
/// the pursuer standing still; everyone else finishes.
#[test]
fn a_crashed_pursuer_is_outlived_and_counted() {
    let mut s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    s.world.max_iterations = 40;
    let mut net = network_of(&s, Conditions::PERFECT, Instant::now());
    net.crash_at_tick("pursuer_1", 10);
    let run = net.run(virtual_limit(&s)).unwrap();
    let result = &run.report().expect("the world finished").result;
    assert!(result.missed_moves > 0);
    assert!(run.logs_at(Level::Warn).any(|l| l.node == "world"
        && l.text.contains("no move after")
        && l.text.contains("pursuer_1")));
    for (name, ending) in &run.endings {
        if name != "pursuer_1" {
            assert!(ending.is_some(), "{name} did not finish");
        }
    }
}

/// A node that never says hello fails the start with its name, after the join timeout.
#[test]
fn a_node_that_never_joins_is_named() {
    let s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    let mut net = network_of(&s, Conditions::PERFECT, Instant::now());
    net.crash("evader_1", Duration::ZERO);
    let run = net.run(virtual_limit(&s)).unwrap();
    assert!(run.report().is_none());
    let world = run.endings.iter().find(|(n, _)| n == "world").unwrap();
    match &world.1 {
        Some(Ending::Failed(why)) => {
            assert!(
                why.contains("join timeout") && why.contains("evader_1"),
                "{why}"
            )
        }
        other => panic!("the world ended {other:?}"),
    }
    // The agents give up too, after their own join timeout.
    assert!(run
        .endings
        .iter()
        .filter(|(n, _)| n != "evader_1")
        .all(|(_, e)| matches!(e, Some(Ending::Failed(_)))));
}

/// A lost result or final state leaves no agent waiting forever: the final state is repeated
/// and the result is reliable.
#[test]
fn every_node_ends_under_heavy_loss() {
    let s = scenario("scenarios/small.toml", Case::Agrmf, 5);
    let want = run(&s, Conditions::PERFECT);
    let lossy = run(&s, Conditions::lossy(0.2, 5));
    assert_eq!(hash(&lossy), hash(&want));
    every_agent_finished(&lossy);
}

/// The paper's experiment on one set of nodes: the episodes of two cases in turn, every one
/// the in-process episode of its case and seed, also when the network loses, doubles and
/// reorders (the late messages of an episode that ended must not leak into the next).
#[test]
fn a_run_of_episodes_plays_each_as_if_alone() {
    let base = scenario("scenarios/small.toml", Case::Agrmf, 5);
    let plan = RunPlan::new(base.clone(), vec![Case::Agrmf, Case::SofmAgrmf], 3).unwrap();
    let want: Vec<(u32, String)> = (0..plan.len())
        .map(|k| {
            let alone = run_episode(&plan.scenario(k), None).unwrap();
            (k, alone.result.trajectory_hash)
        })
        .collect();
    let rough = Conditions {
        loss: 0.02,
        duplicate: 0.05,
        latency: Duration::from_micros(300),
        jitter: Duration::from_millis(3),
        repair: Duration::from_millis(40),
        seed: 11,
    };
    for conditions in [Conditions::PERFECT, Conditions::lossy(0.03, 7), rough] {
        let run = network_of_plan(&plan, conditions, Instant::now())
            .run(virtual_limit(&base) * plan.len())
            .unwrap();
        let got: Vec<(u32, String)> = run
            .reports
            .iter()
            .map(|r| (r.episode, r.result.trajectory_hash.clone()))
            .collect();
        assert_eq!(got, want, "{conditions:?}");
        for (k, r) in run.reports.iter().enumerate() {
            let s = plan.scenario(k as u32);
            assert_eq!(
                (r.result.case.as_str(), r.result.seed),
                (s.organizer.case.name(), s.seed)
            );
        }
        every_agent_finished(&run);
        if conditions == Conditions::PERFECT {
            assert_eq!(run.logs_at(Level::Warn).count(), 0);
        }
    }
}

/// A paced run (`world.tick_period_ms`) takes a period of (virtual) time per tick and is the
/// same episode.
#[test]
fn a_paced_run_is_slower_and_the_same() {
    let s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    let fast = run(&s, Conditions::PERFECT);
    let mut paced = s.clone();
    paced.world.tick_period_ms = 100;
    let slow = run(&paced, Conditions::PERFECT);
    assert_eq!(hash(&slow), hash(&fast));
    let ticks = slow.report().unwrap().result.iterations as u32;
    assert!(fast.elapsed < slow.elapsed);
    assert!(
        slow.elapsed >= Duration::from_millis(100) * ticks,
        "{ticks} ticks in {:?}",
        slow.elapsed
    );
}
