//! The world as a deterministic state machine: it owns the positions, publishes the state of
//! each tick, takes one tick's moves and applies them. The node binary and the in-process
//! runner both drive exactly this type.

use crate::grid::{Action, Cell, Grid};
use crate::moves::MoveBook;
use crate::rules::{resolve_moves, CaptureRule, Intent, Side, Surroundings};
use crate::scenario::Scenario;
use crate::seeding::{agent_rng, Role};
use crate::trajectory::TrajectoryHasher;
use pursuit_msgs::{AgentPose, EvaderStatus, WorldState};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EvaderSlot {
    pub cell: Cell,
    pub difficulty: u8,
    pub captured_at: Option<u64>,
}

/// What one step did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StepReport {
    /// The tick the moves were for; the world is now at `tick + 1`.
    pub tick: u64,
    pub captured: Vec<u32>,
    /// Live agents without a move (they stayed).
    pub missing: Vec<(Side, u32)>,
}

/// The end of an episode as the results report it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Outcome {
    pub iterations: u64,
    pub captured_all: bool,
    pub evaders_captured: u32,
    pub trajectory_hash: String,
    pub missed_moves: u32,
}

pub struct WorldMachine {
    grid: Grid,
    capture: CaptureRule,
    conflict: crate::scenario::ConflictRule,
    allow_stay: bool,
    evaders_may_stay: bool,
    max_iterations: u64,
    rng: ChaCha8Rng,
    tick: u64,
    pursuers: Vec<Cell>,
    evaders: Vec<EvaderSlot>,
    hasher: TrajectoryHasher,
    missed_moves: u32,
}

impl WorldMachine {
    /// Places the agents (fixed cells from the scenario, or distinct free cells drawn from the
    /// world's generator: pursuers first, then evaders, then the evaders' difficulties).
    pub fn new(scenario: &Scenario) -> Self {
        let w = &scenario.world;
        let obstacles: Vec<Cell> = w.obstacles.iter().map(|[x, y]| Cell::new(*x, *y)).collect();
        let grid = Grid::with_obstacles(w.width, w.height, &obstacles);
        let mut rng = agent_rng(scenario.seed, Role::World, 0);
        let a = &scenario.agents;
        let mut taken = vec![false; grid.cell_count()];
        for c in &obstacles {
            taken[grid.index(*c).expect("validated")] = true;
        }
        let mut place =
            |fixed: &Option<Vec<[i32; 2]>>, n: u32, rng: &mut ChaCha8Rng| -> Vec<Cell> {
                match fixed {
                    Some(cells) => cells
                        .iter()
                        .map(|[x, y]| {
                            let c = Cell::new(*x, *y);
                            taken[grid.index(c).expect("validated")] = true;
                            c
                        })
                        .collect(),
                    None => (0..n)
                        .map(|_| loop {
                            let i = rng.random_range(0..grid.cell_count());
                            if !taken[i] {
                                taken[i] = true;
                                break grid.cell_at(i);
                            }
                        })
                        .collect(),
                }
            };
        let pursuers = place(&a.pursuer_cells, a.pursuers, &mut rng);
        let evader_cells = place(&a.evader_cells, a.evaders, &mut rng);
        let difficulties: Vec<u8> = match &a.evader_difficulties {
            Some(ds) => ds.clone(),
            None => (0..a.evaders)
                .map(|_| rng.random_range(a.difficulty_min..=a.difficulty_max))
                .collect(),
        };
        let evaders = evader_cells
            .into_iter()
            .zip(difficulties)
            .map(|(cell, difficulty)| EvaderSlot {
                cell,
                difficulty,
                captured_at: None,
            })
            .collect();
        let mut world = Self {
            grid,
            capture: CaptureRule {
                walls_block: w.walls_block,
                requires_pursuer: w.capture_requires_pursuer,
            },
            conflict: w.conflict,
            allow_stay: w.allow_stay,
            evaders_may_stay: w.allow_stay
                || scenario.evader.policy == crate::scenario::EvaderPolicy::Static,
            max_iterations: w.max_iterations,
            rng,
            tick: 0,
            pursuers,
            evaders,
            hasher: TrajectoryHasher::new(),
            missed_moves: 0,
        };
        world.hash_state();
        world
    }

