//! Plays a bag back onto DDS: every recorded message of the pursuit topics, the visualizer's
//! topics and `/rosout`, republished under its recorded topic name with the table's QoS, at
//! the recorded pace (scaled by `--rate`). The `experiments` runner builds no DDS, so playing
//! lives here; `experiments replay` checks a bag without any network (docs/BAGS.md). Like the
//! recorder it is no protocol role and runs its own loop.

use clap::Parser;
use pursuit_bag::{cdr, Bag};
use pursuit_msgs::topics::Qos;
use pursuit_nodes::bag::{played_qos, with_type, OfType};
use ros_node::ros2_client::{MessageTypeName, Node, Publisher};
use ros_node::{Exit, Launch, Links, NodeError, ParamTable, RosNode};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use tokio::time::{sleep, sleep_until, Instant};

#[derive(Debug, Parser)]
#[command(
    name = "bag_play",
    about = "Publishes a recorded bag's topics and /rosout again at the recorded pace",
    after_help = "ROS arguments go after --ros-args. See docs/BAGS.md."
)]
struct Args {
    /// The bag: its directory or its .mcap file.
    bag: PathBuf,
    /// Pace relative to the recording: 2 plays twice as fast, 0.5 at half speed.
    #[arg(long, value_name = "R", default_value_t = 1.0)]
    rate: f64,
    /// Play only this topic (repeatable; recorded names, e.g. /pursuit/world_state).
    #[arg(long = "topic", value_name = "NAME")]
    topics: Vec<String>,
    /// Before the first message, wait until every pursuit topic played has a subscriber
    /// (`/rosout` is not waited for: its readers are consoles that come and go).
    #[arg(long)]
    wait_for_subscribers: bool,
    /// How long --wait-for-subscribers waits, in seconds.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    wait_timeout_s: f64,
    /// After the last message, stay this long so reliable readers get what they miss.
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    linger_ms: u64,
}

fn main() -> ExitCode {
    ros_node::finish("bag_play", run())
}

/// One message to play: which writer, when (relative to the first), what.
struct Scheduled {
    writer: usize,
    at_ns: u64,
    payload: Vec<u8>,
}

fn run() -> Result<(), Exit> {
    let (args, mut ros) = ros_node::parse_command_line::<Args>()?;
    // A player's own log lines would mix with the /rosout it plays.
    ros.rosout_logs = Some(false);
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(Exit::usage(format!(
            "--rate must be a positive number (got {})",
            args.rate
        )));
    }
    if !(args.wait_timeout_s.is_finite() && args.wait_timeout_s > 0.0) {
        return Err(Exit::usage("--wait-timeout-s must be positive"));
    }
    // The bag is read whole before DDS starts: a bad bag costs no discovery.
    let bag = Bag::open(&args.bag).map_err(|e| Exit::failure(e.to_string()))?;
    let (names, plan) = schedule(&bag, &args.topics)?;
    let launch = Launch::new("bag_play", ros)?;
    let mut params = ParamTable::new();
    params
        .string("bag", &args.bag.display().to_string())
        .double("rate", args.rate);
    pursuit_nodes::params::describe(&mut params, pursuit_nodes::params::PLAYER);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = play(&mut node, &args, &names, &plan, launch.startup()).await;
        node.shutdown().await;
        result
    })
}

/// The topics to play (recorded name and type) and the messages in recorded order.
#[allow(clippy::type_complexity)]
fn schedule(bag: &Bag, only: &[String]) -> Result<(Vec<(String, String)>, Vec<Scheduled>), Exit> {
    let mut names: Vec<(String, String)> = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    let mut plan = Vec::new();
    let mut skipped: BTreeMap<String, u64> = BTreeMap::new();
    for m in bag.messages() {
        let m = m.map_err(|e| Exit::failure(e.to_string()))?;
        if !only.is_empty() && !only.iter().any(|t| t == m.topic()) {
            continue;
        }
        if played_qos(m.type_name()).is_none() {
            *skipped
                .entry(format!("{} ({})", m.topic(), m.type_name()))
                .or_default() += 1;
            continue;
        }
        let writer = *index.entry(m.topic().to_string()).or_insert_with(|| {
            names.push((m.topic().to_string(), m.type_name().to_string()));
            names.len() - 1
        });
        plan.push(Scheduled {
            writer,
            at_ns: m.log_time(),
            payload: m.data().to_vec(),
        });
    }
    for (t, n) in skipped {
        tracing::warn!("{t}: {n} messages skipped, not a type of the pursuit");
    }
    for t in only {
        if !index.contains_key(t) {
            return Err(Exit::usage(format!(
                "the bag has no messages on --topic {t}"
            )));
        }
    }
    // Recorded order is receive order per reader; across topics the receive times decide.
    plan.sort_by_key(|s| s.at_ns);
    Ok((names, plan))
}

