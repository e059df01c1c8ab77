//! What every agent driver (organizer, pursuer, evader) does before and around its machine:
//! say hello until the world's first state arrives, follow the run from episode to episode,
//! and give up when the world is gone. [`AgentDriver`] is the whole driver of an agent whose
//! protocol is its machine's answers to what arrives (the pursuers and the evaders): the role
//! supplies an [`Agent`], the shell the rest.
//!
//! The hello is repeated because DDS matched counts are not a reliable start signal (they
//! lag, and are wrong for nodes that share a participant), and with volatile durability a
//! late-matched reader misses what was sent before; a repeated hello gets through as soon as
//! the link exists, whenever that is.

use super::{
    reason, Admit, Announcement, Driver, Ending, Endpoint, Episodes, EpochFollower, Guard, Level,
    Outbox, Output, Peer, Sender, Timeouts, WorldWatch,
};
use crate::plan::RunPlan;
use crate::Scenario;
use pursuit_msgs::{Hello, Message, WorldState};
use std::time::{Duration, Instant};

/// How often an agent says hello while waiting for the world.
pub const HELLO_PERIOD: Duration = Duration::from_millis(100);

#[derive(Debug, Clone)]
pub struct AgentLink {
    hello: Hello,
    /// When the next hello is due; `None` once the world has been seen.
    next_hello: Option<Instant>,
    watch: WorldWatch,
    episodes: Episodes,
}

/// What a received message means for the agent's episode.
#[derive(Debug)]
pub enum Entry {
    /// It belongs to the current episode (or to the whole run).
    Current,
    /// It belongs to an episode that is over: dropped.
    Stale,
    /// It opens a later episode: the machine starts afresh on this scenario, then handles it.
    Next(Box<Scenario>),
}

impl AgentLink {
    /// The first hello is due at once; the run is `plan`'s episodes, from the first.
    pub fn new(hello: Hello, plan: RunPlan, timeouts: Timeouts, now: Instant) -> Self {
        Self {
            hello,
            next_hello: Some(now),
            watch: WorldWatch::new(timeouts.join_timeout, timeouts.deadline, now),
            episodes: Episodes::new(plan),
        }
    }

    /// The first episode's scenario, which the machine starts on.
    pub fn scenario(&self) -> Scenario {
        self.episodes.scenario()
    }

    /// Says no hello: for a driver that stands by (an organizer for failover), which is no
    /// node the world waits for.
    pub fn stay_quiet(&mut self) {
        self.next_hello = None;
    }

    /// Whether the current episode is the run's last: only its end ends the driver.
    pub fn is_last(&self) -> bool {
        self.episodes.is_last()
    }

