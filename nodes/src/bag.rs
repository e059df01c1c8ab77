//! What the `recorder` and `bag_play` binaries share: the types a bag may hold, payloads
//! serialized exactly as the publishers serialize them, the deep history of their endpoints,
//! the writers every node has, and receive times.
//!
//! ros2-client offers no raw (untyped) subscription, so the recorder takes typed messages and
//! serializes them again with the very serializer a ros2-client publisher uses (RustDDS's
//! `CDRSerializerAdapter`, little endian, behind the encapsulation header RustDDS writes).
//! The result is the sample that was sent: nodes/tests/recorded_cdr.rs checks it against
//! rclpy's bytes for every message type.

use pursuit_msgs::topics::{self, Qos, Topic};
use pursuit_msgs::{
    CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello, InquiryResponse,
    Move, PayoffMap, RejectionCounts, RosMessage, WorldState,
};
use ros_node::ros2_client::dds::rustdds::{no_key::SerializerAdapter, CDRSerializerAdapter};
use ros_node::ros2_client::MessageTypeName;
use ros_std_msgs::nav_msgs::OccupancyGrid;
use ros_std_msgs::rosgraph_msgs::Clock;
use ros_std_msgs::tf2_msgs::TFMessage;
use ros_std_msgs::visualization_msgs::MarkerArray;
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

/// `/rosout`'s QoS as the bag records it (reliable, transient local), deep.
pub fn rosout_qos() -> Qos {
    let q = pursuit_bag::topics::ROSOUT_QOS;
    Qos {
        reliability: q.reliability,
        durability: q.durability,
        depth: DEEP,
    }
}

/// Something to do with one message type, whatever it is: [`with_type`] calls `of` with the
/// Rust type of a bag's type name.
pub trait OfType {
    type Out;
    fn of<M: Serialize + DeserializeOwned + 'static>(self, type_name: MessageTypeName)
        -> Self::Out;
}

macro_rules! pursuit_type {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// `f` with the `pursuit_msgs` type called `bare`, or `f` back.
        fn pursuit_type<F: OfType>(bare: &str, f: F) -> Result<F::Out, F> {
            $(if bare == <$ty as RosMessage>::TYPE_NAME {
                return Ok(f.of::<$ty>(MessageTypeName::new(
                    <$ty as RosMessage>::PACKAGE,
                    bare,
                )));
            })*
            Err(f)
        }
    };
}

pursuit_msgs::with_every_message!(pursuit_type);

/// Calls `f` with the Rust type of `type_name` (`pkg/msg/Type`): a message of the topic
/// table, a type of the visualizer's topics, `/clock`'s or `/rosout`'s; `None` for any other.
pub fn with_type<F: OfType>(type_name: &str, f: F) -> Option<F::Out> {
    let (pkg, bare) = type_name.split_once("/msg/")?;
    let name = MessageTypeName::new(pkg, bare);
    match (pkg, bare) {
        (pursuit_msgs::PACKAGE, _) => pursuit_type(bare, f).ok(),
        (MarkerArray::PACKAGE, MarkerArray::TYPE_NAME) => Some(f.of::<MarkerArray>(name)),
        (OccupancyGrid::PACKAGE, OccupancyGrid::TYPE_NAME) => Some(f.of::<OccupancyGrid>(name)),
        (TFMessage::PACKAGE, TFMessage::TYPE_NAME) => Some(f.of::<TFMessage>(name)),
        (Clock::PACKAGE, Clock::TYPE_NAME) => Some(f.of::<Clock>(name)),
        ("rcl_interfaces", "Log") => Some(f.of::<Log>(name)),
        _ => None,
    }
}

/// The QoS the publishers of a type offer, by its table topic (the protocol's, the
/// visualizer's and `/clock`'s types each have one QoS) or `/rosout`'s; deep.
pub fn played_qos(type_name: &str) -> Option<Qos> {
    if type_name == pursuit_bag::topics::ROSOUT_TYPE {
        return Some(rosout_qos());
    }
    topics::ALL
        .iter()
        .chain(topics::VIZ)
        .chain([&topics::CLOCK])
        .find(|t| pursuit_bag::topics::type_of(t) == type_name)
        .map(|t| deep(&t.qos))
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

/// The nodes of an episode whose writers a recorder waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Nodes {
    pub pursuers: u32,
    pub evaders: u32,
    /// Whether the visualizer runs.
    pub visualizer: bool,
}

impl Nodes {
    /// How many writers of `topic` the episode's nodes have, read from the topic table's
    /// `publishers` column. Each node has its own writers, whichever process hosts it (a
    /// composed process's nodes share a participant, not their endpoints), so the count does
    /// not depend on the layout.
    pub fn writers_of(&self, topic: &Topic) -> usize {
        topic
            .publishers
            .split(',')
            .map(|who| match who.trim() {
                "world" | "organizer" => 1,
                "pursuers" => self.pursuers as usize,
                "evaders" => self.evaders as usize,
                "visualizer" => usize::from(self.visualizer),
                _ => 0,
            })
            .sum()
    }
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
        let paper = Nodes {
            pursuers: 33,
            evaders: 9,
            visualizer: false,
        };
        assert_eq!(paper.writers_of(&topics::HELLO), 43);
        assert_eq!(paper.writers_of(&topics::MOVES), 42);
        assert_eq!(paper.writers_of(&topics::RESPONSE), 33);
        assert_eq!(paper.writers_of(&topics::PAYOFF_MAP), 1);
        assert_eq!(paper.writers_of(&topics::WORLD_STATE), 1);
        assert_eq!(paper.writers_of(&topics::RESULT), 1);
        assert_eq!(paper.writers_of(&topics::MARKERS), 0);
        assert_eq!(paper.writers_of(&topics::CLOCK), 1);
        let viz = Nodes {
            visualizer: true,
            ..paper
        };
        for t in topics::VIZ {
            assert_eq!(viz.writers_of(t), 1, "{}", t.name);
        }
    }

    /// Names which type `with_type` picked.
    struct Name;
    impl OfType for Name {
        type Out = String;
        fn of<M: Serialize + DeserializeOwned + 'static>(self, t: MessageTypeName) -> String {
            format!(
                "{}/{} {}",
                t.package_name(),
                t.type_name(),
                std::any::type_name::<M>()
            )
        }
    }

    #[test]
    fn every_recorded_type_has_its_rust_type_and_qos() {
        for t in topics::ALL
            .iter()
            .chain(topics::VIZ)
            .chain([&topics::CLOCK])
        {
            let ty = pursuit_bag::topics::type_of(t);
            let picked = with_type(&ty, Name).unwrap_or_else(|| panic!("{ty}"));
            assert!(picked.ends_with(t.type_name), "{ty}: {picked}");
            assert_eq!(
                played_qos(&ty).map(|q| q.durability),
                Some(t.qos.durability)
            );
        }
        assert!(with_type("rcl_interfaces/msg/Log", Name).is_some());
        assert!(played_qos("rcl_interfaces/msg/Log").is_some());
        assert!(with_type("std_msgs/msg/String", Name).is_none());
        assert!(with_type("pursuit_msgs/msg/Nope", Name).is_none());
        assert!(with_type("nonsense", Name).is_none());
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
