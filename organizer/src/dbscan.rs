//! DBSCAN (case DBSCAN+AGRMF) on the evaders' membership vectors: Euclidean distance,
//! radius `eps`, and `min_points` neighbours (the point itself included) for a core point.
//! Noise points become groups of their own, so every evader is pursued.
//!
//! # Choosing `eps` from the data (`eps = 0`)
//!
//! The paper asks for "the most suitable parameters". We read the radius off the sorted
//! k-distance curve, k = max(min_points − 1, 1) (each point's distance to its k-th nearest
//! other point; the farthest one if fewer exist), sorted ascending as q_0 ≤ … ≤ q_{n−1}:
//!
//! 1. With fewer than three evaders the curve has no knee; eps = 0, so only evaders with
//!    identical vectors share a group (the same choice as k-means makes for n < 3).
//! 2. The knee is the steepest step: j = argmax (q_{j+1} − q_j) (ties: the lowest j). If it
//!    at least doubles the distance (q_{j+1} ≥ 2 q_j and the step is > 0), the points above
//!    it are outliers and eps = q_j.
//! 3. Otherwise the curve has no knee (no outliers) and eps = q_{n−1}, so every point is a
//!    core point and the groups are the linked components at that radius.
//!
//! The doubling test keeps a blob whose spacing merely varies from being cut at its widest
//! gap, which a bare "largest step" or "farthest from the chord" rule would do.
//!
//! linfa-clustering's DBSCAN needs the radius as a parameter; choosing it from the data (the
//! part the paper's "most suitable parameters" is about) would stay here, and the clustering
//! itself is a few dozen lines on nine points. Keeping it ours also keeps the noise rule
//! (every noise point its own group) and the label order (which fixes the group ids every
//! node sees) in this file; see `kmeans` for the same choice.

use crate::points::{distance, Points};
use world::scenario::DbscanConfig;

/// Labels for the points: clusters first (numbered in order of discovery), then one label per
/// noise point.
pub fn dbscan(cfg: &DbscanConfig, points: Points) -> Vec<usize> {
    let min_points = cfg.min_points.max(1) as usize;
    let eps = if cfg.eps > 0.0 {
        cfg.eps
    } else {
        auto_eps(points, min_points)
    };
    cluster(points, eps, min_points)
}

/// DBSCAN with a given radius. Points are visited in index order, so border points shared by
/// two clusters go to the one found first: deterministic.
pub fn cluster(points: Points, eps: f64, min_points: usize) -> Vec<usize> {
    const UNSEEN: usize = usize::MAX;
    const NOISE: usize = usize::MAX - 1;
    let n = points.len();
    let mut labels = vec![UNSEEN; n];
    let mut next = 0;
    let mut neighbours = Vec::with_capacity(n);
    let mut queue = Vec::with_capacity(n);
    let collect = |i: usize, out: &mut Vec<usize>| {
        out.clear();
        out.extend((0..n).filter(|&j| distance(points.row(i), points.row(j)) <= eps));
    };
    for i in 0..n {
        if labels[i] != UNSEEN {
            continue;
        }
        collect(i, &mut neighbours);
        if neighbours.len() < min_points {
            labels[i] = NOISE;
            continue;
        }
        let id = next;
        next += 1;
        labels[i] = id;
        queue.clear();
        queue.extend(neighbours.iter().copied().filter(|&j| j != i));
        while let Some(q) = queue.pop() {
            match labels[q] {
                NOISE => labels[q] = id,
                UNSEEN => {
                    labels[q] = id;
                    collect(q, &mut neighbours);
                    if neighbours.len() >= min_points {
                        queue.extend(
                            neighbours
                                .iter()
                                .copied()
                                .filter(|&j| labels[j] == UNSEEN || labels[j] == NOISE),
                        );
                    }
                }
                _ => {}
            }
        }
    }
    for label in labels.iter_mut() {
        if *label == NOISE || *label == UNSEEN {
            *label = next;
            next += 1;
        }
    }
    labels
}

/// Each point's distance to its k-th nearest other point, sorted ascending.
pub fn k_distances(points: Points, k: usize) -> Vec<f64> {
    let n = points.len();
    let mut out = Vec::with_capacity(n);
    let mut row = Vec::with_capacity(n);
    for i in 0..n {
        row.clear();
        row.extend(
            (0..n)
                .filter(|&j| j != i)
                .map(|j| distance(points.row(i), points.row(j))),
        );
        if row.is_empty() {
            continue;
        }
        row.sort_by(f64::total_cmp);
        out.push(row[k.clamp(1, row.len()) - 1]);
    }
    out.sort_by(f64::total_cmp);
    out
}

/// The radius read off the data (rules 1–3 of the module documentation).
pub fn auto_eps(points: Points, min_points: usize) -> f64 {
    if points.len() < 3 {
        return 0.0;
    }
    knee(&k_distances(points, min_points.saturating_sub(1).max(1)))
}

