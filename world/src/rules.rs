//! The rules of one phase of moves, and capture (eq. 2). Which agents move in which phase,
//! and when eq. 2 is checked, is [`crate::turns`].
//!
//! Move rule (documented in docs/REPRODUCTION.md): the agents of a phase act at the same time.
//! A move succeeds only into a cell that is in the grid and not an obstacle, and that is empty
//! at the start of the phase — or, with `world.follow`, vacated by a move of the same phase.
//! Without `follow` nobody follows into a cell being vacated, which rules out swaps and
//! chains without further cases; with it chains resolve and swaps and cycles still never do.
//! When several agents pick the same cell, one of them gets it (by [`ConflictRule`]) and the
//! others stay. An agent whose move fails stays.

use crate::grid::{Action, Cell, Grid};
use crate::scenario::ConflictRule;
use rand::Rng;
use std::collections::{HashMap, HashSet};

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

/// Resolves the moves of one phase (with `simultaneous` turns, the whole iteration).
/// `occupied` must hold the cell of every agent on the grid, in this phase or not. Returns
/// each intent's resulting cell, in input order.
///
/// A move aims at the neighbouring cell; it fails at once if that is outside the grid or an
/// obstacle. Each cell that can be entered goes to one contender by the conflict rule. The
/// winner gets it if it was empty at the phase's start, or — with `follow` — if its occupant
/// moves out in this phase. That is a fixpoint: moves into empty cells succeed, which frees
/// the cells they left, whose winners then succeed, and so on; a chain ending in an empty
/// cell resolves, while a cycle (a swap is a 2-cycle) has no member that can start, so none
/// of it moves. Draws from `rng` only for contested cells, in increasing order of the cell,
/// so the result depends on the intents and the generator alone, not on arrival order.
pub fn resolve_moves<R: Rng>(
    grid: &Grid,
    occupied: &dyn Fn(Cell) -> bool,
    intents: &[Intent],
    rule: ConflictRule,
    follow: bool,
    rng: &mut R,
) -> Vec<Cell> {
    let targets: Vec<Option<Cell>> = intents.iter().map(|i| target(grid, i)).collect();
    // The cells this phase's movers try to leave: with `follow` they may be entered.
    let leaving: HashSet<Cell> = if follow {
        intents
            .iter()
            .zip(&targets)
            .filter(|(_, t)| t.is_some())
            .map(|(i, _)| i.from)
            .collect()
    } else {
        HashSet::new()
    };
    let enterable = |c: Cell| !occupied(c) || leaving.contains(&c);
    let winners = contest_winners(intents, &targets, &enterable, rule, rng);
    settle(intents, &winners, occupied)
}

/// Where an intent's move leads, if it is a move at all and the cell is terrain one may
/// stand on.
fn target(grid: &Grid, intent: &Intent) -> Option<Cell> {
    let to = intent.from.step(intent.action);
    (to != intent.from && grid.is_free(to)).then_some(to)
}

/// One winner per enterable target cell, by the conflict rule.
fn contest_winners<R: Rng>(
    intents: &[Intent],
    targets: &[Option<Cell>],
    enterable: &dyn Fn(Cell) -> bool,
    rule: ConflictRule,
    rng: &mut R,
) -> HashMap<Cell, usize> {
    let mut wanted: HashMap<Cell, Vec<usize>> = HashMap::new();
    for (k, to) in targets.iter().enumerate() {
        if let Some(to) = to.filter(|c| enterable(*c)) {
            wanted.entry(to).or_default().push(k);
        }
    }
    let mut contested: Vec<(Cell, Vec<usize>)> = wanted.into_iter().collect();
    contested.sort_by_key(|(c, _)| (c.y, c.x));
    let mut winners = HashMap::with_capacity(contested.len());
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
        winners.insert(cell, winner);
    }
    winners
}

