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
