//! The world's checkpoint and resume (issue 11) on the in-memory pump: the world killed
//! mid-episode and started again from its last checkpoint, on a participant of its own, ends
//! the episode in the uninterrupted run's trajectory, with the same trace (no tick missing,
//! none twice) and every agent finished. The network-namespace test
//! `tests/tests/checkpoint.rs` does the same over DDS with `kill -9`.

use experiments::episode::{drivers_of_plan, virtual_limit};
use experiments::network::{Conditions, Network, NetworkRun, Role};
use std::path::Path;
use std::time::{Duration, Instant};
use world::driver::{Driver, Timeouts, WorldConfig, WorldDriver};
use world::plan::RunPlan;
use world::{Case, Scenario};

fn scenario(file: &str, case: Case, seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file);
    let mut s = Scenario::load(&path).expect("scenario");
    s.organizer.case = case;
    s.seed = seed;
    s
}

/// The in-memory runner's world configuration (experiments::episode::drivers_of_plan), with
/// a checkpoint per tick.
fn config() -> WorldConfig {
    let mut config = WorldConfig::new(Timeouts::DEFAULT);
    config.progress_every = 0;
    config.layout = "memory".to_string();
    config.processes = 1;
    config.checkpoints = true;
    config
}

/// The in-memory runner's nodes, the world writing checkpoints.
fn network_of_plan<'a>(plan: &RunPlan, conditions: Conditions, start: Instant) -> Network<'a> {
    let mut net = Network::new(start, conditions);
    let world = WorldDriver::new(plan.clone(), config(), start, start);
    net.add(Role::World, Box::new(world));
    for (role, driver) in drivers_of_plan(plan, start).into_iter().skip(1) {
        net.add(role, driver);
    }
    net
}

/// The world restarted `delay` after its crash, from its last checkpoint.
fn restarted<'a>(net: &mut Network<'a>, plan: &'a RunPlan, delay: Duration) {
    net.restart("world", delay, move |bytes, now| -> Box<dyn Driver> {
        Box::new(WorldDriver::resume(plan.clone(), config(), bytes, now, now).expect("resumes"))
    });
}

/// One run of `plan`; `kill` crashes the world at that tick's state and restarts it 1.5 s
/// later (past the agents' silence before they believe a resumed world). Returns the run and
/// its trace.
fn run(plan: &RunPlan, conditions: Conditions, kill: Option<u64>) -> (NetworkRun, Vec<u8>) {
    let mut trace = Vec::new();
    let limit = virtual_limit(plan.base()) * (plan.len() + 1);
    let run = {
        let mut net = network_of_plan(plan, conditions, Instant::now());
        net.trace(&mut trace);
        if let Some(tick) = kill {
            net.crash_at_tick("world", tick);
            restarted(&mut net, plan, Duration::from_millis(1500));
        }
        net.run(limit).expect("the trace is a Vec")
    };
    (run, trace)
}

fn hashes(run: &NetworkRun) -> Vec<(u32, String)> {
    run.reports
        .iter()
        .map(|r| (r.episode, r.result.trajectory_hash.clone()))
        .collect()
}

fn every_agent_finished(run: &NetworkRun) {
    for (name, ending) in &run.endings {
        // The world that was killed has no ending; its successor has.
        if name != "world" {
            assert!(
                matches!(ending, Some(world::driver::Ending::Finished)),
                "{name}: {ending:?}"
            );
        }
    }
    let worlds: Vec<_> = run.endings.iter().filter(|(n, _)| n == "world").collect();
    assert!(
        worlds.iter().any(|(_, e)| e.is_some()),
        "the resumed world finished"
    );
}

/// The paper's episode (seed 1, 42 ticks, a round every few ticks) killed at several ticks:
/// at its start, on a tick that opens a round, late.
#[test]
fn the_paper_episode_resumed_from_a_checkpoint_keeps_its_trajectory_and_trace() {
    let mut s = Scenario::paper();
    s.seed = 1;
    let plan = RunPlan::single(s);
    let (want, want_trace) = run(&plan, Conditions::PERFECT, None);
    assert!(
        hashes(&want)[0].1.starts_with("68e8fa76"),
        "{:?}",
        hashes(&want)
    );
    for tick in [1, 5, 17, 40] {
        let (got, trace) = run(&plan, Conditions::PERFECT, Some(tick));
        assert_eq!(hashes(&got), hashes(&want), "killed at tick {tick}");
        assert_eq!(
            String::from_utf8(trace).unwrap(),
            String::from_utf8(want_trace.clone()).unwrap(),
            "killed at tick {tick}: the trace"
        );
        every_agent_finished(&got);
        assert!(got.logs.iter().any(|l| l.node == "world"
            && l.text.contains(&format!(
                "resumed from a checkpoint: run id 0, episode 1 of 1, tick {tick}"
            ))));
        // Every agent re-bound the world once, and believed nothing else.
        let rebound = got
            .logs
            .iter()
            .filter(|l| l.text.contains("the world resumed at tick"))
            .count();
        assert_eq!(rebound, 1 + 33 + 9, "killed at tick {tick}");
        assert!(
            !got.logs.iter().any(|l| l.text.contains("rejected:")),
            "killed at tick {tick}: {:?}",
            got.logs
                .iter()
                .filter(|l| l.text.contains("rejected:"))
                .take(5)
                .collect::<Vec<_>>()
        );
        let result = &got.report().unwrap().result;
        assert_eq!(result, &want.report().unwrap().result, "the whole result");
    }
}

