//! A group's immediate payoff map (eq. 4, Section 4.2):
//!
//! r_group(x, y) = Σ_{i∈group} Re_i · pr_i · exp(−((x − x_i)² + (y − y_i)²) / (2σ²))
//!
//! Each evader's reward is spread as a Gaussian over the cells around it, so overlapping
//! evaders of one group raise a ridge between them that draws the coalition to surround the
//! group rather than one evader. The paper prints the exponent without σ; σ = 1 matches it.
//!
//! The map is a window: the bounding box of the group's evaders widened by the configured
//! margin and clipped to the grid. Beyond ⌈3σ⌉ cells a Gaussian is under 1.2 % of its peak,
//! and pursuers treat cells outside the window as paying 0.
//!
//! It travels in parts ([`split`]), each message under the 64 KiB of a DDS sample: the window
//! is cut into square tiles small enough for one message, and each tile that holds a cell
//! whose value is not +0 (in f32) is sent cropped to those cells: windows around the group's
//! evaders' Gaussian bumps, a bump wider than a tile in several. Every cell left out pays
//! exactly +0 in the map, so the map a receiver assembles (`world::payoff_parts`) is the
//! window bit for bit.

use pursuit_msgs::PayoffMap;
use std::ops::Range;
use world::{Cell, Grid};

/// One evader's term of eq. 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayoffSource {
    pub cell: Cell,
    /// Re_i.
    pub reward: f64,
    /// pr_i.
    pub priority: f64,
}

/// Eq. 4 at one cell.
pub fn payoff_at(sources: &[PayoffSource], sigma: f64, x: i32, y: i32) -> f64 {
    let two_s2 = 2.0 * sigma * sigma;
    sources
        .iter()
        .map(|s| {
            let dx = f64::from(x - s.cell.x);
            let dy = f64::from(y - s.cell.y);
            s.reward * s.priority * (-(dx * dx + dy * dy) / two_s2).exp()
        })
        .sum()
}

/// The window `(origin_x, origin_y, width, height)` for the sources: their bounding box
/// ± `margin`, clipped to the grid. Empty (all zero) without sources.
pub fn window(grid: &Grid, sources: &[PayoffSource], margin: u32) -> (i32, i32, u32, u32) {
    let Some(first) = sources.first() else {
        return (0, 0, 0, 0);
    };
    let (mut x0, mut y0, mut x1, mut y1) = (first.cell.x, first.cell.y, first.cell.x, first.cell.y);
    for s in sources {
        x0 = x0.min(s.cell.x);
        y0 = y0.min(s.cell.y);
        x1 = x1.max(s.cell.x);
        y1 = y1.max(s.cell.y);
    }
    let m = i64::from(margin);
    let clip = |v: i64, size: u32| v.clamp(0, i64::from(size) - 1);
    let (x0, x1) = (
        clip(i64::from(x0) - m, grid.width()),
        clip(i64::from(x1) + m, grid.width()),
    );
    let (y0, y1) = (
        clip(i64::from(y0) - m, grid.height()),
        clip(i64::from(y1) + m, grid.height()),
    );
    // The grid sides are at most world::scenario::MAX_SIDE, so these fit in i32 / u32.
    (
        x0 as i32,
        y0 as i32,
        (x1 - x0 + 1) as u32,
        (y1 - y0 + 1) as u32,
    )
}

/// Where the map belongs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapLabel<'a> {
    pub round: u32,
    pub group_id: u32,
    pub pursuer_ids: &'a [u32],
}

/// The message for one group. The Gaussian separates into a row factor and a column factor,
/// so a window costs (width + height) exponentials per evader instead of one per cell.
pub fn payoff_map(
    grid: &Grid,
    sources: &[PayoffSource],
    sigma: f64,
    margin: u32,
    label: MapLabel,
) -> PayoffMap {
    let (ox, oy, w, h) = window(grid, sources, margin);
    let (wu, hu) = (w as usize, h as usize);
    let mut acc = vec![0.0f64; wu * hu];
    let mut gx = vec![0.0f64; wu];
    let mut gy = vec![0.0f64; hu];
    let two_s2 = 2.0 * sigma * sigma;
    let gauss = |d: i32| {
        let d = f64::from(d);
        (-(d * d) / two_s2).exp()
    };
    for s in sources {
        let weight = s.reward * s.priority;
        for (col, g) in gx.iter_mut().enumerate() {
            *g = gauss(ox + col as i32 - s.cell.x);
        }
        for (row, g) in gy.iter_mut().enumerate() {
            *g = weight * gauss(oy + row as i32 - s.cell.y);
        }
        // Only the span of rows and of columns whose factor is not ±0: a Gaussian
        // underflows to exactly 0 in f64 some 38σ from its evader, so in a wide window most
        // terms are ±0, and adding one leaves a sum as it was (see `reach`).
        let Some((cols, rows)) = reach(&gx, &gy) else {
            continue;
        };
        for row in rows {
            let fy = gy[row];
            let line = &mut acc[row * wu..(row + 1) * wu];
            for (v, fx) in line[cols.clone()].iter_mut().zip(&gx[cols.clone()]) {
                *v += fy * fx;
            }
        }
    }
    PayoffMap {
        episode: 0,
        run_id: 0,
        round: label.round,
        group_id: label.group_id,
        pursuer_ids: label.pursuer_ids.to_vec(),
        map_origin_x: ox,
        map_origin_y: oy,
        map_width: w,
        map_height: h,
        part: 0,
        parts: 1,
        origin_x: ox,
        origin_y: oy,
        width: w,
        height: h,
        values: acc.into_iter().map(|v| v as f32).collect(),
    }
}

