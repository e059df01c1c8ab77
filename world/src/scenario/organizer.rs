use super::error::{check, ScenarioError};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The five cases of the paper's experiment (Section 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Case {
    /// Groups formed by the AGR organisational model alone: one group per evader, memberships
    /// from distance only, no lifetime and no correction of confidence/credit.
    #[serde(rename = "AGR")]
    Agr,
    /// One group per evader, AGRMF memberships (eq. 3) corrected every round.
    #[serde(rename = "AGRMF")]
    Agrmf,
    /// Evaders grouped by a SOFM fed with their membership vectors.
    #[serde(rename = "SOFM+AGRMF")]
    SofmAgrmf,
    /// Evaders grouped by k-means on the same vectors.
    #[serde(rename = "KMEANS+AGRMF")]
    KmeansAgrmf,
    /// Evaders grouped by DBSCAN on the same vectors.
    #[serde(rename = "DBSCAN+AGRMF")]
    DbscanAgrmf,
}

impl Case {
    pub const ALL: [Case; 5] = [
        Case::Agr,
        Case::Agrmf,
        Case::SofmAgrmf,
        Case::KmeansAgrmf,
        Case::DbscanAgrmf,
    ];

    /// The name used in files, flags and results: `AGR`, `AGRMF`, `SOFM+AGRMF`, …
    pub fn name(self) -> &'static str {
        match self {
            Case::Agr => "AGR",
            Case::Agrmf => "AGRMF",
            Case::SofmAgrmf => "SOFM+AGRMF",
            Case::KmeansAgrmf => "KMEANS+AGRMF",
            Case::DbscanAgrmf => "DBSCAN+AGRMF",
        }
    }

    /// The paper's mean capture time (Fig. 5 and 8).
    pub fn paper_iterations(self) -> f64 {
        match self {
            Case::Agr => 137.71,
            Case::Agrmf => 78.27,
            Case::SofmAgrmf => 47.64,
            Case::KmeansAgrmf => 61.6,
            Case::DbscanAgrmf => 69.98,
        }
    }

    /// The paper's mean flexibility degree (Fig. 6), where it reports one.
    pub fn paper_flexibility(self) -> Option<f64> {
        match self {
            Case::Agrmf => Some(19.1),
            Case::SofmAgrmf => Some(43.54),
            _ => None,
        }
    }

    /// Whether coalitions are re-formed when their life ends and confidence/credit feed eq. 3.
    pub fn uses_membership_correction(self) -> bool {
        self != Case::Agr
    }
}

impl fmt::Display for Case {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Case {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let wanted = s.trim().to_ascii_uppercase().replace("KMEAN+", "KMEANS+");
        Case::ALL
            .into_iter()
            .find(|c| c.name() == wanted)
            .ok_or_else(|| {
                format!(
                    "unknown case `{s}` (expected one of {})",
                    Case::ALL.map(Case::name).join(", ")
                )
            })
    }
}

/// `[organizer.sofm]`: the Self-Organizing Feature Map that groups evaders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SofmConfig {
    /// Lattice of output nodes (rows × cols); evaders with the same winning node form a group.
    pub rows: u32,
    pub cols: u32,
    /// Training epochs per round (each epoch presents every evader once).
    pub epochs: u32,
    /// Learning rate at the first and the last epoch (decays linearly between them).
    pub learning_rate: f64,
    pub final_learning_rate: f64,
    /// Neighbourhood radius on the lattice at the first epoch (shrinks to 0 by the last).
    pub neighbourhood: f64,
}

impl Default for SofmConfig {
    fn default() -> Self {
        Self {
            rows: 2,
            cols: 2,
            epochs: 60,
            learning_rate: 0.5,
            final_learning_rate: 0.02,
            neighbourhood: 1.0,
        }
    }
}

/// `[organizer.kmeans]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KmeansConfig {
    /// Number of clusters; 0 picks k in 2..=min(n-1, 32) by the best silhouette ("most
    /// suitable"); with fewer than 3 evaders each keeps its own group.
    pub k: u32,
    pub max_iterations: u32,
    /// k-means++ restarts per k; the lowest inertia wins.
    pub restarts: u32,
}

impl Default for KmeansConfig {
    fn default() -> Self {
        Self {
            k: 0,
            max_iterations: 100,
            restarts: 4,
        }
    }
}

