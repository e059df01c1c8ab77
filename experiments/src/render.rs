//! `experiments render`: an episode as pictures, one frame per tick: the grid and its
//! obstacles, the pursuers in their coalition's colour, the evaders with their difficulty
//! (faded once captured), one group's payoff map (eq. 4) as shading, and the tick.
//!
//! Positions come from the trace (docs/TRACE.md), which may have been written by the
//! multi-process run. The trace does not hold the coalitions or the payoff maps, so they are
//! recomputed: the episode is re-run in process from its scenario, case and seed (the run is
//! deterministic) with an [`Observer`] that keeps every assignment and map the organizer
//! published, and the re-run must reach every position of the trace, or the render refuses
//! (a trace of another scenario would otherwise be drawn with made-up coalitions).

use crate::episode::{run_episode_observed, EpisodeError};
use crate::grouping::{
    draw_grid, ink_on, Board, AXIS_FONT, GROUP_COLOURS, MAP_ALPHA, OUTLINE, UNGROUPED,
};
use crate::network::{Observer, Role};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use pursuit_msgs::{CoalitionAssignment, Message, PayoffMap, WorldState};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use world::payoff_parts::{assemble, Added, Assembler};
use world::Scenario;

/// Why there is no picture. [`RenderError::is_bad_input`] tells the command line which are the
/// user's (exit status 2) and which are failures (1).
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("cannot read {path}: {why}")]
    Read { path: PathBuf, why: String },
    #[error("{path}:{line}: {why}")]
    BadTrace {
        path: PathBuf,
        line: usize,
        why: String,
    },
    #[error("{0}")]
    Scenario(String),
    #[error("the trace is not the episode of scenario `{scenario}` ({case}, seed {seed}): {why}; pass the scenario it was run with (--scenario)")]
    Mismatch {
        scenario: String,
        case: String,
        seed: u64,
        why: String,
    },
    #[error("{0}")]
    BadRequest(String),
    #[error("re-running the episode: {0}")]
    Episode(#[from] EpisodeError),
    #[error("drawing: {0}")]
    Draw(String),
    #[error("cannot write {path}: {why}")]
    Write { path: PathBuf, why: String },
}

impl RenderError {
    /// Bad input (a missing or malformed trace, a wrong scenario, a tick the trace does not
    /// hold) rather than a failure of the program.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::Read { .. }
                | Self::BadTrace { .. }
                | Self::Scenario(_)
                | Self::Mismatch { .. }
                | Self::BadRequest(_)
        )
    }
}

fn draw_error(e: impl std::fmt::Display) -> RenderError {
    RenderError::Draw(e.to_string())
}

