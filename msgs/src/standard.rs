//! The standard ROS 2 types the package's own messages contain (`std_msgs/Header` in
//! `WorldState`, and its `builtin_interfaces/Time`), laid out as Jazzy/Kilted declare them.
//! They live here, not in `ros_std_msgs` (which re-exports them), because the generated
//! messages need them and that crate depends on this one. `msg/*.msg` names them `pkg/Type`;
//! the generator maps that to `crate::pkg::Type` (the modules below, re-exported from the crate
//! root).

pub mod builtin_interfaces {
    use crate::RosMessage;

    /// `builtin_interfaces/msg/Time`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
    #[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
    pub struct Time {
        pub sec: i32,
        pub nanosec: u32,
    }

    impl RosMessage for Time {
        const PACKAGE: &'static str = "builtin_interfaces";
        const TYPE_NAME: &'static str = "Time";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("sec", "int32"), ("nanosec", "uint32")];
    }

    impl Time {
        /// A time from nanoseconds since the epoch (rcl's conversion: whole seconds and the
        /// remaining nanoseconds; times before 1970 or after 2038 saturate).
        pub fn from_nanos(ns: u128) -> Self {
            let sec = (ns / 1_000_000_000).min(i32::MAX as u128) as i32;
            Self {
                sec,
                nanosec: (ns % 1_000_000_000) as u32,
            }
        }

        /// The time as nanoseconds since the epoch (negative seconds count as zero).
        pub fn as_nanos(&self) -> u128 {
            u128::from(self.sec.max(0) as u32) * 1_000_000_000 + u128::from(self.nanosec)
        }
    }
}

pub mod std_msgs {
    use super::builtin_interfaces::Time;
    use crate::RosMessage;

    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
    #[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
    pub struct Header {
        pub stamp: Time,
        pub frame_id: String,
    }

    impl RosMessage for Header {
        const PACKAGE: &'static str = "std_msgs";
        const TYPE_NAME: &'static str = "Header";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("stamp", "builtin_interfaces/Time"), ("frame_id", "string")];
    }

    impl Header {
        /// The frame of every stamped message of the package: the grid's.
        pub const MAP_FRAME: &'static str = "map";

        /// A header in the `map` frame.
        pub fn map(stamp: Time) -> Self {
            Self {
                stamp,
                frame_id: Self::MAP_FRAME.to_string(),
            }
        }
    }
}
