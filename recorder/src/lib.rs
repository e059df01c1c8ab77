//! What the `recorder` and `bag_play` binaries share: payloads serialized exactly as the
//! publishers serialize them, DDS endpoints of the topic table with a deep history, and
//! receive times.
//!
//! ros2-client offers no raw (untyped) subscription, so the recorder takes typed messages and
//! serializes them again with the very serializer a ros2-client publisher uses (RustDDS's
//! `CDRSerializerAdapter`, little endian, behind the encapsulation header RustDDS writes).
//! The result is the sample that was sent: tests/cdr_rclpy.rs checks it against rclpy's bytes
//! for every message type.

use pursuit_msgs::topics::{Qos, Topic};
use pursuit_msgs::{RosMessage, PACKAGE};
use ros_node::ros2_client::dds::rustdds::{no_key::SerializerAdapter, CDRSerializerAdapter};
use ros_node::ros2_client::{MessageTypeName, Name, Publisher, Subscription};
use ros_node::{Exit, RosNode};
use serde::de::DeserializeOwned;
use serde::Serialize;

pub use ros_node::ros2_client::log::Log;

/// The history depth of every recorder reader and player writer. The table's depths suit the
/// protocol's peers; a recorder that falls a few milliseconds behind a burst (a round's
/// payoff maps, forty moves in a tick) must not lose the oldest samples of a keep-last
/// history, and a player publishing at recorded pace must not overwrite unacknowledged ones.
/// Depth is not part of QoS matching, so the topics still match every peer.
pub const DEEP: i32 = 8192;

/// A topic's QoS with the deep history.
pub fn deep(q: &Qos) -> Qos {
    Qos { depth: DEEP, ..*q }
}

/// The serialized sample a ros2-client publisher sends for `message`: the encapsulation
/// header (representation identifier, options 0) and the CDR body, both from RustDDS.
pub fn payload<M: Serialize>(message: &M) -> Result<Vec<u8>, String> {
    let body = <CDRSerializerAdapter<M> as SerializerAdapter<M>>::to_bytes(message)
        .map_err(|e| format!("cannot serialize: {e}"))?;
    let id = <CDRSerializerAdapter<M> as SerializerAdapter<M>>::output_encoding();
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&id.to_bytes());
    // RustDDS's writers set the representation options to zero (RTPS 2.3, 10.5).
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// When a sample arrived (ns since the epoch): the moment the recorder takes it from its
/// reader, which is also when it is written. So the bag's log times follow its recorded
/// order, and a player that plays by log time (as `ros2 bag play` does) keeps that order; the
/// readers' own reception stamps, taken on RustDDS's threads, interleave differently across
/// writers.
pub fn receive_ns(last: &mut u64) -> u64 {
    // Never backwards, even if the wall clock is stepped during the recording.
    *last = now_ns().max(*last);
    *last
}

pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn dds_topic(
    node: &RosNode,
    name: &str,
    type_name: MessageTypeName,
    qos: &Qos,
) -> Result<ros_node::ros2_client::dds::rustdds::Topic, Exit> {
    let parsed =
        Name::parse(name).map_err(|e| Exit::usage(format!("bad topic name {name}: {e}")))?;
    node.node()
        .create_topic(&parsed, type_name, &ros_node::qos::profile(qos))
        .map_err(|e| Exit::failure(format!("cannot create topic {name}: {e}")))
}

fn check_type<M: RosMessage>(topic: &Topic) -> Result<(), Exit> {
    if M::TYPE_NAME == topic.type_name {
        Ok(())
    } else {
        Err(Exit::failure(format!(
            "topic {} carries {}, not {}",
            topic.name,
            topic.type_name,
            M::TYPE_NAME
        )))
    }
}

/// A reader of a table topic (under the node's namespace and remaps) with the deep history.
pub fn deep_subscription<M: RosMessage + DeserializeOwned + 'static>(
    node: &mut RosNode,
    topic: &Topic,
) -> Result<Subscription<M>, Exit> {
    check_type::<M>(topic)?;
    let name = resolved(node, topic)?;
    let qos = deep(&topic.qos);
    let t = dds_topic(
        node,
        &name,
        MessageTypeName::new(PACKAGE, M::TYPE_NAME),
        &qos,
    )?;
    node.node_mut()
        .create_subscription(&t, Some(ros_node::qos::profile(&qos)))
        .map_err(|e| Exit::failure(format!("cannot subscribe to {name}: {e}")))
}

/// A writer of a table topic's type under `name` (a bag's recorded name), with the deep
/// history: the player's.
pub fn deep_publisher<M: RosMessage + Serialize>(
    node: &mut RosNode,
    topic: &Topic,
    name: &str,
) -> Result<Publisher<M>, Exit> {
    check_type::<M>(topic)?;
    let qos = deep(&topic.qos);
    let t = dds_topic(
        node,
        name,
        MessageTypeName::new(PACKAGE, M::TYPE_NAME),
        &qos,
    )?;
    node.node_mut()
        .create_publisher(&t, Some(ros_node::qos::profile(&qos)))
        .map_err(|e| Exit::failure(format!("cannot publish on {name}: {e}")))
}

