//! Whom a node believes. Without DDS Security anyone on the domain can publish on any topic,
//! so every driver accepts a role's messages only from the DDS participant that spoke for the
//! role first (docs/PROTOCOL.md, "Who speaks for a role"), and only of its own run (the run
//! id every message but the hello carries). What it refuses is counted per reason and
//! publisher and logged at most once a second per pair ([`Rejections`]).
//!
//! A participant, not a writer, is what is bound: a role writes several topics (a pursuer its
//! hello, its moves and its responses), each through a writer of its own, and the hello a
//! role is bound at shows one of them only. The writers of one participant share its GUID
//! prefix (the first 12 bytes), which is what [`Sender::participant`] returns.

use super::{Level, Outbox, Sender};
use pursuit_msgs::{Hello, Message, Move, WorldState};
use std::collections::BTreeMap;
use std::fmt;
use std::time::{Duration, Instant};

/// The GUID prefix of a DDS participant, shared by all its writers.
pub type Participant = [u8; 12];

impl Sender {
    /// The participant the sender's writer belongs to.
    pub fn participant(&self) -> Participant {
        let mut p = [0u8; 12];
        p.copy_from_slice(&self.0[..12]);
        p
    }
}

/// A role of the run, as a message claims to speak for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Peer {
    World,
    Organizer,
    Pursuer(u32),
    Evader(u32),
}

impl Peer {
    /// The role a message speaks for: the world for states and results, the organizer for
    /// the coalition messages, the agent a move or a response names, the node a hello names.
    /// `None` for what names no role (a move or hello of an unknown role).
    pub fn of(message: &Message) -> Option<Peer> {
        match message {
            Message::WorldState(_) | Message::Result(_) | Message::Rejections(_) => {
                Some(Peer::World)
            }
            Message::Inquiry(_)
            | Message::Assignment(_)
            | Message::PayoffMap(_)
            | Message::Outcome(_) => Some(Peer::Organizer),
            Message::Response(r) => Some(Peer::Pursuer(r.pursuer_id)),
            Message::Move(m) => match m.role {
                Move::ROLE_PURSUER => Some(Peer::Pursuer(m.agent_id)),
                Move::ROLE_EVADER => Some(Peer::Evader(m.agent_id)),
                _ => None,
            },
            Message::Hello(h) => match h.role {
                Hello::ROLE_WORLD => Some(Peer::World),
                Hello::ROLE_ORGANIZER => Some(Peer::Organizer),
                Hello::ROLE_PURSUER => Some(Peer::Pursuer(h.id)),
                Hello::ROLE_EVADER => Some(Peer::Evader(h.id)),
                _ => None,
            },
        }
    }
}

impl Peer {
    /// The role a name shown by [`fmt::Display`] stands for.
    pub fn parse(name: &str) -> Option<Peer> {
        let id = |prefix: &str| name.strip_prefix(prefix).and_then(|n| n.parse().ok());
        match name {
            "world" => Some(Peer::World),
            "organizer" => Some(Peer::Organizer),
            _ => id("pursuer_")
                .map(Peer::Pursuer)
                .or_else(|| id("evader_").map(Peer::Evader)),
        }
    }
}

impl fmt::Display for Peer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Peer::World => f.write_str("world"),
            Peer::Organizer => f.write_str("organizer"),
            Peer::Pursuer(i) => write!(f, "pursuer_{i}"),
            Peer::Evader(i) => write!(f, "evader_{i}"),
        }
    }
}

/// Why a sample was refused; the key its count and its log lines go by.
pub mod reason {
    /// From a participant other than the one bound to the role it speaks for (or for a role
    /// no participant is bound to, where the node binds at the join only).
    pub const NOT_BOUND: &str = "not from the role's bound participant";
    /// Of another run (a stale transient-local sample, or a forged one).
    pub const OTHER_RUN: &str = "of another run";
    /// Before the world's first state, which binds the world and tells the run id.
    pub const BEFORE_WORLD: &str = "before the world's first state";
    /// A hello for a node that already joined, from another participant.
    pub const IMPOSTOR: &str = "hello for a node bound to another participant";
    /// A hello for a node the scenario does not have.
    pub const UNKNOWN_NODE: &str = "hello from a node the scenario does not have";
    /// An organizer epoch announced by anyone but the world (only the world names a new
    /// organizer; docs/PROTOCOL.md, "Organizer failover").
    pub const EPOCH_NOT_WORLDS: &str = "epoch announcement not from the world";
    /// Refused by the receiving machine or its checks.
    pub const INVALID: &str = "invalid";
    /// A sample that did not decode (malformed CDR): its publisher is not known, so these
    /// are counted under the unknown publisher, `Sender::default()`.
    pub const MALFORMED: &str = "malformed (not decodable)";
}

