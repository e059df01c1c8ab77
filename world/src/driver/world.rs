//! The world's protocol: wait until every expected node has said hello, then run the episode
//! in lockstep. Each tick publishes the state, collects one move per live agent into a
//! `MoveBook` (and, on a tick that opens a coalition round, the round's assignment), steps the
//! `WorldMachine` and publishes the next state. Lost samples are repaired by re-publishing a
//! state whose moves are late (agents answer a repeat by re-sending); an agent still silent at
//! the per-tick deadline stays in place for that tick. At the end the final state goes out a
//! few times (the agents end on it), then the result. A run of several episodes (a
//! `RunPlan`) goes straight on to the next episode after each result, on the same nodes:
//! its first state moves every agent to it.

use super::checkpoint::{encode_book, plan_digest, Checkpoint, SavedReport, TickRecord};
use super::{
    describe, reason, Admit, Announcement, Backoff, Driver, Ending, Endpoint, Episodes, Guard,
    Level, Outbox, Output, Peer, Report, Sender, Timeouts, REJECTION_LOG_PERIOD,
};
use crate::coalition_checks::{self, Counts};
use crate::moves::{MoveBook, MoveRejection};
use crate::plan::RunPlan;
use crate::result::{EpisodeResult, Timing};
use crate::rules::Side;
use crate::schedule::RoundLedger;
use crate::{Scenario, WorldMachine};
use pursuit_msgs::builtin_interfaces::Time;
use pursuit_msgs::std_msgs::Header;
use pursuit_msgs::{
    topics, CoalitionAssignment, Hello, Message, Move, RejectionCount, RejectionCounts, WorldState,
};
use std::time::{Duration, Instant};

/// How the world paces its repairs and reports.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    pub timeouts: Timeouts,
    /// Least wait before re-publishing a state whose moves are missing; the first wait is
    /// twice the recent typical tick when that is longer, and the gap then doubles up to
    /// `resend_max`.
    pub resend: Duration,
    pub resend_max: Duration,
    /// A progress line every this many ticks, 0 for none.
    pub progress_every: u64,
    /// How the nodes are laid out and in how many processes, for the result's `timing`.
    pub layout: String,
    pub processes: u32,
    /// Overrides the scenario's `world.tick_period_ms` (the world node's flag and parameter).
    pub tick_period: Option<Duration>,
    /// The run id every message of the run carries (docs/PROTOCOL.md, "Who speaks for a
    /// role"): drawn by the node for each run, given here so the driver draws nothing.
    pub run_id: u32,
    /// What the states' header stamps say.
    pub stamps: StampClock,
    /// Whether each tick's checkpoint is produced (`Output::Checkpoint`): the world node's
    /// `--checkpoint`; off in the in-process runner, which has nothing to resume.
    pub checkpoints: bool,
}

/// The clock a state's `header.stamp` is read from (docs/PROTOCOL.md, "Stamps"). Either way a
/// state is stamped once, when its tick opens, and every repeat carries the same stamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampClock {
    /// The sim time of the tick, the value /clock carries with it (tick x the sim step): a
    /// node with `use_sim_time`, and the in-process runner, whose states are then the same
    /// bytes in every run.
    Sim,
    /// The node's clock without `use_sim_time`: wall time. The pump reads the wall clock once,
    /// `unix` (since the Unix epoch) at `at`, and the driver dates every later instant from
    /// that pair, so it reads no clock itself.
    Wall { at: Instant, unix: Duration },
}

impl StampClock {
    /// The stamp of a state opened at `now` whose sim time is `sim`.
    pub fn stamp(&self, now: Instant, sim: Duration) -> Time {
        let t = match *self {
            StampClock::Sim => sim,
            StampClock::Wall { at, unix } => match now.checked_duration_since(at) {
                Some(d) => unix + d,
                None => unix.saturating_sub(at - now),
            },
        };
        Time::from_nanos(t.as_nanos())
    }
}

impl WorldConfig {
    /// The world node's defaults.
    pub fn new(timeouts: Timeouts) -> Self {
        Self {
            timeouts,
            resend: Duration::from_millis(10),
            resend_max: Duration::from_millis(250),
            progress_every: 50,
            layout: "process".to_string(),
            processes: 0,
            tick_period: None,
            run_id: 0,
            stamps: StampClock::Sim,
            checkpoints: false,
        }
    }
}

/// How often the final state is published before the result (the agents end on it).
const FINAL_REPEATS: u32 = 3;
const FINAL_GAP: Duration = Duration::from_millis(50);
/// Weight of the newest tick in the moving average of tick times.
const TYPICAL_WEIGHT: f64 = 0.1;

/// Who has said hello.
struct Roster {
    organizer: bool,
    pursuers: Vec<bool>,
    evaders: Vec<bool>,
    last: String,
}

impl Roster {
    fn new(scenario: &Scenario) -> Self {
        Self {
            organizer: false,
            pursuers: vec![false; scenario.agents.pursuers as usize],
            evaders: vec![false; scenario.agents.evaders as usize],
            last: String::new(),
        }
    }

    fn expected(&self) -> usize {
        1 + self.pursuers.len() + self.evaders.len()
    }

    /// Records a hello: `None` for one that names no expected node, else whether it is the
    /// node's first.
    fn mark(&mut self, h: &Hello) -> Option<bool> {
        self.slot(h).map(|s| !std::mem::replace(s, true))
    }

