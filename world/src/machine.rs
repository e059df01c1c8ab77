//! The world as a deterministic state machine: it owns the positions, publishes the state of
//! each tick, takes one tick's moves and applies them. The node binary and the in-process
//! runner both drive exactly this type.

use crate::grid::{Action, Cell, Grid};
use crate::moves::MoveBook;
use crate::placement::{place, Start};
use crate::rules::{resolve_moves, CaptureRule, Intent, Side, Surroundings};
use crate::scenario::Scenario;
use crate::seeding::{agent_rng, Role};
use crate::trajectory::TrajectoryHasher;
use crate::turns::TurnRules;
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
    turns: TurnRules,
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
    /// Places the agents (see [`crate::placement`]: fixed cells from the scenario, or distinct
    /// free cells drawn from the world's generator, pursuers first, then evaders), then draws
    /// the evaders' difficulties.
    pub fn new(scenario: &Scenario) -> Self {
        let w = &scenario.world;
        let obstacles: Vec<Cell> = w.obstacles.iter().map(|[x, y]| Cell::new(*x, *y)).collect();
        let grid = Grid::with_obstacles(w.width, w.height, &obstacles);
        let mut rng = agent_rng(scenario.seed, Role::World, 0);
        let a = &scenario.agents;
        let Start { pursuers, evaders } = place(&grid, a, &mut rng);
        let difficulties: Vec<u8> = match &a.evader_difficulties {
            Some(ds) => ds.clone(),
            None => (0..a.evaders)
                .map(|_| rng.random_range(a.difficulty_min..=a.difficulty_max))
                .collect(),
        };
        let evaders = evaders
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
            capture: CaptureRule::of(w),
            turns: TurnRules::of(w),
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

    pub fn turn_rules(&self) -> TurnRules {
        self.turns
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

    /// The state of the current tick, as published (in episode 0: the world's driver numbers
    /// the episodes of a run).
    pub fn state(&self) -> WorldState {
        WorldState {
            episode: 0,
            run_id: 0,
            // Stamped by the world's driver, which knows the clock.
            header: Default::default(),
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

    /// Applies one tick's moves (missing ones are `stay`) phase by phase in the turn order,
    /// checking captures as `capture_check` says; an evader captured after a phase does not
    /// move in a later one, and every capture of the step is dated `tick + 1`. Does nothing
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
        let intents = self.intents(book);
        let captured_at = self.tick + 1;
        for (phase, sides) in self.turns.phases().iter().enumerate() {
            // An evader captured after an earlier phase has left the grid and does not move.
            let moving: Vec<Intent> = intents
                .iter()
                .filter(|i| sides.contains(&i.side) && self.is_on_grid(i))
                .copied()
                .collect();
            self.apply_phase(&moving);
            if self.turns.checks_capture_after(phase) {
                report.captured.extend(self.check_captures(captured_at));
            }
        }
        report.captured.sort_unstable();
        self.tick = captured_at;
        self.hash_state();
        report
    }

    /// Every agent on the grid with its move for the tick (missing ones stay): pursuers by id,
    /// then live evaders by id.
    fn intents(&self, book: &MoveBook) -> Vec<Intent> {
        let pursuers = self.pursuers.iter().enumerate().map(|(id, c)| Intent {
            side: Side::Pursuer,
            id: id as u32,
            from: *c,
            action: book
                .action(Side::Pursuer, id as u32)
                .unwrap_or(Action::Stay),
        });
        let evaders = self
            .evaders
            .iter()
            .enumerate()
            .filter(|(_, e)| e.captured_at.is_none())
            .map(|(id, e)| Intent {
                side: Side::Evader,
                id: id as u32,
                from: e.cell,
                action: book.action(Side::Evader, id as u32).unwrap_or(Action::Stay),
            });
        pursuers.chain(evaders).collect()
    }

    fn is_on_grid(&self, intent: &Intent) -> bool {
        intent.side == Side::Pursuer || self.evaders[intent.id as usize].captured_at.is_none()
    }

    /// Resolves one phase's moves against where everybody stands now and applies them.
    fn apply_phase(&mut self, moving: &[Intent]) {
        let mut occupied = vec![false; self.grid.cell_count()];
        let live = self.evaders.iter().filter(|e| e.captured_at.is_none());
        for c in self.pursuers.iter().chain(live.map(|e| &e.cell)) {
            occupied[self.grid.index(*c).expect("agents are on the grid")] = true;
        }
        let grid = &self.grid;
        let is_occupied = |c: Cell| grid.index(c).is_some_and(|i| occupied[i]);
        let rules = self.turns;
        let result = resolve_moves(
            grid,
            &is_occupied,
            moving,
            rules.conflict,
            rules.follow,
            &mut self.rng,
        );
        for (intent, cell) in moving.iter().zip(result) {
            match intent.side {
                Side::Pursuer => self.pursuers[intent.id as usize] = cell,
                Side::Evader => self.evaders[intent.id as usize].cell = cell,
            }
        }
    }

    /// Applies eq. 2 to every live evader where the agents stand now; marks and returns the
    /// captured ones (they leave the grid).
    fn check_captures(&mut self, tick: u64) -> Vec<u32> {
        let mut pursuer_at = vec![false; self.grid.cell_count()];
        for c in &self.pursuers {
            pursuer_at[self.grid.index(*c).expect("on grid")] = true;
        }
        let grid = &self.grid;
        let is_pursuer = |c: Cell| grid.index(c).is_some_and(|i| pursuer_at[i]);
        let mut captured = Vec::new();
        for (id, e) in self.evaders.iter_mut().enumerate() {
            let surrounded =
                || Surroundings::of(grid, e.cell, &is_pursuer).captures(e.difficulty, self.capture);
            if e.captured_at.is_none() && surrounded() {
                e.captured_at = Some(tick);
                captured.push(id as u32);
            }
        }
        captured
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
        let difficulties: Vec<u8> = self.evaders.iter().map(|e| e.difficulty).collect();
        crate::trace::header(&crate::trace::EpisodeHeader {
            scenario,
            case,
            seed,
            width: self.grid.width(),
            height: self.grid.height(),
            obstacles: &self.grid.obstacle_cells(),
            pursuers: self.pursuers.len(),
            difficulties: &difficulties,
        })
    }

    /// One trace line for the current tick; `captured` lists the evaders captured by the step
    /// that led to it.
    pub fn trace_line(&self, captured: &[u32]) -> serde_json::Value {
        crate::trace::state_line(&self.state(), captured)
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

    use crate::scenario::{CaptureCheck, TurnOrder};

    #[test]
    fn random_pursuers_never_start_on_fixed_evaders() {
        // Seed 6 once drew pursuer 18 onto evader 4's (50,50): the fixed evader cells were
        // only marked taken after the random pursuers had been drawn.
        let mut s = Scenario::paper();
        s.seed = 6;
        s.agents.evader_cells = Some((1..=9).map(|i| [10 * i, 10 * i]).collect());
        assert!(distinct_start(&s));
        let w = WorldMachine::new(&s);
        assert_eq!(w.evaders()[4].cell, Cell::new(50, 50));
        for seed in 0..50 {
            s.seed = seed;
            assert!(distinct_start(&s), "seed {seed}");
        }
    }

    /// A world with fixed agents (pursuers `p`, evaders `e` with difficulty `d`) on an open
    /// `w`×`h` grid, under the given turn rules.
    fn world(
        size: (u32, u32),
        p: &[[i32; 2]],
        e: &[[i32; 2]],
        d: u8,
        order: TurnOrder,
        check: CaptureCheck,
    ) -> WorldMachine {
        let mut s = Scenario::default();
        (s.world.width, s.world.height) = size;
        s.world.turn_order = order;
        s.world.capture_check = check;
        s.world.conflict = crate::scenario::ConflictRule::Random;
        s.agents.pursuers = p.len() as u32;
        s.agents.evaders = e.len() as u32;
        s.agents.pursuer_cells = Some(p.to_vec());
        s.agents.evader_cells = Some(e.to_vec());
        s.agents.evader_difficulties = Some(vec![d; e.len()]);
        s.validate().unwrap();
        WorldMachine::new(&s)
    }

    /// One step with the pursuers' and the evaders' actions by id.
    fn step(w: &mut WorldMachine, p: &[Action], e: &[Action]) -> StepReport {
        let mut book = w.move_book();
        for (id, a) in p.iter().enumerate() {
            book.set(Side::Pursuer, id as u32, *a);
        }
        for (id, a) in e.iter().enumerate() {
            book.set(Side::Evader, id as u32, *a);
        }
        w.step(&book)
    }

    const END: CaptureCheck = CaptureCheck::EndOfIteration;
    const EACH: CaptureCheck = CaptureCheck::AfterEachPhase;

    #[test]
    fn the_first_side_takes_a_contested_cell() {
        // Pursuer (1,2) and evader (3,2) both step into (2,2).
        for (order, pursuer, evader) in [
            (TurnOrder::PursuersFirst, [2, 2], [3, 2]),
            (TurnOrder::EvadersFirst, [1, 2], [2, 2]),
        ] {
            let mut w = world((5, 5), &[[1, 2]], &[[3, 2]], 4, order, END);
            step(&mut w, &[Action::Right], &[Action::Left]);
            assert_eq!(
                w.pursuers()[0],
                Cell::new(pursuer[0], pursuer[1]),
                "{order:?}"
            );
            assert_eq!(
                w.evaders()[0].cell,
                Cell::new(evader[0], evader[1]),
                "{order:?}"
            );
        }
    }

    #[test]
    fn the_second_side_may_enter_a_cell_the_first_vacated() {
        // The pursuer leaves (2,2) to the right; the evader behind it steps into (2,2).
        for (order, evader_moved) in [
            (TurnOrder::Simultaneous, false),
            (TurnOrder::PursuersFirst, true),
            (TurnOrder::EvadersFirst, false),
        ] {
            let mut w = world((5, 5), &[[2, 2]], &[[1, 2]], 4, order, END);
            step(&mut w, &[Action::Right], &[Action::Right]);
            assert_eq!(w.pursuers()[0], Cell::new(3, 2), "{order:?}");
            let expected = if evader_moved { 2 } else { 1 };
            assert_eq!(w.evaders()[0].cell, Cell::new(expected, 2), "{order:?}");
        }
        // And the other way round: a pursuer follows an evader that moved first.
        let mut w = world(
            (5, 5),
            &[[1, 2]],
            &[[2, 2]],
            4,
            TurnOrder::EvadersFirst,
            END,
        );
        step(&mut w, &[Action::Right], &[Action::Right]);
        assert_eq!(
            (w.pursuers()[0], w.evaders()[0].cell),
            (Cell::new(2, 2), Cell::new(3, 2))
        );
    }

    #[test]
    fn a_capture_after_the_pursuers_phase_stops_the_evader() {
        // A d=2 evader in the corner; a pursuer steps next to it while it tries to leave.
        let run = |order, check| {
            let mut w = world((5, 5), &[[2, 0]], &[[0, 0]], 2, order, check);
            let report = step(&mut w, &[Action::Left], &[Action::Down]);
            (report.captured, w.evaders()[0].clone())
        };
        let (captured, e) = run(TurnOrder::PursuersFirst, EACH);
        assert_eq!(captured, vec![0]);
        assert_eq!((e.cell, e.captured_at), (Cell::new(0, 0), Some(1)));
        // Checked only at the end, or with everybody moving at once, the evader got away.
        for (order, check) in [
            (TurnOrder::PursuersFirst, END),
            (TurnOrder::Simultaneous, END),
            (TurnOrder::Simultaneous, EACH),
        ] {
            let (captured, e) = run(order, check);
            assert!(captured.is_empty(), "{order:?} {check:?}");
            assert_eq!((e.cell, e.captured_at), (Cell::new(0, 1), None));
        }
    }

    #[test]
    fn a_capture_after_the_evaders_phase_counts_before_the_pursuers_move() {
        // The evader steps to the top edge beside a pursuer, which then steps away.
        let run = |check| {
            let mut w = world(
                (5, 5),
                &[[2, 0]],
                &[[1, 1]],
                2,
                TurnOrder::EvadersFirst,
                check,
            );
            let report = step(&mut w, &[Action::Down], &[Action::Up]);
            assert_eq!(w.pursuers()[0], Cell::new(2, 1));
            (report.captured, w.evaders()[0].clone())
        };
        let (captured, e) = run(EACH);
        assert_eq!(
            (captured, e.cell, e.captured_at),
            (vec![0], Cell::new(1, 0), Some(1))
        );
        let (captured, e) = run(END);
        assert_eq!(
            (captured, e.cell, e.captured_at),
            (vec![], Cell::new(1, 0), None)
        );
    }
}
