//! Keeps the three descriptions of the interface package in step: the `msg/*.msg` files (what
//! rosidl builds for rclpy), CMakeLists.txt's `rosidl_generate_interfaces` list (what colcon
//! builds at all), and the generated Rust types with `MESSAGE_FILES`. A file added, dropped or
//! renamed in one place only, or a generator change that reorders or re-types a field, fails
//! here instead of as a silent wire mismatch between ros2-client and rclpy nodes.

mod common;

use std::{collections::BTreeSet, fs, path::PathBuf};

use common::{Message, Visit};
use pursuit_msgs::{idl, RosMessage, MESSAGE_FILES, PACKAGE};

fn package_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `.msg` file stems present in msg/.
fn msg_dir_names() -> BTreeSet<String> {
    fs::read_dir(package_dir().join("msg"))
        .expect("msg/ directory")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

/// The interface files named in CMakeLists.txt's `rosidl_generate_interfaces(...)` call.
fn cmake_interface_files() -> Result<Vec<String>, String> {
    let text =
        fs::read_to_string(package_dir().join("CMakeLists.txt")).map_err(|e| e.to_string())?;
    let start = text
        .find("rosidl_generate_interfaces(")
        .ok_or("no rosidl_generate_interfaces( in CMakeLists.txt")?;
    let rest = &text[start + "rosidl_generate_interfaces(".len()..];
    let body = &rest[..rest
        .find(')')
        .ok_or("unterminated rosidl_generate_interfaces(")?];
    Ok(body
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .flat_map(|l| l.split_whitespace())
        .filter(|tok| tok.starts_with('"'))
        .map(|tok| tok.trim_matches('"').to_string())
        .collect())
}

#[test]
fn cmake_list_equals_msg_directory() {
    let files = cmake_interface_files().unwrap();
    let listed: BTreeSet<String> = files
        .iter()
        .map(|f| {
            f.strip_prefix("msg/")
                .and_then(|f| f.strip_suffix(".msg"))
                .unwrap_or_else(|| panic!("CMakeLists.txt lists {f}, not a msg/*.msg file"))
                .to_string()
        })
        .collect();
    assert_eq!(
        listed.len(),
        files.len(),
        "CMakeLists.txt lists a file twice: {files:?}"
    );
    let on_disk = msg_dir_names();
    assert_eq!(
        listed,
        on_disk,
        "only in CMakeLists.txt: {:?}; only in msg/: {:?}",
        listed.difference(&on_disk).collect::<Vec<_>>(),
        on_disk.difference(&listed).collect::<Vec<_>>()
    );
}

#[test]
fn message_files_equals_msg_directory() {
    let names: BTreeSet<String> = MESSAGE_FILES.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(
        names.len(),
        MESSAGE_FILES.len(),
        "MESSAGE_FILES names a file twice"
    );
    assert_eq!(names, msg_dir_names(), "MESSAGE_FILES and msg/*.msg differ");
    for (name, text) in MESSAGE_FILES {
        let on_disk =
            fs::read_to_string(package_dir().join("msg").join(format!("{name}.msg"))).unwrap();
        assert_eq!(
            *text, on_disk,
            "MESSAGE_FILES holds a stale copy of {name}.msg"
        );
    }
}

#[test]
fn every_message_type_is_checked_by_these_tests() {
    let ours: BTreeSet<&str> = common::TYPE_NAMES.iter().copied().collect();
    let files: BTreeSet<&str> = MESSAGE_FILES.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        ours, files,
        "update msgs/tests/common/mod.rs (TYPE_NAMES, visit_by_name)"
    );
}

#[test]
fn package_xml_names_the_package() {
    let xml = fs::read_to_string(package_dir().join("package.xml")).unwrap();
    assert!(
        xml.contains(&format!("<name>{PACKAGE}</name>")),
        "package.xml must name {PACKAGE}"
    );
    assert!(xml.contains("<member_of_group>rosidl_interface_packages</member_of_group>"));
    let cmake = fs::read_to_string(package_dir().join("CMakeLists.txt")).unwrap();
    assert!(
        cmake.contains(&format!("project({PACKAGE})")),
        "CMakeLists.txt must be project({PACKAGE})"
    );
}

/// `FIELDS` and the type name of each generated type against a fresh parse of its file.
struct FieldsMatchParse;

