//! Every topic of the system, its message type and its QoS, in one place. The node binaries
//! build their DDS readers and writers from this table and the docs' topic table is this table.
//!
//! QoS is plain data here (the interface crate does not depend on a DDS stack); `ros_node`
//! turns it into ros2-client QoS policies.

/// Reliability of a topic's writers and readers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// Durability: volatile topics rely on the protocol's re-sends; transient-local ones hand the
/// last samples to late joiners (the result, so a late `ros2 topic echo` still sees it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// A topic's QoS: reliability, durability and keep-last history depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub depth: i32,
}

/// One topic: its name (relative, so a node namespace applies), type (package and name), QoS,
/// publishers and subscribers (for documentation and the graph checks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    pub name: &'static str,
    /// The type's package: `pursuit_msgs` for the protocol, a standard package for the
    /// visualization topics.
    pub package: &'static str,
    pub type_name: &'static str,
    pub qos: Qos,
    pub publishers: &'static str,
    pub subscribers: &'static str,
}

/// Keyless topics share one history across all writers, so readers of many-writer topics need
/// a depth of at least the number of writers (45 in the paper's setup) plus re-sends.
const MANY_WRITERS_DEPTH: i32 = 256;

const STATE_QOS: Qos = Qos {
    reliability: Reliability::Reliable,
    durability: Durability::Volatile,
    depth: 8,
};
/// The lockstep itself, a state per tick and a move per agent and tick, is best effort: the
/// world re-publishes a state whose moves are late and every agent answers a repeated state
/// with the move it chose, so a lost state or move costs one re-send gap (a few ms). Reliable
/// QoS would add an acknowledgement per sample and reader (half the datagrams of a tick) and,
/// delivering each writer's samples in order, hold a re-sent state back behind a lost one
/// until DDS repairs it on its next heartbeat (up to 100 ms).
const TICK_QOS: Qos = Qos {
    reliability: Reliability::BestEffort,
    durability: Durability::Volatile,
    depth: 8,
};
const MOVES_QOS: Qos = Qos {
    reliability: Reliability::BestEffort,
    durability: Durability::Volatile,
    depth: MANY_WRITERS_DEPTH,
};
const MANY_QOS: Qos = Qos {
    reliability: Reliability::Reliable,
    durability: Durability::Volatile,
    depth: MANY_WRITERS_DEPTH,
};
const LATCHED_QOS: Qos = Qos {
    reliability: Reliability::Reliable,
    durability: Durability::TransientLocal,
    depth: 4,
};

pub const HELLO: Topic = Topic {
    name: "pursuit/hello",
    package: crate::PACKAGE,
    type_name: "Hello",
    qos: MANY_QOS,
    publishers: "organizer, pursuers, evaders",
    subscribers: "world",
};
pub const WORLD_STATE: Topic = Topic {
    name: "pursuit/world_state",
    package: crate::PACKAGE,
    type_name: "WorldState",
    qos: TICK_QOS,
    publishers: "world",
    subscribers: "organizer, pursuers, evaders, visualizer",
};
pub const MOVES: Topic = Topic {
    name: "pursuit/moves",
    package: crate::PACKAGE,
    type_name: "Move",
    qos: MOVES_QOS,
    publishers: "pursuers, evaders",
    subscribers: "world",
};
pub const INQUIRY: Topic = Topic {
    name: "coalition/inquiry",
    package: crate::PACKAGE,
    type_name: "CoalitionInquiry",
    qos: STATE_QOS,
    publishers: "organizer",
    subscribers: "pursuers",
};
pub const RESPONSE: Topic = Topic {
    name: "coalition/response",
    package: crate::PACKAGE,
    type_name: "InquiryResponse",
    qos: MANY_QOS,
    publishers: "pursuers",
    subscribers: "organizer",
};
pub const ASSIGNMENT: Topic = Topic {
    name: "coalition/assignment",
    package: crate::PACKAGE,
    type_name: "CoalitionAssignment",
    qos: STATE_QOS,
    publishers: "organizer",
    subscribers: "pursuers, world, visualizer",
};
pub const PAYOFF_MAP: Topic = Topic {
    name: "coalition/payoff_map",
    package: crate::PACKAGE,
    type_name: "PayoffMap",
    qos: MANY_QOS,
    publishers: "organizer",
    subscribers: "pursuers, visualizer",
};
pub const OUTCOME: Topic = Topic {
    name: "coalition/outcome",
    package: crate::PACKAGE,
    type_name: "CoalitionOutcome",
    qos: STATE_QOS,
    publishers: "organizer",
    subscribers: "pursuers",
};
pub const RESULT: Topic = Topic {
    name: "pursuit/result",
    package: crate::PACKAGE,
    type_name: "EpisodeResult",
    qos: LATCHED_QOS,
    publishers: "world",
    subscribers: "organizer, pursuers, evaders, visualizer",
};

