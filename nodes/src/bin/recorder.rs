//! The recorder as a process of its own (pursuit_nodes::recorder, docs/BAGS.md): for a run
//! recorded from another terminal. Start it first: once its readers exist it writes
//! `--ready-file`, once they have matched the writers of every node of the episode and it has
//! heard every hello `--matched-file`; `world --hold-until` that file holds the episode until
//! then (run_scenario.sh --record). run_scenario.sh --record-hosted hosts the recorder in
//! the world's process instead (`world --record`), which costs the run less.
//!
//! It stops by itself a grace period after the run's last result (a run of several episodes has
//! one per episode, `--episodes`, `--cases`), or on SIGINT/SIGTERM; either
//! way the bag is finished (MCAP summary, metadata.yaml) and the exit status is 0.

use clap::Parser;
use pursuit_bag::BagCompression;
use pursuit_nodes::recorder::{check_output, check_parent, Options, Recorder, Stop};
use ros_node::{CommonArgs, Exit, Launch, ParamTable, RosNode};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;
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
        let result = record(&mut node, &args, &scenario, results, launch.startup()).await;
        node.shutdown().await;
        result
    })
}

async fn record(
    node: &mut RosNode,
    args: &Args,
    scenario: &Scenario,
    results: u32,
    startup: &ros_node::startup::StartupWatch,
) -> Result<(), Exit> {
    let options = Options {
        output: args.output.clone(),
        compression: args.compression,
        grace: Duration::from_millis(args.grace_ms),
        stop_on_result: !args.no_stop_on_result,
        viz: args.viz,
    };
    let recorder = Recorder::open(node, &options, scenario, results).await?;
    startup.up();
    if let Some(f) = &args.ready_file {
        write_ready(f, &serde_json::json!({ "topics": recorder.topics() }))?;
    }
    let mut write_matched = |ms: u128| match &args.matched_file {
        Some(f) => write_ready(f, &serde_json::json!({ "matched_after_ms": ms })),
        None => Ok(()),
    };
    let on_matched: Option<&mut dyn FnMut(u128) -> Result<(), Exit>> =
        match args.matched_file.is_some() {
            true => Some(&mut write_matched),
            false => None,
        };
    // Alone on its participant: its own node runs the spinner and counts its matches.
    let report = recorder
        .run(node.node(), on_matched, Stop { host_done: None })
        .await?;
    let total = pursuit_nodes::cpu::total().as_secs_f64() * 1e6;
    let per = |n: u64| if n == 0 { 0.0 } else { total / n as f64 };
    pursuit_nodes::cpu::log_line(&format!(
        "{} us_per_message={:.1} us_per_state={:.1}",
        report.figures(),
        per(report.messages),
        per(report.states)
    ));
    Ok(())
}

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
