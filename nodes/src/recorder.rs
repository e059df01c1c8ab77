//! The recorder (docs/BAGS.md): every topic of the table, `/clock` and `/rosout` (with `viz`
//! the visualizer's topics too) into a rosbag2 bag, on a ROS 2 node of its own. It publishes
//! nothing of the protocol (no hello: the world's roster does not know it), so a run with it
//! is the same episode as a run without. Two hosts run it: the `recorder` binary, a process
//! of its own (a run recorded from another terminal), and the world's process
//! (`world --record`, what run_scenario.sh --record starts), where its node shares the
//! world's DDS participant: RustDDS sends a sample once per locator, not once per reader, so
//! the writers of the run send nothing more for it, and the participant's reception,
//! discovery and acknowledgements are the world's, already paid for.
//!
//! [`Recorder::open`] makes the bag and the readers; [`Recorder::run`] records until the
//! run's last result and a grace period (a run of several episodes has one result per
//! episode), a signal, or the end of the host's run, and then finishes the bag (MCAP summary,
//! metadata.yaml). Before that it says, once, that its readers have matched the writers of
//! every node of the episode and it has heard every hello: the world holds the episode until
//! then, so the bag misses nothing of it.

use crate::bag::{
    deep, payload, receive_ns, rosout_qos, scenario_record, with_type, Nodes, OfType,
};
use futures::stream::{select_all, LocalBoxStream, StreamExt};
use pursuit_bag::episode::SCENARIO_RECORD;
use pursuit_bag::{BagCompression, BagOptions, BagTopic, BagWriter, TopicId};
use pursuit_msgs::topics::{self, Qos, Topic};
use ros_node::ros2_client::{MessageTypeName, Node, Subscription};
use ros_node::{Exit, Links, NodeError, RosNode};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::cell::Cell;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::time::{sleep_until, Instant};
use world::Scenario;

/// What to record, and how.
#[derive(Debug, Clone)]
pub struct Options {
    /// The bag directory (new, or empty).
    pub output: PathBuf,
    pub compression: BagCompression,
    /// How long to go on after the run's last result.
    pub grace: Duration,
    /// Whether the last result stops the recording (else a signal, or the host's end).
    pub stop_on_result: bool,
    /// Whether the visualizer's topics are recorded (and its writers waited for).
    pub viz: bool,
}

/// One recorded topic.
struct Recorded {
    /// Fully qualified (namespace and remaps applied).
    name: String,
    /// `pkg/msg/Type`.
    type_name: String,
    /// What its publishers offer (the table's), as the bag describes it.
    qos: Qos,
    /// The writers to match before the recorder says it has matched.
    writers: usize,
}

/// What the recorder records: the table's topics, the world's sim time on `/clock`, with
/// `viz` the visualizer's topics (one payoff grid topic per possible group), then `/rosout`.
fn recorded(node: &RosNode, scenario: &Scenario, viz: bool) -> Result<Vec<Recorded>, Exit> {
    let who = Nodes {
        pursuers: scenario.agents.pursuers,
        evaders: scenario.agents.evaders,
        visualizer: viz,
    };
    let usage = |e: ros_node::names::NameError| Exit::usage(e.to_string());
    let of_table = |t: &Topic, name: &str| -> Result<Recorded, Exit> {
        Ok(Recorded {
            name: node.resolve_name(name).map_err(usage)?,
            type_name: pursuit_bag::topics::type_of(t),
            qos: t.qos,
            writers: who.writers_of(t),
        })
    };
    let mut out = Vec::new();
    for t in topics::ALL.iter().chain([&topics::CLOCK]) {
        out.push(of_table(t, t.name)?);
    }
    if viz {
        for t in topics::VIZ {
            if t.name == topics::PAYOFF_GRID.name {
                // As many as the visualizer publishes (viz::Scene::max_groups).
                for g in 0..scenario.agents.evaders {
                    out.push(of_table(t, &topics::payoff_grid_name(g))?);
                }
            } else {
                out.push(of_table(t, t.name)?);
            }
        }
    }
    let rosout = BagTopic::rosout();
    out.push(Recorded {
        name: rosout.name,
        type_name: rosout.type_name,
        qos: rosout_qos(),
        // Not waited for: every node has one, and a late log line is no gap in the episode.
        writers: 0,
    });
    Ok(out)
}

