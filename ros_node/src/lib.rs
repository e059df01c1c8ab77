//! The ROS 2 plumbing the four node binaries (world, organizer, pursuer, evader) share, on top
//! of ros2-client: what rcl would do for a C++ or Python node and ros2-client leaves to its
//! user. `--ros-args` (namespace, node name, remaps, parameters, log level), `ROS_DOMAIN_ID`
//! and the localhost-only switches, DDS Security from ROS 2's variables (`security`), QoS and typed endpoints from the topic table, declared
//! parameters behind the parameter services, logging to stderr and /rosout, the hello
//! handshake's links, and the pump that runs the role drivers over DDS. The binaries are thin
//! shells around the drivers; everything about being a ROS node lives here.

pub mod cli;
pub mod env;
pub mod launch;
pub mod links;
pub mod logging;
pub mod names;
pub mod node;
pub mod param_service;
pub mod params;
pub mod pump;
pub mod qos;
pub mod ros_args;
pub mod security;
pub mod startup;
pub mod stats;
pub mod type_service;

pub use cli::{
    agent_id, agent_ids, finish, parse_command_line, runtime, terminated, Common, CommonArgs, Exit,
};
pub use env::DdsEnv;
pub use launch::Launch;
pub use links::{links_limit, settle, Links};
pub use node::{publisher_id, sample, NodeError, RosNode};
pub use params::{Overrides, ParamTable};
pub use ros_args::{split_ros_args, RosArgs, RosArgsError};
pub use stats::Stamps;

/// ros2-client, re-exported so the binaries use the very version this crate was built with.
pub use ros2_client;
