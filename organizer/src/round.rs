//! One coalition round from the inquiry's evaders and the pursuers' responses to the
//! coalitions and their payoff maps (the middle of the flowchart of Section 5): memberships
//! (eq. 3), grouping by the case, greedy formation, one map per group (eq. 4). A pure
//! function of its inputs and the organizer's map and generator, so it is tested without the
//! machine and gives the same result in-process and over DDS.

use crate::coalition::{form_coalitions, form_from_assignment, FormationInput};
use crate::grouping::group_rows;
use crate::membership::{MembershipMatrix, MembershipParams, PursuerReport};
use crate::payoff::{payoff_map, MapLabel, PayoffSource};
use crate::sofm::Sofm;
use pursuit_msgs::{Coalition, EvaderSighting, InquiryResponse, PayoffMap};
use rand::Rng;
use world::assignment::{bottleneck_assignment, Demand};
use world::scenario::{AgrMembership, Formation, OrganizerConfig, PayoffConfig};
use world::{CaptureRule, Case, Cell, Grid, Surroundings};

/// Everything a round is computed from.
#[derive(Debug, Clone, Copy)]
pub struct RoundInput<'a> {
    pub organizer: &'a OrganizerConfig,
    pub payoff: &'a PayoffConfig,
    pub grid: &'a Grid,
    /// How eq. 2 is applied (the bottleneck formation staffs each evader with what it needs).
    pub capture: CaptureRule,
    pub round: u32,
    /// The inquiry's evaders, any order.
    pub evaders: &'a [EvaderSighting],
    /// One response per pursuer, any order.
    pub responses: &'a [InquiryResponse],
    /// The coalitions of the last round that was formed; case AGR keeps their members for
    /// the evaders still free. Ignored by the other cases.
    pub previous: &'a [Coalition],
}

/// What a round produces.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundPlan {
    pub matrix: MembershipMatrix,
    /// Group ids are 0.. in group order (by lowest evader id); ids inside are ascending.
    pub coalitions: Vec<Coalition>,
    /// One per coalition, in the same order.
    pub maps: Vec<PayoffMap>,
}

pub fn plan_round<R: Rng + ?Sized>(input: &RoundInput, sofm: &mut Sofm, rng: &mut R) -> RoundPlan {
    let case = input.organizer.case;
    let mut evaders: Vec<&EvaderSighting> = input.evaders.iter().collect();
    evaders.sort_by_key(|e| e.id);
    evaders.dedup_by_key(|e| e.id);
    let params = MembershipParams::new(case, input.organizer, input.grid);
    let evader_cells: Vec<(u32, Cell)> = evaders.iter().map(|e| (e.id, e.cell.into())).collect();
    let reports: Vec<PursuerReport> = input
        .responses
        .iter()
        .map(|r| PursuerReport {
            id: r.pursuer_id,
            cell: r.cell.into(),
            confidence: r.confidence,
            credit: r.credit,
        })
        .collect();
    let matrix = MembershipMatrix::build(&params, &evader_cells, &reports);
    let matrix = if case == Case::Agr {
        agr_ranking(matrix, input.organizer.agr_membership, rng)
    } else {
        matrix
    };
    let difficulties: Vec<u8> = evaders.iter().map(|e| e.difficulty).collect();
    let priorities: Vec<f64> = evaders.iter().map(|e| e.priority).collect();
    let groups = group_rows(case, input.organizer, &matrix, sofm, rng);
    let retained = if case == Case::Agr {
        retained_columns(&matrix, &groups, input.previous)
    } else {
        Vec::new()
    };
    let columns = if input.organizer.formation == Formation::Bottleneck && case != Case::Agr {
        let assigned = bottleneck_groups(input, &evaders, &reports, &groups);
        form_from_assignment(&matrix, &groups, &assigned)
    } else {
        form_coalitions(&FormationInput {
            matrix: &matrix,
            groups: &groups,
            difficulties: &difficulties,
            priorities: &priorities,
            retained: &retained,
        })
    };
    let mut coalitions = Vec::with_capacity(groups.len());
    let mut maps = Vec::with_capacity(groups.len());
    let mut sources = Vec::new();
    for (g, (rows, cols)) in groups.iter().zip(&columns).enumerate() {
        let coalition = Coalition {
            group_id: g as u32,
            evader_ids: rows.iter().map(|&r| matrix.evader_ids()[r]).collect(),
            pursuer_ids: cols.iter().map(|&c| matrix.pursuer_ids()[c]).collect(),
        };
        sources.clear();
        sources.extend(rows.iter().map(|&r| PayoffSource {
            cell: evaders[r].cell.into(),
            reward: evaders[r].reward,
            priority: evaders[r].priority,
        }));
        maps.push(payoff_map(
            input.grid,
            &sources,
            input.payoff.sigma,
            input.payoff.margin(),
            MapLabel {
                round: input.round,
                group_id: coalition.group_id,
                pursuer_ids: &coalition.pursuer_ids,
            },
        ));
        coalitions.push(coalition);
    }
    RoundPlan {
        matrix,
        coalitions,
        maps,
    }
}

