//! A member's share of its group's payoff map: the cells of the map for which its target is
//! the nearest of the group's evaders when the round opened (Manhattan distance, ties
//! shared), cropped to those that pay, every other cell of the crop 0.
//!
//! Cutting a share tests each cell that holds a value against every evader of the group. A
//! group spread over a large grid has a window of up to the whole grid and dozens of evaders,
//! each the target of some member, and every one of their shares is cut from the same map by
//! the same cells. So the owners of the map's cells are found once per map and group
//! ([`Owners`], kept in the host's memo store: `mapshare::owners`) and each share is read off
//! them: the same cells, values and crop as cutting it on its own (`tests` checks it against
//! that plain cut).

use pursuit_msgs::PayoffMap;
use world::Cell;

/// For each evader of a group (in the order given), the map's cells whose nearest evader it
/// is: every cell holding a value other than +0 (most cells of a wide window hold +0 and
/// belong to no share), by its row-major index in the map, ascending. A cell at the same
/// distance from several evaders is in each of their lists.
#[derive(Debug)]
pub(crate) struct Owners {
    owned: Vec<Vec<u32>>,
}

/// Values scanned at once for one that is not +0 (a block of +0 is skipped whole).
const BLOCK: usize = 64;

impl Owners {
    /// The owners of `map`'s cells among `cells`. `map` is one that passed the checks
    /// (`validate::payoff_map`), so its indices fit in u32 (a side is at most
    /// `world::scenario::MAX_SIDE`).
    pub(crate) fn new(map: &PayoffMap, cells: &[(u32, Cell)]) -> Owners {
        let w = (map.width as usize).max(1);
        let mut owned = vec![Vec::new(); cells.len()];
        let mut distance = vec![0u32; cells.len()];
        for (b, block) in map.values.chunks(BLOCK).enumerate() {
            if block.iter().fold(0, |any, v| any | v.to_bits()) == 0 {
                continue;
            }
            for (j, v) in block.iter().enumerate() {
                if v.to_bits() == 0 {
                    continue;
                }
                let i = b * BLOCK + j;
                let c = Cell::new(map.origin_x + (i % w) as i32, map.origin_y + (i / w) as i32);
                for (d, (_, e)) in distance.iter_mut().zip(cells) {
                    *d = c.manhattan(*e);
                }
                let Some(&nearest) = distance.iter().min() else {
                    continue;
                };
                for (list, d) in owned.iter_mut().zip(&distance) {
                    if *d == nearest {
                        list.push(i as u32);
                    }
                }
            }
        }
        Owners { owned }
    }

    /// The share of the evader at position `k` of the cells the owners were found among:
    /// its cells, cropped to those holding a value other than ±0 (an empty window at the
    /// map's origin when none does), every other cell of the crop +0.
    pub(crate) fn cut(&self, map: &PayoffMap, k: usize) -> PayoffMap {
        let w = (map.width as usize).max(1);
        let mine = self.owned.get(k).map_or(&[][..], Vec::as_slice);
        let paying = mine
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| map.values[i] != 0.0);
        let Some((c0, r0, c1, r1)) = crop(paying, w) else {
            return window_of(map, (map.origin_x, map.origin_y, 0, 0), Vec::new());
        };
        let (cw, ch) = (c1 - c0 + 1, r1 - r0 + 1);
        let mut values = vec![0.0f32; cw * ch];
        for &i in mine {
            let (r, c) = (i as usize / w, i as usize % w);
            if (r0..=r1).contains(&r) && (c0..=c1).contains(&c) {
                values[(r - r0) * cw + (c - c0)] = map.values[i as usize];
            }
        }
        let origin = (map.origin_x + c0 as i32, map.origin_y + r0 as i32);
        window_of(map, (origin.0, origin.1, cw as u32, ch as u32), values)
    }
}

/// The smallest window (first column, first row, last column, last row) holding every one of
/// `cells`, row-major indices in a map `w` wide; `None` for no cell.
fn crop(cells: impl Iterator<Item = usize>, w: usize) -> Option<(usize, usize, usize, usize)> {
    cells.fold(None, |acc, i| {
        let (c, r) = (i % w, i / w);
        Some(match acc {
            None => (c, r, c, r),
            Some((c0, r0, c1, r1)) => (c0.min(c), r0.min(r), c1.max(c), r1.max(r)),
        })
    })
}

