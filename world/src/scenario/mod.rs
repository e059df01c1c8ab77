//! Scenario files (TOML): one file describes an episode completely — the grid, the agents and
//! every parameter of every role — so the in-process runner and every node process load the
//! same file and validate it the same way. Each role's section is a struct in its own module;
//! `docs/REPRODUCTION.md` lists every value beside the paper's.

mod agents;
mod cells;
mod error;
mod evader;
mod organizer;
mod pursuer;
mod world;

pub use agents::{AgentsConfig, EvaderPlacement};
pub use error::ScenarioError;
pub use evader::{EvaderConfig, EvaderPolicy, LearningConfig};
pub use organizer::{
    AgrMembership, Case, DbscanConfig, Formation, KmeansConfig, OrganizerConfig, PayoffConfig,
    SofmConfig, MAX_SIGMA, MIN_SIGMA,
};
pub use pursuer::{BlockedMove, CaptureStep, MapUse, PursuerConfig, QLearningConfig, Split};
pub use world::{
    CaptureCheck, ConflictRule, TurnOrder, WorldConfig, MAX_TICK_PERIOD_MS, UNPACED_SIM_STEP_MS,
};

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The paper's setup (Section 6), shipped as `scenarios/paper.toml`.
pub const PAPER_TOML: &str = include_str!("../../../scenarios/paper.toml");
/// A small setup for quick runs and tests, shipped as `scenarios/small.toml`.
pub const SMALL_TOML: &str = include_str!("../../../scenarios/small.toml");

/// A whole scenario. Every field has a default (the paper's setup), so a file only names what
/// it changes; unknown keys are errors, so a typo never silently falls back to a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// A label for logs and results.
    pub name: String,
    /// The episode seed; every agent's generator derives from it (see `seeding`).
    pub seed: u64,
    pub world: WorldConfig,
    pub agents: AgentsConfig,
    pub organizer: OrganizerConfig,
    pub payoff: PayoffConfig,
    pub pursuer: PursuerConfig,
    pub evader: EvaderConfig,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "paper".into(),
            seed: 1,
            world: WorldConfig::default(),
            agents: AgentsConfig::default(),
            organizer: OrganizerConfig::default(),
            payoff: PayoffConfig::default(),
            pursuer: PursuerConfig::default(),
            evader: EvaderConfig::default(),
        }
    }
}

impl Scenario {
    /// The paper's setup.
    pub fn paper() -> Self {
        Self::from_toml(PAPER_TOML).expect("the shipped paper scenario is valid")
    }

    /// Parses and validates TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        let scenario: Scenario =
            serde_path_to_error::deserialize(de).map_err(|e| ScenarioError::from_serde(e, text))?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::new("file", format!("cannot read {}: {e}", path.display()))
        })?;
        Self::from_toml(&text)
    }

    /// The scenario a command line asks for: the file, or the paper's setup without one, then
    /// the `--case` and `--seed` overrides. Every program that takes those flags resolves them
    /// here, so they all read a scenario the same way and word its errors alike (one line:
    /// a file that cannot be read names itself, a bad value names the file and the field).
    pub fn resolve(
        path: Option<&Path>,
        case: Option<&str>,
        seed: Option<u64>,
    ) -> Result<Self, String> {
        let mut s = match path {
            Some(path) => Self::load(path).map_err(|e| {
                if e.field == "file" && e.message.starts_with("cannot read") {
                    e.message
                } else {
                    format!("{}: {e}", path.display())
                }
            })?,
            None => Self::paper(),
        };
        if let Some(case) = case {
            s.organizer.case = case.parse().map_err(|e: String| format!("--case: {e}"))?;
        }
        if let Some(seed) = seed {
            s.seed = seed;
        }
        Ok(s)
    }

    /// Checks every value; the error names the first field that is wrong.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.world.validate()?;
        self.agents.validate(&self.world)?;
        self.organizer.validate()?;
        self.payoff.validate()?;
        self.pursuer.validate()?;
        self.evader.validate()?;
        Ok(())
    }

    /// The scenario as TOML (for results, so a run records exactly what it ran).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }
}

#[cfg(test)]
mod tests;
