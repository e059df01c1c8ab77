//! The recorder: a ROS 2 node that subscribes to every topic of the table and `/rosout` and
//! writes what arrives to a rosbag2 bag (docs/BAGS.md). It publishes nothing of the protocol
//! (no hello: the world's roster does not know it), so a run with it is the same episode as a
//! run without. Start it before the world: once its readers exist it writes `--ready-file`,
//! and launch_scripts/run_scenario.sh --record waits for that file before launching the world.
//!
//! It stops by itself a grace period after the episode's result, or on SIGINT/SIGTERM; either
//! way the bag is finished (MCAP summary, metadata.yaml) and the exit status is 0.

use clap::Parser;
use futures::stream::{select_all, LocalBoxStream, StreamExt};
use pursuit_bag::episode::SCENARIO_RECORD;
use pursuit_bag::{BagCompression, BagOptions, BagTopic, BagWriter, TopicId};
use pursuit_msgs::topics::{self, Topic};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello, InquiryResponse,
    Move, PayoffMap, WorldState,
};
use pursuit_recorder::{
    deep_subscription, payload, receive_ns, resolved, rosout_subscription, scenario_record,
    writers_before_world, Log,
};
use ros_node::ros2_client::{MessageInfo, ReadError, Subscription};
use ros_node::{Exit, Launch, Links, ParamTable, RosNode};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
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
    /// The episode's scenario file (TOML), as given to the nodes; default: the paper's
    /// setup. Its name and obstacles go into the bag, for the trace of a replay.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// The episode's case, as given to the nodes.
    #[arg(long, value_name = "NAME")]
    case: Option<String>,
    /// The episode's seed, as given to the nodes.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Chunk compression: none (rosbag2's default) or zstd.
    #[arg(long, value_name = "KIND", default_value = "none")]
    compression: BagCompression,
    /// Keep recording this long after the episode's result, for the final states and log
    /// lines still on their way.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    grace_ms: u64,
    /// Do not stop after the result: record until SIGINT/SIGTERM.
    #[arg(long)]
    no_stop_on_result: bool,
    /// Write this file (JSON: topics recorded) once every reader exists.
    #[arg(long, value_name = "FILE")]
    ready_file: Option<PathBuf>,
    /// Write this file once every reader has matched the writers of the scenario's organizer,
    /// pursuers and evaders (the world's are not counted: run_scenario.sh starts the world
    /// after this file appears, so nothing of the episode is sent before the recorder listens).
    #[arg(long, value_name = "FILE")]
    matched_file: Option<PathBuf>,
}

/// The table's topics in the order of [`Readers::streams`]; `/rosout` comes after them.
const RECORDED: [&Topic; 9] = [
    &topics::HELLO,
    &topics::WORLD_STATE,
    &topics::MOVES,
    &topics::INQUIRY,
    &topics::RESPONSE,
    &topics::ASSIGNMENT,
    &topics::PAYOFF_MAP,
    &topics::OUTCOME,
    &topics::RESULT,
];
const RESULT_INDEX: usize = 8;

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
    let scenario = Scenario::resolve(args.scenario.as_deref(), args.case.as_deref(), args.seed)
        .map_err(Exit::usage)?;
    let launch = Launch::new("recorder", ros)?;
    let mut params = ParamTable::new();
    params
        .string("output", &args.output.display().to_string())
        .string("scenario_name", &scenario.name)
        .string("case", scenario.organizer.case.name())
        .unsigned("seed", scenario.seed)
        .int("grace_ms", args.grace_ms as i64);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = record(&mut node, &args, &scenario).await;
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

/// One received sample: which stream, and its payload.
type Tagged = (usize, Result<Vec<u8>, String>);

fn tagged<'a, M: Serialize + serde::de::DeserializeOwned + 'static>(
    index: usize,
    sub: &'a Subscription<M>,
) -> LocalBoxStream<'a, Tagged> {
    sub.async_stream()
        .map(move |r: Result<(M, MessageInfo), ReadError>| {
            let sample = r
                .map_err(|e| format!("not read: {e}"))
                .and_then(|(m, _)| payload(&m));
            (index, sample)
        })
        .boxed_local()
}

/// The readers, one per recorded topic.
struct Readers {
    hello: Subscription<Hello>,
    state: Subscription<WorldState>,
    moves: Subscription<Move>,
    inquiry: Subscription<CoalitionInquiry>,
    response: Subscription<InquiryResponse>,
    assignment: Subscription<CoalitionAssignment>,
    payoff_map: Subscription<PayoffMap>,
    outcome: Subscription<CoalitionOutcome>,
    result: Subscription<EpisodeResult>,
    rosout: Subscription<Log>,
}

