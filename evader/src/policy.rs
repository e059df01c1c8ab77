//! The evader policies as pure functions of one tick's view and the evader's generator.
//! Keeping them apart from the state machine lets tests drive a policy on hand-made views.

use crate::learning::{sees_pursuer, Planner};
use rand::Rng;
use world::rules::{hold_action, open_moves};
use world::scenario::{EvaderConfig, LearningConfig};
use world::{Action, Cell, EvaderPolicy, StateView};

/// The action of evader at `at` for the tick of `view`. Draws at most once from `rng`.
/// `planner` holds the `learning` policy's buffers (the others ignore it).
pub fn choose<R: Rng>(
    cfg: &EvaderConfig,
    planner: &mut Planner,
    view: &StateView,
    at: Cell,
    rng: &mut R,
) -> Action {
    match cfg.policy {
        // The world accepts `stay` from static evaders whatever `allow_stay` says.
        EvaderPolicy::Static => Action::Stay,
        EvaderPolicy::Random => random(view, at, rng),
        EvaderPolicy::Flee => flee(view, at, cfg.flee_radius, rng),
        EvaderPolicy::Learning => learning(view, at, &cfg.learning, planner, rng),
    }
}

/// Uniform among the moves that can succeed; with none, a move that bumps (so the evader
/// stays), because the paper's action set has no `stay`.
pub fn random<R: Rng>(view: &StateView, at: Cell, rng: &mut R) -> Action {
    let occupied = |c: Cell| view.is_occupied(c);
    let open = open_moves(&view.grid, at, &occupied);
    if open.is_empty() {
        return hold(view, at);
    }
    open[rng.random_range(0..open.len())]
}

/// Among the open moves, the one that keeps the nearest pursuer in range farthest away, then
/// the one farthest from all of them; ties by one draw. Pursuers beyond `radius` are ignored
/// so a far-away crowd does not steer an evader that nobody is chasing.
pub fn flee<R: Rng>(view: &StateView, at: Cell, radius: u32, rng: &mut R) -> Action {
    let near: Vec<Cell> = view
        .pursuers
        .iter()
        .copied()
        .filter(|p| p.manhattan(at) <= radius)
        .collect();
    if near.is_empty() {
        return random(view, at, rng);
    }
    let occupied = |c: Cell| view.is_occupied(c);
    let open = open_moves(&view.grid, at, &occupied);
    if open.is_empty() {
        return hold(view, at);
    }
    let key = |a: Action| {
        let to = at.step(a);
        let min = near.iter().map(|p| p.manhattan(to)).min().unwrap_or(0);
        let sum: u32 = near.iter().map(|p| p.manhattan(to)).sum();
        (min, sum)
    };
    let best = open
        .iter()
        .map(|&a| key(a))
        .max()
        .expect("open is not empty");
    let tied: Vec<Action> = open.into_iter().filter(|&a| key(a) == best).collect();
    if tied.len() == 1 {
        tied[0]
    } else {
        tied[rng.random_range(0..tied.len())]
    }
}

/// The open move with the highest Q on the danger map of the pursuers in the window (see
/// `learning`); ties by one draw. With no pursuer in the window it is [`random`] itself (the
/// same draw, so the same move for the same generator); with no open move it holds.
pub fn learning<R: Rng>(
    view: &StateView,
    at: Cell,
    cfg: &LearningConfig,
    planner: &mut Planner,
    rng: &mut R,
) -> Action {
    if !sees_pursuer(&view.grid, &view.pursuers, at, cfg.radius) {
        return random(view, at, rng);
    }
    let occupied = |c: Cell| view.is_occupied(c);
    let open = open_moves(&view.grid, at, &occupied);
    if open.is_empty() {
        return hold(view, at);
    }
    planner.solve(&view.grid, &view.pursuers, at, cfg);
    let q = |a: Action| {
        planner
            .q(at, a)
            .expect("the evader's cell is in its window")
    };
    let best = open.iter().map(|&a| q(a)).fold(f64::NEG_INFINITY, f64::max);
    // Two Q values closer than both their error bounds cannot be told apart by the solve, so
    // they are a tie (mirror-image moves differ by rounding only, the sweeps being ordered);
    // the tiny floor keeps exact ties ties when the last sweep changed nothing.
    let slack = 2.0 * planner.error_bound() + 1e-12 * planner.peak();
    let tied: Vec<Action> = open.into_iter().filter(|&a| q(a) >= best - slack).collect();
    if tied.len() == 1 {
        tied[0]
    } else {
        tied[rng.random_range(0..tied.len())]
    }
}

/// Staying without `stay`: `hold_action` finds a blocked neighbour whenever no move is open.
fn hold(view: &StateView, at: Cell) -> Action {
    let occupied = |c: Cell| view.is_occupied(c);
    hold_action(&view.grid, at, &occupied, view.allow_stay).unwrap_or(Action::Stay)
}
