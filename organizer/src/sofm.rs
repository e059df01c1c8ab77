//! The Self-Organizing Feature Map (Kohonen) that groups evaders (Section 4, Fig. 1): a
//! rows × cols lattice of nodes with weights in the membership space; evaders whose vectors
//! win the same node form one group.
//!
//! The map lives as long as the organizer: each round continues training from the last
//! round's weights. The paper says each step's results "speed up the convergence of the
//! competitive neural network", and a warm start also keeps groups stable from round to
//! round unless the evaders really moved apart. The weights start over only when the
//! vector dimension (the number of pursuers) or the lattice changes.

use crate::points::{squared_distance, Points};
use rand::seq::SliceRandom;
use rand::Rng;
use world::scenario::SofmConfig;

/// Below this neighbourhood width only the winner learns: the Gaussian would put every other
/// node under 1e-300 anyway, and skipping it avoids dividing by ~0.
const MIN_RADIUS: f64 = 1e-6;
/// Neighbours whose share of the update falls below this are skipped (saves work, changes
/// nothing measurable).
const MIN_INFLUENCE: f64 = 1e-9;

#[derive(Debug, Clone, PartialEq)]
pub struct Sofm {
    rows: usize,
    cols: usize,
    dim: usize,
    /// Node-major: node k's weights are `weights[k * dim..(k + 1) * dim]`.
    weights: Vec<f64>,
}

impl Sofm {
    /// An untrained map; its weights are drawn at the first training.
    pub fn new(cfg: &SofmConfig) -> Self {
        Self {
            rows: cfg.rows as usize,
            cols: cfg.cols as usize,
            dim: 0,
            weights: Vec::new(),
        }
    }

