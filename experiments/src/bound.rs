//! The lower bound of an episode: the fewest iterations in which the pursuers could capture
//! every evader if the evaders stood still. Evader e is captured once k_e pursuers stand on
//! distinct free cells beside it (k_e = d_e minus the walls and obstacles around it, at least
//! one where the scenario requires an adjacent pursuer, eq. 2). A pursuer moves one cell per
//! iteration, and it may serve the evaders in turn: having helped to capture one it walks on
//! to the next. So each evader on its own is captured no sooner than its *own* bottleneck —
//! the smallest t such that k_e distinct pursuers can each reach a distinct free neighbour
//! cell within t moves (binary search on t with a max-flow check: pursuer → cell → evader,
//! unit capacities) — and the episode, which ends with the last capture, no sooner than the
//! largest of these.
//!
//! Every step of that is a relaxation, so it is a true lower bound when the evaders do not
//! move (`evader.policy = "static"`): walks are shortest paths around obstacles (BFS) ignoring
//! the other agents, who can only be in the way; a neighbour cell held by another evader counts
//! as free, since that evader may be captured and gone first; one pursuer may stand beside two
//! evaders at once, as eq. 2 allows. Moving evaders can walk into a trap, so for them it is a
//! reference scale, not a bound. (Until this definition each pursuer could serve only one
//! evader: an assignment, not a bound, which static evaders beat and which had no value at all
//! when the evaders together needed more pursuers than there are.)

use pathfinding::directed::edmonds_karp::edmonds_karp_sparse;
use std::collections::VecDeque;
use world::{Cell, Grid, Surroundings, WorldMachine};

/// The bound for the world's current state (call it on a fresh world: tick 0), counted from
/// its tick. `None` when some evader can never be captured however long the pursuers walk
/// (it needs more pursuers than there are, or more than the free cells beside it that they
/// can reach).
pub fn lower_bound(world: &WorldMachine) -> Option<u64> {
    let grid = world.grid();
    let rule = world.capture_rule();
    let pursuers = world.pursuers();
    // Walk lengths around obstacles; on an open grid the Manhattan distance is the walk.
    let fields: Option<Vec<Vec<Option<u32>>>> = grid
        .has_obstacles()
        .then(|| pursuers.iter().map(|&p| bfs_distances(grid, p)).collect());
    let walk = |p: usize, c: Cell| match &fields {
        Some(f) => grid.index(c).and_then(|i| f[p][i]),
        None => Some(pursuers[p].manhattan(c)),
    };
    let mut bound = 0;
    for e in world.evaders().iter().filter(|e| e.captured_at.is_none()) {
        let need = Surroundings::pursuers_needed(grid, e.cell, e.difficulty, rule);
        if need == 0 {
            continue;
        }
        let slots: Vec<(usize, Cell)> = e
            .cell
            .neighbours()
            .into_iter()
            .filter(|n| grid.is_free(*n))
            .map(|n| (0, n))
            .collect();
        // dist[p][s]: walk length from pursuer p to slot s.
        let dist: Vec<Vec<Option<u32>>> = (0..pursuers.len())
            .map(|p| slots.iter().map(|(_, c)| walk(p, *c)).collect())
            .collect();
        bound = bound.max(bottleneck(&dist, &slots, need)?);
    }
    Some(u64::from(bound))
}

/// The smallest walk length `t` such that `need` distinct pursuers can stand on distinct
/// slots each within `t` of it; `None` if no length is enough.
fn bottleneck(dist: &[Vec<Option<u32>>], slots: &[(usize, Cell)], need: u32) -> Option<u32> {
    let needs = [need];
    let mut candidates: Vec<u32> = dist.iter().flatten().flatten().copied().collect();
    candidates.sort_unstable();
    candidates.dedup();
    let feasible = |t: u32| max_flow(dist, slots, &needs, t) == need;
    let last = *candidates.last()?;
    if !feasible(last) {
        return None;
    }
    let (mut lo, mut hi) = (0usize, candidates.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if feasible(candidates[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(candidates[lo])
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

    #[test]
    fn pursuers_serve_evaders_in_turn() {
        // Two d=4 evaders need eight pursuer places, and there are four pursuers: they take
        // one evader, then the other. The old assignment (one evader a pursuer) had no value.
        let p = [[1, 1], [1, 3], [0, 2], [2, 0]];
        let w = world_with(&p, &[[1, 2], [7, 7]], &[4, 4], &[]);
        // (1,2) is surrounded after (2,0) -> (2,2), 2 moves. Around (7,7) the cells (7,8) and
        // (8,7) are 13 moves from every pursuer but (1,3) (11), so one of them takes 13.
        assert_eq!(lower_bound(&w), Some(13));
    }

    #[test]
    fn one_pursuer_may_stand_beside_two_evaders() {
        // Evaders at (3,5) and (5,5), d=1 each (a pursuer next to each): the pursuer at (4,4)
        // steps to (4,5), beside both, in one move.
        let w = world_with(&[[4, 4]], &[[3, 5], [5, 5]], &[1, 1], &[]);
        assert_eq!(lower_bound(&w), Some(1));
        // A neighbour held by another evader may be free once that one is taken: (5,5) d=4 in
        // the open needs all four of its sides, one of them (4,5) is an evader's cell.
        let p = [[5, 4], [5, 6], [6, 5], [4, 7]];
        let w = world_with(&p, &[[5, 5], [4, 5]], &[4, 1], &[]);
        // (4,5) is reached from (4,7) in 2 moves; the other three pursuers stand beside (5,5).
        assert_eq!(lower_bound(&w), Some(2));
    }
}
