use super::*;
use pursuit_msgs::{AgentPose, EvaderStatus, GridCell, PayoffMap, WorldState};
use world::scenario::QLearningConfig;
use world::{Grid, Scenario};

/// A view of a `w`×`h` grid with pursuers and evaders (cell, difficulty) at the given cells.
fn view(w: u32, h: u32, pursuers: &[(i32, i32)], evaders: &[((i32, i32), u8)]) -> StateView {
    let mut s = Scenario::default();
    s.world.width = w;
    s.world.height = h;
    s.agents.pursuers = pursuers.len() as u32;
    s.agents.evaders = evaders.len() as u32;
    let state = WorldState {
        tick: 0,
        width: w,
        height: h,
        pursuers: pursuers
            .iter()
            .enumerate()
            .map(|(i, (x, y))| AgentPose {
                id: i as u32,
                cell: GridCell::new(*x, *y),
            })
            .collect(),
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, ((x, y), d))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: *d,
                captured: false,
                captured_tick: 0,
            })
            .collect(),
        finished: false,
    };
    StateView::new(&s, &Grid::new(w, h), &state).expect("valid test state")
}

fn ids(n: u32) -> Vec<u32> {
    (0..n).collect()
}

#[test]
fn nearest_evader_breaks_ties_by_id_and_skips_captured() {
    let mut v = view(10, 10, &[(5, 5)], &[((5, 8), 2), ((8, 5), 2), ((5, 6), 2)]);
    let (e, d) = nearest_evader(&v, &[0, 1], Cell::new(5, 5)).unwrap();
    assert_eq!((e.id, d), (0, 3));
    assert_eq!(
        nearest_evader(&v, &[0, 1, 2], Cell::new(5, 5))
            .unwrap()
            .0
            .id,
        2
    );
    v.evaders[2].captured = true;
    assert_eq!(nearest_evader(&v, &[2], Cell::new(5, 5)), None);
}

#[test]
fn team_is_the_closest_members_and_always_includes_self() {
    // Evader 0 at (10,10); pursuers at distances 1, 2, 2, 3, 3 and 9; pursuer 6 is nearer to
    // evader 1.
    let v = view(
        30,
        30,
        &[
            (10, 9),
            (12, 10),
            (10, 12),
            (13, 10),
            (10, 7),
            (19, 10),
            (4, 10),
        ],
        &[((10, 10), 4), ((2, 10), 2)],
    );
    let group = ids(7);
    let target = v.evaders[0];
    let t = team(&v, &group, &[0, 1], &target, 0, 3, 4);
    assert_eq!(t, vec![0, 1, 2, 3]);
    // Pursuer 4 ranks fifth: it plans with itself and the three closest.
    let t = team(&v, &group, &[0, 1], &target, 4, 3, 4);
    assert_eq!(t, vec![0, 1, 2, 4]);
    // Out of the group's evaders, only evader 0 counts; pursuer 6 is then in range of none.
    let t = team(&v, &group, &[0], &target, 0, 3, 6);
    assert_eq!(t, vec![0, 1, 2, 3, 4]);
}

fn plan_for(v: &StateView, team: &[u32], target: u32, rule: ConflictRule) -> Vec<Action> {
    plan(v, team, &v.evaders[target as usize], rule)
}

#[test]
fn two_members_on_opposite_sides_follow_the_evader_together() {
    // d = 2 in the open: members above and below; the evader can only go left or right, and
    // both members stepping the same way capture it on that side half of the time.
    let v = view(11, 11, &[(5, 4), (5, 6)], &[((5, 5), 2)]);
    let a = plan_for(&v, &[0, 1], 0, ConflictRule::Random);
    assert!(
        a == vec![Action::Left, Action::Left] || a == vec![Action::Right, Action::Right],
        "{a:?}"
    );
}

#[test]
fn the_only_way_out_is_entered_by_a_member() {
    // d = 4: three members box the evader in from above, left and right; its only move is
    // down into (5,6), and the fourth member, below that cell, enters it at the same time.
    let v = view(11, 11, &[(5, 4), (4, 5), (6, 5), (5, 7)], &[((5, 5), 4)]);
    let a = plan_for(&v, &[0, 1, 2, 3], 0, ConflictRule::Random);
    assert_eq!(a[3], Action::Up, "{a:?}");
    // The three others stay (by bumping into the evader: stay is not allowed).
    assert_eq!(a[0], Action::Down);
    assert_eq!(a[1], Action::Right);
    assert_eq!(a[2], Action::Left);
    // Pursuers winning every contest: the same plan, now a sure capture.
    let b = plan_for(&v, &[0, 1, 2, 3], 0, ConflictRule::PursuersFirst);
    assert_eq!(a, b);
}

