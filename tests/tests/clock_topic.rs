//! What ROS 2 sees of `/clock` on the nodes, through rclpy's graph API (`ros2 topic info -v
//! /clock`): ros2-client 0.12.1's spinner gives every node a `/clock` subscription typed
//! `builtin_interfaces/msg/Time`, created on the context rather than the node, so no node
//! claims it (docs/UPSTREAM.md). A process cannot avoid it (it is made inside
//! `Spinner::spin`, which a node alone on its participant needs for its DDS match counts);
//! a process of several nodes runs one spinner, on its first node (`ros_node::launch`), so
//! this test pins it: one such subscription per participant, whether it hosts one node or
//! three, none under a node's name, and no `/clock` publisher. When ros2-client is fixed, this test fails
//! and says what it sees: then expect `rosgraph_msgs/msg/Clock` under each node's name and
//! update docs/UPSTREAM.md.

mod common;

use common::Fleet;
use std::time::Duration;
use system_tests::{repo_root, ros_tests_enabled};

#[test]
fn every_participant_carries_ros2_clients_stray_clock_subscription() {
    if !ros_tests_enabled("every_participant_carries_ros2_clients_stray_clock_subscription") {
        return;
    }
    let mut f = Fleet::new("clock-topic");
    let scenario = repo_root()
        .join("scenarios/small.toml")
        .display()
        .to_string();
    let wait = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        // No world comes: they wait for it until the join timeout, longer than the probe.
        a.extend(["--scenario".into(), scenario.clone()]);
        a.extend(["--join-timeout-s".into(), "60".into()]);
        a
    };
    // One node alone on its participant, and three composed on another.
    f.node("organizer", "organizer", &wait(&[]));
    f.node("pursuers", "pursuer", &wait(&["--ids", "0-2"]));
    // One spinner on each participant.
    let nodes = 2;
    f.python(
        "clock",
        "topic_info.py",
        &[
            "/clock",
            "--min-subscriptions",
            &nodes.to_string(),
            "--timeout",
            "40",
        ]
        .map(String::from),
    );
    let status = f.wait("clock", Duration::from_secs(90));
    let report = f.out_json("clock");
    assert!(
        status.success(),
        "fewer than {nodes} /clock subscriptions: {report:#}\n{}",
        f.context()
    );
    let subs = report["subscriptions"].as_array().expect("subscriptions");
    assert_eq!(subs.len(), nodes, "one per participant: {report:#}");
    for s in subs {
        assert_eq!(
            s["type"], "builtin_interfaces/msg/Time",
            "ros2-client 0.12.1's /clock reader is typed Time; fixed upstream? {report:#}"
        );
        // rmw's two names for no node: the participant's ros_discovery_info does not list
        // the reader, or (when the probe is quicker than that sample) has not arrived yet.
        let node = s["node"].as_str().unwrap_or_default();
        assert!(
            [
                "_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_",
                "_CREATED_BY_BARE_DDS_APP_/_CREATED_BY_BARE_DDS_APP_"
            ]
            .contains(&node),
            "ros2-client 0.12.1's /clock reader belongs to no node; fixed upstream? {report:#}"
        );
    }
    assert_eq!(
        report["publishers"],
        serde_json::json!([]),
        "nothing publishes /clock: {report:#}"
    );
}
