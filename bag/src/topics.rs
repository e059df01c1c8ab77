//! The topics a bag of the pursuit holds: every topic of the topic table
//! (`pursuit_msgs::topics`) and `/rosout`, each with the QoS its publishers offer.

use crate::definitions::type_hash;
use crate::qos::OfferedQos;
use pursuit_msgs::topics::{Durability, Qos, Reliability, Topic};
use std::time::Duration;

/// One topic as the bag describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopic {
    /// Fully qualified: `/pursuit/world_state`.
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub offered_qos: Vec<OfferedQos>,
    /// `RIHS01_…` or empty (see [`crate::definitions::type_hash`]).
    pub type_hash: String,
}

/// The name of the ROS log topic.
pub const ROSOUT: &str = "/rosout";
/// Its type.
pub const ROSOUT_TYPE: &str = "rcl_interfaces/msg/Log";

/// A table topic's type as a bag names it: `pkg/msg/Type`.
pub fn type_of(topic: &Topic) -> String {
    format!("{}/msg/{}", topic.package, topic.type_name)
}

/// What every ros2-client node's /rosout writer offers (`builtin_topics::rosout::QOS`):
/// reliable, transient local, keep last 1, samples live 10 s. rclcpp's differs only in depth.
pub const ROSOUT_QOS: OfferedQos = OfferedQos {
    reliability: Reliability::Reliable,
    durability: Durability::TransientLocal,
    depth: 1,
    lifespan: Some(Duration::from_secs(10)),
};

impl BagTopic {
    /// A topic of the table under its resolved name (namespace and remapping applied; for
    /// the visualizer's payoff grids, the group's own topic).
    pub fn from_table(topic: &Topic, resolved_name: &str) -> BagTopic {
        BagTopic::new(resolved_name, &type_of(topic), &topic.qos)
    }

    /// A topic of type `type_name` (`pkg/msg/Type`) whose publishers offer `qos`.
    pub fn new(name: &str, type_name: &str, qos: &Qos) -> BagTopic {
        BagTopic {
            name: name.to_string(),
            type_hash: type_hash(type_name),
            type_name: type_name.to_string(),
            offered_qos: vec![qos.into()],
        }
    }

    /// `/rosout`.
    pub fn rosout() -> BagTopic {
        BagTopic {
            name: ROSOUT.to_string(),
            type_name: ROSOUT_TYPE.to_string(),
            offered_qos: vec![ROSOUT_QOS],
            type_hash: type_hash(ROSOUT_TYPE),
        }
    }

    /// Every topic of the table at its default (root namespace) name, then `/rosout`.
    pub fn all_default() -> Vec<BagTopic> {
        pursuit_msgs::topics::ALL
            .iter()
            .map(|t| BagTopic::from_table(t, &format!("/{}", t.name)))
            .chain(std::iter::once(BagTopic::rosout()))
            .collect()
    }
}
