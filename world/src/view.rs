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
    /// The occupied cells by row-major index, sorted, each once: 1 pursuer, 2 live evader
    /// (a live evader wins a shared cell). Sparse, because a view is built per agent and
    /// state: a dense per-cell array would cost the grid's size for a few hundred agents.
    occupancy: Vec<(usize, u8)>,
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
        let mut occupancy = Vec::with_capacity(s.pursuers.len() + s.evaders.len());
        let mut pursuers = Vec::with_capacity(s.pursuers.len());
        for (i, p) in s.pursuers.iter().enumerate() {
            let c = Cell::from(p.cell);
            let idx = grid
                .index(c)
                .filter(|_| p.id as usize == i)
                .ok_or_else(|| StateMismatch(format!("pursuer entry {i}")))?;
            occupancy.push((idx, 1));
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
                occupancy.push((idx, 2));
            }
            evaders.push(EvaderView {
                id: e.id,
                cell: c,
                difficulty: e.difficulty,
                captured: e.captured,
            });
        }
        // Of a cell's entries the one a dense array written in this order would hold is the
        // last pushed: a live evader (2) over a pursuer (1), the highest code. So sorted by
        // cell, then code downwards, each cell's first entry is kept (entries of one cell
        // and code are equal, so their order does not matter and the sort need not be
        // stable).
        occupancy.sort_unstable_by_key(|&(i, code)| (i, std::cmp::Reverse(code)));
        occupancy.dedup_by_key(|&mut (i, _)| i);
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
        self.occupant(c).is_some()
    }

    pub fn is_pursuer(&self, c: Cell) -> bool {
        self.occupant(c) == Some(1)
    }

    fn occupant(&self, c: Cell) -> Option<u8> {
        let i = self.grid.index(c)?;
        let at = self.occupancy.binary_search_by_key(&i, |&(j, _)| j).ok()?;
        Some(self.occupancy[at].1)
    }

    pub fn live_evaders(&self) -> impl Iterator<Item = &EvaderView> {
        self.evaders.iter().filter(|e| !e.captured)
    }

    pub fn captured_count(&self) -> usize {
        self.evaders.iter().filter(|e| e.captured).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{AgentPose, EvaderStatus, GridCell};

    #[test]
    fn a_shared_cell_reads_as_a_dense_array_written_in_order_would() {
        let mut s = Scenario::paper();
        s.agents.pursuers = 3;
        s.agents.evaders = 2;
        let pose = |id: u32, x: i32, y: i32| AgentPose {
            id,
            cell: GridCell::new(x, y),
        };
        let evader = |id: u32, x: i32, y: i32, captured: bool| EvaderStatus {
            id,
            cell: GridCell::new(x, y),
            difficulty: 2,
            captured,
            captured_tick: 0,
        };
        let state = WorldState {
            episode: 0,
            run_id: 0,
            header: Default::default(),
            tick: 0,
            width: 100,
            height: 100,
            pursuers: vec![pose(0, 5, 5), pose(1, 6, 5), pose(2, 7, 5)],
            // A live evader on pursuer 1's cell, a captured one on pursuer 2's.
            evaders: vec![evader(0, 6, 5, false), evader(1, 7, 5, true)],
            finished: false,
        };
        let v = StateView::new(&s, &Grid::new(100, 100), &state).expect("valid");
        assert!(v.is_pursuer(Cell::new(5, 5)));
        assert!(v.is_occupied(Cell::new(6, 5)) && !v.is_pursuer(Cell::new(6, 5)));
        assert!(v.is_pursuer(Cell::new(7, 5)));
        assert!(!v.is_occupied(Cell::new(8, 5)) && !v.is_occupied(Cell::new(-1, 5)));
    }

    /// On a crowded grid (many agents per cell, some evaders captured) every cell reads as a
    /// dense array written in push order (pursuers, then live evaders) holds it.
    #[test]
    fn the_sparse_occupancy_is_the_dense_array() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (6u32, 4u32);
        let mut s = Scenario::paper();
        s.world.width = w;
        s.world.height = h;
        s.agents.pursuers = 30;
        s.agents.evaders = 20;
        let grid = Grid::new(w, h);
        for _ in 0..50 {
            let mut cell =
                || GridCell::new(rng.random_range(0..w as i32), rng.random_range(0..h as i32));
            let pursuers: Vec<AgentPose> =
                (0..30).map(|id| AgentPose { id, cell: cell() }).collect();
            let evaders: Vec<(GridCell, bool)> = (0..20).map(|_| (cell(), false)).collect();
            let evaders: Vec<EvaderStatus> = evaders
                .into_iter()
                .enumerate()
                .map(|(id, (cell, _))| EvaderStatus {
                    id: id as u32,
                    cell,
                    difficulty: 2,
                    captured: rng.random_bool(0.3),
                    captured_tick: 0,
                })
                .collect();
            let mut dense = vec![0u8; (w * h) as usize];
            let at = |c: GridCell| (c.y as u32 * w + c.x as u32) as usize;
            for p in &pursuers {
                dense[at(p.cell)] = 1;
            }
            for e in evaders.iter().filter(|e| !e.captured) {
                dense[at(e.cell)] = 2;
            }
            let state = WorldState {
                width: w,
                height: h,
                pursuers,
                evaders,
                ..WorldState::default()
            };
            let v = StateView::new(&s, &grid, &state).expect("valid");
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    let c = Cell::new(x, y);
                    let want = dense[(y as u32 * w + x as u32) as usize];
                    assert_eq!(v.occupant(c), (want > 0).then_some(want), "{c:?}");
                }
            }
        }
    }
}
