//! The capture step on its own: one random evader of difficulty d and k pursuers placed a
//! few cells from it on the paper's 100×100 grid, one coalition re-formed every `life` ticks
//! with a fresh payoff map. Prints the mean number of ticks to capture per (d, k), so changes
//! to the capture step can be compared without the organizer's grouping in the way.
//!
//! `cargo run --release -p pursuer --example capture_drill -- [trials] [start_radius]`

use evader::EvaderMachine;
use organizer::payoff::{payoff_map, MapLabel, PayoffSource};
use pursuer::{PursuerMachine, PursuerOutput};
use pursuit_msgs::{Coalition, CoalitionAssignment};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use world::{Cell, Scenario, WorldMachine};

fn episode(d: u8, k: u32, start_radius: i32, seed: u64, cap: u64, show: bool) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = Scenario::paper();
    s.seed = seed;
    let e = Cell::new(rng.random_range(15..85), rng.random_range(15..85));
    let mut cells = vec![e];
    while cells.len() < k as usize + 1 {
        let c = Cell::new(
            e.x + rng.random_range(-start_radius..=start_radius),
            e.y + rng.random_range(-start_radius..=start_radius),
        );
        if !cells.contains(&c) {
            cells.push(c);
        }
    }
    s.agents.pursuers = k;
    s.agents.evaders = 1;
    s.agents.evader_cells = Some(vec![[e.x, e.y]]);
    s.agents.pursuer_cells = Some(cells[1..].iter().map(|c| [c.x, c.y]).collect());
    s.agents.evader_difficulties = Some(vec![d]);
    let life = u64::from(s.organizer.life);
    let mut world = WorldMachine::new(&s);
    let mut pursuers: Vec<PursuerMachine> = (0..k)
        .map(|id| PursuerMachine::new(&s, id, pursuer::MemoStore::new()))
        .collect();
    let mut ev = EvaderMachine::new(&s, 0);
    let ids: Vec<u32> = (0..k).collect();
    let mut round = 0u32;
    while !world.is_finished() && world.tick() < cap {
        let state = world.state();
        let mut book = world.move_book();
        let mut outs = Vec::new();
        for p in &mut pursuers {
            outs.extend(p.on_world_state(&state).expect("state"));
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
            let src = [PayoffSource {
                cell: world.evaders()[0].cell,
                reward: f64::from(d),
                priority: 1.0,
            }];
            let label = MapLabel {
                round,
                group_id: 0,
                pursuer_ids: &ids,
            };
            let m = payoff_map(world.grid(), &src, s.payoff.sigma, s.payoff.margin(), label);
            for p in &mut pursuers {
                outs.extend(p.on_assignment(&a).expect("assignment"));
                outs.extend(p.on_payoff_map(&m).expect("map"));
            }
            round += 1;
        }
        for o in outs {
            if let PursuerOutput::Move(m) = o {
                book.accept(&m).expect("pursuer move");
            }
        }
        if let Some(m) = ev.on_world_state(&state).expect("evader") {
            book.accept(&m).expect("evader move");
        }
        if show {
            let e = world.evaders()[0].cell;
            println!("tick {}", state.tick);
            for y in e.y - 4..=e.y + 4 {
                let row: String = (e.x - 6..=e.x + 6)
                    .map(|x| {
                        let c = Cell::new(x, y);
                        if c == e {
                            'E'
                        } else if let Some(i) = world.pursuers().iter().position(|p| *p == c) {
                            char::from_digit(i as u32, 36).unwrap_or('P')
                        } else {
                            '.'
                        }
                    })
                    .collect();
                println!("  {row}");
            }
        }
        world.step(&book);
    }
    world.tick()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let trials: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let radius: i32 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(6);
    let cap = 400;
    if let Some(seed) = args.get(3).and_then(|a| a.parse().ok()) {
        let t = episode(4, 4, radius, seed, cap, true);
        println!("captured after {t}");
        return;
    }
    for d in 2..=4u8 {
        for k in [u32::from(d), u32::from(d) + 1, u32::from(d) + 2] {
            let ticks: Vec<u64> = (0..trials)
                .map(|t| {
                    episode(
                        d,
                        k,
                        radius,
                        1000 * u64::from(d) + 10 * u64::from(k) + t,
                        cap,
                        false,
                    )
                })
                .collect();
            let mean = ticks.iter().sum::<u64>() as f64 / trials as f64;
            let mut sorted = ticks.clone();
            sorted.sort_unstable();
            let failed = ticks.iter().filter(|&&t| t >= cap).count();
            println!(
                "d={d} k={k}: mean {mean:6.1} median {:4} p90 {:4} capped {failed}/{trials}",
                sorted[sorted.len() / 2],
                sorted[sorted.len() * 9 / 10]
            );
        }
    }
}
