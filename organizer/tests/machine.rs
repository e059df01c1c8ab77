//! The organizer machine through its public API only, as the node binary and the runner use it.

use organizer::{OrganizerMachine, OrganizerOutput, OrganizerRejection};
use proptest::prelude::*;
use pursuit_msgs::{
    AgentPose, CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EvaderStatus, GridCell,
    InquiryResponse, WorldState,
};
use world::{Case, Scenario};

const PURSUERS: [(i32, i32); 6] = [(0, 0), (3, 1), (1, 4), (18, 18), (15, 19), (10, 10)];

fn scenario(case: Case) -> Scenario {
    let mut s = Scenario::default();
    s.world.width = 20;
    s.world.height = 20;
    s.agents.pursuers = PURSUERS.len() as u32;
    s.agents.evaders = 3;
    s.organizer.case = case;
    s.organizer.life = 5;
    s.pursuer.pursuit_range = 5.0;
    s.validate().unwrap();
    s
}

/// Evaders: 0 at (2,2) d2, 1 at (17,17) d3, 2 at (4,2) d2; `captured` lists captured ids.
fn state(tick: u64, captured: &[u32]) -> WorldState {
    let evaders = [((2, 2), 2), ((17, 17), 3), ((4, 2), 2)];
    WorldState {
        episode: 0,
        run_id: 0,
        header: Default::default(),
        tick,
        width: 20,
        height: 20,
        pursuers: PURSUERS
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| AgentPose {
                id: i as u32,
                cell: GridCell::new(x, y),
            })
            .collect(),
        evaders: evaders
            .iter()
            .enumerate()
            .map(|(i, &((x, y), d))| EvaderStatus {
                id: i as u32,
                cell: GridCell::new(x, y),
                difficulty: d,
                captured: captured.contains(&(i as u32)),
                captured_tick: if captured.contains(&(i as u32)) {
                    tick
                } else {
                    0
                },
            })
            .collect(),
        finished: false,
    }
}

fn response(round: u32, id: u32) -> InquiryResponse {
    let (x, y) = PURSUERS[id as usize];
    InquiryResponse {
        episode: 0,
        run_id: 0,
        round,
        pursuer_id: id,
        cell: GridCell::new(x, y),
        confidence: 0.1 + 0.15 * f64::from(id),
        credit: 1.0 - 0.1 * f64::from(id),
        pursuit_range: 5.0,
    }
}

fn inquiry(out: &[OrganizerOutput]) -> &CoalitionInquiry {
    out.iter()
        .find_map(|o| match o {
            OrganizerOutput::Inquiry(i) => Some(i),
            _ => None,
        })
        .expect("an inquiry")
}

fn outcome(out: &[OrganizerOutput]) -> Option<&CoalitionOutcome> {
    out.iter().find_map(|o| match o {
        OrganizerOutput::Outcome(o) => Some(o),
        _ => None,
    })
}

fn assignment(out: &[OrganizerOutput]) -> &CoalitionAssignment {
    match out.first() {
        Some(OrganizerOutput::Assignment(a)) => a,
        other => panic!("expected an assignment first, got {other:?}"),
    }
}

/// Feeds all responses of `round` in `order`; returns the outputs of the last one.
fn answer(m: &mut OrganizerMachine, round: u32, order: &[u32]) -> Vec<OrganizerOutput> {
    let mut last = Vec::new();
    for (k, &id) in order.iter().enumerate() {
        last = m.on_response(&response(round, id)).unwrap();
        assert_eq!(last.is_empty(), k + 1 < order.len(), "pursuer {id}");
    }
    last
}

const SORTED: [u32; 6] = [0, 1, 2, 3, 4, 5];
const SHUFFLED: [u32; 6] = [4, 1, 5, 0, 3, 2];

#[test]
fn first_state_opens_round_zero_with_eq1() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    assert_eq!(m.waiting_for(), None);
    assert!(m.resend().is_empty());
    let out = m.on_world_state(&state(0, &[])).unwrap();
    assert_eq!(out.len(), 1);
    let inq = inquiry(&out);
    assert_eq!((inq.round, inq.tick), (0, 0));
    let got: Vec<(u32, f64, f64)> = inq
        .evaders
        .iter()
        .map(|e| (e.id, e.reward, e.priority))
        .collect();
    // Evader 0 at (2,2): pursuers (0,0) √8, (3,1) √2, (1,4) √5 within 5 → (1+3)/2.
    // Evader 1 at (17,17): (18,18) √2, (15,19) √8 → (1+2)/3.
    // Evader 2 at (4,2): (0,0) √20, (3,1) √2, (1,4) √13 → (1+3)/2.
    assert_eq!(got, vec![(0, 2.0, 2.0), (1, 3.0, 1.0), (2, 2.0, 2.0)]);
    assert_eq!(m.waiting_for(), Some((0, SORTED.to_vec())));
}

