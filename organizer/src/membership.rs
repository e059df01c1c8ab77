//! The agent group role membership function (eq. 3) and the evaders' membership vectors
//! U_e = (μ_e(p_1) … μ_e(p_m)) that grouping and coalition formation read.
//!
//! The paper writes the raw distance into eq. 3, which would make a far pursuer the better
//! member. We use a closeness in [0, 1] that grows as the pursuer gets closer, so all three
//! terms agree in direction and scale: `1 / (1 + dist / distance_scale)` when a scale is set,
//! else `1 − dist / diagonal`. Case AGR has no membership correction, so there μ is the
//! closeness alone.

use crate::points::Points;
use world::scenario::OrganizerConfig;
use world::{Case, Cell, Grid};

/// What eq. 3 needs besides the pursuer's and the evader's data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembershipParams {
    pub coef_distance: f64,
    pub coef_confidence: f64,
    pub coef_credit: f64,
    /// 0 selects the linear closeness over the grid's diagonal.
    pub distance_scale: f64,
    pub diagonal: f64,
    /// Case AGR: μ is the closeness, uncorrected by confidence and credit.
    pub closeness_only: bool,
}

impl MembershipParams {
    pub fn new(case: Case, cfg: &OrganizerConfig, grid: &Grid) -> Self {
        Self {
            coef_distance: cfg.coef_distance,
            coef_confidence: cfg.coef_confidence,
            coef_credit: cfg.coef_credit,
            distance_scale: cfg.distance_scale,
            diagonal: grid.diagonal(),
            closeness_only: !case.uses_membership_correction(),
        }
    }

    /// 1 at distance 0, falling with distance; never negative.
    pub fn closeness(&self, dist: f64) -> f64 {
        if self.distance_scale > 0.0 {
            1.0 / (1.0 + dist / self.distance_scale)
        } else if self.diagonal > 0.0 {
            (1.0 - dist / self.diagonal).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Eq. 3 with the closeness in place of the distance.
    pub fn degree(&self, dist: f64, confidence: f64, credit: f64) -> f64 {
        let closeness = self.closeness(dist);
        let total = self.coef_distance + self.coef_confidence + self.coef_credit;
        if self.closeness_only || total <= 0.0 {
            return closeness;
        }
        (self.coef_distance * closeness
            + self.coef_confidence * confidence
            + self.coef_credit * credit)
            / total
    }
}

/// One pursuer's answer as eq. 3 uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuerReport {
    pub id: u32,
    pub cell: Cell,
    pub confidence: f64,
    pub credit: f64,
}

/// μ_e(p) for every (evader, pursuer), rows and columns in ascending id order, so the
/// vectors fed to the clustering never depend on the order messages arrived in.
#[derive(Debug, Clone, PartialEq)]
pub struct MembershipMatrix {
    evader_ids: Vec<u32>,
    pursuer_ids: Vec<u32>,
    values: Vec<f64>,
}

impl MembershipMatrix {
    /// Computes eq. 3 for every pair. Inputs may come in any order.
    pub fn build(
        params: &MembershipParams,
        evaders: &[(u32, Cell)],
        pursuers: &[PursuerReport],
    ) -> Self {
        let mut evaders = evaders.to_vec();
        evaders.sort_by_key(|(id, _)| *id);
        let mut pursuers = pursuers.to_vec();
        pursuers.sort_by_key(|p| p.id);
        let mut values = Vec::with_capacity(evaders.len() * pursuers.len());
        for (_, e) in &evaders {
            for p in &pursuers {
                values.push(params.degree(p.cell.euclidean(*e), p.confidence, p.credit));
            }
        }
        Self {
            evader_ids: evaders.iter().map(|(id, _)| *id).collect(),
            pursuer_ids: pursuers.iter().map(|p| p.id).collect(),
            values,
        }
    }

    /// A matrix from given values (row-major, evaders × pursuers), for callers that compute
    /// memberships elsewhere. `None` if the shape does not match or ids are not ascending.
    pub fn from_values(
        evader_ids: Vec<u32>,
        pursuer_ids: Vec<u32>,
        values: Vec<f64>,
    ) -> Option<Self> {
        let ascending = |ids: &[u32]| ids.windows(2).all(|w| w[0] < w[1]);
        (evader_ids.len().checked_mul(pursuer_ids.len()) == Some(values.len())
            && ascending(&evader_ids)
            && ascending(&pursuer_ids))
        .then_some(Self {
            evader_ids,
            pursuer_ids,
            values,
        })
    }

