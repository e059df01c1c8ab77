//! The episodes of a run: one scenario played with several cases on consecutive seeds, case
//! by case — the paper's experiment (every case meets the same start states). Every node of a
//! run computes the same plan from the same flags, so an episode's number alone says which
//! scenario, case and seed it is, and a node moves to the next episode on seeing its first
//! message.

use crate::{Case, Scenario};

/// The scenario of episode `i` of `case`: the base scenario with that case, on seed
/// `base.seed + i` (wrapping), as `experiments paper` plays it.
pub fn episode_scenario(base: &Scenario, case: Case, i: u64) -> Scenario {
    let mut s = base.clone();
    s.organizer.case = case;
    s.seed = base.seed.wrapping_add(i);
    s
}

#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    base: Scenario,
    cases: Vec<Case>,
    episodes: u64,
}

impl RunPlan {
    /// One episode: the scenario as it is.
    pub fn single(scenario: Scenario) -> Self {
        Self {
            cases: vec![scenario.organizer.case],
            episodes: 1,
            base: scenario,
        }
    }

    /// `episodes` seeds (from the scenario's) for each of `cases` in turn. `None` when the
    /// plan would be empty or have more than `u32::MAX` episodes.
    pub fn new(base: Scenario, cases: Vec<Case>, episodes: u64) -> Option<Self> {
        let total = (cases.len() as u64).checked_mul(episodes)?;
        if total == 0 || total > u64::from(u32::MAX) {
            return None;
        }
        Some(Self {
            base,
            cases,
            episodes,
        })
    }

    /// How many episodes the run has.
    pub fn len(&self) -> u32 {
        (self.cases.len() as u64 * self.episodes) as u32
    }

    /// Never: a plan has at least one episode.
    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn cases(&self) -> &[Case] {
        &self.cases
    }

    /// Episodes per case.
    pub fn per_case(&self) -> u64 {
        self.episodes
    }

    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The scenario of episode `k` (`k < len()`; later numbers wrap around the plan).
    pub fn scenario(&self, k: u32) -> Scenario {
        let k = u64::from(k) % u64::from(self.len());
        let case = self.cases[(k / self.episodes) as usize];
        episode_scenario(&self.base, case, k % self.episodes)
    }

    pub fn is_last(&self, k: u32) -> bool {
        k + 1 >= self.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_by_case_on_consecutive_seeds() {
        let mut base = Scenario::paper();
        base.seed = 10;
        let plan = RunPlan::new(base, vec![Case::Agrmf, Case::SofmAgrmf], 3).unwrap();
        assert_eq!(plan.len(), 6);
        let got: Vec<(Case, u64)> = (0..6)
            .map(|k| {
                let s = plan.scenario(k);
                (s.organizer.case, s.seed)
            })
            .collect();
        assert_eq!(
            got,
            [
                (Case::Agrmf, 10),
                (Case::Agrmf, 11),
                (Case::Agrmf, 12),
                (Case::SofmAgrmf, 10),
                (Case::SofmAgrmf, 11),
                (Case::SofmAgrmf, 12)
            ]
        );
        assert!(plan.is_last(5) && !plan.is_last(4));
        assert!(RunPlan::new(Scenario::paper(), vec![], 3).is_none());
        assert!(RunPlan::new(Scenario::paper(), vec![Case::Agr], 0).is_none());
    }
}
