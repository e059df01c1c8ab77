//! How long an agent node waits for the world. Before the first state it allows the join
//! timeout (the world waits for everyone's hello first); afterwards the world is never quiet
//! for long while it lives (it re-publishes a state whose moves are late, up to its cap), so a
//! silence of ten per-tick deadlines means it is gone. A peer killed with SIGKILL is never
//! reported by the DDS graph, hence this clock of the agent's own.

use std::time::{Duration, Instant};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorldWatch {
    join_timeout: Duration,
    silence: Duration,
    last_state: Option<Instant>,
    started: Instant,
}

impl WorldWatch {
    pub fn new(join_timeout: Duration, deadline: Duration, now: Instant) -> Self {
        Self {
            join_timeout,
            silence: deadline * 10,
            last_state: None,
            started: now,
        }
    }

    pub fn saw_state(&mut self, now: Instant) {
        self.last_state = Some(now);
    }

    pub fn has_started(&self) -> bool {
        self.last_state.is_some()
    }

    /// When the agent gives up if nothing arrives.
    pub fn gives_up_at(&self) -> Instant {
        match self.last_state {
            None => self.started + self.join_timeout,
            Some(t) => t + self.silence,
        }
    }

    /// The one-line reason for giving up.
    pub fn reason(&self) -> String {
        match self.last_state {
            None => format!(
                "no world state within {:.0} s (join timeout); is the world running in this \
                 ROS domain and namespace?",
                self.join_timeout.as_secs_f64()
            ),
            Some(_) => format!(
                "the world has been silent for {:.1} s; giving up",
                self.silence.as_secs_f64()
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn join_timeout_first_then_silence() {
        let t0 = Instant::now();
        let s = Duration::from_secs;
        let mut w = WorldWatch::new(s(60), Duration::from_millis(2000), t0);
        assert_eq!(w.gives_up_at(), t0 + s(60));
        assert!(w.reason().contains("join timeout"));
        w.saw_state(t0 + s(5));
        assert!(w.has_started());
        assert_eq!(w.gives_up_at(), t0 + s(25));
        assert!(w.reason().contains("silent for 20.0 s"));
    }
}
