use super::*;
use crate::testkit::{ids, view};

fn plan_for(v: &StateView, team: &[u32], target: u32, rule: ConflictRule) -> Vec<Action> {
    plan(v, team, &v.evaders[target as usize], rule, 4)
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
fn more_engaged_than_planned_keep_off_the_evader_and_collide_with_nobody() {
    // Six engaged around a d=3 evader: four are planned jointly, the other two close in
    // without stepping next to the evader.
    let v = view(
        20,
        20,
        &[(8, 9), (11, 10), (10, 12), (7, 10), (15, 15), (9, 13)],
        &[((9, 10), 3)],
    );
    let engaged = ids(6);
    let target = v.evaders[0];
    let actions = plan(&v, &engaged, &target, ConflictRule::Random, 4);
    assert_eq!(actions.len(), 6);
    let cells: Vec<Cell> = engaged
        .iter()
        .zip(&actions)
        .map(|(&id, &a)| {
            let from = v.pursuers[id as usize];
            let to = from.step(a);
            if v.grid.is_free(to) && !v.is_occupied(to) {
                to
            } else {
                from
            }
        })
        .collect();
    for i in 0..cells.len() {
        assert_ne!(cells[i], target.cell);
        for j in i + 1..cells.len() {
            assert_ne!(cells[i], cells[j], "{actions:?}");
        }
    }
    assert!(actions.iter().all(|a| *a != Action::Stay));
    // The same inputs give the same plan (every engaged pursuer computes it).
    assert_eq!(
        plan(&v, &engaged, &target, ConflictRule::Random, 4),
        actions
    );
}

mod properties {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashSet;

    /// Pursuer cells, evader cells, the target's difficulty.
    type Layout = (Vec<(i32, i32)>, Vec<(i32, i32)>, u8);

    /// A 9×9 grid with up to 7 pursuers and 2 evaders on distinct cells.
    fn layout() -> impl Strategy<Value = Layout> {
        (
            proptest::collection::hash_set((0..9i32, 0..9i32), 3..10),
            1u8..=4,
        )
            .prop_map(|(cells, d)| {
                let cells: Vec<(i32, i32)> = cells.into_iter().collect();
                let evaders = cells[..2].to_vec();
                (cells[2..].to_vec(), evaders, d)
            })
    }

    proptest! {
        #[test]
        fn plans_are_legal_distinct_and_repeatable((pursuers, evaders, d) in layout()) {
            let v = view(9, 9, &pursuers, &[(evaders[0], d), (evaders[1], 2)]);
            let engaged = ids(pursuers.len() as u32);
            let target = v.evaders[0];
            let actions = plan(&v, &engaged, &target, ConflictRule::Random, 4);
            prop_assert_eq!(actions.len(), engaged.len());
            // Stay is not allowed in the default scenario.
            prop_assert!(actions.iter().all(|a| *a != Action::Stay));
            let mut entered = HashSet::new();
            for (id, a) in engaged.iter().zip(&actions) {
                let from = v.pursuers[*id as usize];
                let to = from.step(*a);
                if v.grid.is_free(to) && !v.is_occupied(to) {
                    prop_assert!(entered.insert(to), "two pursuers enter {:?}", to);
                }
            }
            prop_assert_eq!(plan(&v, &engaged, &target, ConflictRule::Random, 4), actions);
        }
    }
}

#[test]
fn side_holders_beyond_the_joint_size_still_close_in() {
    // Planning one member jointly: the three next to the evader hold, and the fourth, which
    // holds the lower side, still walks up to it instead of waiting off like a reserve.
    let v = view(11, 11, &[(5, 4), (4, 5), (6, 5), (5, 8)], &[((5, 5), 4)]);
    let target = v.evaders[0];
    let a = plan(&v, &ids(4), &target, ConflictRule::Random, 1);
    assert_eq!(a[3], Action::Up, "{a:?}");
    assert_eq!(&a[..3], &[Action::Down, Action::Right, Action::Left]);
}
