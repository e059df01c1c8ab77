use super::error::{check, ScenarioError};
use super::world::WorldConfig;
use serde::{Deserialize, Serialize};

/// How the world draws the evaders' start cells when `evader_cells` does not fix them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvaderPlacement {
    /// Distinct free cells drawn uniformly (the default; the paper's evaders are "randomly
    /// placed").
    #[default]
    Uniform,
    /// Groups of evaders around `evader_clusters` centres, `cluster_spread` cells wide: the
    /// "grouped evaders" the paper's clustering is meant for.
    Clustered,
}

/// `[agents]`: how many of each, their difficulties, and fixed start cells or how the
/// evaders' cells are drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentsConfig {
    pub pursuers: u32,
    pub evaders: u32,
    /// Each evader's difficulty is drawn uniformly from `difficulty_min..=difficulty_max`
    /// (paper: 2..=4) unless `evader_difficulties` fixes them.
    pub difficulty_min: u8,
    pub difficulty_max: u8,
    pub evader_difficulties: Option<Vec<u8>>,
    /// Fixed start cells (`[x, y]`); otherwise distinct free cells drawn by the world.
    #[serde(default, deserialize_with = "super::cells::optional_list")]
    pub pursuer_cells: Option<Vec<[i32; 2]>>,
    #[serde(default, deserialize_with = "super::cells::optional_list")]
    pub evader_cells: Option<Vec<[i32; 2]>>,
    pub evader_placement: EvaderPlacement,
    /// Clustered placement: how many centres (evader i joins centre i mod k).
    pub evader_clusters: u32,
    /// Clustered placement: the standard deviation, in cells, of each coordinate's offset
    /// from the evader's centre.
    pub cluster_spread: f64,
}

impl Default for AgentsConfig {
    fn default() -> Self {
        Self {
            pursuers: 33,
            evaders: 9,
            difficulty_min: 2,
            difficulty_max: 4,
            evader_difficulties: None,
            pursuer_cells: None,
            evader_cells: None,
            evader_placement: EvaderPlacement::Uniform,
            evader_clusters: 3,
            cluster_spread: 5.0,
        }
    }
}

/// Largest agent count accepted (ids are u32 on the wire; this bounds memory and time).
pub const MAX_AGENTS: u32 = 10_000;

impl AgentsConfig {
    pub(crate) fn validate(&self, world: &WorldConfig) -> Result<(), ScenarioError> {
        check(
            (1..=MAX_AGENTS).contains(&self.pursuers),
            "agents.pursuers",
            || format!("must be in 1..={MAX_AGENTS} (got {})", self.pursuers),
        )?;
        check(
            (1..=MAX_AGENTS).contains(&self.evaders),
            "agents.evaders",
            || format!("must be in 1..={MAX_AGENTS} (got {})", self.evaders),
        )?;
        for (field, d) in [
            ("agents.difficulty_min", self.difficulty_min),
            ("agents.difficulty_max", self.difficulty_max),
        ] {
            check((1..=4).contains(&d), field, || {
                format!("must be in 1..=4 (got {d})")
            })?;
        }
        check(
            self.difficulty_min <= self.difficulty_max,
            "agents.difficulty_max",
            || {
                format!(
                    "must be at least difficulty_min ({} > {})",
                    self.difficulty_min, self.difficulty_max
                )
            },
        )?;
        if let Some(ds) = &self.evader_difficulties {
            check(
                ds.len() == self.evaders as usize,
                "agents.evader_difficulties",
                || format!("has {} entries for {} evaders", ds.len(), self.evaders),
            )?;
            for (i, d) in ds.iter().enumerate() {
                check(
                    (1..=4).contains(d),
                    &format!("agents.evader_difficulties[{i}]"),
                    || format!("must be in 1..=4 (got {d})"),
                )?;
            }
        }
        self.validate_clusters()?;
        let free = u64::from(world.width) * u64::from(world.height) - world.obstacle_count() as u64;
        let agents = u64::from(self.pursuers) + u64::from(self.evaders);
        check(agents <= free, "agents.pursuers", || {
            format!("{agents} agents do not fit in the {free} free cells of the grid")
        })?;
        let mut taken: Vec<[i32; 2]> = world.obstacles.clone();
        for (field, cells, count) in [
            ("agents.pursuer_cells", &self.pursuer_cells, self.pursuers),
            ("agents.evader_cells", &self.evader_cells, self.evaders),
        ] {
            let Some(cells) = cells else { continue };
            check(cells.len() == count as usize, field, || {
                format!("has {} cells for {count} agents", cells.len())
            })?;
            for (i, [x, y]) in cells.iter().enumerate() {
                let name = format!("{field}[{i}]");
                check(
                    *x >= 0 && *y >= 0 && (*x as u32) < world.width && (*y as u32) < world.height,
                    &name,
                    || format!("[{x}, {y}] is outside the grid"),
                )?;
                check(!taken.contains(&[*x, *y]), &name, || {
                    format!("[{x}, {y}] is an obstacle or already taken by another agent")
                })?;
                taken.push([*x, *y]);
            }
        }
        Ok(())
    }

    /// The cluster keys are checked whatever the placement, so a bad value never lies in
    /// wait for the day someone switches to `clustered`.
    fn validate_clusters(&self) -> Result<(), ScenarioError> {
        check(
            (1..=MAX_AGENTS).contains(&self.evader_clusters),
            "agents.evader_clusters",
            || format!("must be in 1..={MAX_AGENTS} (got {})", self.evader_clusters),
        )?;
        check(
            self.cluster_spread.is_finite() && self.cluster_spread > 0.0,
            "agents.cluster_spread",
            || format!("must be finite and > 0 (got {})", self.cluster_spread),
        )?;
        check(
            self.evader_placement == EvaderPlacement::Uniform || self.evader_cells.is_none(),
            "agents.evader_placement",
            || {
                "\"clustered\" draws the evaders' cells; it cannot be used with agents.evader_cells"
                    .into()
            },
        )
    }
}
