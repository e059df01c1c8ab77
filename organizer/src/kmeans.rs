//! k-means (case KMEANS+AGRMF): k-means++ seeding and Lloyd iterations on the evaders'
//! membership vectors, the best of `restarts` runs by inertia.
//!
//! The paper runs k-means "with the most suitable parameters among the dataset". With
//! `k = 0` we pick k by the mean silhouette over k = 2..=min(n − 1, [`MAX_AUTO_K`]) (ties:
//! the smaller k). With fewer than three evaders no k in that range exists and the
//! silhouette cannot compare a split with no split, so each evader keeps its own group, the
//! same as case AGRMF. A fixed `k` larger than the number of evaders is clamped to it.
//!
//! # Why not linfa-clustering
//!
//! linfa-clustering has k-means++ and is well kept; we still keep our own ~300 lines, for
//! three reasons. (1) The run must be the same in one process and in 44: every draw comes
//! from the organizer's ChaCha8 stream in an order this module fixes, so the trajectory hash
//! depends on our code, not on a dependency's internal draw order (a linfa upgrade that
//! changed it would silently change every result). (2) The paper's "most suitable
//! parameters" needs the silhouette search over k, which linfa does not provide, so the
//! restarts, the inertia comparison and the k loop would stay ours anyway. (3) It would bring
//! ndarray and the linfa framework into a role crate that otherwise needs neither, for
//! problems of nine points in 33 dimensions.

use crate::points::{distance, squared_distance, Points};
use rand::Rng;
use world::scenario::KmeansConfig;

/// Largest k the silhouette search tries. Far above the paper's nine evaders; it only bounds
/// the cost of a round for very large scenarios.
pub const MAX_AUTO_K: usize = 32;

/// One k-means fit: a label per point and the sum of squared distances to the centres.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub labels: Vec<usize>,
    pub inertia: f64,
}

/// Labels for the points by the configured rule (see the module documentation).
pub fn kmeans<R: Rng + ?Sized>(cfg: &KmeansConfig, points: Points, rng: &mut R) -> Vec<usize> {
    let n = points.len();
    if cfg.k > 0 {
        let k = (cfg.k as usize).min(n);
        return best_fit(points, k, cfg, rng).labels;
    }
    if n < 3 {
        return (0..n).collect();
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    // The silhouette of every k reads the same pairwise distances: computed once.
    let distances = pairwise_distances(points);
    for k in 2..=(n - 1).min(MAX_AUTO_K) {
        let fit = best_fit(points, k, cfg, rng);
        let score = silhouette_of(&distances, &fit.labels);
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, fit.labels));
        }
    }
    best.map(|(_, labels)| labels).unwrap_or_default()
}

/// The lowest-inertia fit over `cfg.restarts` runs (ties: the earlier run).
pub fn best_fit<R: Rng + ?Sized>(points: Points, k: usize, cfg: &KmeansConfig, rng: &mut R) -> Fit {
    let mut best: Option<Fit> = None;
    for _ in 0..cfg.restarts.max(1) {
        let fit = lloyd(points, k, cfg.max_iterations.max(1), rng);
        if best.as_ref().is_none_or(|b| fit.inertia < b.inertia) {
            best = Some(fit);
        }
    }
    best.unwrap_or(Fit {
        labels: Vec::new(),
        inertia: 0.0,
    })
}

/// k-means++: the first centre uniformly, each next one with probability proportional to the
/// squared distance to the nearest chosen centre. When every point already sits on a centre
/// (duplicates), the lowest-index point not yet chosen is taken.
pub fn seed_centres<R: Rng + ?Sized>(points: Points, k: usize, rng: &mut R) -> Vec<f64> {
    let (n, dim) = (points.len(), points.dim());
    let k = k.min(n);
    let mut centres = Vec::with_capacity(k * dim);
    if k == 0 {
        return centres;
    }
    let mut chosen = vec![false; n];
    let first = rng.random_range(0..n);
    chosen[first] = true;
    centres.extend_from_slice(points.row(first));
    let mut nearest: Vec<f64> = (0..n)
        .map(|i| squared_distance(points.row(i), points.row(first)))
        .collect();
    for _ in 1..k {
        let total: f64 = nearest.iter().sum();
        let pick = if total > 0.0 {
            let target = rng.random::<f64>() * total;
            let mut acc = 0.0;
            let mut pick = None;
            for (i, d) in nearest.iter().enumerate() {
                acc += d;
                if *d > 0.0 {
                    pick = Some(i);
                    if acc > target {
                        break;
                    }
                }
            }
            pick
        } else {
            None
        };
        let pick = pick
            .or_else(|| (0..n).find(|&i| !chosen[i]))
            .unwrap_or(first);
        chosen[pick] = true;
        let row = points.row(pick);
        centres.extend_from_slice(row);
        for (i, d) in nearest.iter_mut().enumerate() {
            *d = d.min(squared_distance_below(points.row(i), row, *d));
        }
    }
    centres
}

