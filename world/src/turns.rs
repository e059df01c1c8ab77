//! The order of one iteration, which the paper leaves open: which side's moves are resolved
//! in which phase, whether a move may follow into a cell vacated in its phase, and after
//! which phase eq. 2 is checked. The world's state machine runs the phases; the move rule of
//! each phase is [`crate::rules::resolve_moves`].
//!
//! Every agent decides from the state published for the tick, whatever the order: in the
//! lockstep protocol the world publishes one state per tick and collects every move for it
//! before applying any, so a sequential order only changes how the chosen moves take effect.

use crate::rules::Side;
use crate::scenario::{CaptureCheck, ConflictRule, TurnOrder, WorldConfig};

const BOTH: &[Side] = &[Side::Pursuer, Side::Evader];
const PURSUERS: &[Side] = &[Side::Pursuer];
const EVADERS: &[Side] = &[Side::Evader];

/// The timing rules of an iteration, from `[world]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TurnRules {
    pub order: TurnOrder,
    pub follow: bool,
    pub capture_check: CaptureCheck,
    pub conflict: ConflictRule,
}

impl TurnRules {
    pub fn of(world: &WorldConfig) -> Self {
        Self {
            order: world.turn_order,
            follow: world.follow,
            capture_check: world.capture_check,
            conflict: world.conflict,
        }
    }

    /// The sides whose moves are resolved in each phase, in order. With a sequential order
    /// the sides never contest a cell (the first takes it), so the conflict rule only picks
    /// among agents of one side.
    pub fn phases(&self) -> &'static [&'static [Side]] {
        match self.order {
            TurnOrder::Simultaneous => &[BOTH],
            TurnOrder::PursuersFirst => &[PURSUERS, EVADERS],
            TurnOrder::EvadersFirst => &[EVADERS, PURSUERS],
        }
    }

    /// Whether eq. 2 is checked after `phase` (counted from 0): always after the last one,
    /// and after every one with `after_each_phase`. With one phase the two settings agree.
    pub fn checks_capture_after(&self, phase: usize) -> bool {
        phase + 1 == self.phases().len() || self.capture_check == CaptureCheck::AfterEachPhase
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(order: TurnOrder, capture_check: CaptureCheck) -> TurnRules {
        TurnRules {
            order,
            follow: false,
            capture_check,
            conflict: ConflictRule::Random,
        }
    }

    #[test]
    fn phases_follow_the_turn_order() {
        let end = CaptureCheck::EndOfIteration;
        assert_eq!(rules(TurnOrder::Simultaneous, end).phases(), &[BOTH]);
        assert_eq!(
            rules(TurnOrder::PursuersFirst, end).phases(),
            &[PURSUERS, EVADERS]
        );
        assert_eq!(
            rules(TurnOrder::EvadersFirst, end).phases(),
            &[EVADERS, PURSUERS]
        );
    }

    #[test]
    fn simultaneous_checks_once_whatever_the_capture_setting() {
        for check in [CaptureCheck::EndOfIteration, CaptureCheck::AfterEachPhase] {
            let r = rules(TurnOrder::Simultaneous, check);
            assert!(r.checks_capture_after(0));
        }
        let end = rules(TurnOrder::PursuersFirst, CaptureCheck::EndOfIteration);
        assert!(!end.checks_capture_after(0) && end.checks_capture_after(1));
        let each = rules(TurnOrder::PursuersFirst, CaptureCheck::AfterEachPhase);
        assert!(each.checks_capture_after(0) && each.checks_capture_after(1));
    }
}
