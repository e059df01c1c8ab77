use super::error::{check, ScenarioError};
use serde::{Deserialize, Serialize};

/// `[pursuer.qlearning]`: path planning on the group's payoff map (Section 4.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QLearningConfig {
    /// λ, the discount of V = Σ λ^i r_{t+i}.
    pub discount: f64,
    /// Learning rate of each update (1 is exact for the grid's deterministic moves).
    pub alpha: f64,
    /// Stop sweeping when no Q value changed by more than this (relative to the map's peak).
    pub tolerance: f64,
    /// Upper bound on sweeps over all (state, action) pairs.
    pub max_sweeps: u32,
}

impl Default for QLearningConfig {
    fn default() -> Self {
        Self {
            discount: 0.8,
            alpha: 1.0,
            tolerance: 1e-4,
            max_sweeps: 500,
        }
    }
}

/// How a coalition's members use the group's pushed payoff map (eq. 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapUse {
    /// Engineered: the group's evaders are divided among its members (each evader gets the
    /// pursuers eq. 2 still needs, closest first) and each member plans on its evader's share
    /// of the map (the cells nearest to it).
    Split,
    /// The paper: every member plans Q-learning on the whole group map, "sum of Re of evaders
    /// of same group", so overlapping Gaussians draw it to where the evaders are close.
    Whole,
}

/// How the members of a group of several evaders divide them (`map_use = "split"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// The closest (pursuer, evader) pairs first, until every evader has its share.
    ClosestPairs,
    /// The bottleneck assignment (`world::assignment`): the slowest member's walk as short
    /// as possible.
    Bottleneck,
}

/// What a pursuer does next to an evader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureStep {
    /// Engineered: within `engage_radius` the members plan the capture jointly (a one-step
    /// look-ahead on eq. 2 against the evader's possible moves).
    Lookahead,
    /// The paper: pursuers follow their Q-learning strategy to the end, next to the evader
    /// too (what a blocked move does is `blocked_move`).
    None,
}

/// What a pursuer following its Q table does when the table's best move is blocked (by a
/// teammate, an evader, a wall): the paper does not say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BlockedMove {
    /// Take the best move that can succeed (the move rule makes a blocked one a wasted turn).
    Sidestep,
    /// A blocked move keeps the pursuer in place, worth r(s) + λ·V(s); hold when that beats
    /// every move that can succeed. Beside its evader a pursuer then stays instead of stepping
    /// off the peak it cannot enter; behind a teammate it waits.
    Hold,
}

/// `[pursuer]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PursuerConfig {
    /// r_n: evaders within this Euclidean distance count in P(e_i) of eq. 1.
    pub pursuit_range: f64,
    pub qlearning: QLearningConfig,
    /// Within this Manhattan distance of the evader it goes for a pursuer leaves the payoff
    /// map and plans the capture jointly with its teammates (one-step look-ahead on eq. 2).
    /// 5 rather than less: the map shows where the evaders stood when the round opened, and
    /// a random evader drifts about that far in a coalition's life.
    pub engage_radius: u32,
    /// How many of the engaged teammates the joint capture step plans for (cost grows 5^n):
    /// one per side of the evader; the others wait nearby.
    pub planner_members: u32,
    /// How members use the group map (`split`, engineered; `whole`, the paper).
    pub map_use: MapUse,
    /// The step next to an evader (`lookahead`, engineered; `none`, the paper).
    pub capture_step: CaptureStep,
    /// How a group's evaders are divided among its members with `map_use = "split"`.
    pub split: Split,
    /// Following the Q table, when its best move is blocked (`sidestep`, `hold`).
    pub blocked_move: BlockedMove,
}

impl Default for PursuerConfig {
    fn default() -> Self {
        Self {
            pursuit_range: 20.0,
            qlearning: QLearningConfig::default(),
            engage_radius: 5,
            planner_members: 4,
            map_use: MapUse::Split,
            capture_step: CaptureStep::Lookahead,
            split: Split::ClosestPairs,
            blocked_move: BlockedMove::Sidestep,
        }
    }
}

impl PursuerConfig {
    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        check(
            self.pursuit_range.is_finite() && self.pursuit_range >= 0.0,
            "pursuer.pursuit_range",
            || format!("must be ≥ 0 (got {})", self.pursuit_range),
        )?;
        let q = &self.qlearning;
        check(
            q.discount > 0.0 && q.discount < 1.0,
            "pursuer.qlearning.discount",
            || format!("must be in (0, 1) (got {})", q.discount),
        )?;
        check(
            q.alpha > 0.0 && q.alpha <= 1.0,
            "pursuer.qlearning.alpha",
            || format!("must be in (0, 1] (got {})", q.alpha),
        )?;
        check(
            q.tolerance.is_finite() && q.tolerance > 0.0,
            "pursuer.qlearning.tolerance",
            || format!("must be > 0 (got {})", q.tolerance),
        )?;
        check(q.max_sweeps >= 1, "pursuer.qlearning.max_sweeps", || {
            "must be at least 1".into()
        })?;
        check(
            (1..=6).contains(&self.planner_members),
            "pursuer.planner_members",
            || format!("must be in 1..=6 (got {})", self.planner_members),
        )?;
        Ok(())
    }
}
