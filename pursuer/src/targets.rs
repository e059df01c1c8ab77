//! Who goes for which evader inside a coalition. The organizer gives a group its evaders and
//! pursuers; the pursuers divide the evaders among themselves, each by the same rule on the
//! same state, so they agree without a message.

use crate::memo::{self, MemoStore};
use pursuit_msgs::Coalition;
use world::assignment::{bottleneck_assignment, Demand};
use world::rules::CaptureRule;
use world::scenario::{MapUse, PursuerConfig, Split};
use world::{Cell, EvaderView, StateView, Surroundings};

/// Each coalition member's target evader, in `c.pursuer_ids` order, by the rule the scenario
/// sets (`pursuer.map_use` and `pursuer.split`): what every member computes for itself, and
/// what the visualizer draws. Answered from the host's store when the same split was made.
pub fn of_coalition(
    memos: &MemoStore,
    view: &StateView,
    cfg: &PursuerConfig,
    c: &Coalition,
) -> Vec<Option<u32>> {
    let key = SplitKey::of(view, cfg, c);
    memo::get_or(
        &memos.memos().splits,
        SPLIT_MEMO,
        |k| *k == key,
        || SplitKey::of(view, cfg, c),
        || split(view, cfg, c),
    )
}

/// Splits kept per store: one per coalition of a round is plenty.
const SPLIT_MEMO: usize = 16;

/// Everything a split reads: the rule, the members and their cells, the group's evaders as
/// seen, and what eq. 2 needs of the grid. Every member of a coalition computes the same split
/// from the same state, a quadratic sort of (member, evader) pairs; in one process the memo
/// lets one member compute it for all. The key compares the inputs exactly, so a hit is what
/// a fresh split gives, whether or not the agents share a process.
#[derive(PartialEq)]
pub(crate) struct SplitKey {
    rule: (MapUse, Split),
    pursuer_ids: Vec<u32>,
    evader_ids: Vec<u32>,
    members: Vec<Option<Cell>>,
    evaders: Vec<Option<EvaderView>>,
    grid: (u32, u32, Vec<Cell>),
    capture: CaptureRule,
}

impl SplitKey {
    fn of(view: &StateView, cfg: &PursuerConfig, c: &Coalition) -> SplitKey {
        SplitKey {
            rule: (cfg.map_use, cfg.split),
            pursuer_ids: c.pursuer_ids.clone(),
            evader_ids: c.evader_ids.clone(),
            members: c
                .pursuer_ids
                .iter()
                .map(|&p| view.pursuers.get(p as usize).copied())
                .collect(),
            evaders: c
                .evader_ids
                .iter()
                .map(|&e| view.evaders.get(e as usize).copied())
                .collect(),
            grid: (
                view.grid.width(),
                view.grid.height(),
                view.grid.obstacle_cells(),
            ),
            capture: view.capture,
        }
    }
}

/// [`of_coalition`] without a store: the split computed afresh (for a reader that is no
/// pursuer, like the visualizer).
pub fn split(view: &StateView, cfg: &PursuerConfig, c: &Coalition) -> Vec<Option<u32>> {
    match (cfg.map_use, cfg.split) {
        (MapUse::Whole, _) => nearest_targets(view, &c.pursuer_ids, &c.evader_ids),
        (MapUse::Split, Split::ClosestPairs) => targets(view, &c.pursuer_ids, &c.evader_ids),
        (MapUse::Split, Split::Bottleneck) => {
            bottleneck_targets(view, &c.pursuer_ids, &c.evader_ids)
        }
    }
}

/// The group's live evader nearest to `from` (Manhattan), ties to the lowest id.
pub fn nearest_evader(view: &StateView, evaders: &[u32], from: Cell) -> Option<(EvaderView, u32)> {
    evaders
        .iter()
        .filter_map(|&id| view.evaders.get(id as usize))
        .filter(|e| !e.captured)
        .map(|e| (*e, e.cell.manhattan(from)))
        .min_by_key(|(e, d)| (*d, e.id))
}

/// The group's evaders still free, in `evaders` order.
fn live_evaders(view: &StateView, evaders: &[u32]) -> Vec<EvaderView> {
    evaders
        .iter()
        .filter_map(|&id| view.evaders.get(id as usize))
        .filter(|e| !e.captured)
        .copied()
        .collect()
}

/// Each pursuer's nearest live group evader, in `pursuers` order: the target of a member
/// that plans on the whole group map (`map_use = "whole"`), where the map, not a split,
/// decides where it goes.
pub fn nearest_targets(view: &StateView, pursuers: &[u32], evaders: &[u32]) -> Vec<Option<u32>> {
    pursuers
        .iter()
        .map(|&p| {
            view.pursuers
                .get(p as usize)
                .and_then(|c| nearest_evader(view, evaders, *c))
                .map(|(e, _)| e.id)
        })
        .collect()
}

