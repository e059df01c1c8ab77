//! Evader nodes: the evader's driver (`evader::EvaderDriver`: the machine, the hello and the
//! watch on the world) on DDS through the pump. One process hosts one evader (`--id N`, the
//! paper's shape) or several (`--ids 0-8`), each its own ROS 2 node `evader_<id>` on the
//! process's one DDS participant.

use clap::Parser;
use evader::EvaderDriver;
use ros_node::{CommonArgs, Exit, Launch};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(
    name = "evader",
    about = "Evaders as ROS 2 nodes (node name evader_<id>): one per process, or several",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    /// Which evader this is (0-based, below the scenario's evader count). Parameter `agent_id`.
    #[arg(long, value_name = "N")]
    id: Option<u32>,
    /// Host these evaders in this process, one node each (e.g. `0-8` or `0,3,5-7`).
    #[arg(long, value_name = "LIST")]
    ids: Option<String>,
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("evader", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let ids = ros_node::agent_ids(args.id, args.ids.as_deref(), &ros, "evader")?;
    let launch = Launch::new(&pursuit_nodes::process_name("evader", &ids), ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let plan = common.load_plan()?;
    let scenario = plan.scenario(0);
    pursuit_nodes::serve_agents(
        "evader",
        &ids,
        scenario.agents.evaders,
        &launch,
        &common,
        &|params| pursuit_nodes::params::evader(params, &common, &scenario),
        &|id, node| {
            Box::new(EvaderDriver::new(
                plan.clone(),
                id,
                common.timeouts(),
                &node.fully_qualified_name(),
                Instant::now(),
                (),
            ))
        },
    )
}
