//! The choice of the next move: the joint capture step near an evader, and collision-aware
//! greedy moves elsewhere.
//!
//! Near its target (within `engage_radius`) a pursuer plans one tick ahead for the few
//! teammates closest to the same evader: it enumerates their joint moves, weighs each against
//! every move the evader can make (a random evader picks uniformly among its open moves) and
//! against the contests for a cell that a member and the evader both enter, and scores the
//! outcomes by eq. 2. Every member computes the same plan from the same state, so the team
//! coordinates without exchanging a message. The plan exploits what the move rule allows: an
//! evader whose other neighbours are blocked has one way out, and a member entering that cell
//! at the same time either wins it (the evader stays, boxed in) or keeps the evader next to
//! itself.
//!
//! Scores are integers (outcome weights are multiples of 1/24), so every member ranks the
//! joint moves identically, bit for bit, and ties go to the first in enumeration order.

use crate::qlearning::QTable;
use world::rules::{hold_action, open_moves, Surroundings};
use world::scenario::ConflictRule;
use world::{Action, Cell, EvaderView, StateView};

/// Score weights: a capture outweighs everything; then fewer ways out for the evader; then
/// members closer to it.
const W_CAPTURE: i64 = 1000;
const W_OPEN: i64 = 10;
const W_DIST: i64 = 1;
/// Outcome weights are in 1/24ths: 24 is divisible by 1..=4 open moves and then by 2 for a
/// 50/50 contest.
const WHOLE: i64 = 24;

/// The group's live evader nearest to `from` (Manhattan), ties to the lowest id.
pub fn nearest_evader(view: &StateView, evaders: &[u32], from: Cell) -> Option<(EvaderView, u32)> {
    evaders
        .iter()
        .filter_map(|&id| view.evaders.get(id as usize))
        .filter(|e| !e.captured)
        .map(|e| (*e, e.cell.manhattan(from)))
        .min_by_key(|(e, d)| (*d, e.id))
}

/// The members that plan the capture of `target` together: the group's pursuers whose
/// nearest group evader it is and who are within `radius` of it, by (distance, id), the first
/// `size` of them; `me` is always in, replacing the last if it would not be.
pub fn team(
    view: &StateView,
    group_pursuers: &[u32],
    group_evaders: &[u32],
    target: &EvaderView,
    me: u32,
    radius: u32,
    size: u32,
) -> Vec<u32> {
    let mut candidates: Vec<(u32, u32)> = group_pursuers
        .iter()
        .filter_map(|&id| view.pursuers.get(id as usize).map(|c| (id, *c)))
        .filter_map(|(id, cell)| {
            let (nearest, d) = nearest_evader(view, group_evaders, cell)?;
            (nearest.id == target.id && d <= radius).then_some((d, id))
        })
        .collect();
    candidates.sort_unstable();
    let size = size.max(1) as usize;
    let mut members: Vec<u32> = candidates.iter().take(size).map(|&(_, id)| id).collect();
    if !members.contains(&me) {
        members.truncate(size - 1);
        members.insert(0, me);
        // Keep (distance, id) order so that the enumeration order is well defined.
        let key = |id: &u32| {
            let d = view
                .pursuers
                .get(*id as usize)
                .map_or(u32::MAX, |c| c.manhattan(target.cell));
            (d, *id)
        };
        members.sort_by_key(key);
    }
    members
}

/// One member's candidate for the tick.
#[derive(Debug, Clone, Copy)]
struct Opt {
    action: Action,
    cell: Cell,
    /// Bit p: the cell is next to evader position p.
    adj: u8,
    dist: [i64; 5],
    /// The evader position this move enters (a possible contest), if any.
    enters: Option<usize>,
}

/// What the evader's surroundings hold apart from the members, per evader position.
#[derive(Debug, Clone, Copy, Default)]
struct Fixed {
    walls: u32,
    obstacles: u32,
    pursuers: u32,
    /// Neighbours the evader could not enter next tick, whatever the members do.
    closed: u32,
}

/// The joint capture step: the action of each member of `team` (in its order).
pub fn plan(
    view: &StateView,
    team: &[u32],
    target: &EvaderView,
    conflict: ConflictRule,
) -> Vec<Action> {
    let planner = Planner::new(view, team, target, conflict);
    planner.best()
}