/// The split by the bottleneck assignment (`pursuer.split = "bottleneck"`): each live group
/// evader is owed what eq. 2 still needs, in id order when members are short; members left
/// over take their nearest evader. Every member computes the same split from the same state.
pub fn bottleneck_targets(view: &StateView, pursuers: &[u32], evaders: &[u32]) -> Vec<Option<u32>> {
    let mut out = nearest_targets(view, pursuers, evaders);
    let live = live_evaders(view, evaders);
    if live.len() < 2 {
        return out;
    }
    let known: Vec<usize> = (0..pursuers.len())
        .filter(|&j| view.pursuers.get(pursuers[j] as usize).is_some())
        .collect();
    let cells: Vec<Cell> = known
        .iter()
        .map(|&j| view.pursuers[pursuers[j] as usize])
        .collect();
    let demands: Vec<Demand> = live
        .iter()
        .map(|e| Demand {
            cell: e.cell,
            need: Surroundings::pursuers_needed(&view.grid, e.cell, e.difficulty, view.capture),
        })
        .collect();
    for (k, served) in bottleneck_assignment(&cells, &demands)
        .into_iter()
        .enumerate()
    {
        if let Some(e) = served {
            out[known[k]] = Some(live[e].id);
        }
    }
    out
}

/// Which group evader each group pursuer goes for, in `pursuers` order.
///
/// Each evader is owed the pursuers eq. 2 still needs next to it (walls and obstacles
/// count), and the closest (pursuer, evader) pairs are matched first (ties by pursuer id,
/// then evader id) until every evader has its share; pursuers left over take their nearest
/// evader. With one evader this is everyone on it. Every member computes the same split from
/// the same state, so a group of several evaders divides itself instead of everyone chasing
/// the closest one.
pub fn targets(view: &StateView, pursuers: &[u32], evaders: &[u32]) -> Vec<Option<u32>> {
    let cell_of = |id: u32| view.pursuers.get(id as usize).copied();
    let mut out: Vec<Option<u32>> = pursuers
        .iter()
        .map(|&p| {
            cell_of(p)
                .and_then(|c| nearest_evader(view, evaders, c))
                .map(|(e, _)| e.id)
        })
        .collect();
    let live = live_evaders(view, evaders);
    if live.len() < 2 {
        return out;
    }
    let mut owed: Vec<u32> = live
        .iter()
        .map(|e| Surroundings::pursuers_needed(&view.grid, e.cell, e.difficulty, view.capture))
        .collect();
    let mut pairs: Vec<(u32, u32, u32, usize, usize)> = Vec::new();
    for (j, &p) in pursuers.iter().enumerate() {
        let Some(c) = cell_of(p) else { continue };
        for (k, e) in live.iter().enumerate() {
            pairs.push((c.manhattan(e.cell), p, e.id, j, k));
        }
    }
    pairs.sort_unstable();
    let mut taken = vec![false; pursuers.len()];
    for &(_, _, _, j, k) in &pairs {
        if taken[j] || owed[k] == 0 {
            continue;
        }
        taken[j] = true;
        owed[k] -= 1;
        out[j] = Some(live[k].id);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{ids, view};

    #[test]
    fn nearest_evader_breaks_ties_by_id_and_skips_captured() {
        let mut v = view(10, 10, &[(5, 5)], &[((5, 8), 2), ((8, 5), 2), ((5, 6), 2)]);
        let (e, d) = nearest_evader(&v, &[0, 1], Cell::new(5, 5)).unwrap();
        assert_eq!((e.id, d), (0, 3));
        assert_eq!(
            nearest_evader(&v, &[0, 1, 2], Cell::new(5, 5))
                .unwrap()
                .0
                .id,
            2
        );
        v.evaders[2].captured = true;
        assert_eq!(nearest_evader(&v, &[2], Cell::new(5, 5)), None);
    }

    #[test]
    fn targets_split_a_group_of_evaders() {
        // Evader 0 (d=2) at (5,5), evader 1 (d=3) at (20,5). Pursuers 0..2 are near evader 0,
        // pursuer 3 near evader 1, pursuer 4 halfway.
        let v = view(
            30,
            30,
            &[(5, 7), (4, 5), (6, 4), (20, 8), (12, 5)],
            &[((5, 5), 2), ((20, 5), 3)],
        );
        let group = ids(5);
        // Evader 0 is owed 2 (its two closest), evader 1 is owed 3 and gets pursuers 3, 4 and
        // the one left over from evader 0 (nearest would send four to evader 0).
        let split = targets(&v, &group, &[0, 1]);
        assert_eq!(split, vec![Some(0), Some(0), Some(1), Some(1), Some(1)]);
        // One evader: everyone on it.
        assert_eq!(targets(&v, &group, &[1]), vec![Some(1); 5]);
        // The bottleneck split: evader 1 needs 3 of the five; the longest walk is smallest
        // when 3, 4 and one of evader 0's pursuers go to it. Here that equals the closest
        // pairs' split.
        assert_eq!(bottleneck_targets(&v, &group, &[0, 1]), split);
        // Once evader 0 is caught, everyone goes for evader 1.
        let mut v = v;
        v.evaders[0].captured = true;
        assert_eq!(targets(&v, &group, &[0, 1]), vec![Some(1); 5]);
    }
}
