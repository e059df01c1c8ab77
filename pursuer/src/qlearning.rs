//! Path planning on the group's payoff map (Section 4.3): Q-learning over the grid's
//! deterministic moves, solved to its fixed point.
//!
//! State = the pursuer's cell; actions = the four moves (one into a wall or an obstacle leaves
//! the state unchanged); the reward of a transition is the payoff of the cell entered, r(s');
//! Q(s,a) ← (1−α)·Q(s,a) + α·(r(s') + λ·max_a' Q(s',a')). The updates are applied in full
//! Gauss–Seidel sweeps over every (s, a), cycling through the four raster directions so that
//! values travel across the grid in every direction within one cycle, until the largest change
//! of a sweep falls below `tolerance × max|r|` (or `max_sweeps`). With α = 1 this is Q-value
//! iteration, which for deterministic moves converges to Q*; the paper's "until all Q(s,a)
//! become optimal".
//!
//! Speed. Only the map's window, padded by one zero-reward ring and clipped to the grid, is
//! swept. On a grid without obstacles every cell outside it pays 0, so its value has an exact
//! closed form over the region's boundary cells b:
//! V(s) = max_b λ^(|s−b|₁−1) · (r(b) + λ·V(b)) (walk there on a shortest path, then continue
//! optimally); shortest paths between cells of a rectangle stay inside it, so leaving the
//! region never pays more than staying in it and the region can be solved on its own. Both
//! arguments need r ≥ 0, which eq. 4 guarantees; a map with a negative value, or a grid with
//! obstacles (detours break the closed form), is solved on the whole grid instead.
//!
//! The sweeps start from a lower bound of Q*: the value of oscillating between a cell and its
//! best neighbour (or bumping a wall). That start is itself the value of a policy, so the
//! sweeps still rise monotonically to the same fixed point; they only skip the slow geometric
//! build-up at the peaks, which cuts the number of sweeps severalfold.

use pursuit_msgs::PayoffMap;
use world::scenario::QLearningConfig;
use world::{Action, Cell, Grid};

/// The four raster orders: (rows ascending, columns ascending) and so on.
const ORDERS: [(bool, bool); 4] = [(true, true), (false, false), (true, false), (false, true)];

/// Where a move from a region cell leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Next {
    /// Another region cell, or the same one for a move into a wall or obstacle.
    Cell(usize),
    /// Out of the region into a cell that pays 0; valued by the closed form.
    Out,
}

/// A solved Q table for one payoff map.
#[derive(Debug, Clone)]
pub struct QTable {
    /// The swept region, in grid coordinates.
    x0: i32,
    y0: i32,
    w: usize,
    h: usize,
    /// Whether the region's sides are grid walls (up, down, left, right); a move across a
    /// side that is not a wall leaves the region.
    walls: [bool; 4],
    /// Obstacles inside the region, when the grid has any.
    blocked: Option<Vec<bool>>,
    discount: f64,
    reward: Vec<f64>,
    q: Vec<[f64; 4]>,
    value: Vec<f64>,
    /// For the closed form: per side (up, down, left, right), per position along it,
    /// max over that side's cells b of λ^(distance along the side) · (r(b) + λ·V(b)).
    sides: [Vec<f64>; 4],
    sweeps: u32,
    converged: bool,
    max_reward: f64,
}

impl QTable {
    /// Solves the map. The map must have passed [`crate::validate::payoff_map`].
    pub fn solve(grid: &Grid, map: &PayoffMap, cfg: &QLearningConfig) -> QTable {
        Self::solve_from(grid, map, cfg, true)
    }

