//! The organizer as a sans-I/O state machine (Section 5): it watches the world's states,
//! opens a round when [`round_due`](crate::schedule::round_due) says so (first publishing the
//! outcome of the round that ended, then the inquiry), collects one response per pursuer,
//! then computes memberships, groups the evaders by the scenario's case, forms the coalitions
//! and builds each group's payoff map. It never reads a clock or a socket: the node binary and
//! the in-process runner feed it messages and publish what it returns.

use crate::flexibility::{Flexibility, RetargetFlexibility, Targets};
use crate::outcome::round_outcome;
use crate::priority::sightings;
use crate::round::{plan_round, RoundInput};
use crate::schedule::{round_due, RoundClock, RoundTrigger};
use crate::sofm::Sofm;
use pursuit_msgs::{
    Coalition, CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, InquiryResponse, PayoffMap,
    WorldState,
};
use rand_chacha::ChaCha8Rng;
use world::seeding::{agent_rng, Role};
use world::{CaptureRule, Case, Cell, EvaderView, Grid, Scenario};

/// A message the organizer wants published.
#[derive(Debug, Clone, PartialEq)]
pub enum OrganizerOutput {
    Outcome(CoalitionOutcome),
    Inquiry(CoalitionInquiry),
    Assignment(CoalitionAssignment),
    PayoffMap(PayoffMap),
}

/// Why an input was ignored (the node logs it; state is unchanged).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OrganizerRejection {
    /// A response for a round that is not open (stale, future, or already complete).
    WrongRound {
        got: u32,
        open: Option<u32>,
    },
    UnknownPursuer(u32),
    /// A second response from the same pursuer for the same round (the first counts).
    Duplicate(u32),
    /// Non-finite or out-of-range numbers, or a cell off the grid.
    Malformed(String),
    /// A state that does not fit the scenario, or older than the last one seen.
    BadState(String),
}

impl std::fmt::Display for OrganizerRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OrganizerRejection::WrongRound { got, open } => {
                write!(f, "response for round {got}, open round {open:?}")
            }
            OrganizerRejection::UnknownPursuer(id) => write!(f, "unknown pursuer id {id}"),
            OrganizerRejection::Duplicate(id) => write!(f, "duplicate response from pursuer {id}"),
            OrganizerRejection::Malformed(why) => write!(f, "malformed message: {why}"),
            OrganizerRejection::BadState(why) => write!(f, "ignored world state: {why}"),
        }
    }
}

pub struct OrganizerMachine {
    scenario: Scenario,
    grid: Grid,
    rng: ChaCha8Rng,
    sofm: Sofm,
    last_tick: Option<u64>,
    /// Per evader id: captured in some state seen. Only ever switches on, so a glitch in one
    /// state cannot bring an evader back.
    captured: Vec<bool>,
    current: Option<Round>,
    /// The coalitions of the last round that was formed: case AGR keeps them, and they are
    /// what the next round's flexibility is measured against.
    last_coalitions: Vec<Coalition>,
    flexibility: Flexibility,
    retargets: RetargetFlexibility,
}

/// The round in progress.
struct Round {
    clock: RoundClock,
    /// The outcome of the round before, published first when this one opened.
    previous_outcome: Option<CoalitionOutcome>,
    inquiry: CoalitionInquiry,
    /// By pursuer id.
    responses: Vec<Option<InquiryResponse>>,
    missing: u32,
    formed: Option<Formed>,
}

struct Formed {
    assignment: CoalitionAssignment,
    /// Every group's map in the parts it is sent in (`payoff::split`), group by group.
    maps: Vec<PayoffMap>,
}

