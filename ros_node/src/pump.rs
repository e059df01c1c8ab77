//! The DDS pump: moves messages between DDS and any set of role drivers (`world::driver`)
//! hosted in this process, each on its own ROS 2 node. It creates every driver's endpoints
//! from the topic table, waits (bounded) until their DDS links are matched, then runs one
//! event loop: a received sample goes to its driver's `handle`, the earliest of the drivers'
//! timeouts wakes the loop for `handle_timeout`, and after each call the driver's outputs are
//! carried out — published on its node's writers, logged, traced or stamped — until every
//! driver is done. The protocol lives in the drivers; this is only plumbing, the same for the
//! world, the organizer, a pursuer, an evader, or many of them in one process.

use crate::cli::Exit;
use crate::links::{links_limit, settle, Links};
use crate::node::{NodeError, RosNode};
use crate::startup::StartupWatch;
use crate::stats::{unix_ns, Stamps};
use futures::stream::{BoxStream, SelectAll, StreamExt};
use pursuit_msgs::topics::{self, Topic};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello, InquiryResponse,
    Message, Move, PayoffMap, RejectionCounts, RosMessage, WorldState,
};
use ros2_client::{MessageInfo, Node, Publisher, ReadError, Subscription};
use ros_std_msgs::builtin_interfaces::Time;
use ros_std_msgs::rosgraph_msgs::Clock as SimClock;
use std::future::Future;
use std::io::Write;
use std::pin::Pin;
use std::time::{Duration, Instant};
use tokio::time::sleep_until;
use world::driver::{Direction, Driver, Ending, Level, Output, Report, Sender, Stamp, StampClock};

/// One driver on its node.
pub struct Hosted {
    pub node: RosNode,
    pub driver: Box<dyn Driver>,
}

/// What the pump leaves behind: each driver's ending, in the order they were hosted, and the
/// world's report of every episode that ended, in order.
pub struct Pumped {
    pub endings: Vec<(String, Ending)>,
    pub reports: Vec<Report>,
}

/// The typed DDS endpoints for every message of the topic table, one enum variant per type.
macro_rules! endpoints {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        enum Writer {
            $($variant(Publisher<$ty>),)*
        }

        enum Reader {
            $($variant(Subscription<$ty>),)*
        }

        impl Writer {
            fn create(node: &mut RosNode, topic: &'static Topic) -> Result<Self, NodeError> {
                $(if topic.type_name == <$ty as RosMessage>::TYPE_NAME {
                    return Ok(Writer::$variant(node.publisher(topic)?));
                })*
                Err(NodeError::Dds(format!("no message type {}", topic.type_name)))
            }

            fn publish(&self, m: Message) -> Result<(), String> {
                match (self, m) {
                    $((Writer::$variant(p), Message::$variant(m)) => {
                        p.publish(m).map_err(|e| e.to_string())
                    })*
                    (_, m) => Err(format!("a {} is not this writer's type", m.kind())),
                }
            }

            fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, topic: &Topic, n: usize) {
                match self {
                    $(Writer::$variant(p) => {
                        links.writer(node, topic, p, n);
                    })*
                }
            }
        }

        impl Reader {
            fn create(node: &mut RosNode, topic: &'static Topic) -> Result<Self, NodeError> {
                $(if topic.type_name == <$ty as RosMessage>::TYPE_NAME {
                    return Ok(Reader::$variant(node.subscription(topic)?));
                })*
                Err(NodeError::Dds(format!("no message type {}", topic.type_name)))
            }

            fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, topic: &Topic, n: usize) {
                match self {
                    $(Reader::$variant(s) => {
                        links.reader(node, topic, s, n);
                    })*
                }
            }

            /// The samples, tagged with the hosted driver they are for.
            fn stream(&self, to: usize, topic: &'static str) -> BoxStream<'_, Received> {
                match self {
                    $(Reader::$variant(s) => s
                        .async_stream()
                        .map(move |r| Received {
                            to,
                            topic,
                            sample: r.map(|(m, info)| (Message::$variant(m), info)),
                        })
                        .boxed(),)*
                }
            }
        }
    };
}

