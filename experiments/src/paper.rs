//! The paper's experiment (Section 6): every case on the same seeds, many episodes each.

use crate::episode::{run_episode, EpisodeError, EpisodeRun};
use crate::paired::{attach_vs_agrmf, PairedDiff};
use crate::stats::{summarize, Summary};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use world::plan::RunPlan;
use world::{Case, EpisodeResult, WorldMachine};

/// One episode as the JSON's `episodes_detail` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeDetail {
    pub seed: u64,
    pub iterations: u64,
    pub captured_all: bool,
    pub flexibility: u32,
    /// Coalitions in which a pursuer changed its target evader (the paper's flexibility).
    pub flexibility_retargets: u32,
    pub lower_bound: Option<u64>,
    pub trajectory_hash: String,
}

/// One case over all its episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseReport {
    pub case: String,
    pub episodes: usize,
    pub captured_all: usize,
    /// Mean iterations over all episodes (uncaptured ones count with the cap).
    pub mean_iterations: f64,
    pub std: f64,
    pub ci95: [f64; 2],
    /// Mean of the older count: coalitions with a new member set.
    pub mean_flexibility: f64,
    /// Mean of the paper's flexibility degree (coalitions in which a pursuer changed target).
    pub mean_flexibility_retargets: f64,
    /// This case's iterations minus AGRMF's, paired by seed; `None` for AGRMF itself or when
    /// AGRMF was not run (`paired::attach_vs_agrmf`).
    #[serde(rename = "paired_vs_AGRMF")]
    pub paired_vs_agrmf: Option<PairedDiff>,
    pub mean_lower_bound: f64,
    pub paper_iterations: f64,
    pub paper_flexibility: Option<f64>,
    /// Rewards handed out by iteration, averaged over episodes (Fig. 7): (iteration, mean cumulative).
    pub reward_curve: Vec<(u64, f64)>,
    pub episodes_detail: Vec<EpisodeDetail>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PaperReport {
    pub config: serde_json::Value,
    pub cases: Vec<CaseReport>,
}

/// Runs the plan on the current rayon pool; `progress` is called once per finished episode.
pub fn run_paper(
    plan: &RunPlan,
    progress: &(dyn Fn() + Sync),
) -> Result<PaperReport, EpisodeError> {
    Ok(run_plans(std::slice::from_ref(plan), progress)?
        .pop()
        .expect("one report per plan"))
}

