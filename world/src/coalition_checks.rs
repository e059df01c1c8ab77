//! Checks on the organizer's messages before a node lets them change anything: the pursuers
//! check all four, the world node the assignments it records. A message that fails is
//! reported as malformed and dropped; the checks are the ones the protocol lists (unknown
//! ids, map size not `width*height`, window off the grid, non-finite values).

use crate::{payoff_parts, Cell, Grid};
use pursuit_msgs::{CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, PayoffMap};

/// The sizes every id is checked against.
#[derive(Debug, Clone, Copy)]
pub struct Counts {
    pub pursuers: u32,
    pub evaders: u32,
}

/// One part of a group's map (`world::payoff_parts`): a part number below the count, the
/// map's window on the grid, the part's window inside the map's, `width*height` finite
/// values, known pursuers. How the parts fit together is `payoff_parts::Assembler`'s check.
pub fn payoff_map(grid: &Grid, counts: Counts, m: &PayoffMap) -> Result<(), String> {
    payoff_window(grid, m)?;
    if !all_finite(&m.values) {
        let v = m
            .values
            .iter()
            .find(|v| !v.is_finite())
            .expect("one is not");
        return Err(format!("payoff map of group {} holds {v}", m.group_id));
    }
    ids(&m.pursuer_ids, counts.pursuers, "pursuer")
}

/// Whether every value is finite: in blocks without an early exit inside, so the test
/// vectorises (every member checks every part of its group's map, up to a window of the
/// whole grid).
fn all_finite(values: &[f32]) -> bool {
    values
        .chunks(64)
        .all(|block| block.iter().fold(true, |ok, v| ok & v.is_finite()))
}

fn payoff_window(grid: &Grid, m: &PayoffMap) -> Result<(), String> {
    if m.part >= m.parts {
        return Err(format!(
            "payoff map of group {} is part {} of {}",
            m.group_id, m.part, m.parts
        ));
    }
    let cells = u64::from(m.width) * u64::from(m.height);
    if m.values.len() as u64 != cells {
        return Err(format!(
            "payoff map of group {} has {} values for a {}x{} window",
            m.group_id,
            m.values.len(),
            m.width,
            m.height
        ));
    }
    let whole = (0, 0, grid.width(), grid.height());
    let map = payoff_parts::map_window(m);
    if !payoff_parts::inside(map, whole) {
        return Err(format!(
            "payoff map window {}x{} at ({}, {}) is off the {}x{} grid",
            m.map_width,
            m.map_height,
            m.map_origin_x,
            m.map_origin_y,
            grid.width(),
            grid.height()
        ));
    }
    if !payoff_parts::inside(payoff_parts::part_window(m), map) {
        return Err(format!(
            "payoff window {}x{} at ({}, {}) of part {} is outside its map's {}x{} at ({}, {})",
            m.width,
            m.height,
            m.origin_x,
            m.origin_y,
            m.part,
            m.map_width,
            m.map_height,
            m.map_origin_x,
            m.map_origin_y
        ));
    }
    Ok(())
}

pub fn assignment(counts: Counts, a: &CoalitionAssignment) -> Result<(), String> {
    if a.expires_tick <= a.tick {
        return Err(format!(
            "round {} expires at tick {} before it starts at {}",
            a.round, a.expires_tick, a.tick
        ));
    }
    let mut pursuers = Vec::new();
    let mut evaders = Vec::new();
    for c in &a.coalitions {
        pursuers.extend_from_slice(&c.pursuer_ids);
        evaders.extend_from_slice(&c.evader_ids);
    }
    ids(&pursuers, counts.pursuers, "pursuer")?;
    ids(&evaders, counts.evaders, "evader")?;
    let mut groups: Vec<u32> = a.coalitions.iter().map(|c| c.group_id).collect();
    groups.sort_unstable();
    if groups.windows(2).any(|w| w[0] == w[1]) {
        return Err(format!("round {} names a group twice", a.round));
    }
    Ok(())
}

pub fn outcome(counts: Counts, o: &CoalitionOutcome) -> Result<(), String> {
    let ids_: Vec<u32> = o.outcomes.iter().map(|x| x.pursuer_id).collect();
    ids(&ids_, counts.pursuers, "pursuer")
}

pub fn inquiry(grid: &Grid, counts: Counts, q: &CoalitionInquiry) -> Result<(), String> {
    for e in &q.evaders {
        if e.id >= counts.evaders {
            return Err(format!("unknown evader id {}", e.id));
        }
        if !grid.contains(Cell::from(e.cell)) {
            return Err(format!("evader {} off the grid", e.id));
        }
        if !e.reward.is_finite() || !e.priority.is_finite() {
            return Err(format!(
                "evader {} has a non-finite reward or priority",
                e.id
            ));
        }
    }
    Ok(())
}

