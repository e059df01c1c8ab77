//! Where the agents start: the scenario's fixed cells, or distinct free cells drawn from the
//! world's generator. Every fixed cell is marked taken before any cell is drawn, so a drawn
//! agent can never land on a fixed one; then the random pursuers are drawn, then the random
//! evaders.

use crate::grid::{Cell, Grid};
use crate::scenario::AgentsConfig;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The start cells, by id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Start {
    pub pursuers: Vec<Cell>,
    pub evaders: Vec<Cell>,
}

/// Which cells are no longer available: obstacles and the cells already given out.
struct Taken<'g> {
    grid: &'g Grid,
    taken: Vec<bool>,
}

impl<'g> Taken<'g> {
    fn new(grid: &'g Grid) -> Self {
        let mut taken = vec![false; grid.cell_count()];
        for c in grid.obstacle_cells() {
            taken[grid.index(c).expect("obstacles are on the grid")] = true;
        }
        Self { grid, taken }
    }

    fn mark(&mut self, c: Cell) {
        self.taken[self.grid.index(c).expect("validated")] = true;
    }

    /// A free cell drawn uniformly, by redrawing a uniform cell until it is free (validation
    /// guarantees there are enough free cells for every agent).
    fn uniform(&mut self, rng: &mut ChaCha8Rng) -> Cell {
        loop {
            let i = rng.random_range(0..self.grid.cell_count());
            if !self.taken[i] {
                self.taken[i] = true;
                return self.grid.cell_at(i);
            }
        }
    }
}

fn cells(fixed: &[[i32; 2]]) -> Vec<Cell> {
    fixed.iter().map(|[x, y]| Cell::new(*x, *y)).collect()
}

/// Places every agent, drawing from `rng` (the world's generator) only for random cells.
pub fn place(grid: &Grid, agents: &AgentsConfig, rng: &mut ChaCha8Rng) -> Start {
    let mut taken = Taken::new(grid);
    let fixed_pursuers = agents.pursuer_cells.as_deref().map(cells);
    let fixed_evaders = agents.evader_cells.as_deref().map(cells);
    for c in fixed_pursuers.iter().chain(&fixed_evaders).flatten() {
        taken.mark(*c);
    }
    let pursuers = fixed_pursuers
        .unwrap_or_else(|| (0..agents.pursuers).map(|_| taken.uniform(rng)).collect());
    let evaders =
        fixed_evaders.unwrap_or_else(|| (0..agents.evaders).map(|_| taken.uniform(rng)).collect());
    Start { pursuers, evaders }
}
