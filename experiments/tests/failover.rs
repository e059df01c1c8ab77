//! Organizer failover on the in-memory pump (issue 11; docs/RELIABILITY.md, "Organizer
//! failover"): the organizer crashes mid-episode, the world names the live pursuer of lowest
//! id the organizer of epoch 1, the organizer standing by in that pursuer's process takes the
//! role, and the episode captures every evader; the same run every time. A stranger's epoch
//! announcement is refused and counted by every node it reaches. Fast and without root; the
//! namespace test `tests/tests/failover.rs` kills the organizer process over DDS.

use experiments::episode::{network_of, virtual_limit};
use experiments::network::{Conditions, Intruder, NetworkRun, Role};
use pursuit_msgs::{Hello, Message};
use std::path::Path;
use std::time::Instant;
use world::driver::{reason, Announcement, Ending, Level, Sender};
use world::{Case, EpisodeResult, Scenario};

fn small(failover_after_ms: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/small.toml");
    let mut s = Scenario::load(&path).expect("scenario");
    s.organizer.case = Case::SofmAgrmf;
    s.seed = 3;
    s.organizer.failover_after_ms = failover_after_ms;
    s
}

/// The tick the organizer dies on: mid-episode, after the first rounds.
const CRASH_TICK: u64 = 12;

fn run(
    s: &Scenario,
    crash: Option<u64>,
    intruder: Option<&mut dyn Intruder>,
) -> (NetworkRun, EpisodeResult) {
    let mut net = network_of(s, Conditions::PERFECT, Instant::now());
    if let Some(t) = crash {
        net.crash_at_tick("organizer", t);
    }
    if let Some(i) = intruder {
        net.intrude(STRANGER, i);
    }
    let run = net.run(virtual_limit(s)).expect("run");
    let result = run.report().expect("the episode ended").result.clone();
    (run, result)
}

const STRANGER: Sender = Sender([0xEE; 16]);

fn lines<'a>(run: &'a NetworkRun, node: &'a str, text: &'a str) -> impl Iterator<Item = &'a str> {
    run.logs
        .iter()
        .filter(move |l| l.node == node && l.text.contains(text))
        .map(|l| l.text.as_str())
}

/// Ticks the pursuers spent standing still for want of an organizer: the world's deadline
/// ticks on which every pursuer's move was missing.
fn still_ticks(run: &NetworkRun, pursuers: u32) -> usize {
    run.logs_at(Level::Warn)
        .filter(|l| l.node == "world" && l.text.contains("no move after"))
        .filter(|l| (0..pursuers).all(|i| l.text.contains(&format!("pursuer_{i}"))))
        .count()
}

#[test]
fn failover_off_changes_nothing() {
    // The key at 0 is no failover: no standby, no hello reader, the result of main.
    let off = small(0);
    let (run, r) = run(&off, None, None);
    assert!(r.captured_all);
    assert!(!run
        .endings
        .iter()
        .any(|(n, _)| n.starts_with("organizer_standby")));
    assert!(
        !off.to_toml().contains("failover"),
        "the key is left out at 0"
    );
    // With failover on and no crash, the run is the same episode.
    let (run_on, r_on) = self::run(&small(500), None, None);
    assert_eq!(r_on, r, "failover on, nobody crashed: the same episode");
    assert!(run_on.logs_at(Level::Warn).next().is_none());
}

#[test]
fn a_crashed_organizer_is_replaced_and_every_evader_is_captured() {
    let s = small(500);
    let (baseline_run, baseline) = run(&s, None, None);
    let (run1, r1) = run(&s, Some(CRASH_TICK), None);
    let (_, r2) = run(&s, Some(CRASH_TICK), None);
    assert_eq!(r1, r2, "deterministic");
    assert!(r1.captured_all, "{r1:?}");
    assert_eq!(r1.evaders_captured, s.agents.evaders);
    let epoch: Vec<_> = lines(&run1, "world", "epoch 1: pursuer_0 takes its role").collect();
    assert_eq!(epoch.len(), 1, "{:#?}", run1.logs);
    assert_eq!(
        lines(
            &run1,
            "organizer_standby_0",
            "epoch 1: taking the organizer's role"
        )
        .count(),
        1
    );
    for id in 0..s.agents.pursuers {
        let node = format!("pursuer_{id}");
        assert_eq!(
            lines(
                &run1,
                &node,
                "epoch 1: the organizer's role is pursuer_0's now"
            )
            .count(),
            1,
            "{node}"
        );
    }
    for (name, ending) in &run1.endings {
        if name != "organizer" {
            assert_eq!(ending.as_ref(), Some(&Ending::Finished), "{name}");
        }
    }
    assert!(r1.rounds > 0 && r1.rounds >= baseline.rounds.min(3));
    let still = still_ticks(&run1, s.agents.pursuers);
    println!(
        "failover after {} ms, organizer crashed at tick {CRASH_TICK}: {} iterations against \
         {} without the crash ({:+}); {} ticks with every pursuer standing still; rounds {} \
         against {}; {} missed moves",
        s.organizer.failover_after_ms,
        r1.iterations,
        baseline.iterations,
        r1.iterations as i64 - baseline.iterations as i64,
        still,
        r1.rounds,
        baseline.rounds,
        r1.missed_moves
    );
    assert_eq!(
        still, 0,
        "a failover inside the tick's deadline costs no tick"
    );
    assert!(baseline_run.logs_at(Level::Warn).next().is_none());
}

