//! The rules of one iteration: simultaneous moves and capture (eq. 2).
//!
//! Move rule (documented in docs/REPRODUCTION.md): every agent picks an action at the same
//! time. A move succeeds only into a cell that is in the grid, not an obstacle and empty at
//! the start of the iteration; so nobody follows into a cell being vacated, which rules out
//! swaps and chains without further cases. When several agents pick the same empty cell, one
//! of them gets it (by [`ConflictRule`]) and the others stay. An agent whose move fails stays.

use crate::grid::{Action, Cell, Grid};
use crate::scenario::ConflictRule;
use rand::Rng;
use std::collections::HashMap;

/// Which side an agent is on; matters for conflict resolution and capture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Pursuer,
    Evader,
}

/// One agent's intent for the iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Intent {
    pub side: Side,
    pub id: u32,
    pub from: Cell,
    pub action: Action,
}

/// Resolves simultaneous moves. `occupied` must hold the cell of every agent on the grid
/// (including those not moving). Returns each intent's resulting cell, in input order.
/// Draws from `rng` only for contested cells, in increasing order of the contested cell, so
/// the result depends on the intents and the generator alone, not on arrival order.
pub fn resolve_moves<R: Rng>(
    grid: &Grid,
    occupied: &dyn Fn(Cell) -> bool,
    intents: &[Intent],
    rule: ConflictRule,
    rng: &mut R,
) -> Vec<Cell> {
    let mut result: Vec<Cell> = intents.iter().map(|i| i.from).collect();
    let mut wanted: HashMap<Cell, Vec<usize>> = HashMap::new();
    for (k, intent) in intents.iter().enumerate() {
        let to = intent.from.step(intent.action);
        if to == intent.from || !grid.is_free(to) || occupied(to) {
            continue;
        }
        wanted.entry(to).or_default().push(k);
    }
    let mut contested: Vec<(Cell, Vec<usize>)> = wanted.into_iter().collect();
    contested.sort_by_key(|(c, _)| (c.y, c.x));
    for (cell, mut who) in contested {
        // Canonical order of contenders, independent of the order intents arrived in.
        who.sort_by_key(|&k| (intents[k].side, intents[k].id));
        let winner = if who.len() == 1 {
            who[0]
        } else {
            let preferred: Vec<usize> = match rule {
                ConflictRule::Random => who.clone(),
                ConflictRule::PursuersFirst => filter_side(&who, intents, Side::Pursuer),
                ConflictRule::EvadersFirst => filter_side(&who, intents, Side::Evader),
            };
            preferred[rng.random_range(0..preferred.len())]
        };
        result[winner] = cell;
    }
    result
}

fn filter_side(who: &[usize], intents: &[Intent], side: Side) -> Vec<usize> {
    let same: Vec<usize> = who
        .iter()
        .copied()
        .filter(|&k| intents[k].side == side)
        .collect();
    if same.is_empty() {
        who.to_vec()
    } else {
        same
    }
}

/// The action that keeps an agent in place: `Stay` where allowed, else a move into a wall,
/// obstacle or occupied cell (which the move rule turns into staying). `None` when stay is
/// not allowed and every neighbour is free: the agent must move.
pub fn hold_action(
    grid: &Grid,
    at: Cell,
    occupied: &dyn Fn(Cell) -> bool,
    allow_stay: bool,
) -> Option<Action> {
    if allow_stay {
        return Some(Action::Stay);
    }
    Action::MOVES.into_iter().find(|a| {
        let to = at.step(*a);
        !grid.is_free(to) || occupied(to)
    })
}

/// The moves that can succeed from `at`: into free cells not occupied at the start of the
/// iteration (the evaders' "legal moves").
pub fn open_moves(grid: &Grid, at: Cell, occupied: &dyn Fn(Cell) -> bool) -> Vec<Action> {
    Action::MOVES
        .into_iter()
        .filter(|a| {
            let to = at.step(*a);
            grid.is_free(to) && !occupied(to)
        })
        .collect()
}

