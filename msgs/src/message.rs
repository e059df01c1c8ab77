//! Any message of the topic table, as one value: what the role drivers take in and give out,
//! and what a pump (over DDS or in memory) carries between them. Each variant belongs to one
//! topic of [`crate::topics`], so a message knows where it is published.

use crate::topics::{self, Topic};
use crate::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello, InquiryResponse,
    Move, PayoffMap, RejectionCounts, WorldState,
};

/// Calls `$m!` with every message of the protocol as `Variant(Type)`, so that code needing one
/// arm per message type (the [`Message`] enum, the DDS pump's typed endpoints) takes the list
/// from here; the types must be in scope where it is called.
#[macro_export]
macro_rules! with_every_message {
    ($m:ident) => {
        $m!(
            Hello(Hello),
            WorldState(WorldState),
            Move(Move),
            Inquiry(CoalitionInquiry),
            Response(InquiryResponse),
            Assignment(CoalitionAssignment),
            PayoffMap(PayoffMap),
            Outcome(CoalitionOutcome),
            Result(EpisodeResult),
            Rejections(RejectionCounts),
        );
    };
}

macro_rules! message_enum {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// One message of the protocol, tagged by its topic.
        #[derive(Debug, Clone, PartialEq)]
        #[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
        pub enum Message {
            $($variant($ty),)*
        }
    };
}

with_every_message!(message_enum);

/// `$f` of the message's fields (`$m` bound to them), for every variant but the hello.
macro_rules! marks {
    ($self:expr, $m:ident => $f:expr) => {
        match $self {
            Message::Hello(_) => None,
            Message::WorldState($m) => Some($f),
            Message::Move($m) => Some($f),
            Message::Inquiry($m) => Some($f),
            Message::Response($m) => Some($f),
            Message::Assignment($m) => Some($f),
            Message::PayoffMap($m) => Some($f),
            Message::Outcome($m) => Some($f),
            Message::Result($m) => Some($f),
            Message::Rejections($m) => Some($f),
        }
    };
}

impl Message {
    /// The topic this message is published on.
    pub fn topic(&self) -> &'static Topic {
        match self {
            Message::Hello(_) => &topics::HELLO,
            Message::WorldState(_) => &topics::WORLD_STATE,
            Message::Move(_) => &topics::MOVES,
            Message::Inquiry(_) => &topics::INQUIRY,
            Message::Response(_) => &topics::RESPONSE,
            Message::Assignment(_) => &topics::ASSIGNMENT,
            Message::PayoffMap(_) => &topics::PAYOFF_MAP,
            Message::Outcome(_) => &topics::OUTCOME,
            Message::Result(_) => &topics::RESULT,
            Message::Rejections(_) => &topics::REJECTIONS,
        }
    }

    /// The tick or round the message belongs to (every message but a hello carries one; a
    /// result belongs to its last tick). Names events in the nodes' timing stamps.
    pub fn number(&self) -> u64 {
        match self {
            Message::Hello(h) => u64::from(h.id),
            Message::WorldState(s) => s.tick,
            Message::Move(m) => m.tick,
            Message::Inquiry(q) => u64::from(q.round),
            Message::Response(r) => u64::from(r.round),
            Message::Assignment(a) => u64::from(a.round),
            Message::PayoffMap(m) => u64::from(m.round),
            Message::Outcome(o) => u64::from(o.round),
            Message::Result(r) => r.iterations,
            Message::Rejections(r) => r.total,
        }
    }

    /// The episode of the run it belongs to; `None` for a hello, which belongs to the run.
    pub fn episode(&self) -> Option<u32> {
        self.mark().map(|(episode, _)| *episode)
    }

    /// The run it belongs to; `None` for a hello, which is sent before the run id is known.
    pub fn run(&self) -> Option<u32> {
        self.mark().map(|(_, run)| *run)
    }

    /// The message, marked as belonging to `episode` (a hello is left as it is).
    pub fn in_episode(mut self, episode: u32) -> Self {
        if let Some((e, _)) = self.mark_mut() {
            *e = episode;
        }
        self
    }

    /// The message, marked as belonging to run `run` (a hello is left as it is).
    pub fn in_run(mut self, run: u32) -> Self {
        if let Some((_, r)) = self.mark_mut() {
            *r = run;
        }
        self
    }

    /// The episode and run fields every message but the hello carries.
    fn mark(&self) -> Option<(&u32, &u32)> {
        marks!(self, m => (&m.episode, &m.run_id))
    }

    fn mark_mut(&mut self) -> Option<(&mut u32, &mut u32)> {
        marks!(self, m => (&mut m.episode, &mut m.run_id))
    }

    /// A short name of the kind, for logs and stamps: `state`, `move`, `inquiry`, ...
    pub fn kind(&self) -> &'static str {
        kind_of(self.topic())
    }
}

/// The short name of a topic's messages (see [`Message::kind`]).
pub fn kind_of(topic: &Topic) -> &'static str {
    match topic.type_name {
        "Hello" => "hello",
        "WorldState" => "state",
        "Move" => "move",
        "CoalitionInquiry" => "inquiry",
        "InquiryResponse" => "response",
        "CoalitionAssignment" => "assignment",
        "PayoffMap" => "map",
        "CoalitionOutcome" => "outcome",
        "EpisodeResult" => "result",
        "RejectionCounts" => "rejections",
        _ => "other",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_episode_is_carried_by_every_message_but_the_hello() {
        let m = Message::Move(Move::default()).in_episode(7);
        assert_eq!(m.episode(), Some(7));
        let h = Message::Hello(Hello::default()).in_episode(7);
        assert_eq!(h.episode(), None);
        assert_eq!(m.in_run(9).run(), Some(9));
        assert_eq!(h.in_run(9).run(), None);
    }

    #[test]
    fn every_topic_has_a_kind() {
        for t in topics::ALL {
            assert_ne!(kind_of(t), "other", "{}", t.name);
        }
    }
}
