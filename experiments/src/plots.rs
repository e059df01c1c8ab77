//! PNG figures in the spirit of the paper's Fig. 5–8, drawn from a finished report.

use crate::paper::{CaseReport, PaperReport};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

const OURS: RGBColor = RGBColor(31, 119, 180);
const PAPER: RGBColor = RGBColor(255, 127, 14);

/// Writes every figure into `dir` and returns their paths.
pub fn write_all(report: &PaperReport, dir: &Path) -> DrawResult<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let all: Vec<&CaseReport> = report.cases.iter().collect();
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
        per_episode(&p, "Flexibility degree per episode", &flex)?;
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
        .flat_map(|c| c.episodes_detail.iter().map(|e| e.flexibility))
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
                    .map(|(i, e)| (i, f64::from(e.flexibility))),
                color,
            ))?
            .label(format!("{} (mean {:.2})", c.case, c.mean_flexibility))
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