/// Each pursuer's target evader in a formed round: the evader of its coalition with its
/// highest membership (ties: the lowest evader id).
fn round_targets(plan: &crate::round::RoundPlan) -> Targets {
    let m = &plan.matrix;
    let mut targets = Targets::new();
    for c in &plan.coalitions {
        for &p in &c.pursuer_ids {
            let Ok(col) = m.pursuer_ids().binary_search(&p) else {
                continue;
            };
            let best = c
                .evader_ids
                .iter()
                .filter_map(|e| m.evader_ids().binary_search(e).ok().map(|row| (*e, row)))
                .max_by(|(ea, ra), (eb, rb)| {
                    m.get(*ra, col).total_cmp(&m.get(*rb, col)).then(eb.cmp(ea))
                });
            if let Some((e, _)) = best {
                targets.insert(p, e);
            }
        }
    }
    targets
}

/// Confidence and credit live in [0.1, 1] (Section 3.1); this slack only absorbs rounding.
const UNIT_SLACK: f64 = 1e-9;

impl OrganizerMachine {
    pub fn new(scenario: &Scenario) -> Self {
        let w = &scenario.world;
        let obstacles: Vec<Cell> = w.obstacles.iter().map(|[x, y]| Cell::new(*x, *y)).collect();
        Self {
            grid: Grid::with_obstacles(w.width, w.height, &obstacles),
            rng: agent_rng(scenario.seed, Role::Organizer, 0),
            sofm: Sofm::new(&scenario.organizer.sofm),
            last_tick: None,
            captured: vec![false; scenario.agents.evaders as usize],
            current: None,
            last_coalitions: Vec::new(),
            flexibility: Flexibility::default(),
            retargets: RetargetFlexibility::default(),
            scenario: scenario.clone(),
        }
    }

    /// The machine of an organizer that takes the role over mid-episode (a failover's new
    /// epoch, docs/PROTOCOL.md "Organizer failover"), rebuilt from what the pursuers and the
    /// world hold: `last`, the latest round's assignment (its round, clock, coalitions and
    /// both flexibility totals), and `state`, the latest world state (the captures). The
    /// next state it is fed on which a round is due opens round `last.round + 1`, first
    /// publishing `last`'s outcome from its coalitions; without `last` it starts at round 0.
    /// Lost with the old organizer: the SOFM's trained lattice (drawn afresh at the next
    /// training), its random generator (this one is the organizer's stream of `epoch`), and
    /// the targets the retarget count compares with (the first round formed adds none).
    pub fn resume(
        scenario: &Scenario,
        last: Option<&CoalitionAssignment>,
        state: Option<&WorldState>,
        epoch: u32,
    ) -> Self {
        let mut m = Self::new(scenario);
        m.rng = agent_rng(scenario.seed, Role::Organizer, epoch);
        if let Some(s) = state {
            for e in &s.evaders {
                if e.captured {
                    if let Some(c) = m.captured.get_mut(e.id as usize) {
                        *c = true;
                    }
                }
            }
        }
        let Some(a) = last else {
            return m;
        };
        let sets: Vec<Vec<u32>> = a.coalitions.iter().map(|c| c.pursuer_ids.clone()).collect();
        m.flexibility = Flexibility::resume(a.flexibility, sets);
        m.retargets = RetargetFlexibility::resume(a.flexibility_retargets);
        m.last_coalitions = a.coalitions.clone();
        let pursuers = scenario.agents.pursuers as usize;
        m.current = Some(Round {
            clock: state.map_or(RoundClock::of(a, 0), |s| RoundClock::seen_from(a, s)),
            previous_outcome: None,
            inquiry: CoalitionInquiry {
                round: a.round,
                tick: a.tick,
                ..CoalitionInquiry::default()
            },
            responses: vec![None; pursuers],
            missing: 0,
            formed: Some(Formed {
                assignment: a.clone(),
                maps: Vec::new(),
            }),
        });
        m
    }

