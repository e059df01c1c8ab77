//! The QoS a topic's publishers offer, in the YAML rosbag2 stores it in (version 9: policies as
//! strings, durations as `{sec, nsec}`). `ros2 bag play` creates its publishers from it, so a
//! replayed topic offers what the recorded one did.

use pursuit_msgs::topics::{Durability, Qos, Reliability};
use std::time::Duration;

/// One publisher's offered QoS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    pub reliability: Reliability,
    pub durability: Durability,
    /// Keep-last depth.
    pub depth: u32,
    /// `None` is infinite, as every pursuit topic has it.
    pub lifespan: Option<Duration>,
}

impl From<&Qos> for OfferedQos {
    fn from(q: &Qos) -> Self {
        OfferedQos {
            reliability: q.reliability,
            durability: q.durability,
            depth: q.depth.max(1) as u32,
            lifespan: None,
        }
    }
}

/// rmw's infinite duration (`RMW_DURATION_INFINITE`), as rosbag2 writes it.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

fn duration(d: Option<Duration>) -> (u64, u64) {
    d.map_or(INFINITE, |d| (d.as_secs(), u64::from(d.subsec_nanos())))
}

/// The YAML mapping of one profile as `(key, value)` lines, nested values indented by two.
fn profile_lines(q: &OfferedQos) -> Vec<String> {
    let reliability = match q.reliability {
        Reliability::Reliable => "reliable",
        Reliability::BestEffort => "best_effort",
    };
    let durability = match q.durability {
        Durability::Volatile => "volatile",
        Durability::TransientLocal => "transient_local",
    };
    let time = |key: &str, (sec, nsec): (u64, u64)| {
        [
            format!("{key}:"),
            format!("  sec: {sec}"),
            format!("  nsec: {nsec}"),
        ]
    };
    let mut lines = vec![
        "history: keep_last".to_string(),
        format!("depth: {}", q.depth),
        format!("reliability: {reliability}"),
        format!("durability: {durability}"),
    ];
    lines.extend(time("deadline", INFINITE));
    lines.extend(time("lifespan", duration(q.lifespan)));
    lines.push("liveliness: automatic".to_string());
    lines.extend(time("liveliness_lease_duration", INFINITE));
    lines.push("avoid_ros_namespace_conventions: false".to_string());
    lines
}

/// A block sequence of profiles, every line prefixed by `indent`: `- history: …` and the rest
/// of each mapping aligned under it.
pub fn sequence_lines(profiles: &[OfferedQos], indent: &str) -> Vec<String> {
    let mut out = Vec::new();
    for q in profiles {
        for (i, line) in profile_lines(q).into_iter().enumerate() {
            let lead = if i == 0 { "- " } else { "  " };
            out.push(format!("{indent}{lead}{line}"));
        }
    }
    out
}

/// The channel metadata value `offered_qos_profiles`: the sequence as its own YAML document,
/// as rosbag2's `serialize_rclcpp_qos_vector` writes it.
pub fn channel_yaml(profiles: &[OfferedQos]) -> String {
    sequence_lines(profiles, "").join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::topics;

    #[test]
    fn a_best_effort_topic_in_rosbag2_v9_form() {
        let yaml = channel_yaml(&[OfferedQos::from(&topics::WORLD_STATE.qos)]);
        let want = "\
- history: keep_last
  depth: 8
  reliability: best_effort
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";
        assert_eq!(yaml, want);
    }

    #[test]
    fn latched_topics_and_lifespans() {
        let q = OfferedQos {
            lifespan: Some(Duration::from_millis(10_500)),
            ..OfferedQos::from(&topics::RESULT.qos)
        };
        let yaml = channel_yaml(&[q]);
        assert!(yaml.contains("reliability: reliable\n  durability: transient_local\n"));
        assert!(yaml.contains("  lifespan:\n    sec: 10\n    nsec: 500000000\n"));
        assert!(yaml.contains("depth: 4\n"));
    }

    #[test]
    fn the_yaml_parses_back() {
        let all: Vec<OfferedQos> = topics::ALL.iter().map(|t| (&t.qos).into()).collect();
        let docs = yaml_rust2::YamlLoader::load_from_str(&channel_yaml(&all)).unwrap();
        let seq = docs[0].as_vec().unwrap();
        assert_eq!(seq.len(), topics::ALL.len());
        for (y, t) in seq.iter().zip(topics::ALL) {
            assert_eq!(y["depth"].as_i64(), Some(i64::from(t.qos.depth)));
            assert_eq!(y["deadline"]["sec"].as_i64(), Some(9_223_372_036));
            assert_eq!(y["history"].as_str(), Some("keep_last"));
        }
    }
}