/// The least silence of the bound world before an agent believes another participant that
/// claims to be it, resumed from a checkpoint (docs/PROTOCOL.md, "A world that restarts");
/// twice the longest gap seen between the bound world's messages when that is longer (a
/// paced run is quiet between its ticks).
pub const WORLD_SILENCE_BEFORE_RESUME: Duration = Duration::from_secs(1);

/// What an agent's guard remembers of the bound world, to judge a world that resumes.
#[derive(Debug, Clone)]
struct WorldSeen {
    /// When the bound world was last heard, and the longest gap between two of its messages.
    heard: Instant,
    gap: Duration,
    /// The latest state it published (by episode and tick).
    state: WorldState,
}

/// Which participant speaks for which role, and the run believed.
#[derive(Debug, Clone)]
pub struct Guard {
    bound: BTreeMap<Peer, Participant>,
    run: Option<u32>,
    /// Whether roles are bound at their first message (the agents, trust on first use) or
    /// only through [`Guard::bind`] (the world, at the hellos).
    learns: bool,
    /// An agent's record of the bound world.
    world: Option<WorldSeen>,
    /// Set when the world's role has just moved to a resumed world: (tick, participant).
    resumed: Option<(u64, Participant)>,
}

impl Guard {
    /// The world's guard: the run is its own, the roles are bound at their hellos.
    pub fn for_world(run: u32) -> Self {
        Self {
            bound: BTreeMap::new(),
            run: Some(run),
            learns: false,
            world: None,
            resumed: None,
        }
    }

    /// An agent's guard: the world is bound at the first state the agent sees (one that is
    /// not final), which tells the run id; any other role at its first message of that run.
    pub fn for_agent() -> Self {
        Self {
            bound: BTreeMap::new(),
            run: None,
            learns: true,
            world: None,
            resumed: None,
        }
    }

    /// The run believed, once known.
    pub fn run(&self) -> Option<u32> {
        self.run
    }

    /// The participant bound to `peer`.
    pub fn bound(&self, peer: Peer) -> Option<Participant> {
        self.bound.get(&peer).copied()
    }

    /// Binds `peer` to `from`'s participant unless it is bound already; returns whether
    /// `from` now speaks for it.
    pub fn bind(&mut self, peer: Peer, from: Sender) -> bool {
        *self.bound.entry(peer).or_insert(from.participant()) == from.participant()
    }

    /// Moves `peer` to a new participant (the role changed hands; a later failover's new
    /// epoch re-binds the organizer through this).
    pub fn rebind(&mut self, peer: Peer, from: Sender) {
        self.bound.insert(peer, from.participant());
    }

