//! Fuzzing the drivers' handlers (docs/RELIABILITY.md): the world's, the organizer's, the
//! pursuers' and the evaders' `Driver::handle` (and so their machines) on well-typed messages
//! that no honest peer sends, and `handle_timeout` at odd times. No input may panic.
//!
//! A case takes one driver of a small scenario, fresh, and replays to it the messages it
//! received in a genuine episode (recorded once), so that it passes through every phase of
//! an episode: the join, ticks, coalition rounds, the end. After each genuine message it gets
//! up to four inputs of the fuzzer: a genuine message mutated on its CDR bytes (a tick, an id,
//! a count, a float, a sequence length changed — decoded back, so still well typed), a genuine
//! message of another moment (stale or from the future), an arbitrary message of any kind,
//! from a genuine or a random sender, or a jump of the clock with `handle_timeout`. Outputs
//! are drained and dropped; the driver may well be thrown off its episode, which is the point.
//!
//! Inputs per role: 100 000 by default (about 2.5 s for the four roles); `PURSUIT_FUZZ_INPUTS=1000000`
//! for the full run of docs/RELIABILITY.md.

mod fuzz;

use experiments::episode::{drivers_of, virtual_limit};
use experiments::network::{Conditions, Network, Role};
use pursuit_msgs::Message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};
use world::driver::{Driver, Ending, Endpoint, Output, Sender};
use world::Scenario;

/// What one node received in an episode, in order.
type Inbox = Rc<RefCell<Vec<(Duration, Message, Sender)>>>;

/// A driver that keeps a copy of every message it is handed.
struct Recording {
    inner: Box<dyn Driver>,
    start: Instant,
    inbox: Inbox,
}

impl Driver for Recording {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn endpoints(&self) -> &[Endpoint] {
        self.inner.endpoints()
    }
    fn handle(&mut self, now: Instant, message: &Message, from: Sender) {
        self.inbox
            .borrow_mut()
            .push((now - self.start, message.clone(), from));
        self.inner.handle(now, message, from);
    }
    fn handle_timeout(&mut self, now: Instant) {
        self.inner.handle_timeout(now);
    }
    fn poll_output(&mut self) -> Option<Output> {
        self.inner.poll_output()
    }
    fn poll_timeout(&self) -> Option<Instant> {
        self.inner.poll_timeout()
    }
    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str) {
        self.inner.reject_malformed(now, topic, error);
    }
}

/// A scenario and what each of its nodes received in one genuine episode.
struct Recorded {
    scenario: Scenario,
    roles: Vec<Role>,
    inboxes: Vec<Vec<(Duration, Message, Sender)>>,
}

fn record(text: &str, seed: u64) -> Recorded {
    let mut scenario = Scenario::from_toml(text).expect("valid scenario");
    scenario.seed = seed;
    let start = Instant::now();
    let mut net = Network::new(start, Conditions::PERFECT);
    let mut roles = Vec::new();
    let mut inboxes = Vec::new();
    for (role, driver) in drivers_of(&scenario, start) {
        let inbox = Inbox::default();
        roles.push(role);
        inboxes.push(inbox.clone());
        net.add(
            role,
            Box::new(Recording {
                inner: driver,
                start,
                inbox,
            }),
        );
    }
    let run = net.run(virtual_limit(&scenario)).expect("the episode runs");
    // The world (the first driver) ended, and not by giving up.
    assert!(
        matches!(run.endings.first(), Some((_, Some(e))) if !matches!(e, Ending::Failed(_))),
        "the genuine episode ends: {:?}",
        run.endings.first()
    );
    let inboxes = inboxes
        .into_iter()
        .map(|i| Rc::try_unwrap(i).expect("one owner").into_inner())
        .collect();
    Recorded {
        scenario,
        roles,
        inboxes,
    }
}

/// Drains a driver's outputs, saying whether it ended; a driver that never stops producing
/// them is a failure too.
fn drain(driver: &mut dyn Driver) -> bool {
    let mut ended = false;
    for _ in 0..1_000_000 {
        match driver.poll_output() {
            None => return ended,
            Some(Output::Done(_)) => ended = true,
            Some(_) => {}
        }
    }
    panic!("{} produced a million outputs for one input", driver.name());
}

/// Node `node` of `rec`, fresh, handed the first `upto` genuine messages of its episode with
/// nothing else; returns it and the clock it reached.
fn replayed(
    rec: &Recorded,
    node: usize,
    start: Instant,
    upto: usize,
) -> (Box<dyn Driver>, Duration) {
    let mut driver = drivers_of(&rec.scenario, start)
        .into_iter()
        .nth(node)
        .expect("node index")
        .1;
    let mut clock = Duration::ZERO;
    for (at, genuine, from) in &rec.inboxes[node][..upto] {
        clock = clock.max(*at);
        driver.handle(start + clock, genuine, *from);
        drain(driver.as_mut());
    }
    (driver, clock)
}

