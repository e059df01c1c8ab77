//! `pursuit_msgs`: the ROS 2 interface package of the pursuit system, as Rust types.
//!
//! The `.msg` files under `msg/` are the source of truth: `build.rs` generates one serde struct
//! per file (field order = CDR wire order), so the Rust side cannot drift from what `rosidl`
//! builds for rclpy. [`topics`] names every topic and its QoS in one place.

pub mod idl;
pub mod message;
mod standard;
pub mod topics;
pub mod type_description;

/// Implemented by every generated message: its ROS type name and its fields as declared.
/// Messages of other packages (the standard types of `ros_std_msgs`) implement it too, with
/// their own [`RosMessage::PACKAGE`], so that the nodes create topics for them the same way.
pub trait RosMessage {
    /// The ROS 2 package the type belongs to.
    const PACKAGE: &'static str = PACKAGE;
    /// The bare type name, e.g. `WorldState`.
    const TYPE_NAME: &'static str;
    /// `(field name, ROS type)` in declaration order; arrays end in `[]`.
    const FIELDS: &'static [(&'static str, &'static str)];
    /// `(field name, default)` for the fields whose definition gives a default, written as
    /// rosidl writes it in a type description (`1.0`); none by default.
    const DEFAULTS: &'static [(&'static str, &'static str)] = &[];

    /// The fully qualified ROS 2 name, e.g. `pursuit_msgs/msg/WorldState`.
    fn ros_type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::TYPE_NAME)
    }
}

/// The ROS 2 package name these types belong to.
pub const PACKAGE: &str = "pursuit_msgs";

pub use message::Message;
pub use standard::{builtin_interfaces, std_msgs};

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

impl GridCell {
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }
}

/// Every message file shipped in `msg/`, for the drift tests and tools that list the package.
pub const MESSAGE_FILES: &[(&str, &str)] = &[
    ("AgentPose", include_str!("../msg/AgentPose.msg")),
    ("Coalition", include_str!("../msg/Coalition.msg")),
    (
        "CoalitionAssignment",
        include_str!("../msg/CoalitionAssignment.msg"),
    ),
    (
        "CoalitionInquiry",
        include_str!("../msg/CoalitionInquiry.msg"),
    ),
    (
        "CoalitionOutcome",
        include_str!("../msg/CoalitionOutcome.msg"),
    ),
    ("EpisodeResult", include_str!("../msg/EpisodeResult.msg")),
    ("EvaderSighting", include_str!("../msg/EvaderSighting.msg")),
    ("EvaderStatus", include_str!("../msg/EvaderStatus.msg")),
    ("GridCell", include_str!("../msg/GridCell.msg")),
    ("Hello", include_str!("../msg/Hello.msg")),
    (
        "InquiryResponse",
        include_str!("../msg/InquiryResponse.msg"),
    ),
    ("Move", include_str!("../msg/Move.msg")),
    ("PayoffMap", include_str!("../msg/PayoffMap.msg")),
    ("PursuerOutcome", include_str!("../msg/PursuerOutcome.msg")),
    ("RejectionCount", include_str!("../msg/RejectionCount.msg")),
    (
        "RejectionCounts",
        include_str!("../msg/RejectionCounts.msg"),
    ),
    ("WorldState", include_str!("../msg/WorldState.msg")),
];