    /// Every role bound, and to whom.
    pub fn bindings(&self) -> impl Iterator<Item = (Peer, Participant)> + '_ {
        self.bound.iter().map(|(p, q)| (*p, *q))
    }

    /// Binds `peer` to participant `p` (a world resumed from a checkpoint restores who spoke
    /// for whom).
    pub fn restore(&mut self, peer: Peer, p: Participant) {
        self.bound.insert(peer, p);
    }

    /// Once, after the world's role moved to a resumed world: its first state's tick and its
    /// participant.
    pub fn take_resumed(&mut self) -> Option<(u64, Participant)> {
        self.resumed.take()
    }

    /// Whether `message` from `from`, received at `now`, is to be believed; on the way, binds
    /// what a first use binds. A hello passes (the world binds roles at their hellos itself).
    pub fn admit(
        &mut self,
        now: Instant,
        message: &Message,
        from: Sender,
    ) -> Result<(), &'static str> {
        if matches!(message, Message::Hello(_)) {
            return Ok(());
        }
        let Some(peer) = Peer::of(message) else {
            // A move of an unknown role: no participant speaks for it.
            return Err(reason::NOT_BOUND);
        };
        match self.bound(peer) {
            Some(p) if p == from.participant() => {}
            Some(_) if peer == Peer::World && self.resumes(now, message) => {
                self.rebind(Peer::World, from);
                self.resumed = Some((message.number(), from.participant()));
            }
            Some(_) => return Err(reason::NOT_BOUND),
            None if !self.learns => return Err(reason::NOT_BOUND),
            None => match message {
                // Any tick: under loss an agent may first see a later state than tick 0 (the
                // world moves on at the deadline without it).
                Message::WorldState(s) if !s.finished => {
                    self.rebind(Peer::World, from);
                    self.run = Some(s.run_id);
                }
                _ if self.run.is_none() || peer == Peer::World => return Err(reason::BEFORE_WORLD),
                _ if message.run() != self.run => return Err(reason::OTHER_RUN),
                _ => self.rebind(peer, from),
            },
        }
        if message.run() != self.run {
            return Err(reason::OTHER_RUN);
        }
        if peer == Peer::World && self.learns {
            self.heard_world(now, message);
        }
        Ok(())
    }

    /// Notes a message of the bound world: when, and its latest state.
    fn heard_world(&mut self, now: Instant, message: &Message) {
        let state = match message {
            Message::WorldState(s) => Some(s),
            _ => None,
        };
        match &mut self.world {
            None => {
                if let Some(s) = state {
                    self.world = Some(WorldSeen {
                        heard: now,
                        gap: Duration::ZERO,
                        state: s.clone(),
                    });
                }
            }
            Some(w) => {
                w.gap = w.gap.max(now.saturating_duration_since(w.heard));
                w.heard = now;
                if let Some(s) =
                    state.filter(|s| (s.episode, s.tick) > (w.state.episode, w.state.tick))
                {
                    w.state = s.clone();
                }
            }
        }
    }

    /// Whether a state from a participant other than the bound world's is the bound world
    /// resumed from its checkpoint: the bound world has been silent past the deadline
    /// ([`WORLD_SILENCE_BEFORE_RESUME`], or twice its longest gap), the state is of the run
    /// believed and continues the trajectory this agent saw — the same state again, or the
    /// next tick of the same episode with every agent at most one cell on and every capture
    /// kept, or the first state of the next episode after a final one.
    fn resumes(&self, now: Instant, message: &Message) -> bool {
        let (Message::WorldState(s), Some(w)) = (message, &self.world) else {
            return false;
        };
        let silence = WORLD_SILENCE_BEFORE_RESUME.max(w.gap * 2);
        if now < w.heard + silence || Some(s.run_id) != self.run {
            return false;
        }
        continues(&w.state, s)
    }
}

/// Whether `next` can follow `last` in one world's trajectory (see `Guard::resumes`).
fn continues(last: &WorldState, next: &WorldState) -> bool {
    let same_grid = last.width == next.width
        && last.height == next.height
        && last.pursuers.len() == next.pursuers.len()
        && last.evaders.len() == next.evaders.len();
    if next.episode == last.episode + 1 {
        return last.finished && next.tick == 0 && !next.finished;
    }
    if next.episode != last.episode || !same_grid {
        return false;
    }
    let step = |a: pursuit_msgs::GridCell, b: pursuit_msgs::GridCell| {
        (i64::from(a.x) - i64::from(b.x)).abs() + (i64::from(a.y) - i64::from(b.y)).abs()
    };
    if next.tick == last.tick {
        return next.pursuers == last.pursuers
            && next.evaders == last.evaders
            && next.finished == last.finished;
    }
    if next.tick != last.tick + 1 || last.finished {
        return false;
    }
    let pursuers = last
        .pursuers
        .iter()
        .zip(&next.pursuers)
        .all(|(a, b)| a.id == b.id && step(a.cell, b.cell) <= 1);
    let evaders = last.evaders.iter().zip(&next.evaders).all(|(a, b)| {
        let kept = if a.captured {
            b.captured && b.captured_tick == a.captured_tick && b.cell == a.cell
        } else {
            !b.captured || b.captured_tick == next.tick
        };
        a.id == b.id && a.difficulty == b.difficulty && kept && step(a.cell, b.cell) <= 1
    });
    pursuers && evaders
}

impl Guard {
    /// An agent's screening of every received message: [`Guard::admit`], counting and
    /// logging a refusal in `out`; once the run is known, what `out` publishes carries it.
    /// Returns whether the message is to be handled.
    pub fn screen(
        &mut self,
        now: Instant,
        message: &Message,
        from: Sender,
        out: &mut Outbox,
    ) -> bool {
        if let Err(why) = self.admit(now, message, from) {
            out.reject(now, why, from, || describe(message, why));
            return false;
        }
        if let Some((tick, p)) = self.take_resumed() {
            out.log(
                Level::Warn,
                format!(
                    "the world resumed at tick {tick} on participant {}: re-bound after its \
                     silence",
                    hex::encode(p)
                ),
            );
        }
        if let Some(run) = self.run {
            out.set_run(run);
        }
        true
    }
}

/// How often one (reason, publisher) pair may write a log line.
pub const REJECTION_LOG_PERIOD: Duration = Duration::from_secs(1);

#[derive(Debug, Clone)]
struct Tally {
    count: u64,
    /// When the pair last wrote a line, and how many it has not shown since.
    logged: Instant,
    unshown: u64,
}