/// Line 1 of a trace. Unknown keys are allowed, so that a trace that grows stays readable.
#[derive(Debug, Clone, Deserialize)]
pub struct TraceHeader {
    #[serde(rename = "type")]
    pub kind: String,
    pub scenario: String,
    pub case: String,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    pub obstacles: Vec<[i32; 2]>,
    pub pursuers: u32,
    pub evaders: Vec<TraceEvaderInfo>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct TraceEvaderInfo {
    pub id: u32,
    pub difficulty: u32,
}

/// One tick of a trace: the state after the moves of the previous tick.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TraceTick {
    pub tick: u64,
    pub pursuers: Vec<TracePursuer>,
    pub evaders: Vec<TraceEvader>,
    #[serde(default)]
    pub captured: Vec<u32>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TracePursuer {
    pub id: u32,
    pub cell: [i32; 2],
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TraceEvader {
    pub id: u32,
    pub cell: [i32; 2],
    pub captured: bool,
}

/// A whole trace file.
#[derive(Debug, Clone)]
pub struct Trace {
    pub header: TraceHeader,
    pub ticks: Vec<TraceTick>,
}

impl Trace {
    /// Reads and checks a trace: a header, then ticks 0, 1, 2, ... with every agent of the
    /// header in id order. Errors name the file and line.
    pub fn read(path: &Path) -> Result<Self, RenderError> {
        let file = std::fs::File::open(path).map_err(|e| RenderError::Read {
            path: path.to_path_buf(),
            why: e.to_string(),
        })?;
        let bad = |line: usize, why: String| RenderError::BadTrace {
            path: path.to_path_buf(),
            line,
            why,
        };
        let mut lines = std::io::BufReader::new(file).lines().enumerate();
        let mut next = || -> Result<Option<(usize, String)>, RenderError> {
            for (i, l) in lines.by_ref() {
                let l = l.map_err(|e| bad(i + 1, e.to_string()))?;
                if !l.trim().is_empty() {
                    return Ok(Some((i + 1, l)));
                }
            }
            Ok(None)
        };
        let Some((n, first)) = next()? else {
            return Err(bad(1, "empty file, expected the episode header".into()));
        };
        let header: TraceHeader = serde_json::from_str(&first)
            .map_err(|e| bad(n, format!("not an episode header: {e}")))?;
        if header.kind != "episode" {
            return Err(bad(
                n,
                format!("type is `{}`, expected `episode`", header.kind),
            ));
        }
        let mut ticks = Vec::new();
        while let Some((n, line)) = next()? {
            let t: TraceTick =
                serde_json::from_str(&line).map_err(|e| bad(n, format!("not a tick line: {e}")))?;
            if t.tick != ticks.len() as u64 {
                return Err(bad(
                    n,
                    format!("tick {}, expected tick {}", t.tick, ticks.len()),
                ));
            }
            let pursuers_in_order = t.pursuers.len() == header.pursuers as usize
                && t.pursuers.iter().enumerate().all(|(i, p)| p.id == i as u32);
            let evaders_in_order = t.evaders.len() == header.evaders.len()
                && t.evaders.iter().enumerate().all(|(i, e)| e.id == i as u32);
            if !pursuers_in_order || !evaders_in_order {
                return Err(bad(
                    n,
                    format!(
                        "expected pursuers 0..{} and evaders 0..{} in id order",
                        header.pursuers,
                        header.evaders.len()
                    ),
                ));
            }
            ticks.push(t);
        }
        if ticks.is_empty() {
            return Err(bad(n + 1, "no tick line after the header".into()));
        }
        Ok(Self { header, ticks })
    }

    /// The last tick (the result's `iterations`).
    pub fn last_tick(&self) -> u64 {
        self.ticks.len() as u64 - 1
    }
}

/// The scenario the trace was run with: `path`, or else `scenarios/<name>.toml` under the
/// current directory, or the built-in paper setup for `paper`; with the trace's case and seed.
pub fn scenario_of(trace: &Trace, path: Option<&Path>) -> Result<Scenario, RenderError> {
    let h = &trace.header;
    let default = PathBuf::from("scenarios").join(format!("{}.toml", h.scenario));
    let path = match path {
        Some(p) => Some(p.to_path_buf()),
        None if default.is_file() => Some(default),
        None if h.scenario == "paper" => None,
        None => {
            return Err(RenderError::Scenario(format!(
                "the trace's scenario `{}` is not {}; pass its file with --scenario",
                h.scenario,
                default.display()
            )))
        }
    };
    Scenario::resolve(path.as_deref(), Some(&h.case), Some(h.seed)).map_err(RenderError::Scenario)
}

/// One coalition round as the organizer published it.
#[derive(Debug, Clone)]
pub struct Round {
    pub assignment: CoalitionAssignment,
    /// One per group, whole (assembled from its parts), in the order published.
    pub maps: Vec<PayoffMap>,
}

/// Keeps every state and every round of an episode, and which round was in force at each tick.
#[derive(Debug, Default)]
pub struct Film {
    pub states: Vec<WorldState>,
    pub rounds: Vec<Round>,
    /// Per state: the index in `rounds` of the latest round formed at or before its tick.
    pub round_at: Vec<Option<usize>>,
    /// The parts of maps not yet whole.
    parts: Assembler,
}

impl Observer for Film {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        match message {
            // The final state goes out a few times; a frame each tick.
            Message::WorldState(state)
                if self.states.last().is_none_or(|s| s.tick != state.tick) =>
            {
                self.states.push(state.clone());
                self.round_at.push(self.rounds.len().checked_sub(1));
            }
            // A round is formed on the state of its tick, and its pursuers move by it at that
            // very tick: the frame of that tick shows the new coalitions.
            Message::Assignment(a) => {
                self.rounds.push(Round {
                    assignment: a.clone(),
                    maps: Vec::new(),
                });
                if let Some(r) = self.round_at.last_mut() {
                    *r = Some(self.rounds.len() - 1);
                }
            }
            Message::PayoffMap(m) => {
                let Ok(Added::Complete(parts)) = self.parts.add(&Arc::new(m.clone())) else {
                    return;
                };
                if let Some(r) = self
                    .rounds
                    .iter_mut()
                    .rev()
                    .find(|r| r.assignment.round == m.round)
                {
                    r.maps.push(assemble(&parts));
                }
            }
            _ => {}
        }
    }
}

/// Re-runs the trace's episode and checks that it went through every position of the trace.
pub fn film(trace: &Trace, scenario: &Scenario) -> Result<Film, RenderError> {
    let mut film = Film::default();
    run_episode_observed(scenario, None, None, Some(&mut film))?;
    let h = &trace.header;
    let mismatch = |why: String| RenderError::Mismatch {
        scenario: scenario.name.clone(),
        case: h.case.clone(),
        seed: h.seed,
        why,
    };
    if film.states.len() != trace.ticks.len() {
        return Err(mismatch(format!(
            "it ends at tick {}, the trace at tick {}",
            film.states.len().saturating_sub(1),
            trace.last_tick()
        )));
    }
    for (state, t) in film.states.iter().zip(&trace.ticks) {
        let same = state.width == h.width
            && state.height == h.height
            && state.pursuers.len() == t.pursuers.len()
            && state.evaders.len() == t.evaders.len()
            && state
                .pursuers
                .iter()
                .zip(&t.pursuers)
                .all(|(a, b)| [a.cell.x, a.cell.y] == b.cell)
            && state
                .evaders
                .iter()
                .zip(&t.evaders)
                .all(|(a, b)| [a.cell.x, a.cell.y] == b.cell && a.captured == b.captured);
        if !same {
            return Err(mismatch(format!("its agents differ at tick {}", t.tick)));
        }
    }
    Ok(film)
}

/// What to draw and how.
#[derive(Debug, Clone, Default)]
pub struct Style {
    /// Whose group's payoff map is shaded: the group of this evader while it is free. `None`:
    /// the group with the most free evaders.
    pub map_of_evader: Option<u32>,
}

/// Frame width in pixels: readable where a README shows it (about 700–900 px).
const WIDTH: u32 = 720;
const MARGIN: i32 = 12;
const AXIS: i32 = 24;
const TITLE_H: i32 = 56;
const LEGEND_ROW_H: i32 = 21;
const LEGEND_COLUMNS: usize = 3;
const TITLE_FONT: u32 = 19;
const SUBTITLE_FONT: u32 = 14;
const LEGEND_FONT: u32 = 13;
/// The payoff shading takes this many steps from 0 to the map's peak: a GIF has 256 colours,
/// and a few distinct shades read as well as a continuous ramp.
const MAP_LEVELS: f64 = 12.0;

/// Everything the frames share, fixed for the episode so that consecutive frames differ only
/// where something moved (which keeps the GIF small).
pub struct Reel<'a> {
    trace: &'a Trace,
    film: &'a Film,
    scenario: &'a Scenario,
    style: Style,
    board: Board,
    legend_rows: i32,
    height: u32,
}