    /// `warm`: start from the oscillation lower bound (else from zero, as textbook value
    /// iteration does; kept for the tests that measure what the warm start saves).
    pub(crate) fn solve_from(
        grid: &Grid,
        map: &PayoffMap,
        cfg: &QLearningConfig,
        warm: bool,
    ) -> QTable {
        let max_reward = map
            .values
            .iter()
            .fold(0.0f64, |m, v| m.max(f64::from(*v).abs()));
        let (gw, gh) = (grid.width() as i32, grid.height() as i32);
        let obstacles = grid.has_obstacles();
        let whole = obstacles || map.values.iter().any(|v| *v < 0.0);
        let (x0, y0, x1, y1) = if max_reward == 0.0 {
            // Nothing to plan on: an empty region, every value 0.
            (0, 0, -1, -1)
        } else if whole {
            (0, 0, gw - 1, gh - 1)
        } else {
            (
                (map.origin_x - 1).max(0),
                (map.origin_y - 1).max(0),
                (map.origin_x + map.width as i32).min(gw - 1),
                (map.origin_y + map.height as i32).min(gh - 1),
            )
        };
        let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        let n = w * h;
        let mut table = QTable {
            x0,
            y0,
            w,
            h,
            walls: [y0 == 0, y1 == gh - 1, x0 == 0, x1 == gw - 1],
            blocked: None,
            discount: cfg.discount,
            reward: vec![0.0; n],
            q: vec![[0.0; 4]; n],
            value: vec![0.0; n],
            sides: Default::default(),
            sweeps: 0,
            converged: true,
            max_reward,
        };
        if n == 0 {
            return table;
        }
        if obstacles {
            table.blocked = Some((0..n).map(|i| grid.is_obstacle(table.cell(i))).collect());
        }
        let mw = map.width as usize;
        for row in 0..map.height as i32 {
            for col in 0..map.width as i32 {
                let c = Cell::new(map.origin_x + col, map.origin_y + row);
                if let Some(i) = table.index(c) {
                    table.reward[i] = f64::from(map.values[row as usize * mw + col as usize]);
                }
            }
        }
        if warm {
            table.warm_start();
        }
        table.sweep(cfg);
        table.sides = table.side_values();
        table
    }

    /// The move `k` (in `Action::MOVES` order) from region cell `i`.
    #[inline]
    fn next(&self, i: usize, k: usize) -> Next {
        let (row, col) = (i / self.w, i % self.w);
        let inside = match k {
            0 => (row > 0).then(|| i - self.w),
            1 => (row + 1 < self.h).then(|| i + self.w),
            2 => (col > 0).then(|| i - 1),
            _ => (col + 1 < self.w).then(|| i + 1),
        };
        match inside {
            Some(j) if self.blocked.as_ref().is_some_and(|b| b[j]) => Next::Cell(i),
            Some(j) => Next::Cell(j),
            None if self.walls[k] => Next::Cell(i),
            None => Next::Out,
        }
    }

    fn warm_start(&mut self) {
        let l = self.discount;
        let n = self.w * self.h;
        let mut lower = vec![0.0f64; n];
        for (i, slot) in lower.iter_mut().enumerate() {
            for k in 0..4 {
                if let Next::Cell(j) = self.next(i, k) {
                    let v = if j == i {
                        self.reward[i] / (1.0 - l)
                    } else {
                        (self.reward[j] + l * self.reward[i]) / (1.0 - l * l)
                    };
                    *slot = slot.max(v);
                }
            }
        }
        for i in 0..n {
            let mut best = 0.0f64;
            for k in 0..4 {
                if let Next::Cell(j) = self.next(i, k) {
                    self.q[i][k] = self.reward[j] + l * lower[j];
                    best = best.max(self.q[i][k]);
                }
            }
            self.value[i] = best;
        }
    }

    fn sweep(&mut self, cfg: &QLearningConfig) {
        let (l, alpha) = (self.discount, cfg.alpha);
        let limit = cfg.tolerance * self.max_reward;
        let (w, h) = (self.w, self.h);
        let n = w * h;
        // The transitions as a table, with moves out of the region sent to a sentinel entry
        // n whose target is so low that it never wins a max and never changes: the inner loop
        // then needs no branch.
        const NEVER: f64 = -1e300;
        let mut next = vec![[0u32; 4]; n];
        for (i, slot) in next.iter_mut().enumerate() {
            for (k, j) in slot.iter_mut().enumerate() {
                *j = match self.next(i, k) {
                    Next::Cell(j) => j as u32,
                    Next::Out => {
                        self.q[i][k] = NEVER;
                        n as u32
                    }
                };
            }
        }
        let mut reward = std::mem::take(&mut self.reward);
        reward.push(NEVER);
        self.value.push(0.0);
        self.converged = false;
        for s in 0..cfg.max_sweeps {
            let (rows_up, cols_up) = ORDERS[s as usize % ORDERS.len()];
            let mut largest = 0.0f64;
            for r in 0..h {
                let row = if rows_up { r } else { h - 1 - r };
                for c in 0..w {
                    let col = if cols_up { c } else { w - 1 - c };
                    let i = row * w + col;
                    let q = &mut self.q[i];
                    let mut best = NEVER;
                    for k in 0..4 {
                        let j = next[i][k] as usize;
                        let target = reward[j] + l * self.value[j];
                        let old = q[k];
                        let new = old + alpha * (target - old);
                        largest = largest.max((new - old).abs());
                        q[k] = new;
                        best = best.max(new);
                    }
                    self.value[i] = best;
                }
            }
            self.sweeps = s + 1;
            if largest < limit {
                self.converged = true;
                break;
            }
        }
        reward.pop();
        self.value.pop();
        self.reward = reward;
    }