/// `/rosout`'s QoS as the bag records it, as table data (reliable, transient local), deep.
fn rosout_qos() -> Qos {
    let q = pursuit_bag::topics::ROSOUT_QOS;
    Qos {
        reliability: q.reliability,
        durability: q.durability,
        depth: DEEP,
    }
}

/// A reader of `/rosout`. Transient local, so a node's last line from before the match is
/// delivered too.
pub fn rosout_subscription(node: &mut RosNode) -> Result<Subscription<Log>, Exit> {
    let qos = rosout_qos();
    let t = dds_topic(
        node,
        pursuit_bag::topics::ROSOUT,
        MessageTypeName::new("rcl_interfaces", "Log"),
        &qos,
    )?;
    node.node_mut()
        .create_subscription(&t, Some(ros_node::qos::profile(&qos)))
        .map_err(|e| Exit::failure(format!("cannot subscribe to /rosout: {e}")))
}

/// A writer of `/rosout` (the player's).
pub fn rosout_publisher(node: &mut RosNode) -> Result<Publisher<Log>, Exit> {
    let qos = rosout_qos();
    let t = dds_topic(
        node,
        pursuit_bag::topics::ROSOUT,
        MessageTypeName::new("rcl_interfaces", "Log"),
        &qos,
    )?;
    node.node_mut()
        .create_publisher(&t, Some(ros_node::qos::profile(&qos)))
        .map_err(|e| Exit::failure(format!("cannot publish on /rosout: {e}")))
}

/// The fully qualified name of a table topic for this node.
pub fn resolved(node: &RosNode, topic: &Topic) -> Result<String, Exit> {
    node.topic_name(topic)
        .map_err(|e| Exit::usage(e.to_string()))
}

/// How many writers of `topic` the nodes other than the world have in an episode of
/// `pursuers` and `evaders`, read from the topic table's `publishers` column. The world starts
/// last when recording (run_scenario.sh --record), so the recorder can be matched with every
/// other node's writers before the episode's first message.
pub fn writers_before_world(topic: &Topic, pursuers: u32, evaders: u32) -> usize {
    topic
        .publishers
        .split(',')
        .map(|who| match who.trim() {
            "organizer" => 1,
            "pursuers" => pursuers as usize,
            "evaders" => evaders as usize,
            _ => 0,
        })
        .sum()
}

/// The scenario record of a bag (see `pursuit_bag::episode`) for a resolved scenario.
pub fn scenario_record(scenario: &world::Scenario) -> pursuit_bag::episode::ScenarioRecord {
    let w = &scenario.world;
    let obstacles: Vec<world::Cell> = w
        .obstacles
        .iter()
        .map(|[x, y]| world::Cell::new(*x, *y))
        .collect();
    // The grid's own list (in cell order, off-grid entries dropped), as the trace header has it.
    let grid = world::Grid::with_obstacles(w.width, w.height, &obstacles);
    pursuit_bag::episode::ScenarioRecord {
        name: scenario.name.clone(),
        case: scenario.organizer.case.name().to_string(),
        seed: scenario.seed,
        width: w.width,
        height: w.height,
        pursuers: scenario.agents.pursuers,
        evaders: scenario.agents.evaders,
        obstacles: grid.obstacle_cells().iter().map(|c| [c.x, c.y]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{Hello, WorldState};

    #[test]
    fn the_publisher_serializer_is_the_bag_codec() {
        let h = Hello {
            role: 1,
            id: 3,
            node_name: "/organizer".into(),
        };
        assert_eq!(payload(&h).unwrap(), pursuit_bag::cdr::encode(&h).unwrap());
        let s = WorldState::default();
        assert_eq!(payload(&s).unwrap(), pursuit_bag::cdr::encode(&s).unwrap());
        assert_eq!(payload(&s).unwrap()[..4], pursuit_bag::cdr::CDR_LE_HEADER);
    }

    #[test]
    fn writers_come_from_the_table() {
        use pursuit_msgs::topics;
        assert_eq!(writers_before_world(&topics::HELLO, 33, 9), 43);
        assert_eq!(writers_before_world(&topics::MOVES, 33, 9), 42);
        assert_eq!(writers_before_world(&topics::RESPONSE, 33, 9), 33);
        assert_eq!(writers_before_world(&topics::PAYOFF_MAP, 33, 9), 1);
        assert_eq!(writers_before_world(&topics::WORLD_STATE, 33, 9), 0);
        assert_eq!(writers_before_world(&topics::RESULT, 33, 9), 0);
    }

    #[test]
    fn the_scenario_record_lists_the_grid_obstacles() {
        let mut s = world::Scenario::paper();
        s.world.obstacles = vec![[3, 1], [1, 1], [500, 500]];
        let r = scenario_record(&s);
        assert_eq!(r.obstacles, vec![[1, 1], [3, 1]]);
        assert_eq!(r.pursuers, s.agents.pursuers);
    }
}
