//! Opens a bag for replay: a bag directory (its `metadata.yaml` names the MCAP file) or an
//! MCAP file alone. The file is checked to be a ROS 2 bag (profile `ros2`, `cdr` channels with
//! schemas) before anything is read from it; messages come back in the order they were
//! recorded.

use crate::cdr::{decode, CdrError};
use crate::metadata::{self, ParsedMetadata, FILE_NAME, VERSION};
use crate::BagError;
use mcap::records::Record;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An opened bag: the MCAP file's bytes and what its summary says.
pub struct Bag {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: Option<mcap::Summary>,
    metadata: Option<ParsedMetadata>,
}

/// One topic, as the MCAP summary lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSummary {
    pub name: String,
    pub type_name: String,
    pub message_count: u64,
    /// The channel's `offered_qos_profiles` (YAML), empty if absent.
    pub offered_qos: String,
    /// The channel's `topic_type_hash`, empty if absent.
    pub type_hash: String,
}

/// One recorded message.
pub struct Recorded<'a> {
    message: mcap::Message<'a>,
}

impl Recorded<'_> {
    pub fn topic(&self) -> &str {
        &self.message.channel.topic
    }

    /// `pkg/msg/Type` (the channel's schema name), empty without a schema.
    pub fn type_name(&self) -> &str {
        self.message
            .channel
            .schema
            .as_ref()
            .map_or("", |s| s.name.as_str())
    }

    /// Receive time, ns since the epoch.
    pub fn log_time(&self) -> u64 {
        self.message.log_time
    }

    /// The serialized sample, encapsulation header included.
    pub fn data(&self) -> &[u8] {
        &self.message.data
    }

    pub fn decode<T: DeserializeOwned>(&self) -> Result<T, CdrError> {
        decode(self.data())
    }
}

impl Bag {
    /// Opens `path`, a bag directory or an `.mcap` file.
    pub fn open(path: &Path) -> Result<Bag, BagError> {
        let shown = path.display().to_string();
        let (file, metadata) = if path.is_dir() {
            let meta_path = path.join(FILE_NAME);
            let text = std::fs::read_to_string(&meta_path).map_err(|e| {
                BagError::Invalid(
                    shown.clone(),
                    format!("is not a bag directory ({FILE_NAME}: {e})"),
                )
            })?;
            let parsed = metadata::parse(&text)
                .map_err(|e| BagError::Invalid(meta_path.display().to_string(), e))?;
            if parsed.version > i64::from(VERSION) || parsed.version < 1 {
                return Err(BagError::Invalid(
                    meta_path.display().to_string(),
                    format!(
                        "metadata version {} is not supported (at most {VERSION})",
                        parsed.version
                    ),
                ));
            }
            if parsed.storage_identifier != "mcap" {
                return Err(BagError::Invalid(
                    shown,
                    format!(
                        "storage `{}` is not supported (only mcap)",
                        parsed.storage_identifier
                    ),
                ));
            }
            let file = match parsed.relative_file_paths.as_slice() {
                [one] => path.join(one),
                [] => return Err(BagError::Invalid(shown, "lists no storage file".into())),
                more => {
                    return Err(BagError::Invalid(
                        shown,
                        format!(
                            "is split into {} files; only single-file bags are read",
                            more.len()
                        ),
                    ))
                }
            };
            (file, Some(parsed))
        } else {
            (path.to_path_buf(), None)
        };
        let bytes = std::fs::read(&file)
            .map_err(|e| BagError::Io(file.display().to_string(), e.to_string()))?;
        let shown = file.display().to_string();
        let bad = |why: String| BagError::Invalid(shown.clone(), why);
        let header = mcap::read::LinearReader::new(&bytes)
            .map_err(|e| bad(format!("is not an MCAP file ({e})")))?
            .next()
            .ok_or_else(|| bad("is empty".into()))?
            .map_err(|e| bad(format!("is not an MCAP file ({e})")))?;
        match header {
            Record::Header(h) if h.profile == "ros2" => {}
            Record::Header(h) => {
                return Err(bad(format!(
                    "is not a ROS 2 bag (MCAP profile `{}`, not `ros2`)",
                    h.profile
                )))
            }
            _ => return Err(bad("does not start with an MCAP header".into())),
        }
        // A recording that was killed has no summary; its messages are still read, by scanning.
        let summary = mcap::Summary::read(&bytes).ok().flatten();
        let bag = Bag {
            path: file,
            bytes,
            summary,
            metadata,
        };
        if let Some(s) = &bag.summary {
            for c in s.channels.values() {
                if c.schema.is_none() || c.message_encoding != "cdr" {
                    return Err(bag.invalid(format!(
                        "topic {} is not a CDR topic with a schema",
                        c.topic
                    )));
                }
            }
        }
        Ok(bag)
    }