/// How many terms [`squared_distance_below`] adds between looks at its bound.
const BOUND_BLOCK: usize = 16;

/// `squared_distance(a, b)` where that is below `bound`, else some value at least `bound`:
/// the same terms added in the same order, given up once the partial sum reaches the bound.
/// The terms are squares (≥ 0, or NaN) and rounding is monotone, so a partial sum never
/// exceeds the full one: a search for the smallest distance (`d < best`, `min`) decides the
/// same with it as with the full sums, and every distance it keeps is bit for bit the full
/// sum.
fn squared_distance_below(a: &[f64], b: &[f64], bound: f64) -> f64 {
    if a.is_empty() {
        return squared_distance(a, b);
    }
    let mut sum = 0.0;
    for (xs, ys) in a.chunks(BOUND_BLOCK).zip(b.chunks(BOUND_BLOCK)) {
        for (x, y) in xs.iter().zip(ys) {
            sum += (x - y) * (x - y);
        }
        if sum >= bound {
            return sum;
        }
    }
    sum
}

/// The nearest centre (ties: the lowest index) and its squared distance.
fn nearest_centre(v: &[f64], centres: &[f64], dim: usize) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (c, centre) in centres.chunks_exact(dim.max(1)).enumerate() {
        let d = squared_distance_below(v, centre, best.1);
        if d < best.1 {
            best = (c, d);
        }
    }
    best
}

/// [`nearest_centre`] with the search's bound started at the distance to centre `hint` (the
/// point's label in the previous iteration, mostly still its nearest, so that every other
/// centre is given up after a few terms): the same centre and distance bit for bit. The
/// result is the lowest (distance, index) of all centres whatever order they are looked at
/// in, so a centre before the best so far wins a tie with it: its bound is the next float
/// above the best distance (given up only on a partial sum strictly above it). Without a
/// finite distance to the hint (no such centre; overflow, NaN) it is the plain search.
fn nearest_centre_from(v: &[f64], centres: &[f64], dim: usize, hint: usize) -> (usize, f64) {
    let rows = || centres.chunks_exact(dim.max(1));
    let Some(at_hint) = rows().nth(hint).map(|h| squared_distance(v, h)) else {
        return nearest_centre(v, centres, dim);
    };
    if !at_hint.is_finite() {
        return nearest_centre(v, centres, dim);
    }
    let mut best = (hint, at_hint);
    for (c, centre) in rows().enumerate().filter(|&(c, _)| c != hint) {
        let bound = if c < best.0 { best.1.next_up() } else { best.1 };
        let d = squared_distance_below(v, centre, bound);
        if d < bound {
            best = (c, d);
        }
    }
    best
}

