//! The organizer node: the organizer's driver (`organizer::OrganizerDriver`: the machine, the
//! round's re-sends and its response deadline) on DDS through the pump.

use clap::Parser;
use organizer::{OrganizerConfig, OrganizerDriver};
use ros_node::{CommonArgs, Exit, Launch};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(
    name = "organizer",
    about = "The coalition organizer as a ROS 2 node: forms the pursuers' coalitions each round \
             and hands out their payoff maps",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// First re-publish of a round whose responses are missing, in ms [default: 20]; the gap
    /// then doubles up to --resend-max-ms. Parameter `resend_ms`.
    #[arg(long, value_name = "MS")]
    resend_ms: Option<u64>,
    /// Largest gap between re-publishes of one round, in ms [default: 500]. Parameter
    /// `resend_max_ms`.
    #[arg(long, value_name = "MS")]
    resend_max_ms: Option<u64>,
}

fn main() -> ExitCode {
    ros_node::finish("organizer", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let launch = Launch::new("organizer", ros)?;
    let o = &launch.overrides;
    let common = args.common.resolve(o)?;
    let usage = |e: ros_node::params::ParamError| Exit::usage(e.to_string());
    let resend = match args.resend_ms {
        Some(v) => v,
        None => o.unsigned("resend_ms").map_err(usage)?.unwrap_or(20),
    }
    .max(1);
    let resend_max = match args.resend_max_ms {
        Some(v) => v,
        None => o.unsigned("resend_max_ms").map_err(usage)?.unwrap_or(500),
    }
    .max(resend);
    let plan = common.load_plan()?;
    let scenario = plan.scenario(0);
    let config = OrganizerConfig {
        timeouts: common.timeouts(),
        resend: Duration::from_millis(resend),
        resend_max: Duration::from_millis(resend_max),
    };
    let params =
        pursuit_nodes::params::organizer(&common, &scenario, config.resend, config.resend_max);
    let nodes = [("organizer".to_string(), params)];
    let driver_of = |_: usize, node: &ros_node::RosNode| -> Box<dyn world::driver::Driver> {
        Box::new(OrganizerDriver::new(
            plan.clone(),
            config,
            &node.fully_qualified_name(),
            Instant::now(),
        ))
    };
    pursuit_nodes::serve(&launch, &common, &nodes, &driver_of)
}