#[test]
fn arrival_order_does_not_change_the_assignment() {
    for case in Case::ALL {
        let run = |order: &[u32]| {
            let mut m = OrganizerMachine::new(&scenario(case));
            m.on_world_state(&state(0, &[])).unwrap();
            answer(&mut m, 0, order)
        };
        let sorted = run(&SORTED);
        assert_eq!(sorted, run(&SHUFFLED), "{case}");
        let a = assignment(&sorted);
        assert_eq!((a.round, a.tick, a.flexibility), (0, 0, 0));
        let want_expiry = if case == Case::Agr { u64::MAX } else { 5 };
        assert_eq!(a.expires_tick, want_expiry, "{case}");
        // One map per coalition, matching ids.
        let maps: Vec<_> = sorted[1..]
            .iter()
            .map(|o| match o {
                OrganizerOutput::PayoffMap(p) => (p.group_id, p.pursuer_ids.clone()),
                other => panic!("{other:?}"),
            })
            .collect();
        let groups: Vec<_> = a
            .coalitions
            .iter()
            .map(|c| (c.group_id, c.pursuer_ids.clone()))
            .collect();
        assert_eq!(maps, groups, "{case}");
        let ids: Vec<u32> = a.coalitions.iter().map(|c| c.group_id).collect();
        assert_eq!(ids, (0..a.coalitions.len() as u32).collect::<Vec<_>>());
    }
}

#[test]
fn clustering_groups_the_two_near_evaders() {
    for case in [Case::SofmAgrmf, Case::KmeansAgrmf, Case::DbscanAgrmf] {
        let mut m = OrganizerMachine::new(&scenario(case));
        m.on_world_state(&state(0, &[])).unwrap();
        let a = assignment(&answer(&mut m, 0, &SORTED)).clone();
        let groups: Vec<Vec<u32>> = a.coalitions.iter().map(|c| c.evader_ids.clone()).collect();
        assert_eq!(groups, vec![vec![0, 2], vec![1]], "{case}");
    }
}

#[test]
fn bad_responses_are_rejected_and_change_nothing() {
    let reference = {
        let mut m = OrganizerMachine::new(&scenario(Case::SofmAgrmf));
        m.on_world_state(&state(0, &[])).unwrap();
        answer(&mut m, 0, &SORTED)
    };
    let mut m = OrganizerMachine::new(&scenario(Case::SofmAgrmf));
    // Before any round.
    assert_eq!(
        m.on_response(&response(0, 0)),
        Err(OrganizerRejection::WrongRound { got: 0, open: None })
    );
    m.on_world_state(&state(0, &[])).unwrap();
    assert!(m.on_response(&response(0, 3)).unwrap().is_empty());
    let before = (m.waiting_for(), m.resend());
    let mut bad = vec![
        (
            response(1, 0),
            OrganizerRejection::WrongRound {
                got: 1,
                open: Some(0),
            },
        ),
        (
            InquiryResponse {
                pursuer_id: 6,
                ..response(0, 5)
            },
            OrganizerRejection::UnknownPursuer(6),
        ),
        (response(0, 3), OrganizerRejection::Duplicate(3)),
    ];
    let mut changed = response(0, 3);
    changed.confidence = 0.9;
    bad.push((changed, OrganizerRejection::Duplicate(3)));
    for r in bad {
        assert_eq!(m.on_response(&r.0), Err(r.1));
    }
    let malformed = [
        |r: &mut InquiryResponse| r.confidence = f64::NAN,
        |r: &mut InquiryResponse| r.credit = 1.5,
        |r: &mut InquiryResponse| r.credit = -0.2,
        |r: &mut InquiryResponse| r.pursuit_range = f64::INFINITY,
        |r: &mut InquiryResponse| r.cell = GridCell::new(20, 3),
        |r: &mut InquiryResponse| r.cell = GridCell::new(0, -1),
    ];
    for f in malformed {
        let mut r = response(0, 1);
        f(&mut r);
        assert!(matches!(
            m.on_response(&r),
            Err(OrganizerRejection::Malformed(_))
        ));
    }
    assert_eq!((m.waiting_for(), m.resend()), before);
    assert_eq!(m.waiting_for(), Some((0, vec![0, 1, 2, 4, 5])));
    // The remaining valid responses give the same result as a clean run.
    let out = answer(&mut m, 0, &[5, 0, 2, 1, 4]);
    assert_eq!(out, reference);
    assert_eq!(m.waiting_for(), None);
    // After completion the round is closed to responses.
    assert_eq!(
        m.on_response(&response(0, 2)),
        Err(OrganizerRejection::WrongRound { got: 0, open: None })
    );
}