    /// Feeds the state of a tick. Returns `[Outcome, Inquiry]` when it opens a round
    /// (`[Inquiry]` for the first round), else nothing. A repeated state (same tick) returns
    /// nothing new; use [`Self::resend`] to repeat the current round's messages.
    pub fn on_world_state(
        &mut self,
        state: &WorldState,
    ) -> Result<Vec<OrganizerOutput>, OrganizerRejection> {
        if let Some(last) = self.last_tick {
            if state.tick < last {
                return Err(OrganizerRejection::BadState(format!(
                    "tick {} is older than tick {last}",
                    state.tick
                )));
            }
            if state.tick == last {
                return Ok(Vec::new());
            }
        }
        self.check_state(state)?;
        self.last_tick = Some(state.tick);
        for e in &state.evaders {
            if e.captured {
                self.captured[e.id as usize] = true;
            }
        }
        let clock = self.current.as_ref().map(|r| r.clock);
        let reorganize = self.scenario.organizer.reorganize_on_capture;
        let Some(trigger) = round_due(clock.as_ref(), state, reorganize) else {
            return Ok(Vec::new());
        };
        let expired = trigger == RoundTrigger::LifeExpired;
        let previous_outcome = self
            .current
            .take()
            .map(|r| self.outcome_of(&r, state.tick, expired));
        let round = previous_outcome.as_ref().map_or(0, |o| o.round + 1);
        let inquiry = self.inquiry(round, state);
        let expires_tick = if self.scenario.organizer.case == Case::Agr {
            u64::MAX
        } else {
            state
                .tick
                .saturating_add(u64::from(self.scenario.organizer.life))
        };
        let pursuers = self.scenario.agents.pursuers;
        let opened = Round {
            clock: RoundClock {
                round,
                start_tick: state.tick,
                expires_tick,
                captured_at_start: self.captured.iter().filter(|&&c| c).count(),
            },
            previous_outcome,
            inquiry,
            responses: vec![None; pursuers as usize],
            missing: pursuers,
            formed: None,
        };
        let out = opened.published();
        self.current = Some(opened);
        Ok(out)
    }

    /// Feeds one pursuer's response. When the last expected response of the open round
    /// arrives, returns `[Assignment, the parts of every group's PayoffMap]` and closes collection.
    pub fn on_response(
        &mut self,
        response: &InquiryResponse,
    ) -> Result<Vec<OrganizerOutput>, OrganizerRejection> {
        let open = self
            .current
            .as_ref()
            .filter(|r| r.formed.is_none())
            .map(|r| r.clock.round);
        let Some(round) = self
            .current
            .as_mut()
            .filter(|_| open == Some(response.round))
        else {
            return Err(OrganizerRejection::WrongRound {
                got: response.round,
                open,
            });
        };
        let id = response.pursuer_id;
        let Some(slot) = round.responses.get_mut(id as usize) else {
            return Err(OrganizerRejection::UnknownPursuer(id));
        };
        if slot.is_some() {
            return Err(OrganizerRejection::Duplicate(id));
        }
        check_response(response, &self.grid)?;
        *slot = Some(response.clone());
        round.missing -= 1;
        if round.missing > 0 {
            return Ok(Vec::new());
        }
        Ok(self.form())
    }

    /// Forms the open round from the responses received so far, leaving out the pursuers not
    /// heard from (they get no coalition and move on their own until the next round). The node
    /// calls this when a round's responses are overdue, so that a crashed pursuer cannot stall
    /// every later round. Returns `[Assignment, the parts of every group's PayoffMap]`, or nothing when no
    /// round is open or not a single response came in.
    pub fn close_round(&mut self) -> Vec<OrganizerOutput> {
        match &self.current {
            Some(r) if r.formed.is_none() && r.responses.iter().any(Option::is_some) => self.form(),
            _ => Vec::new(),
        }
    }

