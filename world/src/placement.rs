//! Where the agents start: the scenario's fixed cells, or distinct free cells drawn from the
//! world's generator. Every fixed cell is marked taken before any cell is drawn, so a drawn
//! agent can never land on a fixed one; then the random pursuers are drawn, then the random
//! evaders — uniformly, or in clusters (`agents.evader_placement`).

use crate::grid::{Cell, Grid};
use crate::scenario::{AgentsConfig, EvaderPlacement};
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

    /// Takes `c` if it is on the grid, not an obstacle and not given out yet.
    fn take(&mut self, c: Cell) -> bool {
        match self.grid.index(c) {
            Some(i) if !self.taken[i] => {
                self.taken[i] = true;
                true
            }
            _ => false,
        }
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
    let evaders = fixed_evaders.unwrap_or_else(|| match agents.evader_placement {
        EvaderPlacement::Uniform => (0..agents.evaders).map(|_| taken.uniform(rng)).collect(),
        EvaderPlacement::Clustered => clustered(&mut taken, agents, rng),
    });
    Start { pursuers, evaders }
}

/// Draws before an evader of a cluster gives up on its centre and takes a uniform free cell:
/// a centre in a crowded corner, or a spread far wider than the grid, must not stall the
/// start (and 100 misses in a row are rare for any spread that fits the grid).
const CLUSTER_ATTEMPTS: u32 = 100;

/// Grouped evaders: `evader_clusters` centres drawn uniformly over the whole grid (a centre
/// is a point, not a cell anyone stands on, so it may be an obstacle or taken); evader i
/// belongs to centre i mod k and is offset from it by a rounded Gaussian draw per axis with
/// standard deviation `cluster_spread`, redrawn while the cell is off the grid, an obstacle
/// or taken. All centres are drawn first, then the evaders in id order.
fn clustered(taken: &mut Taken, agents: &AgentsConfig, rng: &mut ChaCha8Rng) -> Vec<Cell> {
    let grid = taken.grid;
    let centres: Vec<Cell> = (0..agents.evader_clusters)
        .map(|_| grid.cell_at(rng.random_range(0..grid.cell_count())))
        .collect();
    (0..agents.evaders as usize)
        .map(|i| {
            near(
                taken,
                centres[i % centres.len()],
                agents.cluster_spread,
                rng,
            )
        })
        .collect()
}

/// A free cell around `centre`, or a uniform one after [`CLUSTER_ATTEMPTS`] misses.
fn near(taken: &mut Taken, centre: Cell, spread: f64, rng: &mut ChaCha8Rng) -> Cell {
    for _ in 0..CLUSTER_ATTEMPTS {
        let (dx, dy) = standard_normal_pair(rng);
        // `as` saturates, and so does the addition: a huge offset just lands off the grid.
        let c = Cell::new(
            centre.x.saturating_add((dx * spread).round() as i32),
            centre.y.saturating_add((dy * spread).round() as i32),
        );
        if taken.take(c) {
            return c;
        }
    }
    taken.uniform(rng)
}