    fn slot(&mut self, h: &Hello) -> Option<&mut bool> {
        match h.role {
            Hello::ROLE_ORGANIZER => Some(&mut self.organizer),
            Hello::ROLE_PURSUER => self.pursuers.get_mut(h.id as usize),
            Hello::ROLE_EVADER => self.evaders.get_mut(h.id as usize),
            _ => None,
        }
    }

    fn is_complete(&self) -> bool {
        self.organizer && self.pursuers.iter().chain(&self.evaders).all(|s| *s)
    }

    fn missing(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.organizer {
            out.push("organizer".to_string());
        }
        let each = |v: &[bool], name: &str| -> Vec<String> {
            v.iter()
                .enumerate()
                .filter(|(_, seen)| !**seen)
                .map(|(i, _)| format!("{name}_{i}"))
                .collect()
        };
        out.extend(each(&self.pursuers, "pursuer"));
        out.extend(each(&self.evaders, "evader"));
        out
    }

    fn missing_text(&self) -> String {
        let m = self.missing();
        const SHOWN: usize = 12;
        if m.len() <= SHOWN {
            m.join(", ")
        } else {
            format!("{} and {} more", m[..SHOWN].join(", "), m.len() - SHOWN)
        }
    }
}

/// One tick being played: its state, the moves in so far and the repair timers.
struct Tick {
    state: WorldState,
    book: MoveBook,
    started: Instant,
    backoff: Backoff,
    deadline: Instant,
    /// The coalition round this tick opens and whose assignment is not in yet.
    awaited: Option<u32>,
    /// Whether the state had to be re-published.
    late: bool,
}

enum Phase {
    Joining {
        deadline: Instant,
    },
    Ticking(Box<Tick>),
    /// A paced run between ticks: the next state goes out at `until`.
    Pacing {
        until: Instant,
    },
    /// The final state has gone out `sent` times; the next repeat (or the result) at `next`.
    Finishing {
        sent: u32,
        next: Instant,
    },
    Done,
}

/// Counters reported at the end.
#[derive(Debug, Default, Clone)]
pub struct WorldStats {
    /// Wall time of each tick, from publishing its state to having its moves, in ms.
    pub tick_ms: Vec<f64>,
    pub republished: u64,
    pub late_ticks: u64,
    /// Moves refused (not the echoes of re-sending).
    pub rejected_moves: u64,
    /// Assignments refused: malformed, or ahead of the schedule.
    pub rejected_assignments: u64,
}

pub struct WorldDriver {
    /// The current episode's scenario.
    scenario: Scenario,
    episodes: Episodes,
    config: WorldConfig,
    machine: WorldMachine,
    rounds: RoundLedger,
    roster: Roster,
    phase: Phase,
    out: Outbox,
    stats: WorldStats,
    /// A moving average of the recent ticks that needed no re-send, for the first re-send.
    typical_tick: Option<Duration>,
    launched: Instant,
    joined: Option<Instant>,
    /// When the current episode's first state went out.
    episode_started: Instant,
    /// Ticks of the run's earlier episodes (each from tick 0 to its final tick), for the sim
    /// time.
    ticks_before: u64,
    first_tick: Option<Duration>,
    last_tick_end: Option<Instant>,
    /// The last state opened, stamped: the final repeats send it again as it was.
    last_state: WorldState,
    endpoints: Vec<Endpoint>,
    /// Who speaks for which node: each bound at its hello.
    guard: Guard,
    /// When the rejection counters were last published, and whether they changed since.
    counters_sent: Option<Instant>,
    counters_changed: bool,
    /// The current episode's moves so far, as its checkpoints keep them.
    moves: Vec<String>,
    /// The run's earlier episodes' reports, for the checkpoints.
    reports: Vec<SavedReport>,
    /// Trace lines emitted over the run (the checkpoint tells the node where to cut).
    trace_lines: u64,
    /// What the checkpoint journal holds already, so each tick appends only its change.
    journal: Journal,
    /// Resumed from a checkpoint: the stamp the first state keeps, and whether its tick has
    /// yet to close (it waits as long as a join for the moves: the agents discover the new
    /// participant first).
    resumed_stamp: Option<Time>,
    resumed_tick: bool,
    plan_digest: String,
    /// Organizer failover, when the scenario has it.
    failover: Option<Failover>,
}

/// What the world's checkpoint journal holds (see `checkpoint`): whether it has this episode's
/// start (a world resumed or an episode begun writes a new journal), the first round its
/// ledger has not given out, and the bindings and epochs as last written.
#[derive(Default)]
struct Journal {
    started: bool,
    rounds_from: u32,
    bound: Vec<(String, String)>,
    epochs: usize,
}

/// What the world keeps for organizer failover (docs/PROTOCOL.md, "Organizer failover").
struct Failover {
    /// How long a round may wait for the organizer before its role moves on.
    after: Duration,
    /// The organizer's epoch: 0 for the organizer of the join.
    epoch: u32,
    /// Since when a coalition round has waited for the organizer in vain (across ticks: the
    /// tick's deadline may pass first).
    silent_since: Option<Instant>,
    /// The last tick each pursuer's move came in for: the live pursuers are those of the
    /// latest tick any moved in.
    last_moved: Vec<Option<u64>>,
    /// The world's own latest announcement (a DDS reader may hear its own participant's
    /// writer).
    announced: Option<pursuit_msgs::Hello>,
    /// The epochs announced, for the result's log: (epoch, pursuer, tick).
    history: Vec<(u32, u32, u64)>,
}