#[test]
fn stale_repeated_and_bad_states() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    let opened = m.on_world_state(&state(3, &[])).unwrap();
    assert_eq!(inquiry(&opened).tick, 3);
    // The same tick again: nothing new, and the round is unchanged.
    assert!(m.on_world_state(&state(3, &[])).unwrap().is_empty());
    assert!(matches!(
        m.on_world_state(&state(2, &[])),
        Err(OrganizerRejection::BadState(_))
    ));
    let mut wrong = state(4, &[]);
    wrong.width = 21;
    assert!(matches!(
        m.on_world_state(&wrong),
        Err(OrganizerRejection::BadState(_))
    ));
    let mut wrong = state(4, &[]);
    wrong.pursuers.pop();
    assert!(matches!(
        m.on_world_state(&wrong),
        Err(OrganizerRejection::BadState(_))
    ));
    let mut wrong = state(4, &[]);
    wrong.evaders[1].difficulty = 0;
    assert!(matches!(
        m.on_world_state(&wrong),
        Err(OrganizerRejection::BadState(_))
    ));
    let mut wrong = state(4, &[]);
    wrong.pursuers[2].cell = GridCell::new(5, 20);
    assert!(matches!(
        m.on_world_state(&wrong),
        Err(OrganizerRejection::BadState(_))
    ));
    let mut wrong = state(4, &[]);
    wrong.evaders.swap(0, 1);
    assert!(matches!(
        m.on_world_state(&wrong),
        Err(OrganizerRejection::BadState(_))
    ));
    // None of that moved the machine: tick 4 is still new to it.
    assert_eq!(m.resend(), opened);
    assert!(m.on_world_state(&state(4, &[])).unwrap().is_empty());
}

#[test]
fn life_expiry_closes_the_round_with_punishments() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    m.on_world_state(&state(0, &[])).unwrap();
    let a0 = assignment(&answer(&mut m, 0, &SORTED)).clone();
    for t in 1..5 {
        assert!(m.on_world_state(&state(t, &[])).unwrap().is_empty());
    }
    let out = m.on_world_state(&state(5, &[])).unwrap();
    assert_eq!(out.len(), 2);
    assert!(matches!(out[0], OrganizerOutput::Outcome(_)));
    let o = outcome(&out).unwrap();
    assert_eq!((o.round, o.tick), (0, 5));
    // Every pursuer is in a coalition of one free evader: no reward, one punishment.
    for p in &o.outcomes {
        assert_eq!((p.participated, p.rewards, p.punishments), (true, 0, 1));
    }
    assert_eq!(o.outcomes.len(), 6);
    let inq = inquiry(&out);
    assert_eq!((inq.round, inq.tick), (1, 5));
    assert_eq!(m.resend(), out);
    // Same positions, same answers: the same coalitions, no reorganization.
    let a1 = assignment(&answer(&mut m, 1, &SHUFFLED)).clone();
    assert_eq!((a1.round, a1.tick, a1.expires_tick), (1, 5, 10));
    assert_eq!(a1.coalitions, a0.coalitions);
    assert_eq!(a1.flexibility, 0);
    assert_eq!(m.flexibility(), 0);
    // Nobody changed target either, and the assignment carries the machine's count.
    assert_eq!(a1.flexibility_retargets, 0);
    assert_eq!(m.flexibility_retargets(), 0);
}

