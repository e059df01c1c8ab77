//! A group's payoff map in parts (`PayoffMap`: part `part` of `parts`). Every message stays
//! under the 64 KiB of a DDS sample, so the organizer sends a wide group's map as windows
//! around its evaders' Gaussian bumps (`organizer::payoff::split`); a receiver collects them
//! here and holds the group's map once every part is in. The assembled map is the group's
//! window with each part's values in place and 0 elsewhere: a map of one part whose window is
//! the map's ([`is_whole`]), the form every consumer of a map (the pursuers' Q-learning, the
//! visualizer, the figures) reads.
//!
//! What a part must satisfy on its own is [`crate::coalition_checks::payoff_map`]; what the
//! parts of one map must satisfy together (the same labels, map window and count; windows that
//! do not overlap; a repeated part equal to the first) is checked by [`Assembler::add`].

use pursuit_msgs::PayoffMap;
use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;

/// A window `(origin_x, origin_y, width, height)`.
pub type Window = (i32, i32, u32, u32);

/// The window the part covers.
pub fn part_window(m: &PayoffMap) -> Window {
    (m.origin_x, m.origin_y, m.width, m.height)
}

/// The window of the group's whole map.
pub fn map_window(m: &PayoffMap) -> Window {
    (m.map_origin_x, m.map_origin_y, m.map_width, m.map_height)
}

/// Whether the message is a whole map: one part, covering the map's window.
pub fn is_whole(m: &PayoffMap) -> bool {
    m.parts == 1 && m.part == 0 && part_window(m) == map_window(m)
}

fn empty((_, _, w, h): Window) -> bool {
    w == 0 || h == 0
}

/// Whether `inner` lies inside `outer` (an empty window lies anywhere).
pub fn inside(inner: Window, outer: Window) -> bool {
    if empty(inner) {
        return true;
    }
    let (x, y, w, h) = inner;
    let (ox, oy, ow, oh) = outer;
    i64::from(x) >= i64::from(ox)
        && i64::from(y) >= i64::from(oy)
        && i64::from(x) + i64::from(w) <= i64::from(ox) + i64::from(ow)
        && i64::from(y) + i64::from(h) <= i64::from(oy) + i64::from(oh)
}

/// Whether two windows share a cell.
pub fn overlap(a: Window, b: Window) -> bool {
    if empty(a) || empty(b) {
        return false;
    }
    let span = |p: i32, n: u32| (i64::from(p), i64::from(p) + i64::from(n));
    let ((ax0, ax1), (ay0, ay1)) = (span(a.0, a.2), span(a.1, a.3));
    let ((bx0, bx1), (by0, by1)) = (span(b.0, b.2), span(b.1, b.3));
    ax0 < bx1 && bx0 < ax1 && ay0 < by1 && by0 < ay1
}

/// The part's labels without its values: what every part of one map shares.
fn labels(m: &PayoffMap) -> PayoffMap {
    PayoffMap {
        part: 0,
        origin_x: 0,
        origin_y: 0,
        width: 0,
        height: 0,
        values: Vec::new(),
        ..m.clone()
    }
}

/// The whole map from all its parts (each checked, in any order): the map's window, every
/// part's values in place, +0 elsewhere.
pub fn assemble<P: AsRef<PayoffMap>>(parts: &[P]) -> PayoffMap {
    let Some(first) = parts.first() else {
        return PayoffMap::default();
    };
    let first = first.as_ref();
    let (mx, my, mw, mh) = map_window(first);
    let mut values = vec![0.0f32; mw as usize * mh as usize];
    for p in parts {
        let p = p.as_ref();
        let (w, h) = (p.width as usize, p.height as usize);
        if w == 0 || h == 0 {
            continue;
        }
        let (dx, dy) = ((p.origin_x - mx) as usize, (p.origin_y - my) as usize);
        for (row, line) in p.values.chunks_exact(w).take(h).enumerate() {
            let at = (dy + row) * mw as usize + dx;
            values[at..at + w].copy_from_slice(line);
        }
    }
    PayoffMap {
        part: 0,
        parts: 1,
        origin_x: mx,
        origin_y: my,
        width: mw,
        height: mh,
        values,
        ..labels(first)
    }
}

impl Default for Assembler {
    fn default() -> Self {
        Self::new(Self::EPISODE)
    }
}

