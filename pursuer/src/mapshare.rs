//! Payoff maps shared between the pursuers of one host. A wide group's map (the window
//! around evaders spread over a large grid) can hold a million cells, and every member keeps
//! the same one and cuts the same share of it for each evader; one copy per member and a cut
//! per member made the map the bulk of a large run's memory and time. Small memos in the
//! host's store (`memo::MemoStore`) hand every member the same `Arc` for a part equal bit for
//! bit to one already held, for the map assembled from the very same parts, and for the share
//! already cut from it, so a hit is exactly what a fresh copy or cut would give: results do
//! not depend on whether the agents share a host.

use crate::memo::{self, MemoStore};
use crate::share::Owners;
use pursuit_msgs::PayoffMap;
use std::sync::Arc;
use world::Cell;

/// Maps kept per store: a round's groups, a few rounds back.
const MAPS: usize = 16;
/// Parts kept per store: a round's maps' parts (each under 64 KiB).
const PARTS_KEPT: usize = 512;
/// Shares kept per store: about one per evader of a round's groups.
const SHARES: usize = 128;
/// Owners of maps' cells kept per store: one per group of a round, a few rounds back.
const OWNERS: usize = 16;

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
pub fn part(memos: &MemoStore, m: &PayoffMap) -> Arc<PayoffMap> {
    let parts = &memos.memos().parts;
    if let Some(held) = parts
        .borrow()
        .iter()
        .rev()
        .find(|(k, _)| identical(k, m))
        .map(|(_, v)| Arc::clone(v))
    {
        return held;
    }
    let held = Arc::new(m.clone());
    let mut p = parts.borrow_mut();
    if p.len() >= PARTS_KEPT {
        p.pop_front();
    }
    p.push_back((Arc::clone(&held), Arc::clone(&held)));
    held
}

/// The whole map of these parts (all of one map, in part order, each from [`part`]): the one
/// already assembled from these very parts, else `assemble()`'s.
pub fn assembled(
    memos: &MemoStore,
    parts: &[Arc<PayoffMap>],
    assemble: impl FnOnce() -> PayoffMap,
) -> Arc<PayoffMap> {
    memo::get_or(
        &memos.memos().maps,
        MAPS,
        |held| held.len() == parts.len() && held.iter().zip(parts).all(|(a, b)| Arc::ptr_eq(a, b)),
        || parts.to_vec(),
        || Arc::new(assemble()),
    )
}

/// `cut()`, answered from the memo when this very map was cut by the same cells for the same
/// target.
pub fn share(
    memos: &MemoStore,
    map: &Arc<PayoffMap>,
    cells: &[(u32, Cell)],
    target: u32,
    cut: impl FnOnce() -> Option<PayoffMap>,
) -> Option<Arc<PayoffMap>> {
    memo::get_or(
        &memos.memos().cuts,
        SHARES,
        |(m, c, t)| Arc::ptr_eq(m, map) && *t == target && c == cells,
        || (Arc::clone(map), cells.to_vec(), target),
        || cut().map(Arc::new),
    )
}

/// The owners of this very map's cells among the group's evader cells
/// ([`Owners::new`]), found once for all the shares cut from it.
pub(crate) fn owners(
    memos: &MemoStore,
    map: &Arc<PayoffMap>,
    cells: &[(u32, Cell)],
) -> Arc<Owners> {
    memo::get_or(
        &memos.memos().owners,
        OWNERS,
        |(m, c)| Arc::ptr_eq(m, map) && c == cells,
        || (Arc::clone(map), cells.to_vec()),
        || Arc::new(Owners::new(map, cells)),
    )
}
