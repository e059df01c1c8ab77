//! Confidence and credit (Section 3.1): what a pursuer has learnt about itself from the rounds
//! it took part in, fed to the organizer's membership function (eq. 3).

use pursuit_msgs::PursuerOutcome;

/// The three counters of Section 3.1.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Capability {
    /// c_s: evaders of its group captured while it was in the group.
    pub successes: u32,
    /// c_t: rounds it took part in.
    pub tasks: u32,
    /// c_b: evaders of its group still free when a coalition's life ran out.
    pub abandoned: u32,
}

/// The floor of both values: the paper's ranges are [0.1, 1].
const FLOOR: f64 = 0.1;

impl Capability {
    /// Conf = max(0.1, c_s / c_t), clamped to [0.1, 1]. Several evaders of one group can be
    /// captured in one round, so c_s may exceed c_t; the clamp keeps the paper's range. With
    /// no task yet there is no evidence against the pursuer, so it starts fully trusted (1.0)
    /// rather than at the floor, which would bias the first round against everyone equally.
    pub fn confidence(&self) -> f64 {
        if self.tasks == 0 {
            return 1.0;
        }
        (f64::from(self.successes) / f64::from(self.tasks)).clamp(FLOOR, 1.0)
    }

    /// Credit = 1 − c_b / (c_t + c_s), clamped to [0.1, 1] (the paper's min(1, ·) only bounds
    /// it from above; its stated range adds the floor). 1.0 before any task, as above.
    pub fn credit(&self) -> f64 {
        let denom = u64::from(self.tasks) + u64::from(self.successes);
        if self.tasks == 0 || denom == 0 {
            return 1.0;
        }
        (1.0 - f64::from(self.abandoned) / denom as f64).clamp(FLOOR, 1.0)
    }

    /// Applies one round's outcome. Saturating: a very long episode cannot wrap a counter.
    pub fn apply(&mut self, outcome: &PursuerOutcome) {
        if outcome.participated {
            self.tasks = self.tasks.saturating_add(1);
        }
        self.successes = self.successes.saturating_add(outcome.rewards);
        self.abandoned = self.abandoned.saturating_add(outcome.punishments);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(participated: bool, rewards: u32, punishments: u32) -> PursuerOutcome {
        PursuerOutcome {
            pursuer_id: 0,
            participated,
            rewards,
            punishments,
        }
    }

    #[test]
    fn untested_pursuer_is_trusted() {
        let c = Capability::default();
        assert_eq!((c.confidence(), c.credit()), (1.0, 1.0));
    }

    #[test]
    fn hand_computed_cases() {
        let mut c = Capability::default();
        // Round 1: took part, nothing caught, two evaders abandoned.
        c.apply(&outcome(true, 0, 2));
        assert_eq!((c.successes, c.tasks, c.abandoned), (0, 1, 2));
        // c_s/c_t = 0 → floor; 1 − 2/1 = −1 → floor.
        assert_eq!(c.confidence(), 0.1);
        assert_eq!(c.credit(), 0.1);
        // Round 2: took part, one capture.
        c.apply(&outcome(true, 1, 0));
        assert_eq!((c.successes, c.tasks, c.abandoned), (1, 2, 2));
        assert!((c.confidence() - 0.5).abs() < 1e-12);
        // 1 − 2/(2+1) = 1/3.
        assert!((c.credit() - 1.0 / 3.0).abs() < 1e-12);
        // Rounds 3 and 4: two captures each.
        c.apply(&outcome(true, 2, 0));
        c.apply(&outcome(true, 2, 0));
        assert_eq!((c.successes, c.tasks, c.abandoned), (5, 4, 2));
        // 5/4 clamps to 1; 1 − 2/9 = 7/9.
        assert_eq!(c.confidence(), 1.0);
        assert!((c.credit() - 7.0 / 9.0).abs() < 1e-12);
    }

    #[test]
    fn not_participating_changes_only_the_given_counts() {
        let mut c = Capability::default();
        c.apply(&outcome(false, 0, 0));
        assert_eq!(c, Capability::default());
        c.apply(&outcome(true, 3, 1));
        assert!((c.credit() - 0.75).abs() < 1e-12);
        assert_eq!(c.confidence(), 1.0);
    }

    #[test]
    fn counters_saturate() {
        let mut c = Capability {
            successes: u32::MAX,
            tasks: u32::MAX,
            abandoned: 0,
        };
        c.apply(&outcome(true, 5, 5));
        assert_eq!((c.successes, c.tasks, c.abandoned), (u32::MAX, u32::MAX, 5));
        assert!(c.confidence() <= 1.0 && c.credit() >= 0.1);
    }
}
