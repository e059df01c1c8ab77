//! Writes a bag directory as rosbag2's MCAP storage does: `<dir>/<name>_0.mcap` (profile
//! `ros2`, one `ros2msg` schema per type, one `cdr` channel per topic with its offered QoS and
//! type hash, chunked, with message and chunk indexes, statistics and a summary) and
//! `<dir>/metadata.yaml`, both finished by [`BagWriter::finish`].

use crate::definitions::full_text;
use crate::metadata::{BagInfo, TopicRecord, FILE_NAME};
use crate::qos::channel_yaml;
use crate::topics::BagTopic;
use crate::BagError;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// How chunks are compressed. rosbag2 writes uncompressed chunks by default; `zstd` is its
/// `zstd_fast` preset. The bag's metadata names no compression either way: the MCAP file
/// compresses its own chunks, and `compression_format` is for whole-file compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BagCompression {
    #[default]
    None,
    Zstd,
}

impl std::str::FromStr for BagCompression {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(BagCompression::None),
            "zstd" => Ok(BagCompression::Zstd),
            other => Err(format!("unknown compression `{other}` (none or zstd)")),
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct BagOptions {
    pub compression: BagCompression,
    /// `ros_distro` of the metadata; default: `ROS_DISTRO` of the environment, else `kilted`
    /// (the distribution the nodes are built for).
    pub ros_distro: Option<String>,
}

/// A topic added to a bag: the handle [`BagWriter::write`] takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

struct TopicState {
    topic: BagTopic,
    channel: u16,
    count: u64,
}

pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Vec<TopicState>,
    schemas: HashMap<String, u16>,
    first_ns: Option<u64>,
    last_ns: u64,
    ros_distro: String,
}

/// What a finished bag holds.
#[derive(Debug, Clone)]
pub struct BagSummary {
    pub dir: PathBuf,
    pub info: BagInfo,
}

