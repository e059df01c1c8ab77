//! When to re-send (the world's repeated states, the organizer's repeated rounds). A lost
//! sample under reliable QoS can stall a tick for up to a second (the writer repairs it on its
//! next heartbeat), so the node that waits re-publishes after about
//! twice the normal round trip. Waits that are long for a good reason (a coalition round being
//! computed) should not turn into a flood of repeats, so the gap doubles up to a cap.

use std::time::{Duration, Instant};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Backoff {
    first: Duration,
    max: Duration,
    gap: Duration,
    due: Instant,
}

impl Backoff {
    /// The first re-send is due `first` after `now`; `max` is raised to `first` if smaller.
    pub fn new(first: Duration, max: Duration, now: Instant) -> Self {
        let first = first.max(Duration::from_millis(1));
        Self {
            first,
            max: max.max(first),
            gap: first,
            due: now + first,
        }
    }

    /// When the next re-send is due.
    pub fn due(&self) -> Instant {
        self.due
    }

    pub fn is_due(&self, now: Instant) -> bool {
        now >= self.due
    }

    /// Records a re-send at `now`: the next one is due after twice the last gap (capped).
    pub fn fired(&mut self, now: Instant) {
        self.gap = (self.gap * 2).min(self.max);
        self.due = now + self.gap;
    }

    /// Starts over for a new wait beginning at `now`.
    pub fn reset(&mut self, now: Instant) {
        self.gap = self.first;
        self.due = now + self.first;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_up_to_the_cap_and_resets() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut b = Backoff::new(ms(10), ms(50), t0);
        assert_eq!(b.due(), t0 + ms(10));
        assert!(!b.is_due(t0));
        assert!(b.is_due(t0 + ms(10)));
        let mut gaps = Vec::new();
        let mut now = b.due();
        for _ in 0..5 {
            b.fired(now);
            gaps.push(b.due() - now);
            now = b.due();
        }
        assert_eq!(gaps, [ms(20), ms(40), ms(50), ms(50), ms(50)]);
        b.reset(now);
        assert_eq!(b.due(), now + ms(10));
    }

    #[test]
    fn degenerate_settings_are_made_usable() {
        let t0 = Instant::now();
        let b = Backoff::new(Duration::ZERO, Duration::ZERO, t0);
        assert_eq!(b.due(), t0 + Duration::from_millis(1));
    }
}
