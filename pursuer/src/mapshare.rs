//! Payoff maps shared between the pursuers of one process. A wide group's map (the window
//! around evaders spread over a large grid) can hold a million cells, and every member keeps
//! the same one and cuts the same share of it for each evader; one copy per member and a cut
//! per member made the map the bulk of a large run's memory and time. A small per-thread
//! memo hands every member the same `Arc` for a map equal bit for bit to one already held,
//! and the share already cut from it, so a hit is exactly what a fresh copy or cut would give:
//! results do not depend on whether the agents share a process. Per thread, so parallel
//! episodes never contend for it.

use crate::memo::{self, Memo};
use pursuit_msgs::PayoffMap;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::sync::Arc;
use world::Cell;

/// Maps kept per thread: a round's groups, a few rounds back.
const MAPS: usize = 16;
/// Shares kept per thread: about one per evader of a round's groups.
const SHARES: usize = 128;

/// A share's key: the map it was cut from (held, so the pointer stays unique), the group's
/// evader cells it was cut by, and the target.
type ShareKey = (Arc<PayoffMap>, Vec<(u32, Cell)>, u32);

thread_local! {
    static HELD: Memo<Arc<PayoffMap>, Arc<PayoffMap>> = const { RefCell::new(VecDeque::new()) };
    static CUTS: Memo<ShareKey, Option<Arc<PayoffMap>>> = const { RefCell::new(VecDeque::new()) };
}

/// Equal field for field, values compared bit for bit (so +0 and −0 differ, as they would
/// for a solve's memo key).
fn identical(a: &PayoffMap, b: &PayoffMap) -> bool {
    a.episode == b.episode
        && a.round == b.round
        && a.group_id == b.group_id
        && a.origin_x == b.origin_x
        && a.origin_y == b.origin_y
        && a.width == b.width
        && a.height == b.height
        && a.pursuer_ids == b.pursuer_ids
        && a.values.len() == b.values.len()
        // In blocks without an early exit inside, so the comparison vectorises.
        && a.values.chunks(64).zip(b.values.chunks(64)).all(|(x, y)| {
            x.iter()
                .zip(y)
                .fold(true, |same, (p, q)| same & (p.to_bits() == q.to_bits()))
        })
}

/// The map already held when one identical to `map` is (it passed the full checks then).
pub fn held(map: &PayoffMap) -> Option<Arc<PayoffMap>> {
    HELD.with(|h| {
        h.borrow()
            .iter()
            .find(|(m, _)| identical(m, map))
            .map(|(_, v)| v.clone())
    })
}

/// The map as a shared value: the one already held when an identical map is.
pub fn shared(map: &PayoffMap) -> Arc<PayoffMap> {
    let made = std::cell::OnceCell::new();
    let held = || Arc::clone(made.get_or_init(|| Arc::new(map.clone())));
    memo::get_or(&HELD, MAPS, |m| identical(m, map), held, held)
}

/// `cut()`, answered from the memo when this very map was cut by the same cells for the same
/// target.
pub fn share(
    map: &Arc<PayoffMap>,
    cells: &[(u32, Cell)],
    target: u32,
    cut: impl FnOnce() -> Option<PayoffMap>,
) -> Option<Arc<PayoffMap>> {
    memo::get_or(
        &CUTS,
        SHARES,
        |(m, c, t)| Arc::ptr_eq(m, map) && *t == target && c == cells,
        || (Arc::clone(map), cells.to_vec(), target),
        || cut().map(Arc::new),
    )
}