/// Two independent standard normal values from two uniform draws (the Box–Muller transform).
fn standard_normal_pair(rng: &mut ChaCha8Rng) -> (f64, f64) {
    // 1 - [0, 1) is (0, 1], so the logarithm stays finite.
    let u: f64 = 1.0 - rng.random::<f64>();
    let angle = std::f64::consts::TAU * rng.random::<f64>();
    let radius = (-2.0 * u.ln()).sqrt();
    (radius * angle.cos(), radius * angle.sin())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use crate::seeding::{agent_rng, Role};

    fn start(s: &Scenario) -> Start {
        let obstacles: Vec<Cell> = s
            .world
            .obstacles
            .iter()
            .map(|[x, y]| Cell::new(*x, *y))
            .collect();
        let grid = Grid::with_obstacles(s.world.width, s.world.height, &obstacles);
        place(&grid, &s.agents, &mut agent_rng(s.seed, Role::World, 0))
    }

    fn clustered_paper(seed: u64) -> Scenario {
        let mut s = Scenario::paper();
        s.seed = seed;
        s.agents.evader_placement = EvaderPlacement::Clustered;
        s.validate().unwrap();
        s
    }

    fn distinct_and_free(s: &Scenario, start: &Start) -> bool {
        let mut all: Vec<Cell> = start
            .pursuers
            .iter()
            .chain(&start.evaders)
            .copied()
            .collect();
        let n = all.len();
        all.sort_by_key(|c| (c.y, c.x));
        all.dedup();
        let on_free = all.iter().all(|c| {
            let [x, y] = [c.x, c.y];
            x >= 0
                && y >= 0
                && (x as u32) < s.world.width
                && (y as u32) < s.world.height
                && !s.world.obstacles.contains(&[x, y])
        });
        all.len() == n && on_free
    }

    /// Mean, over evaders, of the distance to the nearest other evader.
    fn mean_nearest(evaders: &[Cell]) -> f64 {
        let nearest = |c: &Cell| {
            evaders
                .iter()
                .filter(|o| *o != c)
                .map(|o| c.euclidean(*o))
                .fold(f64::INFINITY, f64::min)
        };
        evaders.iter().map(nearest).sum::<f64>() / evaders.len() as f64
    }

    #[test]
    fn clustered_evaders_start_close_together() {
        let (mut clustered, mut uniform, mut same, mut other) = (0.0, 0.0, 0.0, 0.0);
        let (mut same_n, mut other_n) = (0, 0);
        for seed in 0..40 {
            let s = clustered_paper(seed);
            let c = start(&s);
            assert!(distinct_and_free(&s, &c), "seed {seed}");
            clustered += mean_nearest(&c.evaders);
            uniform += mean_nearest(
                &start(&Scenario {
                    seed,
                    ..Scenario::paper()
                })
                .evaders,
            );
            // Evader i belongs to cluster i mod 3.
            for i in 0..9 {
                for j in i + 1..9 {
                    let d = c.evaders[i].euclidean(c.evaders[j]);
                    if i % 3 == j % 3 {
                        (same, same_n) = (same + d, same_n + 1);
                    } else {
                        (other, other_n) = (other + d, other_n + 1);
                    }
                }
            }
        }
        // Paper grid, 9 evaders: about 19 cells apart when uniform; σ = 5 clusters of three
        // put each evader some 6 cells from its nearest neighbour.
        assert!(
            clustered * 2.0 < uniform,
            "clustered {clustered} uniform {uniform}"
        );
        let (same, other) = (same / same_n as f64, other / other_n as f64);
        assert!(
            same * 3.0 < other,
            "within a cluster {same}, across {other}"
        );
        assert!(same < 15.0, "within a cluster {same}");
    }

    #[test]
    fn clustered_placement_is_deterministic_and_leaves_the_pursuers_alone() {
        let a = start(&clustered_paper(4));
        assert_eq!(a, start(&clustered_paper(4)));
        assert_ne!(a.evaders, start(&clustered_paper(5)).evaders);
        // The pursuers are drawn first, exactly as with uniform evaders.
        let uniform = start(&Scenario {
            seed: 4,
            ..Scenario::paper()
        });
        assert_eq!(a.pursuers, uniform.pursuers);
        assert_ne!(a.evaders, uniform.evaders);
    }

    #[test]
    fn crowded_or_wide_clusters_fall_back_to_free_cells() {
        // A 3x3 grid with an obstacle, filled up; a tiny spread keeps hitting the centre.
        let mut s = clustered_paper(2);
        (s.world.width, s.world.height) = (3, 3);
        s.world.obstacles = vec![[1, 1]];
        (s.agents.pursuers, s.agents.evaders) = (2, 6);
        s.agents.evader_clusters = 1;
        s.agents.cluster_spread = 0.1;
        s.validate().unwrap();
        assert!(distinct_and_free(&s, &start(&s)));
        // A spread far beyond the grid (and beyond i32) only ever misses.
        s.agents.cluster_spread = 1e300;
        (s.agents.pursuers, s.agents.evaders) = (1, 3);
        s.agents.evader_clusters = 5;
        assert!(distinct_and_free(&s, &start(&s)));
    }
}
