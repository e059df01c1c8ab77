//! The `learning` evader in a whole in-process episode: the small scenario runs to its end
//! (all captured or the iteration cap) and repeats itself for the same seed.

use experiments::run_episode;
use world::{EvaderPolicy, Scenario};

fn small_with_learning(seed: u64) -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/small.toml");
    let mut s = Scenario::load(std::path::Path::new(path)).expect("small scenario loads");
    s.evader.policy = EvaderPolicy::Learning;
    s.seed = seed;
    s
}

#[test]
fn a_small_episode_with_learning_evaders_finishes_and_repeats() {
    let s = small_with_learning(3);
    let a = run_episode(&s, None).expect("the episode runs").result;
    assert!(
        a.captured_all || a.iterations >= s.world.max_iterations,
        "ended early without capturing everyone: {} iterations",
        a.iterations
    );
    let b = run_episode(&s, None).expect("the episode runs").result;
    assert_eq!(a.trajectory_hash, b.trajectory_hash);
    assert_eq!(a.iterations, b.iterations);
    println!(
        "small, learning evaders, seed 3: {} iterations, {} captured",
        a.iterations, a.evaders_captured
    );
}
