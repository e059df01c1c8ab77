//! The trajectory hash: SHA-256 over every state of the episode, so two runs of the same
//! scenario by different means (in-process, separate processes, replay of a bag) can be
//! compared bit for bit. Layout per state, all little-endian: tick (u64), then per pursuer in
//! id order x, y (i32, i32), then per evader in id order x, y (i32, i32) and captured (u8).
//! States are hashed from tick 0 (the start cells) to the final tick.

use crate::grid::Cell;
use pursuit_msgs::WorldState;
use sha2::{Digest, Sha256};

#[derive(Clone, Default)]
pub struct TrajectoryHasher {
    hasher: Sha256,
}

impl TrajectoryHasher {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn add_state(&mut self, tick: u64, pursuers: &[Cell], evaders: &[(Cell, bool)]) {
        self.hasher.update(tick.to_le_bytes());
        for c in pursuers {
            self.hasher.update(c.x.to_le_bytes());
            self.hasher.update(c.y.to_le_bytes());
        }
        for (c, captured) in evaders {
            self.hasher.update(c.x.to_le_bytes());
            self.hasher.update(c.y.to_le_bytes());
            self.hasher.update([u8::from(*captured)]);
        }
    }

    /// Adds a published state, pursuers and evaders in the order the message lists them (the
    /// world publishes them in id order). A bag replay hashes the recorded states this way and
    /// gets the world's own hash, since both go through [`Self::add_state`].
    pub fn add_world_state(&mut self, state: &WorldState) {
        let pursuers: Vec<Cell> = state.pursuers.iter().map(|p| p.cell.into()).collect();
        let evaders: Vec<(Cell, bool)> = state
            .evaders
            .iter()
            .map(|e| (e.cell.into(), e.captured))
            .collect();
        self.add_state(state.tick, &pursuers, &evaders);
    }

    /// The hex digest of everything added so far.
    pub fn hex(&self) -> String {
        hex::encode(self.hasher.clone().finalize())
    }
}

/// The trajectory hash of a whole episode given as its states, tick 0 first.
pub fn hash_of_states<'a>(states: impl IntoIterator<Item = &'a WorldState>) -> String {
    let mut h = TrajectoryHasher::new();
    for s in states {
        h.add_world_state(s);
    }
    h.hex()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Scenario, WorldMachine};

    /// A replay hashes the published states; the world hashes its own positions. Both must
    /// give the same digest, tick for tick.
    #[test]
    fn the_published_states_hash_like_the_world() {
        let mut scenario = Scenario::paper();
        scenario.seed = 5;
        let mut world = WorldMachine::new(&scenario);
        let mut states = vec![world.state()];
        for _ in 0..4 {
            let book = world.move_book();
            world.step(&book);
            states.push(world.state());
            assert_eq!(hash_of_states(&states), world.outcome().trajectory_hash);
        }
        assert_ne!(hash_of_states(&states[..1]), hash_of_states(&states));
    }
}