struct Planner<'a> {
    view: &'a StateView,
    target: EvaderView,
    /// Per evader position (where it stands, then one step in each of `Action::MOVES`).
    fixed: [Fixed; 5],
    /// (position, weight in 1/24ths) for each move the evader may make.
    outcomes: Vec<(usize, i64)>,
    options: Vec<Vec<Opt>>,
    starts: Vec<Opt>,
    /// Share of a contest the member wins, in halves (0, 1 or 2).
    member_share: i64,
}

impl<'a> Planner<'a> {
    fn new(view: &'a StateView, team: &[u32], target: &EvaderView, conflict: ConflictRule) -> Self {
        let e = target.cell;
        let mut positions = [e; 5];
        for (k, a) in Action::MOVES.into_iter().enumerate() {
            positions[k + 1] = e.step(a);
        }
        let member_cells: Vec<Cell> = team
            .iter()
            .filter_map(|&id| view.pursuers.get(id as usize).copied())
            .collect();
        let grid = &view.grid;
        let mut fixed = [Fixed::default(); 5];
        for (p, slot) in fixed.iter_mut().enumerate() {
            if !grid.is_free(positions[p]) {
                continue;
            }
            for n in positions[p].neighbours() {
                if !grid.contains(n) {
                    slot.walls += 1;
                    slot.closed += 1;
                } else if grid.is_obstacle(n) {
                    slot.obstacles += 1;
                    slot.closed += 1;
                } else if member_cells.contains(&n) || n == e {
                    // Members are counted from their moves; the evader's own cell empties.
                } else if view.is_pursuer(n) {
                    slot.pursuers += 1;
                    slot.closed += 1;
                } else if view.is_occupied(n) {
                    slot.closed += 1;
                }
            }
        }
        let occupied = |c: Cell| view.is_occupied(c);
        let open = open_moves(grid, e, &occupied);
        let outcomes: Vec<(usize, i64)> = if open.is_empty() {
            vec![(0, WHOLE)]
        } else {
            let w = WHOLE / open.len() as i64;
            open.iter()
                .map(|a| {
                    let k = Action::MOVES.iter().position(|m| m == a).unwrap_or(0);
                    (k + 1, w)
                })
                .collect()
        };
        let describe = |action: Action, cell: Cell| {
            let mut adj = 0u8;
            let mut dist = [0i64; 5];
            let mut enters = None;
            for (p, pos) in positions.iter().enumerate() {
                let d = cell.manhattan(*pos);
                dist[p] = i64::from(d);
                if d == 1 {
                    adj |= 1 << p;
                }
                if d == 0 && p > 0 {
                    enters = Some(p);
                }
            }
            Opt {
                action,
                cell,
                adj,
                dist,
                enters,
            }
        };
        let mut options = Vec::with_capacity(member_cells.len());
        let mut starts = Vec::with_capacity(member_cells.len());
        for &c in &member_cells {
            let mut list = Vec::with_capacity(5);
            if let Some(a) = hold_action(grid, c, &occupied, view.allow_stay) {
                list.push(describe(a, c));
            }
            for a in Action::MOVES {
                let to = c.step(a);
                if grid.is_free(to) && !view.is_occupied(to) {
                    list.push(describe(a, to));
                }
            }
            options.push(list);
            starts.push(describe(Action::Stay, c));
        }
        let member_share = match conflict {
            ConflictRule::Random => 1,
            ConflictRule::PursuersFirst => 2,
            ConflictRule::EvadersFirst => 0,
        };
        Self {
            view,
            target: *target,
            fixed,
            outcomes,
            options,
            starts,
            member_share,
        }
    }

    /// The value of the evader ending at position `p` with `adj` members next to it and the
    /// members `dist` away in total.
    #[inline]
    fn value(&self, p: usize, adj: u32, dist: i64) -> i64 {
        let f = &self.fixed[p];
        let s = Surroundings {
            pursuers: f.pursuers + adj,
            obstacles: f.obstacles,
            walls: f.walls,
        };
        let captured = s.captures(self.target.difficulty, self.view.capture);
        let open = 4u32.saturating_sub(f.closed + adj);
        W_CAPTURE * i64::from(captured) - W_OPEN * i64::from(open) - W_DIST * dist
    }

