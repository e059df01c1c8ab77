//! Paired comparison of two cases: episode `i` of every case starts from the same state (seed
//! `seed + i`), so the per-seed difference removes the start state's share of the variance and
//! a far narrower interval than the two cases' own intervals can separate them.

use crate::paper::CaseReport;
use crate::stats::summarize;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The mean of `iterations(case, seed) − iterations(baseline, seed)` over the seeds both ran.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedDiff {
    pub mean_diff: f64,
    /// 95% confidence interval of the mean difference (Student's t, n − 1 degrees of freedom).
    pub ci95: [f64; 2],
    /// Seeds present in both cases.
    pub n: usize,
}

/// Pairs `(seed, value)` lists by seed (the baseline's order does not matter) and summarises
/// `case − baseline`. `None` when no seed is shared.
pub fn paired_diff(case: &[(u64, f64)], baseline: &[(u64, f64)]) -> Option<PairedDiff> {
    let base: HashMap<u64, f64> = baseline.iter().copied().collect();
    let diffs: Vec<f64> = case
        .iter()
        .filter_map(|(seed, v)| base.get(seed).map(|b| v - b))
        .collect();
    if diffs.is_empty() {
        return None;
    }
    let s = summarize(&diffs);
    Some(PairedDiff {
        mean_diff: s.mean,
        ci95: s.ci95,
        n: s.n,
    })
}

/// Per-seed iterations of a case, as the pairing reads them.
fn iterations_by_seed(report: &CaseReport) -> Vec<(u64, f64)> {
    report
        .episodes_detail
        .iter()
        .map(|e| (e.seed, e.iterations as f64))
        .collect()
}

/// Fills every case's `paired_vs_agrmf` from the AGRMF case among `cases`; AGRMF itself, and
/// every case when AGRMF was not run, get `None`.
pub fn attach_vs_agrmf(cases: &mut [CaseReport]) {
    let baseline = cases
        .iter()
        .find(|c| c.case == world::Case::Agrmf.name())
        .map(iterations_by_seed);
    for c in cases.iter_mut() {
        c.paired_vs_agrmf = match &baseline {
            Some(base) if c.case != world::Case::Agrmf.name() => {
                paired_diff(&iterations_by_seed(c), base)
            }
            _ => None,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_paired_difference() {
        // Differences 10−12, 14−13, 9−12, 20−16 = −2, 1, −3, 4: mean 0, sample variance
        // (4 + 1 + 9 + 16) / 3 = 10, half width t(3) · √10 / √4 = 3.182 · 1.5811 = 5.0312.
        let case = [(1, 10.0), (2, 14.0), (3, 9.0), (4, 20.0)];
        let base = [(4, 16.0), (3, 12.0), (2, 13.0), (1, 12.0)];
        let d = paired_diff(&case, &base).unwrap();
        assert_eq!(d.n, 4);
        assert!(d.mean_diff.abs() < 1e-12);
        let half = 3.182 * 10f64.sqrt() / 2.0;
        assert!((d.ci95[0] + half).abs() < 1e-9, "{d:?}");
        assert!((d.ci95[1] - half).abs() < 1e-9, "{d:?}");
    }

    #[test]
    fn sign_is_case_minus_baseline_and_unpaired_seeds_are_dropped() {
        // Faster case: 40, 50, 45 against 60, 70, 62 → −20, −20, −17: mean −19, variance 3,
        // half width 4.303 · √3 / √3 = 4.303, so the interval lies below zero.
        let case = [(1, 40.0), (2, 50.0), (3, 45.0), (9, 1.0)];
        let base = [(1, 60.0), (2, 70.0), (3, 62.0), (8, 1000.0)];
        let d = paired_diff(&case, &base).unwrap();
        assert_eq!(d.n, 3);
        assert!((d.mean_diff + 19.0).abs() < 1e-12);
        assert!((d.ci95[0] - (-19.0 - 4.303)).abs() < 1e-9);
        assert!((d.ci95[1] - (-19.0 + 4.303)).abs() < 1e-9);
        let reverse = paired_diff(&base, &case).unwrap();
        assert!((reverse.mean_diff - 19.0).abs() < 1e-12);
        assert_eq!(paired_diff(&[(5, 1.0)], &[(6, 1.0)]), None);
        // One pair: no spread to estimate, the interval is the point itself.
        let one = paired_diff(&[(1, 3.0)], &[(1, 5.0)]).unwrap();
        assert_eq!((one.mean_diff, one.ci95, one.n), (-2.0, [-2.0, -2.0], 1));
    }
}
