//! One episode in one process: the world, the organizer, every pursuer and every evader as
//! their own drivers (`world::driver`), exchanging the very messages the ROS 2 nodes exchange
//! over DDS through the in-memory pump ([`crate::network`]) on a perfect network. The same
//! drivers run in the node binaries; the machines inside do not depend on arrival order (they
//! buffer until a tick or round is complete), so a run over DDS, where order varies, reaches
//! the same states — the system tests check exactly that.

use crate::network::{Conditions, Network, Observer, Role, Timings};
use evader::EvaderDriver;
use organizer::{OrganizerConfig, OrganizerDriver};
use pursuer::{MemoStore, PursuerDriver};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, InquiryResponse, Message, PayoffMap, WorldState,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};
use world::driver::{Driver, Level, Timeouts, WorldConfig, WorldDriver};
use world::payoff_parts::{assemble, Added, Assembler};
use world::plan::RunPlan;
use world::{EpisodeResult, Scenario, WorldMachine};

/// An episode run in process: the result both runners report (`world::result`), plus what
/// only this runner computes. Its JSON, written by `run --result`, is the shared result's
/// fields followed by `lower_bound` (docs/TRACE.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRun {
    #[serde(flatten)]
    pub result: EpisodeResult,
    /// The lower bound for static evaders (see `bound`); `None` when some evader can never be
    /// captured.
    pub lower_bound: Option<u64>,
    /// Rewards handed out, summed over pursuers, at each round's end: (tick, cumulative).
    /// Feeds the paper report's reward curve (Fig. 7); not part of the result file.
    #[serde(skip)]
    pub reward_curve: Vec<(u64, u64)>,
}

/// A failure of the in-process run: on a perfect network nothing is lost and no deadline
/// passes, so a warning from any node (a rejected message, a missing move or assignment) is a
/// bug, never bad input; or the world did not finish.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("{who} at {at_ms} ms of virtual time: {why}")]
    Protocol {
        who: String,
        at_ms: u128,
        why: String,
    },
    #[error("the episode did not finish within {limit_s} s of virtual time")]
    Unfinished { limit_s: u64 },
    #[error("writing the trace: {0}")]
    Trace(#[from] std::io::Error),
}

/// Where an episode's time goes (filled by [`run_episode_profiled`]).
#[derive(Debug, Default, Clone)]
pub struct Profile {
    pub timings: Timings,
    pub iterations: u64,
    pub rounds: u32,
}

/// What one coalition round published, with the world state of the tick it opened.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundSnapshot {
    pub state: WorldState,
    pub inquiry: CoalitionInquiry,
    /// The pursuers' answers to the inquiry, in the order they were published.
    pub responses: Vec<InquiryResponse>,
    pub assignment: CoalitionAssignment,
    /// One per group, whole (assembled from its parts), in the order they were completed.
    pub maps: Vec<PayoffMap>,
}

/// An [`Observer`] that keeps round `round`: its inquiry, the responses, the assignment and
/// the maps, and the state of the tick that opened it.
#[derive(Debug, Clone)]
pub struct RoundRecorder {
    round: u32,
    /// The latest state seen: a round opens on a state, so when its inquiry arrives this is
    /// the state it was opened on.
    last_state: Option<WorldState>,
    opened: Option<(WorldState, CoalitionInquiry)>,
    responses: Vec<InquiryResponse>,
    assignment: Option<CoalitionAssignment>,
    maps: Vec<PayoffMap>,
    parts: Assembler,
}

impl RoundRecorder {
    pub fn new(round: u32) -> Self {
        Self {
            round,
            last_state: None,
            opened: None,
            responses: Vec::new(),
            assignment: None,
            maps: Vec::new(),
            parts: Assembler::default(),
        }
    }

    /// The round, once it was opened and formed; `None` if the episode ended before.
    pub fn snapshot(self) -> Option<RoundSnapshot> {
        let (state, inquiry) = self.opened?;
        Some(RoundSnapshot {
            state,
            inquiry,
            responses: self.responses,
            assignment: self.assignment?,
            maps: self.maps,
        })
    }
}

