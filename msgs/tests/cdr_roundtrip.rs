//! The generated types through the CDR encoder ros2-client uses: every type round-trips, its
//! bytes follow the layout the `.msg` file implies (alignment included), and a few encodings
//! are checked against bytes written out by hand from the CDR rules.

mod common;

use pursuit_msgs::*;
use serde::Serialize;

fn cell(x: i32, y: i32) -> GridCell {
    GridCell::new(x, y)
}

fn sighting(id: u32, c: GridCell, difficulty: u8) -> EvaderSighting {
    EvaderSighting {
        id,
        cell: c,
        difficulty,
        reward: f64::from(difficulty),
        priority: 0.1 + f64::from(id),
    }
}

/// Decodes bytes as a sample's type and says whether they hold the sample's value.
type DecodesBack = Box<dyn Fn(&[u8]) -> Result<bool, String>>;

/// One encoded value, type-erased so that samples of all types fit in one list.
struct Sample {
    name: &'static str,
    json: serde_json::Value,
    bytes: Vec<u8>,
    decodes_back: DecodesBack,
}

fn entry<T: common::Message + 'static>(value: T) -> Sample {
    Sample {
        name: T::TYPE_NAME,
        json: serde_json::to_value(&value).expect("to JSON"),
        bytes: common::encode(&value).expect("encode"),
        decodes_back: Box::new(move |b: &[u8]| common::decode::<T>(b).map(|back| back == value)),
    }
}

/// A non-trivial value of each type: arrays with and without elements, strings, 1-byte fields
/// followed by wider ones (padding), extreme integers.
fn samples() -> Vec<Sample> {
    let pose = |id, c| AgentPose { id, cell: c };
    let status = |id, c, captured| EvaderStatus {
        id,
        cell: c,
        difficulty: 3,
        captured,
        captured_tick: if captured { u64::MAX } else { 0 },
    };
    let outcome = |pursuer_id, participated| PursuerOutcome {
        pursuer_id,
        participated,
        rewards: 2,
        punishments: 1,
    };
    let coalition = |group_id, evaders: Vec<u32>, pursuers: Vec<u32>| Coalition {
        group_id,
        evader_ids: evaders,
        pursuer_ids: pursuers,
    };
    vec![
        entry(cell(i32::MIN, i32::MAX)),
        entry(pose(u32::MAX, cell(-1, 1))),
        entry(status(7, cell(3, 4), true)),
        entry(WorldState {
            episode: 0,
            run_id: 0,
            header: pursuit_msgs::std_msgs::Header::map(pursuit_msgs::builtin_interfaces::Time {
                sec: 1_700_000_000,
                nanosec: 999_999_999,
            }),
            tick: 1 << 40,
            width: 40,
            height: 40,
            pursuers: (0..5)
                .map(|i| pose(i, cell(i as i32, 2 * i as i32)))
                .collect(),
            evaders: vec![status(0, cell(9, 9), false), status(1, cell(10, 2), true)],
            finished: true,
        }),
        entry(Move {
            episode: 0,
            run_id: 0,
            tick: 3,
            role: Move::ROLE_EVADER,
            agent_id: 12,
            action: Move::ACTION_LEFT,
        }),
        entry(Hello {
            role: Hello::ROLE_ORGANIZER,
            id: 0,
            node_name: "organizer — ß".into(),
        }),
        entry(sighting(2, cell(5, 6), 4)),
        entry(CoalitionInquiry {
            episode: 0,
            run_id: 0,
            round: 1,
            tick: 17,
            evaders: vec![sighting(0, cell(1, 1), 2), sighting(1, cell(2, 8), 4)],
        }),
        entry(InquiryResponse {
            episode: 0,
            run_id: 0,
            round: 1,
            pursuer_id: 4,
            cell: cell(0, 39),
            confidence: 0.5,
            credit: -3.25,
            pursuit_range: f64::MAX,
        }),
        entry(coalition(2, vec![1, 3], vec![])),
        entry(CoalitionAssignment {
            episode: 0,
            run_id: 0,
            round: 2,
            tick: 40,
            expires_tick: 100,
            flexibility: 1,
            flexibility_retargets: u32::MAX,
            coalitions: vec![
                coalition(0, vec![0], vec![1, 2, 3, 4]),
                coalition(1, vec![], vec![5]),
            ],
        }),
        entry(PayoffMap {
            episode: 0,
            run_id: 0,
            round: 2,
            group_id: 0,
            pursuer_ids: vec![1, 2, 3, 4],
            map_origin_x: -3,
            map_origin_y: 0,
            map_width: 2,
            map_height: 2,
            part: 0,
            parts: 1,
            origin_x: -3,
            origin_y: 0,
            width: 2,
            height: 2,
            values: vec![0.1, -0.2, f32::MIN_POSITIVE, 1e30],
        }),
        entry(outcome(3, false)),
        entry(CoalitionOutcome {
            episode: 0,
            run_id: 0,
            round: 2,
            tick: 100,
            outcomes: vec![outcome(1, true), outcome(2, false)],
        }),
        entry(EpisodeResult {
            episode: 0,
            run_id: 0,
            case_name: "case2".into(),
            seed: 7,
            iterations: 512,
            captured_all: false,
            evaders_captured: 3,
            flexibility: 9,
            flexibility_retargets: 4,
            trajectory_hash: "ab".repeat(32),
            missed_moves: 2,
            rounds: 11,
        }),
        entry(RejectionCount {
            reason: "of another run".into(),
            publisher: "0f".repeat(16),
            count: u64::MAX,
        }),
        entry(RejectionCounts {
            episode: 1,
            run_id: u32::MAX,
            total: 3,
            counts: vec![RejectionCount {
                reason: "invalid".into(),
                publisher: "01".repeat(16),
                count: 3,
            }],
        }),
    ]
}

