use super::*;
use crate::MemoStore;
use pursuit_msgs::{AgentPose, Coalition, EvaderSighting, EvaderStatus, GridCell, PursuerOutcome};

const W: u32 = 12;
const PURSUERS: [(i32, i32); 3] = [(1, 1), (10, 10), (1, 10)];
const EVADERS: [(i32, i32); 2] = [(6, 6), (9, 2)];

fn scenario() -> Scenario {
    let mut s = Scenario::default();
    s.world.width = W;
    s.world.height = W;
    s.agents.pursuers = PURSUERS.len() as u32;
    s.agents.evaders = EVADERS.len() as u32;
    s.organizer.life = 5;
    s
}

fn state(tick: u64) -> WorldState {
    WorldState {
        episode: 0,
        run_id: 0,
        header: Default::default(),
        tick,
        width: W,
        height: W,
        pursuers: PURSUERS
            .iter()
            .enumerate()
            .map(|(i, (x, y))| AgentPose {
                id: i as u32,
                cell: GridCell::new(*x, *y),
            })
            .collect(),
        evaders: EVADERS
            .iter()
            .enumerate()
            .map(|(i, (x, y))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: 2,
                captured: false,
                captured_tick: 0,
            })
            .collect(),
        finished: false,
    }
}

fn inquiry(round: u32, tick: u64) -> CoalitionInquiry {
    CoalitionInquiry {
        episode: 0,
        run_id: 0,
        round,
        tick,
        evaders: vec![EvaderSighting {
            id: 0,
            cell: GridCell::new(6, 6),
            difficulty: 2,
            reward: 2.0,
            priority: 1.0,
        }],
    }
}

/// Pursuers 0 and 1 chase evader 0 (group 0); pursuer 2 chases evader 1 (group 1).
fn assignment(round: u32, tick: u64, expires: u64) -> CoalitionAssignment {
    CoalitionAssignment {
        episode: 0,
        run_id: 0,
        round,
        tick,
        expires_tick: expires,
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
    }
}

fn map(round: u32, group: u32) -> PayoffMap {
    PayoffMap {
        episode: 0,
        run_id: 0,
        round,
        group_id: group,
        pursuer_ids: if group == 0 { vec![0, 1] } else { vec![2] },
        map_origin_x: 4,
        map_origin_y: 4,
        map_width: 5,
        map_height: 5,
        part: 0,
        parts: 1,
        origin_x: 4,
        origin_y: 4,
        width: 5,
        height: 5,
        values: vec![0.5; 25],
    }
}

fn outcome(round: u32, rewards: u32, punishments: u32) -> CoalitionOutcome {
    CoalitionOutcome {
        episode: 0,
        run_id: 0,
        round,
        tick: 5,
        outcomes: vec![PursuerOutcome {
            pursuer_id: 0,
            participated: true,
            rewards,
            punishments,
        }],
    }
}

fn moves(out: &[PursuerOutput]) -> Vec<Move> {
    out.iter()
        .filter_map(|o| match o {
            PursuerOutput::Move(m) => Some(*m),
            _ => None,
        })
        .collect()
}

fn responses(out: &[PursuerOutput]) -> Vec<InquiryResponse> {
    out.iter()
        .filter_map(|o| match o {
            PursuerOutput::Response(r) => Some(r.clone()),
            _ => None,
        })
        .collect()
}

/// A pursuer 0 that has gone through round 0 at tick 0 and moved.
fn started() -> PursuerMachine {
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    assert!(p.on_world_state(&state(0)).unwrap().is_empty());
    assert_eq!(responses(&p.on_inquiry(&inquiry(0, 0)).unwrap()).len(), 1);
    assert!(p.on_assignment(&assignment(0, 0, 5)).unwrap().is_empty());
    assert_eq!(moves(&p.on_payoff_map(&map(0, 0)).unwrap()).len(), 1);
    p
}

