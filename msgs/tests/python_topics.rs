//! The rclpy helpers under tests/ros/ subscribe with the QoS in tests/ros/topics.json; a reader
//! whose durability or reliability asks more than the writer offers never matches, silently.
//! This keeps that file equal to `pursuit_msgs::topics::ALL`.

use pursuit_msgs::topics::{self, Durability, Reliability};
use serde_json::{json, Value};

#[test]
fn python_topic_table_equals_the_rust_one() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/ros/topics.json");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let python: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let rust: Vec<Value> = topics::ALL
        .iter()
        .map(|t| {
            json!({
                "name": t.name,
                "type": t.type_name,
                "reliability": match t.qos.reliability {
                    Reliability::Reliable => "reliable",
                    Reliability::BestEffort => "best_effort",
                },
                "durability": match t.qos.durability {
                    Durability::Volatile => "volatile",
                    Durability::TransientLocal => "transient_local",
                },
                "depth": t.qos.depth,
            })
        })
        .collect();
    assert_eq!(
        python,
        Value::Array(rust.clone()),
        "{path} is stale; it should read:\n{}",
        serde_json::to_string_pretty(&rust).unwrap()
    );
}