impl WorldDriver {
    /// A world that starts waiting for hellos at `now`; `launched` is when its process
    /// started, from which the result's `timing` counts the join. The run is `plan`'s
    /// episodes in turn.
    pub fn new(plan: RunPlan, config: WorldConfig, launched: Instant, now: Instant) -> Self {
        let mut world = Self::build(plan, config, launched, now);
        let scenario = &world.scenario;
        let text = format!(
            "episode `{}` ({}, seed {}{}): waiting for {} nodes",
            scenario.name,
            scenario.organizer.case,
            scenario.seed,
            match world.episodes.plan().len() {
                1 => String::new(),
                n => format!(", the first of {n}"),
            },
            world.roster.expected()
        );
        world.out.log(Level::Info, text);
        let run = format!("run id {}", world.config.run_id);
        world.out.log(Level::Info, run);
        world
    }

    /// A world that goes on with the run of `checkpoint` (the bytes of a
    /// [`Checkpoint`] file) at `now`: the machine rebuilt by replaying the episode's moves,
    /// the rounds, the bound participants and the earlier results as they were, and the
    /// checkpoint's tick opened again at once (the agents answer its state as a repeat).
    /// `config.run_id` is replaced by the checkpoint's. Refused, with the one-line reason,
    /// when the checkpoint is corrupt, foreign or of another run plan.
    pub fn resume(
        plan: RunPlan,
        mut config: WorldConfig,
        checkpoint: &[u8],
        launched: Instant,
        now: Instant,
    ) -> Result<Self, String> {
        let cp = Checkpoint::decode(checkpoint)?;
        let machine = cp.replay(&plan)?;
        let bindings = cp.bindings()?;
        let last_moved = cp.last_moved(plan.base().agents.pursuers);
        config.run_id = cp.run_id;
        let mut world = Self::build(plan, config, launched, now);
        world.scenario = world.episodes.start(cp.episode);
        world.machine = machine;
        world.rounds = cp.rounds;
        world.ticks_before = cp.ticks_before;
        world.moves = cp.moves;
        world.trace_lines = cp.trace_lines;
        for (peer, p) in bindings {
            world.guard.restore(peer, p);
        }
        let organizer = world.guard.bound(Peer::Organizer);
        if let Some(f) = &mut world.failover {
            // The epoch goes on where it was, bound to whom it was announced for.
            f.last_moved = last_moved;
            if let (Some(&(epoch, pursuer, _)), Some(participant)) = (cp.epochs.last(), organizer) {
                f.epoch = epoch;
                let a = Announcement {
                    epoch,
                    pursuer,
                    participant,
                };
                f.announced = Some(a.to_hello());
            }
            f.history = cp.epochs.clone();
        }
        if cp.torn {
            world.out.log(
                Level::Warn,
                format!(
                    "the checkpoint's last record was cut short (the world died writing it); \
                     tick {} opens again",
                    cp.tick
                ),
            );
        }
        world.joined = Some(now);
        world.resumed_stamp = Some(cp.stamp);
        world.resumed_tick = true;
        world.out.log(
            Level::Info,
            format!(
                "resumed from a checkpoint: run id {}, episode {} of {}, tick {}{}",
                cp.run_id,
                cp.episode + 1,
                world.episodes.plan().len(),
                cp.tick,
                match cp.epochs.last() {
                    Some((epoch, pursuer, _)) => {
                        format!(", organizer epoch {epoch} (pursuer_{pursuer})")
                    }
                    None => String::new(),
                }
            ),
        );
        for r in &cp.reports {
            world.out.push(Output::Report(Box::new(Report {
                episode: r.episode,
                result: r.result.clone(),
                timing: r.timing.clone(),
            })));
        }
        world.reports = cp.reports;
        world.out.set_episode(cp.episode);
        world.episode_started = now;
        world.open_tick(now);
        Ok(world)
    }

    fn build(plan: RunPlan, config: WorldConfig, launched: Instant, now: Instant) -> Self {
        let scenario = &plan.scenario(0);
        let agents = (scenario.agents.pursuers + scenario.agents.evaders) as usize;
        let endpoints = vec![
            Endpoint::read(&topics::HELLO, 1 + agents),
            Endpoint::read(&topics::MOVES, agents),
            Endpoint::read(&topics::ASSIGNMENT, 1),
            Endpoint::write(&topics::WORLD_STATE, 1 + agents),
            Endpoint::write(&topics::RESULT, 0),
            Endpoint::write(&topics::CLOCK, 0),
            Endpoint::write(&topics::REJECTIONS, 0),
        ];
        let failover = scenario.organizer.failover_after().map(|after| Failover {
            after,
            epoch: 0,
            silent_since: None,
            last_moved: vec![None; scenario.agents.pursuers as usize],
            announced: None,
            history: Vec::new(),
        });
        let mut endpoints = endpoints;
        if failover.is_some() {
            // The epoch announcements.
            endpoints.push(Endpoint::write(&topics::HELLO, 0));
        }
        let roster = Roster::new(scenario);
        let mut out = Outbox::default();
        out.set_run(config.run_id);
        Self {
            machine: WorldMachine::new(scenario),
            rounds: RoundLedger::new(scenario.organizer.reorganize_on_capture),
            roster,
            phase: Phase::Joining {
                deadline: now + config.timeouts.join_timeout,
            },
            out,
            stats: WorldStats::default(),
            typical_tick: None,
            launched,
            joined: None,
            episode_started: now,
            ticks_before: 0,
            first_tick: None,
            last_tick_end: None,
            last_state: WorldState::default(),
            endpoints,
            guard: Guard::for_world(config.run_id),
            counters_sent: None,
            counters_changed: false,
            moves: Vec::new(),
            reports: Vec::new(),
            trace_lines: 0,
            journal: Journal::default(),
            resumed_stamp: None,
            resumed_tick: false,
            plan_digest: plan_digest(&plan),
            failover,
            scenario: scenario.clone(),
            episodes: Episodes::new(plan),
            config,
        }
    }

