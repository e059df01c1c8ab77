//! Properties of the world's rules that hold whatever the agents do: every agent moves at most
//! one cell per iteration, no two agents ever share a cell, nobody stands on an obstacle or off
//! the grid, and a captured evader never moves again — under every combination of the turn
//! rules, with uniform and clustered evaders.

use proptest::prelude::*;
use pursuit_msgs::Move;
use world::scenario::{CaptureCheck, EvaderPlacement, TurnOrder};
use world::{Action, Cell, Scenario, Side, WorldMachine};

fn scenario(
    width: u32,
    height: u32,
    pursuers: u32,
    evaders: u32,
    obstacles: Vec<[i32; 2]>,
    seed: u64,
    conflict: u8,
) -> Option<Scenario> {
    let mut s = Scenario {
        seed,
        ..Scenario::default()
    };
    s.world.width = width;
    s.world.height = height;
    s.world.obstacles = obstacles
        .into_iter()
        .filter(|[x, y]| (*x as u32) < width && (*y as u32) < height)
        .collect();
    s.world.max_iterations = 60;
    s.world.conflict = match conflict % 3 {
        0 => world::scenario::ConflictRule::Random,
        1 => world::scenario::ConflictRule::PursuersFirst,
        _ => world::scenario::ConflictRule::EvadersFirst,
    };
    s.agents.pursuers = pursuers;
    s.agents.evaders = evaders;
    s.validate().ok().map(|_| s)
}

/// One of the twelve combinations of turn order, following and capture check, with uniform
/// or clustered evaders.
fn set_rules(s: &mut Scenario, rules: u8) {
    s.world.turn_order = match rules % 3 {
        0 => TurnOrder::Simultaneous,
        1 => TurnOrder::PursuersFirst,
        _ => TurnOrder::EvadersFirst,
    };
    s.world.follow = rules / 3 % 2 == 1;
    s.world.capture_check = if rules / 6 % 2 == 1 {
        CaptureCheck::AfterEachPhase
    } else {
        CaptureCheck::EndOfIteration
    };
    if rules / 12 % 2 == 1 {
        s.agents.evader_placement = EvaderPlacement::Clustered;
        s.agents.evader_clusters = 2;
        s.agents.cluster_spread = 1.5;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn moves_keep_the_world_consistent(
        width in 2u32..9, height in 2u32..9, pursuers in 1u32..10, evaders in 1u32..5,
        obstacles in proptest::collection::vec([0i32..9, 0i32..9], 0..6),
        seed in any::<u64>(), conflict in any::<u8>(), rules in 0u8..24,
        actions in proptest::collection::vec(0u8..5, 60 * 14),
    ) {
        let Some(mut s) = scenario(width, height, pursuers, evaders, obstacles, seed, conflict) else { return Ok(()) };
        set_rules(&mut s, rules);
        let mut w = WorldMachine::new(&s);
        let start: std::collections::HashSet<Cell> =
            w.pursuers().iter().copied().chain(w.evaders().iter().map(|e| e.cell)).collect();
        prop_assert_eq!(start.len(), (pursuers + evaders) as usize, "agents share a start cell");
        prop_assert!(start.iter().all(|c| w.grid().is_free(*c)));
        let mut next = actions.into_iter().cycle();
        let mut captured_cells: Vec<Option<Cell>> = vec![None; evaders as usize];
        while !w.is_finished() {
            let before_p = w.pursuers().to_vec();
            let before_e: Vec<Cell> = w.evaders().iter().map(|e| e.cell).collect();
            let mut book = w.move_book();
            for id in 0..pursuers {
                let a = Action::from_code(next.next().unwrap()).unwrap();
                let a = if a == Action::Stay { Action::Up } else { a };
                book.accept(&Move { episode: 0, run_id: 0, tick: w.tick(), role: Move::ROLE_PURSUER, agent_id: id, action: a.code() }).unwrap();
            }
            for (id, e) in w.evaders().iter().enumerate() {
                if e.captured_at.is_none() {
                    let a = Action::from_code(next.next().unwrap()).unwrap();
                    let a = if a == Action::Stay { Action::Left } else { a };
                    book.set(Side::Evader, id as u32, a);
                }
            }
            w.step(&book);
            let grid = w.grid().clone();
            let mut seen = std::collections::HashSet::new();
            for (p, before) in w.pursuers().iter().zip(&before_p) {
                prop_assert!(p.manhattan(*before) <= 1);
                prop_assert!(grid.is_free(*p));
                prop_assert!(seen.insert(*p), "two agents in {:?}", p);
            }
            for (id, (e, before)) in w.evaders().iter().zip(&before_e).enumerate() {
                prop_assert!(e.cell.manhattan(*before) <= 1);
                prop_assert!(grid.is_free(e.cell));
                match captured_cells[id] {
                    Some(c) => prop_assert_eq!(c, e.cell, "a captured evader moved"),
                    None if e.captured_at.is_some() => captured_cells[id] = Some(e.cell),
                    None => prop_assert!(seen.insert(e.cell), "two agents in {:?}", e.cell),
                }
            }
        }
    }
}

#[test]
fn same_seed_same_start_different_seed_different_start() {
    let mut a = Scenario::paper();
    a.seed = 5;
    let b = a.clone();
    let mut c = a.clone();
    c.seed = 6;
    assert_eq!(WorldMachine::new(&a).state(), WorldMachine::new(&b).state());
    assert_ne!(WorldMachine::new(&a).state(), WorldMachine::new(&c).state());
}
