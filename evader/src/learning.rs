//! The `learning` evader's planner (the paper's Section 1: reinforcement learning "for each
//! agent including the evaders"): a danger map of the pursuers around the evader, and
//! Q-learning on that map solved to (near) its fixed point.
//!
//! Window. A square of half-width `radius` centred on the evader, clipped to the grid. The
//! pursuers it fears are the ones standing in it, i.e. within Chebyshev distance `radius`:
//! the window is the evader's field of view, so a pursuer counts exactly when it is in sight.
//!
//! Danger and reward. danger(c) = Σ_p exp(−|c − p|² / (2σ²)) over those pursuers, |·| the
//! Euclidean distance (as the crow flies: obstacles do not shade it, just as they do not shade
//! the Gaussians of the pursuers' payoff map, eq. 4). Entering c pays r(c) = −danger(c).
//!
//! Model. State = a window cell; actions = the four moves. A move into a wall or an obstacle
//! keeps the evader in place (the world's move rule) and pays r of its own cell again. A move
//! out of the window into a free cell pays r of the cell entered and ends there: cells beyond
//! the window are absorbing with value 0. Why 0: beyond the window the evader sees nothing to
//! fear, and 0 is exactly the value of a place with no danger. Every reward is ≤ 0, so this
//! makes "out of sight" the best outcome, a mild pull towards the window's safe edges; from the
//! centre an exit is `radius` moves away, so it is discounted by λ^radius (0.8^10 ≈ 0.11) and
//! only decides between moves when the danger near the evader is already small. Other agents
//! are only obstacles for the first move (the policy's open moves), not in the model.
//!
//! Solve. Q(s,a) ← r(s') + λ·max_a' Q(s',a'), the Q-learning update with α = 1 (exact, the
//! moves being deterministic), in Gauss–Seidel sweeps over the window that cycle through the
//! four raster orders so that values travel every way within one cycle; until no Q changes by
//! more than 1e-6 × the window's peak danger in a sweep, or `max_sweeps`. The sweeps start from
//! Q = 0, an upper bound of Q* (no reward is positive), so every value only falls towards Q*.
//! Each sweep is a λ-contraction with fixed point Q*, so after a sweep whose largest change was
//! δ, every Q is within λ/(1−λ)·δ of Q* ([`Planner::error_bound`]).

use world::scenario::LearningConfig;
use world::{Action, Cell, Grid};

/// The stopping threshold, relative to the window's peak danger.
pub const TOLERANCE: f64 = 1e-6;

/// The four raster orders: (rows ascending, columns ascending) and so on.
const ORDERS: [(bool, bool); 4] = [(true, true), (false, false), (true, false), (false, true)];

/// The evader's window in grid coordinates, corners inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Window {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Window {
    /// The square of half-width `radius` around `at`, clipped to the grid.
    pub fn around(grid: &Grid, at: Cell, radius: u32) -> Window {
        let r = radius as i32;
        Window {
            x0: (at.x - r).max(0),
            y0: (at.y - r).max(0),
            x1: (at.x + r).min(grid.width() as i32 - 1),
            y1: (at.y + r).min(grid.height() as i32 - 1),
        }
    }

    pub fn contains(&self, c: Cell) -> bool {
        (self.x0..=self.x1).contains(&c.x) && (self.y0..=self.y1).contains(&c.y)
    }

    fn width(&self) -> usize {
        (self.x1 - self.x0 + 1) as usize
    }

    fn height(&self) -> usize {
        (self.y1 - self.y0 + 1) as usize
    }

    fn index(&self, c: Cell) -> Option<usize> {
        self.contains(c)
            .then(|| (c.y - self.y0) as usize * self.width() + (c.x - self.x0) as usize)
    }

    fn cell(&self, i: usize) -> Cell {
        let w = self.width();
        Cell::new(self.x0 + (i % w) as i32, self.y0 + (i / w) as i32)
    }
}

/// Whether any pursuer stands in the window around `at`: with none, there is nothing to plan
/// against (the policy then moves at random, as the paper's evaders do).
pub fn sees_pursuer(grid: &Grid, pursuers: &[Cell], at: Cell, radius: u32) -> bool {
    let window = Window::around(grid, at, radius);
    pursuers.iter().any(|p| window.contains(*p))
}

/// The danger map and Q table of one solve. The buffers are kept between solves (one planner
/// per evader), so once warm a tick allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct Planner {
    window: Window,
    /// Danger on the window padded by one ring (the cells a move out of it enters), row-major;
    /// the padding's off-grid cells are never read.
    danger: Vec<f64>,
    /// Per window cell and move (in `Action::MOVES` order): the reward of the move and where it
    /// leads; index `n` (the window's size) is the absorbing outside, whose value stays 0.
    gain: Vec<[f64; 4]>,
    next: Vec<[u32; 4]>,
    q: Vec<[f64; 4]>,
    /// max_a Q(s, a) per window cell, plus the outside's 0 at the end.
    value: Vec<f64>,
    /// Per-axis Gaussian factors of one pursuer, reused across pursuers.
    across: Vec<f64>,
    along: Vec<f64>,
    peak: f64,
    discount: f64,
    sweeps: u32,
    last_change: f64,
    limit: f64,
}

impl Planner {
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the danger map around `at` from the pursuers in its window and solves Q on it.
    pub fn solve(&mut self, grid: &Grid, pursuers: &[Cell], at: Cell, cfg: &LearningConfig) {
        self.solve_to(grid, pursuers, at, cfg, TOLERANCE);
    }

