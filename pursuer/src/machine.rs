//! A pursuer as a sans-I/O state machine: it answers the organizer's inquiries with its
//! position, confidence, credit and range, applies each round's outcome to its capability,
//! holds its coalition and its group's payoff map, and chooses a move for every tick once it
//! has what that tick needs (the round's assignment and map when a round is due).
//!
//! Order independence. Over DDS the world's states and the organizer's messages arrive in any
//! order, so every output waits for exactly the inputs it depends on and is then computed from
//! those alone:
//! - the move of tick t needs the state of t and, when `round_due` says a round opens at t,
//!   that round's assignment and (for a member of a coalition) its group's map;
//! - the response to inquiry r needs the outcome of round r−1 applied (when this pursuer
//!   answered an earlier round; a pursuer that joins late has nothing to apply) and a state
//!   at least as new as the inquiry, whose cell it reports.
//!
//! Whatever input completes an output returns it, so a response can come out of
//! [`PursuerMachine::on_world_state`] or [`PursuerMachine::on_outcome`], and a move out of
//! [`PursuerMachine::on_assignment`] or [`PursuerMachine::on_payoff_map`].
//!
//! The pursuer draws no random numbers: every tie is broken by a fixed order, which is what
//! lets a capture team compute one shared plan without talking.

use crate::capability::Capability;
use crate::capture;
use crate::memo::MemoStore;
use crate::qlearning::QTable;
use crate::steer;
use crate::targets;
use crate::validate::{self, Counts};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, InquiryResponse, Move, PayoffMap,
    WorldState,
};
use std::sync::Arc;
use world::payoff_parts::{assemble, Added, Assembler};
use world::scenario::{BlockedMove, CaptureStep, MapUse};
use world::schedule::{round_due, RoundClock};
use world::{Action, Cell, Grid, Scenario, StateView};

/// A message the pursuer wants published.
#[derive(Debug, Clone, PartialEq)]
pub enum PursuerOutput {
    Response(InquiryResponse),
    Move(Move),
}

/// Why an input was ignored (the node logs it; state is unchanged).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PursuerRejection {
    /// Older than what the pursuer already holds.
    Stale(String),
    /// Does not fit the scenario or the current round (bad sizes, unknown ids, NaN values).
    Malformed(String),
}

impl std::fmt::Display for PursuerRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PursuerRejection::Stale(why) => write!(f, "stale message: {why}"),
            PursuerRejection::Malformed(why) => write!(f, "malformed message: {why}"),
        }
    }
}

/// Maps that arrived before their round's assignment; a few rounds' worth is plenty.
const EARLY_MAPS: usize = 8;

/// The latest state, checked and indexed.
struct Seen {
    state: WorldState,
    /// Shared with the host's other pursuers ([`view_of`]).
    view: Arc<StateView>,
}

/// A solved table and what it was solved from.
struct Plan {
    /// Shared with `PursuerMachine::map`, so that the check on every tick that the map is
    /// still the one solved is a pointer comparison, not one over a window's every value.
    map: Arc<PayoffMap>,
    target: u32,
    table: QTable,
}

pub struct PursuerMachine {
    id: u32,
    scenario: Scenario,
    grid: Grid,
    counts: Counts,
    capability: Capability,
    latest: Option<Seen>,
    /// The move chosen for the latest tick.
    chosen: Option<Move>,
    assignment: Option<CoalitionAssignment>,
    /// This pursuer's group's map for the held assignment's round.
    map: Option<Arc<PayoffMap>>,
    /// The parts of the maps listing this pursuer, until each map is whole.
    parts: Assembler,
    /// The memos this pursuer shares with the others of its host.
    memos: MemoStore,
    early_maps: Vec<Arc<PayoffMap>>,
    plan: Option<Plan>,
    answered: Option<InquiryResponse>,
    pending: Option<CoalitionInquiry>,
    /// The latest inquiry accepted: where the evaders stood when its round opened.
    sightings: Option<CoalitionInquiry>,
    applied: Option<u32>,
}