#[test]
fn waits_for_assignment_and_map_on_a_round_tick() {
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    assert!(p.on_world_state(&state(0)).unwrap().is_empty());
    let r = responses(&p.on_inquiry(&inquiry(0, 0)).unwrap());
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].round, r[0].pursuer_id), (0, 0));
    assert_eq!(Cell::from(r[0].cell), Cell::new(1, 1));
    assert_eq!((r[0].confidence, r[0].credit), (1.0, 1.0));
    assert_eq!(r[0].pursuit_range, scenario().pursuer.pursuit_range);
    // The assignment alone is not enough: pursuer 0 is in group 0, whose map is missing.
    assert!(p.on_assignment(&assignment(0, 0, 5)).unwrap().is_empty());
    // Another group's map is ignored.
    assert!(p.on_payoff_map(&map(0, 1)).unwrap().is_empty());
    let m = moves(&p.on_payoff_map(&map(0, 0)).unwrap());
    assert_eq!(m.len(), 1);
    assert_eq!(
        (m[0].tick, m[0].role, m[0].agent_id),
        (0, Move::ROLE_PURSUER, 0)
    );
    // Heading from (1,1) to the map around (6,6): down or right.
    assert!(m[0].action == Move::ACTION_DOWN || m[0].action == Move::ACTION_RIGHT);
    // The map was solved for that move.
    assert!(p.q_table().is_some());
}

#[test]
fn a_map_before_its_assignment_is_kept() {
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    p.on_world_state(&state(0)).unwrap();
    p.on_inquiry(&inquiry(0, 0)).unwrap();
    assert!(p.on_payoff_map(&map(0, 0)).unwrap().is_empty());
    assert_eq!(
        moves(&p.on_assignment(&assignment(0, 0, 5)).unwrap()).len(),
        1
    );
}

#[test]
fn a_pursuer_in_no_coalition_needs_no_map() {
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    p.on_world_state(&state(0)).unwrap();
    let mut a = assignment(0, 0, 5);
    a.coalitions[0].pursuer_ids = vec![1];
    let m = moves(&p.on_assignment(&a).unwrap());
    assert_eq!(m.len(), 1);
}

#[test]
fn moves_at_once_between_rounds_and_waits_when_life_expires() {
    let mut p = started();
    for t in 1..5 {
        assert_eq!(
            moves(&p.on_world_state(&state(t)).unwrap()).len(),
            1,
            "tick {t}"
        );
    }
    // Tick 5 = expires_tick: a new round is due.
    assert!(p.on_world_state(&state(5)).unwrap().is_empty());
    p.on_outcome(&outcome(0, 0, 1)).unwrap();
    p.on_inquiry(&inquiry(1, 5)).unwrap();
    assert!(p.on_assignment(&assignment(1, 5, 10)).unwrap().is_empty());
    assert_eq!(moves(&p.on_payoff_map(&map(1, 0)).unwrap())[0].tick, 5);
}

#[test]
fn a_capture_opens_a_round_and_case_agr_has_no_life() {
    let mut s = scenario();
    s.organizer.reorganize_on_capture = true;
    let mut p = PursuerMachine::new(&s, 0, MemoStore::new());
    p.on_world_state(&state(0)).unwrap();
    p.on_assignment(&assignment(0, 0, u64::MAX)).unwrap();
    assert_eq!(moves(&p.on_payoff_map(&map(0, 0)).unwrap()).len(), 1);
    // No life: ticks far beyond any life still move at once.
    for t in 1..40 {
        assert_eq!(moves(&p.on_world_state(&state(t)).unwrap()).len(), 1);
    }
    let mut st = state(40);
    st.evaders[1].captured = true;
    st.evaders[1].captured_tick = 40;
    assert!(
        p.on_world_state(&st).unwrap().is_empty(),
        "a capture opens a round"
    );
    // The capture counts from the new round's start on.
    let mut a = assignment(1, 40, u64::MAX);
    a.coalitions[1].evader_ids = vec![];
    p.on_assignment(&a).unwrap();
    assert_eq!(moves(&p.on_payoff_map(&map(1, 0)).unwrap()).len(), 1);
    let mut st = state(41);
    st.evaders[1].captured = true;
    st.evaders[1].captured_tick = 40;
    assert_eq!(moves(&p.on_world_state(&st).unwrap()).len(), 1);
}

