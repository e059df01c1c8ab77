//! Writes a small bag with one message on every topic (and a /rosout line), for trying the
//! readers of docs/BAGS.md without running the node system:
//! `cargo run -p pursuit_bag --example sample_bag -- OUT_DIR [zstd]`.

use pursuit_bag::{cdr, BagCompression, BagOptions, BagTopic, BagWriter};
use pursuit_msgs::*;

#[derive(serde::Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

/// rcl_interfaces/msg/Log in field order.
#[derive(serde::Serialize)]
struct Log {
    stamp: Time,
    level: u8,
    name: String,
    msg: String,
    file: String,
    function: String,
    line: u32,
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(dir) = args.next() else {
        eprintln!("sample_bag: usage: sample_bag OUT_DIR [zstd]");
        std::process::exit(2);
    };
    let compression = match args.next().as_deref() {
        Some("zstd") => BagCompression::Zstd,
        _ => BagCompression::None,
    };
    if let Err(e) = write(std::path::Path::new(&dir), compression) {
        eprintln!("sample_bag: {e}");
        std::process::exit(1);
    }
}

fn write(
    dir: &std::path::Path,
    compression: BagCompression,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut w = BagWriter::create(
        dir,
        &BagOptions {
            compression,
            ros_distro: None,
        },
    )?;
    let t0 = 1_700_000_000_000_000_000u64;
    let cell = GridCell::new(3, 4);
    let payloads: Vec<(BagTopic, Vec<u8>)> = BagTopic::all_default()
        .into_iter()
        .map(|t| {
            let p = match t.type_name.rsplit('/').next().unwrap_or("") {
                "Hello" => cdr::encode(&Hello {
                    role: 1,
                    id: 2,
                    node_name: "/pursuer_2".into(),
                }),
                "WorldState" => cdr::encode(&WorldState {
                    episode: 0,
                    run_id: 0,
                    header: Default::default(),
                    tick: 0,
                    width: 10,
                    height: 10,
                    pursuers: vec![AgentPose { id: 0, cell }],
                    evaders: vec![EvaderStatus {
                        id: 0,
                        cell,
                        difficulty: 3,
                        captured: false,
                        captured_tick: 0,
                    }],
                    finished: false,
                }),
                "Move" => cdr::encode(&Move {
                    episode: 0,
                    run_id: 0,
                    tick: 0,
                    role: 0,
                    agent_id: 0,
                    action: 1,
                }),
                "CoalitionInquiry" => cdr::encode(&CoalitionInquiry::default()),
                "InquiryResponse" => cdr::encode(&InquiryResponse {
                    confidence: 0.5,
                    ..Default::default()
                }),
                "CoalitionAssignment" => cdr::encode(&CoalitionAssignment {
                    coalitions: vec![Coalition {
                        group_id: 0,
                        evader_ids: vec![0],
                        pursuer_ids: vec![0],
                    }],
                    ..Default::default()
                }),
                "PayoffMap" => cdr::encode(&PayoffMap {
                    map_width: 1,
                    map_height: 2,
                    parts: 1,
                    width: 1,
                    height: 2,
                    values: vec![0.25, 1.5],
                    ..Default::default()
                }),
                "CoalitionOutcome" => cdr::encode(&CoalitionOutcome::default()),
                "EpisodeResult" => cdr::encode(&EpisodeResult {
                    case_name: "SOFM+AGRMF".into(),
                    ..Default::default()
                }),
                _ => cdr::encode(&Log {
                    stamp: Time { sec: 1, nanosec: 2 },
                    level: 20,
                    name: "world".into(),
                    msg: "hello".into(),
                    file: "world.rs".into(),
                    function: "main".into(),
                    line: 7,
                }),
            };
            p.map(|p| (t, p))
        })
        .collect::<Result<_, _>>()?;
    for (i, (topic, payload)) in payloads.iter().enumerate() {
        let id = w.add_topic(topic)?;
        w.write(id, t0 + i as u64 * 1_000_000, payload)?;
    }
    let summary = w.finish()?;
    println!(
        "{} messages in {}",
        summary.info.message_count,
        summary.dir.display()
    );
    Ok(())
}