impl BagWriter {
    /// Creates the bag directory (it must not exist, or be empty) and its MCAP file.
    pub fn create(dir: &Path, options: &BagOptions) -> Result<BagWriter, BagError> {
        let io = |e: std::io::Error| BagError::Io(dir.display().to_string(), e.to_string());
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(io)?;
            if entries.next().is_some() {
                return Err(BagError::Invalid(
                    dir.display().to_string(),
                    "exists and is not empty (a bag is written into a new directory)".into(),
                ));
            }
        } else {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let stem = dir
            .canonicalize()
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().to_string()))
            .filter(|n| !n.is_empty())
            .unwrap_or_else(|| "bag".to_string());
        let file_name = format!("{stem}_0.mcap");
        let file = File::create(dir.join(&file_name)).map_err(io)?;
        let compression = match options.compression {
            BagCompression::None => None,
            BagCompression::Zstd => Some(Compression::Zstd),
        };
        let write_options = WriteOptions::new()
            .profile("ros2")
            .library(concat!("pursuit_bag ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            // One thread, the writer's own: the recorder runs beside the whole node system
            // on the same cores, and a chunk of a few hundred kB compresses in milliseconds.
            .compression_threads(0);
        let mcap = write_options
            .create(BufWriter::new(file))
            .map_err(|e| BagError::Mcap(dir.display().to_string(), e.to_string()))?;
        let ros_distro = options
            .ros_distro
            .clone()
            .or_else(|| std::env::var("ROS_DISTRO").ok())
            .filter(|d| !d.is_empty())
            .unwrap_or_else(|| "kilted".to_string());
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            file_name,
            mcap,
            topics: Vec::new(),
            schemas: HashMap::new(),
            first_ns: None,
            last_ns: 0,
            ros_distro,
        })
    }

    fn mcap_err(&self, e: mcap::McapError) -> BagError {
        BagError::Mcap(self.dir.display().to_string(), e.to_string())
    }

    /// Adds a topic: its type's schema (once per type) and its channel.
    pub fn add_topic(&mut self, topic: &BagTopic) -> Result<TopicId, BagError> {
        if self.topics.iter().any(|t| t.topic.name == topic.name) {
            return Err(BagError::Invalid(
                topic.name.clone(),
                "added to the bag twice".into(),
            ));
        }
        let schema = match self.schemas.get(&topic.type_name) {
            Some(&id) => id,
            None => {
                let text = full_text(&topic.type_name)
                    .map_err(|e| BagError::Invalid(topic.name.clone(), e.to_string()))?;
                let id = self
                    .mcap
                    .add_schema(&topic.type_name, "ros2msg", text.as_bytes())
                    .map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(topic.type_name.clone(), id);
                id
            }
        };
        let metadata = BTreeMap::from([
            (
                "offered_qos_profiles".to_string(),
                channel_yaml(&topic.offered_qos),
            ),
            ("topic_type_hash".to_string(), topic.type_hash.clone()),
        ]);
        let channel = self
            .mcap
            .add_channel(schema, &topic.name, "cdr", &metadata)
            .map_err(|e| self.mcap_err(e))?;
        self.topics.push(TopicState {
            topic: topic.clone(),
            channel,
            count: 0,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Writes one message: `payload` is the serialized sample (header included), `receive_ns`
    /// when it arrived (ns since the epoch), used as both log and publish time as rosbag2's
    /// recorder does.
    pub fn write(
        &mut self,
        topic: TopicId,
        receive_ns: u64,
        payload: &[u8],
    ) -> Result<(), BagError> {
        let state = &mut self.topics[topic.0];
        state.count += 1;
        let header = MessageHeader {
            channel_id: state.channel,
            // Per channel, from 1: a reader can tell a gap in what the recorder received.
            sequence: u32::try_from(state.count).unwrap_or(u32::MAX),
            log_time: receive_ns,
            publish_time: receive_ns,
        };
        self.first_ns = Some(self.first_ns.map_or(receive_ns, |f| f.min(receive_ns)));
        self.last_ns = self.last_ns.max(receive_ns);
        self.mcap
            .write_to_known_channel(&header, payload)
            .map_err(|e| self.mcap_err(e))
    }

    /// Adds a metadata record of this project (never named `rosbag2`, which is the bag's own).
    pub fn add_metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        if name == "rosbag2" {
            return Err(BagError::Invalid(
                name.to_string(),
                "is the bag's own metadata record".into(),
            ));
        }
        self.mcap
            .write_metadata(&Metadata {
                name: name.to_string(),
                metadata: entries,
            })
            .map_err(|e| self.mcap_err(e))
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    fn info(&self) -> BagInfo {
        let first = self.first_ns.unwrap_or(0);
        BagInfo {
            file: self.file_name.clone(),
            starting_ns: first,
            duration_ns: self.last_ns.saturating_sub(first),
            message_count: self.message_count(),
            topics: self
                .topics
                .iter()
                .map(|t| TopicRecord {
                    name: t.topic.name.clone(),
                    type_name: t.topic.type_name.clone(),
                    offered_qos: t.topic.offered_qos.clone(),
                    type_hash: t.topic.type_hash.clone(),
                    message_count: t.count,
                })
                .collect(),
            ros_distro: self.ros_distro.clone(),
            custom_data: BTreeMap::new(),
        }
    }

    /// Writes the `rosbag2` record and the summary, closes the MCAP file and writes
    /// `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        let info = self.info();
        let record = Metadata {
            name: "rosbag2".to_string(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), info.serialized())]),
        };
        self.mcap
            .write_metadata(&record)
            .map_err(|e| self.mcap_err(e))?;
        self.mcap.finish().map_err(|e| self.mcap_err(e))?;
        let dir = self.dir.clone();
        let io = |e: std::io::Error| BagError::Io(dir.display().to_string(), e.to_string());
        let file = self
            .mcap
            .into_inner()
            .into_inner()
            .map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        // metadata.yaml last: its presence says the MCAP file beside it is complete.
        std::fs::write(dir.join(FILE_NAME), info.metadata_file()).map_err(io)?;
        Ok(BagSummary { dir, info })
    }
}