/// A writer of one played topic, whatever its type: it publishes recorded payloads.
trait Outlet {
    fn publish(&self, payload: &[u8]) -> Result<(), String>;
    fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, name: &str);
}

impl<M: Serialize + DeserializeOwned> Outlet for Publisher<M> {
    /// Decodes the payload as the publisher's type and publishes it.
    fn publish(&self, payload: &[u8]) -> Result<(), String> {
        let m: M = cdr::decode(payload).map_err(|e| e.to_string())?;
        Publisher::publish(self, m).map_err(|e| format!("not published: {e}"))
    }

    fn link<'a>(&'a self, links: &mut Links<'a>, node: &'a Node, name: &str) {
        links.writer_named(node, name, self, 1);
    }
}

/// Creates the deep writer of one played topic under its recorded name.
struct Advertise<'a> {
    node: &'a mut RosNode,
    name: &'a str,
    qos: Qos,
}

impl OfType for Advertise<'_> {
    type Out = Result<Box<dyn Outlet>, NodeError>;
    fn of<M: Serialize + DeserializeOwned + 'static>(
        self,
        type_name: MessageTypeName,
    ) -> Self::Out {
        let p = self
            .node
            .publisher_as::<M>(self.name, type_name, &self.qos)?;
        Ok(Box::new(p))
    }
}

/// The writer of a recorded topic.
fn outlet(node: &mut RosNode, name: &str, type_name: &str) -> Result<Box<dyn Outlet>, Exit> {
    let unknown = || Exit::failure(format!("{name}: no writer for {type_name}"));
    let qos = played_qos(type_name).ok_or_else(unknown)?;
    with_type(type_name, Advertise { node, name, qos })
        .ok_or_else(unknown)?
        .map_err(|e| Exit::failure(e.to_string()))
}

async fn play(
    node: &mut RosNode,
    args: &Args,
    names: &[(String, String)],
    plan: &[Scheduled],
    startup: &ros_node::startup::StartupWatch,
) -> Result<(), Exit> {
    let writers: Vec<Box<dyn Outlet>> = names
        .iter()
        .map(|(name, ty)| outlet(node, name, ty))
        .collect::<Result<_, _>>()?;
    startup.up();
    let terminated = ros_node::terminated();
    tokio::pin!(terminated);
    if args.wait_for_subscribers {
        let mut links = Links::new();
        for (w, (name, ty)) in writers.iter().zip(names) {
            // Not /rosout: its readers are consoles that come and go.
            if ty != pursuit_bag::topics::ROSOUT_TYPE {
                w.link(&mut links, node.node(), name);
            }
        }
        let limit = Duration::from_secs_f64(args.wait_timeout_s);
        let short = tokio::select! {
            code = &mut terminated => return Err(Exit::quiet(code)),
            short = links.wait(limit) => short,
        };
        if !short.is_empty() {
            return Err(Exit::failure(format!(
                "no subscriber after {} s: {}",
                args.wait_timeout_s,
                short.join(", ")
            )));
        }
    }
    tracing::info!(
        "playing {} messages on {} topics at rate {}",
        plan.len(),
        writers.len(),
        args.rate
    );
    let start = Instant::now();
    let first = plan.first().map_or(0, |s| s.at_ns);
    let mut failed = 0u64;
    for s in plan {
        let offset = Duration::from_nanos(s.at_ns - first).div_f64(args.rate);
        tokio::select! {
            code = &mut terminated => return Err(Exit::quiet(code)),
            _ = sleep_until(start + offset) => {}
        }
        if let Err(e) = writers[s.writer].publish(&s.payload) {
            failed += 1;
            tracing::warn!("{}: {e}", names[s.writer].0);
        }
    }
    let took = start.elapsed();
    tokio::select! {
        code = &mut terminated => return Err(Exit::quiet(code)),
        _ = sleep(Duration::from_millis(args.linger_ms)) => {}
    }
    tracing::info!(
        "played {} messages in {:.3} s{}",
        plan.len() as u64 - failed,
        took.as_secs_f64(),
        if failed > 0 {
            format!("; {failed} could not be published")
        } else {
            String::new()
        }
    );
    if failed > 0 {
        return Err(Exit::failure(format!(
            "{failed} messages could not be published"
        )));
    }
    Ok(())
}