/// Per pursuer column (ascending id), the group the bottleneck assignment gives it: every
/// evader is owed the pursuers eq. 2 still needs next to it, the most urgent (highest
/// priority, then lowest id) first when pursuers are short.
fn bottleneck_groups(
    input: &RoundInput,
    evaders: &[&EvaderSighting],
    reports: &[PursuerReport],
    groups: &[Vec<usize>],
) -> Vec<Option<usize>> {
    let mut rows: Vec<usize> = (0..evaders.len()).collect();
    rows.sort_by(|&a, &b| {
        evaders[b]
            .priority
            .total_cmp(&evaders[a].priority)
            .then(evaders[a].id.cmp(&evaders[b].id))
    });
    let demands: Vec<Demand> = rows
        .iter()
        .map(|&r| {
            let cell: Cell = evaders[r].cell.into();
            Demand {
                cell,
                need: Surroundings::pursuers_needed(
                    input.grid,
                    cell,
                    evaders[r].difficulty,
                    input.capture,
                ),
            }
        })
        .collect();
    let mut sorted: Vec<&PursuerReport> = reports.iter().collect();
    sorted.sort_by_key(|p| p.id);
    sorted.dedup_by_key(|p| p.id);
    let cells: Vec<Cell> = sorted.iter().map(|p| p.cell).collect();
    let group_of_row = |row: usize| groups.iter().position(|g| g.contains(&row));
    bottleneck_assignment(&cells, &demands)
        .into_iter()
        .map(|k| k.and_then(|k| group_of_row(rows[k])))
        .collect()
}

/// Case AGR's ranking of the pursuers. `closeness` keeps the matrix (eq. 3's distance term);
/// the literal readings of "without any mechanism" replace every value: all equal
/// (`id_order`: the formation's ties then take the lowest ids first) or a fresh uniform draw
/// per pair (`random`).
fn agr_ranking<R: Rng + ?Sized>(
    matrix: MembershipMatrix,
    how: AgrMembership,
    rng: &mut R,
) -> MembershipMatrix {
    let n = matrix.evader_ids().len() * matrix.pursuer_ids().len();
    let values: Vec<f64> = match how {
        AgrMembership::Closeness => return matrix,
        AgrMembership::IdOrder => vec![1.0; n],
        AgrMembership::Random => (0..n).map(|_| rng.random::<f64>()).collect(),
    };
    MembershipMatrix::from_values(
        matrix.evader_ids().to_vec(),
        matrix.pursuer_ids().to_vec(),
        values,
    )
    .expect("same shape and ids as the matrix it replaces")
}