/// `[organizer.dbscan]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DbscanConfig {
    /// Neighbourhood radius in membership-vector space; 0 picks it from the data (the knee
    /// of the sorted k-distances, k = min_points − 1; see `organizer::dbscan`).
    pub eps: f64,
    /// Points (including itself) a core point needs; 1 makes every point a core point, so no
    /// evader is left as noise (noise points become groups of their own anyway).
    pub min_points: u32,
}

impl Default for DbscanConfig {
    fn default() -> Self {
        Self {
            eps: 0.0,
            min_points: 2,
        }
    }
}

/// How case AGR ranks the pursuers when it staffs a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgrMembership {
    /// Engineered: by closeness to the evader (the distance term of eq. 3 alone).
    Closeness,
    /// The paper's "without any mechanism integration", read literally: no membership at all,
    /// every pursuer ranks the same, so groups take the free pursuers in id order.
    IdOrder,
    /// No membership either, but the free pursuers in a random order (a fresh draw from the
    /// organizer's generator every round).
    Random,
}

/// How the organizer staffs the groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Formation {
    /// The paper: groups in priority order greedily take the pursuers of highest μ.
    Greedy,
    /// Engineered: the bottleneck assignment of pursuers to evaders (the slowest walk as
    /// short as possible, then the least walking), `world::assignment`; leftovers join by μ.
    /// Case AGR keeps the greedy formation (it has no mechanism to speak of).
    Bottleneck,
}

/// `[organizer]`: coalition formation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrganizerConfig {
    pub case: Case,
    /// A coalition's lifetime ("life", Section 5) in iterations.
    pub life: u32,
    /// Coef1..Coef3 of eq. 3 for closeness, confidence and credit.
    pub coef_distance: f64,
    pub coef_confidence: f64,
    pub coef_credit: f64,
    /// Cells over which closeness falls from 1 to 1/2: closeness = 1 / (1 + dist / scale).
    /// 0 uses the linear form 1 − dist / diagonal.
    pub distance_scale: f64,
    /// Whether a capture ends the round for everyone (freed pursuers join other groups).
    pub reorganize_on_capture: bool,
    /// Case AGR only: how pursuers are ranked without AGRMF (`closeness`, engineered;
    /// `id_order` or `random`, the paper's "without any mechanism").
    pub agr_membership: AgrMembership,
    /// `greedy` (the paper) or `bottleneck` (engineered).
    pub formation: Formation,
    pub sofm: SofmConfig,
    pub kmeans: KmeansConfig,
    pub dbscan: DbscanConfig,
    /// Organizer failover (docs/RELIABILITY.md, "Organizer failover"): how long, in ms, the
    /// organizer may stay silent while a coalition round waits for it before the world hands
    /// the role to the live pursuer of lowest id ("one of the pursuers will be selected to be
    /// the organizer", Section 5). 0 (the default) is no failover: nothing of it runs, and the
    /// key is left out of the scenario's TOML and JSON, so every result stays as it was.
    #[serde(skip_serializing_if = "is_zero")]
    pub failover_after_ms: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// The longest organizer silence `organizer.failover_after_ms` may wait for: ten minutes.
pub const MAX_FAILOVER_AFTER_MS: u64 = 600_000;

impl Default for OrganizerConfig {
    fn default() -> Self {
        Self {
            case: Case::SofmAgrmf,
            life: 10,
            coef_distance: 1.0,
            coef_confidence: 0.2,
            coef_credit: 0.2,
            distance_scale: 0.0,
            reorganize_on_capture: true,
            agr_membership: AgrMembership::Closeness,
            formation: Formation::Greedy,
            sofm: SofmConfig::default(),
            kmeans: KmeansConfig::default(),
            dbscan: DbscanConfig::default(),
            failover_after_ms: 0,
        }
    }
}

impl OrganizerConfig {
    /// The organizer silence that hands its role on, when failover is on.
    pub fn failover_after(&self) -> Option<std::time::Duration> {
        (self.failover_after_ms > 0)
            .then(|| std::time::Duration::from_millis(self.failover_after_ms))
    }
}

