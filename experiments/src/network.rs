//! The in-memory pump: any set of role drivers (`world::driver`) exchanging their messages on
//! a virtual clock, the way the DDS pump (`ros_node::pump`) exchanges them over the network.
//! Time only moves when nothing is left to do at the current instant: it jumps to the next
//! delivery or the next timer a driver asked for. With [`Conditions::PERFECT`] every message
//! arrives at the instant it is published, no timer but the protocol's own pauses ever fires,
//! and an episode runs as fast as the machines compute; with loss, delay, duplication and
//! reordering (seeded, so a failing run can be replayed) the drivers' re-sends and deadlines
//! do the repair, as over DDS, in milliseconds and without root — like quinn's test `Pair`.
//!
//! Loss follows the topic's QoS: a best-effort sample is gone, a reliable one arrives late
//! (DDS repairs it on the writer's next heartbeat, [`Conditions::repair`]).

use pursuit_msgs::topics::Reliability;
use pursuit_msgs::Message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::io::Write;
use std::rc::Rc;
use std::time::{Duration, Instant};
use world::driver::{Direction, Driver, Ending, Level, Output, Report, Sender};
/// The role of a node, for the profile and the observers.
pub use world::seeding::Role;

/// What the network does to each delivery (one sample to one reader).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditions {
    /// Probability that a delivery is lost (best effort) or repaired late (reliable).
    pub loss: f64,
    /// Probability that a delivery arrives twice.
    pub duplicate: f64,
    /// Every delivery's delay.
    pub latency: Duration,
    /// A uniform extra delay in `[0, jitter)` per delivery, which reorders samples.
    pub jitter: Duration,
    /// How late a lost reliable sample arrives.
    pub repair: Duration,
    /// Seeds the draws.
    pub seed: u64,
}

impl Conditions {
    /// Every message arrives once, at the instant it is published, in publishing order.
    pub const PERFECT: Conditions = Conditions {
        loss: 0.0,
        duplicate: 0.0,
        latency: Duration::ZERO,
        jitter: Duration::ZERO,
        repair: Duration::from_millis(100),
        seed: 0,
    };

    /// `loss` of the deliveries lost, the rest as in [`Conditions::PERFECT`].
    pub fn lossy(loss: f64, seed: u64) -> Self {
        Self {
            loss,
            seed,
            ..Self::PERFECT
        }
    }

    fn is_perfect(&self) -> bool {
        self.loss == 0.0 && self.duplicate == 0.0 && self.latency.is_zero() && self.jitter.is_zero()
    }
}

/// Sees every message as it is published, without taking part. Figures and checks hook in
/// here rather than re-running the loop.
pub trait Observer {
    fn on_publish(&mut self, _from: Role, _message: &Message) {}
}

/// A stranger on the network (the hostile peers of docs/RELIABILITY.md): it hears what every
/// node publishes, as any participant of the domain may, and answers with messages of its
/// own, which the network delivers from [`Network::intrude`]'s sender right after the message
/// heard.
pub trait Intruder {
    fn on_publish(&mut self, from: Role, message: &Message) -> Vec<Message>;
}

/// A log line a driver wrote, with the virtual time since the start.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub node: String,
    pub at: Duration,
    pub level: Level,
    pub text: String,
}

/// Counts of what the network carried.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Traffic {
    pub published: u64,
    pub delivered: u64,
    pub lost: u64,
    pub repaired: u64,
    pub duplicated: u64,
}

/// Where the compute time goes, by role (filled when a profile is attached).
#[derive(Debug, Default, Clone)]
pub struct Timings {
    pub world: Duration,
    pub organizer: Duration,
    /// Pursuers: outcomes, inquiries, assignments and maps (Q-learning runs here or at the
    /// first move after a map).
    pub pursuer_round: Duration,
    /// Pursuers: choosing moves from states.
    pub pursuer_move: Duration,
    pub evaders: Duration,
}

/// How a run of the network ended.
#[derive(Debug)]
pub struct NetworkRun {
    /// The world's report of every episode that ended, in order.
    pub reports: Vec<Report>,
    /// Every node's ending (`None`: still running when the world ended, or crashed).
    pub endings: Vec<(String, Option<Ending>)>,
    pub logs: Vec<LogLine>,
    pub traffic: Traffic,
    /// Virtual time from the start to the end.
    pub elapsed: Duration,
}

