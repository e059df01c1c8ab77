//! One episode in one process: the world, the organizer, every pursuer and every evader as
//! their own state machines, exchanging the very messages the ROS 2 nodes exchange over DDS,
//! through an in-memory bus. The bus delivers in one fixed order; the machines do not depend
//! on arrival order (they buffer until a tick or round is complete), so a run over DDS, where
//! order varies, reaches the same states — the system tests check exactly that.

use evader::EvaderMachine;
use organizer::{OrganizerMachine, OrganizerOutput};
use pursuer::{PursuerMachine, PursuerOutput};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, InquiryResponse, Move, PayoffMap, WorldState,
};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::io::Write;
use std::time::{Duration, Instant};
use world::schedule::RoundLedger;
use world::{EpisodeResult, Scenario, Side, WorldMachine};

/// An episode run in process: the result both runners report (`world::result`), plus what
/// only this runner computes. Its JSON, written by `run --result`, is the shared result's
/// fields followed by `lower_bound` (docs/TRACE.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRun {
    #[serde(flatten)]
    pub result: EpisodeResult,
    /// The reference bound (see `bound`); `None` when no assignment exists.
    pub lower_bound: Option<u64>,
    /// Rewards handed out, summed over pursuers, at each round's end: (tick, cumulative).
    /// Feeds the paper report's reward curve (Fig. 7); not part of the result file.
    #[serde(skip)]
    pub reward_curve: Vec<(u64, u64)>,
}

/// A failure of the in-process run: a machine rejected a message the others produced (a bug,
/// never bad input), or no progress was possible.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("tick {tick}: {who} rejected a message: {why}")]
    Rejected { tick: u64, who: String, why: String },
    #[error("tick {tick}: no move from {missing:?} after all messages were delivered")]
    Stalled {
        tick: u64,
        missing: Vec<(Side, u32)>,
    },
    /// The schedule opened a round on this tick and the organizer formed none: the world
    /// node would wait for it until the deadline.
    #[error("tick {tick}: round {round} opened but no assignment came")]
    NoAssignment { tick: u64, round: u32 },
    #[error("writing the trace: {0}")]
    Trace(#[from] std::io::Error),
}

/// Where an episode's time goes (filled by [`run_episode_profiled`]), plus the inputs and
/// outputs of its first coalition round for the kernel micro-benchmarks.
#[derive(Debug, Default, Clone)]
pub struct Profile {
    /// Organizer: states and responses, including each round's memberships, grouping,
    /// coalitions and payoff maps.
    pub organizer: Duration,
    /// Pursuers: outcomes, inquiries, assignments and maps (Q-learning runs here or at the
    /// first move after a map).
    pub pursuer_round: Duration,
    /// Pursuers: choosing moves from states.
    pub pursuer_move: Duration,
    pub evaders: Duration,
    pub world: Duration,
    pub iterations: u64,
    pub rounds: u32,
    pub pursuer_ticks: u64,
    pub first_inquiry: Option<CoalitionInquiry>,
    pub first_responses: Vec<InquiryResponse>,
    pub first_maps: Vec<PayoffMap>,
}

fn timed<T>(
    slot: &mut Option<&mut Profile>,
    pick: fn(&mut Profile) -> &mut Duration,
    f: impl FnOnce() -> T,
) -> T {
    match slot {
        Some(p) => {
            let start = Instant::now();
            let out = f();
            *pick(p) += start.elapsed();
            out
        }
        None => f(),
    }
}

/// Sees what the episode sees, in the order the bus delivers it, without taking part: the
/// world state of every tick (before any agent answers it) and every organizer message (as it
/// reaches the pursuers). Figures and checks hook in here rather than re-running the loop.
pub trait Observer {
    fn on_world_state(&mut self, _state: &WorldState) {}
    fn on_organizer(&mut self, _out: &OrganizerOutput) {}
}

/// What one coalition round published, with the world state of the tick it opened.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundSnapshot {
    pub state: WorldState,
    pub inquiry: CoalitionInquiry,
    pub assignment: CoalitionAssignment,
    /// One per group, in the order the organizer published them.
    pub maps: Vec<PayoffMap>,
}

/// An [`Observer`] that keeps round `round`: its inquiry, assignment and maps, and the state
/// of the tick that opened it.
#[derive(Debug, Clone)]
pub struct RoundRecorder {
    round: u32,
    /// The latest state seen: a round opens on a state, so when its inquiry arrives this is
    /// the state it was opened on.
    last_state: Option<WorldState>,
    opened: Option<(WorldState, CoalitionInquiry)>,
    assignment: Option<CoalitionAssignment>,
    maps: Vec<PayoffMap>,
}

