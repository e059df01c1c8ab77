//! A bag's metadata (`rosbag2_bagfile_information`, version 9): what `ros2 bag info` shows and
//! `ros2 bag play` needs before it opens the storage. Written twice, as rosbag2 does: as
//! `metadata.yaml` beside the MCAP file, and inside it as the `rosbag2` metadata record
//! (`serialized_metadata`, the same mapping without the top-level key), so a lone `.mcap` file
//! still describes itself.

use crate::qos::{sequence_lines, OfferedQos};
use std::collections::BTreeMap;

/// The metadata version written (the newest rosbags reads; Jazzy and Kilted write it).
pub const VERSION: u32 = 9;
/// The file beside the MCAP file that describes the bag.
pub const FILE_NAME: &str = "metadata.yaml";
/// The top-level key of `metadata.yaml`.
pub const TOP_KEY: &str = "rosbag2_bagfile_information";

/// One topic of the bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicRecord {
    /// Fully qualified: `/pursuit/world_state`.
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub offered_qos: Vec<OfferedQos>,
    /// `RIHS01_…` or empty.
    pub type_hash: String,
    pub message_count: u64,
}

/// Everything `metadata.yaml` says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagInfo {
    /// The MCAP file, relative to the bag directory.
    pub file: String,
    /// Receive time of the first message (ns since the epoch); 0 without messages.
    pub starting_ns: u64,
    /// From the first message to the last (ns).
    pub duration_ns: u64,
    pub message_count: u64,
    pub topics: Vec<TopicRecord>,
    pub ros_distro: String,
    pub custom_data: BTreeMap<String, String>,
}

/// A YAML scalar: plain when it cannot be read as anything but that string, else
/// double-quoted.
fn scalar(s: &str) -> String {
    let plain_char = |c: char| c.is_ascii_alphanumeric() || "_/.-".contains(c);
    let reserved = ["~", "null", "true", "false", "yes", "no", "on", "off"];
    let plain = !s.is_empty()
        && s.chars().all(plain_char)
        && !s.starts_with('-')
        && !s.starts_with('.')
        && !s.chars().next().is_some_and(|c| c.is_ascii_digit())
        && !reserved.contains(&s.to_ascii_lowercase().as_str());
    if plain {
        return s.to_string();
    }
    let mut q = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            '\t' => q.push_str("\\t"),
            c if c.is_control() => q.push_str(&format!("\\u{:04x}", c as u32)),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

impl BagInfo {
    /// The `BagMetadata` mapping, one line per entry, every line prefixed by `indent`.
    fn lines(&self, indent: &str) -> Vec<String> {
        let mut l = Vec::new();
        let mut push = |depth: usize, text: String| {
            l.push(format!("{indent}{}{text}", "  ".repeat(depth)));
        };
        push(0, format!("version: {VERSION}"));
        push(0, "storage_identifier: mcap".to_string());
        push(0, "duration:".to_string());
        push(1, format!("nanoseconds: {}", self.duration_ns));
        push(0, "starting_time:".to_string());
        push(1, format!("nanoseconds_since_epoch: {}", self.starting_ns));
        push(0, format!("message_count: {}", self.message_count));
        if self.topics.is_empty() {
            push(0, "topics_with_message_count: []".to_string());
        } else {
            push(0, "topics_with_message_count:".to_string());
        }
        let mut topic_lines = Vec::new();
        for t in &self.topics {
            topic_lines.push("- topic_metadata:".to_string());
            topic_lines.push(format!("    name: {}", scalar(&t.name)));
            topic_lines.push(format!("    type: {}", scalar(&t.type_name)));
            topic_lines.push("    serialization_format: cdr".to_string());
            if t.offered_qos.is_empty() {
                topic_lines.push("    offered_qos_profiles: []".to_string());
            } else {
                topic_lines.push("    offered_qos_profiles:".to_string());
                topic_lines.extend(sequence_lines(&t.offered_qos, "      "));
            }
            topic_lines.push(format!(
                "    type_description_hash: {}",
                scalar(&t.type_hash)
            ));
            topic_lines.push(format!("  message_count: {}", t.message_count));
        }
        for t in topic_lines {
            push(1, t);
        }
        push(0, "compression_format: \"\"".to_string());
        push(0, "compression_mode: \"\"".to_string());
        push(0, "relative_file_paths:".to_string());
        push(1, format!("- {}", scalar(&self.file)));
        push(0, "files:".to_string());
        push(1, format!("- path: {}", scalar(&self.file)));
        push(1, "  starting_time:".to_string());
        push(
            1,
            format!("    nanoseconds_since_epoch: {}", self.starting_ns),
        );
        push(1, "  duration:".to_string());
        push(1, format!("    nanoseconds: {}", self.duration_ns));
        push(1, format!("  message_count: {}", self.message_count));
        if self.custom_data.is_empty() {
            push(0, "custom_data: ~".to_string());
        } else {
            push(0, "custom_data:".to_string());
            for (k, v) in &self.custom_data {
                push(1, format!("{}: {}", scalar(k), scalar(v)));
            }
        }
        push(0, format!("ros_distro: {}", scalar(&self.ros_distro)));
        l
    }

    /// The text of `metadata.yaml`.
    pub fn metadata_file(&self) -> String {
        let mut s = format!("{TOP_KEY}:\n");
        for line in self.lines("  ") {
            s.push_str(&line);
            s.push('\n');
        }
        s
    }

    /// The `serialized_metadata` value of the `rosbag2` record inside the MCAP file.
    pub fn serialized(&self) -> String {
        self.lines("").join("\n")
    }
}

/// What a reader needs from a bag's `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParsedMetadata {
    pub version: i64,
    pub storage_identifier: String,
    pub relative_file_paths: Vec<String>,
    pub message_count: u64,
    /// Topic name and message count, as listed.
    pub topics: Vec<(String, String, u64)>,
}