    /// The current episode.
    pub fn episode(&self) -> u32 {
        self.episodes.current()
    }

    /// The machine, for the pump's checks and the in-process runner's bound.
    pub fn machine(&self) -> &WorldMachine {
        &self.machine
    }

    pub fn stats(&self) -> &WorldStats {
        &self.stats
    }

    /// Rounds given up on (their assignment never came before the tick's deadline).
    pub fn rounds(&self) -> &RoundLedger {
        &self.rounds
    }

    /// A hello binds its node to the sender's participant: from then on only that
    /// participant speaks for the node.
    fn on_hello(&mut self, now: Instant, message: &Message, h: &Hello, from: Sender) {
        let failover_on = self.failover.is_some();
        if failover_on && Announcement::claims_epoch(h) {
            // Only the world announces an epoch; its own announcement may come back to it.
            let own = self
                .failover
                .as_ref()
                .is_some_and(|f| f.announced.as_ref() == Some(h));
            if !own {
                self.reject(now, reason::EPOCH_NOT_WORLDS, from, || {
                    Announcement::refusal(h)
                });
            }
            return;
        }
        let peer = Peer::of(message).filter(|_| self.roster.slot(h).is_some());
        let Some(peer) = peer else {
            self.reject(now, reason::UNKNOWN_NODE, from, || {
                format!(
                    "hello of role {} id {} `{}` rejected: {}",
                    h.role,
                    h.id,
                    h.node_name,
                    reason::UNKNOWN_NODE
                )
            });
            return;
        };
        if !self.guard.bind(peer, from) {
            self.reject(now, reason::IMPOSTOR, from, || {
                format!(
                    "hello for {peer} (`{}`) rejected: {}",
                    h.node_name,
                    reason::IMPOSTOR
                )
            });
            return;
        }
        if !matches!(self.phase, Phase::Joining { .. }) {
            return;
        }
        if self.roster.mark(h) == Some(true) {
            self.roster.last = h.node_name.clone();
        }
        if self.roster.is_complete() {
            self.join(now);
        }
    }

    /// Counts and logs a refused sample (rate-limited), and publishes the counters when due.
    fn reject(
        &mut self,
        now: Instant,
        why: &'static str,
        from: Sender,
        what: impl FnOnce() -> String,
    ) {
        self.out.reject(now, why, from, what);
        self.counters_changed = true;
        self.publish_counters(now, false);
    }

    /// Publishes the rejection counters if they changed and the last went out at least a
    /// second ago, or (`force`, at the end of the run) at once.
    fn publish_counters(&mut self, now: Instant, force: bool) {
        let due = self.counters_changed
            && self
                .counters_sent
                .is_none_or(|t| now >= t + REJECTION_LOG_PERIOD);
        if !(due || force) {
            return;
        }
        let r = self.out.rejections();
        let counters = RejectionCounts {
            total: r.total(),
            counts: r
                .entries()
                .map(|(why, from, count)| RejectionCount {
                    reason: why.to_string(),
                    publisher: from.to_string(),
                    count,
                })
                .collect(),
            ..RejectionCounts::default()
        };
        self.out.publish(Message::Rejections(counters));
        self.counters_sent = Some(now);
        self.counters_changed = false;
    }

    fn join(&mut self, now: Instant) {
        self.joined = Some(now);
        self.out.stamp("hellos", 0, now);
        self.out.stamp("joined", 0, now);
        self.out.log(
            Level::Info,
            format!(
                "all {} nodes joined after {:.3} s (the last hello from {})",
                self.roster.expected(),
                (now - self.launched).as_secs_f64(),
                self.roster.last
            ),
        );
        self.start_episode(now);
    }

    /// Opens the current episode: its trace header and first line, then its first tick.
    fn start_episode(&mut self, now: Instant) {
        self.journal.started = false;
        self.out.set_episode(self.episodes.current());
        self.episode_started = now;
        self.first_tick = None;
        self.last_tick_end = None;
        let header = self.machine.trace_header(
            self.scenario.organizer.case.name(),
            self.scenario.seed,
            &self.scenario.name,
        );
        self.trace(header);
        self.trace(self.machine.trace_line(&[]));
        self.open_tick(now);
    }

    fn trace(&mut self, line: serde_json::Value) {
        self.trace_lines += 1;
        self.out.push(Output::Trace(line));
    }