    /// Computes the open round's coalitions and maps from its responses and closes it.
    fn form(&mut self) -> Vec<OrganizerOutput> {
        let Some(round) = self.current.as_mut().filter(|r| r.formed.is_none()) else {
            return Vec::new();
        };
        let responses: Vec<InquiryResponse> = round.responses.iter().flatten().cloned().collect();
        let plan = plan_round(
            &RoundInput {
                organizer: &self.scenario.organizer,
                payoff: &self.scenario.payoff,
                grid: &self.grid,
                capture: CaptureRule::of(&self.scenario.world),
                round: round.clock.round,
                evaders: &round.inquiry.evaders,
                responses: &responses,
                previous: &self.last_coalitions,
            },
            &mut self.sofm,
            &mut self.rng,
        );
        let sets: Vec<Vec<u32>> = plan
            .coalitions
            .iter()
            .map(|c| c.pursuer_ids.clone())
            .collect();
        let flexibility_retargets = self.retargets.record(round_targets(&plan), &sets);
        let assignment = CoalitionAssignment {
            episode: 0,
            run_id: 0,
            round: round.clock.round,
            tick: round.clock.start_tick,
            expires_tick: round.clock.expires_tick,
            flexibility: self.flexibility.record(sets),
            flexibility_retargets,
            coalitions: plan.coalitions,
        };
        self.last_coalitions = assignment.coalitions.clone();
        let formed = Formed {
            assignment,
            maps: plan.maps.iter().flat_map(crate::payoff::split).collect(),
        };
        let mut out = Vec::with_capacity(1 + formed.maps.len());
        formed.push_to(&mut out);
        round.formed = Some(formed);
        out
    }

    /// Everything published for the current round so far (outcome, inquiry and, once formed,
    /// assignment and maps), for re-sending when a peer missed them. Idempotent for receivers.
    pub fn resend(&self) -> Vec<OrganizerOutput> {
        self.current.as_ref().map_or_else(Vec::new, |r| {
            let mut out = r.published();
            if let Some(f) = &r.formed {
                f.push_to(&mut out);
            }
            out
        })
    }

    /// The open round still waiting for responses, if any, and the pursuers not heard from.
    pub fn waiting_for(&self) -> Option<(u32, Vec<u32>)> {
        let r = self.current.as_ref().filter(|r| r.formed.is_none())?;
        let missing = (0..r.responses.len() as u32)
            .filter(|&id| r.responses[id as usize].is_none())
            .collect();
        Some((r.clock.round, missing))
    }

    /// Reorganizations so far (the flexibility degree).
    pub fn flexibility(&self) -> u32 {
        self.flexibility.total()
    }

    /// Reorganizations so far by the paper's wording: coalitions in which a pursuer changed
    /// its target evader (see [`crate::flexibility::retarget_reorganizations`]).
    pub fn flexibility_retargets(&self) -> u32 {
        self.retargets.total()
    }

    /// The clock of the current round (opened, formed or not).
    pub fn clock(&self) -> Option<RoundClock> {
        self.current.as_ref().map(|r| r.clock)
    }

    /// The current round's assignment, once formed.
    pub fn assignment(&self) -> Option<&CoalitionAssignment> {
        self.current
            .as_ref()?
            .formed
            .as_ref()
            .map(|f| &f.assignment)
    }

    /// The outcome the current round would get if it ended at the last state seen (punishing
    /// only if its life is over by then). Never published by the machine, since an episode's
    /// last round has no successor; the runner uses it to account for that round's rewards.
    pub fn closing_outcome(&self) -> Option<CoalitionOutcome> {
        let r = self.current.as_ref()?;
        let tick = self.last_tick?;
        Some(self.outcome_of(r, tick, tick >= r.clock.expires_tick))
    }

    fn outcome_of(&self, round: &Round, tick: u64, life_expired: bool) -> CoalitionOutcome {
        let coalitions = round
            .formed
            .as_ref()
            .map_or(&[][..], |f| &f.assignment.coalitions[..]);
        round_outcome(
            round.clock.round,
            tick,
            self.scenario.agents.pursuers,
            coalitions,
            |e| self.captured.get(e as usize).copied().unwrap_or(false),
            life_expired,
        )
    }

