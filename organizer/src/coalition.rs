//! Greedy coalition formation (Sections 3.2 and 5): "greedily select enough pursuers with the
//! highest μ_e(p) to join the group containing e".
//!
//! Groups are served in descending group priority, the highest pr_i among their evaders (ties:
//! the group with the lowest evader id), so the cheapest evaders to catch are staffed first
//! when pursuers are short. A group's membership of a pursuer is its best membership for any
//! of the group's evaders, μ_g(p) = max_{e∈g} μ_e(p). A group needs Σ_{e∈g} d_e pursuers
//! (eq. 2: each evader needs d_e blocked sides) and takes the free pursuers of highest μ_g
//! (ties: the lowest id) until it has them. Pursuers left over once every group is served
//! join the group with their highest μ_g (ties: the lowest group), so nobody idles.
//!
//! Case AGR never reorganizes: the members a group keeps from the previous round (`retained`)
//! count towards its need, and only the pursuers not retained anywhere are distributed.

use crate::membership::MembershipMatrix;
use std::cmp::Ordering;

/// The highest priority among the group's evaders (rows into `priorities`).
pub fn group_priority(group: &[usize], priorities: &[f64]) -> f64 {
    group
        .iter()
        .filter_map(|&r| priorities.get(r).copied())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Group indices in the order they are served. Groups are expected in ascending order of
/// their first row, so the stable sort resolves priority ties by the lowest evader id.
pub fn service_order(groups: &[Vec<usize>], priorities: &[f64]) -> Vec<usize> {
    let keys: Vec<f64> = groups
        .iter()
        .map(|g| group_priority(g, priorities))
        .collect();
    let mut order: Vec<usize> = (0..groups.len()).collect();
    order.sort_by(|&a, &b| keys[b].total_cmp(&keys[a]));
    order
}

/// μ_g(p) for every group (rows of the result) and pursuer column.
pub fn group_memberships(matrix: &MembershipMatrix, groups: &[Vec<usize>]) -> Vec<f64> {
    let m = matrix.pursuer_ids().len();
    let mut out = vec![0.0; groups.len() * m];
    for (g, rows) in groups.iter().enumerate() {
        let dst = &mut out[g * m..(g + 1) * m];
        dst.fill(f64::NEG_INFINITY);
        for &r in rows {
            for (d, v) in dst.iter_mut().zip(matrix.row(r)) {
                *d = d.max(*v);
            }
        }
    }
    out
}

/// What one formation needs. Rows and columns index into `matrix`.
#[derive(Debug, Clone, Copy)]
pub struct FormationInput<'a> {
    pub matrix: &'a MembershipMatrix,
    /// Evader rows per group.
    pub groups: &'a [Vec<usize>],
    /// d_e per row.
    pub difficulties: &'a [u8],
    /// pr_e per row.
    pub priorities: &'a [f64],
    /// Per group, the pursuer columns it keeps (case AGR); shorter or empty means none.
    pub retained: &'a [Vec<usize>],
}

/// The pursuer columns of each group, ascending. Coalitions are disjoint, and every pursuer
/// belongs to one as long as there is at least one group.
pub fn form_coalitions(input: &FormationInput) -> Vec<Vec<usize>> {
    let m = input.matrix.pursuer_ids().len();
    let groups = input.groups;
    let mu = group_memberships(input.matrix, groups);
    let mut owner: Vec<Option<usize>> = vec![None; m];
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); groups.len()];
    for (g, kept) in input.retained.iter().enumerate().take(groups.len()) {
        for &p in kept {
            if p < m && owner[p].is_none() {
                owner[p] = Some(g);
                members[g].push(p);
            }
        }
    }
    let mut free: Vec<usize> = Vec::with_capacity(m);
    for g in service_order(groups, input.priorities) {
        let need: usize = groups[g]
            .iter()
            .filter_map(|&r| input.difficulties.get(r))
            .map(|&d| usize::from(d))
            .sum();
        if members[g].len() >= need {
            continue;
        }
        let row = &mu[g * m..(g + 1) * m];
        free.clear();
        free.extend((0..m).filter(|&p| owner[p].is_none()));
        free.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
        for &p in free.iter().take(need - members[g].len()) {
            owner[p] = Some(g);
            members[g].push(p);
        }
    }
    join_leftovers(&mu, groups.len(), &mut owner, &mut members);
    members
}

