//! When a coalition round starts. The organizer, every pursuer and the world node apply this
//! rule to the states they see, so without an extra message a pursuer knows that it must wait
//! for a new assignment before it moves at a tick, and the world that the tick is not done
//! before that assignment is in (it records each round's flexibility from it). It lives here,
//! below the organizer, because the world needs it too.

use pursuit_msgs::{CoalitionAssignment, WorldState};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a running round looks like to the rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RoundClock {
    pub round: u32,
    pub start_tick: u64,
    /// `u64::MAX` for coalitions without a lifetime (case AGR).
    pub expires_tick: u64,
    /// Evaders captured when the round started.
    pub captured_at_start: usize,
}

impl RoundClock {
    /// The clock of an assignment; `captured_at_start` comes from the state of its tick.
    pub fn of(assignment: &CoalitionAssignment, captured_at_start: usize) -> Self {
        Self {
            round: assignment.round,
            start_tick: assignment.tick,
            expires_tick: assignment.expires_tick,
            captured_at_start,
        }
    }

    /// The clock of an assignment, its captures at the start read from `state`, which may be
    /// newer than the round (a capture is dated, so the ones after the round's tick are left
    /// out): what a node that holds the assignment but not its tick's state knows.
    pub fn seen_from(assignment: &CoalitionAssignment, state: &WorldState) -> Self {
        let at_start = state
            .evaders
            .iter()
            .filter(|e| e.captured && e.captured_tick <= assignment.tick)
            .count();
        Self::of(assignment, at_start)
    }
}

/// Why a round starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoundTrigger {
    First,
    LifeExpired,
    Capture,
}

/// Whether the state opens a new round, and why. A finished state opens none.
pub fn round_due(
    current: Option<&RoundClock>,
    state: &WorldState,
    reorganize_on_capture: bool,
) -> Option<RoundTrigger> {
    if state.finished {
        return None;
    }
    let Some(clock) = current else {
        return Some(RoundTrigger::First);
    };
    if state.tick <= clock.start_tick {
        return None;
    }
    if state.tick >= clock.expires_tick {
        return Some(RoundTrigger::LifeExpired);
    }
    let captured = state.evaders.iter().filter(|e| e.captured).count();
    if reorganize_on_capture && captured > clock.captured_at_start {
        return Some(RoundTrigger::Capture);
    }
    None
}

/// Evaders captured in a state.
pub fn captured_count(state: &WorldState) -> usize {
    state.evaders.iter().filter(|e| e.captured).count()
}

/// What an observer of the assignments (the world node) knows of the rounds: every assignment
/// seen, in any order and with repeats, and the clock of the latest round it has followed. The
/// organizer forms round `r + 1` on the state where [`round_due`] fires for round `r`'s clock,
/// so the observer, applying the same rule tick by tick, knows which round opens on a state and
/// can hold the tick until that round's assignment is in. A lost assignment is then asked for
/// again (the world re-publishes the state, the organizer repeats the round) instead of being
/// missed, and the flexibility count read from the assignments is the organizer's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RoundLedger {
    /// Round number → what its assignment said.
    seen: BTreeMap<u32, Seen>,
    clock: Option<RoundClock>,
    /// A round waited for in vain (its tick's deadline passed): not waited for again.
    given_up: Option<u32>,
    reorganize_on_capture: bool,
}

/// A ledger's change over a tick (see [`RoundLedger::since`]): what a world checkpoint's
/// tick record keeps of the rounds, a few values however long the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LedgerDelta {
    seen: Vec<(u32, Seen)>,
    clock: Option<RoundClock>,
    given_up: Option<u32>,
}

/// What the ledger keeps of one round's assignment: its clock and the organizer's two
/// flexibility counts so far.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Seen {
    tick: u64,
    expires_tick: u64,
    flexibility: u32,
    flexibility_retargets: u32,
}

impl RoundLedger {
    pub fn new(reorganize_on_capture: bool) -> Self {
        Self {
            reorganize_on_capture,
            ..Self::default()
        }
    }