    /// The checkpoint of the tick that opens with `state`, before `state` goes out: a new
    /// journal as an episode starts or a resumed world opens its first tick, else the tick's
    /// record (the moves of the tick that closed, and what else changed).
    fn checkpoint(&mut self, state: &WorldState) {
        if !self.config.checkpoints {
            return;
        }
        let bound: Vec<(String, String)> = self
            .guard
            .bindings()
            .map(|(peer, p)| (peer.to_string(), hex::encode(p)))
            .collect();
        let epochs = self.epochs().to_vec();
        let j = &mut self.journal;
        let write = match self.moves.last() {
            Some(moves) if j.started => TickRecord {
                tick: state.tick,
                moves: moves.clone(),
                rounds: self.rounds.since(j.rounds_from),
                trajectory_hash: self.machine.outcome().trajectory_hash,
                stamp: state.header.stamp,
                trace_lines: self.trace_lines,
                bound: (bound != j.bound).then(|| bound.clone()),
                epochs: (epochs.len() != j.epochs).then(|| epochs.clone()),
            }
            .append(),
            _ => Checkpoint {
                plan: self.plan_digest.clone(),
                run_id: self.config.run_id,
                episode: self.episodes.current(),
                ticks_before: self.ticks_before,
                tick: state.tick,
                moves: self.moves.clone(),
                rounds: self.rounds.clone(),
                trajectory_hash: self.machine.outcome().trajectory_hash,
                stamp: state.header.stamp,
                bound: bound.clone(),
                epochs: epochs.clone(),
                reports: self.reports.clone(),
                trace_lines: self.trace_lines,
                torn: false,
            }
            .start(),
        };
        *j = Journal {
            started: true,
            rounds_from: self.rounds.saved_to(),
            bound,
            epochs: epochs.len(),
        };
        self.out.push(Output::Checkpoint(write));
    }

    /// Publishes the machine's current state and starts waiting for its answers, or, when it
    /// is the final state, starts the final repeats.
    fn open_tick(&mut self, now: Instant) {
        let sim = self.sim_time();
        let mut state = self.machine.state();
        let stamp = match self.resumed_stamp.take() {
            Some(stamp) => stamp,
            None => self.config.stamps.stamp(now, sim),
        };
        state.header = Header::map(stamp);
        self.last_state = state.clone();
        let episode = self.episodes.current();
        self.out.push(Output::Clock(sim));
        self.checkpoint(&state);
        if state.finished && self.episodes.is_last() {
            self.phase = Phase::Finishing { sent: 0, next: now };
            self.on_finishing(now);
            return;
        }
        if state.finished {
            // Not the run's last episode: the final state once, the result, and on to the
            // next, whose first state ends this one for every agent that missed both.
            self.out.publish(Message::WorldState(state.clone()));
            self.end_episode(now);
            let next = self.episodes.start(episode + 1);
            self.out.log(
                Level::Info,
                format!(
                    "episode {} of {}: {}, seed {}",
                    episode + 2,
                    self.episodes.plan().len(),
                    next.organizer.case,
                    next.seed
                ),
            );
            self.ticks_before += self.machine.tick() + 1;
            self.moves.clear();
            self.machine = WorldMachine::new(&next);
            self.rounds = RoundLedger::new(next.organizer.reorganize_on_capture);
            if let Some(f) = &mut self.failover {
                // The epoch (and whom it binds) stays for the run; the ticks start again.
                f.silent_since = None;
                f.last_moved.iter_mut().for_each(|t| *t = None);
            }
            self.scenario = next;
            self.start_episode(now);
            return;
        }
        self.out.stamp("state", state.tick, now);
        self.out.publish(Message::WorldState(state.clone()));
        let awaited = self.rounds.awaited(&state);
        self.phase = Phase::Ticking(Box::new(Tick {
            book: self.machine.move_book(),
            started: now,
            backoff: Backoff::new(self.first_resend(), self.config.resend_max, now),
            deadline: now
                + if std::mem::take(&mut self.resumed_tick) {
                    self.config.timeouts.join_timeout
                } else {
                    self.config.timeouts.deadline
                },
            awaited,
            late: false,
            state,
        }));
        self.watch_organizer(now);
        self.close_tick_if_complete(now);
    }

    /// Re-publishing a state makes every agent answer again, so doing it before the answers
    /// could normally have arrived only adds load: on a busy machine (forty processes on two
    /// cores) the normal tick is several milliseconds. The first re-send therefore waits twice
    /// the recent typical tick, and never less than the configured least wait.
    fn first_resend(&self) -> Duration {
        let adaptive = self.typical_tick.map_or(Duration::ZERO, |t| t * 2);
        adaptive.max(self.config.resend).min(self.config.resend_max)
    }

    fn on_move(&mut self, now: Instant, m: &Move, from: Sender) {
        let Phase::Ticking(tick) = &mut self.phase else {
            return;
        };
        match tick.book.accept(m) {
            Ok(()) => {
                if let Some(f) = &mut self.failover {
                    if m.role == Move::ROLE_PURSUER {
                        if let Some(t) = f.last_moved.get_mut(m.agent_id as usize) {
                            *t = Some(m.tick);
                        }
                    }
                }
            }
            // The expected echoes of re-sending: repeats, and answers to an earlier tick's
            // state that arrive after the world moved on.
            Err(MoveRejection::Duplicate) => {}
            Err(MoveRejection::WrongTick { got, expected }) if got < expected => {}
            Err(e) => {
                self.stats.rejected_moves += 1;
                let t = tick.book.tick();
                self.reject(now, reason::INVALID, from, || {
                    format!("tick {t}: move from {} rejected: {e}", sender(m))
                });
            }
        }
        self.close_tick_if_complete(now);
    }

