//! The trajectory hash: SHA-256 over every state of the episode, so two runs of the same
//! scenario by different means (in-process, separate processes, replay of a bag) can be
//! compared bit for bit. Layout per state, all little-endian: tick (u64), then per pursuer in
//! id order x, y (i32, i32), then per evader in id order x, y (i32, i32) and captured (u8).
//! States are hashed from tick 0 (the start cells) to the final tick.

use crate::grid::Cell;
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

    /// The hex digest of everything added so far.
    pub fn hex(&self) -> String {
        hex::encode(self.hasher.clone().finalize())
    }
}
