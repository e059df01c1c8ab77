//! The standard ROS 2 messages the visualizer publishes, as serde structs whose field order is
//! the Jazzy/Kilted definition's (which is the CDR wire order): `builtin_interfaces` Time and
//! Duration, `std_msgs` Header and ColorRGBA, `geometry_msgs` Point, Vector3, Quaternion, Pose,
//! Transform and TransformStamped, `sensor_msgs` CompressedImage, `visualization_msgs` Marker
//! (with Jazzy's texture, UV coordinates and mesh file fields), MarkerArray, UVCoordinate and
//! MeshFile, `nav_msgs` MapMetaData and OccupancyGrid, and `tf2_msgs` TFMessage.
//!
//! Written by hand rather than generated because the project does not ship these packages'
//! `.msg` files; `tests/cdr_rclpy.rs` checks every type byte for byte against rclpy's own
//! serialization (TFMessage, which has no wheel, against rosbags' codec), and `FIELDS` against
//! the definitions the wheels ship.
//!
//! Each type implements [`pursuit_msgs::RosMessage`] with its own package, so `ros_node`
//! creates topics for these as for the project's messages. `FIELDS` names nested types by
//! their full name (`geometry_msgs/Point`), arrays end in `[]`, as in `pursuit_msgs`.

use pursuit_msgs::RosMessage;
use serde::{Deserialize, Serialize};

pub mod builtin_interfaces {
    use super::*;

    /// `builtin_interfaces/msg/Time`, defined in `pursuit_msgs` (its `WorldState` carries one).
    pub use pursuit_msgs::builtin_interfaces::Time;

    /// `builtin_interfaces/msg/Duration`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Duration {
        pub sec: i32,
        pub nanosec: u32,
    }

    impl RosMessage for Duration {
        const PACKAGE: &'static str = "builtin_interfaces";
        const TYPE_NAME: &'static str = "Duration";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("sec", "int32"), ("nanosec", "uint32")];
    }
}

pub mod std_msgs {
    use super::*;

    /// `std_msgs/msg/Header`, defined in `pursuit_msgs` (its `WorldState` carries one).
    pub use pursuit_msgs::std_msgs::Header;

    /// `std_msgs/msg/ColorRGBA`: each channel 0..1.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct ColorRGBA {
        pub r: f32,
        pub g: f32,
        pub b: f32,
        pub a: f32,
    }

    impl RosMessage for ColorRGBA {
        const PACKAGE: &'static str = "std_msgs";
        const TYPE_NAME: &'static str = "ColorRGBA";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("r", "float32"),
            ("g", "float32"),
            ("b", "float32"),
            ("a", "float32"),
        ];
    }

    impl ColorRGBA {
        /// From 8-bit channels and an opacity.
        pub fn rgb8(r: u8, g: u8, b: u8, a: f32) -> Self {
            Self {
                r: f32::from(r) / 255.0,
                g: f32::from(g) / 255.0,
                b: f32::from(b) / 255.0,
                a,
            }
        }
    }
}

pub mod geometry_msgs {
    use super::std_msgs::Header;
    use super::*;

    /// `geometry_msgs/msg/Point`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Point {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }

    impl RosMessage for Point {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "Point";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("x", "float64"), ("y", "float64"), ("z", "float64")];
    }

    /// `geometry_msgs/msg/Vector3`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Vector3 {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }

    impl RosMessage for Vector3 {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "Vector3";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("x", "float64"), ("y", "float64"), ("z", "float64")];
    }

    /// `geometry_msgs/msg/Quaternion`. Its default is the identity (w = 1), as the .msg's
    /// default values say and rclpy builds it.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub w: f64,
    }

    impl Default for Quaternion {
        fn default() -> Self {
            Self {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }
        }
    }

    impl RosMessage for Quaternion {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "Quaternion";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("x", "float64"),
            ("y", "float64"),
            ("z", "float64"),
            ("w", "float64"),
        ];
        const DEFAULTS: &'static [(&'static str, &'static str)] =
            &[("x", "0.0"), ("y", "0.0"), ("z", "0.0"), ("w", "1.0")];
    }

    /// `geometry_msgs/msg/Pose`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Pose {
        pub position: Point,
        pub orientation: Quaternion,
    }

    impl RosMessage for Pose {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "Pose";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("position", "geometry_msgs/Point"),
            ("orientation", "geometry_msgs/Quaternion"),
        ];
    }

    /// `geometry_msgs/msg/Transform`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Transform {
        pub translation: Vector3,
        pub rotation: Quaternion,
    }

    impl RosMessage for Transform {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "Transform";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("translation", "geometry_msgs/Vector3"),
            ("rotation", "geometry_msgs/Quaternion"),
        ];
    }

    /// `geometry_msgs/msg/TransformStamped`: `header.frame_id` is the parent frame.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TransformStamped {
        pub header: Header,
        pub child_frame_id: String,
        pub transform: Transform,
    }

    impl RosMessage for TransformStamped {
        const PACKAGE: &'static str = "geometry_msgs";
        const TYPE_NAME: &'static str = "TransformStamped";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("header", "std_msgs/Header"),
            ("child_frame_id", "string"),
            ("transform", "geometry_msgs/Transform"),
        ];
    }
}

