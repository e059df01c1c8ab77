//! Organizer failover (docs/PROTOCOL.md, "Organizer failover"): when a coalition round has
//! waited `organizer.failover_after_ms` for the organizer, the world names the live pursuer of
//! lowest id the organizer of a new epoch, and says so on `/pursuit/hello` in an
//! [`Announcement`]: a `Hello` of the organizer role whose `id` is the epoch (the join's own
//! organizer hello is epoch 0) and whose `node_name` names the pursuer and the DDS participant
//! it was bound to at its hello. The world is the one node every other node already believes
//! (each bound it at the run's first state), and the one that knows which pursuers are alive
//! (their moves), so the epoch is the world's to announce: a node believes an announcement
//! from the world's participant only, and acts on it only once it has itself waited that long
//! for the organizer. The new organizer is the organizer driver standing by in the named
//! pursuer's process, which shares the pursuer's participant.

use super::{Participant, Sender};
use pursuit_msgs::Hello;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

/// The world's word that `pursuer`'s participant speaks for the organizer from `epoch` on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Announcement {
    /// 1 for the first failover; the join's organizer is epoch 0.
    pub epoch: u32,
    pub pursuer: u32,
    pub participant: Participant,
}

impl Announcement {
    /// The hello that carries it.
    pub fn to_hello(&self) -> Hello {
        let mut hex = String::with_capacity(24);
        for b in self.participant {
            let _ = write!(hex, "{b:02x}");
        }
        Hello {
            role: Hello::ROLE_ORGANIZER,
            id: self.epoch,
            node_name: format!("pursuer_{} {hex}", self.pursuer),
        }
    }

    /// The announcement a hello carries: `None` for any other hello (the join's hellos, whose
    /// organizer's is epoch 0) or a malformed one.
    pub fn of(h: &Hello) -> Option<Self> {
        if h.role != Hello::ROLE_ORGANIZER || h.id == 0 {
            return None;
        }
        let (who, hex) = h.node_name.split_once(' ')?;
        let pursuer = who.strip_prefix("pursuer_")?.parse().ok()?;
        if hex.len() != 24 || !hex.is_ascii() {
            return None;
        }
        let mut participant = [0u8; 12];
        for (i, b) in participant.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok()?;
        }
        Some(Self {
            epoch: h.id,
            pursuer,
            participant,
        })
    }

    /// Whether a hello claims an epoch (well formed or not): what only the world may say.
    /// The log line for an epoch announcement refused as not the world's.
    pub fn refusal(h: &Hello) -> String {
        format!(
            "hello of the organizer for epoch {} (`{}`) rejected: {}",
            h.id,
            h.node_name,
            super::reason::EPOCH_NOT_WORLDS
        )
    }

    pub fn claims_epoch(h: &Hello) -> bool {
        h.role == Hello::ROLE_ORGANIZER && h.id > 0
    }

    /// A sender of the new organizer's participant, for [`super::Guard::rebind`].
    pub fn sender(&self) -> Sender {
        let mut s = [0u8; 16];
        s[..12].copy_from_slice(&self.participant);
        Sender(s)
    }
}

/// An agent's side of failover: the world's announcements it has heard, and since when it has
/// itself waited for the organizer. An announcement is acted on (the organizer re-bound to
/// the named participant) only once the agent has waited for the organizer as long as the
/// scenario's `organizer.failover_after_ms`, by its own clock: the world's word alone does
/// not move an agent that still hears its organizer.
#[derive(Debug, Clone)]
pub struct EpochFollower {
    after: Duration,
    epoch: u32,
    pending: Option<Announcement>,
    waiting_since: Option<Instant>,
}

impl EpochFollower {
    pub fn new(after: Duration) -> Self {
        Self {
            after,
            epoch: 0,
            pending: None,
            waiting_since: None,
        }
    }

    /// The epoch followed: 0 until a failover.
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// An announcement from the world: kept until the agent's own wait is long enough. Older
    /// epochs than the one followed or kept are dropped.
    pub fn hear(&mut self, a: Announcement) {
        let newest = self.pending.map_or(self.epoch, |p| p.epoch);
        if a.epoch > newest {
            self.pending = Some(a);
        }
    }

    /// Whether the agent waits for the organizer at `now` (a round is due and its messages
    /// are missing); the wait counts from the first moment it does.
    pub fn waiting(&mut self, now: Instant, waiting: bool) {
        if !waiting {
            self.waiting_since = None;
        } else if self.waiting_since.is_none() {
            self.waiting_since = Some(now);
        }
    }

    /// The announcement to act on at `now`, once: kept, and the agent's wait long enough.
    pub fn due(&mut self, now: Instant) -> Option<Announcement> {
        let a = self.pending?;
        let since = self.waiting_since?;
        if now < since + self.after {
            return None;
        }
        self.pending = None;
        self.epoch = a.epoch;
        Some(a)
    }

    /// When [`Self::due`] may next have something.
    pub fn poll_timeout(&self) -> Option<Instant> {
        self.pending.and(self.waiting_since.map(|s| s + self.after))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_announcement_survives_its_hello_and_nothing_else_is_one() {
        let a = Announcement {
            epoch: 2,
            pursuer: 7,
            participant: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 0xab, 0xff],
        };
        let h = a.to_hello();
        assert_eq!(h.node_name, "pursuer_7 0102030405060708090aabff");
        assert_eq!(Announcement::of(&h), Some(a));
        assert_eq!(a.sender().participant(), a.participant);
        let join = Hello {
            role: Hello::ROLE_ORGANIZER,
            id: 0,
            node_name: "/organizer".into(),
        };
        assert_eq!(Announcement::of(&join), None);
        assert!(!Announcement::claims_epoch(&join));
        let t0 = Instant::now();
        let mut f = EpochFollower::new(Duration::from_millis(100));
        f.hear(a);
        assert_eq!(f.due(t0), None, "not waiting");
        f.waiting(t0, true);
        f.waiting(t0 + Duration::from_millis(50), true);
        assert_eq!(f.poll_timeout(), Some(t0 + Duration::from_millis(100)));
        assert_eq!(f.due(t0 + Duration::from_millis(99)), None);
        assert_eq!(f.due(t0 + Duration::from_millis(100)), Some(a));
        assert_eq!((f.epoch(), f.due(t0 + Duration::from_secs(1))), (2, None));
        f.hear(Announcement { epoch: 1, ..a });
        assert_eq!(f.poll_timeout(), None, "an older epoch is dropped");
        for bad in [
            "pursuer_x 0102030405060708090aabff",
            "pursuer_1 01",
            "/organizer",
            "",
        ] {
            let h = Hello {
                role: Hello::ROLE_ORGANIZER,
                id: 1,
                node_name: bad.into(),
            };
            assert_eq!(Announcement::of(&h), None, "{bad}");
            assert!(Announcement::claims_epoch(&h));
        }
    }
}
