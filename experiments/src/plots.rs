//! PNG figures in the spirit of the paper's Fig. 5–8, drawn from a finished report.

use crate::paper::{CaseReport, PaperReport};
use crate::sweep::SweepReport;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// The y axis of the capture-time charts (cases or sweep points on x, labelled by the chart):
/// iterations, light horizontal lines only.
fn iterations_axis<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .max_light_lines(1)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .y_desc("iterations to capture all evaders")
        .label_style(("sans-serif", LABEL_FONT))
        .axis_desc_style(("sans-serif", LABEL_FONT))
        .draw()
}

const OURS: RGBColor = RGBColor(31, 119, 180);
const PAPER: RGBColor = RGBColor(255, 127, 14);
/// The paper's bars in the at-a-glance figures: a light fill under a full-colour outline, so
/// they read as "reference" beside the solid bars of this implementation, in colour or grey.
const PAPER_LIGHT: RGBColor = RGBColor(255, 214, 170);

/// Sizes for figures meant to be read at about 800 px wide.
const WIDE: (u32, u32) = (800, 520);
const TITLE_FONT: u32 = 22;
const LABEL_FONT: u32 = 16;
const VALUE_FONT: u32 = 14;

/// Writes every figure into `dir` and returns their paths.
pub fn write_all(report: &PaperReport, dir: &Path) -> DrawResult<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let all: Vec<&CaseReport> = report.cases.iter().collect();
    let p = dir.join("capture_time_vs_paper.png");
    let scenario = report.config["scenario"]["name"]
        .as_str()
        .unwrap_or("scenario");
    capture_vs_paper(&p, &all, scenario)?;
    written.push(p);
    let p = dir.join("fig5_capture_time.png");
    bars(
        &p,
        "Average capturing time (iterations)",
        &all,
        |c| c.mean_iterations,
        |c| Some(c.paper_iterations),
    )?;
    written.push(p);
    let flex: Vec<&CaseReport> = all
        .iter()
        .copied()
        .filter(|c| c.paper_flexibility.is_some())
        .collect();
    if !flex.is_empty() {
        let p = dir.join("fig6_flexibility.png");
        per_episode(
            &p,
            "Flexibility degree per episode (a pursuer changed its target)",
            &flex,
        )?;
        written.push(p);
    }
    let p = dir.join("fig7_reward.png");
    rewards(&p, &flex_or_all(&flex, &all))?;
    written.push(p);
    let clustering: Vec<&CaseReport> = all
        .iter()
        .copied()
        .filter(|c| ["SOFM+AGRMF", "KMEANS+AGRMF", "DBSCAN+AGRMF"].contains(&c.case.as_str()))
        .collect();
    if !clustering.is_empty() {
        let p = dir.join("fig8_clustering.png");
        bars(
            &p,
            "Capture time by evader clustering (iterations)",
            &clustering,
            |c| c.mean_iterations,
            |c| Some(c.paper_iterations),
        )?;
        written.push(p);
    }
    Ok(written)
}

fn flex_or_all<'a>(flex: &[&'a CaseReport], all: &[&'a CaseReport]) -> Vec<&'a CaseReport> {
    if flex.is_empty() {
        all.to_vec()
    } else {
        flex.to_vec()
    }
}

fn bars(
    path: &Path,
    title: &str,
    cases: &[&CaseReport],
    ours: impl Fn(&CaseReport) -> f64,
    paper: impl Fn(&CaseReport) -> Option<f64>,
) -> DrawResult<()> {
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let top = cases
        .iter()
        .map(|c| ours(c).max(paper(c).unwrap_or(0.0)))
        .fold(1.0, f64::max)
        * 1.15;
    let n = cases.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n, 0.0..top)?;
    let names: Vec<String> = cases.iter().map(|c| c.case.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(cases.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && i < names.len() {
                names[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc("iterations")
        .draw()?;
    for (i, c) in cases.iter().enumerate() {
        let x = i as f64;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x + 0.15, 0.0), (x + 0.48, ours(c))],
            OURS.filled(),
        )))?;
        if let Some(p) = paper(c) {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x + 0.52, 0.0), (x + 0.85, p)],
                PAPER.filled(),
            )))?;
        }
    }
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (0.0, 0.0)],
            OURS.filled(),
        )))?
        .label("this implementation")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], OURS.filled()));
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (0.0, 0.0)],
            PAPER.filled(),
        )))?
        .label("paper")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], PAPER.filled()));
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