impl Readers {
    fn create(node: &mut RosNode) -> Result<Readers, Exit> {
        Ok(Readers {
            hello: deep_subscription(node, RECORDED[0])?,
            state: deep_subscription(node, RECORDED[1])?,
            moves: deep_subscription(node, RECORDED[2])?,
            inquiry: deep_subscription(node, RECORDED[3])?,
            response: deep_subscription(node, RECORDED[4])?,
            assignment: deep_subscription(node, RECORDED[5])?,
            payoff_map: deep_subscription(node, RECORDED[6])?,
            outcome: deep_subscription(node, RECORDED[7])?,
            result: deep_subscription(node, RECORDED[RESULT_INDEX])?,
            rosout: rosout_subscription(node)?,
        })
    }

    /// The matches to wait for before the world starts: each table topic's reader against
    /// the writers every node but the world has.
    fn links<'a>(&'a self, node: &'a ros_node::ros2_client::Node, s: &Scenario) -> Links<'a> {
        let (p, e) = (s.agents.pursuers, s.agents.evaders);
        let n = |t: &Topic| writers_before_world(t, p, e);
        let mut l = Links::new();
        l.reader(node, RECORDED[0], &self.hello, n(RECORDED[0]))
            .reader(node, RECORDED[1], &self.state, n(RECORDED[1]))
            .reader(node, RECORDED[2], &self.moves, n(RECORDED[2]))
            .reader(node, RECORDED[3], &self.inquiry, n(RECORDED[3]))
            .reader(node, RECORDED[4], &self.response, n(RECORDED[4]))
            .reader(node, RECORDED[5], &self.assignment, n(RECORDED[5]))
            .reader(node, RECORDED[6], &self.payoff_map, n(RECORDED[6]))
            .reader(node, RECORDED[7], &self.outcome, n(RECORDED[7]))
            .reader(node, RECORDED[8], &self.result, n(RECORDED[8]));
        l
    }

    /// Every reader's samples, tagged with its index in [`RECORDED`] (`/rosout`: 9).
    fn streams(&self) -> Vec<LocalBoxStream<'_, Tagged>> {
        vec![
            tagged(0, &self.hello),
            tagged(1, &self.state),
            tagged(2, &self.moves),
            tagged(3, &self.inquiry),
            tagged(4, &self.response),
            tagged(5, &self.assignment),
            tagged(6, &self.payoff_map),
            tagged(7, &self.outcome),
            tagged(RESULT_INDEX, &self.result),
            tagged(RECORDED.len(), &self.rosout),
        ]
    }
}

async fn record(node: &mut RosNode, args: &Args, scenario: &Scenario) -> Result<(), Exit> {
    // The record must follow the same scenario as the nodes: its agent counts decide the
    // matches awaited, its name and obstacles go into the bag.
    let fail = |e: pursuit_bag::BagError| Exit::failure(e.to_string());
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
    for t in RECORDED {
        let name = resolved(node, t)?;
        ids.push(
            bag.add_topic(&BagTopic::from_table(t, &name))
                .map_err(fail)?,
        );
    }
    ids.push(bag.add_topic(&BagTopic::rosout()).map_err(fail)?);
    let readers = Readers::create(node)?;
    let mut samples = select_all(readers.streams());
    if let Some(f) = &args.ready_file {
        write_ready(f, &serde_json::json!({ "topics": ids.len() }))?;
    }
    let node = &*node;
    let mut links = readers.links(node.node(), scenario);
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
    let mut unread = 0u64;
    let mut last_ns = 0u64;
    let ended_by = loop {
        tokio::select! {
            _ = &mut terminated => break "a signal",
            _ = sleep_until(stop_at), if result_seen => break "the episode's result",
            _ = poll.tick(), if matched_pending => {
                if links.short().is_empty() {
                    matched_pending = false;
                    let ms = since.elapsed().as_millis();
                    if let Some(f) = &args.matched_file {
                        write_ready(f, &serde_json::json!({ "matched_after_ms": ms }))?;
                    }
                    tracing::info!("matched the writers of every node but the world after {ms} ms");
                }
            }
            Some((index, sample)) = samples.next() => match sample {
                Ok(bytes) => {
                    bag.write(ids[index], receive_ns(&mut last_ns), &bytes).map_err(fail)?;
                    if index == RESULT_INDEX && !result_seen && !args.no_stop_on_result {
                        result_seen = true;
                        stop_at = Instant::now() + Duration::from_millis(args.grace_ms);
                    }
                }
                Err(e) => {
                    unread += 1;
                    let topic = RECORDED.get(index).map_or("rosout", |t| t.name);
                    tracing::warn!("{topic}: sample {e}");
                }
            },
        }
    };
    drop(samples);
    let summary = bag.finish().map_err(fail)?;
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
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_of_the_table_is_recorded() {
        let mut recorded: Vec<&str> = RECORDED.iter().map(|t| t.name).collect();
        let mut all: Vec<&str> = topics::ALL.iter().map(|t| t.name).collect();
        recorded.sort_unstable();
        all.sort_unstable();
        assert_eq!(recorded, all);
        assert_eq!(RECORDED[RESULT_INDEX].name, topics::RESULT.name);
    }
}
