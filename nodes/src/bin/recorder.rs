//! The recorder: a ROS 2 node that subscribes to every topic of the table, `/clock` and
//! `/rosout` (with `--viz` the visualizer's topics too) and writes what arrives to a rosbag2 bag
//! (docs/BAGS.md). It publishes nothing of the protocol (no hello: the world's roster does not
//! know it), so a run with it is the same episode as a run without. It is not a protocol role
//! and runs its own loop, not the pump. Start it first: once its readers exist it writes
//! `--ready-file`, once they have matched the writers of every node of the episode
//! `--matched-file`; launch_scripts/run_scenario.sh --record starts the nodes after the first
//! and holds the world's episode until the second (`world --hold-until`).
//!
//! It stops by itself a grace period after the run's last result (a run of several episodes has
//! one per episode, `--episodes`, `--cases`), or on SIGINT/SIGTERM; either
//! way the bag is finished (MCAP summary, metadata.yaml) and the exit status is 0.

use clap::Parser;
use futures::stream::{select_all, LocalBoxStream, StreamExt};
use pursuit_bag::episode::SCENARIO_RECORD;
use pursuit_bag::{BagCompression, BagOptions, BagTopic, BagWriter, TopicId};
use pursuit_msgs::topics::{self, Qos, Topic};
use pursuit_nodes::bag::{
    deep, payload, receive_ns, rosout_qos, scenario_record, with_type, Nodes, OfType,
};
use ros_node::ros2_client::{MessageTypeName, Node, Subscription};
use ros_node::{CommonArgs, Exit, Launch, Links, NodeError, ParamTable, RosNode};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::time::{sleep_until, Instant};
use world::Scenario;

#[derive(Debug, Parser)]
#[command(
    name = "recorder",
    about = "Records every pursuit topic and /rosout into a rosbag2 bag (MCAP)",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1). The bag \
                  format, the readers and the replay are in docs/BAGS.md."
)]
struct Args {
    /// The bag directory to write (must not exist, or be empty).
    #[arg(long, short, value_name = "DIR")]
    output: PathBuf,
    /// Chunk compression: none (rosbag2's default) or zstd.
    #[arg(long, value_name = "KIND", default_value = "none")]
    compression: BagCompression,
    /// Keep recording this long after the run's last result (one per episode), for the final
    /// states and log lines still on their way.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    grace_ms: u64,
    /// Do not stop after the last result: record until SIGINT/SIGTERM.
    #[arg(long)]
    no_stop_on_result: bool,
    /// Also record the visualizer's topics (markers, the obstacle map, each group's payoff
    /// grid, /tf_static), and wait for its writers before --matched-file.
    #[arg(long)]
    viz: bool,
    /// Write this file (JSON: topics recorded) once every reader exists.
    #[arg(long, value_name = "FILE")]
    ready_file: Option<PathBuf>,
    /// Write this file once every reader has matched the writers of every node of the
    /// scenario (the world, the organizer, each pursuer and evader, and with --viz the
    /// visualizer; counted from the topic table, whichever process hosts them) and a hello
    /// has come from every node that says hello.
    #[arg(long, value_name = "FILE")]
    matched_file: Option<PathBuf>,
    /// The episode's scenario, case and seed, as given to the nodes. Its agent counts decide
    /// the matches awaited; its name and obstacles go into the bag, for the trace of a replay.
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("recorder", run())
}

fn run() -> Result<(), Exit> {
    let (args, mut ros) = ros_node::parse_command_line::<Args>()?;
    // The recorder's own log stays on stderr: on /rosout it would record itself.
    ros.rosout_logs = Some(false);
    check_output(&args.output)?;
    for f in [&args.ready_file, &args.matched_file].into_iter().flatten() {
        check_parent(f)?;
    }
    let launch = Launch::new("recorder", ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let scenario = common.load_scenario()?;
    let mut params = ParamTable::new();
    pursuit_nodes::params::shared(&mut params, &common, &scenario);
    params
        .string("output", &args.output.display().to_string())
        .int("grace_ms", args.grace_ms as i64)
        .boolean("viz", args.viz);
    pursuit_nodes::params::describe(&mut params, pursuit_nodes::params::RECORDER);
    // A run of several episodes (--episodes, --cases) ends with its last episode's result.
    let results = common.load_plan()?.len();
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = record(&mut node, &args, &scenario, results).await;
        node.shutdown().await;
        result
    })
}

/// The bag directory must be new (or empty): caught before any DDS is started.
fn check_output(dir: &Path) -> Result<(), Exit> {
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

fn check_parent(path: &Path) -> Result<(), Exit> {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => Err(Exit::usage(format!(
            "cannot write {}: {} is not a directory",
            path.display(),
            d.display()
        ))),
        _ => Ok(()),
    }
}

/// One recorded topic.
struct Recorded {
    /// Fully qualified (namespace and remaps applied).
    name: String,
    /// `pkg/msg/Type`.
    type_name: String,
    /// What its publishers offer (the table's), as the bag describes it.
    qos: Qos,
    /// The writers to match before `--matched-file`.
    writers: usize,
}

/// What the recorder records: the table's topics, the world's sim time on `/clock`, with
/// `--viz` the visualizer's topics (one payoff grid topic per possible group), then `/rosout`.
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