#[test]
fn every_type_has_a_sample_here() {
    let names: std::collections::BTreeSet<&str> = samples().iter().map(|s| s.name).collect();
    let all: std::collections::BTreeSet<&str> = common::TYPE_NAMES.iter().copied().collect();
    assert_eq!(names, all);
}

#[test]
fn samples_round_trip_and_follow_the_msg_layout() {
    let specs = common::specs();
    for Sample {
        name,
        json,
        bytes,
        decodes_back,
    } in samples()
    {
        assert_eq!(bytes[..4], common::CDR_LE_HEADER, "{name}");
        assert_eq!(decodes_back(&bytes), Ok(true), "{name} does not round-trip");
        let mask = common::layout::layout(&specs, name, &json).unwrap();
        let body = &bytes[4..];
        assert_eq!(
            body.len(),
            mask.len(),
            "{name}: {} body bytes, the .msg layout says {}",
            body.len(),
            mask.len()
        );
        for (i, (b, data)) in body.iter().zip(&mask).enumerate() {
            assert!(*data || *b == 0, "{name}: padding byte {i} is {b:#04x}");
        }
    }
}

#[test]
fn defaults_round_trip_and_follow_the_msg_layout() {
    struct Defaults(std::collections::BTreeMap<String, pursuit_msgs::idl::MsgSpec>);
    impl common::Visit for Defaults {
        fn visit<T: common::Message>(&mut self) -> Result<(), String> {
            let value = T::default();
            let bytes = common::encode(&value)?;
            if common::decode::<T>(&bytes)? != value {
                return Err("default value does not round-trip".into());
            }
            let json = serde_json::to_value(&value).map_err(|e| e.to_string())?;
            let mask = common::layout::layout(&self.0, T::TYPE_NAME, &json)?;
            if mask.len() + 4 != bytes.len() {
                return Err(format!(
                    "{} bytes, layout says {}",
                    bytes.len(),
                    mask.len() + 4
                ));
            }
            Ok(())
        }
    }
    let failures = common::visit_all(&mut Defaults(common::specs()));
    assert!(failures.is_empty(), "{failures:#?}");
}

fn hex_of<T: Serialize + common::Message>(value: &T) -> String {
    hex::encode(common::encode(value).unwrap())
}

/// Byte strings written from the CDR rules: little endian, each primitive aligned to its own
/// size from the start of the body, sequences and strings prefixed by a u32 count (strings
/// count their NUL), no padding after the last field.
#[test]
fn hand_checked_encodings() {
    assert_eq!(
        hex_of(&cell(1, -1)),
        "00010000" /* header */
            .to_owned()
            + "01000000"
            + "ffffffff"
    );
    assert_eq!(
        hex_of(&Move {
            episode: 5,
            run_id: 9,
            tick: 42,
            role: 1,
            agent_id: 7,
            action: 4
        }),
        [
            "00010000",
            "05000000",         // episode u32 at 0
            "09000000",         // run_id u32 at 4
            "2a00000000000000", // tick u64 at 8
            "01",               // role u8 at 16
            "000000",           // pad to 20
            "07000000",         // agent_id u32 at 20
            "04",               // action u8 at 24, end of message
        ]
        .concat()
    );
    assert_eq!(
        hex_of(&Hello {
            role: 2,
            id: 11,
            node_name: "ab".into()
        }),
        ["00010000", "02", "000000", "0b000000", "03000000", "616200"].concat()
    );
    assert_eq!(
        hex_of(&EvaderStatus {
            id: 1,
            cell: cell(2, 3),
            difficulty: 4,
            captured: true,
            captured_tick: 9
        }),
        [
            "00010000",
            "01000000",         // id
            "02000000",         // cell.x
            "03000000",         // cell.y
            "04",               // difficulty at 12
            "01",               // captured at 13
            "0000",             // pad to 16
            "0900000000000000", // captured_tick u64 at 16
        ]
        .concat()
    );
    assert_eq!(
        hex_of(&Coalition {
            group_id: 5,
            evader_ids: vec![],
            pursuer_ids: vec![1, 2]
        }),
        ["00010000", "05000000", "00000000", "02000000", "01000000", "02000000"].concat()
    );
    // The two flexibility counts sit side by side: the second u32 needs no padding, and the
    // coalitions' count follows it at 40.
    assert_eq!(
        hex_of(&CoalitionAssignment {
            episode: 5,
            run_id: 0,
            round: 3,
            tick: 40,
            expires_tick: 50,
            flexibility: 6,
            flexibility_retargets: 2,
            coalitions: vec![],
        }),
        [
            "00010000",
            "05000000",         // episode u32 at 0
            "00000000",         // run_id u32 at 4
            "03000000",         // round u32 at 8
            "00000000",         // pad to 16
            "2800000000000000", // tick u64 at 16
            "3200000000000000", // expires_tick u64 at 24
            "06000000",         // flexibility u32 at 32
            "02000000",         // flexibility_retargets u32 at 36
            "00000000",         // coalitions: count 0 at 40
        ]
        .concat()
    );
}