    fn invalid(&self, why: String) -> BagError {
        BagError::Invalid(self.path.display().to_string(), why)
    }

    /// The MCAP file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the MCAP file has its summary (a finished recording).
    pub fn has_summary(&self) -> bool {
        self.summary.is_some()
    }

    /// `metadata.yaml` as read, when the bag was opened as a directory.
    pub fn metadata(&self) -> Option<&ParsedMetadata> {
        self.metadata.as_ref()
    }

    /// The topics and their message counts from the summary's statistics, by name.
    pub fn topics(&self) -> Vec<TopicSummary> {
        let Some(s) = &self.summary else {
            return Vec::new();
        };
        let counts = s
            .stats
            .as_ref()
            .map(|st| st.channel_message_counts.clone())
            .unwrap_or_default();
        let mut topics: Vec<TopicSummary> = s
            .channels
            .values()
            .map(|c| TopicSummary {
                name: c.topic.clone(),
                type_name: c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                message_count: counts.get(&c.id).copied().unwrap_or(0),
                offered_qos: c
                    .metadata
                    .get("offered_qos_profiles")
                    .cloned()
                    .unwrap_or_default(),
                type_hash: c
                    .metadata
                    .get("topic_type_hash")
                    .cloned()
                    .unwrap_or_default(),
            })
            .collect();
        topics.sort_by(|a, b| a.name.cmp(&b.name));
        topics
    }

    /// Every message in recorded order.
    pub fn messages(&self) -> impl Iterator<Item = Result<Recorded<'_>, BagError>> + '_ {
        let stream = mcap::MessageStream::new(&self.bytes);
        let path = self.path.display().to_string();
        let mut failed = false;
        let (first, rest) = match stream {
            Ok(s) => (None, Some(s)),
            Err(e) => (Some(Err(BagError::Mcap(path.clone(), e.to_string()))), None),
        };
        first.into_iter().chain(
            rest.into_iter()
                .flatten()
                // After the first error (a truncated or corrupt chunk) nothing more is read.
                .map_while(move |m| {
                    if failed {
                        return None;
                    }
                    Some(match m {
                        Ok(message) => Ok(Recorded { message }),
                        Err(e) => {
                            failed = true;
                            Err(BagError::Mcap(path.clone(), e.to_string()))
                        }
                    })
                }),
        )
    }

    /// The entries of a metadata record, if the bag has one of that name.
    pub fn metadata_record(
        &self,
        name: &str,
    ) -> Result<Option<BTreeMap<String, String>>, BagError> {
        let err =
            |e: mcap::McapError| BagError::Mcap(self.path.display().to_string(), e.to_string());
        if let Some(s) = &self.summary {
            if let Some(index) = s.metadata_indexes.iter().find(|i| i.name == name) {
                return Ok(Some(
                    mcap::read::metadata(&self.bytes, index)
                        .map_err(err)?
                        .metadata,
                ));
            }
            if !s.metadata_indexes.is_empty() {
                return Ok(None);
            }
        }
        // No index: scan the records.
        for record in mcap::read::LinearReader::new(&self.bytes).map_err(err)? {
            match record {
                Ok(Record::Metadata(m)) if m.name == name => return Ok(Some(m.metadata)),
                Ok(_) => {}
                Err(e) => return Err(err(e)),
            }
        }
        Ok(None)
    }

    /// The schema text of a type, as the bag carries it.
    pub fn schema_text(&self, type_name: &str) -> Option<String> {
        let s = self.summary.as_ref()?;
        s.schemas
            .values()
            .find(|sc| sc.name == type_name)
            .map(|sc: &Arc<mcap::Schema<'static>>| String::from_utf8_lossy(&sc.data).to_string())
    }
}
