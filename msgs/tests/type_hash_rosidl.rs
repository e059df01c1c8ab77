//! The RIHS01 hashes and type descriptions of `pursuit_msgs::type_description` against
//! rosidl's own: tests/ros/type_hashes.py runs rosidl_adapter and
//! rosidl_generator_type_description (the PyPI wheels) on msg/*.msg and the system test
//! runner passes its output in `PURSUIT_TYPE_HASH_FIXTURE`. Without it this test only prints
//! a note: it needs the environment of launch_scripts/setup_ros_env.sh.

use pursuit_msgs::type_description::Registry;
use serde_json::Value;
use std::collections::BTreeSet;

const FIXTURE_ENV: &str = "PURSUIT_TYPE_HASH_FIXTURE";

#[test]
fn hashes_and_descriptions_equal_rosidls() {
    let Ok(path) = std::env::var(FIXTURE_ENV) else {
        eprintln!(
            "note: {FIXTURE_ENV} is not set; skipping the comparison with rosidl \
             (generate the fixture with tests/ros/type_hashes.py, see docs/ROS_ENV.md)"
        );
        return;
    };
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{FIXTURE_ENV}={path}: {e}"));
    let fixture: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert_eq!(fixture["format"], 1, "{path}: unknown fixture format");
    let types = fixture["types"].as_object().expect("types");
    let registry = Registry::pursuit_msgs();
    // The package's own types; the standard ones they contain (the header) are rosidl's
    // references, compared as part of each description.
    let ours: BTreeSet<&str> = registry
        .names()
        .filter(|n| n.starts_with("pursuit_msgs/"))
        .collect();
    let theirs: BTreeSet<&str> = types.keys().map(String::as_str).collect();
    assert_eq!(ours, theirs, "types of msg/ vs rosidl's");
    let mut failures = Vec::new();
    for (name, reference) in types {
        let d = registry.describe(name).unwrap();
        if d.rihs01() != reference["hash"].as_str().unwrap_or_default() {
            failures.push(format!(
                "{name}: ours {}, rosidl {}",
                d.rihs01(),
                reference["hash"]
            ));
        }
        let described: Value = serde_json::from_str(&d.json(true)).unwrap();
        if described != reference["type_description_msg"] {
            failures.push(format!(
                "{name}: description differs\nours   {described}\nrosidl {}",
                reference["type_description_msg"]
            ));
        }
    }
    assert!(failures.is_empty(), "{path}:\n{}", failures.join("\n"));
    eprintln!(
        "{} type hashes and descriptions equal rosidl {}'s",
        types.len(),
        fixture["rosidl"]["version"]
    );
}
