//! Evader priority (eq. 1) and reward (Section 4.2), as broadcast in every inquiry.
//!
//! pr_i = (1 + P(e_i)) / d_i, where P(e_i) counts the pursuers whose pursuit range contains
//! the evader: an evader with many pursuers nearby and a low difficulty is the cheapest to
//! catch, so its group is served first. Re_i = d_i: a harder evader pays more.

use pursuit_msgs::EvaderSighting;
use world::{Cell, EvaderView};

/// P(e_i): pursuers within `range` (Euclidean, inclusive) of the evader.
pub fn pursuers_in_range(evader: Cell, pursuers: &[Cell], range: f64) -> u32 {
    pursuers
        .iter()
        .filter(|p| p.euclidean(evader) <= range)
        .count() as u32
}

/// Eq. 1. A difficulty of 0 describes no real evader (the machine rejects such states); it
/// counts as 1 here so the value stays finite whatever the caller passes.
pub fn priority(in_range: u32, difficulty: u8) -> f64 {
    (1.0 + f64::from(in_range)) / f64::from(difficulty.max(1))
}

/// Re_i = d_i.
pub fn reward(difficulty: u8) -> f64 {
    f64::from(difficulty)
}

/// The inquiry's list: every live evader, by id, with its reward and priority.
pub fn sightings(evaders: &[EvaderView], pursuers: &[Cell], range: f64) -> Vec<EvaderSighting> {
    let mut out: Vec<EvaderSighting> = evaders
        .iter()
        .filter(|e| !e.captured)
        .map(|e| EvaderSighting {
            id: e.id,
            cell: e.cell.into(),
            difficulty: e.difficulty,
            reward: reward(e.difficulty),
            priority: priority(pursuers_in_range(e.cell, pursuers, range), e.difficulty),
        })
        .collect();
    out.sort_by_key(|s| s.id);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_inclusive_and_euclidean() {
        let e = Cell::new(0, 0);
        // Distances 5 (3-4-5), 5, √50 ≈ 7.07 and 4.
        let ps = [
            Cell::new(3, 4),
            Cell::new(0, 5),
            Cell::new(5, 5),
            Cell::new(4, 0),
        ];
        assert_eq!(pursuers_in_range(e, &ps, 5.0), 3);
        assert_eq!(pursuers_in_range(e, &ps, 4.99), 1);
        assert_eq!(pursuers_in_range(e, &ps, 7.1), 4);
        assert_eq!(pursuers_in_range(e, &[], 7.1), 0);
    }

    #[test]
    fn eq1_by_hand() {
        // Three pursuers in range, difficulty 2: (1 + 3) / 2.
        assert_eq!(priority(3, 2), 2.0);
        // None in range, difficulty 4: 1/4.
        assert_eq!(priority(0, 4), 0.25);
        assert_eq!(priority(2, 0), 3.0);
        assert_eq!(reward(3), 3.0);
    }

    #[test]
    fn sightings_skip_captured_and_sort_by_id() {
        let evaders = [
            EvaderView {
                id: 1,
                cell: Cell::new(10, 10),
                difficulty: 4,
                captured: false,
            },
            EvaderView {
                id: 0,
                cell: Cell::new(0, 0),
                difficulty: 2,
                captured: false,
            },
            EvaderView {
                id: 2,
                cell: Cell::new(5, 5),
                difficulty: 3,
                captured: true,
            },
        ];
        let pursuers = [Cell::new(1, 0), Cell::new(10, 12)];
        let s = sightings(&evaders, &pursuers, 2.0);
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].id, s[0].reward, s[0].priority), (0, 2.0, 1.0));
        assert_eq!((s[1].id, s[1].reward, s[1].priority), (1, 4.0, 0.5));
        assert_eq!(s[1].cell, pursuit_msgs::GridCell::new(10, 10));
    }
}