pursuit_msgs::with_every_message!(endpoints);

struct Received {
    to: usize,
    topic: &'static str,
    sample: Result<(Message, MessageInfo), ReadError>,
}

/// One hosted driver's writers, by topic name, and what it has come to.
struct Slot {
    name: String,
    writers: Vec<(&'static str, Writer)>,
    /// `/clock`, for a driver that writes the sim time (not a message of the table).
    clock: Option<Publisher<SimClock>>,
    ending: Option<Ending>,
}

/// Wall-clock nanoseconds of an `Instant`, from one pair of readings taken at the start.
struct Clock {
    instant: Instant,
    unix_ns: u64,
}

impl Clock {
    fn now() -> Self {
        Self {
            instant: Instant::now(),
            unix_ns: unix_ns(),
        }
    }

    fn unix_ns(&self, at: Instant) -> u64 {
        match at.checked_duration_since(self.instant) {
            Some(d) => self.unix_ns + d.as_nanos() as u64,
            None => self
                .unix_ns
                .saturating_sub((self.instant - at).as_nanos() as u64),
        }
    }
}

/// The clock the world's states are stamped by: the sim time with `use_sim_time`, else the
/// node's clock, wall time, given to the driver as one reading of the wall clock and the
/// monotonic one taken together (the driver itself reads neither).
pub fn stamp_clock(use_sim_time: bool) -> StampClock {
    if use_sim_time {
        return StampClock::Sim;
    }
    let at = Clock::now();
    StampClock::Wall {
        at: at.instant,
        unix: Duration::from_nanos(at.unix_ns),
    }
}

/// Writes one checkpoint output: a new journal (atomically) or a tick's record (appended),
/// fsynced either way.
pub type CheckpointWriter<'w> =
    &'w mut dyn FnMut(&world::driver::checkpoint::Persist) -> std::io::Result<()>;

/// Where the world's files go: its JSONL trace, and its checkpoints (each `Output::Checkpoint`
/// is handed to `checkpoint`, which writes it and fsyncs it, after the trace is flushed: the
/// trace file then holds at least the lines the checkpoint counts).
#[derive(Default)]
pub struct Files<'w> {
    pub trace: Option<&'w mut dyn Write>,
    pub checkpoint: Option<CheckpointWriter<'w>>,
}

/// Where the outputs that are not messages go.
pub struct Sinks<'a, 'w> {
    pub stamps: &'a mut Stamps,
    /// The world's JSONL trace and checkpoints.
    pub files: Files<'w>,
    /// How long the links may take to match before the drivers start anyway.
    pub join_timeout: Duration,
    /// How long the writers stay after every driver has ended, for reliable delivery of the
    /// last samples and for late readers of transient-local ones (the world's result).
    pub linger: Duration,
    /// A driver held until a file appears (see [`Hold`]).
    pub hold: Option<Hold<'a>>,
    /// The process's start-up watch, ended once every endpoint is made (a stall in making
    /// them is one of RustDDS's, docs/UPSTREAM.md, and the watch turns it into an exit).
    pub startup: &'a StartupWatch,
    /// The node whose spinner counts the participant's DDS matches, when it is not the hosted
    /// one (see `Launch::start_nodes_spinning`): the recorder's, in a world process that hosts
    /// it.
    pub counter: Option<&'a Node>,
}

