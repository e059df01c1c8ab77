//! An agent's view of one published state: the grid plus who stands where, with O(1) lookups.
//! Pursuers, evaders and the organizer all reason on this rather than on the raw message.

use crate::grid::{Cell, Grid};
use crate::rules::CaptureRule;
use crate::scenario::Scenario;
use crate::turns::TurnRules;
use pursuit_msgs::WorldState;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvaderView {
    pub id: u32,
    pub cell: Cell,
    pub difficulty: u8,
    pub captured: bool,
}

/// The state of one tick, indexed.
#[derive(Debug, Clone)]
pub struct StateView {
    pub tick: u64,
    pub grid: Grid,
    pub capture: CaptureRule,
    pub allow_stay: bool,
    /// How the moves chosen from this state will take effect (turn order, following, when
    /// eq. 2 is checked): the state is the same for every agent whatever the order.
    pub turns: TurnRules,
    /// Pursuer cells by id.
    pub pursuers: Vec<Cell>,
    pub evaders: Vec<EvaderView>,
    /// Per cell: 0 empty, 1 pursuer, 2 live evader.
    occupancy: Vec<u8>,
}

/// A state that does not fit the scenario (wrong size or agent counts, agents off the grid):
/// an agent ignores it rather than act on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateMismatch(pub String);

impl std::fmt::Display for StateMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "world state does not fit the scenario: {}", self.0)
    }
}

impl StateView {
    /// Checks the state against the scenario and indexes it.
    pub fn new(scenario: &Scenario, grid: &Grid, s: &WorldState) -> Result<Self, StateMismatch> {
        if s.width != grid.width() || s.height != grid.height() {
            return Err(StateMismatch(format!(
                "grid {}x{}, expected {}x{}",
                s.width,
                s.height,
                grid.width(),
                grid.height()
            )));
        }
        if s.pursuers.len() != scenario.agents.pursuers as usize
            || s.evaders.len() != scenario.agents.evaders as usize
        {
            return Err(StateMismatch(format!(
                "{} pursuers and {} evaders",
                s.pursuers.len(),
                s.evaders.len()
            )));
        }
        let mut occupancy = vec![0u8; grid.cell_count()];
        let mut pursuers = Vec::with_capacity(s.pursuers.len());
        for (i, p) in s.pursuers.iter().enumerate() {
            let c = Cell::from(p.cell);
            let idx = grid
                .index(c)
                .filter(|_| p.id as usize == i)
                .ok_or_else(|| StateMismatch(format!("pursuer entry {i}")))?;
            occupancy[idx] = 1;
            pursuers.push(c);
        }
        let mut evaders = Vec::with_capacity(s.evaders.len());
        for (i, e) in s.evaders.iter().enumerate() {
            let c = Cell::from(e.cell);
            let idx = grid
                .index(c)
                .filter(|_| e.id as usize == i)
                .ok_or_else(|| StateMismatch(format!("evader entry {i}")))?;
            if !e.captured {
                occupancy[idx] = 2;
            }
            evaders.push(EvaderView {
                id: e.id,
                cell: c,
                difficulty: e.difficulty,
                captured: e.captured,
            });
        }
        Ok(Self {
            tick: s.tick,
            grid: grid.clone(),
            capture: CaptureRule::of(&scenario.world),
            allow_stay: scenario.world.allow_stay,
            turns: TurnRules::of(&scenario.world),
            pursuers,
            evaders,
            occupancy,
        })
    }

    /// Occupied by a pursuer or a live evader.
    pub fn is_occupied(&self, c: Cell) -> bool {
        self.grid.index(c).is_some_and(|i| self.occupancy[i] != 0)
    }

    pub fn is_pursuer(&self, c: Cell) -> bool {
        self.grid.index(c).is_some_and(|i| self.occupancy[i] == 1)
    }

    pub fn live_evaders(&self) -> impl Iterator<Item = &EvaderView> {
        self.evaders.iter().filter(|e| !e.captured)
    }

    pub fn captured_count(&self) -> usize {
        self.evaders.iter().filter(|e| e.captured).count()
    }
}