/// What [`Assembler::add`] made of a part.
#[derive(Debug, Clone, PartialEq)]
pub enum Added {
    /// Held; other parts of the map are still missing.
    Waiting,
    /// A part already held, or one of a map already complete (re-sends repeat every part).
    Repeat,
    /// The last missing part: every part of the map, in part order.
    Complete(Vec<Arc<PayoffMap>>),
}

/// One map being collected.
#[derive(Debug, Clone)]
struct Collecting {
    labels: PayoffMap,
    parts: BTreeMap<u32, Arc<PayoffMap>>,
}

/// Collects the parts of the maps of a few (round, group) pairs at a time. Bounded: at most
/// `capacity` maps are collected at once and as many complete ones remembered, the lowest
/// rounds dropped first.
#[derive(Debug, Clone)]
pub struct Assembler {
    capacity: usize,
    open: BTreeMap<(u32, u32), Collecting>,
    /// The labels of maps already complete, newest last.
    done: VecDeque<((u32, u32), PayoffMap)>,
}

impl Assembler {
    /// The number of maps a recorder of a whole episode collects at once.
    pub const EPISODE: usize = 1024;

    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            open: BTreeMap::new(),
            done: VecDeque::new(),
        }
    }

    /// Drops every map of a round below `round` (stale once a newer round is held).
    pub fn drop_before(&mut self, round: u32) {
        self.open.retain(|(r, _), _| *r >= round);
    }

    /// Takes one part that passed [`crate::coalition_checks::payoff_map`]. An error names why
    /// it does not fit the other parts of its map; the map's parts held so far stay. The part
    /// is held by reference, so receivers that share one copy of a part (the pursuers of a
    /// process) hold it once.
    pub fn add(&mut self, part: &Arc<PayoffMap>) -> Result<Added, String> {
        let key = (part.round, part.group_id);
        let fits = |held: &PayoffMap| -> Result<(), String> {
            if labels(part) == *held {
                return Ok(());
            }
            Err(format!(
                "part {} of {} of group {}'s map in round {} does not match the parts held \
                 ({} parts, window {:?}, pursuers {:?})",
                part.part,
                part.parts,
                part.group_id,
                part.round,
                held.parts,
                map_window(held),
                held.pursuer_ids
            ))
        };
        if let Some((_, held)) = self.done.iter().find(|(k, _)| *k == key) {
            fits(held)?;
            return Ok(Added::Repeat);
        }
        if let Some(c) = self.open.get(&key) {
            fits(&c.labels)?;
            if let Some(held) = c.parts.get(&part.part) {
                if Arc::ptr_eq(held, part) || held == part {
                    return Ok(Added::Repeat);
                }
                return Err(format!(
                    "part {} of group {}'s map in round {} differs from the one held",
                    part.part, part.group_id, part.round
                ));
            }
            if let Some(other) = c
                .parts
                .values()
                .find(|o| overlap(part_window(o), part_window(part)))
            {
                return Err(format!(
                    "part {} of group {}'s map in round {} overlaps part {} (windows {:?} and {:?})",
                    part.part,
                    part.group_id,
                    part.round,
                    other.part,
                    part_window(part),
                    part_window(other)
                ));
            }
        }
        let c = self.open.entry(key).or_insert_with(|| Collecting {
            labels: labels(part),
            parts: BTreeMap::new(),
        });
        c.parts.insert(part.part, Arc::clone(part));
        if c.parts.len() as u64 == u64::from(part.parts) {
            let c = self.open.remove(&key).expect("just held");
            self.done.push_back((key, c.labels));
            while self.done.len() > self.capacity {
                self.done.pop_front();
            }
            return Ok(Added::Complete(c.parts.into_values().collect()));
        }
        while self.open.len() > self.capacity {
            let oldest = *self.open.keys().next().expect("not empty");
            self.open.remove(&oldest);
        }
        Ok(Added::Waiting)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(k: u32, n: u32, (x, y, w, h): Window, v: f32) -> Arc<PayoffMap> {
        Arc::new(PayoffMap {
            round: 2,
            group_id: 1,
            pursuer_ids: vec![0, 3],
            map_origin_x: 2,
            map_origin_y: 1,
            map_width: 8,
            map_height: 6,
            part: k,
            parts: n,
            origin_x: x,
            origin_y: y,
            width: w,
            height: h,
            values: vec![v; (w * h) as usize],
            ..PayoffMap::default()
        })
    }

    fn with(m: &Arc<PayoffMap>, change: impl FnOnce(&mut PayoffMap)) -> Arc<PayoffMap> {
        let mut m = PayoffMap::clone(m);
        change(&mut m);
        Arc::new(m)
    }

    #[test]
    fn windows() {
        assert!(inside((3, 2, 2, 2), (2, 1, 8, 6)));
        assert!(!inside((9, 2, 2, 2), (2, 1, 8, 6)));
        assert!(!inside((1, 2, 2, 2), (2, 1, 8, 6)));
        assert!(inside((100, 100, 0, 0), (2, 1, 8, 6)));
        assert!(overlap((0, 0, 2, 2), (1, 1, 2, 2)));
        assert!(!overlap((0, 0, 2, 2), (2, 0, 2, 2)));
        assert!(!overlap((0, 0, 2, 2), (0, 0, 0, 5)));
    }

    #[test]
    fn parts_in_any_order_assemble_to_the_map_with_zeros_between() {
        let a = part(0, 2, (2, 1, 2, 2), 1.0);
        let b = part(1, 2, (6, 4, 3, 2), 2.0);
        let mut asm = Assembler::new(4);
        assert_eq!(asm.add(&b), Ok(Added::Waiting));
        assert_eq!(asm.add(&b), Ok(Added::Repeat));
        let Ok(Added::Complete(parts)) = asm.add(&a) else {
            panic!("complete")
        };
        assert_eq!(parts, vec![a.clone(), b.clone()]);
        let whole = assemble(&parts);
        assert!(is_whole(&whole));
        assert_eq!(map_window(&whole), (2, 1, 8, 6));
        let at = |x: i32, y: i32| whole.values[((y - 1) * 8 + (x - 2)) as usize];
        assert_eq!(
            (at(2, 1), at(3, 2), at(6, 4), at(8, 5)),
            (1.0, 1.0, 2.0, 2.0)
        );
        assert_eq!((at(4, 1), at(5, 5), at(9, 6)), (0.0, 0.0, 0.0));
        assert_eq!(whole.values.iter().filter(|v| **v != 0.0).count(), 4 + 6);
        // Parts of a complete map are repeats.
        assert_eq!(asm.add(&a), Ok(Added::Repeat));
    }

    #[test]
    fn parts_that_do_not_fit_are_refused_and_the_held_ones_kept() {
        let a = part(0, 3, (2, 1, 2, 2), 1.0);
        let mut asm = Assembler::new(4);
        assert_eq!(asm.add(&a), Ok(Added::Waiting));
        // Another count, another map window, other pursuers.
        let mut bad = vec![part(1, 4, (6, 4, 1, 1), 1.0)];
        bad.push(with(&part(1, 3, (6, 4, 1, 1), 1.0), |m| m.map_width = 7));
        bad.push(with(&part(1, 3, (6, 4, 1, 1), 1.0), |m| {
            m.pursuer_ids = vec![0]
        }));
        // Overlapping, and the same part with other values.
        bad.push(part(1, 3, (3, 2, 2, 2), 1.0));
        bad.push(part(0, 3, (2, 1, 2, 2), 5.0));
        for m in &bad {
            assert!(asm.add(m).is_err(), "{m:?}");
        }
        assert_eq!(asm.add(&part(1, 3, (6, 4, 1, 1), 1.0)), Ok(Added::Waiting));
        assert!(matches!(
            asm.add(&part(2, 3, (8, 1, 2, 2), 1.0)),
            Ok(Added::Complete(p)) if p.len() == 3
        ));
    }

    #[test]
    fn bounded_and_stale_rounds_dropped() {
        let mut asm = Assembler::new(2);
        for round in 0..5 {
            let m = with(&part(0, 2, (2, 1, 1, 1), 1.0), |m| m.round = round);
            assert_eq!(asm.add(&m), Ok(Added::Waiting));
        }
        assert_eq!(asm.open.len(), 2);
        asm.drop_before(4);
        assert_eq!(asm.open.keys().copied().collect::<Vec<_>>(), vec![(4, 1)]);
    }
}
