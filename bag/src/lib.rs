//! `pursuit_bag`: rosbag2 bags of the pursuit, without DDS.
//!
//! A bag is a directory with `metadata.yaml` (rosbag2_bagfile_information version 9, storage
//! `mcap`) and one MCAP file in rosbag2's layout, so `ros2 bag info` / `ros2 bag play`
//! (Jazzy, Kilted), rosbags and the MCAP tools read it. The recorder and player binaries
//! (`recorder` and `bag_play` of `pursuit_nodes`) move messages between DDS and this crate;
//! `experiments replay` reads bags with it alone. docs/BAGS.md describes the format and the
//! tools.

pub mod cdr;
pub mod definitions;
pub mod episode;
pub mod metadata;
pub mod qos;
pub mod reader;
pub mod topics;
pub mod writer;

pub use reader::{Bag, Recorded, TopicSummary};
pub use topics::BagTopic;
pub use writer::{BagCompression, BagOptions, BagSummary, BagWriter, TopicId};

/// What can go wrong with a bag; every variant is one line naming the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BagError {
    #[error("{0}: {1}")]
    Io(String, String),
    #[error("{0} {1}")]
    Invalid(String, String),
    #[error("{0}: MCAP: {1}")]
    Mcap(String, String),
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{topics, AgentPose, EpisodeResult, GridCell, WorldState};
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    struct Dir(PathBuf);
    impl Dir {
        fn new(tag: &str) -> Dir {
            let d = std::env::temp_dir().join(format!(
                "pursuit-bag-{tag}-{}-{:?}",
                std::process::id(),
                std::thread::current().id()
            ));
            let _ = std::fs::remove_dir_all(&d);
            Dir(d)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn state(tick: u64) -> WorldState {
        WorldState {
            episode: 0,
            run_id: 0,
            header: Default::default(),
            tick,
            width: 10,
            height: 8,
            pursuers: vec![AgentPose {
                id: 0,
                cell: GridCell::new(tick as i32, 1),
            }],
            evaders: vec![],
            finished: tick == 2,
        }
    }

    fn write_bag(dir: &std::path::Path, compression: BagCompression) -> BagSummary {
        let mut w = BagWriter::create(
            dir,
            &BagOptions {
                compression,
                ros_distro: Some("jazzy".into()),
            },
        )
        .unwrap();
        let ids: Vec<TopicId> = BagTopic::all_default()
            .iter()
            .map(|t| w.add_topic(t).unwrap())
            .collect();
        let ws = topics::ALL
            .iter()
            .position(|t| t.name == topics::WORLD_STATE.name)
            .unwrap();
        let res = topics::ALL
            .iter()
            .position(|t| t.name == topics::RESULT.name)
            .unwrap();
        for tick in 0..3u64 {
            let p = cdr::encode(&state(tick)).unwrap();
            w.write(ids[ws], 1_000 + tick * 10, &p).unwrap();
        }
        let r = EpisodeResult {
            case_name: "AGRMF".into(),
            iterations: 2,
            ..Default::default()
        };
        w.write(ids[res], 1_100, &cdr::encode(&r).unwrap()).unwrap();
        w.add_metadata(
            "pursuit_scenario",
            BTreeMap::from([("name".into(), "t".into())]),
        )
        .unwrap();
        w.finish().unwrap()
    }

    #[test]
    fn a_written_bag_reads_back() {
        for compression in [BagCompression::None, BagCompression::Zstd] {
            let dir = Dir::new(&format!("rt{compression:?}"));
            let summary = write_bag(&dir.0, compression);
            assert_eq!(summary.info.message_count, 4);
            assert_eq!(summary.info.starting_ns, 1_000);
            assert_eq!(summary.info.duration_ns, 100);

            let bag = Bag::open(&dir.0).unwrap();
            assert!(bag.has_summary());
            let meta = bag.metadata().unwrap();
            assert_eq!(meta.version, 9);
            assert_eq!(meta.message_count, 4);
            let topics = bag.topics();
            assert_eq!(topics.len(), topics::ALL.len() + 1);
            let ws = topics
                .iter()
                .find(|t| t.name == "/pursuit/world_state")
                .unwrap();
            assert_eq!(ws.message_count, 3);
            assert_eq!(ws.type_name, "pursuit_msgs/msg/WorldState");
            assert!(ws.offered_qos.contains("best_effort"));
            let states: Vec<WorldState> = bag
                .messages()
                .map(|m| m.unwrap())
                .filter(|m| m.topic() == "/pursuit/world_state")
                .map(|m| m.decode().unwrap())
                .collect();
            assert_eq!(states, (0..3).map(state).collect::<Vec<_>>());
            let rec = bag.metadata_record("pursuit_scenario").unwrap().unwrap();
            assert_eq!(rec["name"], "t");
            let own = bag.metadata_record("rosbag2").unwrap().unwrap();
            assert!(own["serialized_metadata"].starts_with("version: 9\n"));
            assert!(bag.metadata_record("nope").unwrap().is_none());
            let schema = bag.schema_text("pursuit_msgs/msg/WorldState").unwrap();
            assert!(schema.contains("MSG: pursuit_msgs/GridCell"));
            // The lone MCAP file opens too.
            let alone = Bag::open(bag.path()).unwrap();
            assert_eq!(alone.messages().count(), 4);
        }
    }

    #[test]
    fn a_bag_is_written_into_a_new_directory_only() {
        let dir = Dir::new("exists");
        std::fs::create_dir_all(&dir.0).unwrap();
        std::fs::write(dir.0.join("x"), "").unwrap();
        let e = BagWriter::create(&dir.0, &BagOptions::default())
            .err()
            .unwrap();
        assert!(e.to_string().contains("not empty"), "{e}");
    }

    #[test]
    fn bad_bags_are_one_line_errors() {
        let dir = Dir::new("bad");
        let summary = write_bag(&dir.0, BagCompression::None);
        let mcap_path = dir.0.join(&summary.info.file);
        let missing = Bag::open(&dir.0.join("nothing")).err().unwrap();
        assert!(missing.to_string().contains("nothing"), "{missing}");

        // Truncated: no summary, and reading stops with an error instead of a panic.
        let bytes = std::fs::read(&mcap_path).unwrap();
        let cut = dir.0.join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        if let Ok(bag) = Bag::open(&cut) {
            assert!(!bag.has_summary());
            let results: Vec<_> = bag.messages().collect();
            assert!(results.iter().any(|r| r.is_err()) || results.len() < 4);
        }
        std::fs::write(&cut, b"not a bag at all").unwrap();
        let e = Bag::open(&cut).err().unwrap().to_string();
        assert!(e.contains("not an MCAP file"), "{e}");
        assert_eq!(e.lines().count(), 1);

        std::fs::write(
            dir.0.join("metadata.yaml"),
            "rosbag2_bagfile_information: {version: 12}",
        )
        .unwrap();
        let e = Bag::open(&dir.0).err().unwrap().to_string();
        assert!(
            e.contains("storage_identifier") || e.contains("version"),
            "{e}"
        );
    }
}
