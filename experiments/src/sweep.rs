//! `experiments sweep`: the paper's comparison repeated over a grid of scenario parameters, to
//! see where its conclusions (SOFM+AGRMF fastest, the paper's ordering of the five cases) hold.
//!
//! A grid file names factorial axes (dotted scenario keys → values) and optional extra points;
//! each point is the base scenario with its overrides set in the scenario's TOML tree and then
//! parsed and validated exactly as a scenario file is, so a sweep can vary any key a file can
//! hold and rejects the same mistakes, before the first episode. Every point runs the chosen
//! cases on the same paired seeds; the per-case figures are the `paper` report's.

use crate::episode::EpisodeError;
use crate::paired::PairedDiff;
use crate::paper::{format_paired, run_plans, CaseReport};
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use world::plan::RunPlan;
use world::{Case, Scenario};

/// Overrides in the order the grid file wrote them: the order of the factorial expansion and of
/// each point's label.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides(pub Vec<(String, toml::Value)>);

impl<'de> Deserialize<'de> for Overrides {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Ordered;
        impl<'de> Visitor<'de> for Ordered {
            type Value = Overrides;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table of dotted scenario keys")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Overrides, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, toml::Value>()? {
                    out.push((k, v));
                }
                Ok(Overrides(out))
            }
        }
        // toml's deserializer hands keys over in document order (toml::Table would sort them).
        d.deserialize_map(Ordered)
    }
}

impl Serialize for Overrides {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    base: Option<String>,
    cases: Option<Vec<Case>>,
    #[serde(default)]
    axes: Overrides,
    #[serde(default)]
    points: Vec<Overrides>,
}

/// A parsed grid file.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The base scenario file, resolved against the grid file's directory.
    pub base: Option<PathBuf>,
    pub cases: Option<Vec<Case>>,
    /// Factorial axes: key → the values it takes, in file order.
    pub axes: Vec<(String, Vec<toml::Value>)>,
    /// Explicit points, run after the factorial ones.
    pub points: Vec<Overrides>,
}

/// Keys a point may not set: the sweep sets them per episode, so an override would be
/// silently replaced.
const RESERVED: [(&str, &str); 2] = [
    ("seed", "episode seeds come from --seed"),
    ("organizer.case", "choose cases with `cases` or --cases"),
];

impl Grid {
    /// Parses grid TOML; `dir` is where a relative `base` is looked up. Errors are one line.
    pub fn parse(text: &str, dir: &Path) -> Result<Self, String> {
        let file: GridFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let message = e.message().trim().replace('\n', " ");
            match line {
                Some(l) => format!("line {l}: {message}"),
                None => message,
            }
        })?;
        let mut axes = Vec::new();
        for (key, values) in file.axes.0 {
            let values = match values {
                toml::Value::Array(v) if !v.is_empty() => v,
                toml::Value::Array(_) => return Err(format!("axis `{key}`: no values")),
                toml::Value::Table(_) => {
                    return Err(format!(
                        "axis `{key}`: a table, not a list of values (quote dotted keys: \"{key}.…\" = [...])"
                    ))
                }
                other => {
                    return Err(format!(
                        "axis `{key}`: expected a list of values, got {other}"
                    ))
                }
            };
            axes.push((key, values));
        }
        if axes.is_empty() && file.points.is_empty() {
            return Err("no points: give [axes] or [[points]]".into());
        }
        if file.cases.as_ref().is_some_and(|c| c.is_empty()) {
            return Err("`cases`: empty".into());
        }
        Ok(Self {
            base: file.base.map(|b| dir.join(b)),
            cases: file.cases,
            axes,
            points: file.points,
        })
    }

    /// Reads and parses a grid file; errors name the file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, dir).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Every point's overrides: the factorial product of the axes (the last axis varies
    /// fastest, like nested loops in file order), then the explicit points.
    pub fn expand(&self) -> Vec<Overrides> {
        let mut out = Vec::new();
        if !self.axes.is_empty() {
            let total: usize = self.axes.iter().map(|(_, v)| v.len()).product();
            for n in 0..total {
                let mut rest = n;
                let mut point = vec![(String::new(), toml::Value::Boolean(false)); self.axes.len()];
                for (slot, (key, values)) in point.iter_mut().zip(&self.axes).rev() {
                    *slot = (key.clone(), values[rest % values.len()].clone());
                    rest /= values.len();
                }
                out.push(Overrides(point));
            }
        }
        out.extend(self.points.iter().cloned());
        out
    }
}

