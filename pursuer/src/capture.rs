//! The joint capture step near an evader (one-step look-ahead on eq. 2).
//!
//! Everyone engaged with an evader (the group's pursuers going for it, within
//! `engage_radius`) computes the same plan from the same state, so the team coordinates
//! without exchanging a message:
//! - each free side of the evader is given to the engaged pursuer closest to it, so the team
//!   closes in from different sides instead of queueing behind one another;
//! - those side-holders (up to `planner_members`) are planned jointly: every joint move is
//!   weighed against every move the evader can make (a random evader picks uniformly among
//!   its open moves) and against the contest when a member and the evader enter the same
//!   cell, and scored by 1000·P(capture) − 10·E[ways out left] − E[Σ distance to own side];
//! - the others wait a few cells off, out of the way.
//!
//! The move rule makes contests the heart of it: nobody can follow into a vacated cell, so a
//! d = 4 evader in the open is caught only when its move fails. An evader with one way out
//! must take it, and a member entering that cell at the same moment wins it half the time
//! (the evader stays, boxed in); more generally, when members two steps away can enter every
//! way out at once, whichever the evader takes is contested. That position is valued as a
//! discounted chance of a capture, which draws the team into it. A box that another evader
//! completes captures nothing and freezes everyone, so it is valued like a loose evader.
//!
//! Scores are integers (outcome weights are multiples of 1/24), so every member ranks the
//! joint moves identically, bit for bit, and ties go to the first in enumeration order
//! (members by side, options holding first, then `Action::MOVES`).

use crate::steer::hold;
use world::rules::{hold_action, open_moves, Surroundings};
use world::scenario::ConflictRule;
use world::{Action, Cell, EvaderView, StateView};

/// Score weights: a capture outweighs everything; then fewer ways out for the evader; then
/// members closer to their sides of it.
const W_CAPTURE: i64 = 1000;
const W_OPEN: i64 = 10;
const W_DIST: i64 = 1;
/// A position from which the members can contest every way out next tick: a capture one
/// tick later (discounted by 0.8), times the chance of winning the contest (½ under the
/// random rule, 1 when pursuers win contests, 0 when evaders do).
const W_THREAT: i64 = 800;
/// An evader boxed in but not captured counts as this many ways out.
const STUCK_AS_OPEN: u32 = 3;
/// Pursuers beyond the joint plan wait this far from the evader, leaving room to manoeuvre.
const RESERVE_DISTANCE: u32 = 3;
/// Outcome weights are in 1/24ths: 24 is divisible by 1..=4 open moves and then by 2 for a
/// 50/50 contest.
const WHOLE: i64 = 24;

/// One member's candidate for the tick.
#[derive(Debug, Clone, Copy)]
struct Opt {
    action: Action,
    cell: Cell,
    /// Bit p: the cell is next to evader position p.
    adj: u8,
    /// Bit p: the cell is two steps from evader position p (next to one of its neighbours).
    near: u8,
    /// Per evader position p, bit k: the cell is neighbour k of p.
    on: [u8; 5],
    /// Per evader position p, bit k: the cell is next to neighbour k of p.
    touches: [u8; 5],
    dist: [i64; 5],
    /// The evader position this move enters (a possible contest), if any.
    enters: Option<usize>,
}

/// What the evader's surroundings hold apart from the planned members, per evader position.
#[derive(Debug, Clone, Copy, Default)]
struct Fixed {
    walls: u32,
    obstacles: u32,
    pursuers: u32,
    /// Neighbours the evader could not enter next tick, whatever the members do.
    closed: u32,
    /// The other neighbours (bit k: neighbour k in `Action::MOVES` order): open next tick
    /// unless a member stands on one.
    exits: u8,
}

