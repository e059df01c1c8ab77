//! The picture of one coalition round: where every agent stood when the round opened, which
//! group each evader was put in, which coalition each pursuer joined, and the payoff map
//! (eq. 4) each group's coalition was sent. It shows what the grouping step (SOFM, k-means,
//! DBSCAN or one group per evader) did in a way the tables cannot.

use crate::episode::RoundSnapshot;
use crate::episode::{run_episode_observed, EpisodeError, RoundRecorder};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use pursuit_msgs::EvaderStatus;
use std::collections::BTreeMap;
use std::path::Path;
use world::{EpisodeResult, Scenario, WorldMachine};

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// Tableau 10 without its grey: nine hues that stay apart from each other (and, mostly, under
/// the common colour-vision deficiencies), one per group. Grey is kept for "in no group".
pub(crate) const GROUP_COLOURS: [RGBColor; 9] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(89, 161, 79),
    RGBColor(237, 201, 72),
    RGBColor(176, 122, 161),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
];
pub(crate) const UNGROUPED: RGBColor = RGBColor(150, 150, 150);
pub(crate) const OUTLINE: RGBColor = RGBColor(40, 40, 40);
const GRID_MINOR: RGBColor = RGBColor(236, 236, 236);
const GRID_MAJOR: RGBColor = RGBColor(205, 205, 205);
const OBSTACLE: RGBColor = RGBColor(90, 90, 90);

/// Figure width: meant to be read at about 800 px.
const WIDTH: u32 = 820;
const TITLE_FONT: u32 = 20;
const SUBTITLE_FONT: u32 = 15;
const LEGEND_FONT: u32 = 15;
pub(crate) const AXIS_FONT: u32 = 12;
/// The most opaque a payoff map gets (at its own peak): light enough that agents on top of
/// it, and a second map overlapping it, stay visible.
pub(crate) const MAP_ALPHA: f64 = 0.8;
/// Legend entries after the groups: ungrouped, captured, the map's shading.
const LEGEND_NOTES: usize = 3;

/// Why no figure: the round asked for was never formed, or the episode itself failed.
#[derive(Debug, thiserror::Error)]
pub enum GroupingError {
    #[error("--round {asked}: the episode held {}", rounds_held(*.held))]
    NoSuchRound { asked: u32, held: u32 },
    #[error(transparent)]
    Episode(#[from] EpisodeError),
}

fn rounds_held(n: u32) -> String {
    match n {
        0 => "no coalition round".to_string(),
        1 => "1 round (round 0 only)".to_string(),
        n => format!("{n} rounds (0 to {})", n - 1),
    }
}

/// Runs the episode of `scenario` and returns its result with round `round`.
pub fn record(
    scenario: &Scenario,
    round: u32,
) -> Result<(EpisodeResult, RoundSnapshot), GroupingError> {
    let mut recorder = RoundRecorder::new(round);
    let result = run_episode_observed(scenario, None, None, Some(&mut recorder))?.result;
    let snapshot = recorder.snapshot().ok_or(GroupingError::NoSuchRound {
        asked: round,
        held: result.rounds,
    })?;
    Ok((result, snapshot))
}

/// One group as drawn: its colour and what the legend says about it.
struct Group {
    id: u32,
    colour: RGBColor,
    evaders: Vec<u32>,
    pursuers: usize,
}

/// The groups of the round in group-id order, each with its colour. Groups beyond the
/// palette reuse its colours (the legend still tells them apart by their evaders).
fn groups(snap: &RoundSnapshot) -> Vec<Group> {
    let mut by_id: BTreeMap<u32, (Vec<u32>, usize)> = BTreeMap::new();
    for c in &snap.assignment.coalitions {
        let entry = by_id.entry(c.group_id).or_default();
        entry.0.extend(&c.evader_ids);
        entry.1 += c.pursuer_ids.len();
    }
    // A map whose coalition came out empty still belongs to a group worth colouring.
    for m in &snap.maps {
        by_id.entry(m.group_id).or_default();
    }
    by_id
        .into_iter()
        .enumerate()
        .map(|(i, (id, (mut evaders, pursuers)))| {
            evaders.sort_unstable();
            evaders.dedup();
            Group {
                id,
                colour: GROUP_COLOURS[i % GROUP_COLOURS.len()],
                evaders,
                pursuers,
            }
        })
        .collect()
}

/// Black or white, whichever reads better on `c` (by its perceived lightness).
pub(crate) fn ink_on(c: RGBColor) -> RGBColor {
    let RGBColor(r, g, b) = c;
    let luma = 0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b);
    if luma > 150.0 {
        RGBColor(0, 0, 0)
    } else {
        RGBColor(255, 255, 255)
    }
}