    /// [`Self::solve`] with another stopping threshold (tests solve to machine precision).
    pub(crate) fn solve_to(
        &mut self,
        grid: &Grid,
        pursuers: &[Cell],
        at: Cell,
        cfg: &LearningConfig,
        tolerance: f64,
    ) {
        self.window = Window::around(grid, at, cfg.radius);
        self.discount = cfg.discount;
        self.danger_map(pursuers, cfg.sigma);
        self.model(grid);
        self.limit = tolerance * self.peak;
        self.sweep(cfg.max_sweeps);
    }

    /// danger(c) on the padded window. The Gaussian of eq. 4's form factors into one term per
    /// axis, so each pursuer costs (w + h) exponentials and w·h products rather than w·h
    /// exponentials; with 33 pursuers on the paper's grid that is the difference that matters.
    fn danger_map(&mut self, pursuers: &[Cell], sigma: f64) {
        let win = self.window;
        let (pw, ph) = (win.width() + 2, win.height() + 2);
        self.danger.clear();
        self.danger.resize(pw * ph, 0.0);
        let two_s2 = 2.0 * sigma * sigma;
        let gauss = |d: i32| (-f64::from(d * d) / two_s2).exp();
        for p in pursuers.iter().filter(|p| win.contains(**p)) {
            self.across.clear();
            self.across
                .extend((0..pw as i32).map(|col| gauss(win.x0 - 1 + col - p.x)));
            self.along.clear();
            self.along
                .extend((0..ph as i32).map(|row| gauss(win.y0 - 1 + row - p.y)));
            for (row, gy) in self.along.iter().enumerate() {
                let line = &mut self.danger[row * pw..(row + 1) * pw];
                for (d, gx) in line.iter_mut().zip(&self.across) {
                    *d += gy * gx;
                }
            }
        }
        self.peak = self.danger.iter().fold(0.0f64, |m, d| m.max(*d));
    }

    /// danger(c) for a cell of the padded window, else 0.
    pub fn danger(&self, c: Cell) -> f64 {
        let win = self.window;
        let (dx, dy) = (c.x - win.x0 + 1, c.y - win.y0 + 1);
        let (pw, ph) = (win.width() + 2, win.height() + 2);
        if dx < 0 || dy < 0 || dx as usize >= pw || dy as usize >= ph {
            return 0.0;
        }
        self.danger[dy as usize * pw + dx as usize]
    }

    /// The transition table: for each window cell and move, its reward and its target.
    fn model(&mut self, grid: &Grid) {
        let win = self.window;
        let n = win.width() * win.height();
        self.gain.clear();
        self.next.clear();
        for i in 0..n {
            let c = win.cell(i);
            let mut gain = [0.0; 4];
            let mut next = [i as u32; 4];
            // An obstacle cell is never entered; its row stays "stay, pay 0" and its value 0.
            if grid.is_free(c) {
                for (k, a) in Action::MOVES.into_iter().enumerate() {
                    let to = c.step(a);
                    (gain[k], next[k]) = if !grid.is_free(to) {
                        (-self.danger(c), i as u32)
                    } else if let Some(j) = win.index(to) {
                        (-self.danger(to), j as u32)
                    } else {
                        (-self.danger(to), n as u32)
                    };
                }
            }
            self.gain.push(gain);
            self.next.push(next);
        }
        self.q.clear();
        self.q.resize(n, [0.0; 4]);
        self.value.clear();
        self.value.resize(n + 1, 0.0);
    }

    fn sweep(&mut self, max_sweeps: u32) {
        let (w, h) = (self.window.width(), self.window.height());
        let l = self.discount;
        self.sweeps = 0;
        self.last_change = f64::INFINITY;
        for s in 0..max_sweeps {
            let (rows_up, cols_up) = ORDERS[s as usize % ORDERS.len()];
            let mut largest = 0.0f64;
            for r in 0..h {
                let row = if rows_up { r } else { h - 1 - r };
                for c in 0..w {
                    let col = if cols_up { c } else { w - 1 - c };
                    let i = row * w + col;
                    let mut best = f64::NEG_INFINITY;
                    for k in 0..4 {
                        let new = self.gain[i][k] + l * self.value[self.next[i][k] as usize];
                        largest = largest.max((new - self.q[i][k]).abs());
                        self.q[i][k] = new;
                        best = best.max(new);
                    }
                    self.value[i] = best;
                }
            }
            self.sweeps = s + 1;
            self.last_change = largest;
            if largest <= self.limit {
                break;
            }
        }
    }

    /// Q(c, a) for a window cell and one of the four moves; `None` otherwise.
    pub fn q(&self, c: Cell, a: Action) -> Option<f64> {
        let k = Action::MOVES.iter().position(|m| *m == a)?;
        self.window.index(c).map(|i| self.q[i][k])
    }

    /// max_a Q(c, a) for a window cell; `None` outside it.
    pub fn value(&self, c: Cell) -> Option<f64> {
        self.window.index(c).map(|i| self.value[i])
    }

    /// The window of the last solve.
    pub fn window(&self) -> Window {
        self.window
    }

    /// The largest danger in the padded window (≥ 1 when a pursuer stands in it).
    pub fn peak(&self) -> f64 {
        self.peak
    }

    pub fn sweeps(&self) -> u32 {
        self.sweeps
    }

    /// Whether the last sweep changed nothing by more than the threshold.
    pub fn converged(&self) -> bool {
        self.last_change <= self.limit
    }

    /// How far any Q of the last solve may be from Q*: λ/(1−λ) × the last sweep's change.
    pub fn error_bound(&self) -> f64 {
        self.discount / (1.0 - self.discount) * self.last_change
    }
}