impl NetworkRun {
    /// The report of the last episode that ended (of the only one, in a one-episode run).
    pub fn report(&self) -> Option<&Report> {
        self.reports.last()
    }

    /// The log lines at `level` or above.
    pub fn logs_at(&self, level: Level) -> impl Iterator<Item = &LogLine> {
        self.logs.iter().filter(move |l| l.level >= level)
    }
}

struct Node {
    driver: Box<dyn Driver>,
    role: Role,
    /// The participant its messages come from: its own index, or its host's.
    participant: u64,
    /// Bumped on every call, so that older timer entries are known stale.
    generation: u64,
    ending: Option<Ending>,
    crash: Option<Crash>,
    crashed: bool,
    /// When it crashed.
    crashed_at: Option<Instant>,
}

/// Builds a restarted node's driver from a checkpoint, at an instant.
type MakeDriver<'a> = Box<dyn FnOnce(&[u8], Instant) -> Box<dyn Driver> + 'a>;

/// A node started again after its crash, from the last checkpoint it wrote (the world's):
/// a new participant, as a restarted process is.
struct Restart<'a> {
    node: usize,
    delay: Duration,
    make: MakeDriver<'a>,
}

/// When a node is to crash.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crash {
    /// At this virtual time.
    At(Instant),
    /// When the world publishes the state of this tick (on a perfect network a whole episode
    /// takes no virtual time, so a crash mid-episode is placed by tick).
    AtTick(u64),
}

#[derive(PartialEq, Eq, PartialOrd, Ord)]
struct Delivery {
    at: Instant,
    seq: u64,
    to: usize,
    from: Sender,
    message: Rc<MessageOrd>,
}

/// A message in the delivery heap; ordering never looks at it (`seq` is unique).
#[derive(PartialEq)]
struct MessageOrd(Message);
impl Eq for MessageOrd {}
impl PartialOrd for MessageOrd {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for MessageOrd {
    fn cmp(&self, _: &Self) -> std::cmp::Ordering {
        std::cmp::Ordering::Equal
    }
}

/// The drivers and the wire between them.
pub struct Network<'a> {
    start: Instant,
    now: Instant,
    nodes: Vec<Node>,
    /// Topic name → the nodes reading it.
    readers: HashMap<&'static str, Vec<usize>>,
    deliveries: BinaryHeap<Reverse<Delivery>>,
    timers: BinaryHeap<Reverse<(Instant, usize, u64)>>,
    seq: u64,
    rng: ChaCha8Rng,
    conditions: Conditions,
    observer: Option<&'a mut dyn Observer>,
    intruder: Option<(Sender, &'a mut dyn Intruder)>,
    trace: Option<&'a mut dyn Write>,
    /// Trace lines since the world's last checkpoint: written at its next checkpoint or at
    /// the end, dropped when it crashes and restarts (as the world node cuts its trace file
    /// to the lines its checkpoint counts).
    pending_trace: Vec<serde_json::Value>,
    trace_error: Option<std::io::Error>,
    timings: Option<&'a mut Timings>,
    traffic: Traffic,
    logs: Vec<LogLine>,
    world: Option<usize>,
    reports: Vec<Report>,
    /// Each node's checkpoint file, as its writes left it.
    checkpoints: HashMap<usize, Vec<u8>>,
    restarts: Vec<Restart<'a>>,
}

impl<'a> Network<'a> {
    /// An empty network whose virtual clock starts at `start` (any instant: only differences
    /// matter, and the drivers were made with the same one).
    pub fn new(start: Instant, conditions: Conditions) -> Self {
        Self {
            start,
            now: start,
            nodes: Vec::new(),
            readers: HashMap::new(),
            deliveries: BinaryHeap::new(),
            timers: BinaryHeap::new(),
            seq: 0,
            rng: ChaCha8Rng::seed_from_u64(conditions.seed),
            conditions,
            observer: None,
            intruder: None,
            trace: None,
            pending_trace: Vec::new(),
            trace_error: None,
            timings: None,
            traffic: Traffic::default(),
            logs: Vec::new(),
            world: None,
            reports: Vec::new(),
            checkpoints: HashMap::new(),
            restarts: Vec::new(),
        }
    }