/// The fixpoint of successful moves: start from the winners of cells empty at the phase's
/// start; each success frees the cell it left for that cell's winner. Every cell has one
/// winner and every agent leaves one cell, so this visits each intent at most once, and the
/// set reached does not depend on the visiting order.
fn settle(
    intents: &[Intent],
    winners: &HashMap<Cell, usize>,
    occupied: &dyn Fn(Cell) -> bool,
) -> Vec<Cell> {
    let mut result: Vec<Cell> = intents.iter().map(|i| i.from).collect();
    let mut ready: Vec<(Cell, usize)> = winners
        .iter()
        .filter(|(c, _)| !occupied(**c))
        .map(|(c, k)| (*c, *k))
        .collect();
    while let Some((cell, k)) = ready.pop() {
        result[k] = cell;
        if let Some(&next) = winners.get(&intents[k].from) {
            ready.push((intents[k].from, next));
        }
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
/// obstacle or occupied cell (which the default move rule turns into staying; with `follow`
/// or a sequential turn order the occupant may leave first and let the agent in). `None`
/// when stay is not allowed and every neighbour is free: the agent must move.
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
/// iteration (the evaders' "legal moves"; `follow` and sequential turn orders may let a few
/// more succeed).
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
            false,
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
                false,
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
                false,
                &mut rng,
            );
            assert_eq!(out[1], Cell::new(2, 0));
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let out = resolve_moves(
                &g,
                &|c| occ.contains(&c),
                &intents,
                ConflictRule::EvadersFirst,
                false,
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
            false,
            &mut rng,
        );
        assert_eq!(out, vec![Cell::new(0, 0), Cell::new(1, 0)]);
    }

    /// Resolves `intents` with every intent's start cell occupied (and `extra` cells too).
    fn resolve(
        grid: &Grid,
        intents: &[Intent],
        extra: &[Cell],
        rule: ConflictRule,
        follow: bool,
        seed: u64,
    ) -> Vec<Cell> {
        let occ: Vec<Cell> = intents
            .iter()
            .map(|i| i.from)
            .chain(extra.iter().copied())
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        resolve_moves(grid, &|c| occ.contains(&c), intents, rule, follow, &mut rng)
    }

    fn cells(xy: &[(i32, i32)]) -> Vec<Cell> {
        xy.iter().map(|&(x, y)| Cell::new(x, y)).collect()
    }

    #[test]
    fn follow_resolves_chains_into_a_free_cell() {
        // A → B's cell → C's cell → (3,0), empty.
        let g = Grid::new(4, 1);
        let chain: Vec<Intent> = (0..3)
            .map(|x| intent(Side::Pursuer, x as u32, Cell::new(x, 0), Action::Right))
            .collect();
        let r = ConflictRule::Random;
        assert_eq!(
            resolve(&g, &chain, &[], r, true, 0),
            cells(&[(1, 0), (2, 0), (3, 0)])
        );
        // Without follow only the head moves.
        assert_eq!(
            resolve(&g, &chain, &[], r, false, 0),
            cells(&[(0, 0), (1, 0), (3, 0)])
        );
        // A chain that ends in an occupied cell whose occupant stays does not move at all.
        let g = Grid::new(5, 1);
        let blocked = resolve(&g, &chain, &[Cell::new(3, 0)], r, true, 0);
        assert_eq!(blocked, cells(&[(0, 0), (1, 0), (2, 0)]));
        // Nor one whose head runs into a wall or an obstacle.
        let g = Grid::new(3, 1);
        assert_eq!(
            resolve(&g, &chain, &[], r, true, 0),
            cells(&[(0, 0), (1, 0), (2, 0)])
        );
    }

    #[test]
    fn follow_never_resolves_swaps_or_cycles() {
        let r = ConflictRule::Random;
        let g = Grid::new(2, 1);
        let swap = [
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Right),
            intent(Side::Evader, 0, Cell::new(1, 0), Action::Left),
        ];
        assert_eq!(
            resolve(&g, &swap, &[], r, true, 0),
            cells(&[(0, 0), (1, 0)])
        );
        // The grid is bipartite, so the shortest cycle beyond a swap is a 2×2 rotation.
        let g = Grid::new(3, 2);
        let mut rotation = vec![
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Right),
            intent(Side::Pursuer, 1, Cell::new(1, 0), Action::Down),
            intent(Side::Pursuer, 2, Cell::new(1, 1), Action::Left),
            intent(Side::Evader, 0, Cell::new(0, 1), Action::Up),
        ];
        let still: Vec<Cell> = rotation.iter().map(|i| i.from).collect();
        assert_eq!(resolve(&g, &rotation, &[], r, true, 0), still);
        // A follower queued behind the cycle does not move either, whoever wins its cell.
        rotation.push(intent(Side::Evader, 1, Cell::new(2, 1), Action::Left));
        for seed in 0..10 {
            let mut still = still.clone();
            still.push(Cell::new(2, 1));
            assert_eq!(resolve(&g, &rotation, &[], r, true, seed), still);
        }
    }

    #[test]
    fn follow_keeps_one_winner_per_cell() {
        // A (pursuer) and C (evader) both want B's cell while B moves on into a free cell.
        let g = Grid::new(3, 2);
        let intents = [
            intent(Side::Pursuer, 0, Cell::new(0, 0), Action::Right),
            intent(Side::Pursuer, 1, Cell::new(1, 0), Action::Right),
            intent(Side::Evader, 0, Cell::new(1, 1), Action::Up),
        ];
        let pf = resolve(&g, &intents, &[], ConflictRule::PursuersFirst, true, 0);
        assert_eq!(pf, cells(&[(1, 0), (2, 0), (1, 1)]));
        let ef = resolve(&g, &intents, &[], ConflictRule::EvadersFirst, true, 0);
        assert_eq!(ef, cells(&[(0, 0), (2, 0), (1, 0)]));
        // If B loses its own contest, nobody follows it.
        let mut lost = intents.to_vec();
        lost.push(intent(Side::Evader, 1, Cell::new(2, 1), Action::Up));
        let out = resolve(&g, &lost, &[], ConflictRule::EvadersFirst, true, 0);
        assert_eq!(out, cells(&[(0, 0), (1, 0), (1, 1), (2, 0)]));
    }

    #[test]
    fn results_do_not_depend_on_intent_order() {
        use rand::seq::SliceRandom;
        let g = Grid::with_obstacles(6, 5, &[Cell::new(2, 2), Cell::new(4, 1)]);
        for seed in 0..200u64 {
            let mut gen = ChaCha8Rng::seed_from_u64(seed);
            // A crowded grid: about two thirds of the free cells hold an agent.
            let mut free: Vec<Cell> = (0..g.cell_count())
                .map(|i| g.cell_at(i))
                .filter(|c| g.is_free(*c))
                .collect();
            free.shuffle(&mut gen);
            let intents: Vec<Intent> = free[..18]
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let side = if k % 3 == 0 {
                        Side::Evader
                    } else {
                        Side::Pursuer
                    };
                    intent(side, k as u32, *c, Action::ALL[gen.random_range(0..5)])
                })
                .collect();
            for rule in [
                ConflictRule::Random,
                ConflictRule::PursuersFirst,
                ConflictRule::EvadersFirst,
            ] {
                for follow in [false, true] {
                    let base = resolve(&g, &intents, &[], rule, follow, seed);
                    let mut shuffled: Vec<(Intent, Cell)> =
                        intents.iter().copied().zip(base.iter().copied()).collect();
                    shuffled.shuffle(&mut gen);
                    let (order, expected): (Vec<Intent>, Vec<Cell>) = shuffled.into_iter().unzip();
                    assert_eq!(resolve(&g, &order, &[], rule, follow, seed), expected);
                    let mut ends = base.clone();
                    ends.sort_by_key(|c| (c.y, c.x));
                    ends.dedup();
                    assert_eq!(ends.len(), base.len(), "two agents share a cell");
                    assert!(base.iter().all(|c| g.is_free(*c)));
                }
            }
        }
    }
}