impl<'a> Reel<'a> {
    pub fn new(trace: &'a Trace, film: &'a Film, scenario: &'a Scenario, style: Style) -> Self {
        let (w, h) = (trace.header.width, trace.header.height);
        let side = WIDTH as i32 - 2 * MARGIN - AXIS;
        let board = Board {
            left: MARGIN + AXIS,
            top: TITLE_H,
            cell: f64::from(side) / f64::from(w.max(h)),
            width: w,
            height: h,
        };
        // The legend lists the coalitions of a round; its height is the largest round's, so
        // that every frame has the same size.
        let most = film
            .rounds
            .iter()
            .map(|r| r.assignment.coalitions.len())
            .max()
            .unwrap_or(0)
            .max(1);
        let legend_rows = most.div_ceil(LEGEND_COLUMNS) as i32 + 2;
        let height = (board.bottom() + AXIS + legend_rows * LEGEND_ROW_H + MARGIN) as u32;
        Self {
            trace,
            film,
            scenario,
            style,
            board,
            legend_rows,
            height,
        }
    }

    pub fn size(&self) -> (u32, u32) {
        (WIDTH, self.height)
    }

    pub fn frames(&self) -> usize {
        self.trace.ticks.len()
    }

    /// The colour of a coalition: that of its lowest-numbered evader, so a group keeps its
    /// colour from round to round while its evaders stay together (group ids are renumbered
    /// every round); grey for a coalition without evaders.
    fn colour_of_evaders(ids: &[u32]) -> RGBColor {
        ids.iter().min().map_or(UNGROUPED, |e| {
            GROUP_COLOURS[*e as usize % GROUP_COLOURS.len()]
        })
    }