impl RoundRecorder {
    pub fn new(round: u32) -> Self {
        Self {
            round,
            last_state: None,
            opened: None,
            assignment: None,
            maps: Vec::new(),
        }
    }

    /// The round, once it was opened and formed; `None` if the episode ended before.
    pub fn snapshot(self) -> Option<RoundSnapshot> {
        let (state, inquiry) = self.opened?;
        Some(RoundSnapshot {
            state,
            inquiry,
            assignment: self.assignment?,
            maps: self.maps,
        })
    }
}

impl Observer for RoundRecorder {
    fn on_world_state(&mut self, state: &WorldState) {
        // Only needed until the round opens; later states are not worth the copies.
        if self.opened.is_none() {
            self.last_state = Some(state.clone());
        }
    }

    fn on_organizer(&mut self, out: &OrganizerOutput) {
        match out {
            OrganizerOutput::Inquiry(q) if q.round == self.round => {
                if let Some(state) = self.last_state.take() {
                    debug_assert_eq!(state.tick, q.tick, "a round opens on the state it sees");
                    self.opened = Some((state, q.clone()));
                }
            }
            OrganizerOutput::Assignment(a) if a.round == self.round => {
                self.assignment = Some(a.clone())
            }
            OrganizerOutput::PayoffMap(m) if m.round == self.round => self.maps.push(m.clone()),
            _ => {}
        }
    }
}

enum Message {
    Organizer(OrganizerOutput),
    Pursuer(PursuerOutput),
}

/// Runs an episode to its end. `trace`, if given, receives the JSONL trace (docs/TRACE.md).
pub fn run_episode(
    scenario: &Scenario,
    trace: Option<&mut dyn Write>,
) -> Result<EpisodeRun, EpisodeError> {
    run_episode_profiled(scenario, trace, None)
}

/// [`run_episode`], measuring where the time goes when `profile` is given (the run itself is
/// the same: timing never feeds back into the machines).
pub fn run_episode_profiled(
    scenario: &Scenario,
    trace: Option<&mut dyn Write>,
    profile: Option<&mut Profile>,
) -> Result<EpisodeRun, EpisodeError> {
    run_episode_observed(scenario, trace, profile, None)
}

