//! The evader as a sans-I/O state machine: one move per tick, the same move again for a
//! repeated state (so re-sending is safe and the generator is drawn once per tick).

use crate::learning::Planner;
use crate::policy;
use pursuit_msgs::{Move, WorldState};
use rand_chacha::ChaCha8Rng;
use world::scenario::EvaderConfig;
use world::seeding::{agent_rng, Role};
use world::{Cell, Grid, Scenario, StateMismatch, StateView};

pub struct EvaderMachine {
    id: u32,
    scenario: Scenario,
    grid: Grid,
    config: EvaderConfig,
    /// The `learning` policy's buffers, kept so that a tick does not allocate.
    planner: Planner,
    rng: ChaCha8Rng,
    /// The newest tick answered and its answer: a repeat of that tick gets the same answer
    /// without touching the generator, so the stream depends only on the ticks seen.
    last: Option<(u64, Option<Move>)>,
}

impl EvaderMachine {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        let w = &scenario.world;
        let obstacles: Vec<Cell> = w.obstacles.iter().map(|[x, y]| Cell::new(*x, *y)).collect();
        Self {
            id,
            scenario: scenario.clone(),
            grid: Grid::with_obstacles(w.width, w.height, &obstacles),
            config: scenario.evader.clone(),
            planner: Planner::new(),
            rng: agent_rng(scenario.seed, Role::Evader, id),
            last: None,
        }
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// The move for the state's tick; `Ok(None)` once this evader is captured or the episode
    /// is finished. A state older than the last one seen is ignored (`Ok(None)`).
    pub fn on_world_state(&mut self, state: &WorldState) -> Result<Option<Move>, StateMismatch> {
        let view = StateView::new(&self.scenario, &self.grid, state)?;
        let me = *view
            .evaders
            .get(self.id as usize)
            .ok_or_else(|| StateMismatch(format!("no evader with id {}", self.id)))?;
        match &self.last {
            Some((tick, _)) if state.tick < *tick => return Ok(None),
            Some((tick, answer)) if state.tick == *tick => return Ok(*answer),
            _ => {}
        }
        let answer = if state.finished || me.captured {
            None
        } else {
            let action = policy::choose(
                &self.config,
                &mut self.planner,
                &view,
                me.cell,
                &mut self.rng,
            );
            Some(Move {
                episode: 0,
                run_id: 0,
                tick: state.tick,
                role: Move::ROLE_EVADER,
                agent_id: self.id,
                action: action.code(),
            })
        };
        self.last = Some((state.tick, answer));
        Ok(answer)
    }
}
