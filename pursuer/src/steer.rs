//! Single-pursuer moves: holding in place, following the Q table, heading for a cell. All
//! of them only enter cells that were empty at the start of the tick: a move into an occupied
//! cell fails anyway, and two pursuers heading the same way would otherwise queue.

use crate::qlearning::QTable;
use world::rules::hold_action;
use world::{Action, Cell, StateView};

/// The move that keeps `at` in place: `Stay` where allowed, else a move that bumps; a free
/// move only when nothing around is blocked (then the pursuer cannot stay).
pub fn hold(view: &StateView, at: Cell) -> Action {
    let occupied = |c: Cell| view.is_occupied(c);
    hold_action(&view.grid, at, &occupied, view.allow_stay).unwrap_or(Action::Up)
}

/// Away from the evaders: the open move with the highest Q (ties in `Action::MOVES` order);
/// holds when every neighbour is taken.
pub fn greedy_q(view: &StateView, at: Cell, table: &QTable) -> Action {
    best_open_move(view, at, |a, _| table.q(&view.grid, at, a))
}

/// The paper's "follow the strategy" to the end, with no capture step: the open move with
/// the highest Q, unless holding is worth more. A move into a blocked cell (wall, obstacle,
/// another agent) keeps the pursuer where it is, a transition worth r(s) + λ·V(s); next to
/// its evader that is the best it can do, so it stays beside the evader instead of stepping
/// away from the peak it cannot enter. Holding needs a blocked neighbour (the paper's action
/// set has no `stay`); without one the pursuer must move.
pub fn follow_q(view: &StateView, at: Cell, table: &QTable, discount: f64) -> Action {
    let moved = best_open(view, at, |a, _| table.q(&view.grid, at, a));
    let occupied = |c: Cell| view.is_occupied(c);
    let hold = hold_action(&view.grid, at, &occupied, view.allow_stay);
    let stay_value = table.reward(at) + discount * table.value(at);
    match (moved, hold) {
        (Some((a, q)), Some(h)) => {
            if stay_value > q {
                h
            } else {
                a
            }
        }
        (Some((a, _)), None) => a,
        (None, _) => self::hold(view, at),
    }
}

/// The open move that brings `at` closest to `goal`; between two that do, the one along the
/// axis with more distance left, so paths run near the diagonal and pursuers coming from
/// different directions stay apart (ties in `Action::MOVES` order).
pub fn toward(view: &StateView, at: Cell, goal: Cell) -> Action {
    best_open_move(view, at, |_, to| {
        let gap = (to.x - goal.x).abs().max((to.y - goal.y).abs());
        -f64::from(to.manhattan(goal)) - 0.001 * f64::from(gap)
    })
}

/// The best-scoring move into a cell empty at the start of the tick; holds without one.
fn best_open_move(view: &StateView, at: Cell, score: impl Fn(Action, Cell) -> f64) -> Action {
    best_open(view, at, score).map_or_else(|| hold(view, at), |(a, _)| a)
}

/// The best-scoring move into a cell empty at the start of the tick, with its score (ties in
/// `Action::MOVES` order).
fn best_open(
    view: &StateView,
    at: Cell,
    score: impl Fn(Action, Cell) -> f64,
) -> Option<(Action, f64)> {
    let mut best: Option<(Action, f64)> = None;
    for a in Action::MOVES {
        let to = at.step(a);
        if !view.grid.is_free(to) || view.is_occupied(to) {
            continue;
        }
        let s = score(a, to);
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((a, s));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::view;
    use pursuit_msgs::PayoffMap;
    use world::scenario::QLearningConfig;
    use world::Grid;

    #[test]
    fn greedy_moves_avoid_occupied_cells() {
        let grid = Grid::new(10, 10);
        let map = PayoffMap {
            episode: 0,
            run_id: 0,
            round: 0,
            group_id: 0,
            pursuer_ids: vec![0],
            map_origin_x: 8,
            map_origin_y: 5,
            map_width: 1,
            map_height: 1,
            part: 0,
            parts: 1,
            origin_x: 8,
            origin_y: 5,
            width: 1,
            height: 1,
            values: vec![1.0],
        };
        let table = QTable::solve(&grid, &map, &QLearningConfig::default());
        // Pursuer 0 at (3,5) heads right toward (8,5)...
        let v = view(10, 10, &[(3, 5), (0, 0)], &[((9, 9), 2)]);
        assert_eq!(greedy_q(&v, Cell::new(3, 5), &table), Action::Right);
        // ...unless (4,5) is taken; then a move that keeps the distance (up or down) wins.
        let v = view(10, 10, &[(3, 5), (4, 5)], &[((9, 9), 2)]);
        let a = greedy_q(&v, Cell::new(3, 5), &table);
        assert!(a == Action::Up || a == Action::Down, "{a:?}");
        // Boxed in by the walls and others: it holds by bumping.
        let v = view(10, 10, &[(0, 0), (1, 0), (0, 1)], &[((9, 9), 2)]);
        assert_eq!(greedy_q(&v, Cell::new(0, 0), &table), Action::Up);
        assert_eq!(toward(&v, Cell::new(0, 0), Cell::new(5, 5)), Action::Up);
    }

    #[test]
    fn following_the_strategy_holds_beside_the_evader() {
        let grid = Grid::new(10, 10);
        // An evader's Gaussian at (5,5).
        let mut values = Vec::new();
        for y in 3..=7 {
            for x in 3..=7 {
                let d2 = f64::from((x - 5) * (x - 5) + (y - 5) * (y - 5));
                values.push((-0.5 * d2).exp() as f32);
            }
        }
        let map = PayoffMap {
            episode: 0,
            run_id: 0,
            round: 0,
            group_id: 0,
            pursuer_ids: vec![0],
            map_origin_x: 3,
            map_origin_y: 3,
            map_width: 5,
            map_height: 5,
            part: 0,
            parts: 1,
            origin_x: 3,
            origin_y: 3,
            width: 5,
            height: 5,
            values,
        };
        let cfg = QLearningConfig::default();
        let table = QTable::solve(&grid, &map, &cfg);
        // Beside the evader: the peak cannot be entered, so the pursuer holds (bumps into it)
        // instead of stepping to a worse cell.
        let v = view(10, 10, &[(4, 5)], &[((5, 5), 2)]);
        let a = follow_q(&v, Cell::new(4, 5), &table, cfg.discount);
        assert_eq!(Cell::new(4, 5).step(a), Cell::new(5, 5));
        // Two steps away it closes in, as the greedy move does.
        let v = view(10, 10, &[(3, 5)], &[((5, 5), 2)]);
        assert_eq!(
            follow_q(&v, Cell::new(3, 5), &table, cfg.discount),
            Action::Right
        );
        assert_eq!(greedy_q(&v, Cell::new(3, 5), &table), Action::Right);
        // The greedy move of the engineered reading would step away from the evader.
        let v = view(10, 10, &[(4, 5)], &[((5, 5), 2)]);
        assert_ne!(
            Cell::new(4, 5).step(greedy_q(&v, Cell::new(4, 5), &table)),
            Cell::new(4, 5)
        );
    }

    #[test]
    fn toward_picks_the_closer_open_cell() {
        let v = view(10, 10, &[(2, 2), (3, 2)], &[((7, 2), 2)]);
        // Right is taken; up and down keep the distance, up comes first.
        assert_eq!(toward(&v, Cell::new(2, 2), Cell::new(7, 2)), Action::Up);
        let v = view(10, 10, &[(2, 2)], &[((7, 2), 2)]);
        assert_eq!(toward(&v, Cell::new(2, 2), Cell::new(7, 2)), Action::Right);
    }
}