    fn best(&self) -> Vec<Action> {
        let m = self.options.len();
        let mut choice = vec![0usize; m];
        let mut best: Option<(i64, Vec<usize>)> = None;
        let mut state = Search {
            adj: [0; 5],
            dist: [0; 5],
            owner: [usize::MAX; 5],
            cells: Vec::with_capacity(m),
        };
        self.search(0, &mut choice, &mut state, &mut best);
        match best {
            Some((_, picks)) => picks
                .iter()
                .enumerate()
                .map(|(j, &o)| self.options[j][o].action)
                .collect(),
            // No joint move without two members entering the same cell: everyone holds (or
            // takes its first move).
            None => self
                .options
                .iter()
                .map(|o| o.first().map_or(Action::Stay, |x| x.action))
                .collect(),
        }
    }

    fn search(
        &self,
        j: usize,
        choice: &mut Vec<usize>,
        st: &mut Search,
        best: &mut Option<(i64, Vec<usize>)>,
    ) {
        if j == self.options.len() {
            let score = self.score(st);
            if best.as_ref().is_none_or(|(b, _)| score > *b) {
                *best = Some((score, choice.clone()));
            }
            return;
        }
        for (o, opt) in self.options[j].iter().enumerate() {
            if st.cells.contains(&opt.cell) {
                continue;
            }
            choice[j] = o;
            st.cells.push(opt.cell);
            for p in 0..5 {
                st.adj[p] += u32::from(opt.adj >> p & 1);
                st.dist[p] += opt.dist[p];
            }
            if let Some(p) = opt.enters {
                st.owner[p] = j;
            }
            self.search(j + 1, choice, st, best);
            if let Some(p) = opt.enters {
                st.owner[p] = usize::MAX;
            }
            for p in 0..5 {
                st.adj[p] -= u32::from(opt.adj >> p & 1);
                st.dist[p] -= opt.dist[p];
            }
            st.cells.pop();
        }
    }

    /// Expected score of the joint move in `st`, in 1/24ths.
    fn score(&self, st: &Search) -> i64 {
        let mut total = 0i64;
        for &(p, w) in &self.outcomes {
            let owner = st.owner[p];
            if p == 0 || owner == usize::MAX {
                total += w * self.value(p, st.adj[p], st.dist[p]);
                continue;
            }
            // A member enters the cell the evader enters: one of them gets it.
            let won = w * self.member_share / 2;
            let lost = w - won;
            if won > 0 {
                total += won * self.value(0, st.adj[0], st.dist[0]);
            }
            if lost > 0 {
                let start = &self.starts[owner];
                let adj = st.adj[p] + u32::from(start.adj >> p & 1);
                let dist = st.dist[p] + start.dist[p];
                total += lost * self.value(p, adj, dist);
            }
        }
        total
    }
}

/// The running sums of a partial joint move.
struct Search {
    /// Members next to each evader position.
    adj: [u32; 5],
    dist: [i64; 5],
    /// The member entering each evader position.
    owner: [usize; 5],
    cells: Vec<Cell>,
}

/// The move that keeps `at` in place: `Stay` where allowed, else a move that bumps; a free
/// move only when nothing around is blocked (then the pursuer cannot stay).
pub fn hold(view: &StateView, at: Cell) -> Action {
    let occupied = |c: Cell| view.is_occupied(c);
    hold_action(&view.grid, at, &occupied, view.allow_stay).unwrap_or(Action::Up)
}

/// Away from the evaders: the open move with the highest Q (ties in `Action::MOVES` order);
/// holds when every neighbour is taken.
pub fn greedy_q(view: &StateView, at: Cell, table: &QTable) -> Action {
    best_open_move(view, at, |a, _| table.q(&view.grid, at, a))
}

/// The open move that brings `at` closest to `goal` (ties in `Action::MOVES` order).
pub fn toward(view: &StateView, at: Cell, goal: Cell) -> Action {
    best_open_move(view, at, |_, to| -f64::from(to.manhattan(goal)))
}

/// Only moves into cells empty at the start of the tick: a move into an occupied cell fails
/// anyway, and two pursuers of one group heading the same way would otherwise queue.
fn best_open_move(view: &StateView, at: Cell, score: impl Fn(Action, Cell) -> f64) -> Action {
    let mut best: Option<(Action, f64)> = None;
    for a in Action::MOVES {
        let to = at.step(a);
        if !view.grid.is_free(to) || view.is_occupied(to) {
            continue;
        }
        let s = score(a, to);
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((a, s));
        }
    }
    best.map_or_else(|| hold(view, at), |(a, _)| a)
}

#[cfg(test)]
mod tests;
