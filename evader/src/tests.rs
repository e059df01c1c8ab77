use crate::policy;
use crate::EvaderMachine;
use pursuit_msgs::{AgentPose, EvaderStatus, GridCell, Move, WorldState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use world::{Action, Cell, EvaderPolicy, Grid, Scenario, StateView};

/// A scenario of `w`×`h` with the given agents at fixed cells.
fn scenario(
    w: u32,
    h: u32,
    pursuers: &[(i32, i32)],
    evaders: &[(i32, i32)],
    extra: &str,
) -> Scenario {
    let cells = |v: &[(i32, i32)]| {
        v.iter()
            .map(|(x, y)| format!("[{x}, {y}]"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = format!(
        "seed = 7\n{extra}\n[world]\nwidth = {w}\nheight = {h}\n[agents]\npursuers = {}\nevaders = {}\n\
         pursuer_cells = [{}]\nevader_cells = [{}]\nevader_difficulties = [{}]\n",
        pursuers.len(),
        evaders.len(),
        cells(pursuers),
        cells(evaders),
        vec!["2"; evaders.len()].join(", "),
    );
    Scenario::from_toml(&text).expect("test scenario is valid")
}

fn state(tick: u64, w: u32, h: u32, pursuers: &[(i32, i32)], evaders: &[(i32, i32)]) -> WorldState {
    WorldState {
        episode: 0,
        run_id: 0,
        header: Default::default(),
        tick,
        width: w,
        height: h,
        pursuers: pursuers
            .iter()
            .enumerate()
            .map(|(i, (x, y))| AgentPose {
                id: i as u32,
                cell: GridCell::new(*x, *y),
            })
            .collect(),
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, (x, y))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: 2,
                captured: false,
                captured_tick: 0,
            })
            .collect(),
        finished: false,
    }
}

fn action(m: &Move) -> Action {
    Action::from_code(m.action).expect("valid code")
}

#[test]
fn random_is_uniform_among_legal_moves_only() {
    // Evader at (1,1) in a 3x3 grid, pursuer above it: open moves are down, left and right.
    let p = [(1, 0)];
    let e = [(1, 1)];
    let s = scenario(3, 3, &p, &e, "");
    let grid = Grid::new(3, 3);
    let view = StateView::new(&s, &grid, &state(0, 3, 3, &p, &e)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut counts = [0u32; 5];
    let n = 9000;
    for _ in 0..n {
        counts[policy::random(&view, Cell::new(1, 1), &mut rng) as usize] += 1;
    }
    assert_eq!(counts[Action::Up as usize], 0);
    assert_eq!(counts[Action::Stay as usize], 0);
    for a in [Action::Down, Action::Left, Action::Right] {
        let share = f64::from(counts[a as usize]) / f64::from(n);
        assert!((share - 1.0 / 3.0).abs() < 0.03, "{a:?}: {share}");
    }
}

#[test]
fn random_without_open_moves_bumps() {
    // Corner (0,0) with pursuers right and below: no open move, so a move that bumps.
    let p = [(1, 0), (0, 1)];
    let e = [(0, 0)];
    let s = scenario(3, 3, &p, &e, "");
    let mut m = EvaderMachine::new(&s, 0);
    let mv = m.on_world_state(&state(0, 3, 3, &p, &e)).unwrap().unwrap();
    let a = action(&mv);
    assert_ne!(a, Action::Stay, "stay is not allowed in this scenario");
    let to = Cell::new(0, 0).step(a);
    assert!(!Grid::new(3, 3).contains(to) || p.contains(&(to.x, to.y)));
}

#[test]
fn flee_increases_distance() {
    let p = [(5, 4), (4, 5)];
    let e = [(5, 5)];
    let s = scenario(
        11,
        11,
        &p,
        &e,
        "[evader]\npolicy = \"flee\"\nflee_radius = 5",
    );
    let mut m = EvaderMachine::new(&s, 0);
    let mv = m
        .on_world_state(&state(0, 11, 11, &p, &e))
        .unwrap()
        .unwrap();
    let to = Cell::new(5, 5).step(action(&mv));
    // Right and down both keep min distance 2; they tie on the sum as well.
    assert!(to == Cell::new(6, 5) || to == Cell::new(5, 6), "{to:?}");
    let before = p
        .iter()
        .map(|(x, y)| Cell::new(*x, *y).manhattan(Cell::new(5, 5)))
        .min();
    let after = p.iter().map(|(x, y)| Cell::new(*x, *y).manhattan(to)).min();
    assert!(after > before);
}

#[test]
fn flee_prefers_the_larger_sum_on_equal_minimum() {
    // Down, left and right all keep the nearest pursuer 3 away; left is farthest from both.
    let p = [(5, 3), (8, 6)];
    let e = [(5, 5)];
    let s = scenario(
        11,
        11,
        &p,
        &e,
        "[evader]\npolicy = \"flee\"\nflee_radius = 5",
    );
    for seed in 0..10 {
        let mut s = s.clone();
        s.seed = seed;
        let mut m = EvaderMachine::new(&s, 0);
        let mv = m
            .on_world_state(&state(0, 11, 11, &p, &e))
            .unwrap()
            .unwrap();
        assert_eq!(action(&mv), Action::Left);
    }
}

#[test]
fn flee_without_pursuers_in_range_moves_at_random() {
    let p = [(0, 0)];
    let e = [(9, 9)];
    let s = scenario(
        12,
        12,
        &p,
        &e,
        "[evader]\npolicy = \"flee\"\nflee_radius = 3",
    );
    let grid = Grid::new(12, 12);
    let view = StateView::new(&s, &grid, &state(0, 12, 12, &p, &e)).unwrap();
    let mut seen = std::collections::HashSet::new();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..200 {
        seen.insert(policy::flee(&view, Cell::new(9, 9), 3, &mut rng));
    }
    assert_eq!(seen.len(), 4, "all four moves occur: {seen:?}");
}

#[test]
fn static_stays() {
    let p = [(0, 0)];
    let e = [(2, 2)];
    let s = scenario(5, 5, &p, &e, "[evader]\npolicy = \"static\"");
    let mut m = EvaderMachine::new(&s, 0);
    for t in 0..5 {
        let mv = m.on_world_state(&state(t, 5, 5, &p, &e)).unwrap().unwrap();
        assert_eq!(mv.action, Move::ACTION_STAY);
        assert_eq!((mv.tick, mv.role, mv.agent_id), (t, Move::ROLE_EVADER, 0));
    }
}

#[test]
fn repeated_state_returns_the_cached_move_and_old_states_are_ignored() {
    let p = [(0, 0)];
    let e = [(5, 5)];
    let s = scenario(11, 11, &p, &e, "");
    let mut m = EvaderMachine::new(&s, 0);
    let mut reference = EvaderMachine::new(&s, 0);
    let s0 = state(0, 11, 11, &p, &e);
    let s1 = state(1, 11, 11, &p, &e);
    let first = m.on_world_state(&s0).unwrap();
    for _ in 0..5 {
        assert_eq!(m.on_world_state(&s0).unwrap(), first);
    }
    let second = m.on_world_state(&s1).unwrap();
    assert_eq!(m.on_world_state(&s0).unwrap(), None);
    // The repeats drew nothing: the stream matches an evader that saw each tick once.
    assert_eq!(reference.on_world_state(&s0).unwrap(), first);
    assert_eq!(reference.on_world_state(&s1).unwrap(), second);
}

#[test]
fn determinism_per_seed() {
    let p = [(0, 0)];
    let e = [(5, 5)];
    let run = |seed: u64| {
        let mut s = scenario(11, 11, &p, &e, "");
        s.seed = seed;
        let mut m = EvaderMachine::new(&s, 0);
        (0..40)
            .map(|t| {
                m.on_world_state(&state(t, 11, 11, &p, &e))
                    .unwrap()
                    .unwrap()
                    .action
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}

#[test]
fn captured_finished_and_mismatched_states() {
    let p = [(0, 0)];
    let e = [(5, 5)];
    let s = scenario(11, 11, &p, &e, "");
    let mut m = EvaderMachine::new(&s, 0);
    let mut st = state(0, 11, 11, &p, &e);
    st.evaders[0].captured = true;
    assert_eq!(m.on_world_state(&st).unwrap(), None);
    let mut st = state(1, 11, 11, &p, &e);
    st.finished = true;
    assert_eq!(m.on_world_state(&st).unwrap(), None);
    let mut bad = state(2, 11, 11, &p, &e);
    bad.width = 12;
    assert!(m.on_world_state(&bad).is_err());
    let mut bad = state(2, 11, 11, &p, &e);
    bad.evaders[0].cell = GridCell::new(40, 0);
    assert!(m.on_world_state(&bad).is_err());
    // An id the scenario does not have is an error, not a panic.
    let mut ghost = EvaderMachine::new(&s, 3);
    assert!(ghost.on_world_state(&state(0, 11, 11, &p, &e)).is_err());
}

#[test]
fn policy_names_reach_the_machine() {
    assert_eq!("flee".parse::<EvaderPolicy>(), Ok(EvaderPolicy::Flee));
}

// ---- learning ----

use crate::learning::{Planner, Window};
use std::collections::HashMap;
use world::scenario::LearningConfig;

const LEARNING: &str = "[evader]\npolicy = \"learning\"";

/// One `learning` decision of a fresh machine for evader 0 at tick 0.
fn learning_move(s: &Scenario, w: u32, h: u32, p: &[(i32, i32)], e: &[(i32, i32)]) -> Action {
    let mut m = EvaderMachine::new(s, 0);
    action(&m.on_world_state(&state(0, w, h, p, e)).unwrap().unwrap())
}

#[test]
fn learning_moves_away_from_one_adjacent_pursuer() {
    // The pursuer is just above: down leads away; left and right only sideways.
    let p = [(10, 9)];
    let e = [(10, 10)];
    for seed in 0..10 {
        let mut s = scenario(21, 21, &p, &e, LEARNING);
        s.seed = seed;
        assert_eq!(
            learning_move(&s, 21, 21, &p, &e),
            Action::Down,
            "seed {seed}"
        );
    }
}

#[test]
fn learning_between_two_pursuers_escapes_sideways() {
    // Pursuers two cells left and right: up and down are mirror images and both beat
    // stepping towards either pursuer; the draw picks between them.
    let p = [(8, 10), (12, 10)];
    let e = [(10, 10)];
    let mut seen = std::collections::HashSet::new();
    for seed in 0..40 {
        let mut s = scenario(21, 21, &p, &e, LEARNING);
        s.seed = seed;
        let a = learning_move(&s, 21, 21, &p, &e);
        assert!(a == Action::Up || a == Action::Down, "seed {seed}: {a:?}");
        seen.insert(a);
    }
    assert_eq!(seen.len(), 2, "the mirror-image moves tie: {seen:?}");
}

/// A corridor along row 2 of a 15×5 grid, walled by obstacle rows 1 and 3.
fn corridor(pursuer: (i32, i32), evader: (i32, i32)) -> Scenario {
    let mut s = scenario(15, 5, &[pursuer], &[evader], LEARNING);
    s.world.obstacles = (0..15).flat_map(|x| [[x, 1], [x, 3]]).collect();
    s.validate().expect("corridor scenario is valid");
    s
}

#[test]
fn learning_in_a_corridor_takes_the_side_without_the_pursuer() {
    for (pursuer, away) in [((4, 2), Action::Right), ((10, 2), Action::Left)] {
        let (p, e) = ([pursuer], [(7, 2)]);
        let s = corridor(pursuer, e[0]);
        for seed in 0..5 {
            let mut s = s.clone();
            s.seed = seed;
            assert_eq!(
                learning_move(&s, 15, 5, &p, &e),
                away,
                "{pursuer:?} seed {seed}"
            );
        }
    }
}

#[test]
fn learning_without_pursuers_in_range_is_random() {
    let p = [(0, 0)];
    let e = [(9, 9)];
    let s = scenario(12, 12, &p, &e, "");
    let grid = Grid::new(12, 12);
    let view = StateView::new(&s, &grid, &state(0, 12, 12, &p, &e)).unwrap();
    let cfg = LearningConfig {
        radius: 3,
        ..LearningConfig::default()
    };
    let mut planner = Planner::new();
    let mut a = ChaCha8Rng::seed_from_u64(5);
    let mut b = ChaCha8Rng::seed_from_u64(5);
    let mut counts = [0u32; 5];
    for _ in 0..400 {
        let l = policy::learning(&view, Cell::new(9, 9), &cfg, &mut planner, &mut a);
        assert_eq!(l, policy::random(&view, Cell::new(9, 9), &mut b));
        counts[l as usize] += 1;
    }
    assert!(counts[..4].iter().all(|n| *n > 60), "{counts:?}");
    // A radius that reaches the pursuer (Chebyshev 9) makes it plan instead.
    let near = LearningConfig {
        radius: 9,
        ..LearningConfig::default()
    };
    assert!(crate::learning::sees_pursuer(
        &grid,
        &view.pursuers,
        Cell::new(9, 9),
        9
    ));
    assert!(!crate::learning::sees_pursuer(
        &grid,
        &view.pursuers,
        Cell::new(9, 9),
        8
    ));
    let l = policy::learning(&view, Cell::new(9, 9), &near, &mut planner, &mut a);
    assert!(l == Action::Down || l == Action::Right, "{l:?}");
}

#[test]
fn learning_without_open_moves_holds() {
    let p = [(1, 0), (0, 1)];
    let e = [(0, 0)];
    let s = scenario(3, 3, &p, &e, LEARNING);
    let mv = learning_move(&s, 3, 3, &p, &e);
    let to = Cell::new(0, 0).step(mv);
    assert!(
        !Grid::new(3, 3).contains(to) || p.contains(&(to.x, to.y)),
        "{mv:?}"
    );
}

/// Q* by textbook (Jacobi) value iteration, written from the model's definition without the
/// planner's tables: danger from the pursuers in the window, bumps keep the evader in place,
/// a move out of the window pays the danger of the cell entered and ends.
fn brute_force_q(
    grid: &Grid,
    pursuers: &[Cell],
    at: Cell,
    cfg: &LearningConfig,
) -> HashMap<(Cell, Action), f64> {
    let r = cfg.radius as i32;
    let inside = |c: Cell| grid.contains(c) && (c.x - at.x).abs() <= r && (c.y - at.y).abs() <= r;
    let seen: Vec<Cell> = pursuers.iter().copied().filter(|p| inside(*p)).collect();
    let reward = |c: Cell| {
        -seen
            .iter()
            .map(|p| {
                let d2 = f64::from((c.x - p.x).pow(2) + (c.y - p.y).pow(2));
                (-d2 / (2.0 * cfg.sigma * cfg.sigma)).exp()
            })
            .sum::<f64>()
    };
    let cells: Vec<Cell> = (0..grid.height() as i32)
        .flat_map(|y| (0..grid.width() as i32).map(move |x| Cell::new(x, y)))
        .filter(|c| inside(*c) && grid.is_free(*c))
        .collect();
    let mut v: HashMap<Cell, f64> = cells.iter().map(|c| (*c, 0.0)).collect();
    let q_of = |v: &HashMap<Cell, f64>, c: Cell, a: Action| {
        let to = c.step(a);
        if !grid.is_free(to) {
            reward(c) + cfg.discount * v[&c]
        } else if inside(to) {
            reward(to) + cfg.discount * v[&to]
        } else {
            reward(to)
        }
    };
    for _ in 0..2000 {
        let old = v.clone();
        for c in &cells {
            let best = Action::MOVES
                .iter()
                .map(|a| q_of(&old, *c, *a))
                .fold(f64::NEG_INFINITY, f64::max);
            v.insert(*c, best);
        }
    }
    cells
        .iter()
        .flat_map(|c| Action::MOVES.map(|a| ((*c, a), q_of(&v, *c, a))))
        .collect()
}

#[test]
fn learning_solver_matches_brute_force_value_iteration() {
    // A 9×7 grid with two obstacles; radius 2 around (3, 3) gives a 5×5 window with exits on
    // every side, a wall-free interior and obstacles in it; one pursuer is in the window and
    // one outside it (ignored).
    let grid = Grid::with_obstacles(9, 7, &[Cell::new(2, 2), Cell::new(4, 4)]);
    let pursuers = [Cell::new(5, 2), Cell::new(8, 6)];
    let at = Cell::new(3, 3);
    let cfg = LearningConfig {
        radius: 2,
        sigma: 1.5,
        discount: 0.8,
        max_sweeps: 100_000,
    };
    let mut planner = Planner::new();
    planner.solve_to(&grid, &pursuers, at, &cfg, 1e-14);
    assert!(planner.converged());
    let expected = brute_force_q(&grid, &pursuers, at, &cfg);
    assert!(expected.len() > 60);
    for ((c, a), want) in &expected {
        let got = planner.q(*c, *a).unwrap();
        assert!(
            (got - want).abs() < 1e-9,
            "Q({c:?}, {a:?}) = {got}, want {want}"
        );
    }
    // A window clipped by the grid's walls (corner) as well.
    let at = Cell::new(0, 6);
    let cfg = LearningConfig { radius: 3, ..cfg };
    let pursuers = [Cell::new(2, 5)];
    planner.solve_to(&grid, &pursuers, at, &cfg, 1e-14);
    for ((c, a), want) in &brute_force_q(&grid, &pursuers, at, &cfg) {
        let got = planner.q(*c, *a).unwrap();
        assert!(
            (got - want).abs() < 1e-9,
            "Q({c:?}, {a:?}) = {got}, want {want}"
        );
    }
}

#[test]
fn learning_solver_converges_within_the_default_sweeps_and_its_bound() {
    // The default window (21×21) with a crowd of pursuers around the evader.
    let grid = Grid::new(40, 40);
    let at = Cell::new(20, 20);
    let pursuers: Vec<Cell> = [(17, 20), (23, 21), (20, 15), (21, 26), (12, 12), (29, 28)]
        .iter()
        .map(|(x, y)| Cell::new(*x, *y))
        .collect();
    let cfg = LearningConfig::default();
    let mut planner = Planner::new();
    planner.solve(&grid, &pursuers, at, &cfg);
    assert!(planner.converged(), "{} sweeps", planner.sweeps());
    assert!(planner.sweeps() < cfg.max_sweeps);
    assert_eq!(
        planner.window(),
        Window {
            x0: 10,
            y0: 10,
            x1: 30,
            y1: 30
        }
    );
    let bound = planner.error_bound();
    assert!(bound <= 4.0 * crate::learning::TOLERANCE * planner.peak() + 1e-15);
    let expected = brute_force_q(&grid, &pursuers, at, &cfg);
    let worst = expected
        .iter()
        .map(|((c, a), want)| (planner.q(*c, *a).unwrap() - want).abs())
        .fold(0.0f64, f64::max);
    // Rounding aside: the brute force adds the same terms in another order.
    assert!(
        worst <= bound + 1e-12,
        "error {worst} beyond the bound {bound}"
    );
    println!(
        "21x21 window, {} pursuers: {} sweeps, error {worst:.2e} (bound {bound:.2e})",
        pursuers.len(),
        planner.sweeps()
    );
}

#[test]
fn learning_is_cheap_enough_for_nine_evaders() {
    // Not an assertion on time (machines differ): a figure to read with --nocapture.
    let grid = Grid::new(100, 100);
    let pursuers: Vec<Cell> = (0..33)
        .map(|i| Cell::new((i * 37) % 100, (i * 61) % 100))
        .collect();
    let cfg = LearningConfig::default();
    let mut planner = Planner::new();
    let evaders: Vec<Cell> = (0..9).map(|i| Cell::new(10 + i * 9, 50)).collect();
    let started = std::time::Instant::now();
    let ticks = 20;
    let mut sweeps = 0;
    for _ in 0..ticks {
        for e in &evaders {
            planner.solve(&grid, &pursuers, *e, &cfg);
            sweeps += planner.sweeps();
        }
    }
    println!(
        "9 evaders, 21x21 windows: {:.3} ms per tick, {:.1} sweeps per solve",
        started.elapsed().as_secs_f64() * 1e3 / f64::from(ticks),
        f64::from(sweeps) / f64::from(ticks * 9)
    );
}

#[test]
fn learning_same_seed_and_states_give_the_same_moves() {
    // The pursuers close in from two sides over the ticks; the evader's answers are a
    // function of the seed and the states only (and a repeat of a tick repeats its answer).
    let e = [(10, 10)];
    let states: Vec<WorldState> = (0..12)
        .map(|t| {
            let p = [
                (3 + t as i32 / 2, 10),
                (17 - t as i32 / 2, 10),
                (10, 2 + t as i32 / 3),
            ];
            state(t, 21, 21, &p, &e)
        })
        .collect();
    let run = |seed: u64| {
        let mut s = scenario(21, 21, &[(3, 10), (17, 10), (10, 2)], &e, LEARNING);
        s.seed = seed;
        let mut m = EvaderMachine::new(&s, 0);
        states
            .iter()
            .map(|st| {
                let first = m.on_world_state(st).unwrap();
                assert_eq!(m.on_world_state(st).unwrap(), first);
                first.unwrap().action
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(3), run(3));
    assert_eq!(run(4), run(4));
}