    /// Adds a node; the run ends when the world's driver does.
    pub fn add(&mut self, role: Role, driver: Box<dyn Driver>) -> &mut Self {
        let index = self.nodes.len();
        for e in driver.endpoints() {
            if e.direction == Direction::Read {
                self.readers.entry(e.topic.name).or_default().push(index);
            }
        }
        if role == Role::World {
            self.world = Some(index);
        }
        self.nodes.push(Node {
            driver,
            role,
            participant: index as u64,
            generation: 0,
            ending: None,
            crash: None,
            crashed: false,
            crashed_at: None,
        });
        self
    }

    /// Once the node named `name` has crashed, `delay` later a new node takes its place:
    /// `make` builds its driver from the last checkpoint the crashed one wrote (the world
    /// node started with `--resume`), on a participant of its own.
    pub fn restart(
        &mut self,
        name: &str,
        delay: Duration,
        make: impl FnOnce(&[u8], Instant) -> Box<dyn Driver> + 'a,
    ) -> &mut Self {
        if let Some(node) = self.nodes.iter().position(|n| n.driver.name() == name) {
            self.restarts.push(Restart {
                node,
                delay,
                make: Box::new(make),
            });
        }
        self
    }

    /// Adds a node hosted in the process of the node named `host`: it is that node's DDS
    /// participant (as the nodes of one process are over DDS), so what it publishes comes
    /// from the same participant. Without such a node it is a participant of its own.
    pub fn add_beside(&mut self, role: Role, driver: Box<dyn Driver>, host: &str) -> &mut Self {
        let participant = self
            .nodes
            .iter()
            .find(|n| n.driver.name() == host)
            .map(|n| n.participant);
        self.add(role, driver);
        if let (Some(p), Some(n)) = (participant, self.nodes.last_mut()) {
            n.participant = p;
        }
        self
    }

    /// The earliest restart due, if any.
    fn next_restart(&self) -> Option<(Instant, usize)> {
        self.restarts
            .iter()
            .enumerate()
            .filter_map(|(k, r)| Some((self.nodes[r.node].crashed_at? + r.delay, k)))
            .min()
    }

    /// Starts the `k`th restart's node from its crashed node's last checkpoint.
    fn do_restart(&mut self, k: usize) {
        let r = self.restarts.remove(k);
        let name = self.nodes[r.node].driver.name().to_string();
        let Some(bytes) = self.checkpoints.get(&r.node).cloned() else {
            self.logs.push(LogLine {
                node: name,
                at: self.now - self.start,
                level: Level::Warn,
                text: "not restarted: it wrote no checkpoint".to_string(),
            });
            return;
        };
        let role = self.nodes[r.node].role;
        let driver = (r.make)(&bytes, self.now);
        if role == Role::World {
            // The restarted world reports the run's earlier episodes again, from its
            // checkpoint, and traces from its checkpoint on.
            self.reports.clear();
            self.pending_trace.clear();
        }
        let i = self.nodes.len();
        self.add(role, driver);
        self.drain(i);
        self.reschedule(i);
    }

    /// The node named `name` stops dead `after` the start: it handles nothing more and its
    /// timers never fire, as a process killed with SIGKILL.
    pub fn crash(&mut self, name: &str, after: Duration) -> &mut Self {
        let at = Crash::At(self.start + after);
        self.crash_on(name, at)
    }

    /// The node named `name` stops dead when the world publishes tick `tick`'s state.
    pub fn crash_at_tick(&mut self, name: &str, tick: u64) -> &mut Self {
        self.crash_on(name, Crash::AtTick(tick))
    }

    fn crash_on(&mut self, name: &str, crash: Crash) -> &mut Self {
        if let Some(n) = self.nodes.iter_mut().find(|n| n.driver.name() == name) {
            n.crash = Some(crash);
        }
        self
    }

    pub fn observe(&mut self, observer: &'a mut dyn Observer) -> &mut Self {
        self.observer = Some(observer);
        self
    }

    /// Lets `intruder` hear every message and publish its own from `sender`, a participant
    /// of no node.
    pub fn intrude(&mut self, sender: Sender, intruder: &'a mut dyn Intruder) -> &mut Self {
        self.intruder = Some((sender, intruder));
        self
    }

    pub fn trace(&mut self, trace: &'a mut dyn Write) -> &mut Self {
        self.trace = Some(trace);
        self
    }

    pub fn time(&mut self, timings: &'a mut Timings) -> &mut Self {
        self.timings = Some(timings);
        self
    }