/// Holds one hosted driver (the world's, which starts the episode) until `released` says so,
/// at most the links' limit: it gets no samples and no timeouts meanwhile, and what arrives
/// for it waits, in order, for the release. The other hosted drivers run, so the agents of an
/// all-in-one process say their hellos. A recorder says so once it listens to every writer
/// and has heard every hello — a recorder of its own writes a file (run_scenario.sh
/// --record, `world --hold-until`), one hosted in the world's process sets a flag
/// (`world --record`) — so the bag misses nothing of the episode, whichever process hosts
/// which node. After the limit the driver starts anyway, with a warning.
#[derive(Clone, Copy)]
pub struct Hold<'a> {
    /// Whether the driver may start.
    pub released: &'a dyn Fn() -> bool,
    /// What it waits for, for the log (`/tmp/x to appear`, `the recorder's matches`).
    pub what: &'a str,
    /// Its index among the hosted drivers.
    pub driver: usize,
}

/// A whole node process: a tokio runtime, the nodes `(built-in name, parameters)` on one DDS
/// participant (a composed process when there are several), a driver on each (`driver_of`
/// gets the node's index and the node), and [`serve`]. `files` receives the drivers' trace
/// lines and checkpoints, `hold` holds one of them (see [`Hold`]), `linger` is left for reliable delivery at
/// the end.
pub fn host(
    launch: &crate::Launch,
    common: &crate::Common,
    nodes: &[(String, crate::ParamTable)],
    driver_of: &dyn Fn(usize, &RosNode) -> Box<dyn Driver>,
    files: Files<'_>,
    hold: Option<Hold<'_>>,
    linger: Duration,
) -> Result<Pumped, Exit> {
    let rt = crate::runtime()?;
    rt.block_on(async {
        let nodes = launch.start_nodes(nodes).await?;
        let hosted = nodes
            .into_iter()
            .enumerate()
            .map(|(i, node)| Hosted {
                driver: driver_of(i, &node),
                node,
            })
            .collect();
        serve(hosted, common, files, hold, linger, launch.startup(), None).await
    })
}

/// Runs `hosted` with the stamps and links of `common` (see [`run`]), writes the stamps, and
/// takes the nodes out of the ROS graph. `linger` is left for reliable delivery of the last
/// samples (the world's result) before the nodes go. `startup` is the process's start-up
/// watch, ended once the endpoints are made; `counter` is the node whose spinner counts the
/// participant's matches, when it is none of the hosted ones.
pub async fn serve(
    mut hosted: Vec<Hosted>,
    common: &crate::Common,
    files: Files<'_>,
    hold: Option<Hold<'_>>,
    linger: Duration,
    startup: &StartupWatch,
    counter: Option<&Node>,
) -> Result<Pumped, Exit> {
    let mut stamps = Stamps::new(common.stats.clone());
    let terminated = crate::terminated();
    tokio::pin!(terminated);
    let sinks = Sinks {
        stamps: &mut stamps,
        files,
        join_timeout: common.join_timeout,
        linger,
        hold,
        startup,
        counter,
    };
    let pumped = run(&mut hosted, sinks, terminated.as_mut()).await;
    if let Err(e) = stamps.write() {
        tracing::warn!("stats not written: {e}");
    }
    for h in hosted {
        h.node.shutdown().await;
    }
    pumped
}

impl Pumped {
    /// The first failure among the endings, as the process's exit.
    pub fn failure(&self) -> Option<Exit> {
        self.endings.iter().find_map(|(name, e)| match e {
            Ending::Failed(why) if self.endings.len() == 1 => Some(Exit::failure(why.clone())),
            Ending::Failed(why) => Some(Exit::failure(format!("{name}: {why}"))),
            _ => None,
        })
    }
}