    fn on_assignment(&mut self, now: Instant, a: &CoalitionAssignment, from: Sender) {
        if matches!(self.phase, Phase::Done) {
            return;
        }
        let counts = Counts {
            pursuers: self.scenario.agents.pursuers,
            evaders: self.scenario.agents.evaders,
        };
        if let Err(e) = coalition_checks::assignment(counts, a) {
            self.stats.rejected_assignments += 1;
            self.reject(now, reason::INVALID, from, || {
                format!("assignment of round {} rejected: {e}", a.round)
            });
            return;
        }
        if !self.rounds.record(a) {
            self.stats.rejected_assignments += 1;
            let next = self.rounds.next_round();
            self.reject(now, reason::INVALID, from, || {
                format!(
                    "assignment of round {} ignored: the next round to open is {next}",
                    a.round
                )
            });
            return;
        }
        if let Some(f) = &mut self.failover {
            f.silent_since = None;
        }
        if let Phase::Ticking(tick) = &mut self.phase {
            tick.awaited = self.rounds.awaited(&tick.state);
        }
        self.close_tick_if_complete(now);
    }

    /// A tick waits for a round's assignment: the organizer's silence starts (if it has not
    /// already, on an earlier tick).
    fn watch_organizer(&mut self, now: Instant) {
        let waiting = matches!(&self.phase, Phase::Ticking(t) if t.awaited.is_some());
        if let Some(f) = &mut self.failover {
            if waiting && f.silent_since.is_none() {
                f.silent_since = Some(now);
            }
        }
    }

    /// When the organizer has been silent past the failover deadline: the epoch moves on to
    /// the live pursuer of lowest id, announced on the hello topic, and the round is waited
    /// for again, now from that pursuer's participant.
    fn fail_over_if_due(&mut self, now: Instant) {
        let Some(f) = &mut self.failover else {
            return;
        };
        let Some(since) = f.silent_since else {
            return;
        };
        if now < since + f.after {
            return;
        }
        let latest = f.last_moved.iter().flatten().max().copied();
        let current = self.guard.bound(Peer::Organizer);
        let successor = (0..f.last_moved.len() as u32).find(|&id| {
            latest.is_some()
                && f.last_moved[id as usize] == latest
                && self
                    .guard
                    .bound(Peer::Pursuer(id))
                    .is_some_and(|p| Some(p) != current)
        });
        // Looked at again a whole deadline later, found or not.
        f.silent_since = Some(now);
        let tick = self.machine.tick();
        let Some(pursuer) = successor else {
            self.out.log(
                Level::Warn,
                format!(
                    "tick {tick}: the organizer has been silent for {} ms and no live pursuer \
                     can take its role",
                    f.after.as_millis()
                ),
            );
            return;
        };
        let Some(participant) = self.guard.bound(Peer::Pursuer(pursuer)) else {
            return;
        };
        f.epoch += 1;
        let a = Announcement {
            epoch: f.epoch,
            pursuer,
            participant,
        };
        let hello = a.to_hello();
        f.announced = Some(hello.clone());
        f.history.push((a.epoch, pursuer, tick));
        self.guard.rebind(Peer::Organizer, a.sender());
        self.rounds.resume();
        self.out.log(
            Level::Warn,
            format!(
                "tick {tick}: the organizer has been silent for {} ms; epoch {}: pursuer_{pursuer} \
                 takes its role",
                f.after.as_millis(),
                a.epoch
            ),
        );
        self.out.stamp("epoch", u64::from(a.epoch), now);
        self.out.publish(Message::Hello(hello));
        if let Phase::Ticking(tick) = &mut self.phase {
            tick.awaited = self.rounds.awaited(&tick.state);
        }
    }

    /// The epochs announced so far: (epoch, pursuer, tick).
    pub fn epochs(&self) -> &[(u32, u32, u64)] {
        self.failover.as_ref().map_or(&[], |f| &f.history[..])
    }

    fn close_tick_if_complete(&mut self, now: Instant) {
        let Phase::Ticking(tick) = &self.phase else {
            return;
        };
        if tick.book.is_complete() && tick.awaited.is_none() {
            self.close_tick(now);
        }
    }

