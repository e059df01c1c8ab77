//! What the node binaries share beyond `ros_node`: each role's parameters, hosting one
//! agent or several of a role in a process, and what the bag recorder and player share.

pub mod bag;
pub mod cpu;
pub mod params;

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
    let make = |i: usize, node: &RosNode| driver_of(ids[i], node);
    let pumped = pump::host(
        launch,
        common,
        &nodes,
        &make,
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