/// What one case did.
struct CaseRun {
    /// Fuzz inputs handed to a live driver.
    inputs: u64,
    /// Genuine positions at which fuzz was handed to a live driver.
    positions: usize,
    /// Times a fuzz input ended the driver, which was then rebuilt at the same position.
    resets: u64,
}

/// One case: node `node` of `rec`, fresh, through the genuine episode with fuzz in between.
/// When a fuzz input ends the driver (a forged final state or result does), it is rebuilt by
/// replaying the genuine messages so far, so that the fuzz reaches every phase of the episode.
fn case(rec: &Recorded, node: usize, seed: u64) -> CaseRun {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let inbox = &rec.inboxes[node];
    let (mut driver, mut clock) = replayed(rec, node, start, 0);
    let mut run = CaseRun {
        inputs: 0,
        positions: 0,
        resets: 0,
    };
    for (i, (at, genuine, from)) in inbox.iter().enumerate() {
        clock = clock.max(*at);
        driver.handle(start + clock, genuine, *from);
        if drain(driver.as_mut()) {
            // The genuine episode ends this driver here: nothing is left to fuzz.
            break;
        }
        run.positions += 1;
        for _ in 0..rng.random_range(0..=4) {
            run.inputs += 1;
            let ended = if rng.random_bool(0.06) {
                // The clock jumps (up to three default deadlines) and timers fire.
                clock += Duration::from_millis(rng.random_range(0..6000));
                driver.handle_timeout(start + clock);
                drain(driver.as_mut())
            } else {
                let sender = if rng.random_bool(0.5) {
                    *from
                } else {
                    Sender::numbered(rng.random_range(0..64))
                };
                let message = match rng.random_range(0..10) {
                    0..=4 => {
                        let near =
                            &inbox[rng.random_range(i.saturating_sub(8)..inbox.len().min(i + 8))].1;
                        fuzz::mutated(&mut rng, near).unwrap_or_else(|| near.clone())
                    }
                    5 | 6 => inbox[rng.random_range(0..inbox.len())].1.clone(),
                    _ => fuzz::arbitrary_message(&mut rng, 256).unwrap_or_else(|| genuine.clone()),
                };
                driver.handle(start + clock, &message, sender);
                drain(driver.as_mut())
            };
            if ended {
                run.resets += 1;
                (driver, clock) = replayed(rec, node, start, i + 1);
            }
        }
        if driver.poll_timeout().is_some_and(|t| t <= start + clock) {
            driver.handle_timeout(start + clock);
            if drain(driver.as_mut()) {
                run.resets += 1;
                (driver, clock) = replayed(rec, node, start, i + 1);
            }
        }
    }
    run
}

/// Fuzzes every node of `role` in turn, on the recordings, until `wanted` inputs.
fn fuzz_role(recordings: &[Recorded], role: Role, target: &str, wanted: u64) {
    let started = Instant::now();
    let (mut positions, mut length, mut resets) = (0usize, 0usize, 0u64);
    let (inputs, cases) = fuzz::run_cases(target, wanted, |seed| {
        let rec = &recordings[(seed % recordings.len() as u64) as usize];
        let nodes: Vec<usize> = (0..rec.roles.len())
            .filter(|&i| rec.roles[i] == role)
            .collect();
        let node = nodes[(seed / recordings.len() as u64 % nodes.len() as u64) as usize];
        let run = case(rec, node, seed);
        positions += run.positions;
        length += rec.inboxes[node].len();
        resets += run.resets;
        run.inputs
    });
    eprintln!(
        "{target}: {inputs} inputs in {cases} cases, {:.1} s; fuzz at {positions} of {length} \
         genuine positions; {resets} times a fuzz input ended the driver (rebuilt)",
        started.elapsed().as_secs_f64()
    );
    assert!(
        positions * 10 >= length * 9,
        "{target}: the fuzz does not reach far enough into the episode"
    );
}

fn recordings() -> Vec<Recorded> {
    vec![
        record(world::scenario::SMALL_TOML, 1),
        record(include_str!("../../scenarios/small-faithful.toml"), 2),
    ]
}

#[test]
fn the_world_driver_survives_any_messages() {
    fuzz_role(&recordings(), Role::World, "world", fuzz::inputs(100_000));
}

#[test]
fn the_organizer_driver_survives_any_messages() {
    fuzz_role(
        &recordings(),
        Role::Organizer,
        "organizer",
        fuzz::inputs(100_000),
    );
}

#[test]
fn the_pursuer_drivers_survive_any_messages() {
    fuzz_role(
        &recordings(),
        Role::Pursuer,
        "pursuer",
        fuzz::inputs(100_000),
    );
}

#[test]
fn the_evader_drivers_survive_any_messages() {
    fuzz_role(&recordings(), Role::Evader, "evader", fuzz::inputs(100_000));
}