/// [`run_episode_profiled`], showing the episode to `observer` as it goes (observing never
/// feeds back into the machines either).
pub fn run_episode_observed(
    scenario: &Scenario,
    mut trace: Option<&mut dyn Write>,
    mut profile: Option<&mut Profile>,
    mut observer: Option<&mut dyn Observer>,
) -> Result<EpisodeRun, EpisodeError> {
    let mut world = WorldMachine::new(scenario);
    let lower_bound = crate::bound::lower_bound(&world);
    let mut organizer = OrganizerMachine::new(scenario);
    let mut pursuers: Vec<PursuerMachine> = (0..scenario.agents.pursuers)
        .map(|id| PursuerMachine::new(scenario, id))
        .collect();
    let mut evaders: Vec<EvaderMachine> = (0..scenario.agents.evaders)
        .map(|id| EvaderMachine::new(scenario, id))
        .collect();
    if let Some(t) = trace.as_deref_mut() {
        let header = world.trace_header(
            scenario.organizer.case.name(),
            scenario.seed,
            &scenario.name,
        );
        writeln!(t, "{header}")?;
        writeln!(t, "{}", world.trace_line(&[]))?;
    }
    // The world node's record of the rounds, kept the same way here, so that both runners
    // count rounds and flexibility from the same assignments by the same code.
    let mut ledger = RoundLedger::new(scenario.organizer.reorganize_on_capture);
    let mut rewards_so_far = 0u64;
    let mut reward_curve = Vec::new();
    loop {
        let state = world.state();
        let tick = state.tick;
        if let Some(o) = observer.as_deref_mut() {
            o.on_world_state(&state);
        }
        let reject = |who: &str, why: String| EpisodeError::Rejected {
            tick,
            who: who.to_string(),
            why,
        };
        let mut book = world.move_book();
        let mut bus: VecDeque<Message> = VecDeque::new();
        let opened = timed(
            &mut profile,
            |p| &mut p.organizer,
            || organizer.on_world_state(&state),
        );
        for out in opened.map_err(|e| reject("organizer", e.to_string()))? {
            bus.push_back(Message::Organizer(out));
        }
        if state.finished {
            break;
        }
        for p in &mut pursuers {
            let outs = timed(
                &mut profile,
                |p| &mut p.pursuer_move,
                || p.on_world_state(&state),
            );
            for out in outs.map_err(|e| reject("pursuer", e.to_string()))? {
                bus.push_back(Message::Pursuer(out));
            }
        }
        let mut moves: Vec<Move> = Vec::new();
        for e in &mut evaders {
            let m = timed(
                &mut profile,
                |p| &mut p.evaders,
                || e.on_world_state(&state),
            );
            if let Some(m) = m.map_err(|e| reject("evader", e.to_string()))? {
                moves.push(m);
            }
        }
        while let Some(message) = bus.pop_front() {
            match message {
                Message::Organizer(out) => {
                    if let Some(prof) = profile.as_deref_mut() {
                        record_first_round(prof, &out);
                    }
                    if let Some(o) = observer.as_deref_mut() {
                        o.on_organizer(&out);
                    }
                    if let OrganizerOutput::Assignment(a) = &out {
                        if !ledger.record(a) {
                            return Err(reject(
                                "world",
                                format!(
                                    "assignment of round {} ahead of the next round {}",
                                    a.round,
                                    ledger.next_round()
                                ),
                            ));
                        }
                    }
                    let mut replies = Vec::new();
                    for p in &mut pursuers {
                        let started = profile.is_some().then(Instant::now);
                        let r = match &out {
                            OrganizerOutput::Outcome(o) => {
                                if p.id() == 0 {
                                    let handed: u64 =
                                        o.outcomes.iter().map(|x| u64::from(x.rewards)).sum();
                                    rewards_so_far += handed;
                                    reward_curve.push((o.tick, rewards_so_far));
                                }
                                p.on_outcome(o)
                            }
                            OrganizerOutput::Inquiry(q) => p.on_inquiry(q),
                            OrganizerOutput::Assignment(a) => p.on_assignment(a),
                            OrganizerOutput::PayoffMap(m) => p.on_payoff_map(m),
                        };
                        if let (Some(prof), Some(t)) = (profile.as_deref_mut(), started) {
                            prof.pursuer_round += t.elapsed();
                        }
                        replies.extend(r.map_err(|e| reject("pursuer", e.to_string()))?);
                    }
                    bus.extend(replies.into_iter().map(Message::Pursuer));
                }
                Message::Pursuer(PursuerOutput::Response(r)) => {
                    if let Some(prof) = profile.as_deref_mut() {
                        let first = prof
                            .first_inquiry
                            .as_ref()
                            .is_some_and(|q| q.round == r.round);
                        if first && prof.first_maps.is_empty() {
                            prof.first_responses.push(r.clone());
                        }
                    }
                    let outs = timed(
                        &mut profile,
                        |p| &mut p.organizer,
                        || organizer.on_response(&r),
                    );
                    for out in outs.map_err(|e| reject("organizer", e.to_string()))? {
                        bus.push_back(Message::Organizer(out));
                    }
                }
                Message::Pursuer(PursuerOutput::Move(m)) => moves.push(m),
            }
        }
        // Every message of the tick is delivered: a round the schedule opens on it must be in.
        if let Some(round) = ledger.awaited(&state) {
            return Err(EpisodeError::NoAssignment { tick, round });
        }
        for m in &moves {
            book.accept(m).map_err(|e| {
                reject(
                    "world",
                    format!("{e} (agent {} role {})", m.agent_id, m.role),
                )
            })?;
        }
        if !book.is_complete() {
            return Err(EpisodeError::Stalled {
                tick,
                missing: book.missing(),
            });
        }
        if let Some(prof) = profile.as_deref_mut() {
            prof.pursuer_ticks += pursuers.len() as u64;
        }
        let report = timed(&mut profile, |p| &mut p.world, || world.step(&book));
        if let Some(t) = trace.as_deref_mut() {
            writeln!(t, "{}", world.trace_line(&report.captured))?;
        }
    }
    let result = EpisodeResult::of(scenario, world.outcome(), &ledger);
    if let Some(prof) = profile {
        prof.iterations += result.iterations;
        prof.rounds += result.rounds;
    }
    Ok(EpisodeRun {
        result,
        lower_bound,
        reward_curve,
    })
}

fn record_first_round(profile: &mut Profile, out: &OrganizerOutput) {
    match out {
        OrganizerOutput::Inquiry(q) if profile.first_inquiry.is_none() => {
            profile.first_inquiry = Some(q.clone())
        }
        OrganizerOutput::PayoffMap(m)
            if profile
                .first_inquiry
                .as_ref()
                .is_some_and(|q| q.round == m.round) =>
        {
            profile.first_maps.push(m.clone())
        }
        _ => {}
    }
}