/// One run: k-means++ seeding, then assignment and mean updates until no label changes or
/// `max_iterations` is reached. An emptied cluster keeps its previous centre.
pub fn lloyd<R: Rng + ?Sized>(points: Points, k: usize, max_iterations: u32, rng: &mut R) -> Fit {
    let (n, dim) = (points.len(), points.dim());
    if n == 0 || k == 0 {
        return Fit {
            labels: vec![0; n],
            inertia: 0.0,
        };
    }
    if dim == 0 {
        return Fit {
            labels: vec![0; n],
            inertia: 0.0,
        };
    }
    let mut centres = seed_centres(points, k, rng);
    let k = centres.len() / dim;
    let mut labels = vec![usize::MAX; n];
    let mut sums = vec![0.0; k * dim];
    let mut counts = vec![0usize; k];
    let mut inertia = 0.0;
    for _ in 0..max_iterations {
        let mut changed = false;
        inertia = 0.0;
        for (i, label) in labels.iter_mut().enumerate() {
            let (c, d) = nearest_centre_from(points.row(i), &centres, dim, *label);
            inertia += d;
            if *label != c {
                *label = c;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        sums.fill(0.0);
        counts.fill(0);
        for (i, &c) in labels.iter().enumerate() {
            counts[c] += 1;
            for (s, x) in sums[c * dim..(c + 1) * dim].iter_mut().zip(points.row(i)) {
                *s += x;
            }
        }
        for c in 0..k {
            if counts[c] > 0 {
                let inv = 1.0 / counts[c] as f64;
                for (centre, s) in centres[c * dim..(c + 1) * dim]
                    .iter_mut()
                    .zip(&sums[c * dim..(c + 1) * dim])
                {
                    *centre = s * inv;
                }
            }
        }
    }
    Fit { labels, inertia }
}

/// Mean silhouette (Rousseeuw): per point s = (b − a) / max(a, b), with a the mean distance to
/// its own cluster and b the lowest mean distance to another cluster; 0 for a point alone in
/// its cluster, and 0 overall when there is only one cluster.
pub fn silhouette(points: Points, labels: &[usize]) -> f64 {
    if labels.len() != points.len() {
        return 0.0;
    }
    silhouette_of(&pairwise_distances(points), labels)
}

/// `distance(row i, row j)` at `i * n + j`, for the n points.
fn pairwise_distances(points: Points) -> Vec<f64> {
    let n = points.len();
    let mut d = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            d.push(distance(points.row(i), points.row(j)));
        }
    }
    d
}

