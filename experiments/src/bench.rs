//! `experiments bench`: the speed of the full experiment and of each kernel, printed as
//! figures (no assertions; docs/BENCHMARKS.md records them).
//!
//! Three parts: (1) the whole paper experiment (5 cases × runs episodes) on the thread pool,
//! the issue's ≤ 10 s target; (2) where an episode's time goes, per case, on one thread;
//! (3) kernels on the first coalition round of a real episode: one round's memberships,
//! grouping, coalitions and maps (`plan_round`) per case, one payoff map, one Q-learning solve.

use crate::episode::{
    run_episode_observed, run_episode_profiled, EpisodeError, Profile, RoundRecorder,
};
use crate::paper::run_paper;
use organizer::payoff::{payoff_map, MapLabel, PayoffSource};
use organizer::round::{plan_round, RoundInput};
use organizer::sofm::Sofm;
use pursuer::qlearning::QTable;
use std::time::{Duration, Instant};
use world::plan::RunPlan;
use world::seeding::{agent_rng, Role};
use world::{Case, Grid, Scenario};

pub fn run(scenario: &Scenario, runs: u64) -> Result<(), EpisodeError> {
    full_experiment(scenario, runs)?;
    println!();
    for case in Case::ALL {
        profile_case(scenario, case, runs.clamp(1, 20))?;
    }
    println!();
    kernels(scenario)?;
    Ok(())
}

fn full_experiment(scenario: &Scenario, runs: u64) -> Result<(), EpisodeError> {
    let threads = rayon::current_num_threads();
    let base = Scenario {
        seed: 1,
        ..scenario.clone()
    };
    let plan = RunPlan::new(base, Case::ALL.to_vec(), runs).expect("at least one episode");
    let started = Instant::now();
    let report = run_paper(&plan, &|| {})?;
    let secs = started.elapsed().as_secs_f64();
    let episodes = f64::from(plan.len());
    let iterations: f64 = report
        .cases
        .iter()
        .map(|c| c.mean_iterations * c.episodes as f64)
        .sum();
    println!(
        "full experiment: {} cases x {runs} episodes on {threads} threads: {secs:.2} s \
         ({:.1} ms/episode, {:.0} iterations/s; target <= 10 s for 500 episodes)",
        plan.cases().len(),
        secs * 1e3 / episodes,
        iterations / secs
    );
    Ok(())
}

fn per(d: Duration, n: u64) -> f64 {
    d.as_secs_f64() * 1e6 / n.max(1) as f64
}

fn profile_case(scenario: &Scenario, case: Case, runs: u64) -> Result<(), EpisodeError> {
    let mut p = Profile::default();
    let started = Instant::now();
    for i in 0..runs {
        let mut s = scenario.clone();
        s.organizer.case = case;
        s.seed = 1 + i;
        run_episode_profiled(&s, None, Some(&mut p))?;
    }
    let wall = started.elapsed();
    println!(
        "{:<13} {runs} episodes, 1 thread: {:.1} ms/episode, {:.0} us/iteration | per iteration: organizer {:.1} us, \
         pursuers {:.1} us (rounds {:.1}, moves {:.1}), evaders {:.1} us, world {:.1} us | per round: organizer {:.0} us",
        case.name(),
        wall.as_secs_f64() * 1e3 / runs as f64,
        per(wall, p.iterations),
        per(p.timings.organizer, p.iterations),
        per(p.timings.pursuer_round + p.timings.pursuer_move, p.iterations),
        per(p.timings.pursuer_round, p.iterations),
        per(p.timings.pursuer_move, p.iterations),
        per(p.timings.evaders, p.iterations),
        per(p.timings.world, p.iterations),
        per(p.timings.organizer, u64::from(p.rounds)),
    );
    Ok(())
}

/// Median of `reps` timings of `f`, in microseconds.
fn median_us(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn kernels(scenario: &Scenario) -> Result<(), EpisodeError> {
    let mut s = scenario.clone();
    s.organizer.case = Case::SofmAgrmf;
    let mut recorder = RoundRecorder::new(0);
    run_episode_observed(&s, None, None, Some(&mut recorder))?;
    let Some(round) = recorder.snapshot() else {
        println!("kernels: the episode held no round");
        return Ok(());
    };
    let inquiry = &round.inquiry;
    let grid = Grid::with_obstacles(
        s.world.width,
        s.world.height,
        &s.world
            .obstacles
            .iter()
            .map(|[x, y]| world::Cell::new(*x, *y))
            .collect::<Vec<_>>(),
    );
    println!(
        "kernels on the first round of seed {} ({} evaders, {} pursuers):",
        s.seed,
        inquiry.evaders.len(),
        round.responses.len()
    );
    for case in Case::ALL {
        let mut cfg = s.organizer.clone();
        cfg.case = case;
        let input = RoundInput {
            organizer: &cfg,
            payoff: &s.payoff,
            grid: &grid,
            capture: world::CaptureRule::of(&s.world),
            round: 0,
            evaders: &inquiry.evaders,
            responses: &round.responses,
            previous: &[],
        };
        let mut groups = 0;
        let us = median_us(50, || {
            let mut sofm = Sofm::new(&cfg.sofm);
            let mut rng = agent_rng(s.seed, Role::Organizer, 0);
            groups = plan_round(&input, &mut sofm, &mut rng).coalitions.len();
        });
        println!("  round (memberships + grouping + coalitions + maps), {:<13} {us:>8.1} us ({groups} groups)", case.name());
    }
    let sources: Vec<PayoffSource> = inquiry
        .evaders
        .iter()
        .map(|e| PayoffSource {
            cell: e.cell.into(),
            reward: e.reward,
            priority: e.priority,
        })
        .collect();
    for (label, group) in [
        ("one evader", &sources[..1]),
        ("all evaders in one group", &sources[..]),
    ] {
        let mut cells = 0;
        let us = median_us(200, || {
            let label = MapLabel {
                round: 0,
                group_id: 0,
                pursuer_ids: &[],
            };
            cells = payoff_map(&grid, group, s.payoff.sigma, s.payoff.margin(), label)
                .values
                .len();
        });
        println!("  payoff map (eq. 4), {label:<25} {us:>8.1} us ({cells} cells)");
    }
    if let Some(map) = round.maps.iter().max_by_key(|m| m.values.len()) {
        let us = median_us(20, || {
            std::hint::black_box(QTable::solve(&grid, map, &s.pursuer.qlearning));
        });
        let table = QTable::solve(&grid, map, &s.pursuer.qlearning);
        let (sweeps, converged) = table.sweeps();
        println!(
            "  Q-learning solve on the largest map ({}x{} window, {} cells solved): {us:.1} us, {sweeps} sweeps, converged {converged}",
            map.width,
            map.height,
            table.region_cells()
        );
    }
    Ok(())
}