#[test]
fn repeated_state_returns_the_same_move() {
    let mut p = started();
    let first = p.on_world_state(&state(1)).unwrap();
    assert_eq!(moves(&first).len(), 1);
    for _ in 0..3 {
        assert_eq!(p.on_world_state(&state(1)).unwrap(), first);
    }
    // While waiting, a repeat returns nothing.
    let mut q = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    assert!(q.on_world_state(&state(0)).unwrap().is_empty());
    assert!(q.on_world_state(&state(0)).unwrap().is_empty());
}

#[test]
fn response_waits_for_the_previous_outcome() {
    let mut p = started();
    for t in 1..=5 {
        p.on_world_state(&state(t)).unwrap();
    }
    // Inquiry 1 before outcome 0: held.
    assert!(p.on_inquiry(&inquiry(1, 5)).unwrap().is_empty());
    let r = responses(&p.on_outcome(&outcome(0, 1, 1)).unwrap());
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].round, 1);
    // c_s = 1, c_t = 1, c_b = 1: confidence 1, credit 1 − 1/2.
    assert_eq!(p.counters(), (1, 1, 1));
    assert_eq!(r[0].confidence, 1.0);
    assert!((r[0].credit - 0.5).abs() < 1e-12);
    // A repeated inquiry gets the same response; a repeated outcome is not applied again.
    assert_eq!(responses(&p.on_inquiry(&inquiry(1, 5)).unwrap()), r);
    assert!(p.on_outcome(&outcome(0, 1, 1)).unwrap().is_empty());
    assert_eq!(p.counters(), (1, 1, 1));
}

#[test]
fn response_waits_for_the_state_of_its_tick() {
    let mut p = started();
    // The inquiry of tick 3 overtakes the state of tick 3.
    p.on_world_state(&state(1)).unwrap();
    p.on_outcome(&outcome(0, 0, 0)).unwrap();
    assert!(p.on_inquiry(&inquiry(1, 3)).unwrap().is_empty());
    p.on_world_state(&state(2)).unwrap();
    let mut st = state(3);
    st.pursuers[0].cell = GridCell::new(2, 2);
    let r = responses(&p.on_world_state(&st).unwrap());
    assert_eq!(r.len(), 1);
    assert_eq!(Cell::from(r[0].cell), Cell::new(2, 2));
}

#[test]
fn stale_inputs_are_rejected_without_effect() {
    let mut p = started();
    for t in 1..=5 {
        p.on_world_state(&state(t)).unwrap();
    }
    p.on_outcome(&outcome(0, 0, 0)).unwrap();
    p.on_inquiry(&inquiry(1, 5)).unwrap();
    p.on_assignment(&assignment(1, 5, 10)).unwrap();
    assert!(matches!(
        p.on_world_state(&state(4)),
        Err(PursuerRejection::Stale(_))
    ));
    assert!(matches!(
        p.on_inquiry(&inquiry(0, 0)),
        Err(PursuerRejection::Stale(_))
    ));
    assert!(matches!(
        p.on_assignment(&assignment(0, 0, 5)),
        Err(PursuerRejection::Stale(_))
    ));
    assert!(matches!(
        p.on_payoff_map(&map(0, 0)),
        Err(PursuerRejection::Stale(_))
    ));
    p.on_outcome(&outcome(1, 0, 0)).unwrap();
    assert!(matches!(
        p.on_outcome(&outcome(0, 0, 0)),
        Err(PursuerRejection::Stale(_))
    ));
    // Still waiting for round 1's map, which then releases the move of tick 5.
    assert_eq!(moves(&p.on_payoff_map(&map(1, 0)).unwrap())[0].tick, 5);
}

