//! Grid geometry: cells, the four moves (plus an optional stay), bounds and obstacles.

use pursuit_msgs::GridCell;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A grid cell. `x` is the column (grows right), `y` the row (grows down).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
}

impl Cell {
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }

    pub fn step(self, action: Action) -> Cell {
        let (dx, dy) = action.delta();
        Cell::new(self.x + dx, self.y + dy)
    }

    /// The four orthogonal neighbours (eq. 2's `neibor`), in the order up, down, left, right.
    pub fn neighbours(self) -> [Cell; 4] {
        Action::MOVES.map(|a| self.step(a))
    }

    pub fn manhattan(self, other: Cell) -> u32 {
        self.x.abs_diff(other.x) + self.y.abs_diff(other.y)
    }

    pub fn euclidean(self, other: Cell) -> f64 {
        let dx = f64::from(self.x - other.x);
        let dy = f64::from(self.y - other.y);
        (dx * dx + dy * dy).sqrt()
    }
}

impl From<GridCell> for Cell {
    fn from(c: GridCell) -> Self {
        Cell::new(c.x, c.y)
    }
}

impl From<Cell> for GridCell {
    fn from(c: Cell) -> Self {
        GridCell { x: c.x, y: c.y }
    }
}

/// An agent's action for one iteration. The paper's action set is the four moves; `Stay`
/// exists for scenarios that enable it and for agents whose move did not arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Action {
    Up,
    Down,
    Left,
    Right,
    Stay,
}

impl Action {
    /// The paper's action set A = {up, down, left, right}, in a fixed order that every
    /// tie-break in the project follows.
    pub const MOVES: [Action; 4] = [Action::Up, Action::Down, Action::Left, Action::Right];
    pub const ALL: [Action; 5] = [
        Action::Up,
        Action::Down,
        Action::Left,
        Action::Right,
        Action::Stay,
    ];

    pub fn delta(self) -> (i32, i32) {
        match self {
            Action::Up => (0, -1),
            Action::Down => (0, 1),
            Action::Left => (-1, 0),
            Action::Right => (1, 0),
            Action::Stay => (0, 0),
        }
    }

    /// The wire code of `pursuit_msgs/Move.action`.
    pub fn code(self) -> u8 {
        match self {
            Action::Up => pursuit_msgs::Move::ACTION_UP,
            Action::Down => pursuit_msgs::Move::ACTION_DOWN,
            Action::Left => pursuit_msgs::Move::ACTION_LEFT,
            Action::Right => pursuit_msgs::Move::ACTION_RIGHT,
            Action::Stay => pursuit_msgs::Move::ACTION_STAY,
        }
    }

    /// Decodes a wire code; `None` for a code no action has (a malformed message).
    pub fn from_code(code: u8) -> Option<Action> {
        Action::ALL.into_iter().find(|a| a.code() == code)
    }

    /// The action that leads from `from` to the orthogonally adjacent `to` (or `Stay`).
    pub fn between(from: Cell, to: Cell) -> Option<Action> {
        Action::ALL.into_iter().find(|a| from.step(*a) == to)
    }
}

/// The static part of the world: its size and obstacle cells.
///
/// Every agent's view of every state holds the grid, so it is shared rather than copied: the
/// obstacles are a bitmap (one bit per cell) and their list, both behind an `Arc`, and a clone
/// costs a reference count whatever the grid's size (a 1000 × 1000 grid as one `bool` per
/// cell, copied into each of 330 pursuers' views per tick, was most of a large scenario's time).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    width: u32,
    height: u32,
    /// Bit `i % 64` of word `i / 64` is set when the cell of row-major index `i` is an obstacle.
    bits: Arc<[u64]>,
    /// The obstacle cells in row-major order, without repeats.
    list: Arc<[Cell]>,
}

impl Grid {
    /// A grid without obstacles. Sizes are validated by the scenario; zero is rejected there.
    pub fn new(width: u32, height: u32) -> Self {
        Self::with_obstacles(width, height, &[])
    }