    pub fn evader_ids(&self) -> &[u32] {
        &self.evader_ids
    }

    pub fn pursuer_ids(&self) -> &[u32] {
        &self.pursuer_ids
    }

    /// μ of the evader in row `e` for the pursuer in column `p`.
    pub fn get(&self, e: usize, p: usize) -> f64 {
        self.values[e * self.pursuer_ids.len() + p]
    }

    /// U_e of the evader in row `e`.
    pub fn row(&self, e: usize) -> &[f64] {
        let m = self.pursuer_ids.len();
        &self.values[e * m..(e + 1) * m]
    }

    /// The rows as points for the clustering algorithms.
    pub fn points(&self) -> Points<'_> {
        Points::new(&self.values, self.evader_ids.len(), self.pursuer_ids.len())
            .expect("the matrix keeps its shape")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(scale: f64, closeness_only: bool) -> MembershipParams {
        MembershipParams {
            coef_distance: 1.0,
            coef_confidence: 0.5,
            coef_credit: 0.5,
            distance_scale: scale,
            diagonal: 10.0,
            closeness_only,
        }
    }

    #[test]
    fn closeness_forms() {
        let linear = params(0.0, false);
        assert_eq!(linear.closeness(0.0), 1.0);
        assert_eq!(linear.closeness(4.0), 0.6);
        assert_eq!(linear.closeness(10.0), 0.0);
        assert_eq!(linear.closeness(12.0), 0.0);
        let scaled = params(5.0, false);
        assert_eq!(scaled.closeness(5.0), 0.5);
        assert_eq!(scaled.closeness(15.0), 0.25);
    }

    #[test]
    fn eq3_by_hand() {
        // (1·0.6 + 0.5·0.8 + 0.5·0.4) / 2 = 0.6.
        let p = params(0.0, false);
        assert!((p.degree(4.0, 0.8, 0.4) - 0.6).abs() < 1e-12);
        // Same pursuer under AGR: the closeness alone.
        let agr = params(0.0, true);
        assert_eq!(agr.degree(4.0, 0.8, 0.4), 0.6);
        assert_eq!(agr.degree(4.0, 0.1, 0.1), 0.6);
        // Confidence and credit move AGRMF but not AGR.
        assert!(p.degree(4.0, 0.1, 0.1) < p.degree(4.0, 1.0, 1.0));
    }

    #[test]
    fn case_selects_the_form() {
        let grid = Grid::new(4, 5);
        let cfg = OrganizerConfig::default();
        assert!(MembershipParams::new(Case::Agr, &cfg, &grid).closeness_only);
        let p = MembershipParams::new(Case::SofmAgrmf, &cfg, &grid);
        assert!(!p.closeness_only);
        assert_eq!(p.diagonal, 5.0);
    }

    #[test]
    fn matrix_is_ordered_by_id_whatever_the_input_order() {
        let p = params(0.0, false);
        let e = [(3, Cell::new(0, 0)), (1, Cell::new(6, 8))];
        let r = |id, x, y| PursuerReport {
            id,
            cell: Cell::new(x, y),
            confidence: 1.0,
            credit: 1.0,
        };
        let a = MembershipMatrix::build(&p, &e, &[r(2, 0, 0), r(0, 6, 8)]);
        let b = MembershipMatrix::build(&p, &[e[1], e[0]], &[r(0, 6, 8), r(2, 0, 0)]);
        assert_eq!(a, b);
        assert_eq!(a.evader_ids(), &[1, 3]);
        assert_eq!(a.pursuer_ids(), &[0, 2]);
        // Evader 1 at (6,8): pursuer 0 on it (closeness 1), pursuer 2 at distance 10 (0).
        assert_eq!(a.get(0, 0), 1.0);
        assert_eq!(a.get(0, 1), 0.5);
        assert_eq!(a.row(1), &[0.5, 1.0]);
        assert_eq!(a.points().len(), 2);
        assert_eq!(a.points().dim(), 2);
    }

    #[test]
    fn from_values_checks_shape_and_order() {
        assert!(MembershipMatrix::from_values(vec![0, 1], vec![0], vec![0.1, 0.2]).is_some());
        assert!(MembershipMatrix::from_values(vec![0, 1], vec![0], vec![0.1]).is_none());
        assert!(MembershipMatrix::from_values(vec![1, 0], vec![0], vec![0.1, 0.2]).is_none());
    }
}
