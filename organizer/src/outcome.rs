//! Rewards and punishments of a round (Section 5): "All of the pursuers' capability will
//! result as a reward if one evader of the same group is caught. On the contrary, they will
//! be punished for the rest of the evaders after lifetime."
//!
//! For each coalition of the round that ended, every member gets one reward per evader of its
//! group captured during the round, and, only if the round ended because its life expired,
//! one punishment per evader of its group still free. A round cut short by a capture punishes
//! nobody: the coalition did not fail, it was dissolved. Pursuers in no coalition (e.g. the
//! round's responses never completed) did not participate. Pursuers feed these counts into
//! c_s, c_t and c_b, hence into confidence and credit (Section 3.1).

use pursuit_msgs::{Coalition, CoalitionOutcome, PursuerOutcome};

/// The outcome message of `round`, published at `tick`. `captured(e)` says whether evader `e`
/// has been captured by now; since a round's coalitions only hold evaders that were free when
/// it started, that is exactly "captured during the round". Pursuer ids are `0..pursuers`.
pub fn round_outcome(
    round: u32,
    tick: u64,
    pursuers: u32,
    coalitions: &[Coalition],
    captured: impl Fn(u32) -> bool,
    life_expired: bool,
) -> CoalitionOutcome {
    let mut outcomes: Vec<PursuerOutcome> = (0..pursuers)
        .map(|id| PursuerOutcome {
            pursuer_id: id,
            participated: false,
            rewards: 0,
            punishments: 0,
        })
        .collect();
    for c in coalitions {
        let caught = c.evader_ids.iter().filter(|&&e| captured(e)).count() as u32;
        let free = c.evader_ids.len() as u32 - caught;
        let punishments = if life_expired { free } else { 0 };
        for &p in &c.pursuer_ids {
            if let Some(o) = outcomes.get_mut(p as usize) {
                o.participated = true;
                o.rewards = caught;
                o.punishments = punishments;
            }
        }
    }
    CoalitionOutcome {
        episode: 0,
        run_id: 0,
        round,
        tick,
        outcomes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coalitions() -> Vec<Coalition> {
        vec![
            Coalition {
                group_id: 0,
                evader_ids: vec![0, 2],
                pursuer_ids: vec![1, 3],
            },
            Coalition {
                group_id: 1,
                evader_ids: vec![1],
                pursuer_ids: vec![0],
            },
        ]
    }

    fn counts(o: &CoalitionOutcome) -> Vec<(bool, u32, u32)> {
        o.outcomes
            .iter()
            .map(|p| (p.participated, p.rewards, p.punishments))
            .collect()
    }

    #[test]
    fn life_expired_rewards_and_punishes() {
        // Evader 2 was caught, 0 and 1 are free; pursuer 4 had no coalition.
        let o = round_outcome(5, 40, 5, &coalitions(), |e| e == 2, true);
        assert_eq!((o.round, o.tick), (5, 40));
        assert_eq!(
            counts(&o),
            vec![
                (true, 0, 1),
                (true, 1, 1),
                (false, 0, 0),
                (true, 1, 1),
                (false, 0, 0)
            ]
        );
        assert_eq!(o.outcomes[2].pursuer_id, 2);
    }

    #[test]
    fn a_capture_ends_the_round_without_punishment() {
        let o = round_outcome(1, 7, 4, &coalitions(), |e| e == 1, false);
        assert_eq!(
            counts(&o),
            vec![(true, 1, 0), (true, 0, 0), (false, 0, 0), (true, 0, 0)]
        );
    }

    #[test]
    fn unknown_pursuers_are_ignored() {
        let c = vec![Coalition {
            group_id: 0,
            evader_ids: vec![0],
            pursuer_ids: vec![0, 99],
        }];
        let o = round_outcome(0, 1, 1, &c, |_| true, true);
        assert_eq!(counts(&o), vec![(true, 1, 0)]);
    }
}
