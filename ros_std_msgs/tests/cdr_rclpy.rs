//! The standard types against the installed ROS 2 definitions, byte for byte.
//!
//! tests/ros/std_cdr_fixture.py serializes one sample of every type with rclpy (TFMessage,
//! which has no wheel, with rosbags) and records each definition's fields; the system test
//! runner passes the file in `PURSUIT_STD_CDR_FIXTURE`. Without it this test only prints a
//! note: it needs the environment of launch_scripts/setup_ros_env.sh.
//!
//! As for pursuit_msgs (msgs/tests/cdr_rclpy.rs), alignment padding is left out of the byte
//! comparison, since rmw_fastrtps does not initialise it; which bytes are padding follows from
//! the field lists (`FIELDS`), checked here against the definitions themselves.

#[path = "../../msgs/tests/common/layout.rs"]
mod layout;

use pursuit_msgs::idl::{Field, MsgSpec};
use pursuit_msgs::RosMessage;
use ros_std_msgs::{visit_by_name, Visit, TYPE_NAMES};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

const FIXTURE_ENV: &str = "PURSUIT_STD_CDR_FIXTURE";
const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `pkg/msg/Type` → `pkg/Type`, the form nested field types take.
fn short(full: &str) -> String {
    full.replacen("/msg/", "/", 1)
}

/// The layout walker's specs, from every type's `FIELDS`, keyed as field types name them.
fn specs() -> BTreeMap<String, MsgSpec> {
    struct Specs(BTreeMap<String, MsgSpec>);
    impl Visit for Specs {
        fn visit<T>(&mut self) -> Result<(), String>
        where
            T: RosMessage
                + Serialize
                + for<'de> Deserialize<'de>
                + PartialEq
                + std::fmt::Debug
                + Default,
        {
            let fields = T::FIELDS
                .iter()
                .map(|(name, ty)| Field {
                    name: name.to_string(),
                    ros_type: ty.trim_end_matches("[]").to_string(),
                    is_array: ty.ends_with("[]"),
                    doc: String::new(),
                })
                .collect();
            let name = short(&T::ros_type_name());
            self.0.insert(
                name.clone(),
                MsgSpec {
                    name,
                    doc: String::new(),
                    fields,
                    constants: Vec::new(),
                },
            );
            Ok(())
        }
    }
    let mut s = Specs(BTreeMap::new());
    for n in TYPE_NAMES {
        visit_by_name(n, &mut s).unwrap();
    }
    s.0
}

struct Compare<'a> {
    specs: &'a BTreeMap<String, MsgSpec>,
    sample: &'a Value,
    dirty_padding: usize,
}

impl Visit for Compare<'_> {
    fn visit<T>(&mut self) -> Result<(), String>
    where
        T: RosMessage
            + Serialize
            + for<'de> Deserialize<'de>
            + PartialEq
            + std::fmt::Debug
            + Default,
    {
        let s = self.sample;
        // The field list first: the layout below is only as right as it.
        let declared: Vec<(String, String)> = s["fields"]
            .as_array()
            .ok_or("no fields")?
            .iter()
            .map(|f| {
                (
                    f[0].as_str().unwrap_or("?").into(),
                    f[1].as_str().unwrap_or("?").into(),
                )
            })
            .collect();
        let ours: Vec<(String, String)> = T::FIELDS
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        if declared != ours {
            return Err(format!("FIELDS {ours:?}, the definition {declared:?}"));
        }
        let value: T =
            serde_json::from_value(s["value"].clone()).map_err(|e| format!("sample value: {e}"))?;
        let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(&value)
            .map_err(|e| format!("cdr-encoding: {e}"))?;
        let theirs = hex::decode(s["cdr_hex"].as_str().ok_or("no cdr_hex")?)
            .map_err(|e| format!("cdr_hex: {e}"))?;
        if theirs.len() < 4 || theirs[..4] != CDR_LE_HEADER {
            return Err(format!("header {:02x?}", &theirs[..theirs.len().min(4)]));
        }
        let theirs = &theirs[4..];
        let mask = layout::layout(self.specs, &short(&T::ros_type_name()), &s["value"])?;
        // rmw_fastrtps pads a body to a multiple of 4; ros2-client stops after the last field.
        let padded = body.len().div_ceil(4) * 4;
        if mask.len() != body.len() || (theirs.len() != body.len() && theirs.len() != padded) {
            return Err(format!(
                "lengths: ours {}, theirs {}, layout {}\n  ours   {}\n  theirs {}",
                body.len(),
                theirs.len(),
                mask.len(),
                hex::encode(&body),
                hex::encode(theirs)
            ));
        }
        let differing: Vec<usize> = (0..mask.len())
            .filter(|&i| mask[i] && body[i] != theirs[i])
            .collect();
        if !differing.is_empty() {
            return Err(format!(
                "data bytes differ at body offsets {differing:?}\n  ours   {}\n  theirs {}",
                hex::encode(&body),
                hex::encode(theirs)
            ));
        }
        self.dirty_padding += (0..mask.len())
            .filter(|&i| !mask[i] && theirs[i] != 0)
            .count();
        let (decoded, _) = cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(theirs)
            .map_err(|e| format!("decoding their bytes: {e}"))?;
        if decoded != value {
            return Err(format!(
                "their bytes decode to {decoded:?}, expected {value:?}"
            ));
        }
        Ok(())
    }
}

#[test]
fn rust_cdr_matches_the_ros_definitions() {
    let Ok(path) = std::env::var(FIXTURE_ENV) else {
        eprintln!(
            "note: {FIXTURE_ENV} is not set; skipping the comparison with rclpy \
             (generate the fixture with tests/ros/std_cdr_fixture.py, see docs/ROS_ENV.md)"
        );
        return;
    };
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{FIXTURE_ENV}={path}: {e}"));
    let fixture: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(fixture["format"], 1, "{path}: unknown fixture format");
    let specs = specs();
    let mut failures = Vec::new();
    let mut covered = BTreeSet::new();
    let mut dirty = 0;
    for s in fixture["samples"].as_array().expect("samples") {
        let name = s["ros_type"].as_str().unwrap_or("?");
        let mut cmp = Compare {
            specs: &specs,
            sample: s,
            dirty_padding: 0,
        };
        match visit_by_name(name, &mut cmp) {
            Ok(()) => {
                dirty += cmp.dirty_padding;
                covered.insert(name.to_string());
            }
            Err(e) => failures.push(format!("{name} ({}): {e}", s["source"])),
        }
    }
    let missing: Vec<_> = TYPE_NAMES
        .iter()
        .filter(|n| !covered.contains(**n))
        .collect();
    if !missing.is_empty() {
        failures.push(format!("no passing sample for {missing:?}"));
    }
    assert!(failures.is_empty(), "{path}:\n{}", failures.join("\n"));
    eprintln!(
        "compared {} types with their ROS 2 definitions: fields and data bytes equal; \
         ignored {dirty} uninitialised alignment byte(s)",
        covered.len()
    );
}