fn per_episode(path: &Path, title: &str, cases: &[&CaseReport]) -> DrawResult<()> {
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = cases
        .iter()
        .map(|c| c.episodes_detail.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let top = cases
        .iter()
        .flat_map(|c| c.episodes_detail.iter().map(|e| e.flexibility_retargets))
        .max()
        .unwrap_or(1)
        .max(1) as f64
        * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0..n, 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc("reorganizations")
        .draw()?;
    for (k, c) in cases.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                c.episodes_detail
                    .iter()
                    .enumerate()
                    .map(|(i, e)| (i, f64::from(e.flexibility_retargets))),
                color,
            ))?
            .label(format!(
                "{} (mean {:.2}; paper {:.2})",
                c.case,
                c.mean_flexibility_retargets,
                c.paper_flexibility.unwrap_or(f64::NAN)
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

fn rewards(path: &Path, cases: &[&CaseReport]) -> DrawResult<()> {
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let last = cases
        .iter()
        .flat_map(|c| c.reward_curve.last().map(|(t, _)| *t))
        .max()
        .unwrap_or(1)
        .max(1);
    let top = cases
        .iter()
        .flat_map(|c| c.reward_curve.iter().map(|(_, r)| *r))
        .fold(1.0, f64::max)
        * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption("Development of reward", ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0..last, 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .y_desc("cumulative reward (mean over episodes)")
        .draw()?;
    for (k, c) in cases.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(c.reward_curve.iter().copied(), color))?
            .label(c.case.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Writes `labels[i]` centred under x = i + 0.5 of a chart whose x axis is `0.0..n`. Drawn on
/// the root area from the chart's own pixel mapping, so a long case name is never dropped or
/// shifted by the mesh's choice of tick positions.
fn slot_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    labels: &[String],
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    let style = ("sans-serif", LABEL_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    let y0 = chart.y_range().start;
    for (i, label) in labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, y0));
        root.draw(&Text::new(label.clone(), (px, py + 8), style.clone()))?;
    }
    Ok(())
}

/// A vertical 95% CI whisker with caps at x, in data coordinates.
fn whisker(x: f64, half_cap: f64, lo: f64, hi: f64) -> Vec<PathElement<(f64, f64)>> {
    let style = ShapeStyle::from(&BLACK).stroke_width(2);
    vec![
        PathElement::new(vec![(x, lo), (x, hi)], style),
        PathElement::new(vec![(x - half_cap, lo), (x + half_cap, lo)], style),
        PathElement::new(vec![(x - half_cap, hi), (x + half_cap, hi)], style),
    ]
}

/// Mean capture time per case with its 95% CI, beside the paper's figure: the one chart to
/// read whether this implementation reproduces Fig. 5/8 (values printed on the bars).
fn capture_vs_paper(path: &Path, cases: &[&CaseReport], scenario: &str) -> DrawResult<()> {
    let root = BitMapBackend::new(path, WIDE).into_drawing_area();
    root.fill(&WHITE)?;
    let top = cases
        .iter()
        .map(|c| c.ci95[1].max(c.mean_iterations).max(c.paper_iterations))
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max)
        // Headroom for the value labels and the legend.
        * 1.3;
    let n = cases.len().max(1) as f64;
    let episodes = cases.iter().map(|c| c.episodes).max().unwrap_or(0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Capture time: {scenario} ({episodes} episodes/case) vs paper"),
            ("sans-serif", TITLE_FONT),
        )
        .margin(14)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..n, 0.0..top)?;
    iterations_axis(&mut chart)?;
    let value_style = ("sans-serif", VALUE_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Bottom));
    for (i, c) in cases.iter().enumerate() {
        let x = i as f64;
        let (ours_l, ours_r) = (x + 0.12, x + 0.49);
        let (paper_l, paper_r) = (x + 0.51, x + 0.88);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(ours_l, 0.0), (ours_r, c.mean_iterations)],
            OURS.filled(),
        )))?;
        let mid = (ours_l + ours_r) / 2.0;
        chart.draw_series(whisker(mid, 0.06, c.ci95[0], c.ci95[1]))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(paper_l, 0.0), (paper_r, c.paper_iterations)],
            PAPER_LIGHT.filled(),
        )))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(paper_l, 0.0), (paper_r, c.paper_iterations)],
            ShapeStyle::from(&PAPER).stroke_width(2),
        )))?;
        let above = top * 0.01;
        chart.draw_series([
            Text::new(
                format!("{:.1}", c.mean_iterations),
                (mid, c.ci95[1].max(c.mean_iterations) + above),
                value_style.clone(),
            ),
            Text::new(
                format!("{:.1}", c.paper_iterations),
                ((paper_l + paper_r) / 2.0, c.paper_iterations + above),
                value_style.clone(),
            ),
        ])?;
    }
    let names: Vec<String> = cases.iter().map(|c| c.case.clone()).collect();
    slot_labels(&root, &chart, &names)?;
    chart
        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
        .label("this implementation: mean, 95% CI")
        .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], OURS.filled()));
    chart
        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
        .label("paper (Fig. 5 and 8)")
        .legend(|(x, y)| {
            EmptyElement::at((x, y))
                + Rectangle::new([(0, -6), (14, 6)], PAPER_LIGHT.filled())
                + Rectangle::new([(0, -6), (14, 6)], ShapeStyle::from(&PAPER).stroke_width(2))
        });
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", LABEL_FONT))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .draw()?;
    root.present()?;
    Ok(())
}