/// The world's rejection counters (docs/RELIABILITY.md, "Hostile peers"); kept for late joiners,
/// the latest only.
pub const REJECTIONS: Topic = Topic {
    name: "pursuit/rejections",
    package: crate::PACKAGE,
    type_name: "RejectionCounts",
    qos: Qos {
        depth: 1,
        ..LATCHED_QOS
    },
    publishers: "world",
    subscribers: "nodes of none; for ros2 topic echo",
};

/// The visualizer's topics keep their last sample for late joiners (RViz's map display asks
/// for transient local by default, and a reader that asks more than the writer offers never
/// matches); a transient-local writer serves volatile readers too.
const VIZ_QOS: Qos = Qos {
    reliability: Reliability::Reliable,
    durability: Durability::TransientLocal,
    depth: 1,
};

pub const MARKERS: Topic = Topic {
    name: "pursuit/markers",
    package: "visualization_msgs",
    type_name: "MarkerArray",
    qos: VIZ_QOS,
    publishers: "visualizer",
    subscribers: "RViz, Foxglove",
};
pub const MAP: Topic = Topic {
    name: "pursuit/map",
    package: "nav_msgs",
    type_name: "OccupancyGrid",
    qos: VIZ_QOS,
    publishers: "visualizer",
    subscribers: "RViz, Foxglove",
};
/// One topic per group: [`payoff_grid_name`] gives group k's name (`pursuit/payoff/group_k`).
pub const PAYOFF_GRID: Topic = Topic {
    name: "pursuit/payoff/group_<k>",
    package: "nav_msgs",
    type_name: "OccupancyGrid",
    qos: VIZ_QOS,
    publishers: "visualizer",
    subscribers: "RViz, Foxglove",
};
/// Absolute: tf2 listens on `/tf_static` whatever the namespace. Depth 1 would drop an
/// earlier transform of another broadcaster, but the visualizer sends one message holding
/// every transform it has, as tf2's static broadcaster does.
pub const TF_STATIC: Topic = Topic {
    name: "/tf_static",
    package: "tf2_msgs",
    type_name: "TFMessage",
    qos: VIZ_QOS,
    publishers: "visualizer",
    subscribers: "RViz, Foxglove",
};

/// The name of group `group`'s payoff grid topic.
pub fn payoff_grid_name(group: u32) -> String {
    PAYOFF_GRID.name.replace("<k>", &group.to_string())
}

/// The visualizer's topics (docs/PROTOCOL.md, "Visualization"), apart from the protocol's.
pub const VIZ: &[Topic] = &[MARKERS, MAP, PAYOFF_GRID, TF_STATIC];

/// The sim time, as rclcpp's clock publisher offers it (`rclcpp::ClockQoS`: best effort, keep
/// last 1), which every `use_sim_time` subscriber (rclcpp's and rclpy's, best effort too)
/// matches.
pub const CLOCK: Topic = Topic {
    name: "/clock",
    package: "rosgraph_msgs",
    type_name: "Clock",
    qos: Qos {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 1,
    },
    publishers: "world",
    subscribers: "nodes with use_sim_time",
};

/// All topics, in the order the docs list them.
pub const ALL: &[Topic] = &[
    HELLO,
    WORLD_STATE,
    MOVES,
    INQUIRY,
    RESPONSE,
    ASSIGNMENT,
    PAYOFF_MAP,
    OUTCOME,
    RESULT,
    REJECTIONS,
];

/// The topic table as docs/PROTOCOL.md shows it (a test keeps the two equal).
pub fn markdown_table() -> String {
    table(ALL)
}

/// The visualizer's topic table as docs/PROTOCOL.md shows it.
pub fn viz_markdown_table() -> String {
    table(VIZ)
}

fn table(topics: &[Topic]) -> String {
    let mut s = String::from(
        "| topic | type | QoS | published by | subscribed by |\n|---|---|---|---|---|\n",
    );
    for t in topics {
        let rel = match t.qos.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best effort",
        };
        let dur = match t.qos.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient local",
        };
        s.push_str(&format!(
            "| `/{}` | `{}/msg/{}` | {rel}, {dur}, keep last {} | {} | {} |\n",
            t.name.trim_start_matches('/'),
            t.package,
            t.type_name,
            t.qos.depth,
            t.publishers,
            t.subscribers
        ));
    }
    s
}