#[test]
fn a_failover_slower_than_the_tick_deadline_costs_ticks_and_still_captures_all() {
    // Twice and a half the 2 s deadline: the world steps twice with the pursuers standing.
    let s = small(5000);
    let (_, baseline) = run(&s, None, None);
    let (run1, r1) = run(&s, Some(CRASH_TICK), None);
    assert!(r1.captured_all, "{r1:?}");
    let still = still_ticks(&run1, s.agents.pursuers);
    println!(
        "failover after 5000 ms (deadline 2000 ms): {} iterations against {} ({:+}); {still} \
         ticks with every pursuer standing still; {} missed moves",
        r1.iterations,
        baseline.iterations,
        r1.iterations as i64 - baseline.iterations as i64,
        r1.missed_moves
    );
    assert!((2..=3).contains(&still), "{still}");
}

#[test]
fn the_second_successor_takes_over_when_the_first_dies_too() {
    let s = small(500);
    let mut net = network_of(&s, Conditions::PERFECT, Instant::now());
    net.crash_at_tick("organizer", CRASH_TICK);
    // Pursuer 0's whole process: the pursuer and the organizer standing by beside it.
    net.crash_at_tick("pursuer_0", CRASH_TICK);
    net.crash_at_tick("organizer_standby_0", CRASH_TICK);
    let run = net.run(virtual_limit(&s)).expect("run");
    let r = &run.report().expect("ended").result;
    assert!(r.captured_all, "{r:?}");
    assert_eq!(
        lines(&run, "world", "epoch 1: pursuer_1 takes its role").count(),
        1
    );
}

/// A stranger that announces itself organizer of epoch 1 in pursuer 0's name, on the world's
/// state of `at` (with its own participant, and then pursuer 0's as the world would write
/// it, which it cannot know but may guess).
struct Announcer {
    at: u64,
    fired: bool,
}

impl Intruder for Announcer {
    fn on_publish(&mut self, _from: Role, message: &Message) -> Vec<Message> {
        match message {
            Message::WorldState(s) if s.tick >= self.at && !self.fired => {
                self.fired = true;
                let mut mine = Announcement {
                    epoch: 1,
                    pursuer: 0,
                    participant: STRANGER.participant(),
                }
                .to_hello();
                let malformed = Hello {
                    node_name: "pursuer_0 me".into(),
                    ..mine.clone()
                };
                let out = vec![Message::Hello(mine.clone()), Message::Hello(malformed)];
                mine.id = 7;
                out.into_iter().chain([Message::Hello(mine)]).collect()
            }
            _ => Vec::new(),
        }
    }
}

#[test]
fn a_strangers_epoch_announcement_is_refused_and_counted() {
    let s = small(500);
    let (_, clean) = run(&s, None, None);
    for crash in [None, Some(CRASH_TICK)] {
        let (_, expected) = run(&s, crash, None);
        let mut stranger = Announcer {
            at: CRASH_TICK + 1,
            fired: false,
        };
        let (attacked, r) = run(&s, crash, Some(&mut stranger));
        assert!(stranger.fired);
        assert_eq!(
            r, expected,
            "crash {crash:?}: the announcement changed the run"
        );
        if crash.is_none() {
            assert_eq!(r, clean);
        }
        let refused = |node: &str| {
            lines(&attacked, node, reason::EPOCH_NOT_WORLDS)
                .filter(|t| t.contains(&STRANGER.to_string()))
                .count()
        };
        assert!(refused("world") >= 1, "{:#?}", attacked.logs);
        for id in 0..s.agents.pursuers {
            assert!(refused(&format!("pursuer_{id}")) >= 1, "pursuer_{id}");
            assert!(refused(&format!("organizer_standby_{id}")) >= 1);
        }
        // Each node's totals count the three samples.
        let totals = lines(&attacked, "world", "rejected samples: 3 in all").count();
        assert_eq!(totals, 1, "{:#?}", attacked.logs);
        // No node follows the stranger: the epoch is the world's (1 after the crash, none
        // without).
        let epochs = lines(&attacked, "pursuer_1", "the organizer's role is").count();
        assert_eq!(epochs, usize::from(crash.is_some()));
    }
}