/// Parses `metadata.yaml`; the error says what is wrong in one line.
pub fn parse(text: &str) -> Result<ParsedMetadata, String> {
    let docs = yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| e.to_string())?;
    let doc = docs.first().ok_or("empty file")?;
    let info = &doc[TOP_KEY];
    if info.is_badvalue() {
        return Err(format!("no `{TOP_KEY}` mapping"));
    }
    let version = info["version"].as_i64().ok_or("no `version`")?;
    let storage_identifier = info["storage_identifier"]
        .as_str()
        .ok_or("no `storage_identifier`")?
        .to_string();
    let relative_file_paths = info["relative_file_paths"]
        .as_vec()
        .ok_or("no `relative_file_paths`")?
        .iter()
        .map(|p| {
            p.as_str()
                .map(str::to_string)
                .ok_or("a file path is not a string")
        })
        .collect::<Result<Vec<_>, _>>()?;
    let count = |y: &yaml_rust2::Yaml| y.as_i64().and_then(|n| u64::try_from(n).ok());
    let message_count = count(&info["message_count"]).ok_or("no `message_count`")?;
    let mut topics = Vec::new();
    for t in info["topics_with_message_count"]
        .as_vec()
        .map(Vec::as_slice)
        .unwrap_or_default()
    {
        let meta = &t["topic_metadata"];
        let name = meta["name"].as_str().ok_or("a topic without a name")?;
        let ty = meta["type"].as_str().ok_or("a topic without a type")?;
        let n = count(&t["message_count"]).ok_or("a topic without a message count")?;
        topics.push((name.to_string(), ty.to_string(), n));
    }
    Ok(ParsedMetadata {
        version,
        storage_identifier,
        relative_file_paths,
        message_count,
        topics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::topics;

    fn sample() -> BagInfo {
        BagInfo {
            file: "run_0.mcap".to_string(),
            starting_ns: 1_700_000_000_123_456_789,
            duration_ns: 2_500_000_000,
            message_count: 15,
            topics: vec![
                TopicRecord {
                    name: "/pursuit/world_state".to_string(),
                    type_name: "pursuit_msgs/msg/WorldState".to_string(),
                    offered_qos: vec![(&topics::WORLD_STATE.qos).into()],
                    type_hash: String::new(),
                    message_count: 12,
                },
                TopicRecord {
                    name: "/pursuit/result".to_string(),
                    type_name: "pursuit_msgs/msg/EpisodeResult".to_string(),
                    offered_qos: vec![(&topics::RESULT.qos).into()],
                    type_hash: "RIHS01_00ff".to_string(),
                    message_count: 3,
                },
            ],
            ros_distro: "kilted".to_string(),
            custom_data: BTreeMap::new(),
        }
    }

    /// The fields `ros2 bag info` and rosbags read, where they read them.
    #[test]
    fn metadata_yaml_has_the_v9_fields() {
        let text = sample().metadata_file();
        let docs = yaml_rust2::YamlLoader::load_from_str(&text).unwrap();
        let i = &docs[0][TOP_KEY];
        assert_eq!(i["version"].as_i64(), Some(9));
        assert_eq!(i["storage_identifier"].as_str(), Some("mcap"));
        assert_eq!(i["duration"]["nanoseconds"].as_i64(), Some(2_500_000_000));
        assert_eq!(
            i["starting_time"]["nanoseconds_since_epoch"].as_i64(),
            Some(1_700_000_000_123_456_789)
        );
        assert_eq!(i["message_count"].as_i64(), Some(15));
        let t = &i["topics_with_message_count"][0];
        assert_eq!(t["message_count"].as_i64(), Some(12));
        let m = &t["topic_metadata"];
        assert_eq!(m["name"].as_str(), Some("/pursuit/world_state"));
        assert_eq!(m["type"].as_str(), Some("pursuit_msgs/msg/WorldState"));
        assert_eq!(m["serialization_format"].as_str(), Some("cdr"));
        assert_eq!(m["type_description_hash"].as_str(), Some(""));
        let q = &m["offered_qos_profiles"][0];
        assert_eq!(q["reliability"].as_str(), Some("best_effort"));
        assert_eq!(q["depth"].as_i64(), Some(8));
        assert_eq!(q["lifespan"]["nsec"].as_i64(), Some(854_775_807));
        let r = &i["topics_with_message_count"][1]["topic_metadata"];
        assert_eq!(r["type_description_hash"].as_str(), Some("RIHS01_00ff"));
        assert_eq!(
            r["offered_qos_profiles"][0]["durability"].as_str(),
            Some("transient_local")
        );
        assert_eq!(i["compression_format"].as_str(), Some(""));
        assert_eq!(i["compression_mode"].as_str(), Some(""));
        assert_eq!(i["relative_file_paths"][0].as_str(), Some("run_0.mcap"));
        let f = &i["files"][0];
        assert_eq!(f["path"].as_str(), Some("run_0.mcap"));
        assert_eq!(f["message_count"].as_i64(), Some(15));
        assert_eq!(f["duration"]["nanoseconds"].as_i64(), Some(2_500_000_000));
        assert!(i["custom_data"].is_null());
        assert_eq!(i["ros_distro"].as_str(), Some("kilted"));
    }

    #[test]
    fn the_record_is_the_same_mapping_without_the_top_key() {
        let info = sample();
        let inner = yaml_rust2::YamlLoader::load_from_str(&info.serialized()).unwrap();
        let outer = yaml_rust2::YamlLoader::load_from_str(&info.metadata_file()).unwrap();
        assert_eq!(inner[0], outer[0][TOP_KEY]);
    }

    #[test]
    fn parses_back_and_quotes_what_needs_it() {
        let mut info = sample();
        info.custom_data
            .insert("note".to_string(), "a: \"b\"\nc".to_string());
        info.custom_data.insert("n".to_string(), "12".to_string());
        let text = info.metadata_file();
        let p = parse(&text).unwrap();
        assert_eq!(p.version, 9);
        assert_eq!(p.relative_file_paths, ["run_0.mcap"]);
        assert_eq!(p.topics[1].2, 3);
        let docs = yaml_rust2::YamlLoader::load_from_str(&text).unwrap();
        let c = &docs[0][TOP_KEY]["custom_data"];
        assert_eq!(c["note"].as_str(), Some("a: \"b\"\nc"));
        assert_eq!(c["n"].as_str(), Some("12"));
    }

    #[test]
    fn bad_metadata_is_one_line() {
        assert!(parse("").is_err());
        assert!(parse("a: [").unwrap_err().lines().count() == 1);
        assert_eq!(
            parse("other: 1").unwrap_err(),
            format!("no `{TOP_KEY}` mapping")
        );
    }
}