    pub fn with_obstacles(width: u32, height: u32, obstacles: &[Cell]) -> Self {
        let n = width as usize * height as usize;
        let mut bits = vec![0u64; n.div_ceil(64)];
        let mut indices: Vec<usize> = obstacles
            .iter()
            .filter(|c| Self::inside(width, height, **c))
            .map(|c| c.y as usize * width as usize + c.x as usize)
            .collect();
        indices.sort_unstable();
        indices.dedup();
        for &i in &indices {
            bits[i / 64] |= 1 << (i % 64);
        }
        let w = width as usize;
        let list = indices
            .iter()
            .map(|&i| Cell::new((i % w) as i32, (i / w) as i32))
            .collect();
        Self {
            width,
            height,
            bits: bits.into(),
            list,
        }
    }

    fn inside(width: u32, height: u32, c: Cell) -> bool {
        c.x >= 0 && c.y >= 0 && (c.x as u32) < width && (c.y as u32) < height
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn cell_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn contains(&self, c: Cell) -> bool {
        Self::inside(self.width, self.height, c)
    }

    /// Row-major index of an in-grid cell.
    pub fn index(&self, c: Cell) -> Option<usize> {
        self.contains(c)
            .then(|| c.y as usize * self.width as usize + c.x as usize)
    }

    pub fn cell_at(&self, index: usize) -> Cell {
        let w = self.width as usize;
        Cell::new((index % w) as i32, (index / w) as i32)
    }

    fn bit(&self, i: usize) -> bool {
        self.bits[i / 64] & (1 << (i % 64)) != 0
    }

    pub fn is_obstacle(&self, c: Cell) -> bool {
        self.index(c).is_some_and(|i| self.bit(i))
    }

    pub fn has_obstacles(&self) -> bool {
        !self.list.is_empty()
    }

    /// The obstacle cells in row-major order.
    pub fn obstacles(&self) -> &[Cell] {
        &self.list
    }

    pub fn obstacle_cells(&self) -> Vec<Cell> {
        self.list.to_vec()
    }

    /// In the grid and not an obstacle: a cell an agent may stand on.
    pub fn is_free(&self, c: Cell) -> bool {
        self.index(c).is_some_and(|i| !self.bit(i))
    }

    /// The diagonal length, the largest Euclidean distance between two cells.
    pub fn diagonal(&self) -> f64 {
        let w = f64::from(self.width.saturating_sub(1));
        let h = f64::from(self.height.saturating_sub(1));
        (w * w + h * h).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_codes_round_trip() {
        for a in Action::ALL {
            assert_eq!(Action::from_code(a.code()), Some(a));
        }
        assert_eq!(Action::from_code(200), None);
    }

    #[test]
    fn neighbours_and_bounds() {
        let g = Grid::with_obstacles(3, 2, &[Cell::new(1, 1)]);
        assert!(g.contains(Cell::new(2, 1)));
        assert!(!g.contains(Cell::new(3, 0)));
        assert!(!g.contains(Cell::new(0, -1)));
        assert!(g.is_obstacle(Cell::new(1, 1)));
        assert!(!g.is_free(Cell::new(1, 1)));
        assert_eq!(Cell::new(1, 1).neighbours()[0], Cell::new(1, 0));
        assert_eq!(
            g.cell_at(g.index(Cell::new(2, 1)).unwrap()),
            Cell::new(2, 1)
        );
        assert_eq!(
            Action::between(Cell::new(0, 0), Cell::new(1, 0)),
            Some(Action::Right)
        );
        assert_eq!(Action::between(Cell::new(0, 0), Cell::new(1, 1)), None);
    }

    #[test]
    fn obstacles_are_kept_once_in_row_major_order_and_off_grid_ones_dropped() {
        let cells = [
            Cell::new(70, 1),
            Cell::new(2, 0),
            Cell::new(70, 1),
            Cell::new(-1, 0),
            Cell::new(0, 2),
        ];
        let g = Grid::with_obstacles(100, 2, &cells);
        assert_eq!(g.obstacle_cells(), vec![Cell::new(2, 0), Cell::new(70, 1)]);
        assert!(g.is_obstacle(Cell::new(70, 1)) && !g.is_obstacle(Cell::new(69, 1)));
        assert!(g.has_obstacles() && !Grid::new(100, 2).has_obstacles());
        // A clone is the same grid (it shares the cells, not copies them).
        assert_eq!(g.clone(), g);
        assert_ne!(Grid::new(100, 2), g);
        assert_eq!(g.cell_count(), 200);
    }
}
