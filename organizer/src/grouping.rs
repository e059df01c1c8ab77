//! Grouping the evaders (Section 4 and the five cases of Section 6). AGR and AGRMF keep one
//! group per evader; the other cases cluster the evaders' membership vectors, so evaders the
//! same pursuers are suited to share one coalition.

use crate::dbscan::dbscan;
use crate::kmeans::kmeans;
use crate::membership::MembershipMatrix;
use crate::points::groups_from_labels;
use crate::sofm::Sofm;
use rand::Rng;
use world::scenario::OrganizerConfig;
use world::Case;

/// Groups of matrix rows (evader indices). Each group is ascending and groups are ordered by
/// their first row; since rows are in id order, that is also the order of the lowest evader
/// id, whatever numbering the clustering produced.
pub fn group_rows<R: Rng + ?Sized>(
    case: Case,
    cfg: &OrganizerConfig,
    matrix: &MembershipMatrix,
    sofm: &mut Sofm,
    rng: &mut R,
) -> Vec<Vec<usize>> {
    let points = matrix.points();
    let labels: Vec<usize> = match case {
        Case::Agr | Case::Agrmf => (0..points.len()).collect(),
        Case::SofmAgrmf => sofm.cluster(&cfg.sofm, points, rng),
        Case::KmeansAgrmf => kmeans(&cfg.kmeans, points, rng),
        Case::DbscanAgrmf => dbscan(&cfg.dbscan, points),
    };
    groups_from_labels(&labels)
}

/// [`group_rows`] as evader ids.
pub fn group_evaders<R: Rng + ?Sized>(
    case: Case,
    cfg: &OrganizerConfig,
    matrix: &MembershipMatrix,
    sofm: &mut Sofm,
    rng: &mut R,
) -> Vec<Vec<u32>> {
    group_rows(case, cfg, matrix, sofm, rng)
        .into_iter()
        .map(|g| g.into_iter().map(|r| matrix.evader_ids()[r]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Evaders 2, 5, 7, 9 over four pursuers: {2, 7} near pursuers 0–1, {5, 9} near 2–3.
    fn matrix() -> MembershipMatrix {
        MembershipMatrix::from_values(
            vec![2, 5, 7, 9],
            vec![0, 1, 2, 3],
            vec![
                0.95, 0.9, 0.1, 0.15, //
                0.1, 0.12, 0.9, 0.95, //
                0.9, 0.92, 0.12, 0.1, //
                0.15, 0.1, 0.95, 0.9,
            ],
        )
        .unwrap()
    }

    fn run(case: Case) -> Vec<Vec<u32>> {
        let cfg = OrganizerConfig::default();
        let mut sofm = Sofm::new(&cfg.sofm);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        group_evaders(case, &cfg, &matrix(), &mut sofm, &mut rng)
    }

    #[test]
    fn one_group_per_evader_without_clustering() {
        let singles = vec![vec![2], vec![5], vec![7], vec![9]];
        assert_eq!(run(Case::Agr), singles);
        assert_eq!(run(Case::Agrmf), singles);
    }

    #[test]
    fn clustering_cases_find_the_two_pairs() {
        let pairs = vec![vec![2, 7], vec![5, 9]];
        assert_eq!(run(Case::SofmAgrmf), pairs);
        assert_eq!(run(Case::KmeansAgrmf), pairs);
        assert_eq!(run(Case::DbscanAgrmf), pairs);
    }
}
