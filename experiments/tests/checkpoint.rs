//! The world's checkpoint and resume (issue 11) on the in-memory pump: the world killed
//! mid-episode and started again from its last checkpoint, on a participant of its own, ends
//! the episode in the uninterrupted run's trajectory, with the same trace (no tick missing,
//! none twice) and every agent finished. The network-namespace test
//! `tests/tests/checkpoint.rs` does the same over DDS with `kill -9`.

use experiments::episode::{drivers_of_plan, network_of_plan_with, virtual_limit, world_config};
use experiments::network::{Conditions, Network, NetworkRun, Role};
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;
use std::time::{Duration, Instant};
use world::driver::checkpoint::{Checkpoint, Persist};
use world::driver::{Driver, Output, Sender, WorldConfig, WorldDriver};
use world::plan::RunPlan;
use world::{Case, Scenario};

fn scenario(file: &str, case: Case, seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file);
    let mut s = Scenario::load(&path).expect("scenario");
    s.organizer.case = case;
    s.seed = seed;
    s
}

/// The in-memory runner's world configuration, with a checkpoint per tick.
fn config() -> WorldConfig {
    let mut config = world_config();
    config.checkpoints = true;
    config
}

/// The in-memory runner's nodes (with the organizers standing by, when the scenario has
/// failover), the world writing checkpoints.
fn network_of_plan<'a>(plan: &RunPlan, conditions: Conditions, start: Instant) -> Network<'a> {
    network_of_plan_with(plan, config(), conditions, start)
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
    let resume =
        |plan: &RunPlan, b: &[u8]| WorldDriver::resume(plan.clone(), config(), b, now, now);
    let refuse = |plan: &RunPlan, b: &[u8]| match resume(plan, b) {
        Ok(_) => panic!("resumed"),
        Err(e) => e,
    };
    assert!(refuse(&RunPlan::single(other), &bytes).contains("another scenario"));
    // A journal cut inside its first record, or with a byte changed, is refused; one whose
    // last record is cut short (the crash came while it was written) opens the tick before.
    let first = bytes.iter().skip(1).position(|&b| b == b'\n').unwrap() + 2;
    assert!(refuse(&plan, &bytes[..first + 10]).contains("corrupt"));
    let mut flipped = bytes.clone();
    flipped[first + 100] ^= 1;
    assert!(refuse(&plan, &flipped).contains("corrupt"));
    let mut world = resume(&plan, &bytes[..bytes.len() - 5]).expect("resumes a tick earlier");
    let logs: Vec<String> = std::iter::from_fn(|| world.poll_output())
        .filter_map(|o| match o {
            world::driver::Output::Log(_, text) => Some(text),
            _ => None,
        })
        .collect();
    assert!(
        logs.iter()
            .any(|l| l.contains("cut short") && l.contains("tick 3 opens again")),
        "{logs:?}"
    );
    assert!(refuse(&plan, b"{}").contains("not a world checkpoint"));
}

/// Organizer failover, then the world killed and resumed, then a second failover: the
/// resumed world goes on with the epoch (epoch 2, not a second epoch 1 that every agent would
/// take for an old one) and the run is the uninterrupted one with the same two failovers,
/// hash and trace.
#[test]
fn a_world_resumed_after_a_failover_goes_on_with_its_epoch() {
    let mut s = scenario("scenarios/small.toml", Case::SofmAgrmf, 3);
    s.organizer.failover_after_ms = 500;
    let plan = RunPlan::single(s);
    // The organizer dies at tick 8 (epoch 1: pursuer 0's standby), the world at tick
    // WORLD_TICK, the organizer of epoch 1 at tick 20 (epoch 2: pursuer 1's).
    const WORLD_TICK: u64 = 14;
    let run = |kill_world: bool| {
        let mut trace = Vec::new();
        let run = {
            let mut net = network_of_plan(&plan, Conditions::PERFECT, Instant::now());
            net.trace(&mut trace);
            net.crash_at_tick("organizer", 8);
            net.crash_at_tick("organizer_standby_0", 20);
            if kill_world {
                net.crash_at_tick("world", WORLD_TICK);
                restarted(&mut net, &plan, Duration::from_millis(1500));
            }
            net.run(virtual_limit(plan.base()) * 2).unwrap()
        };
        (run, String::from_utf8(trace).unwrap())
    };
    let (want, want_trace) = run(false);
    let (got, trace) = run(true);
    let lines = |r: &NetworkRun, node: &str, text: &str| {
        r.logs
            .iter()
            .filter(|l| l.node == node && l.text.contains(text))
            .count()
    };
    for r in [&want, &got] {
        assert!(r.report().unwrap().result.captured_all);
        assert!(r.report().unwrap().result.iterations > 20);
        assert_eq!(lines(r, "world", "epoch 1: pursuer_0 takes its role"), 1);
        assert_eq!(lines(r, "world", "epoch 2: pursuer_1 takes its role"), 1);
        assert_eq!(
            lines(
                r,
                "pursuer_5",
                "epoch 2: the organizer's role is pursuer_1's now"
            ),
            1
        );
    }
    assert_eq!(
        lines(
            &got,
            "world",
            &format!("resumed from a checkpoint: run id 0, episode 1 of 1, tick {WORLD_TICK}, organizer epoch 1 (pursuer_0)")
        ),
        1,
        "{:#?}",
        got.logs.iter().filter(|l| l.node == "world").collect::<Vec<_>>()
    );
    assert_eq!(hashes(&got), hashes(&want));
    assert_eq!(got.report().unwrap().result, want.report().unwrap().result);
    assert_eq!(trace, want_trace);
    for (name, ending) in &got.endings {
        if !["world", "organizer", "organizer_standby_0"].contains(&name.as_str()) {
            assert!(
                matches!(ending, Some(world::driver::Ending::Finished)),
                "{name}: {ending:?}"
            );
        }
    }
}