#[test]
fn malformed_inputs_are_rejected_without_effect() {
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    p.on_world_state(&state(0)).unwrap();
    p.on_assignment(&assignment(0, 0, 5)).unwrap();
    let mut bad = map(0, 0);
    bad.values.pop();
    assert!(matches!(
        p.on_payoff_map(&bad),
        Err(PursuerRejection::Malformed(_))
    ));
    let mut bad = map(0, 0);
    bad.values[3] = f32::NAN;
    assert!(matches!(
        p.on_payoff_map(&bad),
        Err(PursuerRejection::Malformed(_))
    ));
    let mut bad = map(0, 0);
    bad.origin_x = 9;
    assert!(matches!(
        p.on_payoff_map(&bad),
        Err(PursuerRejection::Malformed(_))
    ));
    // A map of another group that lists this pursuer contradicts the assignment.
    let mut bad = map(0, 1);
    bad.pursuer_ids = vec![0, 2];
    assert!(matches!(
        p.on_payoff_map(&bad),
        Err(PursuerRejection::Malformed(_))
    ));
    let mut bad_a = assignment(1, 0, 5);
    bad_a.coalitions[0].pursuer_ids = vec![0, 7];
    assert!(matches!(
        p.on_assignment(&bad_a),
        Err(PursuerRejection::Malformed(_))
    ));
    let mut bad_o = outcome(0, 1, 0);
    bad_o.outcomes[0].pursuer_id = 9;
    assert!(matches!(
        p.on_outcome(&bad_o),
        Err(PursuerRejection::Malformed(_))
    ));
    assert_eq!(p.counters(), (0, 0, 0));
    let mut bad_q = inquiry(0, 0);
    bad_q.evaders[0].cell = GridCell::new(-1, 0);
    assert!(matches!(
        p.on_inquiry(&bad_q),
        Err(PursuerRejection::Malformed(_))
    ));
    let mut bad_s = state(1);
    bad_s.pursuers.pop();
    assert!(matches!(
        p.on_world_state(&bad_s),
        Err(PursuerRejection::Malformed(_))
    ));
    // None of that changed anything: the good map still releases the move of tick 0.
    let m = moves(&p.on_payoff_map(&map(0, 0)).unwrap());
    assert_eq!(m.len(), 1);
    assert_eq!(m[0].tick, 0);
}

#[test]
fn finished_state_gets_no_move() {
    let mut p = started();
    let mut st = state(1);
    st.finished = true;
    assert!(p.on_world_state(&st).unwrap().is_empty());
}

#[test]
fn an_unknown_id_is_an_error_not_a_panic() {
    let mut p = PursuerMachine::new(&scenario(), 17, MemoStore::new());
    assert!(p.on_world_state(&state(0)).is_err());
}