    /// The inquiry of a round: the free evaders with eq. 1 from the state's pursuer cells.
    fn inquiry(&self, round: u32, state: &WorldState) -> CoalitionInquiry {
        let evaders: Vec<EvaderView> = state
            .evaders
            .iter()
            .map(|e| EvaderView {
                id: e.id,
                cell: e.cell.into(),
                difficulty: e.difficulty,
                captured: self.captured[e.id as usize],
            })
            .collect();
        let pursuers: Vec<Cell> = state.pursuers.iter().map(|p| p.cell.into()).collect();
        CoalitionInquiry {
            episode: 0,
            run_id: 0,
            round,
            tick: state.tick,
            evaders: sightings(&evaders, &pursuers, self.scenario.pursuer.pursuit_range),
        }
    }

    /// The checks of `StateView::new` without building its occupancy grid: this runs every
    /// tick and only needs to know the state fits.
    fn check_state(&self, s: &WorldState) -> Result<(), OrganizerRejection> {
        let bad = |why: String| Err(OrganizerRejection::BadState(why));
        let grid = &self.grid;
        if s.width != grid.width() || s.height != grid.height() {
            return bad(format!(
                "grid {}x{}, expected {}x{}",
                s.width,
                s.height,
                grid.width(),
                grid.height()
            ));
        }
        let agents = &self.scenario.agents;
        if s.pursuers.len() != agents.pursuers as usize
            || s.evaders.len() != agents.evaders as usize
        {
            return bad(format!(
                "{} pursuers and {} evaders, expected {} and {}",
                s.pursuers.len(),
                s.evaders.len(),
                agents.pursuers,
                agents.evaders
            ));
        }
        for (i, p) in s.pursuers.iter().enumerate() {
            if p.id as usize != i || !grid.contains(p.cell.into()) {
                return bad(format!("pursuer entry {i} (id {}, {:?})", p.id, p.cell));
            }
        }
        for (i, e) in s.evaders.iter().enumerate() {
            if e.id as usize != i
                || !grid.contains(e.cell.into())
                || !(1..=4).contains(&e.difficulty)
            {
                return bad(format!(
                    "evader entry {i} (id {}, {:?}, difficulty {})",
                    e.id, e.cell, e.difficulty
                ));
            }
        }
        Ok(())
    }
}

impl Round {
    /// What opening the round published: the previous outcome (if any), then the inquiry.
    fn published(&self) -> Vec<OrganizerOutput> {
        let mut out = Vec::with_capacity(2);
        if let Some(o) = &self.previous_outcome {
            out.push(OrganizerOutput::Outcome(o.clone()));
        }
        out.push(OrganizerOutput::Inquiry(self.inquiry.clone()));
        out
    }
}

impl Formed {
    fn push_to(&self, out: &mut Vec<OrganizerOutput>) {
        out.push(OrganizerOutput::Assignment(self.assignment.clone()));
        out.extend(self.maps.iter().cloned().map(OrganizerOutput::PayoffMap));
    }
}

fn check_response(r: &InquiryResponse, grid: &Grid) -> Result<(), OrganizerRejection> {
    let unit = |v: f64| v.is_finite() && (-UNIT_SLACK..=1.0 + UNIT_SLACK).contains(&v);
    let why = if !unit(r.confidence) {
        format!("confidence {}", r.confidence)
    } else if !unit(r.credit) {
        format!("credit {}", r.credit)
    } else if !(r.pursuit_range.is_finite() && r.pursuit_range >= 0.0) {
        format!("pursuit range {}", r.pursuit_range)
    } else if !grid.contains(r.cell.into()) {
        format!("cell ({}, {}) is off the grid", r.cell.x, r.cell.y)
    } else {
        return Ok(());
    };
    Err(OrganizerRejection::Malformed(format!(
        "response of pursuer {}: {why}",
        r.pursuer_id
    )))
}