/// A case's colour and marker in the sweep figure, fixed by the case (not by its position), so
/// a figure of a subset of cases keeps the colours of the full one. Colours: the Tableau 10
/// blue, orange, green, red, purple, distinct in colour-blind simulations; markers as backup.
fn case_style(case: &str) -> (RGBColor, usize) {
    const COLOURS: [RGBColor; 5] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
    ];
    let i = world::Case::ALL
        .iter()
        .position(|c| c.name() == case)
        .unwrap_or(0);
    (COLOURS[i], i)
}

/// Marker `kind` (0..5: circle, triangle, square, diamond, cross) centred at `at`, in data or
/// pixel coordinates (the legend draws the same marker); `offset(at, dx, dy)` moves a point by
/// pixels (down for positive dy). Every shape is a polygon of pixel offsets, so the data and
/// the legend share one definition.
fn marker<C: Clone>(
    at: C,
    kind: usize,
    colour: RGBColor,
    offset: &dyn Fn(&C, i32, i32) -> C,
) -> Polygon<C> {
    let ring = |k: usize, r: f64, turn: f64| -> Vec<(f64, f64)> {
        (0..k)
            .map(|i| {
                let a = turn + std::f64::consts::TAU * i as f64 / k as f64;
                (r * a.cos(), r * a.sin())
            })
            .collect()
    };
    let plus = [
        (-7.0, -2.0),
        (-2.0, -2.0),
        (-2.0, -7.0),
        (2.0, -7.0),
        (2.0, -2.0),
        (7.0, -2.0),
        (7.0, 2.0),
        (2.0, 2.0),
        (2.0, 7.0),
        (-2.0, 7.0),
        (-2.0, 2.0),
        (-7.0, 2.0),
    ];
    let shape: Vec<(f64, f64)> = match kind {
        1 => ring(3, 7.0, -std::f64::consts::FRAC_PI_2),
        2 => ring(4, 7.0, std::f64::consts::FRAC_PI_4),
        3 => ring(4, 7.5, 0.0),
        4 => plus
            .iter()
            .map(|&(x, y)| {
                let h = std::f64::consts::FRAC_1_SQRT_2;
                ((x - y) * h, (x + y) * h)
            })
            .collect(),
        _ => ring(16, 6.0, 0.0),
    };
    Polygon::new(
        shape
            .iter()
            .map(|&(dx, dy)| offset(&at, dx.round() as i32, dy.round() as i32))
            .collect::<Vec<_>>(),
        colour.filled(),
    )
}