pub mod sensor_msgs {
    use super::std_msgs::Header;
    use super::*;

    /// `sensor_msgs/msg/CompressedImage` (a Marker's texture).
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct CompressedImage {
        pub header: Header,
        pub format: String,
        pub data: Vec<u8>,
    }

    impl RosMessage for CompressedImage {
        const PACKAGE: &'static str = "sensor_msgs";
        const TYPE_NAME: &'static str = "CompressedImage";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("header", "std_msgs/Header"),
            ("format", "string"),
            ("data", "uint8[]"),
        ];
    }
}

pub mod visualization_msgs {
    use super::builtin_interfaces::Duration;
    use super::geometry_msgs::{Point, Pose, Vector3};
    use super::sensor_msgs::CompressedImage;
    use super::std_msgs::{ColorRGBA, Header};
    use super::*;

    /// `visualization_msgs/msg/UVCoordinate`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct UVCoordinate {
        pub u: f32,
        pub v: f32,
    }

    impl RosMessage for UVCoordinate {
        const PACKAGE: &'static str = "visualization_msgs";
        const TYPE_NAME: &'static str = "UVCoordinate";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("u", "float32"), ("v", "float32")];
    }

    /// `visualization_msgs/msg/MeshFile`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct MeshFile {
        pub filename: String,
        pub data: Vec<u8>,
    }

    impl RosMessage for MeshFile {
        const PACKAGE: &'static str = "visualization_msgs";
        const TYPE_NAME: &'static str = "MeshFile";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("filename", "string"), ("data", "uint8[]")];
    }

    /// `visualization_msgs/msg/Marker`, Jazzy's: after `colors` come the texture fields, and
    /// after `mesh_resource` the embedded mesh file, which Humble's Marker lacks.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Marker {
        pub header: Header,
        pub ns: String,
        pub id: i32,
        pub r#type: i32,
        pub action: i32,
        pub pose: Pose,
        pub scale: Vector3,
        pub color: ColorRGBA,
        pub lifetime: Duration,
        pub frame_locked: bool,
        pub points: Vec<Point>,
        pub colors: Vec<ColorRGBA>,
        pub texture_resource: String,
        pub texture: CompressedImage,
        pub uv_coordinates: Vec<UVCoordinate>,
        pub text: String,
        pub mesh_resource: String,
        pub mesh_file: MeshFile,
        pub mesh_use_embedded_materials: bool,
    }

    impl Marker {
        pub const ARROW: i32 = 0;
        pub const CUBE: i32 = 1;
        pub const SPHERE: i32 = 2;
        pub const CYLINDER: i32 = 3;
        pub const LINE_STRIP: i32 = 4;
        pub const LINE_LIST: i32 = 5;
        pub const CUBE_LIST: i32 = 6;
        pub const SPHERE_LIST: i32 = 7;
        pub const POINTS: i32 = 8;
        pub const TEXT_VIEW_FACING: i32 = 9;
        pub const MESH_RESOURCE: i32 = 10;
        pub const TRIANGLE_LIST: i32 = 11;
        pub const ARROW_STRIP: i32 = 12;
        pub const ADD: i32 = 0;
        pub const MODIFY: i32 = 0;
        pub const DELETE: i32 = 2;
        pub const DELETEALL: i32 = 3;
    }

    impl RosMessage for Marker {
        const PACKAGE: &'static str = "visualization_msgs";
        const TYPE_NAME: &'static str = "Marker";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("header", "std_msgs/Header"),
            ("ns", "string"),
            ("id", "int32"),
            ("type", "int32"),
            ("action", "int32"),
            ("pose", "geometry_msgs/Pose"),
            ("scale", "geometry_msgs/Vector3"),
            ("color", "std_msgs/ColorRGBA"),
            ("lifetime", "builtin_interfaces/Duration"),
            ("frame_locked", "bool"),
            ("points", "geometry_msgs/Point[]"),
            ("colors", "std_msgs/ColorRGBA[]"),
            ("texture_resource", "string"),
            ("texture", "sensor_msgs/CompressedImage"),
            ("uv_coordinates", "visualization_msgs/UVCoordinate[]"),
            ("text", "string"),
            ("mesh_resource", "string"),
            ("mesh_file", "visualization_msgs/MeshFile"),
            ("mesh_use_embedded_materials", "bool"),
        ];
    }

    /// `visualization_msgs/msg/MarkerArray`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct MarkerArray {
        pub markers: Vec<Marker>,
    }

    impl RosMessage for MarkerArray {
        const PACKAGE: &'static str = "visualization_msgs";
        const TYPE_NAME: &'static str = "MarkerArray";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("markers", "visualization_msgs/Marker[]")];
    }
}

