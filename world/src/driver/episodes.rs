//! Which episode of the run a node is in, and what a received message's episode means to it.
//! Every message but the hello carries its episode; a node acts only on its own episode's,
//! drops older ones (the repeats and late answers of an episode that ended), and moves to a
//! later episode on its first message — the world starts the next episode by publishing its
//! first state, so no other signal is needed.

use crate::plan::RunPlan;
use crate::Scenario;
use pursuit_msgs::Message;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// This episode's, or the run's (a hello).
    Current,
    /// An episode that is over (or, past the plan's end, one that never is).
    Other,
    /// A later episode of the plan: the node moves to it before handling the message.
    Next(u32),
}

#[derive(Debug, Clone)]
pub struct Episodes {
    plan: RunPlan,
    current: u32,
}

impl Episodes {
    pub fn new(plan: RunPlan) -> Self {
        Self { plan, current: 0 }
    }

    pub fn current(&self) -> u32 {
        self.current
    }

    pub fn plan(&self) -> &RunPlan {
        &self.plan
    }

    /// The scenario of the current episode.
    pub fn scenario(&self) -> Scenario {
        self.plan.scenario(self.current)
    }

    pub fn is_last(&self) -> bool {
        self.plan.is_last(self.current)
    }

    pub fn admit(&self, m: &Message) -> Admit {
        self.admit_episode(m.episode())
    }

    /// [`admit`](Self::admit) for a message's episode alone (`None`: a hello), for a reader
    /// that holds the typed message rather than a [`Message`].
    pub fn admit_episode(&self, episode: Option<u32>) -> Admit {
        match episode {
            None => Admit::Current,
            Some(e) if e == self.current => Admit::Current,
            Some(e) if e > self.current && e < self.plan.len() => Admit::Next(e),
            Some(_) => Admit::Other,
        }
    }

    /// Moves to episode `k` and returns its scenario.
    pub fn start(&mut self, k: u32) -> Scenario {
        self.current = k;
        self.scenario()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Case;
    use pursuit_msgs::{Hello, WorldState};

    #[test]
    fn own_episode_later_ones_and_the_rest() {
        let plan = RunPlan::new(Scenario::paper(), vec![Case::Agr, Case::Agrmf], 2).unwrap();
        let mut e = Episodes::new(plan);
        let state = |k| Message::WorldState(WorldState::default()).in_episode(k);
        assert_eq!(e.admit(&state(0)), Admit::Current);
        assert_eq!(e.admit(&Message::Hello(Hello::default())), Admit::Current);
        assert_eq!(e.admit(&state(2)), Admit::Next(2));
        assert_eq!(e.admit(&state(4)), Admit::Other, "past the plan");
        let s = e.start(2);
        assert_eq!((s.organizer.case, e.current()), (Case::Agrmf, 2));
        assert_eq!(e.admit(&state(1)), Admit::Other, "over");
        assert!(!e.is_last());
        e.start(3);
        assert!(e.is_last());
    }
}
