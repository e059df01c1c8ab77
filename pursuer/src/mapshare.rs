//! Payoff maps shared between the pursuers of one process. A wide group's map (the window
//! around evaders spread over a large grid) can hold a million cells, and every member keeps
//! the same one and cuts the same share of it for each evader; one copy per member and a cut
//! per member made the map the bulk of a large run's memory and time. A small per-thread
//! memo hands every member the same `Arc` for the map assembled from parts equal bit for bit
//! to parts already assembled, and the share already cut from it, so a hit is exactly what a fresh copy or cut would give:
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
/// Parts kept per thread: a round's maps' parts (each under 64 KiB).
const PARTS_KEPT: usize = 512;
/// Shares kept per thread: about one per evader of a round's groups.
const SHARES: usize = 128;

/// A share's key: the map it was cut from (held, so the pointer stays unique), the group's
/// evader cells it was cut by, and the target.
type ShareKey = (Arc<PayoffMap>, Vec<(u32, Cell)>, u32);

thread_local! {
    static PARTS: Memo<Arc<PayoffMap>, Arc<PayoffMap>> = const { RefCell::new(VecDeque::new()) };
    static HELD: Memo<Vec<Arc<PayoffMap>>, Arc<PayoffMap>> = const { RefCell::new(VecDeque::new()) };
    static CUTS: Memo<ShareKey, Option<Arc<PayoffMap>>> = const { RefCell::new(VecDeque::new()) };
}

/// Equal field for field, values compared bit for bit (so +0 and −0 differ, as they would
/// for a solve's memo key).
fn identical(a: &PayoffMap, b: &PayoffMap) -> bool {
    a.episode == b.episode
        && a.round == b.round
        && a.group_id == b.group_id
        && a.map_origin_x == b.map_origin_x
        && a.map_origin_y == b.map_origin_y
        && a.map_width == b.map_width
        && a.map_height == b.map_height
        && a.part == b.part
        && a.parts == b.parts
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

/// The part as a shared value: the one already held when an identical part is, so that the
/// members of a group, which all hold its map's parts until the map is whole, hold one copy.
/// Searched newest first: the parts of the round being received are the last ones kept.
pub fn part(m: &PayoffMap) -> Arc<PayoffMap> {
    if let Some(held) = PARTS.with(|p| {
        p.borrow()
            .iter()
            .rev()
            .find(|(k, _)| identical(k, m))
            .map(|(_, v)| Arc::clone(v))
    }) {
        return held;
    }
    let held = Arc::new(m.clone());
    PARTS.with(|p| {
        let mut p = p.borrow_mut();
        if p.len() >= PARTS_KEPT {
            p.pop_front();
        }
        p.push_back((Arc::clone(&held), Arc::clone(&held)));
    });
    held
}

/// The whole map of these parts (all of one map, in part order, each from [`part`]): the one
/// already assembled from these very parts, else `assemble()`'s.
pub fn assembled(parts: &[Arc<PayoffMap>], assemble: impl FnOnce() -> PayoffMap) -> Arc<PayoffMap> {
    memo::get_or(
        &HELD,
        MAPS,
        |held| held.len() == parts.len() && held.iter().zip(parts).all(|(a, b)| Arc::ptr_eq(a, b)),
        || parts.to_vec(),
        || Arc::new(assemble()),
    )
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
