//! Pursuer nodes: the pursuer's driver (`pursuer::PursuerDriver`: the machine, the hello and
//! the watch on the world) on DDS through the pump. One process hosts one pursuer (`--id N`,
//! the paper's shape) or several (`--ids 0-32`), each its own ROS 2 node `pursuer_<id>` on
//! the process's one DDS participant, like the nodes of a component container.

use clap::Parser;
use pursuer::{MemoStore, PursuerDriver};
use ros_node::{CommonArgs, Exit, Launch};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(
    name = "pursuer",
    about = "Pursuers as ROS 2 nodes (node name pursuer_<id>): one per process, or several",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    /// Which pursuer this is (0-based, below the scenario's pursuer count). Parameter `agent_id`.
    #[arg(long, value_name = "N")]
    id: Option<u32>,
    /// Host these pursuers in this process, one node each (e.g. `0-32` or `0,3,5-7`).
    #[arg(long, value_name = "LIST")]
    ids: Option<String>,
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("pursuer", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let ids = ros_node::agent_ids(args.id, args.ids.as_deref(), &ros, "pursuer")?;
    let launch = Launch::new(&pursuit_nodes::process_name("pursuer", &ids), ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let plan = common.load_plan()?;
    let scenario = plan.scenario(0);
    // The process is its pursuers' host: one store of memos for every pursuer it runs.
    let memos = MemoStore::new();
    pursuit_nodes::serve_agents(
        "pursuer",
        &ids,
        scenario.agents.pursuers,
        &launch,
        &common,
        &|params| pursuit_nodes::params::pursuer(params, &common, &scenario),
        &|id, node| {
            Box::new(PursuerDriver::new(
                plan.clone(),
                id,
                common.timeouts(),
                &node.fully_qualified_name(),
                Instant::now(),
                memos.clone(),
            ))
        },
    )
}