pub mod nav_msgs {
    use super::builtin_interfaces::Time;
    use super::geometry_msgs::Pose;
    use super::std_msgs::Header;
    use super::*;

    /// `nav_msgs/msg/MapMetaData`: `resolution` in m/cell, `origin` the pose of cell (0, 0)'s
    /// corner.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct MapMetaData {
        pub map_load_time: Time,
        pub resolution: f32,
        pub width: u32,
        pub height: u32,
        pub origin: Pose,
    }

    impl RosMessage for MapMetaData {
        const PACKAGE: &'static str = "nav_msgs";
        const TYPE_NAME: &'static str = "MapMetaData";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("map_load_time", "builtin_interfaces/Time"),
            ("resolution", "float32"),
            ("width", "uint32"),
            ("height", "uint32"),
            ("origin", "geometry_msgs/Pose"),
        ];
    }

    /// `nav_msgs/msg/OccupancyGrid`: `data` row-major from the origin, 0..100, −1 unknown.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct OccupancyGrid {
        pub header: Header,
        pub info: MapMetaData,
        pub data: Vec<i8>,
    }

    impl RosMessage for OccupancyGrid {
        const PACKAGE: &'static str = "nav_msgs";
        const TYPE_NAME: &'static str = "OccupancyGrid";
        const FIELDS: &'static [(&'static str, &'static str)] = &[
            ("header", "std_msgs/Header"),
            ("info", "nav_msgs/MapMetaData"),
            ("data", "int8[]"),
        ];
    }
}

pub mod tf2_msgs {
    use super::geometry_msgs::TransformStamped;
    use super::*;

    /// `tf2_msgs/msg/TFMessage`, what `/tf` and `/tf_static` carry.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct TFMessage {
        pub transforms: Vec<TransformStamped>,
    }

    impl RosMessage for TFMessage {
        const PACKAGE: &'static str = "tf2_msgs";
        const TYPE_NAME: &'static str = "TFMessage";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("transforms", "geometry_msgs/TransformStamped[]")];
    }
}

pub mod rosgraph_msgs {
    use super::builtin_interfaces::Time;
    use super::*;

    /// `rosgraph_msgs/msg/Clock`, what `/clock` carries: the sim time nodes with
    /// `use_sim_time` follow.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Clock {
        pub clock: Time,
    }

    impl RosMessage for Clock {
        const PACKAGE: &'static str = "rosgraph_msgs";
        const TYPE_NAME: &'static str = "Clock";
        const FIELDS: &'static [(&'static str, &'static str)] =
            &[("clock", "builtin_interfaces/Time")];
    }
}

/// Visits every type of this crate with its full name (`pkg/msg/Type`), for checks that run
/// on each.
pub trait Visit {
    fn visit<T>(&mut self) -> Result<(), String>
    where
        T: RosMessage
            + Serialize
            + for<'de> Deserialize<'de>
            + PartialEq
            + std::fmt::Debug
            + Default;
}

/// Every type, by full name, for the generic checks (a new type added above and not here
/// fails `every_type_is_listed`).
pub const TYPE_NAMES: &[&str] = &[
    "builtin_interfaces/msg/Time",
    "builtin_interfaces/msg/Duration",
    "std_msgs/msg/Header",
    "std_msgs/msg/ColorRGBA",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped",
    "sensor_msgs/msg/CompressedImage",
    "visualization_msgs/msg/UVCoordinate",
    "visualization_msgs/msg/MeshFile",
    "visualization_msgs/msg/Marker",
    "visualization_msgs/msg/MarkerArray",
    "nav_msgs/msg/MapMetaData",
    "nav_msgs/msg/OccupancyGrid",
    "tf2_msgs/msg/TFMessage",
    "rosgraph_msgs/msg/Clock",
];

/// Every type of this crate as a type-description registry, for their RIHS01 hashes
/// (`pursuit_msgs::type_description`).
pub fn registry() -> pursuit_msgs::type_description::Registry {
    struct Add(pursuit_msgs::type_description::Registry);
    impl Visit for Add {
        fn visit<T>(&mut self) -> Result<(), String>
        where
            T: RosMessage
                + Serialize
                + for<'de> Deserialize<'de>
                + PartialEq
                + std::fmt::Debug
                + Default,
        {
            self.0.add_message::<T>();
            Ok(())
        }
    }
    let mut add = Add(Default::default());
    for name in TYPE_NAMES {
        visit_by_name(name, &mut add).unwrap_or_else(|e| panic!("{e}"));
    }
    add.0
}

