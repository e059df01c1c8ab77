//! The lower bound (`experiments::bound`) is a bound: no episode of evaders that stand still
//! captures them all in fewer iterations, in any case, on any seed tried; and it has a value
//! whenever the evaders can be captured at all, even when they need more pursuer places
//! together than there are pursuers (the pursuers serve them in turn).

use experiments::run_episode;
use world::{Case, EvaderPolicy, Scenario};

fn scenario(text: &str, static_evaders: bool) -> Scenario {
    let mut s = Scenario::from_toml(text).expect("valid scenario");
    if static_evaders {
        s.evader.policy = EvaderPolicy::Static;
    }
    s
}

/// Runs `seeds` of every case and checks iterations ≥ bound where all were captured;
/// returns the episodes that captured all.
fn check_bound(s: &Scenario, seeds: std::ops::Range<u64>) -> usize {
    let mut captured = 0;
    for case in Case::ALL {
        for seed in seeds.clone() {
            let mut s = s.clone();
            s.organizer.case = case;
            s.seed = seed;
            let run = run_episode(&s, None).expect("episode runs");
            let bound = run
                .lower_bound
                .unwrap_or_else(|| panic!("{} {case} seed {seed}: no bound", s.name));
            if run.result.captured_all {
                captured += 1;
                assert!(
                    run.result.iterations >= bound,
                    "{} {case} seed {seed}: captured all in {} iterations, bound {bound}",
                    s.name,
                    run.result.iterations
                );
            }
        }
    }
    captured
}

#[test]
fn static_evaders_are_never_captured_faster_than_the_bound() {
    let small = scenario(world::scenario::SMALL_TOML, true);
    assert!(check_bound(&small, 1..21) > 50);
    let paper = scenario(world::scenario::PAPER_TOML, true);
    assert!(check_bound(&paper, 1..5) > 10);
    // The faithful reading (pursuers first, a trap checked before the evaders' turn).
    let faithful = include_str!("../../scenarios/small-faithful.toml");
    assert!(check_bound(&scenario(faithful, true), 1..11) > 10);
    // Obstacles: walks go round them.
    let walled = format!(
        "{}\n",
        world::scenario::SMALL_TOML.replace(
            "[world]",
            "[world]\nobstacles = [[10, 10], [10, 11], [10, 12], [11, 12], [12, 12], [20, 5], [21, 5]]"
        )
    );
    assert!(check_bound(&scenario(&walled, true), 1..11) > 10);
}

#[test]
fn the_cases_the_old_assignment_got_wrong() {
    // AGRMF, seed 1, paper setup, static evaders: captured in 40 iterations, where the old
    // one-evader-a-pursuer assignment said 41.
    let mut s = scenario(world::scenario::PAPER_TOML, true);
    s.organizer.case = Case::Agrmf;
    s.seed = 1;
    let run = run_episode(&s, None).unwrap();
    assert!(run.result.captured_all);
    let bound = run.lower_bound.expect("a bound");
    assert!(
        bound <= run.result.iterations,
        "{bound} > {}",
        run.result.iterations
    );

    // d = 4 everywhere on the small grid: 2 evaders need 8 places, there are 6 pursuers. The
    // old assignment had no value; the pursuers capture one evader after the other.
    let mut s = scenario(world::scenario::SMALL_TOML, true);
    s.agents.difficulty_min = 4;
    s.agents.difficulty_max = 4;
    for case in Case::ALL {
        s.organizer.case = case;
        let run = run_episode(&s, None).unwrap();
        let bound = run
            .lower_bound
            .expect("the pursuers can serve the evaders in turn");
        if run.result.captured_all {
            assert!(bound <= run.result.iterations, "{case}");
        }
    }
}
