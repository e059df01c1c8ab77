//! The organizer as a sans-I/O state machine (Section 5): it watches the world's states,
//! opens a round when [`round_due`](crate::schedule::round_due) says so (first publishing the
//! outcome of the round that ended, then the inquiry), collects one response per pursuer,
//! then computes memberships, groups the evaders by the scenario's case, forms the coalitions
//! and builds each group's payoff map. It never reads a clock or a socket: the node binary and
//! the in-process runner feed it messages and publish what it returns.

use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, InquiryResponse, PayoffMap, WorldState,
};
use world::Scenario;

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
    // Implementation detail; see the methods.
}

impl OrganizerMachine {
    pub fn new(scenario: &Scenario) -> Self {
        let _ = scenario;
        todo!()
    }

    /// Feeds the state of a tick. Returns `[Outcome, Inquiry]` when it opens a round
    /// (`[Inquiry]` for the first round), else nothing. A repeated state (same tick) returns
    /// nothing new; use [`Self::resend`] to repeat the current round's messages.
    pub fn on_world_state(
        &mut self,
        state: &WorldState,
    ) -> Result<Vec<OrganizerOutput>, OrganizerRejection> {
        let _ = state;
        todo!()
    }

    /// Feeds one pursuer's response. When the last expected response of the open round
    /// arrives, returns `[Assignment, PayoffMap per group]` and closes collection.
    pub fn on_response(
        &mut self,
        response: &InquiryResponse,
    ) -> Result<Vec<OrganizerOutput>, OrganizerRejection> {
        let _ = response;
        todo!()
    }

    /// Everything published for the current round so far (outcome, inquiry and, once formed,
    /// assignment and maps), for re-sending when a peer missed them. Idempotent for receivers.
    pub fn resend(&self) -> Vec<OrganizerOutput> {
        todo!()
    }

    /// The open round still waiting for responses, if any, and the pursuers not heard from.
    pub fn waiting_for(&self) -> Option<(u32, Vec<u32>)> {
        todo!()
    }

    /// Reorganizations so far (the flexibility degree).
    pub fn flexibility(&self) -> u32 {
        todo!()
    }
}
