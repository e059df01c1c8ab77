//! The timed protocol around each role's machine, without I/O: a driver owns what happens
//! between the machine and the network — the join handshake, the lockstep's waits, re-sends
//! and their backoff, deadlines, the final repeats and the result — and is driven from
//! outside with the time as an input, like quinn-proto's `Connection` or str0m's `Rtc`:
//!
//! - [`Driver::handle`] gives it a received message and the time it arrived;
//! - [`Driver::handle_timeout`] tells it that the time [`Driver::poll_timeout`] asked for has
//!   come;
//! - [`Driver::poll_output`] hands out what it wants done: a message to publish, a log line,
//!   a trace line, a timing stamp, or its end.
//!
//! Nothing in here reads a clock, a socket or a global. A pump moves messages between drivers
//! and the network: `ros_node::pump` over DDS, `experiments::network` in memory on a virtual
//! clock (where loss, delay, duplication and reordering are seeded and the tests of the timed
//! protocol run in milliseconds).

mod agent;
mod backoff;
pub mod checkpoint;
mod episodes;
mod failover;
mod trust;
mod watch;
mod world;

pub use agent::{Agent, AgentDriver, AgentLink, Entry, HELLO_PERIOD};
pub use backoff::Backoff;
pub use episodes::{Admit, Episodes};
pub use failover::{Announcement, EpochFollower};
pub use trust::{
    describe, describe_malformed, reason, Guard, Participant, Peer, Rejections,
    REJECTION_LOG_PERIOD, WORLD_SILENCE_BEFORE_RESUME,
};
pub use watch::WorldWatch;
pub use world::{StampClock, WorldConfig, WorldDriver};

use crate::result::{EpisodeResult, Timing};
use pursuit_msgs::topics::Topic;
use pursuit_msgs::Message;
use std::fmt;
use std::time::{Duration, Instant};

/// One role's protocol, driven from outside (see the module docs).
pub trait Driver {
    /// The node's base name, e.g. `pursuer_3`.
    fn name(&self) -> &str;
    /// The topics it reads and writes, with how many peers each link has when everyone is
    /// up (the pump creates the endpoints and may wait for those matches before starting).
    fn endpoints(&self) -> &[Endpoint];
    /// A message received at `now` from `from`.
    fn handle(&mut self, now: Instant, message: &Message, from: Sender);
    /// The time asked for by [`Driver::poll_timeout`] has come (calling it early or twice is
    /// harmless: a driver acts on what is due at `now`).
    fn handle_timeout(&mut self, now: Instant);
    /// The next thing to do, until `None`.
    fn poll_output(&mut self) -> Option<Output>;
    /// When the driver next needs [`Driver::handle_timeout`]; `None` once it is done.
    fn poll_timeout(&self) -> Option<Instant>;
    /// A sample on `topic` received at `now` that did not decode (`error`): counted and
    /// logged, rate-limited, as a rejection for [`reason::MALFORMED`] (the pump knows no
    /// publisher for it).
    fn reject_malformed(&mut self, now: Instant, topic: &str, error: &str);
}

/// Which way an endpoint faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Read,
    Write,
}

/// A topic a driver reads or writes, and the number of peers at the other end once everyone
/// has joined (0: do not wait for matches, as for the hello repeated until it gets through).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoint {
    pub topic: &'static Topic,
    pub direction: Direction,
    pub peers: usize,
}

impl Endpoint {
    pub const fn read(topic: &'static Topic, peers: usize) -> Self {
        Self {
            topic,
            direction: Direction::Read,
            peers,
        }
    }

    pub const fn write(topic: &'static Topic, peers: usize) -> Self {
        Self {
            topic,
            direction: Direction::Write,
            peers,
        }
    }
}

/// Who published a received sample: the DDS writer's GUID over DDS, the sending driver's
/// index in memory. Only compared and shown, never interpreted.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Sender(pub [u8; 16]);

impl Sender {
    /// The sender numbered `n` (the in-memory pump's senders): participant `n`, as every
    /// driver there is a participant of its own.
    pub fn numbered(n: u64) -> Self {
        let mut b = [0u8; 16];
        b[..8].copy_from_slice(&n.to_be_bytes());
        Self(b)
    }
}