/// `map`'s labels on another window, a whole map of its own (without copying `map`'s values,
/// which may be many).
fn window_of(map: &PayoffMap, (x, y, w, h): (i32, i32, u32, u32), values: Vec<f32>) -> PayoffMap {
    PayoffMap {
        episode: map.episode,
        run_id: map.run_id,
        round: map.round,
        group_id: map.group_id,
        pursuer_ids: map.pursuer_ids.clone(),
        map_origin_x: x,
        map_origin_y: y,
        map_width: w,
        map_height: h,
        part: 0,
        parts: 1,
        origin_x: x,
        origin_y: y,
        width: w,
        height: h,
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The share cut on its own, cell by cell: the definition the owners must agree with.
    fn plain_cut(map: &PayoffMap, cells: &[(u32, Cell)], own: Cell) -> PayoffMap {
        let w = map.width as usize;
        let mine = |i: usize| {
            let c = Cell::new(map.origin_x + (i % w) as i32, map.origin_y + (i / w) as i32);
            let d = c.manhattan(own);
            !cells.iter().any(|(_, other)| c.manhattan(*other) < d)
        };
        let paying = (0..map.values.len()).filter(|&i| map.values[i] != 0.0 && mine(i));
        let Some((c0, r0, c1, r1)) = crop(paying, w) else {
            return window_of(map, (map.origin_x, map.origin_y, 0, 0), Vec::new());
        };
        let mut values = Vec::with_capacity((c1 - c0 + 1) * (r1 - r0 + 1));
        for r in r0..=r1 {
            for c in c0..=c1 {
                let i = r * w + c;
                let v = map.values[i];
                values.push(if v.to_bits() != 0 && mine(i) { v } else { 0.0 });
            }
        }
        let origin = (map.origin_x + c0 as i32, map.origin_y + r0 as i32);
        let size = ((c1 - c0 + 1) as u32, (r1 - r0 + 1) as u32);
        window_of(map, (origin.0, origin.1, size.0, size.1), values)
    }

    fn map(origin: (i32, i32), (w, h): (u32, u32), values: Vec<f32>) -> PayoffMap {
        PayoffMap {
            round: 4,
            group_id: 2,
            pursuer_ids: vec![1, 5],
            width: w,
            height: h,
            origin_x: origin.0,
            origin_y: origin.1,
            values,
            ..PayoffMap::default()
        }
    }

    fn bits(m: &PayoffMap) -> (PayoffMap, Vec<u32>) {
        let labels = PayoffMap {
            values: Vec::new(),
            ..m.clone()
        };
        (labels, m.values.iter().map(|v| v.to_bits()).collect())
    }

    /// Every evader's share read off the owners is the plain cut, bit for bit (−0 kept where
    /// the plain cut keeps it).
    fn check(m: &PayoffMap, cells: &[(u32, Cell)]) {
        let owners = Owners::new(m, cells);
        for (k, (_, own)) in cells.iter().enumerate() {
            assert_eq!(
                bits(&owners.cut(m, k)),
                bits(&plain_cut(m, cells, *own)),
                "evader {k} of {cells:?} on {}x{} at ({}, {})",
                m.width,
                m.height,
                m.origin_x,
                m.origin_y
            );
        }
    }

    #[test]
    fn shares_read_off_the_owners_are_the_plain_cuts() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for round in 0..300 {
            let (w, h) = (rng.random_range(1..40u32), rng.random_range(1..30u32));
            let origin = (rng.random_range(0..20), rng.random_range(0..20));
            // Mostly +0 (as a wide window is), some −0, negatives and positives.
            let values: Vec<f32> = (0..w * h)
                .map(|_| match rng.random_range(0..10) {
                    0..=5 => 0.0,
                    6 => -0.0,
                    7 => -rng.random::<f32>(),
                    _ => rng.random::<f32>() + f32::MIN_POSITIVE,
                })
                .collect();
            let m = map(origin, (w, h), values);
            // Evaders in and around the window, on shared cells, with repeated ids, and so
            // many ties (a coarse lattice of cells).
            let n = rng.random_range(1..8);
            let cells: Vec<(u32, Cell)> = (0..n)
                .map(|k| {
                    let x = origin.0 - 5 + 2 * rng.random_range(0..(w as i32 + 10) / 2);
                    let y = origin.1 - 5 + 2 * rng.random_range(0..(h as i32 + 10) / 2);
                    (if round % 7 == 0 { 0 } else { k }, Cell::new(x, y))
                })
                .collect();
            check(&m, &cells);
        }
    }

    #[test]
    fn edge_cases() {
        let one = |v: f32| map((3, 4), (1, 1), vec![v]);
        let at = |x, y| (0, Cell::new(x, y));
        for v in [0.0, -0.0, 1.5, -2.0] {
            check(&one(v), &[at(3, 4)]);
            check(&one(v), &[at(3, 4), at(3, 4)]);
            check(&one(v), &[at(0, 0), at(9, 9)]);
        }
        // Nothing pays, or only −0 does: empty shares at the map's origin.
        check(&map((2, 2), (6, 5), vec![0.0; 30]), &[at(2, 2), at(7, 6)]);
        check(&map((2, 2), (6, 5), vec![-0.0; 30]), &[at(2, 2), at(7, 6)]);
        let empty = map((2, 2), (0, 0), Vec::new());
        check(&empty, &[at(2, 2), at(7, 6)]);
        // A −0 of one's own outside its crop, and one inside it.
        let mut v = vec![0.0; 30];
        v[0] = -0.0;
        v[14] = 1.0;
        v[15] = -0.0;
        v[21] = 2.0;
        check(&map((2, 2), (6, 5), v), &[at(4, 4), at(9, 9), at(2, 2)]);
        // Blocks of +0 skipped whole around a lone value, at a block's start and end.
        for i in [0usize, 63, 64, 127, 128, 4095] {
            let mut v = vec![0.0; 4096];
            v[i] = 0.5;
            check(
                &map((0, 0), (64, 64), v),
                &[at(0, 0), at(63, 63), at(20, 40)],
            );
        }
        // An evader position past the list: no share.
        let owners = Owners::new(&one(1.0), &[at(3, 4)]);
        assert_eq!(owners.cut(&one(1.0), 5).values, Vec::<f32>::new());
    }
}