/// The capture step of everyone engaged with `target`: `engaged` are the group's pursuers
/// going for it within the engage radius. Returns each one's action, in `engaged` order.
///
/// Each free side of the evader gets the engaged pursuer closest to it (closest pairs first,
/// ties by id, then side); those side-holders, topped up with the next closest up to
/// `joint_size`, are planned jointly. The rest close in greedily but keep off the evader's
/// neighbour cells, and the joint plan treats them as fixed where they go. Everyone engaged
/// computes all of this from the same state, so all of them follow one plan.
pub fn plan(
    view: &StateView,
    engaged: &[u32],
    target: &EvaderView,
    conflict: ConflictRule,
    joint_size: usize,
) -> Vec<Action> {
    let cells: Vec<Cell> = engaged
        .iter()
        .map(|&id| {
            view.pursuers
                .get(id as usize)
                .copied()
                .unwrap_or(target.cell)
        })
        .collect();
    let e = target.cell;
    let sides = assign_sides(view, e, engaged, &cells);
    // Side-holders first (closest to their side first), then the others by distance.
    let mut order: Vec<usize> = (0..engaged.len()).collect();
    order.sort_by_key(|&j| match sides[j] {
        Some(k) => (0, cells[j].manhattan(e.step(Action::MOVES[k])), engaged[j]),
        None => (1, cells[j].manhattan(e), engaged[j]),
    });
    let joint: Vec<usize> = order.iter().copied().take(joint_size.max(1)).collect();
    let mut actions = vec![Action::Stay; engaged.len()];
    // The others, in id order, each claiming the cell it goes to.
    let mut claimed: Vec<Cell> = Vec::new();
    let mut rest: Vec<usize> = order.iter().copied().skip(joint.len()).collect();
    rest.sort_by_key(|&j| engaged[j]);
    for &j in &rest {
        // A side-holder beyond `joint_size` still heads for its side; only pursuers without
        // a side wait off the evader (else too small a joint size could never box it in).
        let (a, to) = match sides[j] {
            Some(k) => side_move(view, cells[j], e.step(Action::MOVES[k]), &claimed),
            None => reserve_move(view, cells[j], e, &claimed),
        };
        actions[j] = a;
        claimed.push(to);
    }
    let moved: Vec<(Cell, Cell)> = rest
        .iter()
        .map(|&j| cells[j])
        .zip(claimed.iter().copied())
        .collect();
    let members: Vec<(Cell, Option<usize>)> = joint.iter().map(|&j| (cells[j], sides[j])).collect();
    let planner = Planner::new(view, &members, &moved, target, conflict);
    for (k, a) in planner.best().into_iter().enumerate() {
        actions[joint[k]] = a;
    }
    actions
}

/// Each free side of `e` (an index into `Action::MOVES`) goes to the engaged pursuer closest
/// to it: closest (pursuer, side) pairs first, ties by pursuer id, then side order.
fn assign_sides(view: &StateView, e: Cell, ids: &[u32], cells: &[Cell]) -> Vec<Option<usize>> {
    let mut pairs: Vec<(u32, u32, usize, usize)> = Vec::with_capacity(cells.len() * 4);
    for (k, a) in Action::MOVES.into_iter().enumerate() {
        let side = e.step(a);
        if !view.grid.is_free(side) {
            continue;
        }
        for (j, c) in cells.iter().enumerate() {
            pairs.push((c.manhattan(side), ids[j], k, j));
        }
    }
    pairs.sort_unstable();
    let mut out = vec![None; cells.len()];
    let mut side_taken = [false; 4];
    for (_, _, k, j) in pairs {
        if side_taken[k] || out[j].is_some() {
            continue;
        }
        side_taken[k] = true;
        out[j] = Some(k);
    }
    out
}

/// The move (or hold) that brings `at` closest to `side`, onto no claimed cell.
fn side_move(view: &StateView, at: Cell, side: Cell, claimed: &[Cell]) -> (Action, Cell) {
    let occupied = |c: Cell| view.is_occupied(c);
    let mut best: Option<(Action, Cell, u32)> =
        hold_action(&view.grid, at, &occupied, view.allow_stay)
            .map(|a| (a, at, at.manhattan(side)));
    for a in Action::MOVES {
        let to = at.step(a);
        if !view.grid.is_free(to) || view.is_occupied(to) || claimed.contains(&to) {
            continue;
        }
        let d = to.manhattan(side);
        if best.is_none_or(|(_, _, b)| d < b) {
            best = Some((a, to, d));
        }
    }
    best.map_or_else(
        || reserve_move(view, at, side, claimed),
        |(a, to, _)| (a, to),
    )
}