/// [`silhouette`] from the points' [`pairwise_distances`]: the same sums in the same order.
fn silhouette_of(distances: &[f64], labels: &[usize]) -> f64 {
    let n = labels.len();
    if n == 0 || distances.len() != n * n {
        return 0.0;
    }
    let k = labels.iter().max().map_or(0, |m| m + 1);
    let mut size = vec![0usize; k];
    for &l in labels {
        size[l] += 1;
    }
    if size.iter().filter(|&&s| s > 0).count() < 2 {
        return 0.0;
    }
    let mut sums = vec![0.0; k];
    let mut total = 0.0;
    for i in 0..n {
        let own = labels[i];
        if size[own] <= 1 {
            continue;
        }
        sums.fill(0.0);
        for j in 0..n {
            if j != i {
                sums[labels[j]] += distances[i * n + j];
            }
        }
        let a = sums[own] / (size[own] - 1) as f64;
        let b = (0..k)
            .filter(|&c| c != own && size[c] > 0)
            .map(|c| sums[c] / size[c] as f64)
            .fold(f64::INFINITY, f64::min);
        let m = a.max(b);
        if m > 0.0 {
            total += (b - a) / m;
        }
    }
    total / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::points::groups_from_labels;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The bounded distance is the full one, bit for bit, wherever it is below the bound,
    /// and at least the bound elsewhere: for lengths around the block size and bounds on
    /// both sides of the distance.
    #[test]
    fn a_bounded_distance_is_the_full_one_below_its_bound() {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for len in [1, 2, 15, 16, 17, 33, 330] {
            for _ in 0..50 {
                let a: Vec<f64> = (0..len).map(|_| rng.random::<f64>()).collect();
                let b: Vec<f64> = (0..len).map(|_| rng.random::<f64>()).collect();
                let full = squared_distance(&a, &b);
                for bound in [
                    f64::INFINITY,
                    full * 2.0,
                    full.next_up(),
                    full,
                    full * 0.5,
                    0.0,
                ] {
                    let d = squared_distance_below(&a, &b, bound);
                    if full < bound {
                        assert_eq!(d.to_bits(), full.to_bits(), "len {len} bound {bound}");
                    } else {
                        assert!(d >= bound, "len {len}: {d} < {bound}");
                    }
                }
            }
        }
    }

    /// Started from any hint, the nearest-centre search finds the plain search's centre and
    /// distance bit for bit: on coarse lattices (many ties, also with the hint), with
    /// duplicate centres, a hint past the centres, and NaN or overflowing coordinates.
    #[test]
    fn a_hinted_search_is_the_plain_one() {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for dim in [1, 2, 3, 17, 40] {
            for _ in 0..200 {
                let k = rng.random_range(1..9);
                let mut coord = || f64::from(rng.random_range(0..3)) * 0.5;
                let centres: Vec<f64> = (0..k * dim).map(|_| coord()).collect();
                let mut v: Vec<f64> = (0..dim).map(|_| coord()).collect();
                match rng.random_range(0..20) {
                    0 => v[0] = f64::NAN,
                    1 => v[0] = f64::MAX,
                    _ => {}
                }
                let plain = nearest_centre(&v, &centres, dim);
                for hint in (0..k).chain([k, usize::MAX]) {
                    let hinted = nearest_centre_from(&v, &centres, dim, hint);
                    assert_eq!(
                        (hinted.0, hinted.1.to_bits()),
                        (plain.0, plain.1.to_bits()),
                        "{v:?} {centres:?} hint {hint}"
                    );
                }
            }
        }
    }

    /// Blobs of sizes 3, 2 and 4 in 2-D around (0,0), (10,0) and (0,10).
    fn blobs() -> Vec<f64> {
        vec![
            0.0, 0.0, 0.5, 0.0, 0.0, 0.5, //
            10.0, 0.0, 10.5, 0.5, //
            0.0, 10.0, 0.5, 10.0, 0.0, 10.5, 0.5, 10.5,
        ]
    }

    fn expected() -> Vec<Vec<usize>> {
        vec![vec![0, 1, 2], vec![3, 4], vec![5, 6, 7, 8]]
    }

    #[test]
    fn silhouette_picks_the_three_blobs() {
        let data = blobs();
        let p = Points::new(&data, 9, 2).unwrap();
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let labels = kmeans(&KmeansConfig::default(), p, &mut rng);
            assert_eq!(groups_from_labels(&labels), expected(), "seed {seed}");
        }
    }

    #[test]
    fn fixed_k_and_clamping() {
        let data = blobs();
        let p = Points::new(&data, 9, 2).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let cfg = KmeansConfig {
            k: 3,
            ..KmeansConfig::default()
        };
        assert_eq!(groups_from_labels(&kmeans(&cfg, p, &mut rng)), expected());
        let two = Points::new(&data[..4], 2, 2).unwrap();
        let cfg = KmeansConfig {
            k: 5,
            ..KmeansConfig::default()
        };
        let labels = kmeans(&cfg, two, &mut rng);
        assert_eq!(groups_from_labels(&labels), vec![vec![0], vec![1]]);
    }

    #[test]
    fn too_few_points_stay_apart() {
        let data = [0.0, 0.0, 0.1, 0.0];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let cfg = KmeansConfig::default();
        assert_eq!(
            kmeans(&cfg, Points::new(&data, 2, 2).unwrap(), &mut rng),
            vec![0, 1]
        );
        assert_eq!(
            kmeans(&cfg, Points::new(&data[..2], 1, 2).unwrap(), &mut rng),
            vec![0]
        );
        assert!(kmeans(&cfg, Points::new(&[], 0, 2).unwrap(), &mut rng).is_empty());
    }

    #[test]
    fn silhouette_by_hand() {
        // 1-D points 0, 1 and 4 in clusters {0, 1} and {4}.
        let data = [0.0, 1.0, 4.0];
        let p = Points::new(&data, 3, 1).unwrap();
        // Point 0: a = 1, b = 4 → 0.75. Point 1: a = 1, b = 3 → 2/3. Point 4: alone → 0.
        let s = silhouette(p, &[0, 0, 1]);
        assert!((s - (0.75 + 2.0 / 3.0) / 3.0).abs() < 1e-12);
        assert_eq!(silhouette(p, &[0, 0, 0]), 0.0);
    }

    #[test]
    fn inertia_and_duplicates() {
        let data = [1.0, 1.0, 1.0, 1.0];
        let p = Points::new(&data, 4, 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let fit = lloyd(p, 2, 10, &mut rng);
        assert_eq!(fit.inertia, 0.0);
        assert_eq!(fit.labels.len(), 4);
        let data = [0.0, 2.0, 10.0];
        let p = Points::new(&data, 3, 1).unwrap();
        let fit = best_fit(p, 2, &KmeansConfig::default(), &mut rng);
        // {0, 2} around 1 and {10}: 1 + 1 + 0.
        assert_eq!(fit.inertia, 2.0);
    }

    #[test]
    fn deterministic_for_a_seed() {
        let data = blobs();
        let p = Points::new(&data, 9, 2).unwrap();
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            seed_centres(p, 3, &mut rng)
        };
        assert_eq!(run(4), run(4));
    }
}