/// How eq. 2 is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaptureRule {
    /// Cells outside the grid count as blocked.
    pub walls_block: bool,
    /// At least one neighbour must be a pursuer.
    pub requires_pursuer: bool,
}

impl CaptureRule {
    /// The rule a scenario's `[world]` section sets.
    pub fn of(world: &crate::scenario::WorldConfig) -> Self {
        Self {
            walls_block: world.walls_block,
            requires_pursuer: world.capture_requires_pursuer,
        }
    }
}

/// What surrounds a cell: blocked neighbours by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Surroundings {
    pub pursuers: u32,
    pub obstacles: u32,
    pub walls: u32,
}

impl Surroundings {
    pub fn of(grid: &Grid, cell: Cell, is_pursuer: &dyn Fn(Cell) -> bool) -> Self {
        let mut s = Surroundings::default();
        for n in cell.neighbours() {
            if !grid.contains(n) {
                s.walls += 1;
            } else if grid.is_obstacle(n) {
                s.obstacles += 1;
            } else if is_pursuer(n) {
                s.pursuers += 1;
            }
        }
        s
    }

    /// Σ P(x) + O(x) over the neighbours (eq. 2), walls counted as the rule says.
    pub fn blocked(&self, rule: CaptureRule) -> u32 {
        self.pursuers + self.obstacles + if rule.walls_block { self.walls } else { 0 }
    }

    /// Eq. 2: d ≤ Σ P(x) + O(x), plus the optional adjacent-pursuer requirement.
    pub fn captures(&self, difficulty: u8, rule: CaptureRule) -> bool {
        self.blocked(rule) >= u32::from(difficulty) && (!rule.requires_pursuer || self.pursuers > 0)
    }

