//! Message definitions as a bag carries them: one `ros2msg` schema per type, the type's `.msg`
//! text followed by every type it depends on, each after a line of 80 `=` and `MSG: pkg/Type`.
//! Readers (rosbags' AnyReader, Foxglove, `ros2 bag play` without the package) decode a bag
//! from these texts alone, so a missing dependency makes a topic unreadable.
//!
//! The order is rosbag2's (`LocalMessageDefinitionSource::get_full_text`): depth first, each
//! type's dependencies in sorted order, every dependency once. The `pursuit_msgs` texts are the
//! package's own `.msg` files (`pursuit_msgs::MESSAGE_FILES`), byte for byte; the standard types
//! the visualizer publishes (`ros_std_msgs`) are written from their field lists.

use pursuit_msgs::{RosMessage, MESSAGE_FILES, PACKAGE};
use std::borrow::Cow;
use std::collections::{BTreeSet, HashSet};

/// The line between two definitions (without its newlines).
pub const SEPARATOR: &str =
    "================================================================================";

/// `rcl_interfaces/msg/Log`, the type of `/rosout`: its constants and fields as rcl_interfaces
/// declares them (ros2-client's `log::Log` has this layout). Only the declarations are kept;
/// they are all a reader needs, and all that the type's hash depends on.
const RCL_INTERFACES_LOG: &str = "\
uint8 DEBUG=10
uint8 INFO=20
uint8 WARN=30
uint8 ERROR=40
uint8 FATAL=50
builtin_interfaces/Time stamp
uint8 level
string name
string msg
string file
string function
uint32 line
";

/// `builtin_interfaces/msg/Time`, the stamp of `Log`.
const BUILTIN_INTERFACES_TIME: &str = "\
int32 sec
uint32 nanosec
";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// `pkg/msg/Type` or `pkg/Type` as (`pkg`, `Type`).
fn split_type(name: &str) -> Option<(&str, &str)> {
    let mut parts = name.split('/');
    let (pkg, ty) = match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(p), Some("msg"), Some(t), None) => (p, t),
        (Some(p), Some(t), None, None) => (p, t),
        _ => return None,
    };
    let ok = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    (ok(pkg) && ok(ty)).then_some((pkg, ty))
}

/// The `.msg` text of a known type (`pkg/msg/Type` or `pkg/Type`).
pub fn msg_text(type_name: &str) -> Option<Cow<'static, str>> {
    let (pkg, ty) = split_type(type_name)?;
    match (pkg, ty) {
        (PACKAGE, _) => MESSAGE_FILES
            .iter()
            .find(|(name, _)| *name == ty)
            .map(|(_, text)| Cow::Borrowed(*text)),
        ("rcl_interfaces", "Log") => Some(Cow::Borrowed(RCL_INTERFACES_LOG)),
        ("builtin_interfaces", "Time") => Some(Cow::Borrowed(BUILTIN_INTERFACES_TIME)),
        _ => standard_text(pkg, ty).map(Cow::Owned),
    }
}

/// The definition of a standard type of `ros_std_msgs` (the visualizer's markers, grids and
/// transforms, and what they contain): one declaration per field, from the field list that
/// `ros_std_msgs` checks against the installed definitions. The constants of the original
/// files (`Marker`'s shape and action codes) are left out; decoding needs only the fields.
fn standard_text(pkg: &str, ty: &str) -> Option<String> {
    struct Declarations(String);
    impl ros_std_msgs::Visit for Declarations {
        fn visit<T>(&mut self) -> Result<(), String>
        where
            T: RosMessage
                + serde::Serialize
                + for<'de> serde::Deserialize<'de>
                + PartialEq
                + std::fmt::Debug
                + Default,
        {
            for (name, ty) in T::FIELDS {
                self.0.push_str(&format!("{ty} {name}\n"));
            }
            Ok(())
        }
    }
    let mut text = Declarations(String::new());
    ros_std_msgs::visit_by_name(&format!("{pkg}/msg/{ty}"), &mut text).ok()?;
    Some(text.0)
}

/// The types a `.msg` text refers to, as `pkg/Type` (a bare type is in `package`), sorted: the
/// first word of every declaration that is not a primitive, without its array bounds.
pub fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    for line in text.lines() {
        let code = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = code.split_whitespace().next() else {
            continue;
        };
        // `int32[3] a`, `string<=8 b`, `Pose[] c`: the bounds are not part of the type.
        let base = ty
            .split(['[', '<'])
            .next()
            .unwrap_or(ty)
            .trim_end_matches('=');
        if base.is_empty() || PRIMITIVES.contains(&base) {
            continue;
        }
        if base.contains('/') {
            deps.insert(base.to_string());
        } else {
            deps.insert(format!("{package}/{base}"));
        }
    }
    deps
}

/// A type whose definition cannot be given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no message definition for `{missing}` (needed by `{root}`)")]
pub struct UnknownType {
    pub root: String,
    pub missing: String,
}