/// A pursuer beyond the joint plan: closer to the evader down to [`RESERVE_DISTANCE`] (a
/// crowd packed around an evader jams everyone, the planned members included), never onto a
/// cell next to it nor onto a cell another has claimed; holds if nothing is better.
fn reserve_move(view: &StateView, at: Cell, e: Cell, claimed: &[Cell]) -> (Action, Cell) {
    let occupied = |c: Cell| view.is_occupied(c);
    let mut best: Option<(Action, Cell, u32)> =
        hold_action(&view.grid, at, &occupied, view.allow_stay)
            .filter(|_| !claimed.contains(&at))
            .map(|a| (a, at, at.manhattan(e).max(RESERVE_DISTANCE)));
    for a in Action::MOVES {
        let to = at.step(a);
        if !view.grid.is_free(to) || view.is_occupied(to) || claimed.contains(&to) {
            continue;
        }
        let d = to.manhattan(e).max(RESERVE_DISTANCE);
        if to.manhattan(e) < 2 {
            continue;
        }
        if best.is_none_or(|(_, _, b)| d < b) {
            best = Some((a, to, d));
        }
    }
    match best {
        Some((a, to, _)) => (a, to),
        None => {
            // Must move and every move is unwelcome: take the first one that can succeed.
            let a = Action::MOVES
                .into_iter()
                .find(|a| {
                    let to = at.step(*a);
                    view.grid.is_free(to) && !view.is_occupied(to) && !claimed.contains(&to)
                })
                .unwrap_or(Action::Up);
            let to = at.step(a);
            (
                a,
                if view.grid.is_free(to) && !view.is_occupied(to) {
                    to
                } else {
                    at
                },
            )
        }
    }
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
    /// `members`: the jointly planned pursuers' cells and sides; `moved`: the other engaged
    /// pursuers as (from, to).
    fn new(
        view: &'a StateView,
        members: &[(Cell, Option<usize>)],
        moved: &[(Cell, Cell)],
        target: &EvaderView,
        conflict: ConflictRule,
    ) -> Self {
        let e = target.cell;
        let mut positions = [e; 5];
        for (k, a) in Action::MOVES.into_iter().enumerate() {
            positions[k + 1] = e.step(a);
        }
        let grid = &view.grid;
        let is_member = |c: Cell| members.iter().any(|(m, _)| *m == c);
        let vacated = |c: Cell| moved.iter().any(|(from, to)| *from == c && *to != c);
        let arrived = |c: Cell| moved.iter().any(|(from, to)| *to == c && *from != c);
        let mut fixed = [Fixed::default(); 5];
        for (p, slot) in fixed.iter_mut().enumerate() {
            if !grid.is_free(positions[p]) {
                continue;
            }
            for (k, n) in positions[p].neighbours().into_iter().enumerate() {
                if !grid.contains(n) {
                    slot.walls += 1;
                    slot.closed += 1;
                } else if grid.is_obstacle(n) {
                    slot.obstacles += 1;
                    slot.closed += 1;
                } else if is_member(n) || n == e {
                    // Members are counted from their moves; the evader's own cell empties.
                    slot.exits |= 1 << k;
                } else if (view.is_pursuer(n) && !vacated(n)) || arrived(n) {
                    slot.pursuers += 1;
                    slot.closed += 1;
                } else if view.is_occupied(n) && !view.is_pursuer(n) {
                    slot.closed += 1;
                } else {
                    slot.exits |= 1 << k;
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
        let describe = |action: Action, cell: Cell, side: Option<usize>| {
            let mut adj = 0u8;
            let mut near = 0u8;
            let mut on = [0u8; 5];
            let mut touches = [0u8; 5];
            let mut dist = [0i64; 5];
            let mut enters = None;
            for (p, pos) in positions.iter().enumerate() {
                let d = cell.manhattan(*pos);
                // Distance to the member's own side of the evader, so that the team closes in
                // from different sides instead of queueing behind one another.
                let goal = side.map_or(*pos, |k| pos.step(Action::MOVES[k]));
                dist[p] = i64::from(cell.manhattan(goal));
                if d == 1 {
                    adj |= 1 << p;
                }
                if d == 2 {
                    near |= 1 << p;
                }
                for (k, n) in pos.neighbours().into_iter().enumerate() {
                    match cell.manhattan(n) {
                        0 => on[p] |= 1 << k,
                        1 => touches[p] |= 1 << k,
                        _ => {}
                    }
                }
                if d == 0 && p > 0 {
                    enters = Some(p);
                }
            }
            Opt {
                action,
                cell,
                adj,
                near,
                on,
                touches,
                dist,
                enters,
            }
        };
        let claimed = |c: Cell| moved.iter().any(|(_, to)| *to == c);
        let mut options = Vec::with_capacity(members.len());
        let mut starts = Vec::with_capacity(members.len());
        for &(c, side) in members {
            let mut list = Vec::with_capacity(5);
            if let Some(a) = hold_action(grid, c, &occupied, view.allow_stay) {
                list.push(describe(a, c, side));
            }
            for a in Action::MOVES {
                let to = c.step(a);
                if grid.is_free(to) && !view.is_occupied(to) && !claimed(to) {
                    list.push(describe(a, to, side));
                }
            }
            if list.is_empty() {
                // Nowhere to stay and every free cell claimed: contest one rather than stall.
                for a in Action::MOVES {
                    let to = c.step(a);
                    if grid.is_free(to) && !view.is_occupied(to) {
                        list.push(describe(a, to, side));
                    }
                }
            }
            options.push(list);
            starts.push(describe(Action::Stay, c, side));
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

    /// The value of the evader ending at position `p`, given the members' cells after the
    /// move (`cells`, in member order, with `lost` staying put after losing a contest) and
    /// their running sums.
    #[inline]
    fn value(&self, p: usize, st: &Search, lost: Option<usize>) -> i64 {
        let (mut adj, mut near, mut dist) = (st.adj[p], st.near[p], st.dist[p]);
        if let Some(j) = lost {
            let (moved, start) = (&self.options[j][st.picks[j]], &self.starts[j]);
            adj = adj + u32::from(start.adj >> p & 1) - u32::from(moved.adj >> p & 1);
            near = near + u32::from(start.near >> p & 1) - u32::from(moved.near >> p & 1);
            dist = dist + start.dist[p] - moved.dist[p];
        }
        let f = &self.fixed[p];
        let s = Surroundings {
            pursuers: f.pursuers + adj,
            obstacles: f.obstacles,
            walls: f.walls,
        };
        if s.captures(self.target.difficulty, self.view.capture) {
            return W_CAPTURE - W_DIST * dist;
        }
        let open = 4u32.saturating_sub(f.closed + adj);
        let threat = open > 0
            && near >= open
            && s.blocked(self.view.capture) + open >= u32::from(self.target.difficulty)
            && self.member_share > 0
            && self.can_shut(p, st, lost);
        // Boxed in without a capture (another evader fills a side): nothing changes until a
        // side opens, so that is worth no more than a loose evader. One way out is better:
        // the evader must take it, and a member entering it too may win it.
        let open = if open == 0 { STUCK_AS_OPEN } else { open };
        let threat = if threat {
            W_THREAT * self.member_share / 2
        } else {
            0
        };
        -W_OPEN * i64::from(open) - W_DIST * dist + threat
    }

    /// Whether members two steps from position `p` can enter every one of its open
    /// neighbours next tick, one each: then the evader's move is contested wherever it goes,
    /// and a won contest leaves it boxed in.
    fn can_shut(&self, p: usize, st: &Search, lost: Option<usize>) -> bool {
        let m = self.options.len();
        let opt = |j: usize| {
            if lost == Some(j) {
                &self.starts[j]
            } else {
                &self.options[j][st.picks[j]]
            }
        };
        let taken = (0..m).fold(0u8, |acc, j| acc | opt(j).on[p]);
        let exits = self.fixed[p].exits & !taken;
        let mut reach = [0u8; 8];
        for (j, r) in reach.iter_mut().enumerate().take(m) {
            let o = opt(j);
            if o.near >> p & 1 == 1 {
                *r = o.touches[p] & exits;
            }
        }
        shut(exits, &reach[..m], 0)
    }

    fn best(&self) -> Vec<Action> {
        let m = self.options.len();
        let mut choice = vec![0usize; m];
        let mut best: Option<(i64, Vec<usize>)> = None;
        let mut state = Search {
            adj: [0; 5],
            near: [0; 5],
            dist: [0; 5],
            owner: [usize::MAX; 5],
            picks: vec![0; m],
            cells: Vec::with_capacity(m),
        };
        self.search(0, &mut choice, &mut state, &mut best);
        match best {
            Some((_, picks)) => picks
                .iter()
                .enumerate()
                .map(|(j, &o)| self.options[j][o].action)
                .collect(),
            // No joint move without two members entering the same cell: everyone takes its
            // first option (holding where it can).
            None => self
                .options
                .iter()
                .zip(&self.starts)
                .map(|(o, start)| {
                    o.first()
                        .map_or_else(|| hold(self.view, start.cell), |x| x.action)
                })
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
            st.picks[j] = o;
            st.cells.push(opt.cell);
            for p in 0..5 {
                st.adj[p] += u32::from(opt.adj >> p & 1);
                st.near[p] += u32::from(opt.near >> p & 1);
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
                st.near[p] -= u32::from(opt.near >> p & 1);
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
                total += w * self.value(p, st, None);
                continue;
            }
            // A member enters the cell the evader enters: one of them gets it.
            let won = w * self.member_share / 2;
            let lost = w - won;
            if won > 0 {
                total += won * self.value(0, st, None);
            }
            if lost > 0 {
                total += lost * self.value(p, st, Some(owner));
            }
        }
        total
    }
}

/// Whether every exit bit can be given its own member (`reach[j]`: the exits member j can
/// enter; `used`: members already given one).
fn shut(exits: u8, reach: &[u8], used: u8) -> bool {
    if exits == 0 {
        return true;
    }
    let k = exits.trailing_zeros();
    let rest = exits & !(1 << k);
    reach
        .iter()
        .enumerate()
        .any(|(j, r)| used >> j & 1 == 0 && r >> k & 1 == 1 && shut(rest, reach, used | 1 << j))
}

/// The running sums of a partial joint move.
struct Search {
    /// Members next to each evader position.
    adj: [u32; 5],
    /// Members two steps from each evader position.
    near: [u32; 5],
    dist: [i64; 5],
    /// The member entering each evader position.
    owner: [usize; 5],
    /// Each member's option so far.
    picks: Vec<usize>,
    cells: Vec<Cell>,
}

#[cfg(test)]
mod tests;