/// Sets `key` (dotted: `payoff.sigma`) in `root`, creating missing intermediate tables.
pub fn set_dotted(root: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("`{key}`: not a dotted key"));
    }
    let (last, parents) = parts.split_last().expect("split yields one part at least");
    let mut table = root;
    for (depth, part) in parents.iter().enumerate() {
        let entry = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = entry.as_table_mut().ok_or_else(|| {
            format!(
                "`{key}`: `{}` is a value, not a table",
                parts[..=depth].join(".")
            )
        })?;
    }
    table.insert(last.to_string(), value);
    Ok(())
}

/// The base scenario with `overrides` applied, re-parsed and validated like a scenario file.
/// The error names the offending key (`invalid scenario: \`organizer.lief\`: unknown field…`).
pub fn apply_overrides(base: &Scenario, overrides: &Overrides) -> Result<Scenario, String> {
    let mut tree = toml::Table::try_from(base).map_err(|e| e.to_string())?;
    for (key, value) in &overrides.0 {
        if let Some((_, why)) = RESERVED.iter().find(|(k, _)| k == key) {
            return Err(format!("`{key}` cannot be swept: {why}"));
        }
        set_dotted(&mut tree, key, value.clone())?;
    }
    let text = toml::to_string(&tree).map_err(|e| e.to_string())?;
    Scenario::from_toml(&text).map_err(|e| e.to_string())
}

/// `organizer.life=5, payoff.sigma=1.0`; `base` for a point without overrides.
pub fn label(overrides: &Overrides) -> String {
    if overrides.0.is_empty() {
        return "base".into();
    }
    overrides
        .0
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One point, ready to run.
#[derive(Debug, Clone)]
pub struct Point {
    pub index: usize,
    pub label: String,
    pub overrides: Overrides,
    pub scenario: Scenario,
}

/// Builds every point of `grid` on `base`; the first invalid one fails, named with its index,
/// label and key.
pub fn points(grid: &Grid, base: &Scenario) -> Result<Vec<Point>, String> {
    grid.expand()
        .into_iter()
        .enumerate()
        .map(|(index, overrides)| {
            let label = label(&overrides);
            let scenario = apply_overrides(base, &overrides)
                .map_err(|e| format!("point {index} ({label}): {e}"))?;
            Ok(Point {
                index,
                label,
                overrides,
                scenario,
            })
        })
        .collect()
}

/// What to run.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The grid file as named on the command line (recorded, never re-read).
    pub grid: String,
    pub base: Scenario,
    pub points: Vec<Point>,
    pub cases: Vec<Case>,
    pub runs: u64,
    pub seed: u64,
}

/// One case at one point: the `paper` report's figures less the per-episode detail.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseSummary {
    pub case: String,
    pub episodes: usize,
    pub captured_all: usize,
    pub mean_iterations: f64,
    pub std: f64,
    pub ci95: [f64; 2],
    pub mean_flexibility: f64,
    pub mean_flexibility_retargets: f64,
    #[serde(rename = "paired_vs_AGRMF")]
    pub paired_vs_agrmf: Option<PairedDiff>,
}