#[test]
fn a_capture_closes_the_round_with_rewards_only() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    m.on_world_state(&state(0, &[])).unwrap();
    let a0 = assignment(&answer(&mut m, 0, &SORTED)).clone();
    m.on_world_state(&state(1, &[])).unwrap();
    let out = m.on_world_state(&state(2, &[1])).unwrap();
    let o = outcome(&out).unwrap();
    let hunters = &a0
        .coalitions
        .iter()
        .find(|c| c.evader_ids == vec![1])
        .unwrap()
        .pursuer_ids;
    for p in &o.outcomes {
        let want = u32::from(hunters.contains(&p.pursuer_id));
        assert_eq!((p.participated, p.rewards, p.punishments), (true, want, 0));
    }
    // Only the free evaders are in the new inquiry; the freed pursuers join the others, so
    // the coalitions change and count as reorganizations.
    let inq = inquiry(&out);
    assert_eq!(
        inq.evaders.iter().map(|e| e.id).collect::<Vec<_>>(),
        vec![0, 2]
    );
    let a1 = assignment(&answer(&mut m, 1, &SORTED)).clone();
    assert_eq!(a1.expires_tick, 7);
    assert!(a1.flexibility >= 1);
    assert_eq!(m.flexibility(), a1.flexibility);
    // The captured evader's hunters now chase another evader: a retarget, carried in the
    // assignment as the machine counts it.
    assert!(a1.flexibility_retargets >= 1);
    assert_eq!(m.flexibility_retargets(), a1.flexibility_retargets);
    let mut all: Vec<u32> = a1
        .coalitions
        .iter()
        .flat_map(|c| c.pursuer_ids.clone())
        .collect();
    all.sort_unstable();
    assert_eq!(all, SORTED.to_vec());
}

#[test]
fn agr_keeps_coalitions_and_has_no_lifetime() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agr));
    m.on_world_state(&state(0, &[])).unwrap();
    let a0 = assignment(&answer(&mut m, 0, &SORTED)).clone();
    // No lifetime: nothing opens until a capture.
    for t in 1..30 {
        assert!(
            m.on_world_state(&state(t, &[])).unwrap().is_empty(),
            "tick {t}"
        );
    }
    let out = m.on_world_state(&state(30, &[2])).unwrap();
    let o = outcome(&out).unwrap();
    assert!(o.outcomes.iter().all(|p| p.punishments == 0));
    let a1 = assignment(&answer(&mut m, 1, &SHUFFLED)).clone();
    assert_eq!(a1.expires_tick, u64::MAX);
    for old in a0.coalitions.iter().filter(|c| c.evader_ids != vec![2]) {
        let new = a1
            .coalitions
            .iter()
            .find(|c| c.evader_ids == old.evader_ids)
            .unwrap();
        assert!(
            old.pursuer_ids.iter().all(|p| new.pursuer_ids.contains(p)),
            "{old:?} → {new:?}"
        );
    }
}

#[test]
fn a_round_that_never_formed_ends_without_participants() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    m.on_world_state(&state(0, &[])).unwrap();
    m.on_response(&response(0, 0)).unwrap();
    let out = m.on_world_state(&state(5, &[])).unwrap();
    let o = outcome(&out).unwrap();
    assert!(o.outcomes.iter().all(|p| !p.participated));
    assert_eq!(
        m.on_response(&response(0, 1)),
        Err(OrganizerRejection::WrongRound {
            got: 0,
            open: Some(1)
        })
    );
}

#[test]
fn a_finished_state_opens_nothing() {
    let mut m = OrganizerMachine::new(&scenario(Case::Agrmf));
    m.on_world_state(&state(0, &[])).unwrap();
    answer(&mut m, 0, &SORTED);
    let mut last = state(3, &[0, 1, 2]);
    last.finished = true;
    assert!(m.on_world_state(&last).unwrap().is_empty());
    let closing = m.closing_outcome().unwrap();
    assert_eq!((closing.round, closing.tick), (0, 3));
    assert!(closing
        .outcomes
        .iter()
        .all(|p| p.participated && p.rewards == 1 && p.punishments == 0));
}

/// Case index, pursuer cells, evader cells with difficulty, (confidence, credit) per
/// pursuer, and a number that fixes the arrival order.
type RandomRound = (
    usize,
    Vec<(i32, i32)>,
    Vec<(i32, i32, u8)>,
    Vec<(f64, f64)>,
    u64,
);