    /// Sorts a received message by its episode; on a later episode's, moves there (what is
    /// published from now on carries it).
    pub fn enter(&mut self, m: &Message, out: &mut Outbox) -> Entry {
        match self.episodes.admit(m) {
            Admit::Current => Entry::Current,
            Admit::Other => Entry::Stale,
            Admit::Next(k) => {
                let scenario = self.episodes.start(k);
                out.set_episode(k);
                out.log(
                    Level::Debug,
                    format!(
                        "episode {} of {}: {}, seed {}",
                        k + 1,
                        self.episodes.plan().len(),
                        scenario.organizer.case,
                        scenario.seed
                    ),
                );
                Entry::Next(Box::new(scenario))
            }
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

/// One kind of agent behind [`AgentDriver`]: how its machine starts and what it does with the
/// messages of the current episode.
pub trait Agent: Sized {
    /// The hello's role (`Hello::ROLE_*`).
    const ROLE: u8;
    /// The node's base name before its id: `pursuer`, `evader`.
    const KIND: &'static str;
    /// What it reads and writes; the same for every agent of the kind.
    const ENDPOINTS: &'static [Endpoint];

    /// What the host (the node process, the in-process engine) hands every agent of the kind
    /// it runs, kept by the driver for each episode's machine: the pursuers' shared memos
    /// (`pursuer::MemoStore`); `()` for an agent that shares nothing.
    type Host: Clone;

    /// A fresh machine for an episode of `scenario`.
    fn start(scenario: &Scenario, id: u32, host: &Self::Host) -> Self;

    /// A world state of the current episode from `from`: the machine validates it and queues
    /// its answers (a refusal goes to [`Outbox::reject`]). Returns whether the state fits the
    /// scenario (only such a state may end the episode).
    fn on_state(
        &mut self,
        now: Instant,
        state: &WorldState,
        from: Sender,
        out: &mut Outbox,
    ) -> bool;

    /// Any other message of the current episode but the result.
    fn on_message(&mut self, now: Instant, message: &Message, from: Sender, out: &mut Outbox);

    /// Whether the agent reads the organizer's messages; with failover on it then follows the
    /// world's epoch announcements (docs/PROTOCOL.md, "Organizer failover").
    const FOLLOWS_ORGANIZER: bool = false;

    /// Whether the agent waits for the organizer now: a round is due and what it needs of
    /// the organizer is missing.
    fn awaits_organizer(&self) -> bool {
        false
    }

    /// The log line of the run's last episode ending on its final state `state`.
    fn finished_line(&self, state: &WorldState) -> String {
        format!("episode finished at tick {}", state.tick)
    }
}

/// The driver of an [`Agent`]: the hello, the watch on the world, whom to believe (the
/// [`Guard`]), the run's episodes (a fresh machine for each), the final state or the result
/// that ends it.
pub struct AgentDriver<A: Agent> {
    agent: A,
    host: A::Host,
    id: u32,
    name: String,
    link: AgentLink,
    guard: Guard,
    out: Outbox,
    endpoints: Vec<Endpoint>,
    /// Organizer failover, for an agent that follows the organizer in a scenario with it.
    epochs: Option<EpochFollower>,
}

impl<A: Agent> AgentDriver<A> {
    /// Agent `id` of the run `plan`; `node_name` is the fully qualified name the hello
    /// carries; `host` what its host shares with it ([`Agent::Host`]).
    pub fn new(
        plan: RunPlan,
        id: u32,
        timeouts: Timeouts,
        node_name: &str,
        now: Instant,
        host: A::Host,
    ) -> Self {
        let hello = Hello {
            role: A::ROLE,
            id,
            node_name: node_name.to_string(),
        };
        let link = AgentLink::new(hello, plan, timeouts, now);
        let scenario = link.scenario();
        let epochs = A::FOLLOWS_ORGANIZER
            .then(|| scenario.organizer.failover_after())
            .flatten()
            .map(EpochFollower::new);
        let mut endpoints = A::ENDPOINTS.to_vec();
        if epochs.is_some() {
            // The world's epoch announcements.
            endpoints.push(Endpoint::read(&pursuit_msgs::topics::HELLO, 0));
        }
        Self {
            agent: A::start(&scenario, id, &host),
            host,
            id,
            name: format!("{}_{id}", A::KIND),
            link,
            guard: Guard::for_agent(),
            out: Outbox::default(),
            endpoints,
            epochs,
        }
    }

    /// The organizer epoch the agent follows (0 without a failover).
    pub fn epoch(&self) -> u32 {
        self.epochs.as_ref().map_or(0, EpochFollower::epoch)
    }

    /// A hello: the join's hellos of other nodes mean nothing to an agent; an epoch
    /// announcement is believed from the world's participant only.
    fn on_hello(&mut self, now: Instant, h: &Hello, from: Sender) {
        let Some(epochs) = &mut self.epochs else {
            return;
        };
        if !Announcement::claims_epoch(h) {
            return;
        }
        if self.guard.bound(Peer::World) != Some(from.participant()) {
            self.out.reject(now, reason::EPOCH_NOT_WORLDS, from, || {
                Announcement::refusal(h)
            });
            return;
        }
        match Announcement::of(h) {
            Some(a) => epochs.hear(a),
            None => self.out.reject(now, reason::INVALID, from, || {
                format!("malformed epoch announcement `{}` rejected", h.node_name)
            }),
        }
    }

    /// Acts on a kept announcement once the agent has itself waited for the organizer long
    /// enough: the organizer's role moves to the announced participant.
    fn follow_epochs(&mut self, now: Instant) {
        let Some(epochs) = &mut self.epochs else {
            return;
        };
        epochs.waiting(now, self.agent.awaits_organizer());
        if let Some(a) = epochs.due(now) {
            self.guard.rebind(Peer::Organizer, a.sender());
            self.out.log(
                Level::Info,
                format!(
                    "epoch {}: the organizer's role is pursuer_{}'s now (participant {})",
                    a.epoch,
                    a.pursuer,
                    a.sender().to_string().get(..24).unwrap_or_default()
                ),
            );
        }
    }

    pub fn agent(&self) -> &A {
        &self.agent
    }

    fn on_state(&mut self, now: Instant, state: &WorldState, from: Sender) {
        self.out.stamp("state", state.tick, now);
        self.link.saw_state(now);
        // The machine validates first: only a state that fits the scenario may end the
        // episode.
        let valid = self.agent.on_state(now, state, from, &mut self.out);
        if state.finished && valid && self.link.is_last() {
            self.out.log(Level::Info, self.agent.finished_line(state));
            self.out.end(Ending::Finished);
        }
    }
}

impl<A: Agent> Driver for AgentDriver<A> {
    fn name(&self) -> &str {
        &self.name
    }

    fn endpoints(&self) -> &[Endpoint] {
        &self.endpoints
    }

    fn handle(&mut self, now: Instant, message: &Message, from: Sender) {
        if self.out.is_done() {
            return;
        }
        if let Message::Hello(h) = message {
            self.on_hello(now, h, from);
            self.follow_epochs(now);
            return;
        }
        self.handle_screened(now, message, from);
        if !self.out.is_done() {
            self.follow_epochs(now);
        }
    }

    fn handle_timeout(&mut self, now: Instant) {
        if !self.out.is_done() {
            self.link.on_timeout(now, &mut self.out);
            self.follow_epochs(now);
        }
    }

    fn poll_output(&mut self) -> Option<Output> {
        self.out.pop()
    }

    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str) {
        let why = super::reason::MALFORMED;
        self.out.reject(now, why, Sender::default(), || {
            super::describe_malformed(topic, error)
        });
    }

    fn poll_timeout(&self) -> Option<Instant> {
        if self.out.is_done() {
            return None;
        }
        let t = self.link.poll_timeout();
        let epoch = self.epochs.as_ref().and_then(EpochFollower::poll_timeout);
        Some(epoch.map_or(t, |e| e.min(t)))
    }
}

impl<A: Agent> AgentDriver<A> {
    fn handle_screened(&mut self, now: Instant, message: &Message, from: Sender) {
        if !self.guard.screen(now, message, from, &mut self.out) {
            return;
        }
        match self.link.enter(message, &mut self.out) {
            Entry::Stale => return,
            Entry::Next(scenario) => self.agent = A::start(&scenario, self.id, &self.host),
            Entry::Current => {}
        }
        match message {
            Message::WorldState(state) => self.on_state(now, state, from),
            Message::Result(_) => {
                if self.link.is_last() {
                    self.out.log(Level::Info, "episode result received");
                    self.out.end(Ending::Finished);
                }
            }
            m => self.agent.on_message(now, m, from, &mut self.out),
        }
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
        let plan = RunPlan::single(Scenario::paper());
        let mut link = AgentLink::new(Hello::default(), plan, timeouts, t0);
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

    #[test]
    fn a_later_episode_restarts_the_agent_and_marks_what_it_publishes() {
        use crate::Case;
        use pursuit_msgs::{Move, WorldState};
        let t0 = Instant::now();
        let plan = RunPlan::new(Scenario::paper(), vec![Case::Agr, Case::Agrmf], 2).unwrap();
        let mut link = AgentLink::new(Hello::default(), plan, Timeouts::DEFAULT, t0);
        let mut out = Outbox::default();
        let state = |k| Message::WorldState(WorldState::default()).in_episode(k);
        assert!(matches!(link.enter(&state(0), &mut out), Entry::Current));
        let Entry::Next(s) = link.enter(&state(3), &mut out) else {
            panic!("episode 3 is later");
        };
        assert_eq!(
            (s.organizer.case, s.seed),
            (Case::Agrmf, Scenario::paper().seed + 1)
        );
        assert!(link.is_last());
        assert!(matches!(link.enter(&state(2), &mut out), Entry::Stale));
        out.publish(Message::Move(Move::default()));
        let published = std::iter::from_fn(|| out.pop()).find_map(|o| match o {
            Output::Publish(m) => Some(m),
            _ => None,
        });
        assert_eq!(published.and_then(|m| m.episode()), Some(3));
    }
}