/// Refused samples, counted per reason and publisher.
#[derive(Debug, Clone, Default)]
pub struct Rejections {
    tallies: BTreeMap<(&'static str, Sender), Tally>,
    total: u64,
}

impl Rejections {
    /// Counts one refusal for reason `why`; returns the line to log (`what()`, the publisher,
    /// and how many lines were left out since the last), or `None` when the pair has written
    /// one within the last [`REJECTION_LOG_PERIOD`].
    pub fn count(
        &mut self,
        now: Instant,
        why: &'static str,
        from: Sender,
        what: impl FnOnce() -> String,
    ) -> Option<String> {
        self.total += 1;
        let line = |unshown: u64| {
            let more = match unshown {
                0 => String::new(),
                n => format!("; {n} more like it not shown"),
            };
            format!("{} (publisher {from}){more}", what())
        };
        match self.tallies.get_mut(&(why, from)) {
            None => {
                self.tallies.insert(
                    (why, from),
                    Tally {
                        count: 1,
                        logged: now,
                        unshown: 0,
                    },
                );
                Some(line(0))
            }
            Some(t) => {
                t.count += 1;
                if now >= t.logged + REJECTION_LOG_PERIOD {
                    t.logged = now;
                    Some(line(std::mem::take(&mut t.unshown)))
                } else {
                    t.unshown += 1;
                    None
                }
            }
        }
    }

    pub fn total(&self) -> u64 {
        self.total
    }

    /// Every (reason, publisher, count), in a stable order.
    pub fn entries(&self) -> impl Iterator<Item = (&'static str, Sender, u64)> + '_ {
        self.tallies.iter().map(|((r, s), t)| (*r, *s, t.count))
    }

    /// The totals line for the end of a run, if anything was refused.
    pub fn summary(&self) -> Option<String> {
        if self.total == 0 {
            return None;
        }
        let mut by_reason: BTreeMap<&str, (u64, usize)> = BTreeMap::new();
        for (r, _, n) in self.entries() {
            let e = by_reason.entry(r).or_default();
            e.0 += n;
            e.1 += 1;
        }
        let parts: Vec<String> = by_reason
            .iter()
            .map(|(r, (n, senders))| format!("{n} {r} (from {senders} publishers)"))
            .collect();
        Some(format!(
            "rejected samples: {} in all: {}",
            self.total,
            parts.join(", ")
        ))
    }
}

impl Outbox {
    /// Counts a refused sample and logs it, rate-limited per reason and publisher.
    pub fn reject(
        &mut self,
        now: Instant,
        why: &'static str,
        from: Sender,
        what: impl FnOnce() -> String,
    ) {
        if let Some(line) = self.rejections.count(now, why, from, what) {
            // What comes before the world's first state is what a lossy start produces as
            // well (an inquiry overtaking the state): worth a line, not a warning.
            let level = if why == reason::BEFORE_WORLD {
                Level::Info
            } else {
                Level::Warn
            };
            self.log(level, line);
        }
    }