    /// The 1-D transforms behind the closed form. A cell beyond a side reaches the region
    /// first through that side, so only the side's cells b matter, and
    /// λ^(|s−b|₁−1) splits into a factor across the side and one along it; the factor along
    /// it is maximised here once per position (two passes), so a query costs O(1).
    fn side_values(&self) -> [Vec<f64>; 4] {
        let l = self.discount;
        let b = |i: usize| self.reward[i] + l * self.value[i];
        let transform = |mut v: Vec<f64>| {
            for k in 1..v.len() {
                v[k] = v[k].max(l * v[k - 1]);
            }
            for k in (0..v.len().saturating_sub(1)).rev() {
                v[k] = v[k].max(l * v[k + 1]);
            }
            v
        };
        let (w, h) = (self.w, self.h);
        let mut sides: [Vec<f64>; 4] = Default::default();
        for (k, side) in sides.iter_mut().enumerate() {
            if self.walls[k] {
                continue;
            }
            *side = transform(match k {
                0 => (0..w).map(b).collect(),
                1 => (0..w).map(|c| b((h - 1) * w + c)).collect(),
                2 => (0..h).map(|r| b(r * w)).collect(),
                _ => (0..h).map(|r| b(r * w + w - 1)).collect(),
            });
        }
        sides
    }

    fn index(&self, c: Cell) -> Option<usize> {
        let (dx, dy) = (c.x - self.x0, c.y - self.y0);
        (dx >= 0 && dy >= 0 && (dx as usize) < self.w && (dy as usize) < self.h)
            .then(|| dy as usize * self.w + dx as usize)
    }

    fn cell(&self, i: usize) -> Cell {
        Cell::new(self.x0 + (i % self.w) as i32, self.y0 + (i / self.w) as i32)
    }

    /// r(c): the payoff of entering `c` (0 outside the map's window).
    pub fn reward(&self, c: Cell) -> f64 {
        self.index(c).map_or(0.0, |i| self.reward[i])
    }

    /// V(c) = max_a Q(c, a); exact outside the swept region by the closed form.
    pub fn value(&self, c: Cell) -> f64 {
        if let Some(i) = self.index(c) {
            return self.value[i];
        }
        if self.w == 0 || self.h == 0 {
            return 0.0;
        }
        let l = self.discount;
        let (x1, y1) = (self.x0 + self.w as i32 - 1, self.y0 + self.h as i32 - 1);
        // Distance beyond the region along each axis, and the clamped position along it.
        let (col, dx) = clamp_axis(c.x, self.x0, x1);
        let (row, dy) = clamp_axis(c.y, self.y0, y1);
        let mut best = 0.0f64;
        let mut side = |k: usize, across: u32, along_pos: usize, along_extra: u32| {
            if let Some(v) = self.sides[k].get(along_pos) {
                best = best.max(v * l.powi((across - 1 + along_extra) as i32));
            }
        };
        if c.y < self.y0 {
            side(0, dy, col, dx);
        }
        if c.y > y1 {
            side(1, dy, col, dx);
        }
        if c.x < self.x0 {
            side(2, dx, row, dy);
        }
        if c.x > x1 {
            side(3, dx, row, dy);
        }
        best
    }

    /// Q(s, a) for any in-grid cell: the payoff of the cell the move enters plus the
    /// discounted value from there.
    pub fn q(&self, grid: &Grid, s: Cell, a: Action) -> f64 {
        let to = s.step(a);
        let to = if grid.is_free(to) { to } else { s };
        if let (Some(i), Some(k)) = (self.index(s), Action::MOVES.iter().position(|m| *m == a)) {
            if let Next::Cell(_) = self.next(i, k) {
                return self.q[i][k];
            }
        }
        self.reward(to) + self.discount * self.value(to)
    }

    /// Sweeps run, and whether they met the tolerance before `max_sweeps`.
    pub fn sweeps(&self) -> (u32, bool) {
        (self.sweeps, self.converged)
    }

    /// A map that pays nothing anywhere: every Q is 0 and gives no direction.
    pub fn is_flat(&self) -> bool {
        self.max_reward == 0.0
    }

    /// Cells swept (the padded window, or the whole grid).
    pub fn region_cells(&self) -> usize {
        self.w * self.h
    }
}

/// `v` clamped into `lo..=hi` as an offset from `lo`, and how far outside it was.
fn clamp_axis(v: i32, lo: i32, hi: i32) -> (usize, u32) {
    let clamped = v.clamp(lo, hi);
    ((clamped - lo) as usize, v.abs_diff(clamped))
}

#[cfg(test)]
mod tests;
