//! Pursuer nodes: the pursuer's driver (`pursuer::PursuerDriver`: the machine, the hello and
//! the watch on the world) on DDS through the pump. One process hosts one pursuer (`--id N`,
//! the paper's shape) or several (`--ids 0-32`), each its own ROS 2 node `pursuer_<id>` on
//! the process's one DDS participant, like the nodes of a component container. With organizer
//! failover on (`organizer.failover_after_ms`), an organizer stands by beside each pursuer,
//! on the same participant, as node `organizer_standby_<id>`: it takes the organizer's role
//! when the world names its pursuer in a new epoch (docs/PROTOCOL.md, "Organizer failover").

use clap::Parser;
use organizer::{OrganizerConfig, OrganizerDriver};
use pursuer::{MemoStore, PursuerDriver};
use ros_node::{CommonArgs, Exit, Launch, ParamTable, RosNode};
use std::process::ExitCode;
use std::time::Instant;
use world::driver::Driver;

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
    if scenario.organizer.failover_after().is_some() {
        if let Some(id) = ids.iter().find(|id| **id >= scenario.agents.pursuers) {
            return Err(Exit::usage(format!(
                "pursuer id {id} is out of range: the scenario has {} pursuers",
                scenario.agents.pursuers
            )));
        }
        let config = OrganizerConfig::new(common.timeouts());
        let mut nodes: Vec<(String, ParamTable)> = Vec::new();
        for &id in &ids {
            let mut params = ParamTable::new();
            params.int("agent_id", i64::from(id));
            pursuit_nodes::params::pursuer(&mut params, &common, &scenario);
            nodes.push((format!("pursuer_{id}"), params));
        }
        for &id in &ids {
            let params = pursuit_nodes::params::organizer(
                &common,
                &scenario,
                config.resend,
                config.resend_max,
            );
            nodes.push((format!("organizer_standby_{id}"), params));
        }
        let n = ids.len();
        let driver_of = |i: usize, node: &RosNode| -> Box<dyn Driver> {
            let name = node.fully_qualified_name();
            if i < n {
                return Box::new(PursuerDriver::new(
                    plan.clone(),
                    ids[i],
                    common.timeouts(),
                    &name,
                    Instant::now(),
                    memos.clone(),
                ));
            }
            let standby =
                OrganizerDriver::standby(plan.clone(), config, &name, ids[i - n], Instant::now());
            Box::new(standby.expect("failover is on"))
        };
        return pursuit_nodes::serve(&launch, &common, &nodes, &driver_of);
    }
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
