//! The RIHS01 hashes of the standard types, computed from their `FIELDS` by
//! `pursuit_msgs::type_description`, against those of the installed definitions: the JSON
//! type descriptions the wheels ship (built by rosidl_generator_type_description) and, for
//! TFMessage, which has no wheel, rosbags' RIHS01 of its Kilted definition. The hashes come
//! from tests/ros/std_cdr_fixture.py's fixture (`PURSUIT_STD_CDR_FIXTURE`); without it this
//! test only prints a note.

use serde_json::Value;

const FIXTURE_ENV: &str = "PURSUIT_STD_CDR_FIXTURE";

#[test]
fn hashes_equal_the_installed_definitions() {
    let Ok(path) = std::env::var(FIXTURE_ENV) else {
        eprintln!("note: {FIXTURE_ENV} is not set; skipping the comparison of type hashes");
        return;
    };
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{FIXTURE_ENV}={path}: {e}"));
    let fixture: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let registry = ros_std_msgs::registry();
    let mut failures = Vec::new();
    let mut compared = 0;
    for s in fixture["samples"].as_array().expect("samples") {
        let name = s["ros_type"].as_str().unwrap_or("?");
        let Some(want) = s["type_hash"].as_str() else {
            failures.push(format!("{name}: no type_hash in the fixture"));
            continue;
        };
        match registry.hash(name) {
            Ok(h) if h == want => compared += 1,
            Ok(h) => failures.push(format!("{name} ({}): ours {h}, theirs {want}", s["source"])),
            Err(e) => failures.push(format!("{name}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{path}:\n{}", failures.join("\n"));
    assert_eq!(compared, ros_std_msgs::TYPE_NAMES.len());
    eprintln!("{compared} standard type hashes equal the installed definitions'");
}