impl OrganizerConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        check(self.life >= 1, "organizer.life", || {
            format!("must be at least 1 (got {})", self.life)
        })?;
        for (field, v) in [
            ("organizer.coef_distance", self.coef_distance),
            ("organizer.coef_confidence", self.coef_confidence),
            ("organizer.coef_credit", self.coef_credit),
        ] {
            check(v.is_finite() && v >= 0.0, field, || {
                format!("must be a finite value ≥ 0 (got {v})")
            })?;
        }
        check(
            self.coef_distance + self.coef_confidence + self.coef_credit > 0.0,
            "organizer.coef_distance",
            || "the three coefficients must not all be 0".into(),
        )?;
        check(
            self.distance_scale.is_finite() && self.distance_scale >= 0.0,
            "organizer.distance_scale",
            || format!("must be ≥ 0 (got {})", self.distance_scale),
        )?;
        let s = &self.sofm;
        check(
            s.rows >= 1 && s.cols >= 1 && u64::from(s.rows) * u64::from(s.cols) <= 1024,
            "organizer.sofm.rows",
            || {
                format!(
                    "the lattice must have 1..=1024 nodes (got {}x{})",
                    s.rows, s.cols
                )
            },
        )?;
        check(s.epochs >= 1, "organizer.sofm.epochs", || {
            "must be at least 1".into()
        })?;
        for (field, v) in [
            ("organizer.sofm.learning_rate", s.learning_rate),
            ("organizer.sofm.final_learning_rate", s.final_learning_rate),
        ] {
            check(v.is_finite() && v > 0.0 && v <= 1.0, field, || {
                format!("must be in (0, 1] (got {v})")
            })?;
        }
        check(
            s.neighbourhood.is_finite() && s.neighbourhood >= 0.0,
            "organizer.sofm.neighbourhood",
            || format!("must be ≥ 0 (got {})", s.neighbourhood),
        )?;
        check(
            self.kmeans.max_iterations >= 1,
            "organizer.kmeans.max_iterations",
            || "must be at least 1".into(),
        )?;
        check(
            self.kmeans.restarts >= 1,
            "organizer.kmeans.restarts",
            || "must be at least 1".into(),
        )?;
        check(
            self.dbscan.eps.is_finite() && self.dbscan.eps >= 0.0,
            "organizer.dbscan.eps",
            || format!("must be ≥ 0 (got {})", self.dbscan.eps),
        )?;
        check(
            self.dbscan.min_points >= 1,
            "organizer.dbscan.min_points",
            || "must be at least 1".into(),
        )?;
        check(
            self.failover_after_ms <= MAX_FAILOVER_AFTER_MS,
            "organizer.failover_after_ms",
            || {
                format!(
                    "must be in 0..={MAX_FAILOVER_AFTER_MS} ms, 0 for no failover (got {})",
                    self.failover_after_ms
                )
            },
        )?;
        Ok(())
    }
}

/// The narrowest Gaussian accepted for eq. 4, in cells: 2σ² = 2·10⁻⁴ is a normal number, and
/// far below a cell the Gaussian is a single spike anyway.
pub const MIN_SIGMA: f64 = 0.01;
/// The widest Gaussian accepted for eq. 4, in cells: already flat over the largest grid
/// (`MAX_SIDE` cells a side), and small enough that 2σ² and the window margin ⌈3σ⌉ + 1 stay
/// finite numbers.
pub const MAX_SIGMA: f64 = 10_000.0;

/// `[payoff]`: the immediate payoff map of eq. 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PayoffConfig {
    /// Width σ of each evader's Gaussian, in cells (eq. 4 as printed has σ = 1).
    pub sigma: f64,
    /// Cells around the group's evaders that the pushed window covers; 0 means ⌈3σ⌉ + 1.
    pub window_margin: u32,
}

impl Default for PayoffConfig {
    fn default() -> Self {
        Self {
            sigma: 1.0,
            window_margin: 0,
        }
    }
}

impl PayoffConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        // Eq. 4 divides by 2σ²: below MIN_SIGMA that underflows to 0 and every map is NaN;
        // above MAX_SIGMA it overflows and the window margin ⌈3σ⌉ + 1 leaves u32.
        check(
            (MIN_SIGMA..=MAX_SIGMA).contains(&self.sigma),
            "payoff.sigma",
            || {
                format!(
                    "must be a width in {MIN_SIGMA}..={MAX_SIGMA} cells (got {:?})",
                    self.sigma
                )
            },
        )
    }

    /// The window margin actually used.
    pub fn margin(&self) -> u32 {
        if self.window_margin > 0 {
            self.window_margin
        } else {
            (3.0 * self.sigma).ceil() as u32 + 1
        }
    }
}