impl fmt::Display for Sender {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for Sender {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Sender({self})")
    }
}

/// How much a log line matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Debug,
    Info,
    Warn,
}

/// What a driver wants done.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Publish on the message's topic.
    Publish(Message),
    /// A log line.
    Log(Level, String),
    /// A line of the world's JSONL trace (docs/TRACE.md), header first.
    Trace(serde_json::Value),
    /// A timing stamp for the nodes' `--stats` timelines.
    Stamp(Stamp),
    /// The world's report of an episode of the run that ended (one per episode).
    Report(Box<Report>),
    /// The world's checkpoint, before the state of the tick it holds goes out: a new
    /// journal or one tick's record (`checkpoint::Persist`), which the node writes and
    /// fsyncs before it carries out anything after it.
    Checkpoint(checkpoint::Persist),
    /// The sim time reached, for `/clock` (the world, with each new state: its tick × the
    /// sim step, counted over the whole run).
    Clock(Duration),
    /// The driver is done; nothing follows.
    Done(Ending),
}

/// `event` happened `at` for tick or round `n` (and, for per-sender or per-group events, of
/// `of`). The pump turns `at` into wall-clock time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    pub event: &'static str,
    pub n: u64,
    pub of: Option<u64>,
    pub at: Instant,
}

/// How a driver ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// The run's last episode ended (the world published its result; an agent saw its final
    /// state or its result).
    Finished,
    /// It gave up; the one-line reason.
    Failed(String),
}

/// What the world reports at the end of an episode: its result and how the run went.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Which episode of the run.
    pub episode: u32,
    pub result: EpisodeResult,
    pub timing: Timing,
}

/// The times every node shares: the world's per-tick deadline and the join timeout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timeouts {
    /// How long the world waits for a tick's moves before the silent agents stay in place.
    pub deadline: Duration,
    /// How long the world waits for every hello, and an agent for the first state.
    pub join_timeout: Duration,
}

impl Timeouts {
    /// The nodes' defaults: a 2 s deadline and a 60 s join timeout.
    pub const DEFAULT: Timeouts = Timeouts {
        deadline: Duration::from_millis(2000),
        join_timeout: Duration::from_secs(60),
    };
}

impl Default for Timeouts {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The outputs a driver has queued, and its end once reached: the part every driver shares.
#[derive(Debug, Default)]
pub struct Outbox {
    out: std::collections::VecDeque<Output>,
    done: bool,
    /// The episode every published message is marked with.
    episode: u32,
    /// The run every published message is marked with.
    run: u32,
    /// What the driver refused (see `Outbox::reject`).
    rejections: Rejections,
}

impl Outbox {
    /// Queues `m`, marked as belonging to the current episode (the machines build their
    /// messages without knowing the run they are in).
    pub fn publish(&mut self, m: Message) {
        self.out
            .push_back(Output::Publish(m.in_episode(self.episode).in_run(self.run)));
    }

    /// Marks what is published from now on as belonging to run `run`.
    pub fn set_run(&mut self, run: u32) {
        self.run = run;
    }

    /// Marks what is published from now on as belonging to `episode`.
    pub fn set_episode(&mut self, episode: u32) {
        self.episode = episode;
    }

    pub fn log(&mut self, level: Level, text: impl Into<String>) {
        self.out.push_back(Output::Log(level, text.into()));
    }

    pub fn stamp(&mut self, event: &'static str, n: u64, at: Instant) {
        self.stamp_of(event, n, None, at);
    }

    pub fn stamp_of(&mut self, event: &'static str, n: u64, of: Option<u64>, at: Instant) {
        self.out
            .push_back(Output::Stamp(Stamp { event, n, of, at }));
    }

    pub fn push(&mut self, o: Output) {
        self.out.push_back(o);
    }

    /// The driver's end, after the totals of what it refused.
    pub fn end(&mut self, ending: Ending) {
        if !self.done {
            if let Some(totals) = self.rejections.summary() {
                self.log(Level::Info, totals);
            }
            self.done = true;
            self.out.push_back(Output::Done(ending));
        }
    }

    pub fn is_done(&self) -> bool {
        self.done
    }

    pub fn pop(&mut self) -> Option<Output> {
        self.out.pop_front()
    }
}
