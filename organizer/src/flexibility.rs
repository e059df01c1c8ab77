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

/// Each pursuer's target evader in one round, by pursuer id (`None`: in no coalition, or in
/// one without evaders).
pub type Targets = std::collections::BTreeMap<u32, u32>;

/// The paper's own wording of the degree: reorganizations "if one of the pursuer change the
/// target evader". A pursuer's target in a round is the evader of its coalition for which its
/// membership μ_e(p) is highest (the evader it was recruited for; ties: the lowest evader id).
/// Between two consecutive rounds, every coalition with at least one member whose target
/// changed (a new evader, or a target where it had none) counts as one reorganization: "its
/// fellow group members need to reorganize and make a new coalition".
pub fn retarget_reorganizations(
    previous: &Targets,
    current: &Targets,
    coalitions: &[Vec<u32>],
) -> u32 {
    coalitions
        .iter()
        .filter(|set| {
            set.iter()
                .any(|p| current.get(p).is_some_and(|t| previous.get(p) != Some(t)))
        })
        .count() as u32
}

/// The running retarget degree of one episode (see [`retarget_reorganizations`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RetargetFlexibility {
    total: u32,
    previous: Option<Targets>,
}

impl RetargetFlexibility {
    /// Records a round's targets and coalitions; returns the running total. The first round
    /// recorded adds nothing.
    pub fn record(&mut self, targets: Targets, coalitions: &[Vec<u32>]) -> u32 {
        if let Some(prev) = &self.previous {
            self.total = self
                .total
                .saturating_add(retarget_reorganizations(prev, &targets, coalitions));
        }
        self.previous = Some(targets);
        self.total
    }

    pub fn total(&self) -> u32 {
        self.total
    }

    /// The count of an organizer that takes over (a failover) at `total`: the previous
    /// round's targets came from memberships only the old organizer computed, so the first
    /// round formed after the takeover adds nothing.
    pub fn resume(total: u32) -> Self {
        Self {
            total,
            previous: None,
        }
    }
}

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

    /// The count of an organizer that takes over (a failover): `total` so far and the last
    /// round's pursuer sets (each sorted), both read from that round's assignment.
    pub fn resume(total: u32, previous: Vec<Vec<u32>>) -> Self {
        Self {
            total,
            previous: Some(previous),
        }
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
    fn retargets_count_coalitions_with_a_changed_target() {
        let t = |pairs: &[(u32, u32)]| pairs.iter().copied().collect::<Targets>();
        let prev = t(&[(0, 5), (1, 5), (2, 6), (3, 6)]);
        let sets = vec![vec![0, 1], vec![2, 3]];
        // Nobody changed: nothing counts, even if the sets had changed.
        assert_eq!(retarget_reorganizations(&prev, &prev, &sets), 0);
        // Pursuer 3 now goes for evader 7 inside the second coalition: one reorganization.
        let cur = t(&[(0, 5), (1, 5), (2, 6), (3, 7)]);
        assert_eq!(retarget_reorganizations(&prev, &cur, &sets), 1);
        // A pursuer that had no target and now has one counts; losing one does not.
        let cur = t(&[(0, 5), (1, 5), (2, 6), (3, 6), (4, 6)]);
        assert_eq!(
            retarget_reorganizations(&prev, &cur, &[vec![0, 1], vec![2, 3, 4]]),
            1
        );
        let cur = t(&[(0, 5), (1, 5)]);
        assert_eq!(retarget_reorganizations(&prev, &cur, &[vec![0, 1]]), 0);
        let mut f = RetargetFlexibility::default();
        assert_eq!(f.record(prev.clone(), &sets), 0);
        assert_eq!(f.record(t(&[(0, 6), (1, 6), (2, 5), (3, 5)]), &sets), 2);
        assert_eq!(f.total(), 2);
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
