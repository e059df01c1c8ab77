//! The capture step end to end: one evader and a coalition of pursuers started near it,
//! driven through the real world rules, with a fresh assignment and payoff map every life.
//! Every episode must end in a capture well before the cap (no timing involved: ticks are
//! counted, not measured).

use evader::EvaderMachine;
use organizer::payoff::{payoff_map, MapLabel, PayoffSource};
use pursuer::{PursuerMachine, PursuerOutput};
use pursuit_msgs::{Coalition, CoalitionAssignment};
use world::{EvaderPolicy, Scenario, WorldMachine};

/// Ticks until the evader at (20,20) of a 40×40 grid is caught, or `None` at the cap.
fn capture_ticks(d: u8, pursuers: &[[i32; 2]], policy: EvaderPolicy, seed: u64) -> Option<u64> {
    let mut s = Scenario::paper();
    s.seed = seed;
    s.world.width = 40;
    s.world.height = 40;
    s.world.max_iterations = 300;
    s.evader.policy = policy;
    s.agents.pursuers = pursuers.len() as u32;
    s.agents.evaders = 1;
    s.agents.pursuer_cells = Some(pursuers.to_vec());
    s.agents.evader_cells = Some(vec![[20, 20]]);
    s.agents.evader_difficulties = Some(vec![d]);
    let life = u64::from(s.organizer.life);
    let ids: Vec<u32> = (0..pursuers.len() as u32).collect();
    let mut world = WorldMachine::new(&s);
    let mut team: Vec<PursuerMachine> = ids
        .iter()
        .map(|&i| PursuerMachine::new(&s, i, pursuer::MemoStore::new()))
        .collect();
    let mut evader = EvaderMachine::new(&s, 0);
    let mut round = 0;
    while !world.is_finished() {
        let state = world.state();
        let mut book = world.move_book();
        let mut out = Vec::new();
        for p in &mut team {
            out.extend(p.on_world_state(&state).expect("state"));
        }
        if state.tick.is_multiple_of(life) {
            let a = CoalitionAssignment {
                episode: 0,
                run_id: 0,
                round,
                tick: state.tick,
                expires_tick: state.tick + life,
                flexibility: 0,
                flexibility_retargets: 0,
                coalitions: vec![Coalition {
                    group_id: 0,
                    evader_ids: vec![0],
                    pursuer_ids: ids.clone(),
                }],
            };
            let source = PayoffSource {
                cell: world.evaders()[0].cell,
                reward: f64::from(d),
                priority: 1.0,
            };
            let label = MapLabel {
                round,
                group_id: 0,
                pursuer_ids: &ids,
            };
            let m = payoff_map(world.grid(), &[source], 1.0, s.payoff.margin(), label);
            for p in &mut team {
                out.extend(p.on_assignment(&a).expect("assignment"));
                out.extend(p.on_payoff_map(&m).expect("map"));
            }
            round += 1;
        }
        for o in out {
            if let PursuerOutput::Move(m) = o {
                book.accept(&m).expect("a legal pursuer move");
            }
        }
        if let Some(m) = evader.on_world_state(&state).expect("state") {
            book.accept(&m).expect("a legal evader move");
        }
        world.step(&book);
    }
    world.all_captured().then(|| world.tick())
}

const AROUND: [[i32; 2]; 6] = [[14, 20], [26, 20], [20, 14], [20, 26], [15, 15], [25, 25]];

#[test]
fn random_evaders_of_every_difficulty_are_caught() {
    for d in 2..=4u8 {
        let mut total = 0;
        for seed in 0..12 {
            let k = usize::from(d) + 1;
            let t = capture_ticks(d, &AROUND[..k], EvaderPolicy::Random, seed);
            let t = t.unwrap_or_else(|| panic!("d={d} seed {seed}: not caught in 300 ticks"));
            total += t;
        }
        // Six cells away: about five ticks to arrive, a few more to box it in (the mean is
        // 9 to 13 ticks; the bound leaves room for changes that do not break the step).
        assert!(total / 12 < 25, "d={d}: mean {} ticks", total / 12);
    }
}

#[test]
fn a_static_evader_is_caught_on_arrival() {
    let t = capture_ticks(4, &AROUND[..4], EvaderPolicy::Static, 1).expect("caught");
    // Every pursuer is five steps from a side of its own: they arrive together.
    assert!(t <= 6, "{t} ticks");
}

#[test]
fn a_fleeing_evader_is_caught_too() {
    for seed in 0..6 {
        assert!(
            capture_ticks(2, &AROUND[..4], EvaderPolicy::Flee, seed).is_some(),
            "seed {seed}"
        );
    }
}