/// Time spent serializing samples again (ns), for the CPU report: the streams do it.
static SERIALIZE_NS: AtomicU64 = AtomicU64::new(0);

/// A received sample: its writer and its bytes.
type Sample = Result<([u8; 16], Vec<u8>), String>;

/// A reader of one recorded topic, whatever its type: its samples as the publisher's bytes.
trait Tap {
    fn samples(&self) -> LocalBoxStream<'_, Sample>;
    fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, name: &str, writers: usize);
}

impl<M: Serialize + DeserializeOwned + 'static> Tap for Subscription<M> {
    fn samples(&self) -> LocalBoxStream<'_, Sample> {
        self.async_stream()
            .map(|r| {
                let (m, info) = r.map_err(|e| format!("not read: {e}"))?;
                let started = std::time::Instant::now();
                let bytes = payload(&m)?;
                SERIALIZE_NS.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
                Ok((info.publisher_gid().to_bytes16(), bytes))
            })
            .boxed_local()
    }

    fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, name: &str, writers: usize) {
        links.reader_named(node, name, self, writers);
    }
}

/// Creates the deep reader of one recorded topic.
struct Subscribe<'a> {
    node: &'a mut RosNode,
    topic: &'a Recorded,
}

impl OfType for Subscribe<'_> {
    type Out = Result<Box<dyn Tap>, NodeError>;
    fn of<M: Serialize + DeserializeOwned + 'static>(
        self,
        type_name: MessageTypeName,
    ) -> Self::Out {
        let qos = deep(&self.topic.qos);
        let sub = self
            .node
            .subscription_as::<M>(&self.topic.name, type_name, &qos)?;
        Ok(Box::new(sub))
    }
}

/// A recorder with its bag open and its readers made.
pub struct Recorder {
    options: Options,
    /// Results that end the run (one per episode).
    results: u32,
    topics: Vec<Recorded>,
    ids: Vec<TopicId>,
    taps: Vec<Box<dyn Tap>>,
    bag: BagWriter,
}

/// How a recorder's run ends, besides its last result and a signal.
pub struct Stop<'a> {
    /// Set when the host's own run is over (the world's process, hosting the recorder): the
    /// recording stops then, or at the end of its grace after the last result if that came.
    pub host_done: Option<&'a Cell<bool>>,
}

impl Recorder {
    /// Creates the bag at `options.output` (with the scenario's record) and one deep reader
    /// per recorded topic on `node`, for a run of `results` episodes of `scenario`.
    ///
    /// Each reader is followed by a pause of `NODE_PACING`. RustDDS 0.15.1's discovery
    /// thread, adding a local reader, sends one notification per writer already known on its
    /// topic into a channel of 32 while it holds the discovery database; with the
    /// participant's event loop waiting behind a write lock of the database that this thread
    /// asks for as it makes the next endpoint, the three stop for good (docs/UPSTREAM.md). A
    /// recorder that starts before the other nodes, as the process of its own does, knows no
    /// writers yet; one hosted by the world may know dozens, and the pause makes the hang less
    /// likely without preventing it (3 hangs in 16 hosted runs).
    pub async fn open(
        node: &mut RosNode,
        options: &Options,
        scenario: &Scenario,
        results: u32,
    ) -> Result<Self, Exit> {
        let fail = |e: pursuit_bag::BagError| Exit::failure(e.to_string());
        let topics = recorded(node, scenario, options.viz)?;
        let mut bag = BagWriter::create(
            &options.output,
            &BagOptions {
                compression: options.compression,
                ros_distro: None,
            },
        )
        .map_err(fail)?;
        bag.add_metadata(SCENARIO_RECORD, scenario_record(scenario).entries())
            .map_err(fail)?;
        let mut ids = Vec::new();
        let mut taps = Vec::new();
        for t in &topics {
            ids.push(
                bag.add_topic(&BagTopic::new(&t.name, &t.type_name, &t.qos))
                    .map_err(fail)?,
            );
            let tap = with_type(
                &t.type_name,
                Subscribe {
                    node: &mut *node,
                    topic: t,
                },
            )
            .ok_or_else(|| Exit::failure(format!("{}: no reader for {}", t.name, t.type_name)))?
            .map_err(|e| Exit::failure(e.to_string()))?;
            taps.push(tap);
            // Before the next endpoint of this process, the recorder's or its host's.
            tokio::time::sleep(ros_node::launch::NODE_PACING).await;
        }
        tracing::info!(
            "recording {} topics into {} (ready)",
            ids.len(),
            options.output.display()
        );
        Ok(Self {
            options: options.clone(),
            results,
            topics,
            ids,
            taps,
            bag,
        })
    }

