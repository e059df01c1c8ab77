//! The three evader policies as pure functions of one tick's view and the evader's generator.
//! Keeping them apart from the state machine lets tests drive a policy on hand-made views.

use rand::Rng;
use world::rules::{hold_action, open_moves};
use world::{Action, Cell, EvaderPolicy, StateView};

/// The action of evader at `at` for the tick of `view`. Draws at most once from `rng`.
pub fn choose<R: Rng>(
    policy: EvaderPolicy,
    flee_radius: u32,
    view: &StateView,
    at: Cell,
    rng: &mut R,
) -> Action {
    match policy {
        // The world accepts `stay` from static evaders whatever `allow_stay` says.
        EvaderPolicy::Static => Action::Stay,
        EvaderPolicy::Random => random(view, at, rng),
        EvaderPolicy::Flee => flee(view, at, flee_radius, rng),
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

/// Staying without `stay`: `hold_action` finds a blocked neighbour whenever no move is open.
fn hold(view: &StateView, at: Cell) -> Action {
    let occupied = |c: Cell| view.is_occupied(c);
    hold_action(&view.grid, at, &occupied, view.allow_stay).unwrap_or(Action::Stay)
}