/// Runs several plans (a sweep's points) as one flat set of (plan, case, episode) jobs on the
/// current rayon pool, so a short point never leaves a core idle while a long one finishes.
/// Results come back in job order whatever the scheduling, so the reports are deterministic.
pub fn run_plans(
    plans: &[RunPlan],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<PaperReport>, EpisodeError> {
    let jobs: Vec<(&RunPlan, u32)> = plans
        .iter()
        .flat_map(|p| (0..p.len()).map(move |k| (p, k)))
        .collect();
    let results: Vec<Result<EpisodeRun, EpisodeError>> = jobs
        .par_iter()
        .map(|&(plan, k)| {
            let r = run_episode(&plan.scenario(k), None);
            progress();
            r
        })
        .collect();
    let mut results = results.into_iter();
    let mut reports = Vec::with_capacity(plans.len());
    for plan in plans {
        let episodes: Vec<EpisodeRun> = results
            .by_ref()
            .take(plan.len() as usize)
            .collect::<Result<_, _>>()?;
        reports.push(paper_report(plan, &episodes));
    }
    Ok(reports)
}

/// The report of a plan's episodes, case by case in the plan's order.
fn paper_report(plan: &RunPlan, episodes: &[EpisodeRun]) -> PaperReport {
    let mut cases: Vec<CaseReport> = plan
        .cases()
        .iter()
        .zip(episodes.chunks(plan.per_case() as usize))
        .map(|(&case, runs)| case_report(case, runs))
        .collect();
    attach_vs_agrmf(&mut cases);
    let config = serde_json::json!({
        "runs": plan.per_case(),
        "seed": plan.base().seed,
        "cases": plan.cases().iter().map(|c| c.name()).collect::<Vec<_>>(),
        "scenario": plan.base(),
    });
    PaperReport { config, cases }
}

/// The report of a plan whose episodes ran elsewhere — the node system's world over DDS
/// (`--episodes`) — from their results in plan order: the same summary as [`run_paper`]'s,
/// with the lower bound recomputed from each start state. The reward curve stays empty:
/// the world does not see the organizer's outcomes (a recorded bag holds them).
pub fn report_of_results(plan: &RunPlan, results: Vec<EpisodeResult>) -> PaperReport {
    let episodes: Vec<EpisodeRun> = (0..plan.len())
        .zip(results)
        .map(|(k, result)| EpisodeRun {
            result,
            lower_bound: crate::bound::lower_bound(&WorldMachine::new(&plan.scenario(k))),
            reward_curve: Vec::new(),
        })
        .collect();
    paper_report(plan, &episodes)
}

/// One case's summary; `paired_vs_agrmf` stays `None` until [`attach_vs_agrmf`] sees all cases.
pub fn case_report(case: Case, episodes: &[EpisodeRun]) -> CaseReport {
    let iterations: Vec<f64> = episodes
        .iter()
        .map(|e| e.result.iterations as f64)
        .collect();
    let Summary {
        mean, std, ci95, ..
    } = summarize(&iterations);
    let flex: Vec<f64> = episodes
        .iter()
        .map(|e| f64::from(e.result.flexibility))
        .collect();
    let retargets: Vec<f64> = episodes
        .iter()
        .map(|e| f64::from(e.result.flexibility_retargets))
        .collect();
    let bounds: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.lower_bound)
        .map(|b| b as f64)
        .collect();
    CaseReport {
        case: case.name().to_string(),
        episodes: episodes.len(),
        captured_all: episodes.iter().filter(|e| e.result.captured_all).count(),
        mean_iterations: mean,
        std,
        ci95,
        mean_flexibility: summarize(&flex).mean,
        mean_flexibility_retargets: summarize(&retargets).mean,
        paired_vs_agrmf: None,
        mean_lower_bound: summarize(&bounds).mean,
        paper_iterations: case.paper_iterations(),
        paper_flexibility: case.paper_flexibility(),
        reward_curve: mean_reward_curve(episodes),
        episodes_detail: episodes
            .iter()
            .map(|e| EpisodeDetail {
                seed: e.result.seed,
                iterations: e.result.iterations,
                captured_all: e.result.captured_all,
                flexibility: e.result.flexibility,
                flexibility_retargets: e.result.flexibility_retargets,
                lower_bound: e.lower_bound,
                trajectory_hash: e.result.trajectory_hash.clone(),
            })
            .collect(),
    }
}

/// Cumulative rewards per iteration, averaged over episodes (an episode that ended keeps its
/// final total).
fn mean_reward_curve(episodes: &[EpisodeRun]) -> Vec<(u64, f64)> {
    let last = episodes
        .iter()
        .map(|e| e.result.iterations)
        .max()
        .unwrap_or(0);
    if episodes.is_empty() {
        return Vec::new();
    }
    (0..=last)
        .map(|t| {
            let total: u64 = episodes
                .iter()
                .map(|e| {
                    e.reward_curve
                        .iter()
                        .take_while(|(tick, _)| *tick <= t)
                        .last()
                        .map_or(0, |(_, r)| *r)
                })
                .sum();
            (t, total as f64 / episodes.len() as f64)
        })
        .collect()
}

/// `+1.23 [-0.50, 2.96]`, or `-` where there is no paired comparison.
pub fn format_paired(d: Option<&PairedDiff>) -> String {
    d.map_or("-".to_string(), |d| {
        format!("{:+.2} [{:.2}, {:.2}]", d.mean_diff, d.ci95[0], d.ci95[1])
    })
}