    /// How many topics are recorded.
    pub fn topics(&self) -> usize {
        self.ids.len()
    }

    /// Records until the run's last result and the grace period, a signal, or `stop`; then
    /// finishes the bag and logs what it holds. `counter` is the node whose spinner counts
    /// the matches of the recorder's readers (its own, or the one node of the participant
    /// that runs the spinner). `on_matched` (if any) is called once, with the milliseconds it
    /// took, when the readers have matched the writers of every node and a hello has come from
    /// every node that says hello.
    pub async fn run(
        self,
        counter: &Node,
        mut on_matched: Option<&mut dyn FnMut(u128) -> Result<(), Exit>>,
        stop: Stop<'_>,
    ) -> Result<Report, Exit> {
        let Recorder {
            options,
            results,
            topics,
            ids,
            taps,
            mut bag,
        } = self;
        let fail = |e: pursuit_bag::BagError| Exit::failure(e.to_string());
        let index_of = |t: &Topic| {
            let name = pursuit_bag::topics::type_of(t);
            topics.iter().position(|r| r.type_name == name)
        };
        let result_index = index_of(&topics::RESULT).expect("the result is recorded");
        let hello_index = index_of(&topics::HELLO).expect("the hellos are recorded");
        let state_index = index_of(&topics::WORLD_STATE).expect("the states are recorded");
        // Matched, and heard: a hello from every node that says hello. Every agent and the
        // organizer repeat theirs until the first state, so one arrives after the match, and
        // it shows that their participant knows the recorder's readers too (a writer sends
        // only to the readers it has matched).
        let hello_writers = topics[hello_index].writers;
        let mut heard: BTreeSet<[u8; 16]> = BTreeSet::new();
        let mut samples = select_all(
            taps.iter()
                .enumerate()
                .map(|(i, tap)| tap.samples().map(move |s| (i, s)).boxed_local()),
        );
        let mut links = Links::new();
        for (t, tap) in topics.iter().zip(&taps) {
            if t.writers > 0 {
                tap.link(&mut links, counter, &t.name, t.writers);
            }
        }
        let mut matched_pending = on_matched.is_some();
        let since = Instant::now();
        // An interval, not a sleep per turn of the loop: samples arrive every few milliseconds
        // during the start (the hellos), and a fresh sleep each turn would never expire.
        let mut poll = tokio::time::interval(POLL);
        let terminated = ros_node::terminated();
        tokio::pin!(terminated);
        // Far in the future until the result is in.
        let mut stop_at = Instant::now() + Duration::from_secs(100 * 365 * 86_400);
        let mut result_seen = false;
        let mut results_in = 0u32;
        let mut unread = 0u64;
        let mut last_ns = 0u64;
        let mut write_time = Duration::ZERO;
        let mut states = 0u64;
        let watching_host = stop.host_done.is_some();
        let ended_by = loop {
            tokio::select! {
                _ = &mut terminated => break "a signal",
                _ = sleep_until(stop_at), if result_seen => break "the run's last result",
                _ = poll.tick(), if matched_pending || watching_host => {
                    if matched_pending && heard.len() >= hello_writers && links.short().is_empty() {
                        matched_pending = false;
                        let ms = since.elapsed().as_millis();
                        if let Some(f) = on_matched.as_mut() {
                            f(ms)?;
                        }
                        tracing::info!(
                            "matched the writers of every node and heard every hello after {ms} ms"
                        );
                    }
                    if stop.host_done.is_some_and(Cell::get) && !result_seen {
                        break "the end of the host's run";
                    }
                }
                Some((index, sample)) = samples.next() => match sample {
                    Ok((writer, bytes)) => {
                        let started = std::time::Instant::now();
                        bag.write(ids[index], receive_ns(&mut last_ns), &bytes).map_err(fail)?;
                        write_time += started.elapsed();
                        states += u64::from(index == state_index);
                        if index == hello_index && matched_pending {
                            heard.insert(writer);
                        }
                        if index == result_index {
                            results_in += 1;
                        }
                        if results_in >= results && !result_seen && options.stop_on_result {
                            result_seen = true;
                            stop_at = Instant::now() + options.grace;
                        }
                    }
                    Err(e) => {
                        unread += 1;
                        tracing::warn!("{}: sample {e}", topics[index].name);
                    }
                },
            }
        };
        drop(samples);
        let finishing = std::time::Instant::now();
        let summary = bag.finish().map_err(fail)?;
        let finish = finishing.elapsed();
        let counts: Vec<String> = summary
            .info
            .topics
            .iter()
            .filter(|t| t.message_count > 0)
            .map(|t| format!("{} {}", t.name, t.message_count))
            .collect();
        tracing::info!(
            "stopped by {ended_by}: {} messages in {} ({}){}",
            summary.info.message_count,
            summary.dir.display(),
            counts.join(", "),
            if unread > 0 {
                format!("; {unread} samples could not be read")
            } else {
                String::new()
            }
        );
        Ok(Report {
            messages: summary.info.message_count,
            states,
            serialize: Duration::from_nanos(SERIALIZE_NS.load(Ordering::Relaxed)),
            write: write_time,
            finish,
        })
    }
}