impl PursuerMachine {
    /// Pursuer `id` of `scenario`, sharing the memos of `memos` (the host's store: a clone
    /// of one [`MemoStore`] for every pursuer the host runs).
    pub fn new(scenario: &Scenario, id: u32, memos: MemoStore) -> Self {
        let w = &scenario.world;
        let obstacles: Vec<Cell> = w.obstacles.iter().map(|[x, y]| Cell::new(*x, *y)).collect();
        Self {
            id,
            scenario: scenario.clone(),
            grid: Grid::with_obstacles(w.width, w.height, &obstacles),
            counts: Counts {
                pursuers: scenario.agents.pursuers,
                evaders: scenario.agents.evaders,
            },
            capability: Capability::default(),
            latest: None,
            chosen: None,
            assignment: None,
            map: None,
            parts: Assembler::new(EARLY_MAPS),
            memos,
            early_maps: Vec::new(),
            plan: None,
            answered: None,
            pending: None,
            sightings: None,
            applied: None,
        }
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// The state of a tick. Returns the move for it when the pursuer holds what the tick needs,
    /// else nothing (the move follows from the input that completes it). A repeated state
    /// returns the same move again (the world asks again when it misses one).
    pub fn on_world_state(
        &mut self,
        state: &WorldState,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let view = view_of(&self.memos, &self.scenario, &self.grid, state)
            .map_err(|e| PursuerRejection::Malformed(e.to_string()))?;
        if view.pursuers.get(self.id as usize).is_none() {
            return Err(PursuerRejection::Malformed(format!(
                "the state has no pursuer {}",
                self.id
            )));
        }
        if let Some(seen) = &self.latest {
            if state.tick < seen.state.tick {
                return Err(PursuerRejection::Stale(format!(
                    "state of tick {}, already at {}",
                    state.tick, seen.state.tick
                )));
            }
            if state.tick == seen.state.tick {
                return Ok(self
                    .chosen
                    .iter()
                    .map(|m| PursuerOutput::Move(*m))
                    .collect());
            }
        }
        self.latest = Some(Seen {
            state: state.clone(),
            view,
        });
        self.chosen = None;
        let mut out = self.release_response();
        out.extend(self.release_move());
        Ok(out)
    }

    /// An inquiry: answered once the previous round's outcome is applied; a repeat is answered
    /// with the same response.
    pub fn on_inquiry(
        &mut self,
        inquiry: &CoalitionInquiry,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        validate::inquiry(&self.grid, self.counts, inquiry).map_err(PursuerRejection::Malformed)?;
        if let Some(r) = &self.answered {
            if inquiry.round == r.round {
                return Ok(vec![PursuerOutput::Response(r.clone())]);
            }
            if inquiry.round < r.round {
                return Err(stale("inquiry", inquiry.round, r.round));
            }
        }
        if let Some(a) = &self.assignment {
            if inquiry.round < a.round {
                return Err(stale("inquiry", inquiry.round, a.round));
            }
        }
        if let Some(p) = &self.pending {
            if inquiry.round < p.round {
                return Err(stale("inquiry", inquiry.round, p.round));
            }
        }
        self.pending = Some(inquiry.clone());
        self.sightings = Some(inquiry.clone());
        Ok(self.release_response())
    }

    /// A round's outcome: applied once per round. May release a pending response.
    pub fn on_outcome(
        &mut self,
        outcome: &CoalitionOutcome,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        validate::outcome(self.counts, outcome).map_err(PursuerRejection::Malformed)?;
        if let Some(done) = self.applied {
            if outcome.round == done {
                return Ok(Vec::new());
            }
            if outcome.round < done {
                return Err(stale("outcome", outcome.round, done));
            }
        }
        if let Some(mine) = outcome.outcomes.iter().find(|o| o.pursuer_id == self.id) {
            self.capability.apply(mine);
        }
        self.applied = Some(outcome.round);
        Ok(self.release_response())
    }

    /// The round's coalitions. May release a pending move.
    pub fn on_assignment(
        &mut self,
        assignment: &CoalitionAssignment,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        validate::assignment(self.counts, assignment).map_err(PursuerRejection::Malformed)?;
        if let Some(held) = &self.assignment {
            if assignment.round < held.round {
                return Err(stale("assignment", assignment.round, held.round));
            }
            if assignment.round == held.round {
                // A repeat (the first one counts).
                return Ok(Vec::new());
            }
        }
        if let Some(r) = &self.answered {
            if assignment.round < r.round {
                return Err(stale("assignment", assignment.round, r.round));
            }
        }
        let group = own_group(assignment, self.id);
        self.map = None;
        let round = assignment.round;
        if let Some(g) = group {
            if let Some(k) = self
                .early_maps
                .iter()
                .position(|m| m.round == round && m.group_id == g)
            {
                self.map = Some(self.early_maps.swap_remove(k));
            }
        }
        self.early_maps.retain(|m| m.round > round);
        self.parts.drop_before(round);
        self.assignment = Some(assignment.clone());
        Ok(self.release_move())
    }

    /// A part of a group's payoff map (maps of other groups are ignored): held until every
    /// part of the map is in (`world::payoff_parts`). The whole map may release a pending move.
    pub fn on_payoff_map(
        &mut self,
        part: &PayoffMap,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        if !part.pursuer_ids.contains(&self.id) {
            return Ok(Vec::new());
        }
        validate::payoff_map(&self.grid, self.counts, part).map_err(PursuerRejection::Malformed)?;
        if let Some(held) = &self.assignment {
            if part.round < held.round {
                return Err(stale("payoff map", part.round, held.round));
            }
        }
        let part = crate::mapshare::part(&self.memos, part);
        let parts = match self.parts.add(&part).map_err(PursuerRejection::Malformed)? {
            Added::Complete(parts) => parts,
            Added::Waiting | Added::Repeat => return Ok(Vec::new()),
        };
        let map = crate::mapshare::assembled(&self.memos, &parts, || assemble(&parts));
        let Some(held) = &self.assignment else {
            self.keep_early(map);
            return Ok(Vec::new());
        };
        if map.round > held.round {
            self.keep_early(map);
            return Ok(Vec::new());
        }
        let group = own_group(held, self.id);
        if group != Some(map.group_id) {
            return Err(PursuerRejection::Malformed(format!(
                "the map of group {} lists pursuer {}, whose group in round {} is {:?}",
                map.group_id, self.id, map.round, group
            )));
        }
        if self.map.is_some() {
            // A repeat (the first one counts).
            return Ok(Vec::new());
        }
        self.map = Some(map);
        Ok(self.release_move())
    }

    /// Whether the move of the latest tick waits for the organizer: a round opens on it (or
    /// none was ever assigned) and its assignment, or this pursuer's group's map, is missing.
    /// What a failover watches (`world::driver::EpochFollower`).
    pub fn awaits_organizer(&self) -> bool {
        let Some(seen) = &self.latest else {
            return false;
        };
        if seen.state.finished || self.chosen.is_some() {
            return false;
        }
        let Some(assignment) = &self.assignment else {
            return true;
        };
        let clock = RoundClock::seen_from(assignment, &seen.state);
        let reorganize = self.scenario.organizer.reorganize_on_capture;
        round_due(Some(&clock), &seen.state, reorganize).is_some()
            || (own_group(assignment, self.id).is_some() && self.map.is_none())
    }

    /// (successes, tasks, abandoned): c_s, c_t, c_b of Section 3.1.
    pub fn counters(&self) -> (u32, u32, u32) {
        let c = &self.capability;
        (c.successes, c.tasks, c.abandoned)
    }

    pub fn confidence(&self) -> f64 {
        self.capability.confidence()
    }

    pub fn credit(&self) -> f64 {
        self.capability.credit()
    }

    /// The solved table of the current map, if one was needed so far (for tools and tests).
    pub fn q_table(&self) -> Option<&QTable> {
        self.plan.as_ref().map(|p| &p.table)
    }

    fn keep_early(&mut self, map: Arc<PayoffMap>) {
        if self
            .early_maps
            .iter()
            .any(|m| m.round == map.round && m.group_id == map.group_id)
        {
            return;
        }
        self.early_maps.push(map);
        if self.early_maps.len() > EARLY_MAPS {
            self.early_maps.sort_by_key(|m| m.round);
            self.early_maps.remove(0);
        }
    }

    /// The response to the pending inquiry, once what it needs is in.
    fn release_response(&mut self) -> Vec<PursuerOutput> {
        let Some(inquiry) = &self.pending else {
            return Vec::new();
        };
        let Some(seen) = &self.latest else {
            return Vec::new();
        };
        if seen.state.tick < inquiry.tick {
            return Vec::new();
        }
        let outcome_due = self.answered.is_some() && inquiry.round > 0;
        if outcome_due && self.applied.is_none_or(|r| r + 1 < inquiry.round) {
            return Vec::new();
        }
        let cell = seen.view.pursuers[self.id as usize];
        let response = InquiryResponse {
            episode: 0,
            run_id: 0,
            round: inquiry.round,
            pursuer_id: self.id,
            cell: cell.into(),
            confidence: self.capability.confidence(),
            credit: self.capability.credit(),
            pursuit_range: self.scenario.pursuer.pursuit_range,
        };
        self.pending = None;
        self.answered = Some(response.clone());
        vec![PursuerOutput::Response(response)]
    }

    /// The move of the latest tick, once what it needs is in (and only once).
    fn release_move(&mut self) -> Vec<PursuerOutput> {
        if self.chosen.is_some() {
            return Vec::new();
        }
        let Some(seen) = &self.latest else {
            return Vec::new();
        };
        if seen.state.finished {
            return Vec::new();
        }
        let Some(assignment) = &self.assignment else {
            return Vec::new();
        };
        let tick = seen.state.tick;
        if assignment.tick > tick {
            return Vec::new();
        }
        // The captures counted at the round's start, read from this (newer) state.
        let clock = RoundClock::seen_from(assignment, &seen.state);
        let reorganize = self.scenario.organizer.reorganize_on_capture;
        if round_due(Some(&clock), &seen.state, reorganize).is_some() {
            return Vec::new();
        }
        let group = own_group(assignment, self.id);
        if group.is_some() && self.map.is_none() {
            return Vec::new();
        }
        let action = self.choose();
        let m = Move {
            episode: 0,
            run_id: 0,
            tick,
            role: Move::ROLE_PURSUER,
            agent_id: self.id,
            action: action.code(),
        };
        self.chosen = Some(m);
        vec![PursuerOutput::Move(m)]
    }

    /// The action for the latest tick; everything it needs is held.
    ///
    /// Within the coalition each pursuer has a target evader: with `map_use = "split"` the
    /// one the group's split gives it ([`targets::targets`]), with `"whole"` its nearest group
    /// evader. With `capture_step = "lookahead"`, within `engage_radius` of the target the
    /// joint capture step decides. Otherwise the pursuer follows the Q table (Section 4.3) of
    /// its share of the group's map (`split`) or of the whole map (`whole`), as long as the
    /// map still covers where its evaders are; a map whose window the evaders have left
    /// (coalitions without a life keep theirs until a capture) points to an empty spot, so
    /// then the pursuer heads for its target directly.
    fn choose(&mut self) -> Action {
        let (Some(seen), Some(assignment)) = (&self.latest, &self.assignment) else {
            return Action::Stay;
        };
        let view = &seen.view;
        let me = view.pursuers[self.id as usize];
        let cfg = &self.scenario.pursuer;
        let whole = cfg.map_use == MapUse::Whole;
        let coalition = assignment
            .coalitions
            .iter()
            .find(|c| c.pursuer_ids.contains(&self.id));
        let split = coalition.map(|c| (c, targets::of_coalition(&self.memos, view, cfg, c)));
        let target = split.as_ref().and_then(|(c, t)| {
            let k = c.pursuer_ids.iter().position(|&p| p == self.id)?;
            let e = view.evaders.get(t[k]? as usize)?;
            Some((*e, e.cell.manhattan(me)))
        });
        let (Some((c, targets)), Some((target, distance))) = (split, target) else {
            // No coalition, or all its evaders are caught: head for the nearest free evader,
            // to be close when the next round forms.
            let all: Vec<u32> = (0..self.counts.evaders).collect();
            return match targets::nearest_evader(view, &all, me) {
                Some((e, _)) => steer::toward(view, me, e.cell),
                None => steer::hold(view, me),
            };
        };
        let lookahead = cfg.capture_step == CaptureStep::Lookahead;
        if lookahead && distance <= cfg.engage_radius {
            let engaged: Vec<u32> = c
                .pursuer_ids
                .iter()
                .zip(&targets)
                .filter(|(p, t)| {
                    **t == Some(target.id)
                        && view.pursuers[**p as usize].manhattan(target.cell) <= cfg.engage_radius
                })
                .map(|(p, _)| *p)
                .collect();
            let actions = capture::plan(
                view,
                &engaged,
                &target,
                self.scenario.world.conflict,
                cfg.planner_members as usize,
            );
            let mine = engaged.iter().position(|&id| id == self.id);
            return mine
                .and_then(|k| actions.get(k).copied())
                .unwrap_or_else(|| steer::hold(view, me));
        }
        let Some(map) = &self.map else {
            return steer::toward(view, me, target.cell);
        };
        let covered = if whole {
            c.evader_ids.iter().any(|&e| {
                view.evaders
                    .get(e as usize)
                    .is_some_and(|e| !e.captured && covers(map, e.cell))
            })
        } else {
            covers(map, target.cell)
        };
        if !covered {
            return steer::toward(view, me, target.cell);
        }
        // The whole map's table does not depend on the target.
        let planned_for = if whole { WHOLE_MAP } else { target.id };
        let fresh = self
            .plan
            .as_ref()
            .is_none_or(|p| !same_map(&p.map, map) || p.target != planned_for);
        if fresh {
            let share = if whole {
                None
            } else {
                share_of(
                    &self.memos,
                    map,
                    self.sightings.as_ref(),
                    &c.evader_ids,
                    target.id,
                )
            };
            let table = crate::qcache::solve(
                &self.memos,
                &self.grid,
                share.as_deref().unwrap_or(map),
                &cfg.qlearning,
            );
            self.plan = Some(Plan {
                map: Arc::clone(map),
                target: planned_for,
                table,
            });
        }
        match &self.plan {
            Some(plan) if !plan.table.is_flat() => match cfg.blocked_move {
                BlockedMove::Sidestep => steer::greedy_q(view, me, &plan.table),
                BlockedMove::Hold => steer::follow_q(view, me, &plan.table, cfg.qlearning.discount),
            },
            _ => steer::toward(view, me, target.cell),
        }
    }
}

/// The plan's target when it was solved on the whole group map.
const WHOLE_MAP: u32 = u32::MAX;

/// Whether the map's window holds `cell`.
fn covers(map: &PayoffMap, cell: Cell) -> bool {
    let (dx, dy) = (
        i64::from(cell.x) - i64::from(map.origin_x),
        i64::from(cell.y) - i64::from(map.origin_y),
    );
    dx >= 0 && dy >= 0 && dx < i64::from(map.width) && dy < i64::from(map.height)
}

/// Views kept per store: the state of a tick, and a repeat or two.
const VIEWS: usize = 4;

/// The view of `state` (checked against `scenario`, indexed on `grid`, the scenario's): the
/// one already built for an equal state of an equal scenario by a pursuer of this host, else
/// a new one. Every pursuer of a host receives every state, and indexing it (a sort of all
/// the agents' cells) once per pursuer was a fifth of a large episode's time.
fn view_of(
    memos: &MemoStore,
    scenario: &Scenario,
    grid: &Grid,
    state: &WorldState,
) -> Result<Arc<StateView>, world::StateMismatch> {
    crate::memo::get_or(
        &memos.memos().views,
        VIEWS,
        |(sc, st)| st == state && sc == scenario,
        || (scenario.clone(), state.clone()),
        || StateView::new(scenario, grid, state).map(Arc::new),
    )
}

/// The part of a group's map that belongs to `target`: the cells for which it was the
/// nearest of the group's evaders when the round opened (ties shared). `None` when the map
/// is all its own (one evader) or the round's sightings are unknown.
fn share_of(
    memos: &MemoStore,
    map: &Arc<PayoffMap>,
    sightings: Option<&CoalitionInquiry>,
    group: &[u32],
    target: u32,
) -> Option<Arc<PayoffMap>> {
    let q = sightings.filter(|q| q.round == map.round)?;
    let cells: Vec<(u32, Cell)> = q
        .evaders
        .iter()
        .filter(|e| group.contains(&e.id))
        .map(|e| (e.id, Cell::from(e.cell)))
        .collect();
    let own = cells.iter().position(|(id, _)| *id == target)?;
    if cells.len() < 2 {
        return None;
    }
    crate::mapshare::share(memos, map, &cells, target, || {
        Some(crate::mapshare::owners(memos, map, &cells).cut(map, own))
    })
}

/// The group this pursuer belongs to in the assignment.
fn own_group(a: &CoalitionAssignment, id: u32) -> Option<u32> {
    a.coalitions
        .iter()
        .find(|c| c.pursuer_ids.contains(&id))
        .map(|c| c.group_id)
}

/// Same window and values: the solved table carries over (a new round often re-sends the
/// very same map when its evaders have not moved).
fn same_map(a: &Arc<PayoffMap>, b: &Arc<PayoffMap>) -> bool {
    Arc::ptr_eq(a, b)
        || a.origin_x == b.origin_x
            && a.origin_y == b.origin_y
            && a.width == b.width
            && a.height == b.height
            && a.values == b.values
}

fn stale(what: &str, got: u32, held: u32) -> PursuerRejection {
    PursuerRejection::Stale(format!("{what} of round {got}, already at round {held}"))
}

#[cfg(test)]
mod tests;