impl Observer for RoundRecorder {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        match message {
            // Only needed until the round opens; later states are not worth the copies.
            Message::WorldState(state) if self.opened.is_none() => {
                self.last_state = Some(state.clone())
            }
            Message::Inquiry(q) if q.round == self.round && self.opened.is_none() => {
                if let Some(state) = self.last_state.take() {
                    debug_assert_eq!(state.tick, q.tick, "a round opens on the state it sees");
                    self.opened = Some((state, q.clone()));
                }
            }
            Message::Response(r) if r.round == self.round && self.assignment.is_none() => {
                self.responses.push(r.clone())
            }
            Message::Assignment(a) if a.round == self.round && self.assignment.is_none() => {
                self.assignment = Some(a.clone())
            }
            Message::PayoffMap(m) if m.round == self.round => {
                if let Ok(Added::Complete(parts)) = self.parts.add(&Arc::new(m.clone())) {
                    self.maps.push(assemble(&parts))
                }
            }
            _ => {}
        }
    }
}

/// The rewards handed out at each round's end (the outcomes' rewards, once per round).
#[derive(Debug, Default)]
struct RewardCurve {
    rounds: BTreeSet<u32>,
    total: u64,
    curve: Vec<(u64, u64)>,
}

impl Observer for RewardCurve {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        if let Message::Outcome(o) = message {
            if self.rounds.insert(o.round) {
                self.total += o.outcomes.iter().map(|x| u64::from(x.rewards)).sum::<u64>();
                self.curve.push((o.tick, self.total));
            }
        }
    }
}

/// Shows every message to two observers.
struct Both<'a, 'b>(&'a mut dyn Observer, Option<&'b mut dyn Observer>);

impl Observer for Both<'_, '_> {
    fn on_publish(&mut self, from: Role, message: &Message) {
        self.0.on_publish(from, message);
        if let Some(o) = self.1.as_deref_mut() {
            o.on_publish(from, message);
        }
    }
}

/// Every driver of `scenario` on a network, all starting at `start`: the world, the
/// organizer, the pursuers and the evaders, with the nodes' default timeouts.
pub fn network_of<'a>(scenario: &Scenario, conditions: Conditions, start: Instant) -> Network<'a> {
    network_of_plan(&RunPlan::single(scenario.clone()), conditions, start)
}

/// [`network_of`] for a run of several episodes on the same nodes (every episode of a plan
/// has the same agents).
pub fn network_of_plan<'a>(plan: &RunPlan, conditions: Conditions, start: Instant) -> Network<'a> {
    network_of_plan_with(plan, world_config(), conditions, start)
}

/// [`network_of_plan`] with the world configured by `world` (e.g. writing checkpoints).
pub fn network_of_plan_with<'a>(
    plan: &RunPlan,
    world: WorldConfig,
    conditions: Conditions,
    start: Instant,
) -> Network<'a> {
    let mut net = Network::new(start, conditions);
    for (role, driver) in drivers_of_plan_with(plan, world, start) {
        net.add(role, driver);
    }
    // Organizer failover: an organizer stands by in every pursuer's process.
    for id in 0..plan.base().agents.pursuers {
        let standby = OrganizerDriver::standby(
            plan.clone(),
            OrganizerConfig::new(Timeouts::DEFAULT),
            &format!("/organizer_standby_{id}"),
            id,
            start,
        );
        let Some(standby) = standby else { break };
        net.add_beside(Role::Organizer, Box::new(standby), &format!("pursuer_{id}"));
    }
    net
}

/// The drivers of [`network_of`], in its order (the world, the organizer, the pursuers by id,
/// the evaders by id), for a pump of one's own (the fuzz tests drive them one at a time).
pub fn drivers_of(scenario: &Scenario, start: Instant) -> Vec<(Role, Box<dyn Driver>)> {
    drivers_of_plan(&RunPlan::single(scenario.clone()), start)
}

/// [`drivers_of`] for a run of several episodes on the same nodes.
pub fn drivers_of_plan(plan: &RunPlan, start: Instant) -> Vec<(Role, Box<dyn Driver>)> {
    drivers_of_plan_with(plan, world_config(), start)
}

/// The in-process runner's world configuration: the nodes' defaults, no progress lines, one
/// process in memory.
pub fn world_config() -> WorldConfig {
    let mut config = WorldConfig::new(Timeouts::DEFAULT);
    config.progress_every = 0;
    config.layout = "memory".to_string();
    config.processes = 1;
    config
}