    /// Draws frame `i` (tick `i`) into `area`, whose size is [`Self::size`].
    pub fn draw(
        &self,
        area: &DrawingArea<BitMapBackend, Shift>,
        i: usize,
    ) -> Result<(), RenderError> {
        let tick = &self.trace.ticks[i];
        let round = self.film.round_at[i].map(|r| &self.film.rounds[r]);
        let board = self.board;
        area.fill(&WHITE).map_err(draw_error)?;
        draw_grid(area, &board, self.scenario).map_err(draw_error)?;

        // Colours of this tick: per pursuer (its coalition's) and per evader (its group's).
        let mut pursuer_colour: BTreeMap<u32, RGBColor> = BTreeMap::new();
        let mut evader_colour: BTreeMap<u32, RGBColor> = BTreeMap::new();
        if let Some(r) = round {
            for c in &r.assignment.coalitions {
                let colour = Self::colour_of_evaders(&c.evader_ids);
                for p in &c.pursuer_ids {
                    pursuer_colour.insert(*p, colour);
                }
                for e in &c.evader_ids {
                    evader_colour.insert(*e, colour);
                }
            }
        }

        let shown = round.and_then(|r| self.shown_map(r, tick));
        if let Some((map, colour)) = shown {
            self.draw_map(area, map, colour)?;
        }

        let difficulty: BTreeMap<u32, u32> = self
            .trace
            .header
            .evaders
            .iter()
            .map(|e| (e.id, e.difficulty))
            .collect();
        let cell = board.cell;
        let evader_r = (cell * 1.3).clamp(7.0, 15.0).round() as i32;
        let digit = ("sans-serif", (evader_r as u32 + 3).min(17))
            .into_font()
            .style(FontStyle::Bold);
        let draw_evader = |e: &TraceEvader| -> Result<(), RenderError> {
            let colour = evader_colour.get(&e.id).copied().unwrap_or(UNGROUPED);
            let alpha = if e.captured { 0.25 } else { 1.0 };
            let (cx, cy) = board.centre(e.cell[0], e.cell[1]);
            let r = evader_r;
            let diamond = vec![(cx, cy - r), (cx + r, cy), (cx, cy + r), (cx - r, cy)];
            area.draw(&Polygon::new(diamond.clone(), colour.mix(alpha).filled()))
                .map_err(draw_error)?;
            let mut ring = diamond;
            ring.push((cx, cy - r));
            area.draw(&PathElement::new(ring, OUTLINE.mix(alpha).stroke_width(2)))
                .map_err(draw_error)?;
            let ink = if e.captured {
                OUTLINE.mix(0.45)
            } else {
                ink_on(colour).mix(1.0)
            };
            let d = difficulty.get(&e.id).copied().unwrap_or(0);
            area.draw(&Text::new(
                d.to_string(),
                (cx, cy + 1),
                digit
                    .clone()
                    .color(&ink)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))
            .map_err(draw_error)?;
            Ok(())
        };
        // Captured evaders under the pursuers that stand around them, free ones on top.
        for e in tick.evaders.iter().filter(|e| e.captured) {
            draw_evader(e)?;
        }
        let pursuer_r = (cell * 0.6).clamp(4.0, 9.0).round() as i32;
        for p in &tick.pursuers {
            let colour = pursuer_colour.get(&p.id).copied().unwrap_or(UNGROUPED);
            let at = board.centre(p.cell[0], p.cell[1]);
            area.draw(&Circle::new(at, pursuer_r, colour.filled()))
                .map_err(draw_error)?;
            area.draw(&Circle::new(
                at,
                pursuer_r,
                OUTLINE.mix(0.7).stroke_width(1),
            ))
            .map_err(draw_error)?;
        }
        for e in tick.evaders.iter().filter(|e| !e.captured) {
            draw_evader(e)?;
        }
        self.draw_evader_ids(area, tick, evader_r)?;
        self.draw_title(area, i, round)?;
        self.draw_legend(area, round, shown.map(|(m, c)| (m, c, tick)))?;
        Ok(())
    }

