//! What every agent driver (organizer, pursuer, evader) does before and around its machine:
//! say hello until the world's first state arrives, and give up when the world is gone.
//!
//! The hello is repeated because DDS matched counts are not a reliable start signal (they
//! lag, and are wrong for nodes that share a participant), and with volatile durability a
//! late-matched reader misses what was sent before; a repeated hello gets through as soon as
//! the link exists, whenever that is.

use super::{Ending, Outbox, Timeouts, WorldWatch};
use pursuit_msgs::{Hello, Message};
use std::time::{Duration, Instant};

/// How often an agent says hello while waiting for the world.
pub const HELLO_PERIOD: Duration = Duration::from_millis(100);

#[derive(Debug, Clone)]
pub struct AgentLink {
    hello: Hello,
    /// When the next hello is due; `None` once the world has been seen.
    next_hello: Option<Instant>,
    watch: WorldWatch,
}

impl AgentLink {
    /// The first hello is due at once.
    pub fn new(hello: Hello, timeouts: Timeouts, now: Instant) -> Self {
        Self {
            hello,
            next_hello: Some(now),
            watch: WorldWatch::new(timeouts.join_timeout, timeouts.deadline, now),
        }
    }

    /// A world state arrived at `now`: the hellos stop and the silence clock restarts.
    pub fn saw_state(&mut self, now: Instant) {
        self.next_hello = None;
        self.watch.saw_state(now);
    }

    /// Says hello if one is due and gives up if the world has been silent too long.
    pub fn on_timeout(&mut self, now: Instant, out: &mut Outbox) {
        if let Some(due) = self.next_hello {
            if now >= due {
                out.publish(Message::Hello(self.hello.clone()));
                self.next_hello = Some(due.max(now - HELLO_PERIOD) + HELLO_PERIOD);
            }
        }
        if now >= self.watch.gives_up_at() {
            out.end(Ending::Failed(self.watch.reason()));
        }
    }

    /// The next hello or the moment of giving up, whichever is first.
    pub fn poll_timeout(&self) -> Instant {
        let give_up = self.watch.gives_up_at();
        self.next_hello.map_or(give_up, |h| h.min(give_up))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::Output;

    fn hellos(out: &mut Outbox) -> usize {
        let mut n = 0;
        while let Some(o) = out.pop() {
            n += usize::from(matches!(o, Output::Publish(Message::Hello(_))));
        }
        n
    }

    #[test]
    fn hello_every_period_until_the_first_state_then_the_silence_clock() {
        let t0 = Instant::now();
        let timeouts = Timeouts {
            deadline: Duration::from_millis(100),
            join_timeout: Duration::from_secs(5),
        };
        let mut link = AgentLink::new(Hello::default(), timeouts, t0);
        let mut out = Outbox::default();
        assert_eq!(link.poll_timeout(), t0);
        link.on_timeout(t0, &mut out);
        assert_eq!(hellos(&mut out), 1);
        assert_eq!(link.poll_timeout(), t0 + HELLO_PERIOD);
        link.on_timeout(t0 + HELLO_PERIOD, &mut out);
        assert_eq!(hellos(&mut out), 1);
        // A late wake-up sends one hello, not the missed ones.
        link.on_timeout(t0 + HELLO_PERIOD * 10, &mut out);
        assert_eq!(hellos(&mut out), 1);
        let seen = t0 + Duration::from_secs(1);
        link.saw_state(seen);
        assert_eq!(link.poll_timeout(), seen + Duration::from_secs(1));
        link.on_timeout(seen + Duration::from_secs(1), &mut out);
        assert!(matches!(out.pop(), Some(Output::Done(Ending::Failed(_)))));
    }
}
