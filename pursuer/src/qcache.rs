//! Memoised Q-learning solves. A solve is a pure function of the grid, the map and the
//! parameters, and the members of a group that go for the same evader solve the very same map
//! share in the same round; so a small memo returns the table already solved
//! instead of sweeping again. Keys compare the inputs exactly (values bit for bit), so a hit
//! is the table a fresh solve would give: results do not depend on whether agents share a
//! host. The memo lives in the host's store (`memo::MemoStore`).

use crate::memo::{self, MemoStore};
use crate::qlearning::QTable;
use pursuit_msgs::PayoffMap;
use world::scenario::QLearningConfig;
use world::Grid;

/// Tables kept per store: a round's distinct shares (about one per evader) fit many times.
const CAPACITY: usize = 32;

#[derive(PartialEq)]
pub(crate) struct SolveKey {
    grid: (u32, u32, Vec<world::Cell>),
    cfg: [u64; 4],
    window: (i32, i32, u32, u32),
    values: Vec<u32>,
}

impl SolveKey {
    fn of(grid: &Grid, map: &PayoffMap, cfg: &QLearningConfig) -> SolveKey {
        SolveKey {
            grid: (grid.width(), grid.height(), grid.obstacle_cells()),
            cfg: [
                cfg.discount.to_bits(),
                cfg.alpha.to_bits(),
                cfg.tolerance.to_bits(),
                u64::from(cfg.max_sweeps),
            ],
            window: (map.origin_x, map.origin_y, map.width, map.height),
            values: map.values.iter().map(|v| v.to_bits()).collect(),
        }
    }
}

/// [`QTable::solve`], answered from the memo when the same inputs were solved recently.
pub fn solve(memos: &MemoStore, grid: &Grid, map: &PayoffMap, cfg: &QLearningConfig) -> QTable {
    let key = SolveKey::of(grid, map, cfg);
    memo::get_or(
        &memos.memos().solves,
        CAPACITY,
        |k| *k == key,
        || SolveKey::of(grid, map, cfg),
        || QTable::solve(grid, map, cfg),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(values: Vec<f32>) -> PayoffMap {
        PayoffMap {
            episode: 0,
            run_id: 0,
            round: 0,
            group_id: 0,
            pursuer_ids: vec![0],
            map_origin_x: 2,
            map_origin_y: 3,
            map_width: 3,
            map_height: 2,
            part: 0,
            parts: 1,
            origin_x: 2,
            origin_y: 3,
            width: 3,
            height: 2,
            values,
        }
    }

    #[test]
    fn a_hit_is_the_table_a_fresh_solve_gives() {
        let grid = Grid::new(10, 10);
        let cfg = QLearningConfig::default();
        let m = map(vec![0.0, 1.0, 0.5, 0.2, 2.0, 0.1]);
        let fresh = QTable::solve(&grid, &m, &cfg);
        let memos = MemoStore::new();
        let first = solve(&memos, &grid, &m, &cfg);
        let second = solve(&memos, &grid, &m, &cfg);
        for x in 0..10 {
            for y in 0..10 {
                let c = world::Cell::new(x, y);
                assert_eq!(fresh.value(c).to_bits(), first.value(c).to_bits());
                assert_eq!(fresh.value(c).to_bits(), second.value(c).to_bits());
            }
        }
        // A different value is a different key.
        let other = solve(
            &memos,
            &grid,
            &map(vec![0.0, 1.0, 0.5, 0.2, 2.5, 0.1]),
            &cfg,
        );
        assert_ne!(
            other.value(world::Cell::new(3, 4)).to_bits(),
            fresh.value(world::Cell::new(3, 4)).to_bits()
        );
    }
}