    /// The map to shade at this tick and its colour: that of the chosen evader's group while
    /// it is free, or else of the group with the most free evaders (the lowest-numbered evader
    /// breaks ties), whose map shows best how eq. 4 joins several evaders into one pull.
    fn shown_map(&self, round: &'a Round, tick: &TraceTick) -> Option<(&'a PayoffMap, RGBColor)> {
        let free = |e: &u32| tick.evaders.iter().any(|t| t.id == *e && !t.captured);
        let mut candidates: Vec<_> = round
            .assignment
            .coalitions
            .iter()
            .filter(|c| match self.style.map_of_evader {
                Some(e) => c.evader_ids.contains(&e) && free(&e),
                None => c.evader_ids.iter().any(free),
            })
            .collect();
        candidates.sort_by_key(|c| {
            let n = c.evader_ids.iter().filter(|e| free(e)).count();
            (std::cmp::Reverse(n), c.evader_ids.iter().min().copied())
        });
        candidates.into_iter().find_map(|c| {
            round
                .maps
                .iter()
                .find(|m| m.group_id == c.group_id)
                .map(|m| (m, Self::colour_of_evaders(&c.evader_ids)))
        })
    }

    fn draw_map(
        &self,
        area: &DrawingArea<BitMapBackend, Shift>,
        m: &PayoffMap,
        colour: RGBColor,
    ) -> Result<(), RenderError> {
        let peak = m.values.iter().copied().fold(0.0f32, f32::max);
        if peak <= 0.0 || m.width == 0 {
            return Ok(());
        }
        for (i, v) in m.values.iter().enumerate() {
            let level = (f64::from(*v / peak) * MAP_LEVELS).round() / MAP_LEVELS;
            if level <= 0.0 {
                continue;
            }
            let col = (i % m.width as usize) as i32;
            let row = (i / m.width as usize) as i32;
            area.draw(&Rectangle::new(
                self.board.cell_rect(m.origin_x + col, m.origin_y + row),
                colour.mix(MAP_ALPHA * level).filled(),
            ))
            .map_err(draw_error)?;
        }
        let [(x0, y0), _] = self.board.cell_rect(m.origin_x, m.origin_y);
        let [_, (x1, y1)] = self.board.cell_rect(
            m.origin_x + m.width as i32 - 1,
            m.origin_y + m.height as i32 - 1,
        );
        area.draw(&Rectangle::new(
            [(x0, y0), (x1, y1)],
            colour.mix(0.8).stroke_width(1),
        ))
        .map_err(draw_error)
    }

    /// Each evader's id beside its marker on a white backing, mirrored near the right and top
    /// edges so that it stays on the board.
    fn draw_evader_ids(
        &self,
        area: &DrawingArea<BitMapBackend, Shift>,
        tick: &TraceTick,
        evader_r: i32,
    ) -> Result<(), RenderError> {
        let board = self.board;
        let label = ("sans-serif", AXIS_FONT).into_font();
        for e in &tick.evaders {
            let text = format!("e{}", e.id);
            let alpha = if e.captured { 0.4 } else { 1.0 };
            let style = label
                .clone()
                .color(&OUTLINE.mix(alpha))
                .pos(Pos::new(HPos::Left, VPos::Top));
            let (tw, th) = area.estimate_text_size(&text, &style).map_err(draw_error)?;
            let (tw, th) = (tw as i32, th as i32);
            let (cx, cy) = board.centre(e.cell[0], e.cell[1]);
            let off = evader_r * 2 / 3 + 2;
            let x0 = if cx + off + tw < board.right() {
                cx + off
            } else {
                cx - off - tw
            };
            let y0 = if cy - off - th > board.top {
                cy - off - th
            } else {
                cy + off
            };
            area.draw(&Rectangle::new(
                [(x0 - 1, y0), (x0 + tw + 1, y0 + th)],
                WHITE.mix(0.75 * alpha).filled(),
            ))
            .map_err(draw_error)?;
            area.draw(&Text::new(text, (x0, y0), style))
                .map_err(draw_error)?;
        }
        Ok(())
    }