    fn hash_state(&mut self) {
        let ev: Vec<(Cell, bool)> = self
            .evaders
            .iter()
            .map(|e| (e.cell, e.captured_at.is_some()))
            .collect();
        self.hasher.add_state(self.tick, &self.pursuers, &ev);
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn capture_rule(&self) -> CaptureRule {
        self.capture
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn pursuers(&self) -> &[Cell] {
        &self.pursuers
    }

    pub fn evaders(&self) -> &[EvaderSlot] {
        &self.evaders
    }

    pub fn live_evaders(&self) -> Vec<bool> {
        self.evaders
            .iter()
            .map(|e| e.captured_at.is_none())
            .collect()
    }

    pub fn all_captured(&self) -> bool {
        self.evaders.iter().all(|e| e.captured_at.is_some())
    }

    /// Ended: every evader captured, or the iteration cap reached.
    pub fn is_finished(&self) -> bool {
        self.all_captured() || self.tick >= self.max_iterations
    }

    /// An empty move book for the current tick.
    pub fn move_book(&self) -> MoveBook {
        MoveBook::new(
            self.tick,
            self.pursuers.len(),
            self.live_evaders(),
            self.allow_stay,
            self.evaders_may_stay,
        )
    }

    /// The state of the current tick, as published.
    pub fn state(&self) -> WorldState {
        WorldState {
            tick: self.tick,
            width: self.grid.width(),
            height: self.grid.height(),
            pursuers: self
                .pursuers
                .iter()
                .enumerate()
                .map(|(id, c)| AgentPose {
                    id: id as u32,
                    cell: (*c).into(),
                })
                .collect(),
            evaders: self
                .evaders
                .iter()
                .enumerate()
                .map(|(id, e)| EvaderStatus {
                    id: id as u32,
                    cell: e.cell.into(),
                    difficulty: e.difficulty,
                    captured: e.captured_at.is_some(),
                    captured_tick: e.captured_at.unwrap_or(0),
                })
                .collect(),
            finished: self.is_finished(),
        }
    }

    /// Applies one tick's moves (missing ones are `stay`) and checks captures. Does nothing
    /// once the episode is finished.
    pub fn step(&mut self, book: &MoveBook) -> StepReport {
        let mut report = StepReport {
            tick: self.tick,
            ..Default::default()
        };
        if self.is_finished() || book.tick() != self.tick {
            return report;
        }
        report.missing = book.missing();
        self.missed_moves += report.missing.len() as u32;
        let mut intents = Vec::with_capacity(self.pursuers.len() + self.evaders.len());
        for (id, c) in self.pursuers.iter().enumerate() {
            let action = book
                .action(Side::Pursuer, id as u32)
                .unwrap_or(Action::Stay);
            intents.push(Intent {
                side: Side::Pursuer,
                id: id as u32,
                from: *c,
                action,
            });
        }
        let live: Vec<usize> = (0..self.evaders.len())
            .filter(|&i| self.evaders[i].captured_at.is_none())
            .collect();
        for &id in &live {
            let action = book.action(Side::Evader, id as u32).unwrap_or(Action::Stay);
            intents.push(Intent {
                side: Side::Evader,
                id: id as u32,
                from: self.evaders[id].cell,
                action,
            });
        }
        let mut occupied = vec![false; self.grid.cell_count()];
        for i in &intents {
            occupied[self.grid.index(i.from).expect("agents are on the grid")] = true;
        }
        let grid = &self.grid;
        let is_occupied = |c: Cell| grid.index(c).is_some_and(|i| occupied[i]);
        let result = resolve_moves(grid, &is_occupied, &intents, self.conflict, &mut self.rng);
        let n = self.pursuers.len();
        self.pursuers.copy_from_slice(&result[..n]);
        for (k, &id) in live.iter().enumerate() {
            self.evaders[id].cell = result[n + k];
        }
        self.tick += 1;
        let mut pursuer_at = vec![false; self.grid.cell_count()];
        for c in &self.pursuers {
            pursuer_at[self.grid.index(*c).expect("on grid")] = true;
        }
        let grid = &self.grid;
        let is_pursuer = |c: Cell| grid.index(c).is_some_and(|i| pursuer_at[i]);
        for &id in &live {
            let e = &self.evaders[id];
            if Surroundings::of(grid, e.cell, &is_pursuer).captures(e.difficulty, self.capture) {
                report.captured.push(id as u32);
            }
        }
        for &id in &report.captured {
            self.evaders[id as usize].captured_at = Some(self.tick);
        }
        self.hash_state();
        report
    }

    pub fn outcome(&self) -> Outcome {
        Outcome {
            iterations: self.tick,
            captured_all: self.all_captured(),
            evaders_captured: self
                .evaders
                .iter()
                .filter(|e| e.captured_at.is_some())
                .count() as u32,
            trajectory_hash: self.hasher.hex(),
            missed_moves: self.missed_moves,
        }
    }

    /// The first line of a trace (docs/TRACE.md).
    pub fn trace_header(&self, case: &str, seed: u64, scenario: &str) -> serde_json::Value {
        serde_json::json!({
            "type": "episode",
            "scenario": scenario,
            "case": case,
            "seed": seed,
            "width": self.grid.width(),
            "height": self.grid.height(),
            "obstacles": self.grid.obstacle_cells().iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
            "pursuers": self.pursuers.len(),
            "evaders": self.evaders.iter().enumerate()
                .map(|(id, e)| serde_json::json!({"id": id, "difficulty": e.difficulty}))
                .collect::<Vec<_>>(),
        })
    }

    /// One trace line for the current tick; `captured` lists the evaders captured by the step
    /// that led to it.
    pub fn trace_line(&self, captured: &[u32]) -> serde_json::Value {
        serde_json::json!({
            "tick": self.tick,
            "pursuers": self.pursuers.iter().enumerate()
                .map(|(id, c)| serde_json::json!({"id": id, "cell": [c.x, c.y]}))
                .collect::<Vec<_>>(),
            "evaders": self.evaders.iter().enumerate()
                .map(|(id, e)| serde_json::json!({"id": id, "cell": [e.cell.x, e.cell.y], "captured": e.captured_at.is_some()}))
                .collect::<Vec<_>>(),
            "captured": captured,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Drives a world with moves drawn from a generator of its own (every live agent moves
    /// every tick, as without `stay`), so a test can pin the whole trajectory.
    fn scripted(scenario: &Scenario, ticks: u64) -> Outcome {
        let mut w = WorldMachine::new(scenario);
        let mut script = ChaCha8Rng::seed_from_u64(scenario.seed ^ 0x5eed);
        while !w.is_finished() && w.tick() < ticks {
            let mut book = w.move_book();
            for id in 0..w.pursuers().len() as u32 {
                book.set(Side::Pursuer, id, Action::MOVES[script.random_range(0..4)]);
            }
            for id in 0..w.evaders().len() as u32 {
                if w.evaders()[id as usize].captured_at.is_none() {
                    book.set(Side::Evader, id, Action::MOVES[script.random_range(0..4)]);
                }
            }
            w.step(&book);
        }
        w.outcome()
    }

    fn distinct_start(scenario: &Scenario) -> bool {
        let w = WorldMachine::new(scenario);
        let mut cells: Vec<Cell> = w.pursuers().to_vec();
        cells.extend(w.evaders().iter().map(|e| e.cell));
        let n = cells.len();
        cells.sort_by_key(|c| (c.y, c.x));
        cells.dedup();
        cells.len() == n
    }

    /// Pinned before the turn rules and the placement keys existed: their defaults must not
    /// change a single trajectory.
    #[test]
    fn default_rules_keep_their_trajectories() {
        let mut paper = Scenario::paper();
        paper.seed = 3;
        let small = Scenario::from_toml(crate::scenario::SMALL_TOML).unwrap();
        // Crowded: contests, blocked moves and captures every few ticks.
        let mut crowded = small.clone();
        crowded.world.width = 8;
        crowded.world.height = 8;
        crowded.world.obstacles = vec![[3, 3], [4, 3], [0, 7]];
        crowded.agents.pursuers = 20;
        crowded.agents.evaders = 6;
        crowded.agents.difficulty_min = 2;
        crowded.agents.difficulty_max = 4;
        // Fixed evaders, random pursuers, on a seed where no pursuer was drawn onto them.
        let mut fixed = Scenario::paper();
        fixed.agents.evader_cells = Some((1..=9).map(|i| [10 * i, 10 * i]).collect());
        assert!(distinct_start(&fixed));
        let hashes = [paper, small, crowded, fixed].map(|s| scripted(&s, 300).trajectory_hash);
        assert_eq!(
            hashes,
            [
                "d8f137c3f061833e04fe354badde187757a5ddb5d39a6d722707621d34c7497f",
                "a96e06763f9b2068c11c6da67f1e3c4f504c876f11d4ac762b2f8fff5546a4f4",
                "7e571929587efa23c3fb106f05c491168bb80d5d32fddb85191213cd58dfcd7b",
                "fb38eaccdefa1009fd6153fa8797993de7f622f58ad2e6e8e564445645367cb7",
            ]
        );
    }
}
