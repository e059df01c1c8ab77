//! The result of an episode, as both runners report it: the in-process runner
//! (`experiments run --result`) and the world node (`world --result`, and the
//! `pursuit_msgs/EpisodeResult` it publishes). Built by one function from what each has at the
//! end — the world machine's [`Outcome`] and the [`RoundLedger`] of the assignments it saw —
//! so the two cannot count differently. What only one runner knows stays with it: the
//! lower bound and the reward curve in `experiments`, the start-up [`Timing`] in the node.
//! docs/TRACE.md describes the JSON.

use crate::machine::Outcome;
use crate::scenario::Scenario;
use crate::schedule::RoundLedger;
use serde::{Deserialize, Serialize};

/// One episode's result. Field order is the JSON's (docs/TRACE.md).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EpisodeResult {
    pub case: String,
    pub seed: u64,
    /// Ticks played: the tick of the last capture, or the cap.
    pub iterations: u64,
    pub captured_all: bool,
    pub evaders_captured: u32,
    /// Coalitions with a new member set, summed over rounds (`organizer::flexibility`).
    pub flexibility: u32,
    /// The flexibility degree by the paper's wording: coalitions in which a pursuer changed
    /// its target evader, summed over rounds.
    #[serde(default)]
    pub flexibility_retargets: u32,
    pub trajectory_hash: String,
    /// Agent moves that missed the per-tick deadline (always 0 in-process).
    pub missed_moves: u32,
    /// Coalition rounds held: the assignments the ledger recorded.
    pub rounds: u32,
}

impl EpisodeResult {
    /// The result of `scenario`'s episode (its case and seed) from the world's outcome and the
    /// ledger of the assignments seen during it.
    pub fn of(scenario: &Scenario, outcome: Outcome, ledger: &RoundLedger) -> Self {
        Self {
            case: scenario.organizer.case.name().to_string(),
            seed: scenario.seed,
            iterations: outcome.iterations,
            captured_all: outcome.captured_all,
            evaders_captured: outcome.evaders_captured,
            flexibility: ledger.flexibility(),
            flexibility_retargets: ledger.flexibility_retargets(),
            trajectory_hash: outcome.trajectory_hash,
            missed_moves: outcome.missed_moves,
            // Bounded by the ticks played (one round per tick at most), far below u32::MAX.
            rounds: u32::try_from(ledger.rounds()).unwrap_or(u32::MAX),
        }
    }
}

// The message carries the same fields (`case` is `case_name` there: `case` is reserved in
// some ROS 2 client languages), so the conversions are total both ways.
impl From<EpisodeResult> for pursuit_msgs::EpisodeResult {
    fn from(r: EpisodeResult) -> Self {
        Self {
            // The world's driver numbers the episodes of a run.
            episode: 0,
            run_id: 0,
            case_name: r.case,
            seed: r.seed,
            iterations: r.iterations,
            captured_all: r.captured_all,
            evaders_captured: r.evaders_captured,
            flexibility: r.flexibility,
            flexibility_retargets: r.flexibility_retargets,
            trajectory_hash: r.trajectory_hash,
            missed_moves: r.missed_moves,
            rounds: r.rounds,
        }
    }
}

impl From<pursuit_msgs::EpisodeResult> for EpisodeResult {
    fn from(m: pursuit_msgs::EpisodeResult) -> Self {
        Self {
            case: m.case_name,
            seed: m.seed,
            iterations: m.iterations,
            captured_all: m.captured_all,
            evaders_captured: m.evaders_captured,
            flexibility: m.flexibility,
            flexibility_retargets: m.flexibility_retargets,
            trajectory_hash: m.trajectory_hash,
            missed_moves: m.missed_moves,
            rounds: m.rounds,
        }
    }
}

/// How the node system's start-up and ticks went, in the world node's result JSON only
/// (wall-clock figures: they differ from run to run, so comparisons of results leave them out).
/// Pure data here; the world node measures it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// From the world node's launch to every node joined (hellos in, the world's links up).
    pub join_s: f64,
    /// From the join to the end of the first tick, which carries the last of discovery;
    /// `None` when no tick was played.
    pub first_tick_ms: Option<f64>,
    /// Ticks after the first over their wall time; `None` with fewer than two ticks.
    pub ticks_per_s: Option<f64>,
    /// How the agents were laid out: `process` (one process per node).
    pub layout: String,
    /// Node processes in the run: the world, the organizer, the pursuers and the evaders.
    pub processes: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::CoalitionAssignment;

    fn assignment(round: u32, tick: u64, flexibility: u32, retargets: u32) -> CoalitionAssignment {
        CoalitionAssignment {
            round,
            tick,
            expires_tick: tick + 10,
            flexibility,
            flexibility_retargets: retargets,
            ..CoalitionAssignment::default()
        }
    }

    fn sample() -> EpisodeResult {
        let scenario = Scenario::paper();
        let mut ledger = RoundLedger::new(true);
        ledger.record(&assignment(0, 0, 0, 0));
        let outcome = Outcome {
            iterations: 12,
            captured_all: true,
            evaders_captured: 2,
            trajectory_hash: "ab".repeat(32),
            missed_moves: 1,
        };
        EpisodeResult::of(&scenario, outcome, &ledger)
    }

    #[test]
    fn built_from_the_outcome_the_ledger_and_the_scenario() {
        let scenario = Scenario::paper();
        let r = sample();
        assert_eq!(r.case, scenario.organizer.case.name());
        assert_eq!(r.seed, scenario.seed);
        assert_eq!(
            (r.iterations, r.evaders_captured, r.missed_moves),
            (12, 2, 1)
        );
        assert_eq!(
            (r.rounds, r.flexibility, r.flexibility_retargets),
            (1, 0, 0)
        );
    }

    #[test]
    fn the_message_carries_every_field() {
        let r = EpisodeResult {
            flexibility: 7,
            flexibility_retargets: 5,
            rounds: 9,
            ..sample()
        };
        let m = pursuit_msgs::EpisodeResult::from(r.clone());
        assert_eq!(m.case_name, r.case);
        assert_eq!(EpisodeResult::from(m), r);
    }

    #[test]
    fn json_fields_in_the_documented_order() {
        let text = serde_json::to_string(&sample()).unwrap();
        let keys: Vec<&str> = [
            "case",
            "seed",
            "iterations",
            "captured_all",
            "evaders_captured",
            "flexibility",
            "flexibility_retargets",
            "trajectory_hash",
            "missed_moves",
            "rounds",
        ]
        .to_vec();
        let at: Vec<usize> = keys
            .iter()
            .map(|k| text.find(&format!("\"{k}\"")).expect(k))
            .collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{text}");
    }
}