/// The schema text of `type_name` (`pkg/msg/Type`): its definition, then each dependency's.
pub fn full_text(type_name: &str) -> Result<String, UnknownType> {
    let unknown = |missing: &str| UnknownType {
        root: type_name.to_string(),
        missing: missing.to_string(),
    };
    let mut seen: HashSet<String> = HashSet::new();
    // Explicit recursion, as rosbag2 does it: a type's text, then for each of its sorted
    // dependencies not yet written, the separator and that dependency's own full text.
    fn append(
        name: &str,
        seen: &mut HashSet<String>,
        out: &mut String,
        unknown: &dyn Fn(&str) -> UnknownType,
        depth: u32,
    ) -> Result<(), UnknownType> {
        if depth == 0 {
            return Err(unknown(name));
        }
        let text = msg_text(name).ok_or_else(|| unknown(name))?;
        let (pkg, _) = split_type(name).ok_or_else(|| unknown(name))?;
        out.push_str(&text);
        for dep in dependencies(&text, pkg) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(SEPARATOR);
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, seen, out, unknown, depth - 1)?;
            }
        }
        Ok(())
    }
    let mut out = String::new();
    append(type_name, &mut seen, &mut out, &unknown, 50)?;
    Ok(out)
}

/// The `topic_type_hash` of a type: `RIHS01_<sha256>` of its type description
/// (`pursuit_msgs::type_description`, as rosidl computes it; the standard types from
/// `ros_std_msgs`' field lists), or empty when it is not known (`rcl_interfaces/msg/Log`).
/// Empty is what rosbag2 writes for a type without a hash, and every reader accepts it. The one
/// place the hashes come from, for the channel metadata and metadata.yaml alike.
pub fn type_hash(type_name: &str) -> String {
    use pursuit_msgs::type_description::Registry;
    static REGISTRY: std::sync::OnceLock<Registry> = std::sync::OnceLock::new();
    let registry = REGISTRY.get_or_init(|| {
        let mut r = Registry::pursuit_msgs();
        r.extend(&ros_std_msgs::registry());
        r
    });
    registry.hash(type_name).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str) -> &'static str {
        MESSAGE_FILES.iter().find(|(n, _)| *n == name).unwrap().1
    }

    #[test]
    fn world_state_carries_its_dependencies_once_in_rosbag2_order() {
        let text = full_text("pursuit_msgs/msg/WorldState").unwrap();
        let sep = format!("\n{SEPARATOR}\n");
        let parts: Vec<&str> = text.split(&sep).collect();
        assert_eq!(parts.len(), 6, "{text}");
        assert_eq!(parts[0], file("WorldState"));
        // Sorted at each level, depth first: AgentPose, then its GridCell, then EvaderStatus
        // (whose GridCell is already there), then std_msgs/Header.
        assert_eq!(
            parts[1],
            format!("MSG: pursuit_msgs/AgentPose\n{}", file("AgentPose"))
        );
        assert_eq!(
            parts[2],
            format!("MSG: pursuit_msgs/GridCell\n{}", file("GridCell"))
        );
        assert_eq!(
            parts[3],
            format!("MSG: pursuit_msgs/EvaderStatus\n{}", file("EvaderStatus"))
        );
        // Then the header, a standard type, and its stamp's type.
        assert_eq!(
            parts[4],
            "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        );
        assert_eq!(
            parts[5],
            "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        );
        assert_eq!(SEPARATOR.len(), 80);
        assert!(SEPARATOR.chars().all(|c| c == '='));
    }

    #[test]
    fn a_type_without_dependencies_is_its_file() {
        assert_eq!(full_text("pursuit_msgs/msg/Move").unwrap(), file("Move"));
        assert_eq!(full_text("pursuit_msgs/Move").unwrap(), file("Move"));
    }

    #[test]
    fn every_package_type_and_rosout_resolve() {
        for (name, _) in MESSAGE_FILES {
            full_text(&format!("pursuit_msgs/msg/{name}")).unwrap();
        }
        let log = full_text("rcl_interfaces/msg/Log").unwrap();
        assert!(log.ends_with("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
    }

    #[test]
    fn the_visualizers_types_carry_their_field_declarations() {
        let text = full_text("visualization_msgs/msg/MarkerArray").unwrap();
        assert!(
            text.starts_with("visualization_msgs/Marker[] markers\n"),
            "{text}"
        );
        for dep in [
            "visualization_msgs/Marker",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "builtin_interfaces/Duration",
            "geometry_msgs/Pose",
            "std_msgs/ColorRGBA",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/MeshFile",
        ] {
            assert_eq!(
                text.matches(&format!("\nMSG: {dep}\n")).count(),
                1,
                "{dep} once in:\n{text}"
            );
        }
        assert!(text.contains("\nint32 type\n"), "{text}");
        let grid = full_text("nav_msgs/msg/OccupancyGrid").unwrap();
        assert!(
            grid.starts_with("std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data\n"),
            "{grid}"
        );
        full_text("tf2_msgs/msg/TFMessage").unwrap();
    }

    #[test]
    fn an_unknown_type_is_named() {
        let e = full_text("pursuit_msgs/msg/Nope").unwrap_err();
        assert_eq!(e.missing, "pursuit_msgs/msg/Nope");
        let e = full_text("std_msgs/msg/String").unwrap_err();
        assert!(e.to_string().contains("std_msgs/msg/String"), "{e}");
    }

    #[test]
    fn dependencies_skip_primitives_constants_comments_and_bounds() {
        let text = "# GridCell in a comment\nuint8 A=1\nGridCell[] cells\ngeometry_msgs/Point[3] p\nstring<=5 s\nint32[] xs # Foo bar\n";
        let deps: Vec<String> = dependencies(text, "pkg").into_iter().collect();
        assert_eq!(deps, ["geometry_msgs/Point", "pkg/GridCell"]);
    }
}