/// What a recording did, for the `cpu:` line.
#[derive(Debug, Clone, Copy)]
pub struct Report {
    pub messages: u64,
    pub states: u64,
    /// Serializing the samples again.
    pub serialize: Duration,
    /// Appending them to the bag.
    pub write: Duration,
    /// Finishing the bag (summary, index, metadata.yaml).
    pub finish: Duration,
}

impl Report {
    /// The recorder's figures as `key=value` items for a `cpu:` line (see
    /// [`crate::cpu::report`]).
    pub fn figures(&self) -> String {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        format!(
            "messages={} states={} serialize_ms={:.1} write_ms={:.1} finish_ms={:.1}",
            self.messages,
            self.states,
            ms(self.serialize),
            ms(self.write),
            ms(self.finish)
        )
    }
}

/// The bag directory must be new (or empty): caught before any DDS is started.
pub fn check_output(dir: &Path) -> Result<(), Exit> {
    if dir.exists() {
        let empty = std::fs::read_dir(dir)
            .map_err(|e| Exit::usage(format!("cannot use {}: {e}", dir.display())))?
            .next()
            .is_none();
        if !empty {
            return Err(Exit::usage(format!(
                "{} exists and is not empty; a bag is written into a new directory",
                dir.display()
            )));
        }
        Ok(())
    } else {
        check_parent(dir)
    }
}

pub fn check_parent(path: &Path) -> Result<(), Exit> {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => Err(Exit::usage(format!(
            "cannot write {}: {} is not a directory",
            path.display(),
            d.display()
        ))),
        _ => Ok(()),
    }
}

/// How often the matches (and the host's end) are looked at.
const POLL: Duration = Duration::from_millis(50);
