//! A stranger on the run's domain for the DDS Security tests (tests/tests/security.rs): a bare
//! ros2-client participant, secured or not by the same ROS 2 variables as the nodes
//! (`ROS_SECURITY_ENABLE`, `ROS_SECURITY_KEYSTORE`, `ROS_SECURITY_ENCLAVE_OVERRIDE`), that
//! listens to `/pursuit/world_state` and, with `--publish-state`, offers a writer of it and
//! publishes a final state of a far tick every 100 ms (what would end every agent that
//! believed it). After `--seconds` it prints one JSON line: what it discovered of the run (the
//! DDS topics of the other participants' writers and readers it saw), how many states it
//! received from others, whether its
//! writer was allowed, how many it published, and its participant's GUID prefix (hex, as the
//! nodes log a sender) so a test can look for it in their logs.
//!
//! Usage: dds_peer [--publish-state] [--seconds S]. Exit status 0 after the report, 2 on bad
//! arguments or environment, 1 when the participant cannot be made.

use pursuit_msgs::topics::WORLD_STATE;
use pursuit_msgs::WorldState;
use ros_node::ros2_client::{MessageTypeName, Name, NodeName, NodeOptions};
use ros_node::security::{self, SecurityEnv};
use ros_node::DdsEnv;
use std::time::{Duration, Instant};

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn fail(status: i32, what: impl std::fmt::Display) -> ! {
    eprintln!("dds_peer: {what}");
    std::process::exit(status)
}

fn main() {
    let mut publish = false;
    let mut seconds = 8.0_f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--publish-state" => publish = true,
            "--seconds" => {
                seconds = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|s: &f64| s.is_finite() && *s > 0.0)
                    .unwrap_or_else(|| fail(2, "--seconds needs a positive number"))
            }
            other => fail(2, format!("unknown argument {other}")),
        }
    }
    let mut dds = DdsEnv::from_env().unwrap_or_else(|e| fail(2, e));
    dds.security = SecurityEnv::from_lookup(|n| std::env::var(n).ok(), None, security::COMPILED)
        .unwrap_or_else(|e| fail(2, e))
        .enclave;
    let context = ros_node::node::participant(&dds).unwrap_or_else(|e| fail(1, e));
    let mut node = context
        .new_node(
            NodeName::new("/", "dds_peer").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap_or_else(|e| fail(1, format!("cannot create the node: {e}")));
    let qos = ros_node::qos::profile(&WORLD_STATE.qos);
    let topic = node
        .create_topic(
            &Name::parse(&format!("/{}", WORLD_STATE.name)).unwrap(),
            MessageTypeName::new(WORLD_STATE.package, WORLD_STATE.type_name),
            &qos,
        )
        .unwrap_or_else(|e| fail(1, format!("cannot create the topic: {e}")));
    let reader = node.create_subscription::<WorldState>(&topic, None);
    let reader_error = reader.as_ref().err().map(|e| e.to_string());
    // Every entity's GUID begins with its participant's prefix (12 bytes).
    let own: Vec<u8> = match &reader {
        Ok(r) => r.guid().to_bytes()[..12].to_vec(),
        Err(_) => Vec::new(),
    };
    let prefix = hex(&own);
    let remote = |guid: &[u8]| guid[..12] != own[..];
    let writer = publish.then(|| node.create_publisher::<WorldState>(&topic, None));
    let writer_error = match &writer {
        Some(Err(e)) => Some(e.to_string()),
        _ => None,
    };
    let forged = WorldState {
        tick: 1_000_000,
        finished: true,
        ..WorldState::default()
    };
    let (mut received, mut published) = (0u64, 0u64);
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        if let Ok(r) = &reader {
            // Its own writer's states come back to it through the participant: not counted.
            while let Ok(Some((_, info))) = r.take() {
                if remote(&info.publisher_gid().to_bytes16()) {
                    received += 1;
                }
            }
        }
        if let Some(Ok(w)) = &writer {
            if w.publish(forged.clone()).is_ok() {
                published += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let dp = context.domain_participant();
    let mut writers: Vec<String> = dp
        .discovered_writers()
        .iter()
        .filter(|w| remote(&w.writer_proxy.remote_writer_guid.to_bytes()))
        .map(|w| w.publication_topic_data.topic_name.clone())
        .collect();
    let mut readers: Vec<String> = dp
        .discovered_readers()
        .iter()
        .filter(|r| remote(&r.reader_proxy.remote_reader_guid.to_bytes()))
        .map(|r| r.subscription_topic_data.topic_name().clone())
        .collect();
    writers.sort();
    writers.dedup();
    readers.sort();
    readers.dedup();
    let report = serde_json::json!({
        "secured": dds.security.as_ref().map(|e| e.name.clone()),
        "participant": prefix,
        "discovered_writers": writers,
        "discovered_readers": readers,
        "states_received": received,
        "reader_error": reader_error,
        "writer_error": writer_error,
        "published": published,
    });
    println!("{report}");
}