/// Per group, the pursuer columns of the previous coalitions that pursued any of its evaders.
fn retained_columns(
    matrix: &MembershipMatrix,
    groups: &[Vec<usize>],
    previous: &[Coalition],
) -> Vec<Vec<usize>> {
    groups
        .iter()
        .map(|rows| {
            let mut cols = Vec::new();
            for &r in rows {
                let id = matrix.evader_ids()[r];
                for c in previous.iter().filter(|c| c.evader_ids.contains(&id)) {
                    cols.extend(
                        c.pursuer_ids
                            .iter()
                            .filter_map(|p| matrix.pursuer_ids().binary_search(p).ok()),
                    );
                }
            }
            cols.sort_unstable();
            cols.dedup();
            cols
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::GridCell;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn sighting(id: u32, x: i32, y: i32, d: u8, priority: f64) -> EvaderSighting {
        EvaderSighting {
            id,
            cell: GridCell::new(x, y),
            difficulty: d,
            reward: f64::from(d),
            priority,
        }
    }

    fn response(id: u32, x: i32, y: i32) -> InquiryResponse {
        InquiryResponse {
            episode: 0,
            run_id: 0,
            round: 0,
            pursuer_id: id,
            cell: GridCell::new(x, y),
            confidence: 0.5,
            credit: 1.0,
            pursuit_range: 20.0,
        }
    }

    const CAPTURE: CaptureRule = CaptureRule {
        walls_block: true,
        requires_pursuer: true,
    };

    /// One round on a 40 × 40 grid with the organizer's generator seeded by `seed`.
    fn plan_with(
        organizer: &OrganizerConfig,
        evaders: &[EvaderSighting],
        responses: &[InquiryResponse],
        previous: &[Coalition],
        seed: u64,
    ) -> RoundPlan {
        let payoff = PayoffConfig::default();
        let grid = Grid::new(40, 40);
        let input = RoundInput {
            organizer,
            payoff: &payoff,
            grid: &grid,
            capture: CAPTURE,
            round: 0,
            evaders,
            responses,
            previous,
        };
        let mut sofm = Sofm::new(&organizer.sofm);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        plan_round(&input, &mut sofm, &mut rng)
    }

    fn plan(case: Case, responses: &[InquiryResponse], previous: &[Coalition]) -> RoundPlan {
        let organizer = OrganizerConfig {
            case,
            ..OrganizerConfig::default()
        };
        // Two evaders in the top-left corner, one in the bottom-right.
        let evaders = [
            sighting(2, 35, 35, 2, 1.0),
            sighting(0, 2, 2, 2, 1.5),
            sighting(1, 4, 3, 2, 1.0),
        ];
        plan_with(&organizer, &evaders, responses, previous, 9)
    }

    fn responses() -> Vec<InquiryResponse> {
        vec![
            response(0, 0, 0),
            response(1, 5, 5),
            response(2, 3, 0),
            response(3, 6, 2),
            response(4, 30, 30),
            response(5, 38, 36),
            response(6, 20, 20),
        ]
    }

    #[test]
    fn agrmf_one_coalition_per_evader_with_maps() {
        let p = plan(Case::Agrmf, &responses(), &[]);
        let evaders: Vec<Vec<u32>> = p.coalitions.iter().map(|c| c.evader_ids.clone()).collect();
        assert_eq!(evaders, vec![vec![0], vec![1], vec![2]]);
        assert_eq!(p.maps.len(), 3);
        for (c, m) in p.coalitions.iter().zip(&p.maps) {
            assert_eq!(m.group_id, c.group_id);
            assert_eq!(m.pursuer_ids, c.pursuer_ids);
        }
        // Evader 2 (far corner) is pursued by the two pursuers there.
        assert!(p.coalitions[2].pursuer_ids.contains(&4));
        assert!(p.coalitions[2].pursuer_ids.contains(&5));
        let mut all: Vec<u32> = p
            .coalitions
            .iter()
            .flat_map(|c| c.pursuer_ids.clone())
            .collect();
        all.sort_unstable();
        assert_eq!(all, (0..7).collect::<Vec<_>>());
    }

    #[test]
    fn sofm_groups_the_near_evaders() {
        let p = plan(Case::SofmAgrmf, &responses(), &[]);
        let evaders: Vec<Vec<u32>> = p.coalitions.iter().map(|c| c.evader_ids.clone()).collect();
        assert_eq!(evaders, vec![vec![0, 1], vec![2]]);
        // The shared map's window spans both evaders ± margin (4): x −2..8 → 0..8.
        let m = &p.maps[0];
        assert_eq!((m.origin_x, m.origin_y, m.width, m.height), (0, 0, 9, 8));
    }

    #[test]
    fn response_order_does_not_matter() {
        let mut shuffled = responses();
        shuffled.reverse();
        shuffled.swap(1, 4);
        for case in Case::ALL {
            assert_eq!(
                plan(case, &responses(), &[]),
                plan(case, &shuffled, &[]),
                "{case}"
            );
        }
    }

    #[test]
    fn the_bottleneck_formation_staffs_every_evader_with_its_need() {
        let organizer = OrganizerConfig {
            case: Case::Agrmf,
            formation: Formation::Bottleneck,
            ..OrganizerConfig::default()
        };
        let evaders = [
            sighting(0, 2, 2, 2, 1.5),
            sighting(1, 4, 3, 2, 1.0),
            sighting(2, 35, 35, 2, 1.0),
        ];
        let p = plan_with(&organizer, &evaders, &responses(), &[], 9);
        // Each evader gets at least its two; the far corner's are the two there (4 and 5),
        // and pursuer 6 in the middle joins as a leftover.
        for c in &p.coalitions {
            assert!(c.pursuer_ids.len() >= 2, "{c:?}");
        }
        assert!(p.coalitions[2].pursuer_ids.starts_with(&[4, 5]));
        let mut all: Vec<u32> = p
            .coalitions
            .iter()
            .flat_map(|c| c.pursuer_ids.clone())
            .collect();
        all.sort_unstable();
        assert_eq!(all, (0..7).collect::<Vec<_>>());
    }

    #[test]
    fn literal_agr_ignores_distance() {
        let organizer = |how| OrganizerConfig {
            case: Case::Agr,
            agr_membership: how,
            ..OrganizerConfig::default()
        };
        // One d = 2 evader next to pursuers 5 and 6; pursuers 0 and 1 are across the grid.
        let evaders = [sighting(0, 30, 30, 2, 1.0)];
        let responses: Vec<InquiryResponse> = (0..7)
            .map(|id| {
                if id < 5 {
                    response(id, id as i32, 0)
                } else {
                    response(id, 30, 25 + id as i32)
                }
            })
            .collect();
        let run = |how| plan_with(&organizer(how), &evaders, &responses, &[], 3);
        // Every value is equal: the matrix says nothing about distance.
        let p = run(AgrMembership::IdOrder);
        assert!(p.matrix.row(0).iter().all(|&v| v == 1.0));
        let c = run(AgrMembership::Closeness);
        assert!(c.matrix.get(0, 6) > c.matrix.get(0, 0));
        // A random ranking is a draw per pair, the same for the same generator.
        let r = run(AgrMembership::Random);
        assert_eq!(r, run(AgrMembership::Random));
        assert!(r.matrix.row(0).iter().all(|v| (0.0..1.0).contains(v)));
        assert_ne!(r.matrix.row(0), p.matrix.row(0));
    }

    #[test]
    fn agr_keeps_the_previous_members() {
        // Previously evader 0 was pursued by 4 and 5 (far away), evader 3 (now captured) by
        // 0, 1, 2, 3, 6.
        let previous = vec![
            Coalition {
                group_id: 0,
                evader_ids: vec![0],
                pursuer_ids: vec![4, 5],
            },
            Coalition {
                group_id: 1,
                evader_ids: vec![3],
                pursuer_ids: vec![0, 1, 2, 3, 6],
            },
        ];
        let p = plan(Case::Agr, &responses(), &previous);
        assert_eq!(p.coalitions[0].evader_ids, vec![0]);
        // It keeps 4 and 5 (enough for d = 2) and may only gain leftovers, here pursuer 0.
        assert_eq!(p.coalitions[0].pursuer_ids, vec![0, 4, 5]);
        // AGRMF re-forms from scratch instead.
        let q = plan(Case::Agrmf, &responses(), &previous);
        assert_ne!(q.coalitions[0].pursuer_ids, vec![4, 5]);
    }
}