/// Rules 2 and 3 on a sorted curve.
pub fn knee(sorted: &[f64]) -> f64 {
    let Some(&last) = sorted.last() else {
        return 0.0;
    };
    let mut best: Option<(usize, f64)> = None;
    for (j, w) in sorted.windows(2).enumerate() {
        let step = w[1] - w[0];
        if best.is_none_or(|(_, s)| step > s) {
            best = Some((j, step));
        }
    }
    match best {
        Some((j, step)) if step > 0.0 && sorted[j + 1] >= 2.0 * sorted[j] => sorted[j],
        _ => last,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::points::groups_from_labels;

    fn groups(data: &[f64], dim: usize, cfg: &DbscanConfig) -> Vec<Vec<usize>> {
        let p = Points::new(data, data.len() / dim, dim).unwrap();
        groups_from_labels(&dbscan(cfg, p))
    }

    /// Blobs of 3, 2 and 4 points around (0,0), (10,0), (0,10), with uneven spacing inside.
    const BLOBS: [f64; 18] = [
        0.0, 0.0, 0.5, 0.0, 0.0, 1.2, //
        10.0, 0.0, 10.8, 0.0, //
        0.0, 10.0, 0.3, 10.0, 0.0, 10.9, 0.6, 10.0,
    ];

    #[test]
    fn separated_blobs_with_a_data_radius() {
        assert_eq!(
            groups(&BLOBS, 2, &DbscanConfig::default()),
            vec![vec![0, 1, 2], vec![3, 4], vec![5, 6, 7, 8]]
        );
    }

    #[test]
    fn an_outlier_becomes_its_own_group() {
        let mut data = BLOBS.to_vec();
        data.extend([30.0, 30.0]);
        assert_eq!(
            groups(&data, 2, &DbscanConfig::default()),
            vec![vec![0, 1, 2], vec![3, 4], vec![5, 6, 7, 8], vec![9]]
        );
    }

    #[test]
    fn fixed_radius_and_noise() {
        // eps 0.6: (0,0)-(0.5,0) link; (0,1.2) is 1.2 from both: noise. Blob 2 points 0.8
        // apart: noise. Blob 3: (0,10),(0.3,10),(0.6,10) link, (0,10.9) is noise.
        let cfg = DbscanConfig {
            eps: 0.6,
            min_points: 2,
        };
        assert_eq!(
            groups(&BLOBS, 2, &cfg),
            vec![
                vec![0, 1],
                vec![2],
                vec![3],
                vec![4],
                vec![5, 6, 8],
                vec![7]
            ]
        );
        // min_points 1: everything is core, the same links, no noise, same groups.
        let cfg = DbscanConfig {
            eps: 0.6,
            min_points: 1,
        };
        assert_eq!(groups(&BLOBS, 2, &cfg).len(), 6);
    }

    #[test]
    fn border_points_join_and_min_points_counts_itself() {
        // 1-D: 0, 1, 2 with eps 1 and min_points 3: only 1 is core; 0 and 2 are its borders.
        let cfg = DbscanConfig {
            eps: 1.0,
            min_points: 3,
        };
        assert_eq!(groups(&[0.0, 1.0, 2.0], 1, &cfg), vec![vec![0, 1, 2]]);
        let cfg = DbscanConfig {
            eps: 1.0,
            min_points: 4,
        };
        assert_eq!(groups(&[0.0, 1.0, 2.0], 1, &cfg).len(), 3);
    }

    #[test]
    fn knee_rules() {
        // A clear jump (0.2 → 5): the knee is before it.
        assert_eq!(knee(&[0.1, 0.15, 0.2, 5.0]), 0.2);
        // Uneven but no doubling: no knee, the last value.
        assert_eq!(knee(&[0.1, 0.12, 0.15, 0.2]), 0.2);
        assert_eq!(knee(&[3.0, 3.0, 3.0]), 3.0);
        assert_eq!(knee(&[]), 0.0);
        // The steepest step decides, not the first doubling.
        assert_eq!(knee(&[0.1, 0.3, 0.4, 4.0]), 0.4);
    }

    #[test]
    fn k_distance_by_hand() {
        let p = Points::new(&[0.0, 1.0, 3.0], 3, 1).unwrap();
        // Nearest others: 0→1 (1), 1→0 (1), 3→1 (2).
        assert_eq!(k_distances(p, 1), vec![1.0, 1.0, 2.0]);
        // Second nearest: 0→3 (3), 1→3 (2), 3→0 (3).
        assert_eq!(k_distances(p, 2), vec![2.0, 3.0, 3.0]);
        // k beyond the others available: the farthest.
        assert_eq!(k_distances(p, 9), vec![2.0, 3.0, 3.0]);
    }

    #[test]
    fn fewer_than_three_points_stay_apart() {
        let cfg = DbscanConfig::default();
        assert_eq!(groups(&[0.0, 0.1], 1, &cfg), vec![vec![0], vec![1]]);
        assert_eq!(groups(&[0.0, 0.0], 1, &cfg), vec![vec![0, 1]]);
        assert_eq!(groups(&[0.5], 1, &cfg), vec![vec![0]]);
    }
}