fn arbitrary_round() -> impl Strategy<Value = RandomRound> {
    (
        0usize..5,
        proptest::collection::vec((0i32..20, 0i32..20), 1..12),
        proptest::collection::vec((0i32..20, 0i32..20, 1u8..=4), 1..7),
        proptest::collection::vec((0.1f64..=1.0, 0.1f64..=1.0), 12),
        any::<u64>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn coalitions_are_disjoint_and_cover_every_pursuer(
        (case, pursuers, evaders, caps, shuffle) in arbitrary_round()
    ) {
        let case = Case::ALL[case];
        let mut s = Scenario::default();
        s.world.width = 20;
        s.world.height = 20;
        s.agents.pursuers = pursuers.len() as u32;
        s.agents.evaders = evaders.len() as u32;
        s.organizer.case = case;
        let state = WorldState {
            episode: 0,
            run_id: 0,
            header: Default::default(),
            tick: 0,
            width: 20,
            height: 20,
            pursuers: pursuers.iter().enumerate().map(|(i, &(x, y))| AgentPose {
                id: i as u32, cell: GridCell::new(x, y) }).collect(),
            evaders: evaders.iter().enumerate().map(|(i, &(x, y, d))| EvaderStatus {
                id: i as u32, cell: GridCell::new(x, y), difficulty: d, captured: false,
                captured_tick: 0 }).collect(),
            finished: false,
        };
        let mut m = OrganizerMachine::new(&s);
        m.on_world_state(&state).unwrap();
        let n = pursuers.len() as u32;
        let mut order: Vec<u32> = (0..n).collect();
        // A deterministic permutation from the drawn number.
        let mut z = shuffle;
        for i in (1..order.len()).rev() {
            z = z.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            order.swap(i, (z >> 33) as usize % (i + 1));
        }
        let mut out = Vec::new();
        for id in order {
            let (x, y) = pursuers[id as usize];
            let (confidence, credit) = caps[id as usize];
            out = m.on_response(&InquiryResponse {
                episode: 0,
                run_id: 0,
                round: 0, pursuer_id: id, cell: GridCell::new(x, y), confidence, credit,
                pursuit_range: 20.0 }).unwrap();
        }
        let a = assignment(&out);
        let mut all: Vec<u32> = a.coalitions.iter().flat_map(|c| c.pursuer_ids.clone()).collect();
        all.sort_unstable();
        prop_assert_eq!(all, (0..n).collect::<Vec<_>>());
        let mut ev: Vec<u32> = a.coalitions.iter().flat_map(|c| c.evader_ids.clone()).collect();
        ev.sort_unstable();
        prop_assert_eq!(ev, (0..evaders.len() as u32).collect::<Vec<_>>());
    }
}

/// A pursuer that never answers must not stall the round: closing it forms the coalitions of
/// the others, without the silent one, and later responses for it are rejected.
#[test]
fn an_overdue_round_closes_without_the_silent_pursuer() {
    let scenario = world::Scenario::from_toml(world::scenario::SMALL_TOML).unwrap();
    let world = world::WorldMachine::new(&scenario);
    let mut org = organizer::OrganizerMachine::new(&scenario);
    assert!(org.close_round().is_empty(), "nothing open yet");
    let state = world.state();
    let out = org.on_world_state(&state).unwrap();
    let organizer::OrganizerOutput::Inquiry(q) = out.last().unwrap().clone() else {
        panic!("inquiry expected")
    };
    assert!(
        org.close_round().is_empty(),
        "no response yet: nothing to form"
    );
    for p in 1..scenario.agents.pursuers {
        let cell = state.pursuers[p as usize].cell;
        let r = pursuit_msgs::InquiryResponse {
            episode: 0,
            run_id: 0,
            round: q.round,
            pursuer_id: p,
            cell,
            confidence: 1.0,
            credit: 1.0,
            pursuit_range: 20.0,
        };
        assert!(org.on_response(&r).unwrap().is_empty());
    }
    assert_eq!(org.waiting_for(), Some((q.round, vec![0])));
    let formed = org.close_round();
    let organizer::OrganizerOutput::Assignment(a) = &formed[0] else {
        panic!("assignment first")
    };
    assert!(a.coalitions.iter().all(|c| !c.pursuer_ids.contains(&0)));
    let assigned: usize = a.coalitions.iter().map(|c| c.pursuer_ids.len()).sum();
    assert_eq!(assigned, scenario.agents.pursuers as usize - 1);
    assert_eq!(org.waiting_for(), None);
    assert!(
        org.close_round().is_empty(),
        "closing twice forms nothing new"
    );
    let late = pursuit_msgs::InquiryResponse {
        episode: 0,
        run_id: 0,
        round: q.round,
        pursuer_id: 0,
        cell: state.pursuers[0].cell,
        confidence: 1.0,
        credit: 1.0,
        pursuit_range: 20.0,
    };
    assert!(org.on_response(&late).is_err());
}
