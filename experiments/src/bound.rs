//! The reference bound of an episode: the fewest iterations in which the pursuers could
//! capture every evader if the evaders stood still. Each evader e needs k_e pursuers on
//! distinct free neighbour cells (k_e = d_e minus the walls and obstacles around it, at least
//! one where the scenario requires an adjacent pursuer). Pursuers move one cell per iteration
//! at the same time, so the episode takes as long as the longest walk: the bound is the
//! optimal *bottleneck* assignment of pursuers to those cells, found by binary search on the
//! walk length with a max-flow feasibility check (pursuer → cell → evader, unit capacities).
//!
//! Walk lengths are shortest paths around obstacles (BFS), ignoring the other agents: the
//! bound is a relaxation. A cell next to two evaders can serve only one of them here, which
//! can only raise the bound in that rare case; docs/REPRODUCTION.md notes it.

use pathfinding::directed::edmonds_karp::edmonds_karp_sparse;
use std::collections::VecDeque;
use world::{Cell, Grid, Surroundings, WorldMachine};

/// The bound for the world's current state (call it on a fresh world: tick 0).
/// `None` when no assignment exists at all (too few pursuers, or walled-in cells).
pub fn lower_bound(world: &WorldMachine) -> Option<u64> {
    let grid = world.grid();
    let rule = world.capture_rule();
    let evader_cells: Vec<Cell> = world
        .evaders()
        .iter()
        .filter(|e| e.captured_at.is_none())
        .map(|e| e.cell)
        .collect();
    let mut needs = Vec::new();
    let mut slots: Vec<(usize, Cell)> = Vec::new();
    for (k, e) in world
        .evaders()
        .iter()
        .filter(|e| e.captured_at.is_none())
        .enumerate()
    {
        needs.push(Surroundings::pursuers_needed(
            grid,
            e.cell,
            e.difficulty,
            rule,
        ));
        for n in e.cell.neighbours() {
            if grid.is_free(n) && !evader_cells.contains(&n) {
                slots.push((k, n));
            }
        }
    }
    let total: u32 = needs.iter().sum();
    if total == 0 {
        return Some(0);
    }
    let pursuers = world.pursuers();
    if (pursuers.len() as u32) < total {
        return None;
    }
    // dist[p][s]: walk length from pursuer p to slot s.
    let dist: Vec<Vec<Option<u32>>> = pursuers
        .iter()
        .map(|&p| {
            if grid.has_obstacles() {
                let field = bfs_distances(grid, p);
                slots
                    .iter()
                    .map(|(_, c)| field[grid.index(*c).expect("slot on grid")])
                    .collect()
            } else {
                slots.iter().map(|(_, c)| Some(p.manhattan(*c))).collect()
            }
        })
        .collect();
    let mut candidates: Vec<u32> = dist.iter().flatten().flatten().copied().collect();
    candidates.sort_unstable();
    candidates.dedup();
    let feasible = |t: u32| max_flow(&dist, &slots, &needs, t) == total;
    let (mut lo, mut hi) = (0usize, candidates.len());
    if hi == 0 || !feasible(*candidates.last().unwrap()) {
        return None;
    }
    hi -= 1;
    while lo < hi {
        let mid = (lo + hi) / 2;
        if feasible(candidates[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(u64::from(candidates[lo]))
}

/// Node ids: 0 source, 1 sink, then pursuers, cells (split in/out), evaders.
fn max_flow(dist: &[Vec<Option<u32>>], slots: &[(usize, Cell)], needs: &[u32], t: u32) -> u32 {
    let np = dist.len();
    let mut cells: Vec<Cell> = slots.iter().map(|(_, c)| *c).collect();
    cells.sort();
    cells.dedup();
    let cell_in = |c: Cell| 2 + np + 2 * cells.binary_search(&c).expect("known cell");
    let evader_node = |k: usize| 2 + np + 2 * cells.len() + k;
    let vertices: Vec<usize> = (0..2 + np + 2 * cells.len() + needs.len()).collect();
    let mut edges: Vec<((usize, usize), i64)> = Vec::new();
    for p in 0..np {
        edges.push(((0, 2 + p), 1));
    }
    for &c in &cells {
        edges.push(((cell_in(c), cell_in(c) + 1), 1));
    }
    for (s, (k, c)) in slots.iter().enumerate() {
        edges.push(((cell_in(*c) + 1, evader_node(*k)), 1));
        for (p, row) in dist.iter().enumerate() {
            if row[s].is_some_and(|d| d <= t) {
                edges.push(((2 + p, cell_in(*c)), 1));
            }
        }
    }
    for (k, need) in needs.iter().enumerate() {
        edges.push(((evader_node(k), 1), i64::from(*need)));
    }
    edges.sort();
    edges.dedup();
    let (_, flow, _) = edmonds_karp_sparse(&vertices, &0, &1, edges);
    flow as u32
}

fn bfs_distances(grid: &Grid, from: Cell) -> Vec<Option<u32>> {
    let mut dist = vec![None; grid.cell_count()];
    let mut queue = VecDeque::new();
    if let Some(i) = grid.index(from) {
        dist[i] = Some(0);
        queue.push_back(from);
    }
    while let Some(c) = queue.pop_front() {
        let d = dist[grid.index(c).expect("queued on grid")].expect("queued with distance");
        for n in c.neighbours() {
            if let Some(j) = grid.index(n).filter(|_| grid.is_free(n)) {
                if dist[j].is_none() {
                    dist[j] = Some(d + 1);
                    queue.push_back(n);
                }
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::Scenario;

    fn world_with(
        pursuers: &[[i32; 2]],
        evaders: &[[i32; 2]],
        d: &[u8],
        obstacles: &[[i32; 2]],
    ) -> WorldMachine {
        let mut s = Scenario::default();
        s.world.width = 10;
        s.world.height = 10;
        s.world.obstacles = obstacles.to_vec();
        s.agents.pursuers = pursuers.len() as u32;
        s.agents.evaders = evaders.len() as u32;
        s.agents.pursuer_cells = Some(pursuers.to_vec());
        s.agents.evader_cells = Some(evaders.to_vec());
        s.agents.evader_difficulties = Some(d.to_vec());
        s.validate().unwrap();
        WorldMachine::new(&s)
    }

    #[test]
    fn single_evader_open_field() {
        // Evader at (5,5), d=2: the two nearest pursuers walk to two distinct neighbours.
        let w = world_with(&[[5, 2], [8, 5], [0, 0]], &[[5, 5]], &[2], &[]);
        // (5,2)->(5,4): 2; (8,5)->(6,5): 2.
        assert_eq!(lower_bound(&w), Some(2));
    }

    #[test]
    fn bottleneck_not_sum() {
        // d=4 needs all four pursuers; the farthest walk decides.
        let w = world_with(&[[5, 4], [5, 6], [4, 5], [0, 5]], &[[5, 5]], &[4], &[]);
        // Greedy would send (0,5) round to (6,5) (6 steps); the bottleneck optimum moves it to
        // (4,5) (4 steps) and the pursuer there round to (6,5) (2 steps).
        assert_eq!(lower_bound(&w), Some(4));
    }

    #[test]
    fn corner_needs_fewer_and_obstacles_detour() {
        // Corner (0,0) with d=2: one pursuer suffices.
        let w = world_with(&[[3, 0]], &[[0, 0]], &[2], &[]);
        assert_eq!(lower_bound(&w), Some(2));
        // A wall of obstacles forces a detour.
        let w = world_with(&[[2, 0]], &[[0, 0]], &[3], &[[1, 1], [1, 2], [2, 1]]);
        // Needed: d=3 minus 2 walls = 1 pursuer; slots (1,0) [dist 1] and (0,1) (blocked path? no).
        assert_eq!(lower_bound(&w), Some(1));
        // Too few pursuers.
        let w = world_with(&[[9, 9]], &[[5, 5]], &[4], &[]);
        assert_eq!(lower_bound(&w), None);
    }
}