    /// Steps the machine with the moves in (the silent agents stay in place) and opens the
    /// next tick.
    fn close_tick(&mut self, now: Instant) {
        let Phase::Ticking(tick) = std::mem::replace(&mut self.phase, Phase::Done) else {
            return;
        };
        self.stats.late_ticks += u64::from(tick.late);
        self.out.stamp("tick", tick.state.tick, now);
        let took = now - tick.started;
        self.stats.tick_ms.push(took.as_secs_f64() * 1e3);
        // A late tick's time is the repair's, not the round trip's: averaging it in would
        // delay the next repair, slowing the next tick further (at 1% loss this fed back to a
        // median tick of over 100 ms in the paper's setup).
        if !tick.late {
            self.typical_tick = Some(match self.typical_tick {
                None => took,
                Some(t) => t.mul_f64(1.0 - TYPICAL_WEIGHT) + took.mul_f64(TYPICAL_WEIGHT),
            });
        }
        let (pursuers, evaders) = (self.scenario.agents.pursuers, self.scenario.agents.evaders);
        self.moves.push(encode_book(&tick.book, pursuers, evaders));
        let report = self.machine.step(&tick.book);
        let started = self.episode_started;
        if self.first_tick.is_none() {
            let d = now - started;
            self.first_tick = Some(d);
            if self.episodes.current() == 0 {
                self.out.log(
                    Level::Info,
                    format!(
                        "first tick done {:.1} ms after the join",
                        d.as_secs_f64() * 1e3
                    ),
                );
            }
        }
        self.last_tick_end = Some(now);
        for id in &report.captured {
            self.out.log(
                Level::Info,
                format!("tick {}: evader {id} captured", self.machine.tick()),
            );
        }
        self.trace(self.machine.trace_line(&report.captured));
        self.progress(now - started);
        // Paced: the next state a period after this one went out.
        let next = tick.started + self.tick_period();
        if next > now {
            self.phase = Phase::Pacing { until: next };
        } else {
            self.open_tick(now);
        }
    }

    /// Wall time per tick, zero when unpaced.
    fn tick_period(&self) -> Duration {
        self.config
            .tick_period
            .unwrap_or(Duration::from_millis(self.scenario.world.tick_period_ms))
    }

    /// The sim time of the current state: the ticks of the run so far, each one tick period
    /// (a fixed step when unpaced).
    fn sim_time(&self) -> Duration {
        let step = match self.tick_period() {
            p if p.is_zero() => Duration::from_millis(crate::scenario::UNPACED_SIM_STEP_MS),
            p => p,
        };
        let ticks = self.ticks_before + self.machine.tick();
        step.saturating_mul(u32::try_from(ticks).unwrap_or(u32::MAX))
    }

    fn on_tick_timeout(&mut self, now: Instant) {
        let Phase::Ticking(tick) = &mut self.phase else {
            return;
        };
        if now >= tick.deadline {
            if !tick.book.is_complete() {
                self.out.log(
                    Level::Warn,
                    format!(
                        "tick {}: no move after {} ms from {}; they stay in place",
                        tick.state.tick,
                        self.config.timeouts.deadline.as_millis(),
                        describe_missing(&tick.book.missing())
                    ),
                );
            }
            if let Some(round) = tick.awaited {
                self.out.log(
                    Level::Warn,
                    format!(
                        "tick {}: no assignment of round {round} after {} ms; the result's \
                         flexibility counts and rounds may miss it",
                        tick.state.tick,
                        self.config.timeouts.deadline.as_millis()
                    ),
                );
                self.rounds.give_up(round);
            }
            self.close_tick(now);
        } else if tick.backoff.is_due(now) {
            self.out.stamp("resend", tick.state.tick, now);
            self.out.publish(Message::WorldState(tick.state.clone()));
            self.stats.republished += 1;
            tick.late = true;
            tick.backoff.fired(now);
        }
    }

    fn on_finishing(&mut self, now: Instant) {
        let Phase::Finishing { sent, next } = &mut self.phase else {
            return;
        };
        if now < *next {
            return;
        }
        if *sent < FINAL_REPEATS {
            *sent += 1;
            *next = now + FINAL_GAP;
            let state = Message::WorldState(self.last_state.clone());
            self.out.publish(state);
            return;
        }
        self.phase = Phase::Done;
        self.end_episode(now);
        self.publish_counters(now, true);
        self.out.end(Ending::Finished);
    }

    /// Publishes the current episode's result and reports it.
    fn end_episode(&mut self, now: Instant) {
        // The same function builds the in-process runner's result, so both count alike.
        let result = EpisodeResult::of(&self.scenario, self.machine.outcome(), &self.rounds);
        let episode = self.episodes.current();
        self.out.publish(Message::Result(result.clone().into()));
        let timing = self.timing(&result);
        self.summary(&result, &timing, now);
        self.reports.push(SavedReport {
            episode,
            result: result.clone(),
            timing: timing.clone(),
        });
        self.out.push(Output::Report(Box::new(Report {
            episode,
            result,
            timing,
        })));
    }

    fn progress(&mut self, since_join: Duration) {
        let tick = self.machine.tick();
        let every = self.config.progress_every;
        if every == 0 || !tick.is_multiple_of(every) {
            return;
        }
        let captured = self
            .machine
            .evaders()
            .iter()
            .filter(|e| e.captured_at.is_some())
            .count();
        self.out.log(
            Level::Info,
            format!(
                "tick {tick}: {captured}/{} evaders captured, flexibility {}, {} missed moves, \
                 {:.1} ticks/s",
                self.machine.evaders().len(),
                self.rounds.flexibility(),
                self.machine.outcome().missed_moves,
                tick as f64 / since_join.as_secs_f64().max(1e-9)
            ),
        );
    }