    /// Runs until the world's driver finishes, nothing is left to happen, or `limit` of virtual
    /// time has passed. A failed trace write is returned as the error.
    pub fn run(mut self, limit: Duration) -> std::io::Result<NetworkRun> {
        for i in 0..self.nodes.len() {
            self.reschedule(i);
        }
        while !self.world_finished() {
            let next_delivery = self.deliveries.peek().map(|Reverse(d)| d.at);
            let next_timer = self.next_timer();
            if let Some((at, k)) = self.next_restart() {
                let first = [next_delivery, next_timer.map(|(t, _)| t)]
                    .into_iter()
                    .flatten()
                    .min();
                if first.is_none_or(|t| at <= t) && at - self.start <= limit {
                    self.now = self.now.max(at);
                    self.do_restart(k);
                    continue;
                }
            }
            // Deliveries first at equal times: a deadline never preempts an answer that is
            // already there.
            let due = match (next_delivery, next_timer) {
                (None, None) => break,
                (Some(d), Some((t, _))) if t < d => t,
                (Some(d), _) => d,
                (None, Some((t, _))) => t,
            };
            if due - self.start > limit {
                break;
            }
            self.now = due;
            if next_delivery == Some(due) {
                let Some(Reverse(d)) = self.deliveries.pop() else {
                    break;
                };
                self.deliver(d);
            } else if let Some((_, i)) = next_timer {
                self.timers.pop();
                if self.is_live(i) {
                    self.call(i, None);
                }
            }
            if let Some(e) = self.trace_error.take() {
                return Err(e);
            }
        }
        self.write_trace();
        if let Some(e) = self.trace_error.take() {
            return Err(e);
        }
        Ok(NetworkRun {
            reports: self.reports,
            endings: self
                .nodes
                .into_iter()
                .map(|n| (n.driver.name().to_string(), n.ending))
                .collect(),
            logs: self.logs,
            traffic: self.traffic,
            elapsed: self.now - self.start,
        })
    }

    /// Whether the world's driver has finished its run (the run ends with it; after a
    /// failure the others play on until they give up too).
    fn world_finished(&self) -> bool {
        self.world
            .is_some_and(|w| matches!(self.nodes[w].ending, Some(Ending::Finished)))
    }

    /// The earliest timer that is not stale.
    fn next_timer(&mut self) -> Option<(Instant, usize)> {
        while let Some(Reverse((at, i, generation))) = self.timers.peek().copied() {
            if self.nodes[i].generation == generation && self.is_live(i) {
                return Some((at, i));
            }
            self.timers.pop();
        }
        None
    }

    /// Whether node `i` still runs at `now` (a crash takes effect when its time comes).
    fn is_live(&mut self, i: usize) -> bool {
        let n = &mut self.nodes[i];
        if !n.crashed && matches!(n.crash, Some(Crash::At(at)) if self.now >= at) {
            n.crashed = true;
            n.crashed_at = Some(self.now);
            self.logs.push(LogLine {
                node: n.driver.name().to_string(),
                at: self.now - self.start,
                level: Level::Warn,
                text: "crashed (by the test)".to_string(),
            });
        }
        !n.crashed && n.ending.is_none()
    }

    fn deliver(&mut self, d: Delivery) {
        if !self.is_live(d.to) {
            return;
        }
        self.traffic.delivered += 1;
        self.call(d.to, Some((&d.message.0, d.from)));
    }

    /// Hands node `i` a message (or its timeout), then carries out what it asks for.
    fn call(&mut self, i: usize, input: Option<(&Message, Sender)>) {
        let now = self.now;
        let started = self.timings.is_some().then(Instant::now);
        let node = &mut self.nodes[i];
        match input {
            Some((m, from)) => node.driver.handle(now, m, from),
            None => node.driver.handle_timeout(now),
        }
        if let (Some(t), Some(started)) = (self.timings.as_deref_mut(), started) {
            let took = started.elapsed();
            *match (node.role, input) {
                (Role::World, _) => &mut t.world,
                (Role::Organizer, _) => &mut t.organizer,
                (Role::Pursuer, Some((Message::WorldState(_), _))) => &mut t.pursuer_move,
                (Role::Pursuer, _) => &mut t.pursuer_round,
                (Role::Evader, _) => &mut t.evaders,
            } += took;
        }
        self.drain(i);
        self.reschedule(i);
    }