fn drivers_of_plan_with(
    plan: &RunPlan,
    config: WorldConfig,
    start: Instant,
) -> Vec<(Role, Box<dyn Driver>)> {
    let scenario = plan.base();
    let timeouts = Timeouts::DEFAULT;
    let mut drivers: Vec<(Role, Box<dyn Driver>)> = Vec::new();
    drivers.push((
        Role::World,
        Box::new(WorldDriver::new(plan.clone(), config, start, start)),
    ));
    drivers.push((
        Role::Organizer,
        Box::new(OrganizerDriver::new(
            plan.clone(),
            OrganizerConfig::new(timeouts),
            "/organizer",
            start,
        )),
    ));
    // The engine is the pursuers' host: one store of memos for all of them.
    let memos = MemoStore::new();
    for id in 0..scenario.agents.pursuers {
        let name = format!("/pursuer_{id}");
        drivers.push((
            Role::Pursuer,
            Box::new(PursuerDriver::new(
                plan.clone(),
                id,
                timeouts,
                &name,
                start,
                memos.clone(),
            )),
        ));
    }
    for id in 0..scenario.agents.evaders {
        let name = format!("/evader_{id}");
        drivers.push((
            Role::Evader,
            Box::new(EvaderDriver::new(
                plan.clone(),
                id,
                timeouts,
                &name,
                start,
                (),
            )),
        ));
    }
    drivers
}

/// The most virtual time an episode may take: every tick at its deadline, plus the join.
pub fn virtual_limit(scenario: &Scenario) -> Duration {
    let t = Timeouts::DEFAULT;
    t.join_timeout + t.deadline * (scenario.world.max_iterations as u32 + 2)
}

/// Runs an episode to its end. `trace`, if given, receives the JSONL trace (docs/TRACE.md).
pub fn run_episode(
    scenario: &Scenario,
    trace: Option<&mut dyn Write>,
) -> Result<EpisodeRun, EpisodeError> {
    run_episode_profiled(scenario, trace, None)
}

/// [`run_episode`], measuring where the time goes when `profile` is given (the run itself is
/// the same: timing never feeds back into the drivers).
pub fn run_episode_profiled(
    scenario: &Scenario,
    trace: Option<&mut dyn Write>,
    profile: Option<&mut Profile>,
) -> Result<EpisodeRun, EpisodeError> {
    run_episode_observed(scenario, trace, profile, None)
}

/// [`run_episode_profiled`], showing every published message to `observer` (observing never
/// feeds back into the drivers either).
pub fn run_episode_observed(
    scenario: &Scenario,
    trace: Option<&mut dyn Write>,
    profile: Option<&mut Profile>,
    observer: Option<&mut dyn Observer>,
) -> Result<EpisodeRun, EpisodeError> {
    let lower_bound = crate::bound::lower_bound(&WorldMachine::new(scenario));
    let mut rewards = RewardCurve::default();
    let mut timings = Timings::default();
    let mut both = Both(&mut rewards, observer);
    let mut net = network_of(scenario, Conditions::PERFECT, Instant::now());
    net.observe(&mut both);
    if let Some(t) = trace {
        net.trace(t);
    }
    let timed = profile.is_some();
    if timed {
        net.time(&mut timings);
    }
    let limit = virtual_limit(scenario);
    let run = net.run(limit)?;
    if let Some(l) = run.logs_at(Level::Warn).next() {
        return Err(EpisodeError::Protocol {
            who: l.node.clone(),
            at_ms: l.at.as_millis(),
            why: l.text.clone(),
        });
    }
    let Some(report) = run.reports.into_iter().next() else {
        return Err(EpisodeError::Unfinished {
            limit_s: limit.as_secs(),
        });
    };
    let result = report.result;
    if let Some(p) = profile {
        p.iterations += result.iterations;
        p.rounds += result.rounds;
        let t = &mut p.timings;
        t.world += timings.world;
        t.organizer += timings.organizer;
        t.pursuer_round += timings.pursuer_round;
        t.pursuer_move += timings.pursuer_move;
        t.evaders += timings.evaders;
    }
    Ok(EpisodeRun {
        result,
        lower_bound,
        reward_curve: rewards.curve,
    })
}