#[test]
fn two_machines_given_the_same_inputs_agree() {
    let run = || {
        let mut p = started();
        (1..5)
            .map(|t| moves(&p.on_world_state(&state(t)).unwrap())[0])
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

/// One pursuer at (5,6) in a group of two evaders: a weak one two cells to its left at (3,6)
/// and a strong one (three times the payoff) four cells to its right at (9,6). It moves
/// `map_use` decides: the split gives it its nearest evader's share, the whole map its peak.
fn first_move_in_a_two_evader_group(map_use: MapUse) -> Action {
    let mut s = Scenario::default();
    s.world.width = W;
    s.world.height = W;
    s.agents.pursuers = 1;
    s.agents.evaders = 2;
    s.pursuer.map_use = map_use;
    s.pursuer.capture_step = CaptureStep::None;
    s.pursuer.blocked_move = world::scenario::BlockedMove::Hold;
    let evaders = [((3, 6), 1.0), ((9, 6), 3.0)];
    let state = WorldState {
        episode: 0,
        run_id: 0,
        header: Default::default(),
        tick: 0,
        width: W,
        height: W,
        pursuers: vec![AgentPose {
            id: 0,
            cell: GridCell::new(5, 6),
        }],
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, ((x, y), _))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: 2,
                captured: false,
                captured_tick: 0,
            })
            .collect(),
        finished: false,
    };
    let inquiry = CoalitionInquiry {
        episode: 0,
        run_id: 0,
        round: 0,
        tick: 0,
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, ((x, y), reward))| EvaderSighting {
                id: i as u32,
                cell: GridCell::new(*x, *y),
                difficulty: 2,
                reward: *reward,
                priority: 1.0,
            })
            .collect(),
    };
    let assignment = CoalitionAssignment {
        episode: 0,
        run_id: 0,
        round: 0,
        tick: 0,
        expires_tick: 5,
        flexibility: 0,
        flexibility_retargets: 0,
        coalitions: vec![Coalition {
            group_id: 0,
            evader_ids: vec![0, 1],
            pursuer_ids: vec![0],
        }],
    };
    // Eq. 4 over the whole grid.
    let values = (0..W * W)
        .map(|i| {
            let (x, y) = ((i % W) as i32, (i / W) as i32);
            evaders
                .iter()
                .map(|((ex, ey), r)| {
                    let d2 = f64::from((x - ex).pow(2) + (y - ey).pow(2));
                    r * (-0.5 * d2).exp()
                })
                .sum::<f64>() as f32
        })
        .collect();
    let map = PayoffMap {
        episode: 0,
        run_id: 0,
        round: 0,
        group_id: 0,
        pursuer_ids: vec![0],
        map_origin_x: 0,
        map_origin_y: 0,
        map_width: W,
        map_height: W,
        part: 0,
        parts: 1,
        origin_x: 0,
        origin_y: 0,
        width: W,
        height: W,
        values,
    };
    let mut p = PursuerMachine::new(&s, 0, MemoStore::new());
    assert!(p.on_world_state(&state).unwrap().is_empty());
    assert_eq!(responses(&p.on_inquiry(&inquiry).unwrap()).len(), 1);
    assert!(p.on_assignment(&assignment).unwrap().is_empty());
    let m = moves(&p.on_payoff_map(&map).unwrap());
    assert_eq!(m.len(), 1);
    Action::from_code(m[0].action).unwrap()
}

#[test]
fn the_whole_group_map_draws_to_its_strongest_peak_and_the_split_to_the_nearest_evader() {
    assert_eq!(
        first_move_in_a_two_evader_group(MapUse::Split),
        Action::Left
    );
    assert_eq!(
        first_move_in_a_two_evader_group(MapUse::Whole),
        Action::Right
    );
}

/// `map(round, group)`'s 5 × 5 window (4..=8) as two parts: rows 4–5 and rows 6–8.
fn map_in_parts(round: u32, group: u32) -> [PayoffMap; 2] {
    let whole = map(round, group);
    let part = |k: u32, y: i32, h: u32| PayoffMap {
        part: k,
        parts: 2,
        origin_y: y,
        height: h,
        values: vec![0.5; 5 * h as usize],
        ..whole.clone()
    };
    [part(0, 4, 2), part(1, 6, 3)]
}

#[test]
fn a_map_in_parts_counts_once_every_part_is_in_and_moves_as_the_whole_map() {
    let whole = {
        let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
        p.on_world_state(&state(0)).unwrap();
        p.on_inquiry(&inquiry(0, 0)).unwrap();
        p.on_assignment(&assignment(0, 0, 5)).unwrap();
        moves(&p.on_payoff_map(&map(0, 0)).unwrap())
    };
    for order in [[0, 1], [1, 0]] {
        let parts = map_in_parts(0, 0);
        let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
        p.on_world_state(&state(0)).unwrap();
        p.on_inquiry(&inquiry(0, 0)).unwrap();
        p.on_assignment(&assignment(0, 0, 5)).unwrap();
        assert!(p.on_payoff_map(&parts[order[0]]).unwrap().is_empty());
        // A repeat of the held part changes nothing.
        assert!(p.on_payoff_map(&parts[order[0]]).unwrap().is_empty());
        assert_eq!(moves(&p.on_payoff_map(&parts[order[1]]).unwrap()), whole);
        // Parts re-sent with the round are repeats.
        assert!(p.on_payoff_map(&parts[0]).unwrap().is_empty());
    }
}