    /// Pursuers still needed next to the cell for a capture (0 if it is captured already).
    pub fn pursuers_needed(grid: &Grid, cell: Cell, difficulty: u8, rule: CaptureRule) -> u32 {
        let fixed = Surroundings::of(grid, cell, &|_| false).blocked(rule);
        let needed = u32::from(difficulty).saturating_sub(fixed);
        if rule.requires_pursuer {
            needed.max(1)
        } else {
            needed
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const RULE: CaptureRule = CaptureRule {
        walls_block: true,
        requires_pursuer: true,
    };

    fn cap(grid: &Grid, at: Cell, pursuers: &[Cell], d: u8) -> bool {
        Surroundings::of(grid, at, &|c| pursuers.contains(&c)).captures(d, RULE)
    }

    #[test]
    fn capture_in_open_field_needs_d_pursuers() {
        let g = Grid::new(10, 10);
        let e = Cell::new(5, 5);
        let [u, d, l, r] = e.neighbours();
        assert!(!cap(&g, e, &[u], 2));
        assert!(cap(&g, e, &[u, d], 2));
        assert!(!cap(&g, e, &[u, d], 3));
        assert!(cap(&g, e, &[u, d, l], 3));
        assert!(!cap(&g, e, &[u, d, l], 4));
        assert!(cap(&g, e, &[u, d, l, r], 4));
        // Diagonal pursuers do not count.
        assert!(!cap(&g, e, &[Cell::new(4, 4), Cell::new(6, 6)], 2));
    }

    #[test]
    fn edges_corners_and_obstacles_count() {
        let g = Grid::with_obstacles(10, 10, &[Cell::new(5, 4)]);
        // Edge: one wall; d=2 needs one pursuer.
        assert!(cap(&g, Cell::new(0, 5), &[Cell::new(1, 5)], 2));
        assert!(!cap(&g, Cell::new(0, 5), &[Cell::new(1, 5)], 3));
        // Corner: two walls; d=2 still needs one pursuer (requires_pursuer), d=4 two.
        assert!(!cap(&g, Cell::new(0, 0), &[], 2));
        assert!(cap(&g, Cell::new(0, 0), &[Cell::new(1, 0)], 2));
        assert!(cap(
            &g,
            Cell::new(0, 0),
            &[Cell::new(1, 0), Cell::new(0, 1)],
            4
        ));
        // Obstacle above (5,5): d=3 with two pursuers.
        assert!(cap(
            &g,
            Cell::new(5, 5),
            &[Cell::new(4, 5), Cell::new(6, 5)],
            3
        ));
        // Without the pursuer requirement a corner with d=2 is captured by walls alone.
        let loose = CaptureRule {
            walls_block: true,
            requires_pursuer: false,
        };
        assert!(Surroundings::of(&g, Cell::new(0, 0), &|_| false).captures(2, loose));
        // Walls not blocking: the corner needs pursuers on both free sides for d=2.
        let open = CaptureRule {
            walls_block: false,
            requires_pursuer: true,
        };
        assert!(
            !Surroundings::of(&g, Cell::new(0, 0), &|c| c == Cell::new(1, 0)).captures(2, open)
        );
        assert_eq!(
            Surroundings::pursuers_needed(&g, Cell::new(0, 0), 4, RULE),
            2
        );
        assert_eq!(
            Surroundings::pursuers_needed(&g, Cell::new(0, 0), 2, RULE),
            1
        );
        assert_eq!(
            Surroundings::pursuers_needed(&g, Cell::new(3, 3), 4, RULE),
            4
        );
    }

    fn intent(side: Side, id: u32, from: Cell, action: Action) -> Intent {
        Intent {
            side,
            id,
            from,
            action,
        }
    }

    #[test]
    fn moves_are_blocked_by_walls_obstacles_and_occupied_cells() {
        let g = Grid::with_obstacles(3, 3, &[Cell::new(1, 0)]);
        let occ = [Cell::new(0, 0), Cell::new(1, 1), Cell::new(2, 2)];
        let intents = [
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Up), // wall
            intent(Side::Pursuer, 1, Cell::new(1, 1), Action::Up), // obstacle
            intent(Side::Evader, 0, Cell::new(2, 2), Action::Left), // free
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let out = resolve_moves(
            &g,
            &|c| occ.contains(&c),
            &intents,
            ConflictRule::Random,
            &mut rng,
        );
        assert_eq!(out, vec![Cell::new(0, 0), Cell::new(1, 1), Cell::new(1, 2)]);
    }

    #[test]
    fn no_swaps_no_following_and_one_winner() {
        let g = Grid::new(4, 1);
        let occ = [Cell::new(0, 0), Cell::new(1, 0), Cell::new(3, 0)];
        let intents = [
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Right), // into (1,0): occupied
            intent(Side::Pursuer, 1, Cell::new(1, 0), Action::Right), // contests (2,0)
            intent(Side::Evader, 0, Cell::new(3, 0), Action::Left),   // contests (2,0)
        ];
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let out = resolve_moves(
                &g,
                &|c| occ.contains(&c),
                &intents,
                ConflictRule::Random,
                &mut rng,
            );
            assert_eq!(out[0], Cell::new(0, 0));
            let winners = out.iter().filter(|c| **c == Cell::new(2, 0)).count();
            assert_eq!(winners, 1);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let out = resolve_moves(
                &g,
                &|c| occ.contains(&c),
                &intents,
                ConflictRule::PursuersFirst,
                &mut rng,
            );
            assert_eq!(out[1], Cell::new(2, 0));
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let out = resolve_moves(
                &g,
                &|c| occ.contains(&c),
                &intents,
                ConflictRule::EvadersFirst,
                &mut rng,
            );
            assert_eq!(out[2], Cell::new(2, 0));
        }
        // A head-on swap: both cells occupied, so neither moves.
        let g = Grid::new(2, 1);
        let occ = [Cell::new(0, 0), Cell::new(1, 0)];
        let swap = [
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Right),
            intent(Side::Evader, 0, Cell::new(1, 0), Action::Left),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let out = resolve_moves(
            &g,
            &|c| occ.contains(&c),
            &swap,
            ConflictRule::Random,
            &mut rng,
        );
        assert_eq!(out, vec![Cell::new(0, 0), Cell::new(1, 0)]);
    }
}