impl Visit for FieldsMatchParse {
    fn visit<T: Message>(&mut self) -> Result<(), String> {
        let text = MESSAGE_FILES
            .iter()
            .find(|(n, _)| *n == T::TYPE_NAME)
            .map(|(_, t)| *t)
            .ok_or("no .msg file for this type")?;
        let spec = idl::parse(T::TYPE_NAME, text)?;
        let parsed: Vec<(String, String)> = spec
            .fields
            .iter()
            .map(|f| {
                (
                    f.name.clone(),
                    format!("{}{}", f.ros_type, if f.is_array { "[]" } else { "" }),
                )
            })
            .collect();
        let generated: Vec<(String, String)> = T::FIELDS
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        if parsed != generated {
            return Err(format!("FIELDS {generated:?} but the .msg says {parsed:?}"));
        }
        let expected_name = format!("{PACKAGE}/msg/{}", T::TYPE_NAME);
        if T::ros_type_name() != expected_name {
            return Err(format!(
                "ros_type_name() is {}, expected {expected_name}",
                T::ros_type_name()
            ));
        }
        // serde must use the .msg field names (ros2-client and the JSON traces rely on it).
        let json = serde_json::to_value(T::default()).map_err(|e| e.to_string())?;
        let keys: BTreeSet<&str> = json
            .as_object()
            .ok_or("not a JSON object")?
            .keys()
            .map(|k| k.as_str())
            .collect();
        let names: BTreeSet<&str> = T::FIELDS.iter().map(|(n, _)| *n).collect();
        if keys != names {
            return Err(format!("serde field names {keys:?} differ from {names:?}"));
        }
        Ok(())
    }
}

#[test]
fn generated_fields_follow_the_msg_files() {
    let failures = common::visit_all(&mut FieldsMatchParse);
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn nested_types_exist_in_the_package() {
    let specs = common::specs();
    for spec in specs.values() {
        for f in &spec.fields {
            if idl::rust_primitive(&f.ros_type).is_none() {
                assert!(
                    specs.contains_key(&f.ros_type),
                    "{}.{}: unknown type {}",
                    spec.name,
                    f.name,
                    f.ros_type
                );
            }
        }
    }
}

/// Hand-written expectations, so a generator bug that also broke the parser is still caught.
#[test]
fn world_state_fields_literally() {
    use pursuit_msgs::WorldState;
    assert_eq!(
        WorldState::FIELDS,
        &[
            ("episode", "uint32"),
            ("run_id", "uint32"),
            ("header", "std_msgs/Header"),
            ("tick", "uint64"),
            ("width", "uint32"),
            ("height", "uint32"),
            ("pursuers", "AgentPose[]"),
            ("evaders", "EvaderStatus[]"),
            ("finished", "bool"),
        ]
    );
    assert_eq!(WorldState::ros_type_name(), "pursuit_msgs/msg/WorldState");
}

#[test]
fn other_messages_literally() {
    use pursuit_msgs::{EvaderStatus, GridCell, Hello, Move, PayoffMap};
    assert_eq!(GridCell::FIELDS, &[("x", "int32"), ("y", "int32")]);
    assert_eq!(
        Move::FIELDS,
        &[
            ("episode", "uint32"),
            ("run_id", "uint32"),
            ("tick", "uint64"),
            ("role", "uint8"),
            ("agent_id", "uint32"),
            ("action", "uint8")
        ]
    );
    assert_eq!(
        EvaderStatus::FIELDS,
        &[
            ("id", "uint32"),
            ("cell", "GridCell"),
            ("difficulty", "uint8"),
            ("captured", "bool"),
            ("captured_tick", "uint64"),
        ]
    );
    assert_eq!(
        PayoffMap::FIELDS,
        &[
            ("episode", "uint32"),
            ("run_id", "uint32"),
            ("round", "uint32"),
            ("group_id", "uint32"),
            ("pursuer_ids", "uint32[]"),
            ("map_origin_x", "int32"),
            ("map_origin_y", "int32"),
            ("map_width", "uint32"),
            ("map_height", "uint32"),
            ("part", "uint32"),
            ("parts", "uint32"),
            ("origin_x", "int32"),
            ("origin_y", "int32"),
            ("width", "uint32"),
            ("height", "uint32"),
            ("values", "float32[]"),
        ]
    );
    assert_eq!(
        Hello::FIELDS,
        &[("role", "uint8"), ("id", "uint32"), ("node_name", "string")]
    );
    // Constants are part of the interface: other nodes (rclpy included) compare against them.
    assert_eq!(
        (
            Move::ROLE_PURSUER,
            Move::ROLE_EVADER,
            Move::ACTION_UP,
            Move::ACTION_STAY
        ),
        (0, 1, 0, 4)
    );
    assert_eq!((Hello::ROLE_WORLD, Hello::ROLE_EVADER), (0, 3));
    assert_eq!(Move::ros_type_name(), "pursuit_msgs/msg/Move");
}
