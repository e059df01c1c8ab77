//! The organizer's protocol around its machine (see `world::driver`): it feeds the machine
//! every world state and pursuer response and publishes what the machine returns (outcome,
//! inquiry, assignment, payoff maps). Repairs: while responses are missing it re-publishes the
//! round at a doubling gap; when the world repeats the state of a round's opening tick (some
//! pursuer has not moved, so it may lack the assignment or its map) it re-publishes the round
//! as well; and a round whose responses are overdue is formed without the silent pursuers,
//! well before the world's per-tick deadline, so a crashed pursuer stalls one round at most.
//! Each episode of a run starts on a fresh machine.

use crate::{OrganizerMachine, OrganizerOutput, OrganizerRejection};
use pursuit_msgs::{topics, CoalitionAssignment, Hello, InquiryResponse, Message, WorldState};
use std::time::{Duration, Instant};
use world::driver::{
    reason, AgentLink, Announcement, Backoff, Driver, Ending, Endpoint, Entry, Guard, Level,
    Outbox, Output, Peer, Sender, Timeouts,
};
use world::plan::RunPlan;
use world::Scenario;

impl From<OrganizerOutput> for Message {
    fn from(o: OrganizerOutput) -> Self {
        match o {
            OrganizerOutput::Outcome(m) => Message::Outcome(m),
            OrganizerOutput::Inquiry(m) => Message::Inquiry(m),
            OrganizerOutput::Assignment(m) => Message::Assignment(m),
            OrganizerOutput::PayoffMap(m) => Message::PayoffMap(m),
        }
    }
}

/// How the organizer paces its repairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OrganizerConfig {
    pub timeouts: Timeouts,
    /// First re-publish of a round whose responses are missing; the gap then doubles up to
    /// `resend_max`.
    pub resend: Duration,
    pub resend_max: Duration,
}

impl OrganizerConfig {
    /// The organizer node's defaults.
    pub fn new(timeouts: Timeouts) -> Self {
        Self {
            timeouts,
            resend: Duration::from_millis(20),
            resend_max: Duration::from_millis(500),
        }
    }
}

pub struct OrganizerDriver {
    name: String,
    machine: OrganizerMachine,
    config: OrganizerConfig,
    link: AgentLink,
    /// Whom to believe: the world from its first state, each pursuer from its first response.
    guard: Guard,
    out: Outbox,
    endpoints: Vec<Endpoint>,
    last_tick: Option<u64>,
    /// The tick the current round opened on.
    round_tick: Option<u64>,
    round_opened: Instant,
    backoff: Backoff,
    /// Organizer failover (docs/PROTOCOL.md, "Organizer failover"): `None` without it.
    failover: Option<Failover>,
}

/// An organizer driver's part in failover.
struct Failover {
    /// The scenario's `organizer.failover_after_ms`.
    after: Duration,
    /// Whether it stands by (following the rounds, publishing nothing) rather than organizes.
    standby: Option<Standby>,
}

/// What an organizer standing by keeps to take the role over.
struct Standby {
    /// The pursuer whose process it stands by in; `None` for an organizer process that joined
    /// a run already under way (restarted): it never takes the role.
    pursuer: Option<u32>,
    /// The latest state of the episode seen.
    latest: Option<WorldState>,
    /// The latest round's assignment seen, from the organizer of the epoch followed.
    last: Option<CoalitionAssignment>,
    /// When the organizer was last heard (an assignment), or the standby started.
    heard: Instant,
    /// An announcement naming this standby's pursuer, kept until the organizer has been
    /// silent long enough here too.
    pending: Option<Announcement>,
    epoch: u32,
}

impl OrganizerDriver {
    /// `node_name` is the fully qualified name the hello carries.
    pub fn new(plan: RunPlan, config: OrganizerConfig, node_name: &str, now: Instant) -> Self {
        let hello = Hello {
            role: Hello::ROLE_ORGANIZER,
            id: 0,
            node_name: node_name.to_string(),
        };
        let link = AgentLink::new(hello, plan, config.timeouts, now);
        let scenario = link.scenario();
        let p = scenario.agents.pursuers as usize;
        Self {
            name: "organizer".to_string(),
            machine: OrganizerMachine::new(&scenario),
            link,
            guard: Guard::for_agent(),
            out: Outbox::default(),
            endpoints: vec![
                Endpoint::read(&topics::WORLD_STATE, 1),
                Endpoint::read(&topics::RESPONSE, p),
                Endpoint::read(&topics::RESULT, 0),
                Endpoint::write(&topics::OUTCOME, p),
                Endpoint::write(&topics::INQUIRY, p),
                Endpoint::write(&topics::PAYOFF_MAP, p),
                // The world counts rounds and flexibility from the assignments too.
                Endpoint::write(&topics::ASSIGNMENT, p + 1),
                Endpoint::write(&topics::HELLO, 0),
            ],
            last_tick: None,
            round_tick: None,
            round_opened: now,
            backoff: Backoff::new(config.resend, config.resend_max, now),
            failover: scenario.organizer.failover_after().map(|after| Failover {
                after,
                standby: None,
            }),
            config,
        }
    }

