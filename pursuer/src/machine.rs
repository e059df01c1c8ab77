//! A pursuer as a sans-I/O state machine: it answers the organizer's inquiries with its
//! position, confidence, credit and range, applies each round's outcome to its capability,
//! holds its coalition and its group's payoff map, and chooses a move for every tick once it
//! has what that tick needs (the round's assignment and map when a round is due).

use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, InquiryResponse, Move, PayoffMap,
    WorldState,
};
use world::Scenario;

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

pub struct PursuerMachine {}

impl PursuerMachine {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        let _ = (scenario, id);
        todo!()
    }

    pub fn id(&self) -> u32 {
        todo!()
    }

    /// The state of a tick. Returns the move for it when the pursuer holds what the tick needs,
    /// else nothing (the move follows from the input that completes it). A repeated state
    /// returns the same move again (the world asks again when it misses one).
    pub fn on_world_state(
        &mut self,
        state: &WorldState,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let _ = state;
        todo!()
    }

    /// An inquiry: answered once the previous round's outcome is applied; a repeat is answered
    /// with the same response.
    pub fn on_inquiry(
        &mut self,
        inquiry: &CoalitionInquiry,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let _ = inquiry;
        todo!()
    }

    /// A round's outcome: applied once per round. May release a pending response.
    pub fn on_outcome(
        &mut self,
        outcome: &CoalitionOutcome,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let _ = outcome;
        todo!()
    }

    /// The round's coalitions. May release a pending move.
    pub fn on_assignment(
        &mut self,
        assignment: &CoalitionAssignment,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let _ = assignment;
        todo!()
    }

    /// A group's payoff map (maps of other groups are ignored). May release a pending move.
    pub fn on_payoff_map(
        &mut self,
        map: &PayoffMap,
    ) -> Result<Vec<PursuerOutput>, PursuerRejection> {
        let _ = map;
        todo!()
    }

    /// (successes, tasks, abandoned): c_s, c_t, c_b of Section 3.1.
    pub fn counters(&self) -> (u32, u32, u32) {
        todo!()
    }

    pub fn confidence(&self) -> f64 {
        todo!()
    }

    pub fn credit(&self) -> f64 {
        todo!()
    }
}