impl From<&CaseReport> for CaseSummary {
    fn from(c: &CaseReport) -> Self {
        Self {
            case: c.case.clone(),
            episodes: c.episodes,
            captured_all: c.captured_all,
            mean_iterations: c.mean_iterations,
            std: c.std,
            ci95: c.ci95,
            mean_flexibility: c.mean_flexibility,
            mean_flexibility_retargets: c.mean_flexibility_retargets,
            paired_vs_agrmf: c.paired_vs_agrmf,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointReport {
    pub index: usize,
    pub label: String,
    pub overrides: Overrides,
    pub cases: Vec<CaseSummary>,
    /// All five cases ran and their means are strictly in the paper's order.
    pub ordering_holds: bool,
    /// The paired 95% CI of SOFM+AGRMF − AGRMF lies entirely below 0.
    pub sofm_beats_agrmf: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepConfig {
    pub grid: String,
    pub runs: u64,
    pub seed: u64,
    pub cases: Vec<String>,
    /// The base scenario every point's overrides were applied to.
    pub scenario: Scenario,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    pub config: SweepConfig,
    pub points: Vec<PointReport>,
}

/// The paper's ordering of mean capture time, fastest first (Fig. 5 and 8).
pub const PAPER_ORDER: [Case; 5] = [
    Case::SofmAgrmf,
    Case::KmeansAgrmf,
    Case::DbscanAgrmf,
    Case::Agrmf,
    Case::Agr,
];

fn find(cases: &[CaseSummary], case: Case) -> Option<&CaseSummary> {
    cases.iter().find(|c| c.case == case.name())
}

/// Whether the means are strictly in [`PAPER_ORDER`]; false unless all five cases ran.
pub fn ordering_holds(cases: &[CaseSummary]) -> bool {
    let means: Option<Vec<f64>> = PAPER_ORDER
        .iter()
        .map(|&c| find(cases, c).map(|s| s.mean_iterations))
        .collect();
    means.is_some_and(|m| m.windows(2).all(|w| w[0] < w[1]))
}

/// Whether SOFM+AGRMF is faster than AGRMF at the 95% level of the paired comparison.
pub fn sofm_beats_agrmf(cases: &[CaseSummary]) -> bool {
    find(cases, Case::SofmAgrmf)
        .and_then(|c| c.paired_vs_agrmf)
        .is_some_and(|d| d.ci95[1] < 0.0)
}

/// Runs every (point, case, episode) on the current rayon pool; `progress` once per episode.
pub fn run_sweep(
    plan: &SweepPlan,
    progress: &(dyn Fn() + Sync),
) -> Result<SweepReport, EpisodeError> {
    let plans: Vec<RunPlan> = plan
        .points
        .iter()
        .map(|p| {
            let base = Scenario {
                seed: plan.seed,
                ..p.scenario.clone()
            };
            RunPlan::new(base, plan.cases.clone(), plan.runs).expect("a sweep has episodes")
        })
        .collect();
    let reports = run_plans(&plans, progress)?;
    let points = plan
        .points
        .iter()
        .zip(reports)
        .map(|(p, r)| {
            let cases: Vec<CaseSummary> = r.cases.iter().map(CaseSummary::from).collect();
            PointReport {
                index: p.index,
                label: p.label.clone(),
                overrides: p.overrides.clone(),
                ordering_holds: ordering_holds(&cases),
                sofm_beats_agrmf: sofm_beats_agrmf(&cases),
                cases,
            }
        })
        .collect();
    Ok(SweepReport {
        config: SweepConfig {
            grid: plan.grid.clone(),
            runs: plan.runs,
            seed: plan.seed,
            cases: plan.cases.iter().map(|c| c.name().to_string()).collect(),
            scenario: plan.base.clone(),
        },
        points,
    })
}

/// A Markdown table cell: a `|` would end the cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// One table row per (point, case), then the points where the paper's conclusions hold.
pub fn format_markdown(report: &SweepReport) -> String {
    let c = &report.config;
    let mut s = format!(
        "# Sweep `{}`\n\n{} episodes per case and point, seeds {}..={} (paired across cases and \
         points). `vs AGRMF`: mean of iterations(case) − iterations(AGRMF) over the same seeds, \
         with its 95% CI. Flexibility: `members` counts coalitions with a new member set, \
         `retargets` the paper's degree (a pursuer changed its target evader).\n\n",
        cell(&c.grid),
        c.runs,
        c.seed,
        c.seed.wrapping_add(c.runs.saturating_sub(1)),
    );
    s.push_str(
        "| point | label | case | mean iterations [95% CI] | vs AGRMF [95% CI] | flex members | flex retargets | captured |\n",
    );
    s.push_str("|---:|---|---|---|---|---:|---:|---:|\n");
    for p in &report.points {
        for k in &p.cases {
            s.push_str(&format!(
                "| {} | {} | {} | {:.2} [{:.2}, {:.2}] | {} | {:.2} | {:.2} | {}/{} |\n",
                p.index,
                cell(&p.label),
                k.case,
                k.mean_iterations,
                k.ci95[0],
                k.ci95[1],
                format_paired(k.paired_vs_agrmf.as_ref()),
                k.mean_flexibility,
                k.mean_flexibility_retargets,
                k.captured_all,
                k.episodes,
            ));
        }
    }
    let list = |s: &mut String, title: &str, keep: &dyn Fn(&PointReport) -> bool| {
        s.push_str(&format!("\n{title}:\n\n"));
        let hits: Vec<&PointReport> = report.points.iter().filter(|p| keep(p)).collect();
        if hits.is_empty() {
            s.push_str("- none\n");
        }
        for p in hits {
            s.push_str(&format!("- {}: {}\n", p.index, p.label));
        }
    };
    list(
        &mut s,
        "Points where SOFM+AGRMF beats AGRMF (paired 95% CI entirely below 0)",
        &|p| p.sofm_beats_agrmf,
    );
    list(
        &mut s,
        "Points where the paper's ordering holds (SOFM+AGRMF < KMEANS+AGRMF < DBSCAN+AGRMF < AGRMF < AGR; needs all five cases)",
        &|p| p.ordering_holds,
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRID: &str = r#"
cases = ["AGRMF", "SOFM+AGRMF"]
[axes]
"payoff.sigma" = [1.0, 3.0]
"organizer.life" = [5, 10, 20]
[[points]]
"organizer.life" = 50
"#;

    #[test]
    fn factorial_in_file_order_last_axis_fastest_then_explicit_points() {
        let grid = Grid::parse(GRID, Path::new("/g")).unwrap();
        let labels: Vec<String> = grid.expand().iter().map(label).collect();
        assert_eq!(
            labels,
            [
                "payoff.sigma=1.0, organizer.life=5",
                "payoff.sigma=1.0, organizer.life=10",
                "payoff.sigma=1.0, organizer.life=20",
                "payoff.sigma=3.0, organizer.life=5",
                "payoff.sigma=3.0, organizer.life=10",
                "payoff.sigma=3.0, organizer.life=20",
                "organizer.life=50",
            ]
        );
        assert_eq!(grid.cases, Some(vec![Case::Agrmf, Case::SofmAgrmf]));
        assert_eq!(grid.base, None);
        let with_base = Grid::parse("base = \"../paper.toml\"\n[[points]]\n", Path::new("/g/s"));
        assert_eq!(
            with_base.unwrap().base,
            Some(PathBuf::from("/g/s/../paper.toml"))
        );
    }

    #[test]
    fn overrides_set_nested_keys_and_are_validated() {
        let base = Scenario::paper();
        let grid = Grid::parse(GRID, Path::new(".")).unwrap();
        let pts = points(&grid, &base).unwrap();
        assert_eq!(pts.len(), 7);
        assert_eq!(pts[4].scenario.organizer.life, 10);
        assert_eq!(pts[4].scenario.payoff.sigma, 3.0);
        assert_eq!(pts[6].scenario.organizer.life, 50);
        assert_eq!(pts[6].scenario.payoff.sigma, base.payoff.sigma);
        // Everything not overridden is the base's.
        assert_eq!(pts[0].scenario.world, base.world);

        let mut tree = toml::Table::new();
        set_dotted(&mut tree, "a.b.c", toml::Value::Integer(3)).unwrap();
        assert_eq!(tree["a"]["b"]["c"].as_integer(), Some(3));
        let err = set_dotted(&mut tree, "a.b.c.d", toml::Value::Integer(1)).unwrap_err();
        assert!(err.contains("`a.b.c` is a value"), "{err}");
        assert!(set_dotted(&mut tree, "a..b", toml::Value::Integer(1)).is_err());
    }

    #[test]
    fn a_wrong_key_or_value_fails_naming_point_and_key() {
        let base = Scenario::paper();
        let check = |text: &str, needles: &[&str]| {
            let grid = Grid::parse(text, Path::new(".")).unwrap();
            let err = points(&grid, &base).unwrap_err();
            assert_eq!(err.lines().count(), 1, "{err}");
            for n in needles {
                assert!(err.contains(n), "expected `{n}` in {err}");
            }
        };
        check(
            "[axes]\n\"organizer.life\" = [5]\n\"organizer.lief\" = [1, 2]\n",
            &["point 0", "organizer.lief"],
        );
        check(
            "[[points]]\n\"payoff.sigma\" = 1.0\n[[points]]\n\"payoff.sigma\" = -1.0\n",
            &["point 1", "payoff.sigma"],
        );
        check(
            "[[points]]\n\"organizer.life\" = \"long\"\n",
            &["point 0", "organizer.life"],
        );
        check(
            "[[points]]\nseed = 3\n",
            &["point 0", "`seed` cannot be swept"],
        );
        check(
            "[[points]]\n\"organizer.case\" = \"AGR\"\n",
            &["organizer.case"],
        );
    }

    #[test]
    fn malformed_grids_fail_in_one_line() {
        for (text, needle) in [
            ("[axes]\norganizer.life = [5]\n", "quote dotted keys"),
            ("[axes]\n\"organizer.life\" = 5\n", "expected a list"),
            ("[axes]\n\"organizer.life\" = []\n", "no values"),
            ("cases = [\"GREEDY\"]\n[[points]]\n", "line 1"),
            ("colour = 1\n[[points]]\n", "colour"),
            ("", "no points"),
        ] {
            let err = Grid::parse(text, Path::new(".")).unwrap_err();
            assert_eq!(err.lines().count(), 1, "{err}");
            assert!(err.contains(needle), "expected `{needle}` in {err}");
        }
    }

    fn summary(case: Case, mean: f64, paired: Option<[f64; 2]>) -> CaseSummary {
        CaseSummary {
            case: case.name().into(),
            episodes: 1,
            captured_all: 1,
            mean_iterations: mean,
            std: 0.0,
            ci95: [mean, mean],
            mean_flexibility: 0.0,
            mean_flexibility_retargets: 0.0,
            paired_vs_agrmf: paired.map(|ci95| PairedDiff {
                mean_diff: (ci95[0] + ci95[1]) / 2.0,
                ci95,
                n: 1,
            }),
        }
    }

    #[test]
    fn conclusions_follow_the_paired_interval_and_the_paper_order() {
        let ordered = [
            summary(Case::Agr, 130.0, Some([40.0, 60.0])),
            summary(Case::Agrmf, 80.0, None),
            summary(Case::SofmAgrmf, 50.0, Some([-35.0, -25.0])),
            summary(Case::KmeansAgrmf, 60.0, Some([-25.0, -15.0])),
            summary(Case::DbscanAgrmf, 70.0, Some([-15.0, -5.0])),
        ];
        assert!(ordering_holds(&ordered));
        assert!(sofm_beats_agrmf(&ordered));
        let mut tie = ordered.clone();
        tie[3].mean_iterations = 70.0;
        assert!(!ordering_holds(&tie));
        assert!(!ordering_holds(&ordered[1..]));
        let mut straddles = ordered.clone();
        straddles[2] = summary(Case::SofmAgrmf, 50.0, Some([-35.0, 0.5]));
        assert!(!sofm_beats_agrmf(&straddles));
        assert!(!sofm_beats_agrmf(&ordered[..2]));
    }
}