    /// Records an assignment. The first copy of a round counts; repeats change nothing. A
    /// round ahead of the next one the schedule can open is refused (false): the organizer
    /// forms round `r + 1` only after the tick of round `r` is done, so such a sample is
    /// hostile or broken, and refusing it keeps the record bounded by the rounds played. Both
    /// flexibility counts come from the copy that counts, so the refusal also keeps a hostile
    /// sample from inflating either.
    pub fn record(&mut self, a: &CoalitionAssignment) -> bool {
        if a.round > self.next_round() {
            return false;
        }
        self.seen.entry(a.round).or_insert(Seen {
            tick: a.tick,
            expires_tick: a.expires_tick,
            flexibility: a.flexibility,
            flexibility_retargets: a.flexibility_retargets,
        });
        true
    }

    /// The round the schedule opens next.
    pub fn next_round(&self) -> u32 {
        self.clock.map_or(0, |c| c.round.saturating_add(1))
    }

    /// The round that opens on `state` and has no assignment recorded for this tick yet, if
    /// any. Once it is recorded, this moves the clock to it and returns None: call it on the
    /// states in tick order, and after recording.
    pub fn awaited(&mut self, state: &WorldState) -> Option<u32> {
        round_due(self.clock.as_ref(), state, self.reorganize_on_capture)?;
        let round = self.next_round();
        if self.given_up == Some(round) {
            return None;
        }
        match self.seen.get(&round) {
            Some(seen) if seen.tick == state.tick => {
                self.clock = Some(RoundClock {
                    round,
                    start_tick: seen.tick,
                    expires_tick: seen.expires_tick,
                    captured_at_start: captured_count(state),
                });
                None
            }
            _ => Some(round),
        }
    }

    /// Stops waiting for `round` (the organizer is gone, or never formed it): later ticks no
    /// longer wait for it, and the rounds after it are not followed either, since their clock
    /// would come from it. Logged by the caller; the counts may then fall short.
    pub fn give_up(&mut self, round: u32) {
        self.given_up = Some(round);
    }

    /// Waits again for a round given up on: a new organizer (a failover's epoch) forms it.
    pub fn resume(&mut self) {
        self.given_up = None;
    }

    /// What changed since the rounds below `from` were saved, for a world checkpoint's tick
    /// record: the rounds recorded from `from` on, the clock and the round given up on. The
    /// rounds are recorded in order (the clock moves only to a recorded round, and a round past
    /// the next one is refused), so the rounds below the newest saved one never change.
    pub fn since(&self, from: u32) -> LedgerDelta {
        LedgerDelta {
            seen: self.seen.range(from..).map(|(r, s)| (*r, *s)).collect(),
            clock: self.clock,
            given_up: self.given_up,
        }
    }

    /// The first round [`Self::since`] has not yet given out, once everything recorded is
    /// saved.
    pub fn saved_to(&self) -> u32 {
        self.seen.keys().next_back().map_or(0, |r| r + 1)
    }

    /// A saved change applied, as [`Self::since`] gave it out.
    pub fn apply(&mut self, delta: LedgerDelta) {
        self.seen.extend(delta.seen);
        self.clock = delta.clock;
        self.given_up = delta.given_up;
    }

    /// Rounds whose assignment was seen.
    pub fn rounds(&self) -> usize {
        self.seen.len()
    }

    /// The flexibility degree of the latest assignment seen (the count only grows).
    pub fn flexibility(&self) -> u32 {
        self.seen.values().map(|s| s.flexibility).max().unwrap_or(0)
    }