    pub fn nodes(&self) -> usize {
        self.rows * self.cols
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Uniform in [0, 1): memberships live in [0, 1], so every node starts inside the data's
    /// space.
    fn initialise<R: Rng + ?Sized>(&mut self, cfg: &SofmConfig, dim: usize, rng: &mut R) {
        self.rows = cfg.rows as usize;
        self.cols = cfg.cols as usize;
        self.dim = dim;
        self.weights = (0..self.nodes() * dim)
            .map(|_| rng.random::<f64>())
            .collect();
    }

    /// The node nearest to `v` (ties: the lowest index). `None` before any training.
    pub fn winner(&self, v: &[f64]) -> Option<usize> {
        if self.weights.is_empty() || v.len() != self.dim {
            return None;
        }
        let mut best = 0;
        let mut best_d = f64::INFINITY;
        for (k, w) in self.weights.chunks_exact(self.dim).enumerate() {
            let d = squared_distance(w, v);
            if d < best_d {
                best = k;
                best_d = d;
            }
        }
        Some(best)
    }

    /// `cfg.epochs` passes over the points, each in a fresh shuffled order. Over the epochs the
    /// learning rate falls linearly from `learning_rate` to `final_learning_rate` and the
    /// Gaussian neighbourhood width from `neighbourhood` to 0 (at the last epoch only the
    /// winners learn). A single epoch uses the starting values.
    pub fn train<R: Rng + ?Sized>(&mut self, cfg: &SofmConfig, points: Points, rng: &mut R) {
        let dim = points.dim();
        let lattice_changed = self.rows != cfg.rows as usize || self.cols != cfg.cols as usize;
        if self.weights.is_empty() || self.dim != dim || lattice_changed {
            self.initialise(cfg, dim, rng);
        }
        if points.is_empty() || dim == 0 {
            return;
        }
        let nodes = self.nodes();
        let epochs = cfg.epochs.max(1);
        let mut order: Vec<usize> = (0..points.len()).collect();
        for epoch in 0..epochs {
            let progress = if epochs > 1 {
                f64::from(epoch) / f64::from(epochs - 1)
            } else {
                0.0
            };
            let rate = cfg.learning_rate + (cfg.final_learning_rate - cfg.learning_rate) * progress;
            let radius = cfg.neighbourhood * (1.0 - progress);
            let two_r2 = 2.0 * radius * radius;
            order.shuffle(rng);
            for &i in &order {
                let v = points.row(i);
                let Some(win) = self.winner(v) else { return };
                let (wr, wc) = ((win / self.cols) as f64, (win % self.cols) as f64);
                for k in 0..nodes {
                    let influence = if k == win {
                        1.0
                    } else if radius < MIN_RADIUS {
                        continue;
                    } else {
                        let dr = (k / self.cols) as f64 - wr;
                        let dc = (k % self.cols) as f64 - wc;
                        (-(dr * dr + dc * dc) / two_r2).exp()
                    };
                    if influence < MIN_INFLUENCE {
                        continue;
                    }
                    let step = rate * influence;
                    let w = &mut self.weights[k * dim..(k + 1) * dim];
                    for (wj, vj) in w.iter_mut().zip(v) {
                        *wj += step * (vj - *wj);
                    }
                }
            }
        }
    }

    /// Trains on the points, then labels each with its winning node.
    pub fn cluster<R: Rng + ?Sized>(
        &mut self,
        cfg: &SofmConfig,
        points: Points,
        rng: &mut R,
    ) -> Vec<usize> {
        self.train(cfg, points, rng);
        (0..points.len())
            .map(|i| self.winner(points.row(i)).unwrap_or(0))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::points::groups_from_labels;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn cfg() -> SofmConfig {
        SofmConfig::default()
    }

    /// Three tight blobs of three points in 6-D, far apart.
    fn blobs() -> Vec<f64> {
        let centres = [
            [0.9, 0.9, 0.1, 0.1, 0.1, 0.1],
            [0.1, 0.1, 0.9, 0.9, 0.1, 0.1],
            [0.1, 0.1, 0.1, 0.1, 0.9, 0.9],
        ];
        let jitter = [0.0, 0.02, -0.02];
        let mut data = Vec::new();
        for (b, c) in centres.iter().enumerate() {
            for (j, dj) in jitter.iter().enumerate() {
                data.extend(
                    c.iter()
                        .enumerate()
                        .map(|(k, x)| x + if (k + b + j) % 2 == 0 { *dj } else { -*dj }),
                );
            }
        }
        data
    }

    #[test]
    fn separated_clusters_are_separated() {
        let data = blobs();
        let points = Points::new(&data, 9, 6).unwrap();
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut map = Sofm::new(&cfg());
            let labels = map.cluster(&cfg(), points, &mut rng);
            assert_eq!(
                groups_from_labels(&labels),
                vec![vec![0, 1, 2], vec![3, 4, 5], vec![6, 7, 8]],
                "seed {seed}: labels {labels:?}"
            );
        }
    }

    #[test]
    fn deterministic_for_a_seed() {
        let data = blobs();
        let points = Points::new(&data, 9, 6).unwrap();
        let run = || {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut map = Sofm::new(&cfg());
            map.cluster(&cfg(), points, &mut rng);
            map.weights().to_vec()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn warm_start_keeps_weights_and_dimension_change_resets() {
        let data = blobs();
        let points = Points::new(&data, 9, 6).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut map = Sofm::new(&cfg());
        let first = map.cluster(&cfg(), points, &mut rng);
        let trained = map.weights().to_vec();
        // The next round's groups come out the same (node numbers may differ: each round
        // restarts the schedule at the full neighbourhood).
        assert_eq!(
            groups_from_labels(&map.cluster(&cfg(), points, &mut rng)),
            groups_from_labels(&first)
        );
        // A gentle round (one epoch, rate 0.01, winners only) moves each weight by at most
        // 1 % of its distance to a point: the trained weights are the starting point.
        let mut map2 = Sofm::new(&cfg());
        map2.dim = 6;
        map2.weights = trained.clone();
        let gentle = SofmConfig {
            epochs: 1,
            learning_rate: 0.01,
            final_learning_rate: 0.01,
            neighbourhood: 0.0,
            ..cfg()
        };
        map2.train(&gentle, points, &mut rng);
        let moved = trained
            .iter()
            .zip(map2.weights())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved > 0.0 && moved < 0.03, "moved {moved}");

        let smaller = &data[..9 * 3];
        let wrong_dim = Points::new(smaller, 9, 3).unwrap();
        map.train(&cfg(), wrong_dim, &mut rng);
        assert_eq!(map.dim(), 3);
        assert_eq!(map.weights().len(), 4 * 3);
    }

    #[test]
    fn winner_ties_and_untrained_map() {
        let map = Sofm::new(&cfg());
        assert_eq!(map.winner(&[0.5]), None);
        let mut map = Sofm::new(&SofmConfig {
            rows: 1,
            cols: 3,
            ..cfg()
        });
        map.dim = 1;
        map.weights = vec![0.0, 1.0, 1.0];
        assert_eq!(map.winner(&[1.0]), Some(1));
        assert_eq!(map.winner(&[0.5]), Some(0));
        assert_eq!(map.winner(&[0.5, 0.5]), None);
    }

    #[test]
    fn no_points_no_labels() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut map = Sofm::new(&cfg());
        let labels = map.cluster(&cfg(), Points::new(&[], 0, 4).unwrap(), &mut rng);
        assert!(labels.is_empty());
    }
}