    fn draw_title(
        &self,
        area: &DrawingArea<BitMapBackend, Shift>,
        i: usize,
        round: Option<&Round>,
    ) -> Result<(), RenderError> {
        let h = &self.trace.header;
        let tick = &self.trace.ticks[i];
        let centre = WIDTH as i32 / 2;
        area.draw(&Text::new(
            format!(
                "{} · seed {} · tick {} of {}",
                h.case,
                h.seed,
                tick.tick,
                self.trace.last_tick()
            ),
            (centre, 8),
            ("sans-serif", TITLE_FONT)
                .into_font()
                .style(FontStyle::Bold)
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_error)?;
        let captured = tick.evaders.iter().filter(|e| e.captured).count();
        let round = round.map_or("no round yet".to_string(), |r| {
            format!("round {} (tick {})", r.assignment.round, r.assignment.tick)
        });
        area.draw(&Text::new(
            format!(
                "scenario {}: {}×{}, {} pursuers · {round} · {captured} of {} evaders captured",
                h.scenario,
                h.width,
                h.height,
                h.pursuers,
                h.evaders.len()
            ),
            (centre, 32),
            ("sans-serif", SUBTITLE_FONT)
                .into_font()
                .color(&RGBColor(70, 70, 70))
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_error)?;
        Ok(())
    }

    /// The coalitions of the round in three columns (colour, evaders, size), then what the
    /// marks mean and whose map is shaded.
    fn draw_legend(
        &self,
        area: &DrawingArea<BitMapBackend, Shift>,
        round: Option<&Round>,
        shown: Option<(&PayoffMap, RGBColor, &TraceTick)>,
    ) -> Result<(), RenderError> {
        let top = self.board.bottom() + AXIS;
        let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
        let column_w = (WIDTH as i32 - 2 * MARGIN) / LEGEND_COLUMNS as i32;
        let mut entries: Vec<(RGBColor, String)> = Vec::new();
        if let Some(r) = round {
            let mut coalitions: Vec<_> = r.assignment.coalitions.iter().collect();
            coalitions.sort_by_key(|c| c.evader_ids.iter().min().copied().unwrap_or(u32::MAX));
            for c in coalitions {
                let mut evaders = c.evader_ids.clone();
                evaders.sort_unstable();
                let names = if evaders.is_empty() {
                    "no evader".to_string()
                } else {
                    evaders
                        .iter()
                        .map(|e| format!("e{e}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                entries.push((
                    Self::colour_of_evaders(&c.evader_ids),
                    format!("{names} · {} pursuers", c.pursuer_ids.len()),
                ));
            }
        }
        for (k, (colour, text)) in entries.iter().enumerate() {
            let (col, row) = ((k % LEGEND_COLUMNS) as i32, (k / LEGEND_COLUMNS) as i32);
            let x = MARGIN + 10 + col * column_w;
            let y = top + row * LEGEND_ROW_H + LEGEND_ROW_H / 2;
            area.draw(&Circle::new((x, y), 6, colour.filled()))
                .map_err(draw_error)?;
            area.draw(&Text::new(
                text.as_str(),
                (x + 12, y),
                font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(draw_error)?;
        }
        let notes_y = top + (self.legend_rows - 2) * LEGEND_ROW_H + LEGEND_ROW_H / 2;
        let small = ("sans-serif", LEGEND_FONT)
            .into_font()
            .color(&RGBColor(60, 60, 60));
        area.draw(&Text::new(
            "● pursuer, in its coalition's colour (grey: none) · ◆ evader: digit = difficulty, faded = captured",
            (MARGIN + 4, notes_y),
            small.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_error)?;
        let map_note = match shown {
            Some((m, _, tick)) => {
                let free_in_group: Vec<String> = round
                    .and_then(|r| {
                        r.assignment
                            .coalitions
                            .iter()
                            .find(|c| c.group_id == m.group_id)
                    })
                    .map(|c| {
                        let mut ids: Vec<u32> = c
                            .evader_ids
                            .iter()
                            .copied()
                            .filter(|e| tick.evaders.iter().any(|t| t.id == *e && !t.captured))
                            .collect();
                        ids.sort_unstable();
                        ids.iter().map(|e| format!("e{e}")).collect()
                    })
                    .unwrap_or_default();
                format!(
                    "shading: payoff map (eq. 4, σ = {}) of the group of {}, from 0 to its peak; box: its window",
                    self.scenario.payoff.sigma,
                    free_in_group.join(" ")
                )
            }
            None => "shading: no payoff map this tick".to_string(),
        };
        area.draw(&Text::new(
            map_note,
            (MARGIN + 4, notes_y + LEGEND_ROW_H),
            small.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_error)?;
        Ok(())
    }

    /// Frame `i` as packed RGB (3 bytes a pixel, rows top to bottom).
    pub fn rgb(&self, i: usize) -> Result<Vec<u8>, RenderError> {
        let (w, h) = self.size();
        let mut buffer = vec![255u8; (w * h * 3) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            self.draw(&area, i)?;
            area.present().map_err(draw_error)?;
        }
        Ok(buffer)
    }

    /// Ticks `ticks` side by side (at most `columns` a row) in one PNG.
    pub fn png(&self, path: &Path, ticks: &[u64], columns: usize) -> Result<(), RenderError> {
        for t in ticks {
            if *t > self.trace.last_tick() {
                return Err(RenderError::BadRequest(format!(
                    "--ticks {t}: the trace ends at tick {}",
                    self.trace.last_tick()
                )));
            }
        }
        if ticks.is_empty() {
            return Err(RenderError::BadRequest("--ticks lists no tick".into()));
        }
        let columns = columns.clamp(1, ticks.len());
        let rows = ticks.len().div_ceil(columns);
        let (w, h) = self.size();
        let root =
            BitMapBackend::new(path, (w * columns as u32, h * rows as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        let panels = root.split_evenly((rows, columns));
        for (panel, t) in panels.iter().zip(ticks) {
            self.draw(panel, *t as usize)?;
        }
        root.present().map_err(|e| RenderError::Write {
            path: path.to_path_buf(),
            why: e.to_string(),
        })
    }

    /// Every `every`-th tick (and always the last) as an animated GIF, `delay_ms` a frame and
    /// the last frame held for two seconds.
    pub fn gif(&self, out: &mut dyn Write, every: usize, delay_ms: u32) -> Result<(), RenderError> {
        let last = self.frames() - 1;
        let mut picks: Vec<usize> = (0..=last).step_by(every.max(1)).collect();
        if picks.last() != Some(&last) {
            picks.push(last);
        }
        let frames = picks
            .iter()
            .map(|&i| self.rgb(i))
            .collect::<Result<Vec<_>, _>>()?;
        let centis = (delay_ms / 10).clamp(2, u32::from(u16::MAX)) as u16;
        let mut delays = vec![centis; frames.len()];
        if let Some(d) = delays.last_mut() {
            *d = (*d).max(200);
        }
        let (w, h) = self.size();
        crate::animation::encode(out, w, h, &frames, &delays).map_err(draw_error)
    }
}

/// The ticks `--ticks` names: a comma-separated list, or by default four spread evenly from
/// the first to the last.
pub fn parse_ticks(spec: Option<&str>, last: u64) -> Result<Vec<u64>, RenderError> {
    match spec {
        None => {
            let mut t: Vec<u64> = (0..4).map(|k| last * k / 3).collect();
            t.dedup();
            Ok(t)
        }
        Some(s) => s
            .split(',')
            .map(|p| {
                let p = p.trim();
                if p == "last" {
                    return Ok(last);
                }
                p.parse::<u64>().map_err(|_| {
                    RenderError::BadRequest(format!(
                        "--ticks {s}: `{p}` is not a tick (a number or `last`)"
                    ))
                })
            })
            .collect(),
    }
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

    fn trace_of(scenario: &Scenario) -> (tempdir::Dir, PathBuf) {
        let dir = tempdir::Dir::new();
        let path = dir.path().join("t.jsonl");
        let mut f = std::fs::File::create(&path).unwrap();
        crate::run_episode(scenario, Some(&mut f)).unwrap();
        (dir, path)
    }

    /// A directory removed on drop, without another dependency.
    mod tempdir {
        pub struct Dir(std::path::PathBuf);
        impl Dir {
            pub fn new() -> Self {
                use std::sync::atomic::{AtomicU32, Ordering};
                static N: AtomicU32 = AtomicU32::new(0);
                let p = std::env::temp_dir().join(format!(
                    "render-test-{}-{}",
                    std::process::id(),
                    N.fetch_add(1, Ordering::Relaxed)
                ));
                std::fs::create_dir_all(&p).unwrap();
                Self(p)
            }
            pub fn path(&self) -> &std::path::Path {
                &self.0
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    #[test]
    fn the_film_matches_the_trace_and_has_a_round_at_every_tick() {
        let scenario = small();
        let (_dir, path) = trace_of(&scenario);
        let trace = Trace::read(&path).unwrap();
        let film = film(&trace, &scenario).unwrap();
        assert_eq!(film.states.len(), trace.ticks.len());
        // Round 0 opens at tick 0, so every frame has coalitions and every round has maps.
        assert!(film.round_at.iter().all(Option::is_some));
        assert!(film.rounds.iter().all(|r| !r.maps.is_empty()));
        let rounds = crate::run_episode(&scenario, None).unwrap().result.rounds;
        assert_eq!(film.rounds.len() as u32, rounds);
    }

    #[test]
    fn a_trace_of_another_seed_is_refused() {
        let scenario = small();
        let (_dir, path) = trace_of(&scenario);
        let trace = Trace::read(&path).unwrap();
        let mut other = scenario.clone();
        other.seed += 1;
        let err = film(&trace, &other).unwrap_err();
        assert!(matches!(err, RenderError::Mismatch { .. }), "{err}");
        assert!(err.is_bad_input());
    }

    #[test]
    fn bad_traces_name_their_line() {
        let dir = tempdir::Dir::new();
        let path = dir.path().join("bad.jsonl");
        std::fs::write(&path, "{\"type\":\"episode\"}\n").unwrap();
        let err = Trace::read(&path).unwrap_err();
        assert!(err.to_string().contains("bad.jsonl:1:"), "{err}");
        let scenario = small();
        let (_d, good) = trace_of(&scenario);
        let text = std::fs::read_to_string(&good).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines.remove(2);
        std::fs::write(&path, lines.join("\n")).unwrap();
        let err = Trace::read(&path).unwrap_err();
        assert!(
            err.to_string().contains(":3: tick 2, expected tick 1"),
            "{err}"
        );
        let missing = Trace::read(&dir.path().join("none.jsonl")).unwrap_err();
        assert!(missing.is_bad_input() && missing.to_string().starts_with("cannot read"));
    }

    #[test]
    fn frames_have_one_size_and_differ_where_agents_move() {
        let scenario = small();
        let (_dir, path) = trace_of(&scenario);
        let trace = Trace::read(&path).unwrap();
        let film = film(&trace, &scenario).unwrap();
        let reel = Reel::new(&trace, &film, &scenario, Style::default());
        let (w, h) = reel.size();
        let a = reel.rgb(0).unwrap();
        let b = reel.rgb(1).unwrap();
        assert_eq!(a.len(), (w * h * 3) as usize);
        assert_ne!(a, b);
        let mut gif = Vec::new();
        reel.gif(&mut gif, 1, 100).unwrap();
        assert_eq!(&gif[..6], b"GIF89a");
    }

    #[test]
    fn ticks_default_to_four_and_refuse_words() {
        assert_eq!(parse_ticks(None, 30).unwrap(), vec![0, 10, 20, 30]);
        assert_eq!(parse_ticks(None, 0).unwrap(), vec![0]);
        assert_eq!(parse_ticks(Some("0, 5,last"), 9).unwrap(), vec![0, 5, 9]);
        assert!(parse_ticks(Some("x"), 9).unwrap_err().is_bad_input());
    }
}