    /// The start-up and tick figures of the result file. The ticks run from the episode's
    /// start (the join, for the first) to its last tick's end, the first tick from the start
    /// to its end: the first tick still carries the last of discovery, so the rate leaves it
    /// out.
    fn timing(&self, result: &EpisodeResult) -> Timing {
        let joined = self.joined.unwrap_or(self.launched);
        let ticks_time = self
            .last_tick_end
            .map_or(Duration::ZERO, |end| end - self.episode_started);
        let later_ticks = result.iterations.saturating_sub(1);
        let ticks_per_s = self
            .first_tick
            .and_then(|first| ticks_time.checked_sub(first))
            .filter(|d| later_ticks > 0 && !d.is_zero())
            .map(|d| later_ticks as f64 / d.as_secs_f64());
        Timing {
            join_s: (joined - self.launched).as_secs_f64(),
            first_tick_ms: self.first_tick.map(|d| d.as_secs_f64() * 1e3),
            ticks_per_s,
            layout: self.config.layout.clone(),
            processes: self.config.processes,
        }
    }

    fn summary(&mut self, result: &EpisodeResult, timing: &Timing, now: Instant) {
        let mut sorted = self.stats.tick_ms.clone();
        sorted.sort_by(f64::total_cmp);
        let pct = |q: f64| {
            sorted
                .get(((sorted.len() as f64 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        self.out.log(
            Level::Info,
            format!(
                "episode done: {} ticks, {}/{} captured, flexibility {} ({} retargets), {} \
                 missed moves; join {:.3} s, first tick {:.1} ms, {:.1} ticks/s, tick median \
                 {:.2} ms p99 {:.2} ms max {:.1} ms, {} re-published states on {} late ticks, {} \
                 rejected moves, {} rejected assignments, total {:.2} s",
                result.iterations,
                result.evaders_captured,
                self.machine.evaders().len(),
                result.flexibility,
                result.flexibility_retargets,
                result.missed_moves,
                timing.join_s,
                timing.first_tick_ms.unwrap_or(0.0),
                timing.ticks_per_s.unwrap_or(0.0),
                pct(0.5),
                pct(0.99),
                pct(1.0),
                self.stats.republished,
                self.stats.late_ticks,
                self.stats.rejected_moves,
                self.stats.rejected_assignments,
                (now - self.launched).as_secs_f64()
            ),
        );
    }
}

impl Driver for WorldDriver {
    fn name(&self) -> &str {
        "world"
    }

    fn endpoints(&self) -> &[Endpoint] {
        &self.endpoints
    }

    fn handle(&mut self, now: Instant, message: &Message, from: Sender) {
        if let Message::Hello(h) = message {
            self.on_hello(now, message, h, from);
            return;
        }
        // Only the participant that said a node's hello speaks for it, and only of this run.
        if let Err(why) = self.guard.admit(now, message, from) {
            self.reject(now, why, from, || describe(message, why));
            return;
        }
        // Only the current episode's moves and assignments count; the world alone moves the
        // run to the next episode.
        if self.episodes.admit(message) != Admit::Current {
            return;
        }
        match message {
            Message::Move(m) => self.on_move(now, m, from),
            Message::Assignment(a) => self.on_assignment(now, a, from),
            // Not the world's inputs (a pump delivers only what the endpoints name).
            _ => {}
        }
    }

    fn handle_timeout(&mut self, now: Instant) {
        self.publish_counters(now, false);
        match &self.phase {
            Phase::Joining { deadline } if now >= *deadline => {
                let why = format!(
                    "join timeout after {:.0} s: no hello from {}",
                    self.config.timeouts.join_timeout.as_secs_f64(),
                    self.roster.missing_text()
                );
                self.phase = Phase::Done;
                self.out.end(Ending::Failed(why));
            }
            Phase::Ticking(_) => {
                self.fail_over_if_due(now);
                self.on_tick_timeout(now);
            }
            Phase::Pacing { until } if now >= *until => self.open_tick(now),
            Phase::Finishing { .. } => self.on_finishing(now),
            _ => {}
        }
    }

    fn poll_output(&mut self) -> Option<Output> {
        self.out.pop()
    }

    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str) {
        self.reject(now, reason::MALFORMED, Sender::default(), || {
            super::describe_malformed(topic, error)
        });
    }

    fn poll_timeout(&self) -> Option<Instant> {
        match &self.phase {
            Phase::Joining { deadline } => Some(*deadline),
            Phase::Ticking(t) => {
                let due = t.backoff.due().min(t.deadline);
                let failover = self
                    .failover
                    .as_ref()
                    .and_then(|f| f.silent_since.map(|s| s + f.after));
                Some(failover.map_or(due, |f| f.min(due)))
            }
            Phase::Pacing { until } => Some(*until),
            Phase::Finishing { next, .. } => Some(*next),
            Phase::Done => None,
        }
    }
}

fn sender(m: &Move) -> String {
    match m.role {
        Move::ROLE_PURSUER => format!("pursuer {}", m.agent_id),
        Move::ROLE_EVADER => format!("evader {}", m.agent_id),
        // Neither a pursuer nor an evader: say what the sample claimed, role and id apart.
        role => format!("an agent of unknown role {role} (id {})", m.agent_id),
    }
}

fn describe_missing(missing: &[(Side, u32)]) -> String {
    let names: Vec<String> = missing
        .iter()
        .map(|(side, id)| match side {
            Side::Pursuer => format!("pursuer_{id}"),
            Side::Evader => format!("evader_{id}"),
        })
        .collect();
    names.join(", ")
}