/// Runs `v` for the type called `name` (`pkg/msg/Type`).
pub fn visit_by_name<V: Visit>(name: &str, v: &mut V) -> Result<(), String> {
    match name {
        "builtin_interfaces/msg/Time" => v.visit::<builtin_interfaces::Time>(),
        "rosgraph_msgs/msg/Clock" => v.visit::<rosgraph_msgs::Clock>(),
        "builtin_interfaces/msg/Duration" => v.visit::<builtin_interfaces::Duration>(),
        "std_msgs/msg/Header" => v.visit::<std_msgs::Header>(),
        "std_msgs/msg/ColorRGBA" => v.visit::<std_msgs::ColorRGBA>(),
        "geometry_msgs/msg/Point" => v.visit::<geometry_msgs::Point>(),
        "geometry_msgs/msg/Vector3" => v.visit::<geometry_msgs::Vector3>(),
        "geometry_msgs/msg/Quaternion" => v.visit::<geometry_msgs::Quaternion>(),
        "geometry_msgs/msg/Pose" => v.visit::<geometry_msgs::Pose>(),
        "geometry_msgs/msg/Transform" => v.visit::<geometry_msgs::Transform>(),
        "geometry_msgs/msg/TransformStamped" => v.visit::<geometry_msgs::TransformStamped>(),
        "sensor_msgs/msg/CompressedImage" => v.visit::<sensor_msgs::CompressedImage>(),
        "visualization_msgs/msg/UVCoordinate" => v.visit::<visualization_msgs::UVCoordinate>(),
        "visualization_msgs/msg/MeshFile" => v.visit::<visualization_msgs::MeshFile>(),
        "visualization_msgs/msg/Marker" => v.visit::<visualization_msgs::Marker>(),
        "visualization_msgs/msg/MarkerArray" => v.visit::<visualization_msgs::MarkerArray>(),
        "nav_msgs/msg/MapMetaData" => v.visit::<nav_msgs::MapMetaData>(),
        "nav_msgs/msg/OccupancyGrid" => v.visit::<nav_msgs::OccupancyGrid>(),
        "tf2_msgs/msg/TFMessage" => v.visit::<tf2_msgs::TFMessage>(),
        other => Err(format!("no type named {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Names(Vec<String>);
    impl Visit for Names {
        fn visit<T>(&mut self) -> Result<(), String>
        where
            T: RosMessage
                + Serialize
                + for<'de> Deserialize<'de>
                + PartialEq
                + std::fmt::Debug
                + Default,
        {
            self.0.push(T::ros_type_name());
            Ok(())
        }
    }

    #[test]
    fn every_type_is_listed_under_its_own_name() {
        let mut names = Names(Vec::new());
        for n in TYPE_NAMES {
            visit_by_name(n, &mut names).unwrap();
        }
        let listed: Vec<String> = TYPE_NAMES.iter().map(|s| s.to_string()).collect();
        assert_eq!(names.0, listed);
    }

    #[test]
    fn nested_field_types_are_types_of_this_crate() {
        use std::collections::BTreeMap;
        struct Fields(BTreeMap<String, Vec<String>>);
        impl Visit for Fields {
            fn visit<T>(&mut self) -> Result<(), String>
            where
                T: RosMessage
                    + Serialize
                    + for<'de> Deserialize<'de>
                    + PartialEq
                    + std::fmt::Debug
                    + Default,
            {
                let nested = T::FIELDS
                    .iter()
                    .map(|(_, t)| t.trim_end_matches("[]").to_string())
                    .filter(|t| t.contains('/'))
                    .collect();
                self.0.insert(T::ros_type_name(), nested);
                Ok(())
            }
        }
        let mut f = Fields(BTreeMap::new());
        for n in TYPE_NAMES {
            visit_by_name(n, &mut f).unwrap();
        }
        for (ty, nested) in &f.0 {
            for n in nested {
                let (pkg, name) = n.split_once('/').unwrap();
                assert!(
                    f.0.contains_key(&format!("{pkg}/msg/{name}")),
                    "{ty}: {n} is not a type of this crate"
                );
            }
        }
    }

    #[test]
    fn quaternion_defaults_to_identity_and_time_splits_nanos() {
        assert_eq!(geometry_msgs::Quaternion::default().w, 1.0);
        assert_eq!(
            builtin_interfaces::Time::from_nanos(3_000_000_007),
            builtin_interfaces::Time { sec: 3, nanosec: 7 }
        );
    }
}