/// On a lossy, duplicating, reordering network, and in a run of several episodes killed in
/// a later one: the same trajectories.
#[test]
fn a_run_of_episodes_on_a_rough_network_resumes_in_its_later_episode() {
    let base = scenario("scenarios/small.toml", Case::Agrmf, 5);
    let plan = RunPlan::new(base, vec![Case::Agrmf, Case::SofmAgrmf], 2).unwrap();
    let rough = Conditions {
        loss: 0.02,
        duplicate: 0.05,
        latency: Duration::from_micros(300),
        jitter: Duration::from_millis(3),
        repair: Duration::from_millis(40),
        seed: 11,
    };
    let (want, _) = run(&plan, Conditions::PERFECT, None);
    assert_eq!(want.reports.len(), 4);
    // Tick 3 comes in every episode: the crash is at the first episode's, and, on the
    // second attempt, by time, in a later one.
    let (got, _) = run(&plan, rough, Some(3));
    assert_eq!(hashes(&got), hashes(&want));
    every_agent_finished(&got);
    let mut net = network_of_plan(&plan, rough, Instant::now());
    // Mid-run by time (the perfect run takes no virtual time, so the point is taken from
    // the rough run's own pace).
    let at = got.elapsed / 2;
    net.crash("world", at);
    restarted(&mut net, &plan, Duration::from_millis(1500));
    let late = net
        .run(virtual_limit(plan.base()) * (plan.len() + 1))
        .unwrap();
    assert_eq!(hashes(&late), hashes(&want));
    every_agent_finished(&late);
}

/// A paced run killed by time, mid-episode.
#[test]
fn a_paced_run_killed_by_time_resumes() {
    let mut s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    s.world.tick_period_ms = 100;
    let plan = RunPlan::single(s);
    let (want, want_trace) = run(&plan, Conditions::PERFECT, None);
    let mut trace = Vec::new();
    let got = {
        let mut net = network_of_plan(&plan, Conditions::PERFECT, Instant::now());
        net.trace(&mut trace);
        net.crash("world", want.elapsed / 2 + Duration::from_millis(30));
        restarted(&mut net, &plan, Duration::from_millis(1500));
        net.run(virtual_limit(plan.base()) * 2).unwrap()
    };
    assert_eq!(hashes(&got), hashes(&want));
    assert_eq!(trace, want_trace);
    every_agent_finished(&got);
}

/// A checkpoint of another run plan, or a damaged one, is refused with its reason.
#[test]
fn a_foreign_or_damaged_checkpoint_is_refused() {
    let s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    let plan = RunPlan::single(s.clone());
    let mut saved = None;
    {
        let mut net = network_of_plan(&plan, Conditions::PERFECT, Instant::now());
        net.crash_at_tick("world", 4);
        net.restart("world", Duration::ZERO, |bytes, now| -> Box<dyn Driver> {
            saved = Some(bytes.to_vec());
            Box::new(WorldDriver::resume(plan.clone(), config(), bytes, now, now).unwrap())
        });
        net.run(virtual_limit(&s)).unwrap();
    }
    let bytes = saved.expect("a checkpoint was written");
    let now = Instant::now();
    let mut other = s.clone();
    other.seed = 4;
    let refuse =
        |plan: &RunPlan, b: &[u8]| match WorldDriver::resume(plan.clone(), config(), b, now, now) {
            Ok(_) => panic!("resumed"),
            Err(e) => e,
        };
    assert!(refuse(&RunPlan::single(other), &bytes).contains("another scenario"));
    let mut cut = bytes.clone();
    cut.truncate(bytes.len() / 2);
    assert!(refuse(&plan, &cut).contains("corrupt"));
    assert!(refuse(&plan, b"{}").contains("not a world checkpoint"));
}
