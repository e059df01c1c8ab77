//! The evader as a sans-I/O state machine: one move per tick, the same move again for a
//! repeated state (so re-sending is safe and the generator is drawn once per tick).

use pursuit_msgs::{Move, WorldState};
use world::{Scenario, StateMismatch};

pub struct EvaderMachine {}

impl EvaderMachine {
    pub fn new(scenario: &Scenario, id: u32) -> Self {
        let _ = (scenario, id);
        todo!()
    }

    pub fn id(&self) -> u32 {
        todo!()
    }

    /// The move for the state's tick; `Ok(None)` once this evader is captured or the episode
    /// is finished. A state older than the last one seen is ignored (`Ok(None)`).
    pub fn on_world_state(&mut self, state: &WorldState) -> Result<Option<Move>, StateMismatch> {
        let _ = state;
        todo!()
    }
}