    /// The retarget count (coalitions in which a pursuer changed its target) of the latest
    /// assignment seen; like [`Self::flexibility`], it only grows.
    pub fn flexibility_retargets(&self) -> u32 {
        self.seen
            .values()
            .map(|s| s.flexibility_retargets)
            .max()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::EvaderStatus;

    fn state(tick: u64, captured: &[bool]) -> WorldState {
        WorldState {
            tick,
            evaders: captured
                .iter()
                .map(|&c| EvaderStatus {
                    captured: c,
                    ..EvaderStatus::default()
                })
                .collect(),
            ..WorldState::default()
        }
    }

    #[test]
    fn rounds_open_first_on_expiry_and_on_capture() {
        let clock = RoundClock {
            round: 0,
            start_tick: 0,
            expires_tick: 10,
            captured_at_start: 0,
        };
        assert_eq!(
            round_due(None, &state(0, &[false]), true),
            Some(RoundTrigger::First)
        );
        assert_eq!(round_due(Some(&clock), &state(0, &[false]), true), None);
        assert_eq!(round_due(Some(&clock), &state(9, &[false]), true), None);
        assert_eq!(
            round_due(Some(&clock), &state(10, &[false]), true),
            Some(RoundTrigger::LifeExpired)
        );
        assert_eq!(
            round_due(Some(&clock), &state(5, &[true]), true),
            Some(RoundTrigger::Capture)
        );
        assert_eq!(round_due(Some(&clock), &state(5, &[true]), false), None);
        let mut finished = state(10, &[true]);
        finished.finished = true;
        assert_eq!(round_due(Some(&clock), &finished, true), None);
        assert_eq!(captured_count(&state(3, &[true, false, true])), 2);
    }

    fn assignment(
        round: u32,
        tick: u64,
        expires_tick: u64,
        flexibility: u32,
    ) -> CoalitionAssignment {
        CoalitionAssignment {
            round,
            tick,
            expires_tick,
            flexibility,
            // Distinct from `flexibility`, so that a mix-up of the two shows.
            flexibility_retargets: flexibility.saturating_mul(10),
            ..CoalitionAssignment::default()
        }
    }

    #[test]
    fn the_ledger_waits_for_each_round_the_schedule_opens() {
        let mut l = RoundLedger::new(true);
        // Tick 0 opens round 0; nothing recorded yet.
        assert_eq!(l.awaited(&state(0, &[false, false])), Some(0));
        l.record(&assignment(0, 0, 10, 0));
        assert_eq!(l.awaited(&state(0, &[false, false])), None);
        // Within the life nothing opens.
        assert_eq!(l.awaited(&state(5, &[false, false])), None);
        // A capture opens round 1; a late repeat of round 0 changes nothing.
        let capture = state(6, &[true, false]);
        assert_eq!(l.awaited(&capture), Some(1));
        l.record(&assignment(0, 0, 10, 0));
        assert_eq!(l.awaited(&capture), Some(1));
        // A round beyond the next is refused; one formed at another tick does not settle
        // this one.
        assert!(!l.record(&assignment(5, 6, 16, u32::MAX)));
        assert!(l.record(&assignment(1, 7, 16, 3)));
        assert_eq!(l.awaited(&capture), Some(1));
        assert_eq!((l.flexibility(), l.flexibility_retargets()), (3, 30));
        let mut l2 = RoundLedger::new(true);
        l2.record(&assignment(0, 0, 10, 0));
        assert_eq!(l2.awaited(&state(0, &[false, false])), None);
        l2.record(&assignment(1, 6, 16, 2));
        assert_eq!(l2.awaited(&capture), None);
        // Same captures as at the round's start: nothing new opens before the life ends.
        assert_eq!(l2.awaited(&state(9, &[true, false])), None);
        assert_eq!(l2.awaited(&state(16, &[true, false])), Some(2));
        assert_eq!(
            (l2.rounds(), l2.flexibility(), l2.flexibility_retargets()),
            (2, 2, 20)
        );
        // Given up on, a round is not waited for again.
        l.give_up(1);
        assert_eq!(l.awaited(&capture), None);
        assert_eq!(l.awaited(&state(20, &[true, false])), None);
        // A finished state never waits.
        let mut done = state(17, &[true, true]);
        done.finished = true;
        assert_eq!(l2.awaited(&done), None);
    }
}
