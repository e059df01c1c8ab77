//! The flexibility degree (Section 6): "how many times pursuer agents reorganize and make a
//! coalition formation towards the evader agents, if one of the pursuers changes the target
//! evader".
//!
//! Definition used here: at every round after the first, each coalition whose pursuer set is
//! not exactly the pursuer set of some coalition of the previous round counts as one
//! reorganization; the degree is the sum over the episode. A coalition that someone joined
//! or left because a pursuer changed its target is such a set; a coalition carried over
//! unchanged (even if its evaders changed, e.g. after a capture) is not. Coalitions without
//! pursuers are no formation and never count.

/// Reorganizations between two consecutive rounds. Each pursuer set must be sorted.
pub fn reorganizations(previous: &[Vec<u32>], current: &[Vec<u32>]) -> u32 {
    current
        .iter()
        .filter(|set| !set.is_empty() && !previous.iter().any(|p| p == *set))
        .count() as u32
}

/// The running degree of one episode.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Flexibility {
    total: u32,
    previous: Option<Vec<Vec<u32>>>,
}

impl Flexibility {
    /// Records a round's pursuer sets (each sorted) and returns the running total. The first
    /// round recorded adds nothing.
    pub fn record(&mut self, sets: Vec<Vec<u32>>) -> u32 {
        if let Some(prev) = &self.previous {
            self.total = self.total.saturating_add(reorganizations(prev, &sets));
        }
        self.previous = Some(sets);
        self.total
    }

    pub fn total(&self) -> u32 {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_changed_sets() {
        let prev = vec![vec![0, 1], vec![2, 3], vec![4]];
        // Same sets in another order: nothing changed.
        assert_eq!(
            reorganizations(&prev, &[vec![4], vec![0, 1], vec![2, 3]]),
            0
        );
        // Pursuer 3 moved from the second coalition to the third: both sets are new.
        assert_eq!(
            reorganizations(&prev, &[vec![0, 1], vec![2], vec![3, 4]]),
            2
        );
        // Two coalitions merged: one new set.
        assert_eq!(reorganizations(&prev, &[vec![0, 1, 2, 3], vec![4]]), 1);
        // Empty coalitions never count.
        assert_eq!(
            reorganizations(&prev, &[vec![0, 1], vec![], vec![2, 3, 4]]),
            1
        );
    }

    #[test]
    fn accumulates_over_rounds() {
        let mut f = Flexibility::default();
        assert_eq!(f.record(vec![vec![0, 1], vec![2, 3]]), 0);
        assert_eq!(f.record(vec![vec![0, 1], vec![2, 3]]), 0);
        assert_eq!(f.record(vec![vec![0], vec![1, 2, 3]]), 2);
        assert_eq!(f.record(vec![vec![0, 1, 2, 3]]), 3);
        assert_eq!(f.total(), 3);
    }
}