/// Every id below `limit`, none twice.
fn ids(ids: &[u32], limit: u32, what: &str) -> Result<(), String> {
    if let Some(id) = ids.iter().find(|&&id| id >= limit) {
        return Err(format!("unknown {what} id {id}"));
    }
    // The organizer lists ids ascending: then none is there twice, without a sorted copy.
    if ids.windows(2).all(|w| w[0] < w[1]) {
        return Ok(());
    }
    let mut sorted = ids.to_vec();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("{what} {} listed twice", w[0]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{Coalition, EvaderSighting, GridCell, PursuerOutcome};

    const COUNTS: Counts = Counts {
        pursuers: 4,
        evaders: 2,
    };

    fn good_map() -> PayoffMap {
        PayoffMap {
            episode: 0,
            run_id: 0,
            round: 1,
            group_id: 0,
            pursuer_ids: vec![0, 1],
            map_origin_x: 1,
            map_origin_y: 2,
            map_width: 4,
            map_height: 3,
            part: 1,
            parts: 2,
            origin_x: 2,
            origin_y: 3,
            width: 3,
            height: 2,
            values: vec![0.5; 6],
        }
    }

    #[test]
    fn maps() {
        let g = Grid::new(5, 5);
        assert!(payoff_map(&g, COUNTS, &good_map()).is_ok());
        let mut m = good_map();
        m.values.pop();
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        let mut m = good_map();
        m.origin_x = 3;
        assert!(
            payoff_map(&g, COUNTS, &m).is_err(),
            "outside the map's window"
        );
        let mut m = good_map();
        m.origin_y = -1;
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        let mut m = good_map();
        m.map_origin_x = 2;
        assert!(payoff_map(&g, COUNTS, &m).is_err(), "map off the grid");
        let mut m = good_map();
        m.values[2] = f32::NAN;
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        let mut m = good_map();
        m.pursuer_ids = vec![0, 9];
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        for (part, parts) in [(2, 2), (0, 0), (u32::MAX, 3)] {
            let m = PayoffMap {
                part,
                parts,
                ..good_map()
            };
            assert!(
                payoff_map(&g, COUNTS, &m).is_err(),
                "part {part} of {parts}"
            );
        }
        // A huge declared size must not overflow.
        let mut m = good_map();
        m.width = u32::MAX;
        m.height = u32::MAX;
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        let mut m = good_map();
        m.map_width = u32::MAX;
        m.map_origin_x = i32::MAX;
        assert!(payoff_map(&g, COUNTS, &m).is_err());
        let empty = PayoffMap {
            width: 0,
            height: 0,
            values: vec![],
            ..good_map()
        };
        assert!(payoff_map(&g, COUNTS, &empty).is_ok());
    }

    /// The block-wise finite test and the ascending fast path of the id check decide as the
    /// plain scans do: a non-finite value anywhere (first, last, across a block's end, after
    /// a short last block), and ids in any order, with or without a repeat.
    #[test]
    fn the_fast_checks_decide_as_the_plain_ones() {
        for len in [0, 1, 63, 64, 65, 130] {
            assert!(all_finite(&vec![0.25; len]));
            for at in [0, 1, 62, 63, 64, 65, 129].into_iter().filter(|&i| i < len) {
                for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                    let mut v = vec![-0.0f32; len];
                    v[at] = bad;
                    assert!(!all_finite(&v), "{bad} at {at} of {len}");
                    assert_eq!(all_finite(&v), v.iter().all(|x| x.is_finite()));
                }
            }
        }
        let g = Grid::new(5, 5);
        let mut m = good_map();
        m.values[5] = f32::INFINITY;
        assert_eq!(
            payoff_map(&g, COUNTS, &m),
            Err("payoff map of group 0 holds inf".into())
        );
        let plain = |list: &[u32]| {
            let mut sorted = list.to_vec();
            sorted.sort_unstable();
            list.iter().all(|&id| id < 4) && sorted.windows(2).all(|w| w[0] != w[1])
        };
        let lists: [&[u32]; 8] = [
            &[],
            &[3],
            &[0, 1, 2, 3],
            &[2, 0, 3],
            &[0, 1, 1],
            &[1, 0, 1],
            &[0, 4],
            &[3, 3],
        ];
        for list in lists {
            assert_eq!(ids(list, 4, "pursuer").is_ok(), plain(list), "{list:?}");
        }
        assert_eq!(
            ids(&[1, 0, 1], 4, "pursuer"),
            Err("pursuer 1 listed twice".into())
        );
    }

    #[test]
    fn assignments_outcomes_inquiries() {
        let a = CoalitionAssignment {
            episode: 0,
            run_id: 0,
            round: 0,
            tick: 0,
            expires_tick: 10,
            flexibility: 0,
            flexibility_retargets: 0,
            coalitions: vec![
                Coalition {
                    group_id: 0,
                    evader_ids: vec![0],
                    pursuer_ids: vec![0, 1],
                },
                Coalition {
                    group_id: 1,
                    evader_ids: vec![1],
                    pursuer_ids: vec![2],
                },
            ],
        };
        assert!(assignment(COUNTS, &a).is_ok());
        let mut b = a.clone();
        b.coalitions[1].pursuer_ids = vec![1];
        assert!(assignment(COUNTS, &b).is_err());
        let mut b = a.clone();
        b.coalitions[1].evader_ids = vec![7];
        assert!(assignment(COUNTS, &b).is_err());
        let mut b = a.clone();
        b.expires_tick = 0;
        assert!(assignment(COUNTS, &b).is_err());
        let mut b = a;
        b.coalitions[1].group_id = 0;
        assert!(assignment(COUNTS, &b).is_err());

        let o = |id| CoalitionOutcome {
            episode: 0,
            run_id: 0,
            round: 0,
            tick: 10,
            outcomes: vec![PursuerOutcome {
                pursuer_id: id,
                participated: true,
                rewards: 0,
                punishments: 1,
            }],
        };
        assert!(outcome(COUNTS, &o(3)).is_ok());
        assert!(outcome(COUNTS, &o(4)).is_err());

        let g = Grid::new(5, 5);
        let q = |x, reward| CoalitionInquiry {
            episode: 0,
            run_id: 0,
            round: 0,
            tick: 0,
            evaders: vec![EvaderSighting {
                id: 1,
                cell: GridCell::new(x, 0),
                difficulty: 2,
                reward,
                priority: 1.0,
            }],
        };
        assert!(inquiry(&g, COUNTS, &q(4, 2.0)).is_ok());
        assert!(inquiry(&g, COUNTS, &q(5, 2.0)).is_err());
        assert!(inquiry(&g, COUNTS, &q(1, f64::INFINITY)).is_err());
    }
}