/// The table printed by `paper`. `flex` is the count of new member sets, `retarget` the
/// paper's flexibility degree; `vs AGRMF` is the paired difference of iterations with its CI.
pub fn format_table(report: &PaperReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<14} {:>8} {:>8} {:>9} {:>7} {:>17} {:>7} {:>8} {:>8} {:>7} {:>25} | {:>8} {:>10}\n",
        "case",
        "episodes",
        "captured",
        "mean it",
        "std",
        "95% CI",
        "flex",
        "retarget",
        "bound",
        "ratio",
        "vs AGRMF [95% CI]",
        "paper it",
        "paper flex"
    ));
    for c in &report.cases {
        s.push_str(&format!(
            "{:<14} {:>8} {:>8} {:>9.2} {:>7.2} {:>17} {:>7.2} {:>8.2} {:>8.2} {:>7.2} {:>25} | {:>8.2} {:>10}\n",
            c.case,
            c.episodes,
            c.captured_all,
            c.mean_iterations,
            c.std,
            format!("[{:.2}, {:.2}]", c.ci95[0], c.ci95[1]),
            c.mean_flexibility,
            c.mean_flexibility_retargets,
            c.mean_lower_bound,
            c.mean_iterations / c.mean_lower_bound,
            format_paired(c.paired_vs_agrmf.as_ref()),
            c.paper_iterations,
            c.paper_flexibility
                .map_or("-".to_string(), |f| format!("{f:.2}")),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(case: Case, seed: u64, iterations: u64, retargets: u32) -> EpisodeRun {
        EpisodeRun {
            result: world::EpisodeResult {
                case: case.name().into(),
                seed,
                iterations,
                captured_all: true,
                evaders_captured: 2,
                flexibility: 1,
                flexibility_retargets: retargets,
                trajectory_hash: String::new(),
                missed_moves: 0,
                rounds: 1,
            },
            lower_bound: Some(5),
            reward_curve: Vec::new(),
        }
    }

    fn report(cases: &[(Case, [u64; 3])]) -> PaperReport {
        let mut reports: Vec<CaseReport> = cases
            .iter()
            .map(|(case, its)| {
                let eps: Vec<EpisodeRun> = its
                    .iter()
                    .enumerate()
                    .map(|(i, &it)| episode(*case, 1 + i as u64, it, i as u32 * 2))
                    .collect();
                case_report(*case, &eps)
            })
            .collect();
        attach_vs_agrmf(&mut reports);
        PaperReport {
            config: serde_json::Value::Null,
            cases: reports,
        }
    }

    #[test]
    fn json_has_retargets_and_the_paired_comparison() {
        let r = report(&[(Case::Agrmf, [60, 70, 62]), (Case::SofmAgrmf, [40, 50, 45])]);
        let json = serde_json::to_value(&r).unwrap();
        let agrmf = &json["cases"][0];
        let sofm = &json["cases"][1];
        // Retargets 0, 2, 4 per episode.
        assert_eq!(agrmf["mean_flexibility_retargets"], 2.0);
        assert!(agrmf["paired_vs_AGRMF"].is_null());
        assert_eq!(sofm["paired_vs_AGRMF"]["n"], 3);
        assert_eq!(sofm["paired_vs_AGRMF"]["mean_diff"], -19.0);
        assert_eq!(sofm["paired_vs_AGRMF"]["ci95"].as_array().unwrap().len(), 2);
        assert_eq!(sofm["episodes_detail"][2]["flexibility_retargets"], 4);
        let table = format_table(&r);
        assert!(
            table.contains("retarget") && table.contains("-19.00 ["),
            "{table}"
        );
    }

    #[test]
    fn no_paired_comparison_without_agrmf() {
        let r = report(&[(Case::Agr, [60, 70, 62]), (Case::SofmAgrmf, [40, 50, 45])]);
        assert!(r.cases.iter().all(|c| c.paired_vs_agrmf.is_none()));
    }
}
