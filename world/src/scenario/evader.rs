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
}

impl EvaderPolicy {
    pub const ALL: [EvaderPolicy; 3] = [
        EvaderPolicy::Random,
        EvaderPolicy::Flee,
        EvaderPolicy::Static,
    ];

    pub fn name(self) -> &'static str {
        match self {
            EvaderPolicy::Random => "random",
            EvaderPolicy::Flee => "flee",
            EvaderPolicy::Static => "static",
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
            .ok_or_else(|| format!("unknown evader policy `{s}` (expected random, flee or static)"))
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
}

impl Default for EvaderConfig {
    fn default() -> Self {
        Self {
            policy: EvaderPolicy::Random,
            flee_radius: 10,
        }
    }
}

impl EvaderConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        check(self.flee_radius >= 1, "evader.flee_radius", || {
            "must be at least 1".into()
        })
    }
}
