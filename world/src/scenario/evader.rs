use super::error::{check, ScenarioError};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How evaders move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvaderPolicy {
    /// Uniform among the legal moves (the paper's setup).
    Random,
    /// Away from the nearest pursuers.
    Flee,
    /// Never moves.
    Static,
    /// Plans on a danger map around itself by Q-learning (see `[evader.learning]`).
    Learning,
}

impl EvaderPolicy {
    pub const ALL: [EvaderPolicy; 4] = [
        EvaderPolicy::Random,
        EvaderPolicy::Flee,
        EvaderPolicy::Static,
        EvaderPolicy::Learning,
    ];

    pub fn name(self) -> &'static str {
        match self {
            EvaderPolicy::Random => "random",
            EvaderPolicy::Flee => "flee",
            EvaderPolicy::Static => "static",
            EvaderPolicy::Learning => "learning",
        }
    }
}

impl fmt::Display for EvaderPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EvaderPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EvaderPolicy::ALL
            .into_iter()
            .find(|p| p.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| {
                format!("unknown evader policy `{s}` (expected random, flee, static or learning)")
            })
    }
}

/// `[evader.learning]`: the `learning` policy's danger map and its Q-learning solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearningConfig {
    /// Half-width of the square window (clipped to the grid) the evader plans on; pursuers
    /// in it (Chebyshev distance ≤ radius) are the ones it fears. Bounded so that one solve
    /// stays small: at most 129×129 cells.
    pub radius: u32,
    /// σ of each pursuer's Gaussian in the danger map, in cells.
    pub sigma: f64,
    /// λ of the evader's Q-learning, as the pursuers' `discount`.
    pub discount: f64,
    /// Upper bound on Gauss–Seidel sweeps over the window.
    pub max_sweeps: u32,
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            radius: 10,
            sigma: 2.0,
            discount: 0.8,
            max_sweeps: 50,
        }
    }
}

impl LearningConfig {
    /// The largest `radius` accepted.
    pub const MAX_RADIUS: u32 = 64;
    /// The smallest `sigma` accepted: below it the Gaussian is one spike on the pursuer's own
    /// cell (its neighbours get exp(−50) and less), so the map stops telling cells apart.
    pub const MIN_SIGMA: f64 = 0.1;
    /// The largest `sigma` accepted: wider than any window (at most 129 cells), and small
    /// enough that 2σ² stays a finite number.
    pub const MAX_SIGMA: f64 = 10_000.0;

    fn validate(&self) -> Result<(), ScenarioError> {
        check(
            (1..=Self::MAX_RADIUS).contains(&self.radius),
            "evader.learning.radius",
            || format!("must be in 1..={} (got {})", Self::MAX_RADIUS, self.radius),
        )?;
        check(
            (Self::MIN_SIGMA..=Self::MAX_SIGMA).contains(&self.sigma),
            "evader.learning.sigma",
            || {
                format!(
                    "must be in {}..={} (got {})",
                    Self::MIN_SIGMA,
                    Self::MAX_SIGMA,
                    self.sigma
                )
            },
        )?;
        check(
            self.discount > 0.0 && self.discount < 1.0,
            "evader.learning.discount",
            || format!("must be in (0, 1) (got {})", self.discount),
        )?;
        check(self.max_sweeps >= 1, "evader.learning.max_sweeps", || {
            "must be at least 1".into()
        })
    }
}

/// `[evader]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaderConfig {
    pub policy: EvaderPolicy,
    /// `flee`: pursuers farther than this (Manhattan) are ignored; with none in range the
    /// evader moves at random.
    pub flee_radius: u32,
    pub learning: LearningConfig,
}

impl Default for EvaderConfig {
    fn default() -> Self {
        Self {
            policy: EvaderPolicy::Random,
            flee_radius: 10,
            learning: LearningConfig::default(),
        }
    }
}

impl EvaderConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        check(self.flee_radius >= 1, "evader.flee_radius", || {
            "must be at least 1".into()
        })?;
        self.learning.validate()
    }
}