/// The coalitions when each pursuer column's group is already decided (`assigned`, e.g. by
/// the bottleneck assignment); pursuers without one join as leftovers do in the greedy
/// formation, by their highest μ_g.
pub fn form_from_assignment(
    matrix: &MembershipMatrix,
    groups: &[Vec<usize>],
    assigned: &[Option<usize>],
) -> Vec<Vec<usize>> {
    let mu = group_memberships(matrix, groups);
    let m = matrix.pursuer_ids().len();
    let mut owner: Vec<Option<usize>> = (0..m)
        .map(|p| {
            assigned
                .get(p)
                .copied()
                .flatten()
                .filter(|&g| g < groups.len())
        })
        .collect();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); groups.len()];
    for (p, g) in owner.iter().enumerate() {
        if let Some(g) = g {
            members[*g].push(p);
        }
    }
    join_leftovers(&mu, groups.len(), &mut owner, &mut members);
    members
}

/// Every pursuer not yet in a coalition joins the group with its highest μ_g (ties: the
/// lowest group), so nobody idles; then each member list is sorted.
fn join_leftovers(
    mu: &[f64],
    groups: usize,
    owner: &mut [Option<usize>],
    members: &mut [Vec<usize>],
) {
    let m = owner.len();
    if groups > 0 {
        for p in 0..m {
            if owner[p].is_some() {
                continue;
            }
            let best = (0..groups)
                .max_by(|&a, &b| match mu[a * m + p].total_cmp(&mu[b * m + p]) {
                    Ordering::Equal => b.cmp(&a),
                    other => other,
                })
                .unwrap_or(0);
            owner[p] = Some(best);
            members[best].push(p);
        }
    }
    for set in members.iter_mut() {
        set.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Two evaders (rows 0, 1) and five pursuers.
    fn matrix() -> MembershipMatrix {
        MembershipMatrix::from_values(
            vec![0, 1],
            vec![0, 1, 2, 3, 4],
            vec![
                0.9, 0.8, 0.7, 0.1, 0.2, //
                0.5, 0.6, 0.65, 0.9, 0.3,
            ],
        )
        .unwrap()
    }

    fn form(
        m: &MembershipMatrix,
        groups: &[Vec<usize>],
        d: &[u8],
        pr: &[f64],
        kept: &[Vec<usize>],
    ) -> Vec<Vec<usize>> {
        form_coalitions(&FormationInput {
            matrix: m,
            groups,
            difficulties: d,
            priorities: pr,
            retained: kept,
        })
    }

    #[test]
    fn priority_order_and_ties() {
        let groups = vec![vec![0], vec![1, 2], vec![3]];
        let pr = [1.0, 0.5, 2.0, 2.0];
        assert_eq!(group_priority(&groups[1], &pr), 2.0);
        // Groups 1 and 2 tie at 2.0: the one with the lower evader id (group 1) first.
        assert_eq!(service_order(&groups, &pr), vec![1, 2, 0]);
    }

    #[test]
    fn greedy_by_priority_then_leftovers() {
        let m = matrix();
        // Evader 1 has the higher priority: it takes its best two (3: 0.9, 2: 0.65). Evader 0
        // then takes its best two of the rest (0: 0.9, 1: 0.8). Pursuer 4 is left over and
        // joins evader 1 (0.3 > 0.2).
        let c = form(&m, &[vec![0], vec![1]], &[2, 2], &[1.0, 1.5], &[]);
        assert_eq!(c, vec![vec![0, 1], vec![2, 3, 4]]);
        // Swap priorities: evader 0 takes 0 and 1, evader 1 takes 3 and 2; 4 still to evader 1.
        let c = form(&m, &[vec![0], vec![1]], &[2, 2], &[1.5, 1.0], &[]);
        assert_eq!(c, vec![vec![0, 1], vec![2, 3, 4]]);
        // Difficulty 3 for evader 0 served first: 0, 1, 2. Evader 1 gets 3 and 4.
        let c = form(&m, &[vec![0], vec![1]], &[3, 2], &[1.5, 1.0], &[]);
        assert_eq!(c, vec![vec![0, 1, 2], vec![3, 4]]);
    }

    #[test]
    fn pursuers_run_out() {
        let m = matrix();
        // Evader 1 first needs 4: 3, 2, 1, 0. Evader 0 needs 4 and gets only pursuer 4.
        let c = form(&m, &[vec![0], vec![1]], &[4, 4], &[0.5, 1.0], &[]);
        assert_eq!(c, vec![vec![4], vec![0, 1, 2, 3]]);
    }

    #[test]
    fn one_group_uses_the_max_membership() {
        let m = matrix();
        // μ_g = max of both rows: 0.9, 0.8, 0.7, 0.9, 0.3; need 2 → pursuers 0 and 3 (tie at
        // 0.9, both taken), the rest join as leftovers.
        let g = vec![vec![0, 1]];
        assert_eq!(group_memberships(&m, &g), vec![0.9, 0.8, 0.7, 0.9, 0.3]);
        let c = form(&m, &g, &[1, 1], &[1.0, 1.0], &[]);
        assert_eq!(c, vec![vec![0, 1, 2, 3, 4]]);
    }

    #[test]
    fn membership_ties_go_to_the_lowest_id() {
        let m = MembershipMatrix::from_values(vec![0], vec![0, 1, 2], vec![0.5, 0.5, 0.5]).unwrap();
        let two = MembershipMatrix::from_values(
            vec![0, 1],
            vec![0, 1, 2],
            vec![0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
        )
        .unwrap();
        // Evader 0 (priority first) takes pursuer 0; evader 1 takes 1; leftover 2 ties
        // between both groups and joins group 0.
        let c = form(&two, &[vec![0], vec![1]], &[1, 1], &[2.0, 1.0], &[]);
        assert_eq!(c, vec![vec![0, 2], vec![1]]);
        let c = form(&m, &[vec![0]], &[2], &[1.0], &[]);
        assert_eq!(c, vec![vec![0, 1, 2]]);
    }

    #[test]
    fn agr_keeps_members_and_distributes_the_freed() {
        let m = matrix();
        // Evader 1 keeps pursuers 4 and 0 although others suit it better. Equal priorities:
        // evader 0 is served first and takes its best free ones (1: 0.8, 2: 0.7); evader 1
        // needs 3, has 2, and takes the last free pursuer (3).
        let kept = vec![vec![], vec![4, 0]];
        let c = form(&m, &[vec![0], vec![1]], &[2, 3], &[1.0, 1.0], &kept);
        assert_eq!(c, vec![vec![1, 2], vec![0, 3, 4]]);
        // A group that already has enough keeps exactly its members.
        let kept = vec![vec![3, 4, 2]];
        let c = form(&m, &[vec![1], vec![0]], &[2, 2], &[1.0, 1.0], &kept);
        assert_eq!(c, vec![vec![2, 3, 4], vec![0, 1]]);
        // Bad retained entries (unknown column, claimed twice) are ignored.
        let kept = vec![vec![9, 1], vec![1]];
        let c = form(&m, &[vec![0], vec![1]], &[1, 1], &[1.0, 0.5], &kept);
        assert_eq!(c.concat().len(), 5);
        assert!(c[0].contains(&1) && !c[1].contains(&1));
    }

    #[test]
    fn an_assignment_decides_and_leftovers_join_by_membership() {
        let m = matrix();
        // Pursuers 0 and 4 are assigned to groups 1 and 0; the rest join their best group.
        let c = form_from_assignment(
            &m,
            &[vec![0], vec![1]],
            &[Some(1), None, None, None, Some(0)],
        );
        assert_eq!(c, vec![vec![1, 2, 4], vec![0, 3]]);
    }

    #[test]
    fn no_groups_no_coalitions() {
        let m = MembershipMatrix::from_values(vec![], vec![0, 1], vec![]).unwrap();
        assert!(form(&m, &[], &[], &[], &[]).is_empty());
    }

    proptest! {
        #[test]
        fn disjoint_and_complete(
            m in 1usize..12,
            n in 1usize..6,
            seed_values in proptest::collection::vec(0.0f64..1.0, 72),
            d in proptest::collection::vec(1u8..=4, 6),
            pr in proptest::collection::vec(0.1f64..3.0, 6),
            labels in proptest::collection::vec(0usize..3, 6),
            keep in proptest::collection::vec(0usize..4, 12),
        ) {
            let values: Vec<f64> = seed_values.iter().copied().take(n * m).collect();
            let matrix = MembershipMatrix::from_values(
                (0..n as u32).collect(), (0..m as u32).collect(), values).unwrap();
            let groups = crate::points::groups_from_labels(&labels[..n]);
            // Retained members for case AGR: pursuer p kept by group keep[p] (if it exists).
            let mut retained = vec![Vec::new(); groups.len()];
            for (p, &g) in keep.iter().enumerate().take(m) {
                if g < groups.len() {
                    retained[g].push(p);
                }
            }
            for kept in [&[][..], &retained[..]] {
                let c = form(&matrix, &groups, &d[..n], &pr[..n], kept);
                let mut all = c.concat();
                all.sort_unstable();
                prop_assert_eq!(all, (0..m).collect::<Vec<_>>());
                for (g, k) in kept.iter().enumerate() {
                    for p in k {
                        prop_assert!(c[g].contains(p));
                    }
                }
            }
        }
    }
}
