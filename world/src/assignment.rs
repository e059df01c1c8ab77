//! The bottleneck assignment of pursuers to evaders: every evader gets the pursuers it needs
//! (eq. 2's count less its walls and obstacles), and the longest walk any of them has is as
//! short as it can be; among the assignments with that longest walk, the one with the least
//! walking in total. An episode against slow evaders lasts as long as its slowest capture, so
//! this is the formation that minimises it, the engineered alternative to the paper's greedy
//! one (`organizer.formation = "bottleneck"`, `pursuer.split = "bottleneck"`).
//!
//! The organizer (to form coalitions) and the pursuers (to divide a group's evaders) call the
//! same function on the same cells, so they agree without a message. Walks are Manhattan
//! distances to a cell next to the evader, ignoring obstacles and the other agents: a plan for
//! the next few iterations, not a path.

use crate::grid::Cell;
use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;

/// One evader to staff: where it stands and how many pursuers it still needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Demand {
    pub cell: Cell,
    pub need: u32,
}

/// The walk from `p` to a cell next to `e`.
fn walk(p: Cell, e: Cell) -> u32 {
    p.manhattan(e).saturating_sub(1)
}

/// For each pursuer (in input order), the index of the demand it serves, or `None` when it is
/// not needed. When the pursuers are fewer than the needs, the demands are served in the
/// order given (the caller lists the most urgent first) until the pursuers run out.
pub fn bottleneck_assignment(pursuers: &[Cell], demands: &[Demand]) -> Vec<Option<usize>> {
    let mut slots: Vec<usize> = Vec::new();
    for (k, d) in demands.iter().enumerate() {
        for _ in 0..d.need {
            if slots.len() < pursuers.len() {
                slots.push(k);
            }
        }
    }
    let mut out = vec![None; pursuers.len()];
    if slots.is_empty() {
        return out;
    }
    let dist = |s: usize, p: usize| walk(pursuers[p], demands[slots[s]].cell);
    let mut lengths: Vec<u32> = (0..slots.len())
        .flat_map(|s| (0..pursuers.len()).map(move |p| (s, p)))
        .map(|(s, p)| dist(s, p))
        .collect();
    lengths.sort_unstable();
    lengths.dedup();
    // The shortest longest walk for which every slot can be matched (binary search; the
    // longest length always works since there are at least as many pursuers as slots).
    let (mut lo, mut hi) = (0, lengths.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if perfect_matching(slots.len(), pursuers.len(), |s, p| {
            dist(s, p) <= lengths[mid]
        }) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let limit = lengths[lo];
    // Within that limit, the least total walk. A walk over the limit costs more than any
    // assignment within it, so the optimum never takes one.
    let over = i64::from(lengths[lengths.len() - 1] + 1) * slots.len() as i64 + 1;
    let weights = Matrix::from_fn(slots.len(), pursuers.len(), |(s, p)| {
        let d = dist(s, p);
        if d <= limit {
            i64::from(d)
        } else {
            over
        }
    });
    let (_, chosen) = kuhn_munkres_min(&weights);
    for (s, &p) in chosen.iter().enumerate() {
        out[p] = Some(slots[s]);
    }
    out
}

/// Whether every one of `rows` can be matched to a distinct column through allowed pairs
/// (Kuhn's augmenting paths; the sizes here are a few dozen).
fn perfect_matching(rows: usize, cols: usize, allowed: impl Fn(usize, usize) -> bool) -> bool {
    fn augment(
        r: usize,
        cols: usize,
        allowed: &dyn Fn(usize, usize) -> bool,
        seen: &mut [bool],
        owner: &mut [Option<usize>],
    ) -> bool {
        for c in 0..cols {
            if !allowed(r, c) || seen[c] {
                continue;
            }
            seen[c] = true;
            if owner[c].is_none_or(|o| augment(o, cols, allowed, seen, owner)) {
                owner[c] = Some(r);
                return true;
            }
        }
        false
    }
    let mut owner = vec![None; cols];
    (0..rows).all(|r| {
        let mut seen = vec![false; cols];
        augment(r, cols, &allowed, &mut seen, &mut owner)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn d(x: i32, y: i32, need: u32) -> Demand {
        Demand {
            cell: Cell::new(x, y),
            need,
        }
    }

    #[test]
    fn the_longest_walk_is_minimised_before_the_total() {
        // Evader A at (0,0) needs 1, evader B at (10,0) needs 1. Pursuer 0 stands at (5,0),
        // pursuer 1 at (1,0). Nearest-first would send 1 to A (walk 0) and 0 to B (walk 4);
        // that is also the bottleneck optimum here.
        let p = [Cell::new(5, 0), Cell::new(1, 0)];
        assert_eq!(
            bottleneck_assignment(&p, &[d(0, 0, 1), d(10, 0, 1)]),
            vec![Some(1), Some(0)]
        );
        // Pursuer 0 at (2,0), pursuer 1 at (3,0); A at (0,0), B at (20,0). Greedy closest
        // pairs give 0 → A (1) and 1 → B (16): longest 16. So does every assignment's
        // longest walk (someone walks to B); the total then decides: 0 → A, 1 → B.
        let p = [Cell::new(2, 0), Cell::new(3, 0)];
        assert_eq!(
            bottleneck_assignment(&p, &[d(0, 0, 1), d(20, 0, 1)]),
            vec![Some(0), Some(1)]
        );
        // Three pursuers, A at (0,0) needs 2, B at (9,0) needs 1. Pursuers at (1,0), (2,0)
        // and (4,0): closest pairs give A (1,0),(2,0) and B (4,0) walks 0,1,4; the optimum is
        // the same. With B needing 2 and A 1: B takes (4,0) and (2,0) (4 and 6), A (1,0).
        let p = [Cell::new(1, 0), Cell::new(2, 0), Cell::new(4, 0)];
        assert_eq!(
            bottleneck_assignment(&p, &[d(0, 0, 2), d(9, 0, 1)]),
            vec![Some(0), Some(0), Some(1)]
        );
        assert_eq!(
            bottleneck_assignment(&p, &[d(0, 0, 1), d(9, 0, 2)]),
            vec![Some(0), Some(1), Some(1)]
        );
    }

    #[test]
    fn short_of_pursuers_the_first_demands_are_served() {
        let p = [Cell::new(5, 5), Cell::new(6, 5)];
        let out = bottleneck_assignment(&p, &[d(0, 0, 1), d(9, 9, 3)]);
        assert_eq!(out.iter().filter(|o| **o == Some(0)).count(), 1);
        assert_eq!(out.iter().filter(|o| **o == Some(1)).count(), 1);
        // Nobody needed: nobody assigned.
        assert_eq!(bottleneck_assignment(&p, &[d(0, 0, 0)]), vec![None, None]);
        assert_eq!(bottleneck_assignment(&[], &[d(0, 0, 2)]), vec![]);
    }

    /// The longest walk of an assignment.
    fn longest(p: &[Cell], ds: &[Demand], out: &[Option<usize>]) -> u32 {
        out.iter()
            .zip(p)
            .filter_map(|(k, c)| k.map(|k| walk(*c, ds[k].cell)))
            .max()
            .unwrap_or(0)
    }

    proptest! {
        #[test]
        fn no_assignment_has_a_shorter_longest_walk(
            cells in proptest::collection::vec((0i32..12, 0i32..12), 1..6),
            demands in proptest::collection::vec((0i32..12, 0i32..12, 0u32..3), 1..4),
        ) {
            let p: Vec<Cell> = cells.iter().map(|(x, y)| Cell::new(*x, *y)).collect();
            let ds: Vec<Demand> = demands.iter().map(|(x, y, n)| d(*x, *y, *n)).collect();
            let out = bottleneck_assignment(&p, &ds);
            // Each demand gets what it needs, or what is left when pursuers run out.
            let mut left = p.len() as u32;
            for (k, dem) in ds.iter().enumerate() {
                let want = dem.need.min(left);
                left -= want;
                prop_assert_eq!(out.iter().filter(|o| **o == Some(k)).count() as u32, want);
            }
            // Brute force over every way to give each pursuer a demand or none.
            let best = longest(&p, &ds, &out);
            let n = ds.len() + 1;
            for code in 0..n.pow(p.len() as u32) {
                let mut c = code;
                let cand: Vec<Option<usize>> = (0..p.len()).map(|_| {
                    let k = c % n;
                    c /= n;
                    (k < ds.len()).then_some(k)
                }).collect();
                let fits = (0..ds.len()).all(|k| {
                    cand.iter().filter(|o| **o == Some(k)).count()
                        == out.iter().filter(|o| **o == Some(k)).count()
                });
                if fits {
                    prop_assert!(longest(&p, &ds, &cand) >= best);
                }
            }
        }
    }
}