    /// An organizer standing by beside pursuer `pursuer` in its process (and so on its DDS
    /// participant), for organizer failover: it says no hello and publishes nothing, follows
    /// the states and the rounds' assignments, and takes the organizer's role when the world
    /// names `pursuer` in a new epoch and it has itself not heard the organizer for the
    /// scenario's `organizer.failover_after_ms`. `None` when the scenario has no failover.
    pub fn standby(
        plan: RunPlan,
        config: OrganizerConfig,
        node_name: &str,
        pursuer: u32,
        now: Instant,
    ) -> Option<Self> {
        let mut d = Self::new(plan, config, node_name, now);
        let f = d.failover.as_mut()?;
        f.standby = Some(Standby {
            pursuer: Some(pursuer),
            latest: None,
            last: None,
            heard: now,
            pending: None,
            epoch: 0,
        });
        d.link.stay_quiet();
        // No matches waited for: it must not slow the start of the process it stands by in.
        d.endpoints = vec![
            Endpoint::read(&topics::WORLD_STATE, 0),
            Endpoint::read(&topics::RESPONSE, 0),
            Endpoint::read(&topics::RESULT, 0),
            Endpoint::read(&topics::ASSIGNMENT, 0),
            Endpoint::read(&topics::HELLO, 0),
            Endpoint::write(&topics::OUTCOME, 0),
            Endpoint::write(&topics::INQUIRY, 0),
            Endpoint::write(&topics::PAYOFF_MAP, 0),
            Endpoint::write(&topics::ASSIGNMENT, 0),
        ];
        d.name = format!("organizer_standby_{pursuer}");
        Some(d)
    }

    /// Whether it stands by rather than organizes.
    pub fn is_standby(&self) -> bool {
        self.failover.as_ref().is_some_and(|f| f.standby.is_some())
    }

    /// A message while standing by: the states and assignments are followed, an epoch that
    /// names this standby's pursuer is kept, the episode's end ends it.
    fn standby_handle(&mut self, now: Instant, message: &Message, from: Sender) {
        let Some(f) = &mut self.failover else { return };
        let Some(sb) = &mut f.standby else { return };
        match message {
            Message::WorldState(s) => {
                self.link.saw_state(now);
                if s.finished {
                    if self.link.is_last() {
                        self.out.log(
                            Level::Info,
                            format!("episode finished at tick {} (standing by)", s.tick),
                        );
                        self.out.end(Ending::Finished);
                    }
                } else if sb.latest.as_ref().is_none_or(|l| s.tick >= l.tick) {
                    sb.latest = Some(s.clone());
                }
            }
            Message::Assignment(a) => {
                if sb.last.as_ref().is_none_or(|l| a.round > l.round) {
                    sb.last = Some(a.clone());
                }
                sb.heard = now;
            }
            Message::Result(_) if self.link.is_last() => {
                self.out
                    .log(Level::Info, "episode result received (standing by)");
                self.out.end(Ending::Finished);
            }
            Message::Hello(h) if Announcement::claims_epoch(h) => {
                if self.guard.bound(Peer::World) != Some(from.participant()) {
                    self.out.reject(now, reason::EPOCH_NOT_WORLDS, from, || {
                        Announcement::refusal(h)
                    });
                    return;
                }
                let Some(a) = Announcement::of(h).filter(|a| a.epoch > sb.epoch) else {
                    return;
                };
                sb.epoch = a.epoch;
                // Whoever the epoch names, its rounds are the ones to follow from now on.
                self.guard.rebind(Peer::Organizer, a.sender());
                if sb.pursuer == Some(a.pursuer) {
                    sb.pending = Some(a);
                } else {
                    // Another's epoch: its organizer's silence counts from now.
                    sb.heard = now;
                }
            }
            _ => {}
        }
    }

