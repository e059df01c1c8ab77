use super::error::{check, ScenarioError};
use serde::{Deserialize, Serialize};

/// Who gets a cell that several agents try to enter in the same iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConflictRule {
    /// A uniform draw from the world's generator among the contenders (the default: neutral).
    Random,
    /// Pursuers win against evaders; among pursuers, the draw decides.
    PursuersFirst,
    /// Evaders win against pursuers; among evaders, the draw decides.
    EvadersFirst,
}

/// In what order the two sides' moves take effect within one iteration (the paper does not
/// say). Every agent still decides from the state published for the tick — the lockstep
/// protocol has no other state to offer — so a sequential order changes only how the chosen
/// moves are resolved, in two phases: the first side's against the occupancy at the
/// iteration's start, the second side's against the occupancy after the first phase.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnOrder {
    /// One phase: everybody moves at once (the default, and the historical rule).
    #[default]
    Simultaneous,
    /// The pursuers' moves take effect first, then the evaders'.
    PursuersFirst,
    /// The evaders' moves take effect first, then the pursuers'.
    EvadersFirst,
}

/// When eq. 2 is checked within an iteration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureCheck {
    /// Once, after every phase has moved (the default).
    #[default]
    EndOfIteration,
    /// After each phase of a sequential turn order: an evader captured after the first
    /// phase does not move in the second. With `simultaneous` there is one phase, so this is
    /// the same as `end_of_iteration`.
    AfterEachPhase,
}

/// `[world]`: the grid and the movement and capture rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    pub width: u32,
    pub height: u32,
    /// Obstacle cells as `[x, y]` pairs.
    #[serde(deserialize_with = "super::cells::list")]
    pub obstacles: Vec<[i32; 2]>,
    /// Iteration cap; an episode that reaches it is reported as not fully captured.
    pub max_iterations: u64,
    pub conflict: ConflictRule,
    /// Whether cells outside the grid count as blocked in eq. 2 (the paper's "obstacles").
    pub walls_block: bool,
    /// Whether a capture needs at least one adjacent pursuer (otherwise a d=2 evader in a
    /// corner would be "captured" by the walls alone).
    pub capture_requires_pursuer: bool,
    /// Whether agents may choose `stay` (off in the paper: A = {up, down, left, right}).
    pub allow_stay: bool,
    /// The order the sides' moves take effect in (see [`TurnOrder`]).
    pub turn_order: TurnOrder,
    /// Whether, within one phase, a move into a cell vacated in that same phase succeeds
    /// (chains of followers resolve; swaps and cycles never do). Off: a move succeeds only
    /// into a cell empty at the phase's start.
    pub follow: bool,
    pub capture_check: CaptureCheck,
    /// Wall time per tick for a paced run a person can watch, in ms; 0: as fast as the
    /// lockstep allows. Only the node system's world reads it (it never changes the
    /// trajectory); the sim time on `/clock` advances one [`sim_step`](Self::sim_step) a tick.
    pub tick_period_ms: u64,
}

/// Longest tick period accepted: a minute.
pub const MAX_TICK_PERIOD_MS: u64 = 60_000;

/// The sim time a tick stands for when the run is not paced.
pub const UNPACED_SIM_STEP_MS: u64 = 100;

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            width: 100,
            height: 100,
            obstacles: Vec::new(),
            max_iterations: 1000,
            conflict: ConflictRule::Random,
            walls_block: true,
            capture_requires_pursuer: true,
            allow_stay: false,
            turn_order: TurnOrder::Simultaneous,
            follow: false,
            capture_check: CaptureCheck::EndOfIteration,
            tick_period_ms: 0,
        }
    }
}

/// Largest side accepted: the roadmap's 1000×1000 with room to spare, and small enough that
/// a cell index always fits in i32 arithmetic.
pub const MAX_SIDE: u32 = 4096;

impl WorldConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        check((1..=MAX_SIDE).contains(&self.width), "world.width", || {
            format!("must be in 1..={MAX_SIDE} (got {})", self.width)
        })?;
        check(
            (1..=MAX_SIDE).contains(&self.height),
            "world.height",
            || format!("must be in 1..={MAX_SIDE} (got {})", self.height),
        )?;
        check(self.width * self.height >= 2, "world.width", || {
            "the grid needs at least two cells".into()
        })?;
        for (i, [x, y]) in self.obstacles.iter().enumerate() {
            check(
                *x >= 0 && *y >= 0 && (*x as u32) < self.width && (*y as u32) < self.height,
                &format!("world.obstacles[{i}]"),
                || {
                    format!(
                        "[{x}, {y}] is outside the {}x{} grid",
                        self.width, self.height
                    )
                },
            )?;
        }
        check(self.max_iterations >= 1, "world.max_iterations", || {
            "must be at least 1".into()
        })?;
        check(
            self.tick_period_ms <= MAX_TICK_PERIOD_MS,
            "world.tick_period_ms",
            || {
                format!(
                    "must be in 0..={MAX_TICK_PERIOD_MS} (got {})",
                    self.tick_period_ms
                )
            },
        )?;
        Ok(())
    }

    /// The sim time one tick stands for: the tick period when paced, else
    /// [`UNPACED_SIM_STEP_MS`].
    pub fn sim_step(&self) -> std::time::Duration {
        std::time::Duration::from_millis(match self.tick_period_ms {
            0 => UNPACED_SIM_STEP_MS,
            p => p,
        })
    }

    /// Obstacles without duplicates.
    pub fn obstacle_count(&self) -> usize {
        let mut cells = self.obstacles.clone();
        cells.sort();
        cells.dedup();
        cells.len()
    }
}