    /// What has been refused so far.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }
}

/// The log line of a sample on `topic` that did not decode.
pub fn describe_malformed(topic: &str, error: &str) -> String {
    format!(
        "a sample on {topic} rejected: {} ({error})",
        reason::MALFORMED
    )
}

/// The log line of a message refused for `why`: its kind, number and the role it claims to
/// speak for.
pub fn describe(message: &Message, why: &str) -> String {
    let who = Peer::of(message).map_or_else(|| "no known role".to_string(), |p| p.to_string());
    format!(
        "{} {} for {who} rejected: {why}",
        message.kind(),
        message.number()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{CoalitionInquiry, EpisodeResult, WorldState};

    fn at(n: u64, entity: u8) -> Sender {
        let mut s = Sender::numbered(n);
        s.0[15] = entity;
        s
    }

    #[test]
    fn an_agent_binds_the_world_at_the_first_state_then_the_organizer_at_its_first_message() {
        let t0 = Instant::now();
        let mut g = Guard::for_agent();
        let world = at(1, 1);
        let organizer = at(2, 1);
        let stranger = at(9, 1);
        let result = Message::Result(EpisodeResult::default());
        assert_eq!(g.admit(t0, &result, world), Err(reason::BEFORE_WORLD));
        let mut late = WorldState {
            tick: 5,
            run_id: 7,
            finished: true,
            ..WorldState::default()
        };
        assert_eq!(
            g.admit(t0, &Message::WorldState(late.clone()), stranger),
            Err(reason::BEFORE_WORLD),
            "a final state binds nothing"
        );
        late.finished = false;
        let first = Message::WorldState(WorldState {
            run_id: 7,
            ..WorldState::default()
        });
        assert_eq!(g.admit(t0, &first, world), Ok(()));
        assert_eq!(g.run(), Some(7));
        late.run_id = 7;
        // Another writer of the world's participant.
        assert_eq!(
            g.admit(t0, &Message::WorldState(late.clone()), at(1, 2)),
            Ok(())
        );
        assert_eq!(
            g.admit(t0, &Message::WorldState(late), stranger),
            Err(reason::NOT_BOUND)
        );
        assert_eq!(g.admit(t0, &result, world), Err(reason::OTHER_RUN));
        let q = |run| {
            Message::Inquiry(CoalitionInquiry {
                run_id: run,
                ..CoalitionInquiry::default()
            })
        };
        assert_eq!(g.admit(t0, &q(8), organizer), Err(reason::OTHER_RUN));
        assert_eq!(g.admit(t0, &q(7), organizer), Ok(()));
        assert_eq!(g.admit(t0, &q(7), stranger), Err(reason::NOT_BOUND));
    }

    #[test]
    fn a_resumed_world_is_believed_after_the_silence_of_the_same_run_and_trajectory() {
        use pursuit_msgs::{AgentPose, GridCell};
        let t0 = Instant::now();
        let mut g = Guard::for_agent();
        let (world, resumed) = (at(1, 1), at(3, 1));
        let state = |run, tick, x| {
            Message::WorldState(WorldState {
                run_id: run,
                tick,
                width: 5,
                height: 5,
                pursuers: vec![AgentPose {
                    id: 0,
                    cell: GridCell { x, y: 0 },
                }],
                ..WorldState::default()
            })
        };
        assert_eq!(g.admit(t0, &state(7, 4, 1), world), Ok(()));
        let soon = t0 + WORLD_SILENCE_BEFORE_RESUME / 2;
        assert_eq!(
            g.admit(soon, &state(7, 4, 1), resumed),
            Err(reason::NOT_BOUND)
        );
        let later = t0 + WORLD_SILENCE_BEFORE_RESUME;
        for (run, tick, x, what) in [
            (8, 4, 1, "another run"),
            (7, 4, 3, "the same tick elsewhere"),
            (7, 3, 1, "an earlier tick"),
            (7, 6, 1, "a tick skipped"),
            (7, 5, 3, "two cells in a tick"),
        ] {
            assert_eq!(
                g.admit(later, &state(run, tick, x), resumed),
                Err(reason::NOT_BOUND),
                "{what}"
            );
        }
        assert_eq!(g.admit(later, &state(7, 5, 2), resumed), Ok(()));
        assert_eq!(g.take_resumed(), Some((5, resumed.participant())));
        assert_eq!(
            g.admit(later, &state(7, 5, 2), world),
            Err(reason::NOT_BOUND),
            "the world that went silent speaks for it no more"
        );
    }

    #[test]
    fn the_world_binds_nothing_by_itself() {
        let t0 = Instant::now();
        let mut g = Guard::for_world(3);
        let m = Message::Move(Move {
            run_id: 3,
            ..Move::default()
        });
        assert_eq!(g.admit(t0, &m, at(4, 0)), Err(reason::NOT_BOUND));
        assert!(g.bind(Peer::Pursuer(0), at(4, 0)));
        assert!(!g.bind(Peer::Pursuer(0), at(5, 0)), "bound already");
        assert_eq!(g.admit(t0, &m, at(4, 3)), Ok(()));
        assert_eq!(
            g.admit(t0, &m.clone().in_run(4), at(4, 3)),
            Err(reason::OTHER_RUN)
        );
    }

    #[test]
    fn one_line_per_reason_and_publisher_and_second() {
        let t0 = Instant::now();
        let mut r = Rejections::default();
        let a = at(1, 0);
        let b = at(2, 0);
        let what = || "move 3".to_string();
        assert!(r.count(t0, reason::NOT_BOUND, a, what).is_some());
        assert!(r.count(t0, reason::NOT_BOUND, b, what).is_some());
        assert!(r.count(t0, reason::OTHER_RUN, a, what).is_some());
        for _ in 0..1000 {
            assert!(r.count(t0, reason::NOT_BOUND, a, what).is_none());
        }
        let line = r
            .count(t0 + REJECTION_LOG_PERIOD, reason::NOT_BOUND, a, what)
            .expect("a second later");
        assert!(line.contains("1000 more"), "{line}");
        assert_eq!(r.total(), 1004);
        let summary = r.summary().unwrap();
        assert!(summary.contains("1003 not from"), "{summary}");
    }
}
