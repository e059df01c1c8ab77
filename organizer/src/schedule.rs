//! When a coalition round starts. Both the organizer and every pursuer apply this rule to the
//! states they see, so a pursuer knows, without an extra message, whether it must wait for a
//! new assignment before it moves at a tick.

use pursuit_msgs::{CoalitionAssignment, WorldState};

/// What a running round looks like to the rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RoundClock {
    pub round: u32,
    pub start_tick: u64,
    /// `u64::MAX` for coalitions without a lifetime (case AGR).
    pub expires_tick: u64,
    /// Evaders captured when the round started.
    pub captured_at_start: usize,
}

impl RoundClock {
    /// The clock of an assignment; `captured_at_start` comes from the state of its tick.
    pub fn of(assignment: &CoalitionAssignment, captured_at_start: usize) -> Self {
        Self {
            round: assignment.round,
            start_tick: assignment.tick,
            expires_tick: assignment.expires_tick,
            captured_at_start,
        }
    }
}

/// Why a round starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoundTrigger {
    First,
    LifeExpired,
    Capture,
}

/// Whether the state opens a new round, and why. A finished state opens none.
pub fn round_due(
    current: Option<&RoundClock>,
    state: &WorldState,
    reorganize_on_capture: bool,
) -> Option<RoundTrigger> {
    if state.finished {
        return None;
    }
    let Some(clock) = current else {
        return Some(RoundTrigger::First);
    };
    if state.tick <= clock.start_tick {
        return None;
    }
    if state.tick >= clock.expires_tick {
        return Some(RoundTrigger::LifeExpired);
    }
    let captured = state.evaders.iter().filter(|e| e.captured).count();
    if reorganize_on_capture && captured > clock.captured_at_start {
        return Some(RoundTrigger::Capture);
    }
    None
}

/// Evaders captured in a state.
pub fn captured_count(state: &WorldState) -> usize {
    state.evaders.iter().filter(|e| e.captured).count()
}
