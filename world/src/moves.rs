//! Collecting one tick's moves. The world accepts at most one move per live agent and tick;
//! everything else is rejected with a reason (and logged by the node), never applied:
//! moves for another tick (stale or early), unknown ids, captured evaders, undefined action
//! codes, `stay` where the scenario forbids it, and repeats (the first move counts, which
//! makes re-sending safe).

use crate::grid::Action;
use crate::rules::Side;
use pursuit_msgs::Move;
use std::fmt;

/// Why a move was not taken.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MoveRejection {
    WrongTick { got: u64, expected: u64 },
    UnknownRole(u8),
    UnknownAgent { side: Side, id: u32 },
    Captured { id: u32 },
    BadAction(u8),
    StayNotAllowed,
    Duplicate,
}

impl fmt::Display for MoveRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MoveRejection::WrongTick { got, expected } => {
                write!(f, "move for tick {got}, expected {expected}")
            }
            MoveRejection::UnknownRole(r) => write!(f, "unknown role code {r}"),
            MoveRejection::UnknownAgent { side, id } => write!(f, "unknown {side:?} id {id}"),
            MoveRejection::Captured { id } => write!(f, "evader {id} is captured"),
            MoveRejection::BadAction(a) => write!(f, "undefined action code {a}"),
            MoveRejection::StayNotAllowed => write!(f, "stay is not allowed in this scenario"),
            MoveRejection::Duplicate => write!(f, "duplicate move (the first one counts)"),
        }
    }
}

/// The moves received for one tick.
#[derive(Debug, Clone)]
pub struct MoveBook {
    tick: u64,
    pursuers: Vec<Option<Action>>,
    evaders: Vec<Option<Action>>,
    live_evaders: Vec<bool>,
    pursuers_may_stay: bool,
    evaders_may_stay: bool,
}

impl MoveBook {
    /// `*_may_stay`: whether that side may send `stay` (the scenario's `allow_stay`; static
    /// evaders always may).
    pub fn new(
        tick: u64,
        pursuers: usize,
        live_evaders: Vec<bool>,
        pursuers_may_stay: bool,
        evaders_may_stay: bool,
    ) -> Self {
        Self {
            tick,
            pursuers: vec![None; pursuers],
            evaders: vec![None; live_evaders.len()],
            live_evaders,
            pursuers_may_stay,
            evaders_may_stay,
        }
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Validates and records a move. Returns whether it was new.
    pub fn accept(&mut self, m: &Move) -> Result<(), MoveRejection> {
        if m.tick != self.tick {
            return Err(MoveRejection::WrongTick {
                got: m.tick,
                expected: self.tick,
            });
        }
        let side = match m.role {
            Move::ROLE_PURSUER => Side::Pursuer,
            Move::ROLE_EVADER => Side::Evader,
            other => return Err(MoveRejection::UnknownRole(other)),
        };
        let action = Action::from_code(m.action).ok_or(MoveRejection::BadAction(m.action))?;
        let may_stay = match side {
            Side::Pursuer => self.pursuers_may_stay,
            Side::Evader => self.evaders_may_stay,
        };
        if action == Action::Stay && !may_stay {
            return Err(MoveRejection::StayNotAllowed);
        }
        let slot = match side {
            Side::Pursuer => self.pursuers.get_mut(m.agent_id as usize),
            Side::Evader => {
                if self.live_evaders.get(m.agent_id as usize) == Some(&false) {
                    return Err(MoveRejection::Captured { id: m.agent_id });
                }
                self.evaders.get_mut(m.agent_id as usize)
            }
        }
        .ok_or(MoveRejection::UnknownAgent {
            side,
            id: m.agent_id,
        })?;
        if slot.is_some() {
            return Err(MoveRejection::Duplicate);
        }
        *slot = Some(action);
        Ok(())
    }

    /// Records a move already known to be valid (the in-process runner).
    pub fn set(&mut self, side: Side, id: u32, action: Action) {
        match side {
            Side::Pursuer => self.pursuers[id as usize] = Some(action),
            Side::Evader => self.evaders[id as usize] = Some(action),
        }
    }

    pub fn action(&self, side: Side, id: u32) -> Option<Action> {
        match side {
            Side::Pursuer => self.pursuers.get(id as usize).copied().flatten(),
            Side::Evader => self.evaders.get(id as usize).copied().flatten(),
        }
    }

    /// Live agents whose move has not arrived.
    pub fn missing(&self) -> Vec<(Side, u32)> {
        let p = self
            .pursuers
            .iter()
            .enumerate()
            .filter(|(_, a)| a.is_none())
            .map(|(i, _)| (Side::Pursuer, i as u32));
        let e = self
            .evaders
            .iter()
            .enumerate()
            .filter(|(i, a)| a.is_none() && self.live_evaders[*i])
            .map(|(i, _)| (Side::Evader, i as u32));
        p.chain(e).collect()
    }

    /// Whether no live agent's move is [`missing`](Self::missing) (asked on every move
    /// received, so without building the list).
    pub fn is_complete(&self) -> bool {
        self.pursuers.iter().all(Option::is_some)
            && self
                .evaders
                .iter()
                .zip(&self.live_evaders)
                .all(|(a, live)| a.is_some() || !live)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mv(role: u8, id: u32) -> Move {
        Move {
            tick: 3,
            role,
            agent_id: id,
            action: Action::Up.code(),
            ..Move::default()
        }
    }

    /// `is_complete` says what an empty `missing` says, move by move, with captured evaders
    /// (never awaited) and with none alive.
    #[test]
    fn complete_exactly_when_nothing_is_missing() {
        for live in [vec![true, false, true], vec![false, false], vec![]] {
            let mut book = MoveBook::new(3, 2, live.clone(), false, false);
            let mut order: Vec<Move> = (0..2).map(|i| mv(Move::ROLE_PURSUER, i)).collect();
            order.extend(
                (0..live.len() as u32)
                    .filter(|&i| live[i as usize])
                    .map(|i| mv(Move::ROLE_EVADER, i)),
            );
            order.reverse();
            assert_eq!(book.is_complete(), book.missing().is_empty());
            for m in &order {
                assert!(!book.is_complete());
                book.accept(m).unwrap();
                assert_eq!(book.is_complete(), book.missing().is_empty(), "{live:?}");
            }
            assert!(book.is_complete());
        }
    }
}