/// The world, its checkpoint writes kept in order.
struct Counted {
    world: WorldDriver,
    writes: Rc<RefCell<Vec<Persist>>>,
}

impl Driver for Counted {
    fn name(&self) -> &str {
        self.world.name()
    }
    fn endpoints(&self) -> &[world::driver::Endpoint] {
        self.world.endpoints()
    }
    fn handle(&mut self, now: Instant, message: &pursuit_msgs::Message, from: Sender) {
        self.world.handle(now, message, from)
    }
    fn handle_timeout(&mut self, now: Instant) {
        self.world.handle_timeout(now)
    }
    fn poll_output(&mut self) -> Option<Output> {
        let out = self.world.poll_output()?;
        if let Output::Checkpoint(write) = &out {
            self.writes.borrow_mut().push(write.clone());
        }
        Some(out)
    }
    fn poll_timeout(&self) -> Option<Instant> {
        self.world.poll_timeout()
    }
    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str) {
        self.world.reject_malformed(now, topic, error)
    }
}

/// A tick costs what one tick holds: in a long episode of the paper's setup (33 pursuers, 9
/// evaders, the paper-faithful variant, seed 2: well over 100 ticks) the journal starts once, then grows by one record a tick, and the record
/// of tick 100 is no bigger than about that of tick 10, however many moves the episode
/// has gathered; the whole checkpoint of tick 100 would be many times either.
#[test]
fn a_tick_appends_a_record_of_about_the_same_size_however_long_the_episode() {
    let plan = RunPlan::single(scenario(
        "scenarios/paper-faithful.toml",
        Case::SofmAgrmf,
        2,
    ));
    let start = Instant::now();
    let writes = Rc::new(RefCell::new(Vec::new()));
    let mut net = Network::new(start, Conditions::PERFECT);
    let world = WorldDriver::new(plan.clone(), config(), start, start);
    net.add(
        Role::World,
        Box::new(Counted {
            world,
            writes: writes.clone(),
        }),
    );
    for (role, driver) in drivers_of_plan(&plan, start).into_iter().skip(1) {
        net.add(role, driver);
    }
    let run = net.run(virtual_limit(plan.base())).unwrap();
    let ticks = run.report().unwrap().result.iterations;
    assert!(ticks > 100, "a long enough episode: {ticks} ticks");
    let writes = writes.borrow();
    // One write per tick; only the first starts a journal.
    assert!(matches!(writes[0], Persist::Replace(_)));
    assert!(writes[1..].iter().all(|w| matches!(w, Persist::Append(_))));
    assert!(writes.len() as u64 >= ticks);
    let size = |k: usize| writes[k].bytes().len();
    let (at10, at100) = (size(10), size(100));
    let mut file = Vec::new();
    for w in &writes[..=100] {
        w.clone().apply_to(&mut file);
    }
    // What rewriting the whole checkpoint at tick 100 would have cost, as before the journal.
    let cp = Checkpoint::decode(&file).expect("the journal reads back");
    assert_eq!(cp.tick, 100);
    let whole = cp.start().bytes().len();
    eprintln!(
        "checkpoint journal, paper-faithful SOFM+AGRMF seed 2 ({ticks} ticks): start {} B, \
         record of tick 10 {at10} B, of tick 100 {at100} B, journal at tick 100 {} B, \
         the whole checkpoint at tick 100 {whole} B",
        size(0),
        file.len()
    );
    assert!(
        at100 <= at10 + at10 / 2,
        "tick 10: {at10} B, tick 100: {at100} B"
    );
    // The records of ticks 91..=100 together add about ten times tick 10's.
    let last_ten: usize = (91..=100).map(size).sum();
    assert!(last_ten <= 15 * at10, "{last_ten} B for ten ticks");
    assert!(whole > 4 * at100, "whole {whole} B, a record {at100} B");
}