    /// Takes the organizer's role when an epoch names this standby's pursuer and the
    /// organizer has not been heard for the failover deadline: the machine is rebuilt from
    /// the latest assignment and state, and fed that state, which opens the next round.
    fn take_over_if_due(&mut self, now: Instant) {
        let Some(f) = &mut self.failover else { return };
        let Some(sb) = &f.standby else { return };
        let Some(a) = sb.pending else { return };
        if now < sb.heard + f.after {
            return;
        }
        let Some(sb) = f.standby.take() else { return };
        let scenario = self.link.scenario();
        self.machine =
            OrganizerMachine::resume(&scenario, sb.last.as_ref(), sb.latest.as_ref(), a.epoch);
        self.last_tick = None;
        self.round_tick = None;
        self.backoff.reset(now);
        self.guard.rebind(Peer::Organizer, a.sender());
        self.out.log(
            Level::Warn,
            format!(
                "epoch {}: taking the organizer's role (pursuer_{}), after round {}",
                a.epoch,
                a.pursuer,
                sb.last
                    .as_ref()
                    .map_or("none".to_string(), |l| l.round.to_string())
            ),
        );
        self.out.stamp("epoch", u64::from(a.epoch), now);
        if let Some(state) = sb.latest {
            self.on_state(now, &state, Sender::default());
        }
    }

    pub fn machine(&self) -> &OrganizerMachine {
        &self.machine
    }

    /// Starts an episode: a fresh machine, no tick or round seen.
    fn restart(&mut self, scenario: &Scenario, now: Instant) {
        if let Some(sb) = self.failover.as_mut().and_then(|f| f.standby.as_mut()) {
            sb.latest = None;
            sb.last = None;
            sb.heard = now;
        }
        self.machine = OrganizerMachine::new(scenario);
        self.last_tick = None;
        self.round_tick = None;
        self.round_opened = now;
        self.backoff.reset(now);
    }

    /// A round whose responses are overdue is formed this long after it opened.
    fn response_deadline(&self) -> Duration {
        self.config.timeouts.deadline / 2
    }

    fn publish(&mut self, outputs: Vec<OrganizerOutput>) {
        for o in outputs {
            self.out.publish(o.into());
        }
    }

    fn on_state(&mut self, now: Instant, state: &WorldState, from: Sender) {
        self.link.saw_state(now);
        if state.finished {
            // Only a state that fits the scenario ends the episode; a malformed one claiming
            // the end is rejected like any other.
            match self.machine.on_world_state(state) {
                Err(e) => self.out.reject(now, reason::INVALID, from, || {
                    format!("tick {}: {e}", state.tick)
                }),
                Ok(_) if self.link.is_last() => {
                    self.out.log(
                        Level::Info,
                        format!(
                            "episode finished at tick {}; flexibility {} ({} retargets)",
                            state.tick,
                            self.machine.flexibility(),
                            self.machine.flexibility_retargets()
                        ),
                    );
                    self.out.end(Ending::Finished);
                }
                Ok(_) => {}
            }
            return;
        }
        match self.last_tick {
            Some(t) if state.tick < t => return,
            Some(t) if state.tick == t => {
                // The world asks again at the round's tick: some pursuer may lack the round's
                // messages. Answered at the backoff's pace, so a slow round is not flooded
                // while the world keeps asking.
                if self.round_tick == Some(t) && self.backoff.is_due(now) {
                    let again = self.machine.resend();
                    self.publish(again);
                    self.backoff.fired(now);
                }
                return;
            }
            _ => {}
        }
        self.out.stamp("state", state.tick, now);
        match self.machine.on_world_state(state) {
            Ok(out) => {
                self.last_tick = Some(state.tick);
                if !out.is_empty() {
                    self.round_tick = Some(state.tick);
                    self.round_opened = now;
                    self.backoff.reset(now);
                }
                if let Some(round) = out.iter().find_map(|o| match o {
                    OrganizerOutput::Inquiry(q) => Some(u64::from(q.round)),
                    _ => None,
                }) {
                    self.out.stamp_of("inquiry", round, Some(state.tick), now);
                }
                self.publish(out);
            }
            Err(e) => self.out.reject(now, reason::INVALID, from, || {
                format!("tick {}: {e}", state.tick)
            }),
        }
    }

    fn on_response(&mut self, now: Instant, r: &InquiryResponse, from: Sender) {
        match self.machine.on_response(r) {
            Ok(out) => {
                let round = u64::from(r.round);
                self.out
                    .stamp_of("response", round, Some(u64::from(r.pursuer_id)), now);
                let formed = !out.is_empty();
                if formed {
                    self.out.log(Level::Debug, format!("round {round} formed"));
                    self.out.stamp("formed", round, now);
                    // Just published: a repeat is due only a full gap later.
                    self.backoff.reset(now);
                }
                self.publish(out);
                if formed {
                    self.out.stamp("published", round, now);
                }
            }
            Err(e) => match e {
                // Repeats and late answers are what re-sending produces.
                OrganizerRejection::Duplicate(_) => {}
                OrganizerRejection::WrongRound { got, open } if open.is_none_or(|o| got < o) => {}
                _ => self.out.reject(now, reason::INVALID, from, || {
                    format!(
                        "response of pursuer {} for round {} rejected: {e}",
                        r.pursuer_id, r.round
                    )
                }),
            },
        }
    }
}