async fn record(
    node: &mut RosNode,
    args: &Args,
    scenario: &Scenario,
    results: u32,
) -> Result<(), Exit> {
    let fail = |e: pursuit_bag::BagError| Exit::failure(e.to_string());
    let topics = recorded(node, scenario, args.viz)?;
    let mut bag = BagWriter::create(
        &args.output,
        &BagOptions {
            compression: args.compression,
            ros_distro: None,
        },
    )
    .map_err(fail)?;
    bag.add_metadata(SCENARIO_RECORD, scenario_record(scenario).entries())
        .map_err(fail)?;
    let mut ids: Vec<TopicId> = Vec::new();
    let mut taps: Vec<Box<dyn Tap>> = Vec::new();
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
    }
    let index_of = |t: &Topic| {
        let name = pursuit_bag::topics::type_of(t);
        topics.iter().position(|r| r.type_name == name)
    };
    let result_index = index_of(&topics::RESULT).expect("the result is recorded");
    let hello_index = index_of(&topics::HELLO).expect("the hellos are recorded");
    // Matched, and heard: a hello from every node that says hello. Every agent and the
    // organizer repeat theirs until the first state, so one arrives after the match, and it
    // shows that their participant knows the recorder's readers too (a writer sends only to
    // the readers it has matched).
    let hello_writers = topics[hello_index].writers;
    let mut heard: BTreeSet<[u8; 16]> = BTreeSet::new();
    let mut samples = select_all(
        taps.iter()
            .enumerate()
            .map(|(i, tap)| tap.samples().map(move |s| (i, s)).boxed_local()),
    );
    if let Some(f) = &args.ready_file {
        write_ready(f, &serde_json::json!({ "topics": ids.len() }))?;
    }
    let node = &*node;
    let mut links = Links::new();
    for (t, tap) in topics.iter().zip(&taps) {
        if t.writers > 0 {
            tap.link(&mut links, node.node(), &t.name, t.writers);
        }
    }
    let mut matched_pending = args.matched_file.is_some();
    let since = Instant::now();
    // An interval, not a sleep per turn of the loop: samples arrive every few milliseconds
    // during the start (the hellos), and a fresh sleep each turn would never expire.
    let mut poll = tokio::time::interval(MATCH_POLL);
    tracing::info!(
        "recording {} topics into {} (ready)",
        ids.len(),
        args.output.display()
    );

    let terminated = ros_node::terminated();
    tokio::pin!(terminated);
    // Far in the future until the result is in.
    let mut stop_at = Instant::now() + Duration::from_secs(100 * 365 * 86_400);
    let mut result_seen = false;
    let mut results_in = 0u32;
    let mut unread = 0u64;
    let mut last_ns = 0u64;
    let mut write_time = Duration::ZERO;
    let state_index = index_of(&topics::WORLD_STATE).expect("the states are recorded");
    let mut states = 0u64;
    let ended_by = loop {
        tokio::select! {
            _ = &mut terminated => break "a signal",
            _ = sleep_until(stop_at), if result_seen => break "the run's last result",
            _ = poll.tick(), if matched_pending => {
                if heard.len() >= hello_writers && links.short().is_empty() {
                    matched_pending = false;
                    let ms = since.elapsed().as_millis();
                    if let Some(f) = &args.matched_file {
                        write_ready(f, &serde_json::json!({ "matched_after_ms": ms }))?;
                    }
                    tracing::info!(
                        "matched the writers of every node and heard every hello after {ms} ms"
                    );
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
                    if results_in >= results && !result_seen && !args.no_stop_on_result {
                        result_seen = true;
                        stop_at = Instant::now() + Duration::from_millis(args.grace_ms);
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
    let finish_time = finishing.elapsed();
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
    cpu_report(summary.info.message_count, states, write_time, finish_time);
    Ok(())
}

/// One `cpu:` line of `key=value` figures (launch_scripts/bench_record.sh reads it): the
/// process's CPU time, per message and per state message, what its loop spent serializing
/// and writing, and each kind of thread's share. CPU time, unlike ticks per second, does not
/// depend on how busy the machine is.
fn cpu_report(messages: u64, states: u64, write: Duration, finish: Duration) {
    let threads = pursuit_nodes::cpu::threads();
    let total: Duration = threads.iter().map(|t| t.cpu).sum();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let per = |n: u64| match n {
        0 => 0.0,
        n => total.as_secs_f64() * 1e6 / n as f64,
    };
    let kinds: Vec<String> = pursuit_nodes::cpu::by_kind(&threads)
        .iter()
        .map(|(k, d)| format!("{}:{:.1}", k.replace(' ', "_"), ms(*d)))
        .collect();
    tracing::info!(
        "cpu: total_ms={:.1} messages={messages} states={states} us_per_message={:.1} \
         us_per_state={:.1} serialize_ms={:.1} write_ms={:.1} finish_ms={:.1} threads={}",
        ms(total),
        per(messages),
        per(states),
        SERIALIZE_NS.load(Ordering::Relaxed) as f64 / 1e6,
        ms(write),
        ms(finish),
        kinds.join(",")
    );
}

/// How often the matches are looked at until they are complete.
const MATCH_POLL: Duration = Duration::from_millis(50);

/// Written whole (a temporary file renamed), so a waiting script never reads half of it.
fn write_ready(path: &Path, content: &serde_json::Value) -> Result<(), Exit> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let text = content.to_string();
    std::fs::write(&tmp, text + "\n")
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| Exit::failure(format!("cannot write {}: {e}", path.display())))
}
