//! `experiments bench`: the speed of the full experiment and of each kernel, printed as
//! figures (no assertions; docs/BENCHMARKS.md records them).

use crate::episode::EpisodeError;
use crate::paper::{run_paper, PaperPlan};
use std::time::Instant;
use world::{Case, Scenario};

pub fn run(scenario: &Scenario, runs: u64) -> Result<(), EpisodeError> {
    let threads = rayon::current_num_threads();
    let plan = PaperPlan {
        scenario: scenario.clone(),
        cases: Case::ALL.to_vec(),
        runs,
        seed: 1,
    };
    let started = Instant::now();
    let report = run_paper(&plan, &|| {})?;
    let secs = started.elapsed().as_secs_f64();
    let iterations: f64 = report
        .cases
        .iter()
        .map(|c| c.mean_iterations * c.episodes as f64)
        .sum();
    println!(
        "full experiment: {} cases x {runs} episodes on {threads} threads: {secs:.2} s ({:.1} ms/episode, {:.0} iterations/s)",
        plan.cases.len(),
        secs * 1e3 / (plan.cases.len() as f64 * runs as f64),
        iterations / secs
    );
    for c in &report.cases {
        println!("  {:<14} mean {:.2} iterations", c.case, c.mean_iterations);
    }
    Ok(())
}