#[test]
fn when_evaders_win_contests_the_exit_is_closed_around() {
    // Same box, but the evader wins every contest, so it reaches (5,6) for sure: the side
    // members step down beside it, and the fourth keeps below it (its move up loses the
    // contest, which is how it stays where every neighbour is free).
    let v = view(11, 11, &[(5, 4), (4, 5), (6, 5), (5, 7)], &[((5, 5), 4)]);
    let a = plan_for(&v, &[0, 1, 2, 3], 0, ConflictRule::EvadersFirst);
    assert_eq!(&a[1..], &[Action::Down, Action::Down, Action::Up], "{a:?}");
}

#[test]
fn corner_capture_by_one_member() {
    // d = 2 in a corner: two walls block already; one member next to the evader captures.
    // The member at (1,1) must move (all its neighbours are free); entering either of the
    // evader's two exits wins a contest half the time when the evader picks that exit.
    let v = view(8, 8, &[(1, 1)], &[((0, 0), 2)]);
    let a = plan_for(&v, &[0], 0, ConflictRule::Random);
    assert!(a == vec![Action::Up] || a == vec![Action::Left], "{a:?}");
}

#[test]
fn every_member_computes_the_same_plan() {
    let v = view(
        20,
        20,
        &[(8, 9), (11, 10), (10, 12), (7, 10), (15, 15)],
        &[((9, 10), 3)],
    );
    let group = ids(5);
    let target = v.evaders[0];
    let teams: Vec<Vec<u32>> = (0..4)
        .map(|me| team(&v, &group, &[0], &target, me, 3, 4))
        .collect();
    assert!(teams.iter().all(|t| *t == teams[0]));
    let plans: Vec<Vec<Action>> = teams
        .iter()
        .map(|t| plan(&v, t, &target, ConflictRule::Random))
        .collect();
    assert!(plans.iter().all(|p| *p == plans[0]));
    // No two members enter the same cell.
    let cells: Vec<Cell> = teams[0]
        .iter()
        .zip(&plans[0])
        .map(|(&id, &a)| v.pursuers[id as usize].step(a))
        .collect();
    for i in 0..cells.len() {
        for j in i + 1..cells.len() {
            assert_ne!(cells[i], cells[j]);
        }
    }
}

#[test]
fn greedy_moves_avoid_occupied_cells() {
    let grid = Grid::new(10, 10);
    let map = PayoffMap {
        round: 0,
        group_id: 0,
        pursuer_ids: vec![0],
        origin_x: 8,
        origin_y: 5,
        width: 1,
        height: 1,
        values: vec![1.0],
    };
    let table = QTable::solve(&grid, &map, &QLearningConfig::default());
    // Pursuer 0 at (3,5) heads right toward (8,5)...
    let v = view(10, 10, &[(3, 5), (0, 0)], &[((9, 9), 2)]);
    assert_eq!(greedy_q(&v, Cell::new(3, 5), &table), Action::Right);
    // ...unless (4,5) is taken; then a move that keeps the distance (up or down) wins.
    let v = view(10, 10, &[(3, 5), (4, 5)], &[((9, 9), 2)]);
    let a = greedy_q(&v, Cell::new(3, 5), &table);
    assert!(a == Action::Up || a == Action::Down, "{a:?}");
    // Boxed in by the walls and others: it holds by bumping.
    let v = view(10, 10, &[(0, 0), (1, 0), (0, 1)], &[((9, 9), 2)]);
    assert_eq!(greedy_q(&v, Cell::new(0, 0), &table), Action::Up);
    assert_eq!(toward(&v, Cell::new(0, 0), Cell::new(5, 5)), Action::Up);
}

#[test]
fn toward_picks_the_closer_open_cell() {
    let v = view(10, 10, &[(2, 2), (3, 2)], &[((7, 2), 2)]);
    // Right is taken; up and down keep the distance, up comes first.
    assert_eq!(toward(&v, Cell::new(2, 2), Cell::new(7, 2)), Action::Up);
    let v = view(10, 10, &[(2, 2)], &[((7, 2), 2)]);
    assert_eq!(toward(&v, Cell::new(2, 2), Cell::new(7, 2)), Action::Right);
}