/// The columns and rows of a source's terms `gy[row] · gx[col]` that can change the map:
/// from the first factor that is not ±0 to the last, on each axis; `None` when one axis has
/// none. Skipping the others is exact: with finite factors each skipped term is ±0, and a sum
/// that starts at +0 is never −0 (x + y is −0 only when both are), so adding ±0 leaves it
/// as it was, bit for bit. A non-finite factor (an overflowing weight) makes its 0 × ∞ terms
/// NaN, so then every term is added, as before.
fn reach(gx: &[f64], gy: &[f64]) -> Option<(Range<usize>, Range<usize>)> {
    if !gx.iter().chain(gy).all(|g| g.is_finite()) {
        return Some((0..gx.len(), 0..gy.len()));
    }
    let span = |g: &[f64]| {
        let first = g.iter().position(|v| *v != 0.0)?;
        let last = g.iter().rposition(|v| *v != 0.0)?;
        Some(first..last + 1)
    };
    Some((span(gx)?, span(gy)?))
}

/// The bytes a part's values may take, with its labels: under a DDS sample's 64 KiB with
/// room for the CDR header and the fixed fields.
pub const PART_BYTES: usize = 60_000;

/// The side of the square tiles a map of `pursuers` listed members is cut into: as many
/// values as fit in [`PART_BYTES`] beside the member list.
pub fn tile_side(pursuers: usize) -> u32 {
    let values = PART_BYTES.saturating_sub(4 * pursuers) / 4;
    ((values as f64).sqrt() as u32).max(1)
}

/// A whole map (one part, [`payoff_map`]'s) as the parts it is sent in: every tile of
/// [`tile_side`] cells a side (from the window's origin) that holds a value other than +0,
/// cropped to those values, in row-major tile order; one empty part when no value is. Each
/// part's CDR is under 64 KiB, the tiles do not overlap, and every cell left out is +0.
pub fn split(map: &PayoffMap) -> Vec<PayoffMap> {
    let side = tile_side(map.pursuer_ids.len()) as usize;
    let (w, h) = (map.width as usize, map.height as usize);
    let empty = |x: i32, y: i32| PayoffMap {
        part: 0,
        origin_x: x,
        origin_y: y,
        width: 0,
        height: 0,
        values: Vec::new(),
        ..labels_of(map)
    };
    let mut parts = Vec::new();
    for ty in (0..h).step_by(side.max(1)) {
        for tx in (0..w).step_by(side.max(1)) {
            let (x1, y1) = ((tx + side).min(w), (ty + side).min(h));
            let (mut c0, mut r0, mut c1, mut r1) = (usize::MAX, usize::MAX, 0, 0);
            for r in ty..y1 {
                let line = &map.values[r * w + tx..r * w + x1];
                if let Some(first) = line.iter().position(|v| v.to_bits() != 0) {
                    let last = line.iter().rposition(|v| v.to_bits() != 0).unwrap_or(first);
                    c0 = c0.min(tx + first);
                    c1 = c1.max(tx + last);
                    r0 = r0.min(r);
                    r1 = r1.max(r);
                }
            }
            if c0 > c1 {
                continue;
            }
            let mut values = Vec::with_capacity((c1 - c0 + 1) * (r1 - r0 + 1));
            for r in r0..=r1 {
                values.extend_from_slice(&map.values[r * w + c0..=r * w + c1]);
            }
            parts.push(PayoffMap {
                origin_x: map.origin_x + c0 as i32,
                origin_y: map.origin_y + r0 as i32,
                width: (c1 - c0 + 1) as u32,
                height: (r1 - r0 + 1) as u32,
                values,
                ..empty(0, 0)
            });
        }
    }
    if parts.is_empty() {
        parts.push(empty(map.origin_x, map.origin_y));
    }
    let n = parts.len() as u32;
    for (k, p) in parts.iter_mut().enumerate() {
        p.part = k as u32;
        p.parts = n;
    }
    parts
}