/// Runs `hosted` until every driver is done or `terminated` resolves (then the exit is
/// quiet with its status). A trace that cannot be written fails the run.
pub async fn run<F: Future<Output = u8>>(
    hosted: &mut [Hosted],
    sinks: Sinks<'_, '_>,
    mut terminated: Pin<&mut F>,
) -> Result<Pumped, Exit> {
    let fail = |e: NodeError| Exit::failure(e.to_string());
    let mut readers: Vec<Vec<(&'static Topic, usize, Reader)>> = Vec::new();
    let mut slots: Vec<Slot> = Vec::new();
    for (i, h) in hosted.iter_mut().enumerate() {
        if i > 0 {
            // RustDDS's discovery must keep up with the new endpoints (Launch::start_nodes).
            tokio::time::sleep(crate::launch::NODE_PACING).await;
        }
        let mut rs = Vec::new();
        let mut ws = Vec::new();
        let mut clock = None;
        for e in h.driver.endpoints().to_vec() {
            if e.topic.name == topics::CLOCK.name {
                clock = Some(h.node.publisher::<SimClock>(e.topic).map_err(fail)?);
                continue;
            }
            match e.direction {
                Direction::Read => rs.push((
                    e.topic,
                    e.peers,
                    Reader::create(&mut h.node, e.topic).map_err(fail)?,
                )),
                Direction::Write => ws.push((
                    e.topic.name,
                    e.peers,
                    Writer::create(&mut h.node, e.topic).map_err(fail)?,
                )),
            }
        }
        readers.push(rs);
        slots.push(Slot {
            name: h.driver.name().to_string(),
            writers: ws.into_iter().map(|(n, _, w)| (n, w)).collect(),
            clock,
            ending: None,
        });
    }
    sinks.startup.up();
    // The links of the hosted node, matched before its driver starts (bounded: the protocol's
    // re-sends cover a link that is late). A process hosting several nodes on one participant
    // does not wait: ros2-client counts no matches for the endpoints of such nodes (they stay
    // at 0 while samples flow), and its links are waited for from the other end anyway — by
    // the world (states to every agent, moves from every agent) and the organizer (the round's
    // topics to and from every pursuer), each alone on its participant in every layout but
    // all-in-one, where nothing is remote. Peers hosted in the same process never count.
    if hosted.len() == 1 {
        let local = |i: usize, topic: &Topic, facing: Direction| {
            hosted
                .iter()
                .enumerate()
                .filter(|(j, h)| {
                    *j != i
                        && h.driver
                            .endpoints()
                            .iter()
                            .any(|e| e.topic.name == topic.name && e.direction == facing)
                })
                .count()
        };
        let mut links = Links::new();
        for (i, h) in hosted.iter().enumerate() {
            let node = sinks.counter.unwrap_or(h.node.node());
            for (topic, peers, r) in &readers[i] {
                let remote = peers.saturating_sub(local(i, topic, Direction::Write));
                if remote > 0 {
                    r.link(&mut links, node, topic, remote);
                }
            }
            for e in h.driver.endpoints() {
                // A held process is held for a listener of every writer (a recorder): each
                // writer waits for its reader too, so nothing sent after the hold misses it.
                let listener = usize::from(sinks.hold.is_some());
                let remote = e.peers.saturating_sub(local(i, e.topic, Direction::Read)) + listener;
                if e.direction == Direction::Write && remote > 0 {
                    if let Some((_, w)) = slots[i].writers.iter().find(|(n, _)| *n == e.topic.name)
                    {
                        w.link(&mut links, node, e.topic, remote);
                    }
                }
            }
        }
        let who = slots[0].name.clone();
        settle(
            &mut links,
            links_limit(sinks.join_timeout),
            terminated.as_mut(),
            &who,
        )
        .await?;
    }
    let mut held = sinks.hold.map(|h| Held {
        hold: h,
        since: Instant::now(),
        until: Instant::now() + links_limit(sinks.join_timeout),
        look_at: Instant::now(),
        waiting: Vec::new(),
    });
    let clock = Clock::now();
    let Sinks {
        stamps,
        mut files,
        linger,
        ..
    } = sinks;
    stamps.name_nodes(slots.iter().map(|s| s.name.clone()).collect());
    stamps.mark("links", 0);
    let mut incoming: SelectAll<BoxStream<'_, Received>> = SelectAll::new();
    for (i, rs) in readers.iter().enumerate() {
        for (topic, _, r) in rs {
            incoming.push(r.stream(i, topic.name));
        }
    }
    let prefix = hosted.len() > 1;
    let mut reports = Vec::new();
    let mut out = Carry {
        slots: &mut slots,
        reports: &mut reports,
        stamps,
        files: &mut files,
        clock: &clock,
        prefix,
    };
    let far = || Instant::now() + Duration::from_secs(3600);
    loop {
        if out.slots.iter().all(|s| s.ending.is_some()) {
            break;
        }
        // Looked at on a fixed beat, not on a timer made afresh each turn: samples for the
        // held driver (the hellos of 43 nodes) arrive more often than the beat.
        let now = Instant::now();
        if held.as_ref().is_some_and(|h| now >= h.look_at) {
            let mut h = held.take().expect("a driver is held");
            if h.released(now, &out.slots[h.hold.driver].name) {
                let i = h.hold.driver;
                // What came meanwhile, in the order it came.
                for (m, from) in h.waiting {
                    if out.slots[i].ending.is_none() {
                        hosted[i].driver.handle(now, &m, from);
                        out.drain(i, hosted[i].driver.as_mut())?;
                    }
                }
                continue;
            }
            h.look_at = now + HOLD_POLL;
            held = Some(h);
        }
        let held_driver = held.as_ref().map(|h| h.hold.driver);
        let mut next = hosted
            .iter()
            .zip(out.slots.iter())
            .enumerate()
            .filter(|(i, (_, s))| s.ending.is_none() && Some(*i) != held_driver)
            .filter_map(|(_, (h, _))| h.driver.poll_timeout())
            .min()
            .unwrap_or_else(far);
        if let Some(h) = &held {
            next = next.min(h.look_at);
        }
        tokio::select! {
            code = &mut terminated => {
                tracing::warn!("stopped by signal before the episode ended");
                return Err(Exit::quiet(code));
            }
            Some(r) = incoming.next() => {
                let i = r.to;
                if out.slots[i].ending.is_some() {
                    continue;
                }
                match r.sample {
                    Ok((m, info)) => {
                        let from = Sender(info.publisher_gid().to_bytes16());
                        match held.as_mut() {
                            Some(h) if h.hold.driver == i => {
                                h.waiting.push((m, from));
                                continue;
                            }
                            _ => hosted[i].driver.handle(Instant::now(), &m, from),
                        }
                    }
                    // Malformed CDR (from a raw DDS peer, say): counted and logged by the
                    // driver like any refused sample, at most a line a second.
                    Err(e @ (ReadError::Deserialization { .. } | ReadError::Malformed)) => {
                        hosted[i].driver.reject_malformed(Instant::now(), r.topic, &e.to_string())
                    }
                    Err(e) => tracing::warn!("{}: sample not read: {e}", out.slots[i].name),
                }
                out.drain(i, hosted[i].driver.as_mut())?;
            }
            _ = sleep_until(next.into()) => {
                let now = Instant::now();
                for (i, h) in hosted.iter_mut().enumerate() {
                    if Some(i) != held_driver
                        && out.slots[i].ending.is_none()
                        && h.driver.poll_timeout().is_some_and(|t| t <= now)
                    {
                        h.driver.handle_timeout(now);
                        out.drain(i, h.driver.as_mut())?;
                    }
                }
            }
        }
    }
    // The writers (in `slots`) live until the end of this function: lingering any later
    // would leave a late reader of the result nothing.
    if !linger.is_zero() {
        tokio::select! {
            code = &mut terminated => return Err(Exit::quiet(code)),
            _ = tokio::time::sleep(linger) => {}
        }
    }
    Ok(Pumped {
        endings: slots
            .into_iter()
            .map(|s| (s.name, s.ending.unwrap_or(Ending::Finished)))
            .collect(),
        reports,
    })
}

/// How often a held driver's file is looked for.
const HOLD_POLL: Duration = Duration::from_millis(20);

/// A driver held (see [`Hold`]) and the samples that came for it meanwhile.
struct Held<'a> {
    hold: Hold<'a>,
    since: Instant,
    until: Instant,
    /// When the file is looked for next.
    look_at: Instant,
    waiting: Vec<(Message, Sender)>,
}