impl Driver for OrganizerDriver {
    fn name(&self) -> &str {
        &self.name
    }

    fn endpoints(&self) -> &[Endpoint] {
        &self.endpoints
    }

    fn handle(&mut self, now: Instant, message: &Message, from: Sender) {
        if self.out.is_done() {
            return;
        }
        if let Message::Hello(_) = message {
            if self.is_standby() {
                self.standby_handle(now, message, from);
                self.take_over_if_due(now);
            }
            return;
        }
        if !self.guard.screen(now, message, from, &mut self.out) {
            return;
        }
        match self.link.enter(message, &mut self.out) {
            Entry::Stale => return,
            Entry::Next(scenario) => self.restart(&scenario, now),
            Entry::Current => {}
        }
        if let (Message::WorldState(s), Some(f)) = (message, &mut self.failover) {
            if f.standby.is_none() && self.last_tick.is_none() && s.tick > 0 && !s.finished {
                // Its first state is of a tick after the episode's first: this organizer
                // joined a run under way (its process was restarted), whose organizer is
                // someone else's by now. It stands by and never takes the role.
                self.out.log(
                    Level::Warn,
                    format!(
                        "joined the run at tick {}, after its start: standing by, not organizing",
                        s.tick
                    ),
                );
                f.standby = Some(Standby {
                    pursuer: None,
                    latest: None,
                    last: None,
                    heard: now,
                    pending: None,
                    epoch: 0,
                });
            }
        }
        if self.is_standby() {
            self.standby_handle(now, message, from);
            self.take_over_if_due(now);
            return;
        }
        match message {
            Message::WorldState(s) => self.on_state(now, s, from),
            Message::Response(r) => self.on_response(now, r, from),
            Message::Result(r) if self.link.is_last() => {
                self.out.log(
                    Level::Info,
                    format!(
                        "episode result: {} ticks, captured all: {}",
                        r.iterations, r.captured_all
                    ),
                );
                self.out.end(Ending::Finished);
            }
            _ => {}
        }
    }

    fn handle_timeout(&mut self, now: Instant) {
        if self.out.is_done() {
            return;
        }
        self.link.on_timeout(now, &mut self.out);
        if self.is_standby() {
            self.take_over_if_due(now);
            return;
        }
        let Some((round, missing)) = self.machine.waiting_for() else {
            return;
        };
        if now >= self.round_opened + self.response_deadline() {
            self.out.log(
                Level::Warn,
                format!(
                    "round {round}: no response from pursuers {missing:?} within {} ms; \
                     forming without them",
                    self.response_deadline().as_millis()
                ),
            );
            let out = self.machine.close_round();
            // With no response at all nothing forms; look again a deadline later rather than
            // spin.
            self.round_opened = now;
            if !out.is_empty() {
                self.out.stamp("formed", u64::from(round), now);
                self.backoff.reset(now);
            }
            self.publish(out);
        } else if self.backoff.is_due(now) {
            self.out.log(
                Level::Debug,
                format!("round {round}: re-publishing, no response yet from pursuers {missing:?}"),
            );
            self.out.stamp("resend", u64::from(round), now);
            let again = self.machine.resend();
            self.publish(again);
            self.backoff.fired(now);
        }
    }

    fn poll_output(&mut self) -> Option<Output> {
        self.out.pop()
    }

    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str) {
        let why = world::driver::reason::MALFORMED;
        self.out.reject(now, why, Sender::default(), || {
            world::driver::describe_malformed(topic, error)
        });
    }

    fn poll_timeout(&self) -> Option<Instant> {
        if self.out.is_done() {
            return None;
        }
        let mut next = self.link.poll_timeout();
        if let Some(f) = &self.failover {
            if let Some(sb) = &f.standby {
                if sb.pending.is_some() {
                    next = next.min(sb.heard + f.after);
                }
                return Some(next);
            }
        }
        if self.machine.waiting_for().is_some() {
            next = next
                .min(self.backoff.due())
                .min(self.round_opened + self.response_deadline());
        }
        Some(next)
    }
}