#[test]
fn parts_that_do_not_fit_are_rejected_and_a_lost_part_still_completes_the_map() {
    let [a, b] = map_in_parts(0, 0);
    let mut p = PursuerMachine::new(&scenario(), 0, MemoStore::new());
    p.on_world_state(&state(0)).unwrap();
    p.on_inquiry(&inquiry(0, 0)).unwrap();
    p.on_assignment(&assignment(0, 0, 5)).unwrap();
    assert!(p.on_payoff_map(&a).unwrap().is_empty());
    let bad = [
        // Out of range.
        PayoffMap {
            part: 2,
            ..b.clone()
        },
        // Another count than the part held.
        PayoffMap {
            parts: 3,
            ..b.clone()
        },
        // Overlapping the part held.
        PayoffMap {
            origin_y: 5,
            ..b.clone()
        },
        // Outside its map's window.
        PayoffMap {
            origin_x: 5,
            ..b.clone()
        },
        // Another map window than the part held.
        PayoffMap {
            map_width: 6,
            ..b.clone()
        },
        // The held part again with other values.
        PayoffMap {
            values: vec![0.25; 10],
            ..a.clone()
        },
    ];
    for m in &bad {
        assert!(
            matches!(p.on_payoff_map(m), Err(PursuerRejection::Malformed(_))),
            "{m:?}"
        );
    }
    // A part of an older round is stale.
    let mut q = started();
    q.on_world_state(&state(5)).unwrap();
    q.on_inquiry(&inquiry(1, 5)).unwrap();
    q.on_outcome(&outcome(0, 1, 0)).unwrap();
    q.on_assignment(&assignment(1, 5, 10)).unwrap();
    assert!(matches!(
        q.on_payoff_map(&map_in_parts(0, 0)[1]),
        Err(PursuerRejection::Stale(_))
    ));
    // The missing part, when it comes (re-sent), completes the map.
    assert_eq!(moves(&p.on_payoff_map(&b).unwrap()).len(), 1);
}

/// The pursuers of one store index an equal state of an equal scenario once and share the
/// view; another state, another scenario or another store gets its own, and a state that
/// does not fit is refused through the memo as without it.
#[test]
fn pursuers_of_one_host_share_a_state_s_view() {
    let memos = MemoStore::new();
    let mut a = PursuerMachine::new(&scenario(), 0, memos.clone());
    let mut b = PursuerMachine::new(&scenario(), 1, memos.clone());
    let mut c = PursuerMachine::new(&scenario(), 2, MemoStore::new());
    let mut other = scenario();
    other.organizer.life = 6;
    let mut d = PursuerMachine::new(&other, 2, memos.clone());
    for p in [&mut a, &mut b, &mut c, &mut d] {
        p.on_world_state(&state(0)).unwrap();
    }
    let view = |p: &PursuerMachine| Arc::clone(&p.latest.as_ref().expect("a state").view);
    assert!(Arc::ptr_eq(&view(&a), &view(&b)));
    assert!(!Arc::ptr_eq(&view(&a), &view(&c)));
    assert!(!Arc::ptr_eq(&view(&a), &view(&d)));
    a.on_world_state(&state(1)).unwrap();
    assert!(!Arc::ptr_eq(&view(&a), &view(&b)));
    assert_eq!(view(&a).tick, 1);
    let mut bad = state(2);
    bad.width += 1;
    for p in [&mut a, &mut b] {
        assert!(matches!(
            p.on_world_state(&bad),
            Err(PursuerRejection::Malformed(_))
        ));
    }
}
