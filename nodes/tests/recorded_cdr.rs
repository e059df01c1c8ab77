//! What the recorder writes into a bag is what rclpy puts on the wire, byte for byte.
//!
//! For every sample of the rclpy fixture (tests/ros/cdr_fixture.py: rclpy's own
//! serialization, through rosidl and rmw_fastrtps; the system test runner passes its path in
//! `PURSUIT_CDR_FIXTURE`), the recorder's path is taken: rclpy's bytes are decoded as a
//! subscription would, and serialized again with `pursuit_nodes::bag::payload`, the serializer
//! of ros2-client's publishers. The result must equal rclpy's bytes in every data byte (the
//! alignment padding rmw_fastrtps leaves uninitialised, and the tail it pads fixed-size bodies
//! with, carry no data; msgs/tests/common computes which bytes those are from the `.msg`
//! files), equal the bag codec's encoding exactly, and decode back to the sample's value.

#[path = "../../msgs/tests/common/mod.rs"]
mod common;

use common::{Message, Visit};
use serde_json::Value;

const FIXTURE_ENV: &str = "PURSUIT_CDR_FIXTURE";

struct Check<'a> {
    specs: &'a std::collections::BTreeMap<String, pursuit_msgs::idl::MsgSpec>,
    value: &'a Value,
    rclpy: Vec<u8>,
}

impl Visit for Check<'_> {
    fn visit<T: Message>(&mut self) -> Result<(), String> {
        let received: T = pursuit_bag::cdr::decode(&self.rclpy).map_err(|e| e.to_string())?;
        let sample: T =
            serde_json::from_value(self.value.clone()).map_err(|e| format!("sample value: {e}"))?;
        if received != sample {
            return Err(format!(
                "rclpy's bytes decode to {received:?}, not {sample:?}"
            ));
        }
        let recorded = pursuit_nodes::bag::payload(&received)?;
        if recorded != pursuit_bag::cdr::encode(&received).map_err(|e| e.to_string())? {
            return Err("the recorder's and the bag codec's bytes differ".into());
        }
        let mask = common::layout::layout(self.specs, T::TYPE_NAME, self.value)?;
        let theirs = &self.rclpy;
        let body = recorded.len() - 4;
        let padded_tail = theirs.len() - 4 == common::padded_body_len(body);
        if body != mask.len() || !(theirs.len() == recorded.len() || padded_tail) {
            return Err(format!(
                "lengths: recorded {}, rclpy {}, .msg layout {}",
                recorded.len(),
                theirs.len(),
                mask.len() + 4
            ));
        }
        if recorded[..4] != theirs[..4] {
            return Err(format!(
                "headers differ: {:02x?} against {:02x?}",
                &recorded[..4],
                &theirs[..4]
            ));
        }
        let differing: Vec<usize> = (0..body)
            .filter(|&i| mask[i] && recorded[4 + i] != theirs[4 + i])
            .collect();
        if !differing.is_empty() {
            return Err(format!(
                "data bytes differ at body offsets {differing:?}\n  recorded {}\n  rclpy    {}",
                hex::encode(&recorded),
                hex::encode(theirs)
            ));
        }
        Ok(())
    }
}

#[test]
fn recorded_payloads_are_rclpys_bytes() {
    let Ok(path) = std::env::var(FIXTURE_ENV) else {
        eprintln!(
            "note: {FIXTURE_ENV} is not set; skipping the comparison with rclpy \
             (tests/run_all.sh generates the fixture)"
        );
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let fixture: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let samples = fixture["samples"].as_array().expect("samples");
    let specs = common::specs();
    let mut failures = Vec::new();
    let mut types = std::collections::BTreeSet::new();
    for s in samples {
        let name = s["name"].as_str().unwrap_or("?");
        let Some(Ok(rclpy)) = s["cdr_hex"].as_str().map(hex::decode) else {
            failures.push(format!("{name}: bad cdr_hex"));
            continue;
        };
        let mut check = Check {
            specs: &specs,
            value: &s["value"],
            rclpy,
        };
        match common::visit_by_name(name, &mut check) {
            Ok(()) => {
                types.insert(name.to_string());
            }
            Err(e) => failures.push(format!("{name}/{}: {e}", s["label"])),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(
        types.len(),
        common::TYPE_NAMES.len(),
        "types covered: {types:?}"
    );
    eprintln!("{} rclpy samples recorded byte for byte", samples.len());
}