/// The labels of a map without its values (which may be many).
fn labels_of(m: &PayoffMap) -> PayoffMap {
    PayoffMap {
        episode: m.episode,
        run_id: m.run_id,
        round: m.round,
        group_id: m.group_id,
        pursuer_ids: m.pursuer_ids.clone(),
        map_origin_x: m.map_origin_x,
        map_origin_y: m.map_origin_y,
        map_width: m.map_width,
        map_height: m.map_height,
        part: m.part,
        parts: m.parts,
        origin_x: m.origin_x,
        origin_y: m.origin_y,
        width: m.width,
        height: m.height,
        values: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(x: i32, y: i32, reward: f64, priority: f64) -> PayoffSource {
        PayoffSource {
            cell: Cell::new(x, y),
            reward,
            priority,
        }
    }

    fn value(map: &PayoffMap, x: i32, y: i32) -> f32 {
        let col = (x - map.origin_x) as usize;
        let row = (y - map.origin_y) as usize;
        map.values[row * map.width as usize + col]
    }

    const LABEL: MapLabel<'static> = MapLabel {
        round: 3,
        group_id: 1,
        pursuer_ids: &[4, 7],
    };

    #[test]
    fn eq4_by_hand() {
        // Re = 2, pr = 1.5 at (5, 5), σ = 1: peak 3; one cell off 3·e^{-1/2}; (6, 6) 3·e^{-1}.
        let s = [src(5, 5, 2.0, 1.5)];
        assert_eq!(payoff_at(&s, 1.0, 5, 5), 3.0);
        assert!((payoff_at(&s, 1.0, 6, 5) - 3.0 * (-0.5f64).exp()).abs() < 1e-12);
        assert!((payoff_at(&s, 1.0, 6, 6) - 3.0 * (-1.0f64).exp()).abs() < 1e-12);
        // σ = 2 at distance 2: e^{-4/8}.
        assert!((payoff_at(&s, 2.0, 7, 5) - 3.0 * (-0.5f64).exp()).abs() < 1e-12);
        // Two evaders add up: halfway between (0,0) and (2,0), both weight 1.
        let two = [src(0, 0, 1.0, 1.0), src(2, 0, 1.0, 1.0)];
        assert!((payoff_at(&two, 1.0, 1, 0) - 2.0 * (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn map_values_match_eq4_at_known_cells() {
        let grid = Grid::new(20, 20);
        let s = [src(5, 5, 2.0, 1.5), src(8, 6, 3.0, 0.5)];
        let map = payoff_map(&grid, &s, 1.0, 4, LABEL);
        assert_eq!((map.round, map.group_id), (3, 1));
        assert_eq!(map.pursuer_ids, vec![4, 7]);
        assert_eq!(map.values.len(), (map.width * map.height) as usize);
        for (x, y) in [(5, 5), (8, 6), (6, 5), (1, 1), (12, 10), (7, 7)] {
            let want = payoff_at(&s, 1.0, x, y) as f32;
            assert!(
                (value(&map, x, y) - want).abs() <= 1e-6 * want.max(1.0),
                "({x},{y})"
            );
        }
        assert!((value(&map, 5, 5) - (3.0 + 1.5 * (-5.0f64).exp()) as f32).abs() < 1e-6);
    }

    #[test]
    fn window_bounds() {
        let grid = Grid::new(20, 10);
        // Box (5..=8, 5..=6) ± 4 → x 1..=12, y 1..=9 clipped to 9.
        let s = [src(5, 5, 1.0, 1.0), src(8, 6, 1.0, 1.0)];
        assert_eq!(window(&grid, &s, 4), (1, 1, 12, 9));
        // Near the corner: clipped at 0.
        let corner = [src(0, 1, 1.0, 1.0)];
        assert_eq!(window(&grid, &corner, 3), (0, 0, 4, 5));
        // Far corner.
        let far = [src(19, 9, 1.0, 1.0)];
        assert_eq!(window(&grid, &far, 2), (17, 7, 3, 3));
        assert_eq!(window(&grid, &[], 2), (0, 0, 0, 0));
        // A huge margin covers the whole grid and no more.
        assert_eq!(window(&grid, &s, u32::MAX), (0, 0, 20, 10));
        let map = payoff_map(&grid, &corner, 1.0, 3, LABEL);
        assert_eq!(
            (map.origin_x, map.origin_y, map.width, map.height),
            (0, 0, 4, 5)
        );
        assert_eq!(value(&map, 0, 1), 1.0);
    }

    /// Every width the scenario accepts (world::scenario::{MIN_SIGMA, MAX_SIGMA}) gives a
    /// finite map with its peak at the evader; 1e-170, which it once accepted, gave NaN.
    #[test]
    fn accepted_widths_give_finite_maps() {
        use world::scenario::{PayoffConfig, MAX_SIGMA, MIN_SIGMA};
        let grid = Grid::new(60, 40);
        let s = [src(5, 5, 4.0, 0.25), src(50, 30, 1.0, 3.0)];
        for sigma in [MIN_SIGMA, 0.5, 1.0, 7.0, MAX_SIGMA] {
            let margin = PayoffConfig {
                sigma,
                window_margin: 0,
            }
            .margin();
            let map = payoff_map(&grid, &s, sigma, margin, LABEL);
            assert!(map.values.iter().all(|v| v.is_finite()), "σ = {sigma}");
            assert!(
                value(&map, 50, 30) > 0.0 && value(&map, 5, 5) > 0.0,
                "σ = {sigma}"
            );
        }
        let nan = payoff_map(&grid, &s, 1e-170, 1, LABEL);
        assert!(
            nan.values.iter().any(|v| v.is_nan()),
            "the case the bound keeps out"
        );
    }

    #[test]
    fn no_sources_empty_map() {
        let map = payoff_map(&Grid::new(5, 5), &[], 1.0, 2, LABEL);
        assert_eq!((map.width, map.height), (0, 0));
        assert!(map.values.is_empty());
    }

    #[test]
    fn split_parts_cover_every_value_and_assemble_to_the_map_bit_for_bit() {
        use world::payoff_parts::{assemble, is_whole, overlap, part_window, Added, Assembler};
        let grid = Grid::new(1000, 1000);
        // Evaders spread over the grid: the window is nearly all of it, its values mostly +0.
        let s: Vec<PayoffSource> = (0..12)
            .map(|k| src(40 + 83 * k, 960 - 79 * k, 1.0 + k as f64, 0.5))
            .chain([src(500, 500, 2.0, 1.0), src(501, 502, 1.0, 1.0)])
            .collect();
        let label = MapLabel {
            round: 3,
            group_id: 1,
            pursuer_ids: &(0..330).collect::<Vec<u32>>(),
        };
        for sigma in [1.0, 40.0] {
            let margin = 4 + (3.0 * sigma) as u32;
            let map = payoff_map(&grid, &s, sigma, margin, label);
            assert!(is_whole(&map));
            let parts = split(&map);
            assert!(parts.len() > 1, "σ = {sigma}");
            let side = tile_side(330);
            for (k, p) in parts.iter().enumerate() {
                assert_eq!((p.part, p.parts), (k as u32, parts.len() as u32));
                assert!(p.width <= side && p.height <= side);
                // The CDR: header, 14 fixed 4-byte fields, two sequence lengths, the sequences.
                let bytes = 4 + 14 * 4 + 8 + 4 * (p.pursuer_ids.len() + p.values.len());
                assert!(bytes < 64 * 1024, "{bytes}");
                for q in &parts[..k] {
                    assert!(!overlap(part_window(p), part_window(q)));
                }
            }
            let mut asm = Assembler::new(2);
            let mut whole = None;
            for p in parts.iter().rev() {
                if let Ok(Added::Complete(all)) = asm.add(&std::sync::Arc::new(p.clone())) {
                    whole = Some(assemble(&all));
                }
            }
            let whole = whole.expect("complete");
            assert_eq!(whole.values.len(), map.values.len());
            assert!(whole
                .values
                .iter()
                .zip(&map.values)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            assert_eq!(whole, map);
        }
    }

    #[test]
    fn a_small_map_is_one_part_and_an_empty_one_an_empty_part() {
        let grid = Grid::new(20, 20);
        let map = payoff_map(&grid, &[src(5, 5, 2.0, 1.5)], 1.0, 4, LABEL);
        assert_eq!(split(&map), vec![map.clone()]);
        let none = payoff_map(&grid, &[], 1.0, 2, LABEL);
        let parts = split(&none);
        assert_eq!(parts.len(), 1);
        assert_eq!(
            (parts[0].parts, parts[0].width, parts[0].values.len()),
            (1, 0, 0)
        );
    }
}
