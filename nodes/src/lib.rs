//! What the node binaries share beyond `ros_node`: each role's parameters, hosting one
//! agent or several of a role in a process, the bag recorder (hosted by its own binary or by
//! the world's process), and what the recorder and the player share.

pub mod bag;
pub mod cpu;
pub mod params;
pub mod recorder;

use ros_node::pump;
use ros_node::{Common, Exit, Launch, ParamTable, RosNode};
use std::time::Duration;
use world::driver::Driver;

/// Serves the `role` agents `ids` (of `count` in the scenario), one ROS 2 node
/// `<role>_<id>` each on the process's one participant: `params_of` fills each node's
/// parameters besides `agent_id`, `driver_of` makes its driver from its id and node.
pub fn serve_agents(
    role: &str,
    ids: &[u32],
    count: u32,
    launch: &Launch,
    common: &Common,
    params_of: &dyn Fn(&mut ParamTable),
    driver_of: &dyn Fn(u32, &RosNode) -> Box<dyn Driver>,
) -> Result<(), Exit> {
    if let Some(id) = ids.iter().find(|id| **id >= count) {
        return Err(Exit::usage(format!(
            "{role} id {id} is out of range: the scenario has {count} {role}s"
        )));
    }
    let nodes: Vec<(String, ParamTable)> = ids
        .iter()
        .map(|&id| {
            let mut params = ParamTable::new();
            params.int("agent_id", i64::from(id));
            params_of(&mut params);
            (format!("{role}_{id}"), params)
        })
        .collect();
    serve(launch, common, &nodes, &|i, node| driver_of(ids[i], node))
}

/// Hosts `nodes` on the process's one participant, a driver on each (`driver_of` gets the
/// node's index and the node), until every driver is done: no trace, checkpoint or hold, and
/// no linger (only the world has those). The first failure among the drivers is the exit.
pub fn serve(
    launch: &Launch,
    common: &Common,
    nodes: &[(String, ParamTable)],
    driver_of: &dyn Fn(usize, &RosNode) -> Box<dyn Driver>,
) -> Result<(), Exit> {
    let pumped = pump::host(
        launch,
        common,
        nodes,
        driver_of,
        pump::Files::default(),
        None,
        Duration::ZERO,
    )?;
    pumped.failure().map_or(Ok(()), Err)
}

/// The process's own name in the log: the node's when it hosts one, else the role's plural.
pub fn process_name(role: &str, ids: &[u32]) -> String {
    match ids {
        [id] => format!("{role}_{id}"),
        _ => format!("{role}s"),
    }
}
