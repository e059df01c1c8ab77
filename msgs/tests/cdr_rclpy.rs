//! The Rust encoding of pursuit_msgs against rclpy's, byte for byte.
//!
//! tests/ros/cdr_fixture.py serializes samples with rclpy (rosidl type support + rmw_fastrtps)
//! and writes values and bytes to a JSON file; the system test runner passes its path in
//! `PURSUIT_CDR_FIXTURE`. Without it this test only prints a note: it needs the ROS 2
//! environment of launch_scripts/setup_ros_env.sh.
//!
//! Padding is excluded from the comparison, as every receiver ignores it: rmw_fastrtps does not
//! initialise alignment padding (it holds leftover bytes), and it pads the body of fixed-size
//! messages (Move) to a multiple of 4 where ros2-client stops after the last field. Which
//! bytes are alignment padding comes from the `.msg` files (common::layout), not from either
//! encoder. Every data byte must be equal, and each side must decode the other's bytes to the
//! sample value.

mod common;

use std::{collections::BTreeSet, fs};

use common::{Message, Visit};
use serde_json::Value;

const FIXTURE_ENV: &str = "PURSUIT_CDR_FIXTURE";

struct Compare<'a> {
    specs: &'a std::collections::BTreeMap<String, pursuit_msgs::idl::MsgSpec>,
    value: &'a Value,
    rclpy: Vec<u8>,
    /// Padding bytes in which rclpy's bytes were not zero (informational).
    dirty_padding: usize,
    /// Bytes rclpy appended after the last field (informational).
    final_padding: usize,
}

impl Visit for Compare<'_> {
    fn visit<T: Message>(&mut self) -> Result<(), String> {
        let value: T =
            serde_json::from_value(self.value.clone()).map_err(|e| format!("sample value: {e}"))?;
        let ours = common::encode(&value)?;
        let mask = common::layout::layout(self.specs, T::TYPE_NAME, self.value)?;
        let theirs = &self.rclpy;
        if theirs.len() < 4 || theirs[..4] != common::CDR_LE_HEADER {
            return Err(format!(
                "rclpy header {:02x?}, ros2-client writes {:02x?}",
                &theirs[..theirs.len().min(4)],
                common::CDR_LE_HEADER
            ));
        }
        let body = mask.len();
        let final_padding = (theirs.len().saturating_sub(4) == common::padded_body_len(body)
            && theirs.len() != ours.len())
        .then(|| theirs.len() - ours.len());
        if (ours.len() != theirs.len() && final_padding.is_none()) || body + 4 != ours.len() {
            return Err(format!(
                "lengths differ: ros2-client {} bytes, rclpy {} bytes, .msg layout {} bytes\n  ours   {}\n  theirs {}",
                ours.len(),
                theirs.len(),
                mask.len() + 4,
                hex::encode(&ours),
                hex::encode(theirs)
            ));
        }
        let differing: Vec<usize> = (0..mask.len())
            .filter(|&i| mask[i] && ours[4 + i] != theirs[4 + i])
            .collect();
        if !differing.is_empty() {
            return Err(format!(
                "data bytes differ at body offsets {differing:?}\n  ours   {}\n  theirs {}",
                hex::encode(&ours),
                hex::encode(theirs)
            ));
        }
        self.dirty_padding += (0..mask.len())
            .filter(|&i| !mask[i] && theirs[4 + i] != 0)
            .count();
        self.final_padding += final_padding.unwrap_or(0);
        let decoded: T =
            common::decode(theirs).map_err(|e| format!("decoding rclpy's bytes: {e}"))?;
        if decoded != value {
            return Err(format!(
                "rclpy's bytes decode to {decoded:?}, expected {value:?}"
            ));
        }
        Ok(())
    }
}

#[test]
fn rust_cdr_matches_rclpy() {
    let Ok(path) = std::env::var(FIXTURE_ENV) else {
        eprintln!(
            "note: {FIXTURE_ENV} is not set; skipping the comparison with rclpy \
             (generate the fixture with tests/ros/cdr_fixture.py, see docs/ROS_ENV.md)"
        );
        return;
    };
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{FIXTURE_ENV}={path}: {e}"));
    let fixture: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(fixture["format"], 1, "{path}: unknown fixture format");
    let samples = fixture["samples"]
        .as_array()
        .unwrap_or_else(|| panic!("{path}: no samples"));
    let specs = common::specs();

    let mut failures = Vec::new();
    let mut with_sample = BTreeSet::new();
    let mut dirty_padding = 0;
    let mut final_padding = 0;
    for s in samples {
        let name = s["name"].as_str().unwrap_or("?");
        let label = s["label"].as_str().unwrap_or("?");
        let what = format!("{name}/{label}");
        if s["ros_type"] != format!("pursuit_msgs/msg/{name}").as_str() {
            failures.push(format!("{what}: ros_type {}", s["ros_type"]));
        }
        let rclpy = match s["cdr_hex"].as_str().map(hex::decode) {
            Some(Ok(bytes)) => bytes,
            _ => {
                failures.push(format!("{what}: bad cdr_hex"));
                continue;
            }
        };
        let mut cmp = Compare {
            specs: &specs,
            value: &s["value"],
            rclpy,
            dirty_padding: 0,
            final_padding: 0,
        };
        match common::visit_by_name(name, &mut cmp) {
            Ok(()) => {
                dirty_padding += cmp.dirty_padding;
                final_padding += cmp.final_padding;
                if label == "sample" {
                    with_sample.insert(name.to_string());
                }
            }
            Err(e) => failures.push(format!("{what}: {e}")),
        }
    }
    let all: BTreeSet<String> = common::TYPE_NAMES.iter().map(|n| n.to_string()).collect();
    let uncovered: Vec<_> = all.difference(&with_sample).collect();
    if !uncovered.is_empty() {
        failures.push(format!("no passing hand-written sample for {uncovered:?}"));
    }
    assert!(
        failures.is_empty(),
        "{path} (rclpy {}):\n{}",
        fixture["rclpy_version"],
        failures.join("\n")
    );
    eprintln!(
        "compared {} samples with rclpy {} ({}): data bytes equal; ignored {dirty_padding} \
         uninitialised alignment byte(s) and {final_padding} trailing padding byte(s)",
        samples.len(),
        fixture["rclpy_version"],
        fixture["rmw_implementation"]
    );
}
