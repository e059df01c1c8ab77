use super::QTable;
use pursuit_msgs::PayoffMap;
use world::scenario::QLearningConfig;
use world::{Action, Cell, Grid};

fn map(ox: i32, oy: i32, w: u32, h: u32, values: Vec<f32>) -> PayoffMap {
    assert_eq!(values.len(), (w * h) as usize);
    PayoffMap {
        episode: 0,
        run_id: 0,
        round: 0,
        group_id: 0,
        pursuer_ids: vec![0],
        map_origin_x: ox,
        map_origin_y: oy,
        map_width: w,
        map_height: h,
        part: 0,
        parts: 1,
        origin_x: ox,
        origin_y: oy,
        width: w,
        height: h,
        values,
    }
}

fn cfg(discount: f64, alpha: f64, tolerance: f64) -> QLearningConfig {
    QLearningConfig {
        discount,
        alpha,
        tolerance,
        max_sweeps: 100_000,
    }
}

/// Independent reference: Jacobi value iteration on the whole grid, to 1e-13.
fn brute_force(grid: &Grid, m: &PayoffMap, discount: f64) -> Vec<f64> {
    let n = grid.cell_count();
    let mut r = vec![0.0; n];
    for row in 0..m.height as i32 {
        for col in 0..m.width as i32 {
            let c = Cell::new(m.origin_x + col, m.origin_y + row);
            r[grid.index(c).unwrap()] = f64::from(m.values[(row * m.width as i32 + col) as usize]);
        }
    }
    let mut v = vec![0.0; n];
    loop {
        let mut next = vec![0.0; n];
        let mut change = 0.0f64;
        for (i, slot) in next.iter_mut().enumerate() {
            let s = grid.cell_at(i);
            if !grid.is_free(s) {
                continue;
            }
            let best = Action::MOVES
                .iter()
                .map(|&a| {
                    let t = s.step(a);
                    let j = if grid.is_free(t) {
                        grid.index(t).unwrap()
                    } else {
                        i
                    };
                    r[j] + discount * v[j]
                })
                .fold(f64::NEG_INFINITY, f64::max);
            change = change.max((best - v[i]).abs());
            *slot = best;
        }
        v = next;
        if change < 1e-13 {
            return v;
        }
    }
}

fn assert_matches(grid: &Grid, table: &QTable, reference: &[f64], within: f64) {
    for (i, want) in reference.iter().enumerate() {
        let c = grid.cell_at(i);
        if !grid.is_free(c) {
            continue;
        }
        let got = table.value(c);
        assert!(
            (got - want).abs() <= within,
            "V{c:?}: got {got}, want {want}"
        );
    }
}

#[test]
fn corridor_matches_the_analytic_values() {
    // A 1-wide corridor with one paying cell: on it the best is to bump a wall forever,
    // V = 1/(1−λ); d cells away V = λ^(d−1)/(1−λ).
    let grid = Grid::new(20, 1);
    let m = map(12, 0, 1, 1, vec![1.0]);
    let l = 0.8;
    let table = QTable::solve(&grid, &m, &cfg(l, 1.0, 1e-12));
    for x in 0..20 {
        let d = (x - 12i32).unsigned_abs();
        let want = if d == 0 {
            1.0 / (1.0 - l)
        } else {
            l.powi(d as i32 - 1) / (1.0 - l)
        };
        let got = table.value(Cell::new(x, 0));
        assert!((got - want).abs() < 1e-9, "x={x}: {got} vs {want}");
    }
    // Only the padded window was swept; the rest came from the closed form.
    assert_eq!(table.region_cells(), 3);
    // Q points along the corridor toward the cell.
    let s = Cell::new(3, 0);
    assert!(table.q(&grid, s, Action::Right) > table.q(&grid, s, Action::Left));
    assert!(table.q(&grid, s, Action::Right) > table.q(&grid, s, Action::Up));
}

#[test]
fn small_window_in_a_larger_grid_matches_brute_force() {
    let grid = Grid::new(11, 9);
    let values = vec![0.2, 0.5, 0.1, 0.7, 1.0, 0.3, 0.0, 0.4, 0.9];
    let m = map(4, 3, 3, 3, values);
    let reference = brute_force(&grid, &m, 0.8);
    let table = QTable::solve(&grid, &m, &cfg(0.8, 1.0, 1e-12));
    assert_matches(&grid, &table, &reference, 1e-9);
    assert!(table.region_cells() < grid.cell_count());
    // With the default tolerance the error stays within a few tolerances of the peak.
    let table = QTable::solve(&grid, &m, &QLearningConfig::default());
    assert!(table.sweeps().1);
    assert_matches(&grid, &table, &reference, 1e-3);
}