/// Maps grid cells to pixels: square cells, y growing downwards as on the grid itself.
#[derive(Clone, Copy)]
pub(crate) struct Board {
    pub(crate) left: i32,
    pub(crate) top: i32,
    pub(crate) cell: f64,
    pub(crate) width: u32,
    pub(crate) height: u32,
}

impl Board {
    pub(crate) fn x(&self, gx: f64) -> i32 {
        self.left + (gx * self.cell).round() as i32
    }
    pub(crate) fn y(&self, gy: f64) -> i32 {
        self.top + (gy * self.cell).round() as i32
    }
    /// The pixel rectangle of cell (x, y).
    pub(crate) fn cell_rect(&self, x: i32, y: i32) -> [(i32, i32); 2] {
        [
            (self.x(f64::from(x)), self.y(f64::from(y))),
            (self.x(f64::from(x + 1)), self.y(f64::from(y + 1))),
        ]
    }
    pub(crate) fn centre(&self, x: i32, y: i32) -> (i32, i32) {
        (self.x(f64::from(x) + 0.5), self.y(f64::from(y) + 0.5))
    }
    pub(crate) fn right(&self) -> i32 {
        self.x(f64::from(self.width))
    }
    pub(crate) fn bottom(&self) -> i32 {
        self.y(f64::from(self.height))
    }
}