/// The sweep at a glance: per point (x axis, by index), each case's mean capture time with its
/// 95% CI, side by side in a fixed case order; the Markdown table maps indices to overrides.
pub fn sweep_summary(report: &SweepReport, path: &Path) -> DrawResult<()> {
    let root = BitMapBackend::new(path, (WIDE.0, WIDE.1 + 30)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = report.points.len().max(1) as f64;
    let top = report
        .points
        .iter()
        .flat_map(|p| p.cases.iter().map(|c| c.ci95[1].max(c.mean_iterations)))
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Sweep: mean capture time and 95% CI per point ({} episodes/case)",
                report.config.runs
            ),
            ("sans-serif", TITLE_FONT),
        )
        .margin(14)
        .x_label_area_size(84)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..n, 0.0..top)?;
    iterations_axis(&mut chart)?;
    // Slot separators, so each point's group reads as one.
    chart.draw_series((1..report.points.len()).map(|i| {
        PathElement::new(
            vec![(i as f64, 0.0), (i as f64, top)],
            RGBColor(200, 200, 200),
        )
    }))?;
    let k = report.config.cases.len().max(1) as f64;
    let step = 0.8 / k;
    // Data units per pixel, to draw pixel-sized markers in data coordinates.
    let (x_px, y_px) = {
        let (x0, y0) = chart.backend_coord(&(0.0, 0.0));
        let (x1, y1) = chart.backend_coord(&(n, top));
        (
            n / f64::from((x1 - x0).max(1)),
            top / f64::from((y0 - y1).max(1)),
        )
    };
    let data_offset = move |&(x, y): &(f64, f64), dx: i32, dy: i32| {
        (x + f64::from(dx) * x_px, y - f64::from(dy) * y_px)
    };
    for p in &report.points {
        for (j, c) in p.cases.iter().enumerate() {
            let x = p.index as f64 + 0.1 + step * (j as f64 + 0.5);
            let (colour, kind) = case_style(&c.case);
            let style = colour.stroke_width(2);
            chart.draw_series([
                PathElement::new(vec![(x, c.ci95[0]), (x, c.ci95[1])], style),
                PathElement::new(
                    vec![(x - step * 0.25, c.ci95[0]), (x + step * 0.25, c.ci95[0])],
                    style,
                ),
                PathElement::new(
                    vec![(x - step * 0.25, c.ci95[1]), (x + step * 0.25, c.ci95[1])],
                    style,
                ),
            ])?;
            chart.draw_series(std::iter::once(marker(
                (x, c.mean_iterations),
                kind,
                colour,
                &data_offset,
            )))?;
        }
    }
    // Every label while they fit (about 40 px each), else every few.
    let every = (report.points.len() / 20).max(1);
    let labels: Vec<String> = report
        .points
        .iter()
        .map(|p| {
            if p.index % every == 0 {
                p.index.to_string()
            } else {
                String::new()
            }
        })
        .collect();
    slot_labels(&root, &chart, &labels)?;
    let (px, py) = chart.backend_coord(&(n / 2.0, 0.0));
    root.draw(&Text::new(
        "point (index, see the table for its overrides)",
        (px, py + 30),
        ("sans-serif", LABEL_FONT)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    // The legend as one row under the axis: inside the plot it would hide whiskers.
    let font = ("sans-serif", LABEL_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let gap = 22;
    let widths: Vec<i32> = report
        .config
        .cases
        .iter()
        .map(|name| {
            root.estimate_text_size(name, &font)
                .map_or(100, |(w, _)| w as i32)
                + 20
        })
        .collect();
    let row = widths.iter().sum::<i32>() + gap * (widths.len() as i32 - 1).max(0);
    let mut lx = px - row / 2;
    let ly = py + 62;
    for (name, w) in report.config.cases.iter().zip(&widths) {
        let (colour, kind) = case_style(name);
        root.draw(&marker((lx + 7, ly), kind, colour, &|&(x, y), dx, dy| {
            (x + dx, y + dy)
        }))?;
        root.draw(&Text::new(name.clone(), (lx + 20, ly), font.clone()))?;
        lx += w + gap;
    }
    root.present()?;
    Ok(())
}