#[test]
fn window_at_the_grid_edge_and_two_peaks_match_brute_force() {
    let grid = Grid::new(12, 8);
    // A window touching the left and top edges with two Gaussian peaks.
    let (w, h) = (8u32, 6u32);
    let mut values = Vec::new();
    for y in 0..h as i32 {
        for x in 0..w as i32 {
            let g = |cx: i32, cy: i32, a: f64| {
                a * (-(f64::from((x - cx).pow(2) + (y - cy).pow(2))) / 2.0).exp()
            };
            values.push((g(1, 1, 2.0) + g(6, 4, 3.0)) as f32);
        }
    }
    let m = map(0, 0, w, h, values);
    for l in [0.5, 0.8, 0.95] {
        let reference = brute_force(&grid, &m, l);
        let table = QTable::solve(&grid, &m, &cfg(l, 1.0, 1e-13));
        assert_matches(&grid, &table, &reference, 1e-8);
    }
}

#[test]
fn obstacles_force_a_whole_grid_solve_that_matches_brute_force() {
    // A wall with one gap between the pursuer side and the paying cell.
    let wall: Vec<Cell> = (0..6)
        .filter(|&y| y != 5)
        .map(|y| Cell::new(4, y))
        .collect();
    let grid = Grid::with_obstacles(9, 6, &wall);
    let m = map(6, 1, 2, 2, vec![1.0, 0.5, 0.5, 0.2]);
    let reference = brute_force(&grid, &m, 0.8);
    let table = QTable::solve(&grid, &m, &cfg(0.8, 1.0, 1e-12));
    assert_eq!(table.region_cells(), grid.cell_count());
    assert_matches(&grid, &table, &reference, 1e-9);
    // From (1,1) the way round is down toward the gap, not right into the wall.
    let s = Cell::new(3, 1);
    let best = Action::MOVES
        .into_iter()
        .max_by(|a, b| table.q(&grid, s, *a).total_cmp(&table.q(&grid, s, *b)))
        .unwrap();
    assert_eq!(best, Action::Down);
}

#[test]
fn a_learning_rate_below_one_reaches_the_same_fixed_point() {
    let grid = Grid::new(7, 7);
    let m = map(2, 2, 2, 1, vec![1.0, 0.6]);
    let reference = brute_force(&grid, &m, 0.7);
    let table = QTable::solve(&grid, &m, &cfg(0.7, 0.5, 1e-13));
    assert_matches(&grid, &table, &reference, 1e-9);
}

#[test]
fn warm_start_needs_fewer_sweeps_for_the_same_answer() {
    let grid = Grid::new(30, 30);
    let mut values = Vec::new();
    for y in 0..9 {
        for x in 0..9 {
            values.push((-(f64::from((x - 4i32).pow(2) + (y - 4i32).pow(2))) / 2.0).exp() as f32);
        }
    }
    let m = map(10, 12, 9, 9, values);
    let c = QLearningConfig::default();
    let warm = QTable::solve_from(&grid, &m, &c, true);
    let cold = QTable::solve_from(&grid, &m, &c, false);
    assert!(warm.sweeps().1 && cold.sweeps().1);
    assert!(
        warm.sweeps().0 < cold.sweeps().0,
        "warm {:?}, cold {:?}",
        warm.sweeps(),
        cold.sweeps()
    );
    let reference = brute_force(&grid, &m, c.discount);
    assert_matches(&grid, &warm, &reference, 1e-3);
}

#[test]
fn greedy_policy_walks_to_the_peak() {
    let grid = Grid::new(40, 40);
    let peak = Cell::new(30, 10);
    let (ox, oy, w, h) = (26, 6, 9u32, 9u32);
    let mut values = Vec::new();
    for y in 0..h as i32 {
        for x in 0..w as i32 {
            let d2 = (ox + x - peak.x).pow(2) + (oy + y - peak.y).pow(2);
            values.push((3.0 * (-f64::from(d2) / 2.0).exp()) as f32);
        }
    }
    let m = map(ox, oy, w, h, values);
    let table = QTable::solve(&grid, &m, &QLearningConfig::default());
    let mut at = Cell::new(2, 35);
    let start = at.manhattan(peak);
    for step in 0..start + 10 {
        let best = Action::MOVES
            .into_iter()
            .fold(None::<(Action, f64)>, |acc, a| {
                let q = table.q(&grid, at, a);
                match acc {
                    Some((_, bq)) if bq >= q => acc,
                    _ => Some((a, q)),
                }
            })
            .unwrap()
            .0;
        let next = at.step(best);
        if step < start {
            assert_eq!(
                next.manhattan(peak) + 1,
                at.manhattan(peak),
                "step {step} at {at:?} went {best:?}"
            );
        } else {
            assert!(next.manhattan(peak) <= 1, "left the peak: {next:?}");
        }
        at = next;
    }
}

#[test]
fn an_all_zero_map_plans_nothing() {
    let grid = Grid::new(10, 10);
    let table = QTable::solve(
        &grid,
        &map(2, 2, 2, 2, vec![0.0; 4]),
        &QLearningConfig::default(),
    );
    assert_eq!(table.value(Cell::new(5, 5)), 0.0);
    assert_eq!(table.q(&grid, Cell::new(0, 0), Action::Up), 0.0);
    assert_eq!(table.sweeps().0, 0);
    let empty = QTable::solve(&grid, &map(0, 0, 0, 0, vec![]), &QLearningConfig::default());
    assert_eq!(empty.value(Cell::new(1, 1)), 0.0);
}