impl Held<'_> {
    /// Whether the hold ends now (it is released, or its time is up); says so in the log.
    fn released(&self, now: Instant, who: &str) -> bool {
        let what = self.hold.what;
        if (self.hold.released)() {
            tracing::info!(
                "{who}: held {:.0} ms waiting for {what}",
                (now - self.since).as_secs_f64() * 1e3,
            );
            true
        } else if now >= self.until {
            tracing::warn!(
                "{who}: waited {:.0} s for {what}; starting anyway",
                (self.until - self.since).as_secs_f64()
            );
            true
        } else {
            false
        }
    }
}

/// Carries out a driver's outputs.
struct Carry<'s, 'w> {
    slots: &'s mut [Slot],
    reports: &'s mut Vec<Report>,
    stamps: &'s mut Stamps,
    files: &'s mut Files<'w>,
    clock: &'s Clock,
    /// Whether log lines name their node (several nodes share the process's log).
    prefix: bool,
}

impl Carry<'_, '_> {
    fn drain(&mut self, i: usize, driver: &mut dyn Driver) -> Result<(), Exit> {
        while let Some(o) = driver.poll_output() {
            let slot = &mut self.slots[i];
            match o {
                Output::Publish(m) => {
                    let name = m.topic().name;
                    let kind = m.kind();
                    match slot.writers.iter().find(|(n, _)| *n == name) {
                        Some((_, w)) => {
                            if let Err(e) = w.publish(m) {
                                tracing::warn!("{}: {kind} not published: {e}", slot.name);
                            }
                        }
                        None => {
                            tracing::warn!("{}: has no writer on {name}; {kind} dropped", slot.name)
                        }
                    }
                }
                Output::Log(level, text) => {
                    let who = if self.prefix { slot.name.as_str() } else { "" };
                    let sep = if self.prefix { ": " } else { "" };
                    match level {
                        Level::Debug => tracing::debug!("{who}{sep}{text}"),
                        Level::Info => tracing::info!("{who}{sep}{text}"),
                        Level::Warn => tracing::warn!("{who}{sep}{text}"),
                    }
                }
                Output::Trace(line) => {
                    if let Some(w) = self.files.trace.as_deref_mut() {
                        writeln!(w, "{line}")
                            .map_err(|e| Exit::failure(format!("writing the trace: {e}")))?;
                    }
                }
                Output::Checkpoint(persist) => {
                    if let Some(write) = self.files.checkpoint.as_deref_mut() {
                        if let Some(w) = self.files.trace.as_deref_mut() {
                            w.flush()
                                .map_err(|e| Exit::failure(format!("writing the trace: {e}")))?;
                        }
                        write(&persist)
                            .map_err(|e| Exit::failure(format!("writing the checkpoint: {e}")))?;
                    }
                }
                Output::Stamp(Stamp { event, n, of, at }) => {
                    self.stamps
                        .record_of(i as u16, event, n, of, self.clock.unix_ns(at));
                }
                Output::Report(report) => self.reports.push(*report),
                Output::Clock(sim) => {
                    // The process's own clock with use_sim_time: the world is the source.
                    crate::logging::set_sim_time(u64::try_from(sim.as_nanos()).unwrap_or(u64::MAX));
                    if let Some(p) = &slot.clock {
                        let clock = SimClock {
                            clock: Time::from_nanos(sim.as_nanos()),
                        };
                        if let Err(e) = p.publish(clock) {
                            tracing::warn!("{}: /clock not published: {e}", slot.name);
                        }
                    }
                }
                Output::Done(ending) => slot.ending = Some(ending),
            }
        }
        Ok(())
    }
}