    fn drain(&mut self, i: usize) {
        while let Some(out) = self.nodes[i].driver.poll_output() {
            match out {
                Output::Publish(m) => self.publish(i, m),
                Output::Log(level, text) => self.logs.push(LogLine {
                    node: self.nodes[i].driver.name().to_string(),
                    at: self.now - self.start,
                    level,
                    text,
                }),
                Output::Trace(line) => self.pending_trace.push(line),
                Output::Checkpoint(write) => {
                    self.write_trace();
                    write.apply_to(self.checkpoints.entry(i).or_default());
                }
                Output::Stamp(_) | Output::Clock(_) => {}
                Output::Report(report) => self.reports.push(*report),
                Output::Done(ending) => self.nodes[i].ending = Some(ending),
            }
        }
    }

    fn write_trace(&mut self) {
        for line in self.pending_trace.drain(..) {
            if let (Some(w), None) = (self.trace.as_deref_mut(), &self.trace_error) {
                if let Err(e) = writeln!(w, "{line}") {
                    self.trace_error = Some(e);
                }
            }
        }
    }

    fn publish(&mut self, from: usize, m: Message) {
        self.traffic.published += 1;
        if let Message::WorldState(state) = &m {
            for n in &mut self.nodes {
                if !n.crashed && matches!(n.crash, Some(Crash::AtTick(t)) if state.tick >= t) {
                    n.crashed = true;
                    n.crashed_at = Some(self.now);
                    self.logs.push(LogLine {
                        node: n.driver.name().to_string(),
                        at: self.now - self.start,
                        level: Level::Warn,
                        text: format!("crashed at tick {} (by the test)", state.tick),
                    });
                }
            }
        }
        if let Some(o) = self.observer.as_deref_mut() {
            o.on_publish(self.nodes[from].role, &m);
        }
        let role = self.nodes[from].role;
        let injected = self
            .intruder
            .as_mut()
            .map(|(sender, i)| (*sender, i.on_publish(role, &m)));
        let participant = self.nodes[from].participant;
        self.send(Some(from), Sender::numbered(participant), m);
        if let Some((sender, messages)) = injected {
            for m in messages {
                self.traffic.published += 1;
                self.send(None, sender, m);
            }
        }
    }

    /// Delivers `m` from `sender` to every reader of its topic but its own node `from`.
    fn send(&mut self, from: Option<usize>, sender: Sender, m: Message) {
        let topic = m.topic();
        let Some(readers) = self.readers.get(topic.name) else {
            return;
        };
        let readers = readers.clone();
        let message = Rc::new(MessageOrd(m));
        for to in readers {
            if Some(to) == from {
                continue;
            }
            if self.conditions.is_perfect() {
                self.push(self.now, to, sender, &message);
                continue;
            }
            let c = self.conditions;
            let mut at = self.now + c.latency + self.jitter();
            if self.rng.random_bool(c.loss.clamp(0.0, 1.0)) {
                match topic.qos.reliability {
                    Reliability::BestEffort => {
                        self.traffic.lost += 1;
                        continue;
                    }
                    Reliability::Reliable => {
                        self.traffic.repaired += 1;
                        at += c.repair;
                    }
                }
            }
            self.push(at, to, sender, &message);
            if self.rng.random_bool(c.duplicate.clamp(0.0, 1.0)) {
                self.traffic.duplicated += 1;
                let again = self.now + c.latency + self.jitter();
                self.push(again, to, sender, &message);
            }
        }
    }

    fn jitter(&mut self) -> Duration {
        let j = self.conditions.jitter;
        if j.is_zero() {
            Duration::ZERO
        } else {
            j.mul_f64(self.rng.random::<f64>())
        }
    }

    fn push(&mut self, at: Instant, to: usize, from: Sender, message: &Rc<MessageOrd>) {
        self.seq += 1;
        self.deliveries.push(Reverse(Delivery {
            at,
            seq: self.seq,
            to,
            from,
            message: Rc::clone(message),
        }));
    }

    fn reschedule(&mut self, i: usize) {
        let n = &mut self.nodes[i];
        n.generation += 1;
        if let Some(t) = n.driver.poll_timeout() {
            self.timers.push(Reverse((t, i, n.generation)));
        }
    }
}