/// Draws the round into a PNG at `path`.
pub fn draw(
    path: &Path,
    scenario: &Scenario,
    result: &EpisodeResult,
    snap: &RoundSnapshot,
) -> DrawResult<()> {
    let groups = groups(snap);
    let colour_of: BTreeMap<u32, RGBColor> = groups.iter().map(|g| (g.id, g.colour)).collect();
    let (w, h) = (snap.state.width, snap.state.height);

    // Layout: title block, the board, then the legend in two columns below it.
    let margin = 14;
    let axis = 26;
    let title_h = 58;
    let side = WIDTH as i32 - 2 * margin - axis;
    let cell = f64::from(side) / f64::from(w.max(h));
    let board = Board {
        left: margin + axis,
        top: title_h,
        cell,
        width: w,
        height: h,
    };
    let legend_rows = (groups.len() + LEGEND_NOTES).div_ceil(2) as i32;
    let row_h = 24;
    let legend_top = board.bottom() + axis + 6;
    let height = (legend_top + legend_rows * row_h + margin) as u32;

    let root = BitMapBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE)?;
    title(&root, scenario, result, snap)?;
    draw_grid(&root, &board, scenario)?;

    // Payoff maps first, so that every agent is drawn on top of them; each map is scaled to
    // its own peak, because the rewards of different groups differ by their evaders' count
    // and difficulty and a shared scale would leave the small groups invisible.
    for m in &snap.maps {
        let colour = colour_of.get(&m.group_id).copied().unwrap_or(UNGROUPED);
        let peak = m.values.iter().copied().fold(0.0f32, f32::max);
        if peak <= 0.0 || m.width == 0 {
            continue;
        }
        for (i, v) in m.values.iter().enumerate() {
            let share = f64::from(*v / peak);
            // Below 2 % of the peak the shading would only add noise to the PNG.
            if share < 0.02 {
                continue;
            }
            let col = (i % m.width as usize) as i32;
            let row = (i / m.width as usize) as i32;
            root.draw(&Rectangle::new(
                board.cell_rect(m.origin_x + col, m.origin_y + row),
                colour.mix(MAP_ALPHA * share).filled(),
            ))?;
        }
        // The window the organizer sent: how far the group's pull reaches.
        let [(x0, y0), _] = board.cell_rect(m.origin_x, m.origin_y);
        let [_, (x1, y1)] = board.cell_rect(
            m.origin_x + m.width as i32 - 1,
            m.origin_y + m.height as i32 - 1,
        );
        root.draw(&Rectangle::new(
            [(x0, y0), (x1, y1)],
            colour.mix(0.7).stroke_width(1),
        ))?;
    }

    let mut coalition_of: BTreeMap<u32, u32> = BTreeMap::new();
    for c in &snap.assignment.coalitions {
        for p in &c.pursuer_ids {
            coalition_of.insert(*p, c.group_id);
        }
    }
    let mut group_of: BTreeMap<u32, u32> = BTreeMap::new();
    for g in &groups {
        for e in &g.evaders {
            group_of.insert(*e, g.id);
        }
    }
    let evader_r = (cell * 1.4).clamp(10.0, 16.0).round() as i32;
    let digit = ("sans-serif", (evader_r as u32 + 3).min(18))
        .into_font()
        .style(FontStyle::Bold);
    // Evaders: a larger diamond with a dark outline and the difficulty inside; captured ones
    // faded (they have left the grid, the cell is where they were taken).
    let draw_evader = |e: &EvaderStatus| -> DrawResult<()> {
        let colour = group_of
            .get(&e.id)
            .and_then(|g| colour_of.get(g))
            .copied()
            .unwrap_or(UNGROUPED);
        let alpha = if e.captured { 0.3 } else { 1.0 };
        let (cx, cy) = board.centre(e.cell.x, e.cell.y);
        let r = evader_r;
        let diamond = vec![(cx, cy - r), (cx + r, cy), (cx, cy + r), (cx - r, cy)];
        root.draw(&Polygon::new(diamond.clone(), colour.mix(alpha).filled()))?;
        let mut ring = diamond;
        ring.push((cx, cy - r));
        root.draw(&PathElement::new(ring, OUTLINE.mix(alpha).stroke_width(2)))?;
        let ink = if e.captured {
            OUTLINE.mix(0.5)
        } else {
            ink_on(colour).mix(1.0)
        };
        root.draw(&Text::new(
            e.difficulty.to_string(),
            (cx, cy + 1),
            digit
                .clone()
                .color(&ink)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        Ok(())
    };
    // Captured evaders go under the pursuers (who often still stand around them), live ones
    // over them.
    for e in snap.state.evaders.iter().filter(|e| e.captured) {
        draw_evader(e)?;
    }

    // Pursuers: a filled circle in their coalition's colour, grey when in none.
    let pursuer_r = (cell * 0.45).clamp(3.5, 9.0).round() as i32;
    for p in &snap.state.pursuers {
        let colour = coalition_of
            .get(&p.id)
            .and_then(|g| colour_of.get(g))
            .copied()
            .unwrap_or(UNGROUPED);
        let at = board.centre(p.cell.x, p.cell.y);
        root.draw(&Circle::new(at, pursuer_r, colour.filled()))?;
        root.draw(&Circle::new(
            at,
            pursuer_r,
            OUTLINE.mix(0.6).stroke_width(1),
        ))?;
    }
    for e in snap.state.evaders.iter().filter(|e| !e.captured) {
        draw_evader(e)?;
    }

    // Each evader's id last, diagonally off its marker on a white backing so that the
    // pursuers closing in do not hide it; mirrored near the right and top edges so that it
    // stays on the board.
    let label = ("sans-serif", AXIS_FONT + 1).into_font();
    for e in &snap.state.evaders {
        let text = format!("e{}", e.id);
        let alpha = if e.captured { 0.45 } else { 1.0 };
        let style = label
            .clone()
            .color(&OUTLINE.mix(alpha))
            .pos(Pos::new(HPos::Left, VPos::Top));
        let (tw, th) = root.estimate_text_size(&text, &style)?;
        let (tw, th) = (tw as i32, th as i32);
        let (cx, cy) = board.centre(e.cell.x, e.cell.y);
        let off = evader_r * 2 / 3 + 2;
        let x0 = if f64::from(e.cell.x) < f64::from(w) * 0.9 {
            cx + off
        } else {
            cx - off - tw
        };
        let y0 = if e.cell.y >= 3 {
            cy - off - th
        } else {
            cy + off
        };
        root.draw(&Rectangle::new(
            [(x0 - 1, y0), (x0 + tw + 1, y0 + th)],
            WHITE.mix(0.75 * alpha).filled(),
        ))?;
        root.draw(&Text::new(text, (x0, y0), style))?;
    }

    legend(&root, &groups, scenario, snap, legend_top, row_h)?;
    root.present()?;
    Ok(())
}

fn title(
    root: &DrawingArea<BitMapBackend, Shift>,
    scenario: &Scenario,
    result: &EpisodeResult,
    snap: &RoundSnapshot,
) -> DrawResult<()> {
    let centre = WIDTH as i32 / 2;
    root.draw(&Text::new(
        format!(
            "{} · seed {} · round {} (tick {})",
            result.case, result.seed, snap.assignment.round, snap.state.tick
        ),
        (centre, 8),
        ("sans-serif", TITLE_FONT)
            .into_font()
            .style(FontStyle::Bold)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    let ending = if result.captured_all {
        format!("all captured at iteration {}", result.iterations)
    } else {
        format!(
            "{} of {} captured by iteration {}",
            result.evaders_captured,
            snap.state.evaders.len(),
            result.iterations
        )
    };
    root.draw(&Text::new(
        format!(
            "scenario {}: {}×{}, {} pursuers, {} evaders; episode: {ending}",
            scenario.name,
            snap.state.width,
            snap.state.height,
            snap.state.pursuers.len(),
            snap.state.evaders.len()
        ),
        (centre, 33),
        ("sans-serif", SUBTITLE_FONT)
            .into_font()
            .color(&RGBColor(70, 70, 70))
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

/// The grid lines (every cell when cells are big enough to tell apart, every tenth darker),
/// the obstacles, the border and cell numbers every ten cells.
pub(crate) fn draw_grid(
    root: &DrawingArea<BitMapBackend, Shift>,
    board: &Board,
    scenario: &Scenario,
) -> DrawResult<()> {
    let (w, h) = (board.width as i32, board.height as i32);
    let minor = if board.cell >= 12.0 { 1 } else { 5 };
    let major = 10;
    let line = |k: i32| {
        if k % major == 0 {
            Some(GRID_MAJOR)
        } else if k % minor == 0 {
            Some(GRID_MINOR)
        } else {
            None
        }
    };
    // Minor lines first so that the major ones are never painted over.
    for pass in [GRID_MINOR, GRID_MAJOR] {
        for k in 0..=w {
            if line(k) == Some(pass) {
                let x = board.x(f64::from(k));
                root.draw(&PathElement::new(
                    vec![(x, board.top), (x, board.bottom())],
                    pass,
                ))?;
            }
        }
        for k in 0..=h {
            if line(k) == Some(pass) {
                let y = board.y(f64::from(k));
                root.draw(&PathElement::new(
                    vec![(board.left, y), (board.right(), y)],
                    pass,
                ))?;
            }
        }
    }
    let grid = WorldMachine::new(scenario).grid().clone();
    for c in grid.obstacle_cells() {
        root.draw(&Rectangle::new(
            board.cell_rect(c.x, c.y),
            OBSTACLE.filled(),
        ))?;
    }
    root.draw(&Rectangle::new(
        [(board.left, board.top), (board.right(), board.bottom())],
        GRID_MAJOR.stroke_width(1),
    ))?;
    let numbers = ("sans-serif", AXIS_FONT)
        .into_font()
        .color(&RGBColor(110, 110, 110));
    for k in (0..w).step_by(major as usize) {
        root.draw(&Text::new(
            k.to_string(),
            (board.x(f64::from(k) + 0.5), board.bottom() + 4),
            numbers.clone().pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
    }
    for k in (0..h).step_by(major as usize) {
        root.draw(&Text::new(
            k.to_string(),
            (board.left - 5, board.y(f64::from(k) + 0.5)),
            numbers.clone().pos(Pos::new(HPos::Right, VPos::Center)),
        ))?;
    }
    root.draw(&Text::new(
        "x →",
        (board.right(), board.bottom() + 4),
        numbers.clone().pos(Pos::new(HPos::Right, VPos::Top)),
    ))?;
    root.draw(&Text::new(
        "y ↓",
        (board.left - 5, board.bottom()),
        numbers.pos(Pos::new(HPos::Right, VPos::Bottom)),
    ))?;
    Ok(())
}

/// One entry per group (its colour, evaders and coalition size), then the grey and faded
/// markers, in two columns.
fn legend(
    root: &DrawingArea<BitMapBackend, Shift>,
    groups: &[Group],
    scenario: &Scenario,
    snap: &RoundSnapshot,
    top: i32,
    row_h: i32,
) -> DrawResult<()> {
    let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
    let column_w = (WIDTH as i32 - 2 * 40) / 2;
    let mut entries: Vec<(RGBColor, f64, String)> = groups
        .iter()
        .map(|g| {
            let evaders = if g.evaders.is_empty() {
                "no evader".to_string()
            } else {
                g.evaders
                    .iter()
                    .map(|e| format!("e{e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let members = match g.pursuers {
                1 => "1 pursuer".to_string(),
                n => format!("{n} pursuers"),
            };
            (
                g.colour,
                1.0,
                format!("group {}: {evaders} · {members}", g.id),
            )
        })
        .collect();
    let in_coalition: usize = snap
        .assignment
        .coalitions
        .iter()
        .map(|c| c.pursuer_ids.len())
        .sum();
    let loose = snap.state.pursuers.len().saturating_sub(in_coalition);
    entries.push((
        UNGROUPED,
        1.0,
        format!("grey: in no group ({loose} pursuers)"),
    ));
    entries.push((
        UNGROUPED,
        0.3,
        "faded: captured · digit: difficulty".to_string(),
    ));
    entries.push((
        WHITE,
        0.0,
        format!(
            "shading: payoff map (eq. 4, σ = {}) · box: its window",
            scenario.payoff.sigma
        ),
    ));
    debug_assert_eq!(entries.len(), groups.len() + LEGEND_NOTES);
    let rows = entries.len().div_ceil(2);
    let map_colour = groups.first().map_or(UNGROUPED, |g| g.colour);
    for (i, (colour, alpha, text)) in entries.into_iter().enumerate() {
        let (col, row) = ((i / rows) as i32, (i % rows) as i32);
        let x = 40 + col * column_w;
        let y = top + row * row_h + row_h / 2;
        if alpha == 0.0 {
            // The map's swatch: a falling shade inside its window's outline.
            for (k, share) in [1.0, 0.55, 0.2].into_iter().enumerate() {
                let x0 = x - 8 + 9 * k as i32;
                root.draw(&Rectangle::new(
                    [(x0, y - 7), (x0 + 9, y + 7)],
                    map_colour.mix(MAP_ALPHA * share).filled(),
                ))?;
            }
            root.draw(&Rectangle::new(
                [(x - 8, y - 7), (x + 19, y + 7)],
                map_colour.mix(0.7).stroke_width(1),
            ))?;
        } else {
            let r = 8;
            let diamond = vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)];
            root.draw(&Polygon::new(diamond.clone(), colour.mix(alpha).filled()))?;
            let mut ring = diamond;
            ring.push((x, y - r));
            root.draw(&PathElement::new(ring, OUTLINE.mix(alpha).stroke_width(2)))?;
            root.draw(&Circle::new((x + 17, y), 5, colour.mix(alpha).filled()))?;
        }
        root.draw(&Text::new(
            text,
            (x + 30, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Scenario {
        Scenario::load(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/small.toml"
        )))
        .unwrap()
    }

    #[test]
    fn a_recorded_round_is_the_one_asked_for_and_leaves_the_episode_alone() {
        let scenario = small();
        let (result, snap) = record(&scenario, 1).unwrap();
        assert_eq!(result, crate::run_episode(&scenario, None).unwrap().result);
        assert_eq!(snap.inquiry.round, 1);
        assert_eq!(snap.assignment.round, 1);
        assert_eq!(snap.state.tick, snap.inquiry.tick);
        assert_eq!(snap.assignment.tick, snap.inquiry.tick);
        assert!(!snap.maps.is_empty());
        assert!(snap.maps.iter().all(|m| m.round == 1));
    }

    #[test]
    fn a_round_past_the_end_names_how_many_there_were() {
        let scenario = small();
        let held = crate::run_episode(&scenario, None).unwrap().result.rounds;
        let err = record(&scenario, held).unwrap_err();
        assert!(
            matches!(err, GroupingError::NoSuchRound { asked, held: h } if asked == held && h == held),
            "{err}"
        );
    }
}
