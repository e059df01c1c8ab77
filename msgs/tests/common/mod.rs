//! Pieces shared by the interface-package tests: the list of generated types (so a test can
//! run a generic check on each), the encoding ros2-client uses, and an independent CDR layout
//! computed from the `.msg` files.

#![allow(dead_code)]

pub mod layout;

use std::fmt::Debug;

use pursuit_msgs::RosMessage;
use serde::{de::DeserializeOwned, Serialize};

/// What every generated message offers; the generic checks need all of it.
pub trait Message: RosMessage + Serialize + DeserializeOwned + PartialEq + Debug + Default {}
impl<T: RosMessage + Serialize + DeserializeOwned + PartialEq + Debug + Default> Message for T {}

/// Something a check can do with one message type, whatever the type is.
pub trait Visit {
    fn visit<T: Message>(&mut self) -> Result<(), String>;
}

/// Every generated type, by name. A test compares this list with `MESSAGE_FILES`, so a new
/// `.msg` file that is not added here fails loudly instead of going unchecked.
pub const TYPE_NAMES: &[&str] = &[
    "AgentPose",
    "Coalition",
    "CoalitionAssignment",
    "CoalitionInquiry",
    "CoalitionOutcome",
    "EpisodeResult",
    "EvaderSighting",
    "EvaderStatus",
    "GridCell",
    "Hello",
    "InquiryResponse",
    "Move",
    "PayoffMap",
    "PursuerOutcome",
    "RejectionCount",
    "RejectionCounts",
    "WorldState",
];

/// Runs `v` for the type called `name`.
pub fn visit_by_name<V: Visit>(name: &str, v: &mut V) -> Result<(), String> {
    use pursuit_msgs::*;
    match name {
        "AgentPose" => v.visit::<AgentPose>(),
        "Coalition" => v.visit::<Coalition>(),
        "CoalitionAssignment" => v.visit::<CoalitionAssignment>(),
        "CoalitionInquiry" => v.visit::<CoalitionInquiry>(),
        "CoalitionOutcome" => v.visit::<CoalitionOutcome>(),
        "EpisodeResult" => v.visit::<EpisodeResult>(),
        "EvaderSighting" => v.visit::<EvaderSighting>(),
        "EvaderStatus" => v.visit::<EvaderStatus>(),
        "GridCell" => v.visit::<GridCell>(),
        "Hello" => v.visit::<Hello>(),
        "InquiryResponse" => v.visit::<InquiryResponse>(),
        "Move" => v.visit::<Move>(),
        "PayoffMap" => v.visit::<PayoffMap>(),
        "PursuerOutcome" => v.visit::<PursuerOutcome>(),
        "RejectionCount" => v.visit::<RejectionCount>(),
        "RejectionCounts" => v.visit::<RejectionCounts>(),
        "WorldState" => v.visit::<WorldState>(),
        other => Err(format!("no generated type named {other}")),
    }
}

/// Runs `v` for every generated type, collecting every failure rather than stopping at one.
pub fn visit_all<V: Visit>(v: &mut V) -> Vec<String> {
    TYPE_NAMES
        .iter()
        .filter_map(|name| visit_by_name(name, v).err().map(|e| format!("{name}: {e}")))
        .collect()
}

/// The encapsulation header ros2-client writes before a CDR body: CDR little endian
/// (representation identifier 0x0001), options 0.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A serialized sample as ros2-client sends it: the header, then the little-endian CDR body.
pub fn encode<T: Message>(value: &T) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(value)
        .map_err(|e| format!("cdr-encoding: {e}"))?;
    let mut out = CDR_LE_HEADER.to_vec();
    out.extend_from_slice(&body);
    Ok(out)
}

/// The body length a sender may pad a `len`-byte body to: rmw_fastrtps pads the bodies of
/// fixed-size messages to a multiple of 4 (leaving the header's options at 0), ros2-client
/// never pads. Receivers on both sides ignore such trailing bytes.
pub fn padded_body_len(len: usize) -> usize {
    len.div_ceil(4) * 4
}

/// Decodes a serialized sample (header + body): every byte must be used, except trailing
/// padding up to a 4-byte boundary of the body.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<T, String> {
    let body = bytes.strip_prefix(&CDR_LE_HEADER[..2]).ok_or_else(|| {
        format!(
            "not CDR little endian: header {:02x?}",
            &bytes[..bytes.len().min(4)]
        )
    })?;
    let body = body.get(2..).ok_or("shorter than its header")?;
    let (value, used) = cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)
        .map_err(|e| format!("cdr-encoding: {e}"))?;
    if used != body.len() && padded_body_len(used) != body.len() {
        return Err(format!(
            "{} trailing byte(s) after the message",
            body.len() - used
        ));
    }
    Ok(value)
}

/// The parsed `.msg` specs of the package, by name.
pub fn specs() -> std::collections::BTreeMap<String, pursuit_msgs::idl::MsgSpec> {
    let mut specs: std::collections::BTreeMap<String, pursuit_msgs::idl::MsgSpec> =
        pursuit_msgs::MESSAGE_FILES
            .iter()
            .map(|(name, text)| {
                let spec = pursuit_msgs::idl::parse(name, text)
                    .unwrap_or_else(|e| panic!("{name}.msg: {e}"));
                (name.to_string(), spec)
            })
            .collect();
    // The standard types the messages contain, by the name the messages give them.
    fn standard<M: pursuit_msgs::RosMessage>() -> (String, pursuit_msgs::idl::MsgSpec) {
        let text: String = M::FIELDS
            .iter()
            .map(|(n, t)| format!("{t} {n}\n"))
            .collect();
        let spec = pursuit_msgs::idl::parse(M::TYPE_NAME, &text).expect("standard type");
        (format!("{}/{}", M::PACKAGE, M::TYPE_NAME), spec)
    }
    specs.extend([
        standard::<pursuit_msgs::std_msgs::Header>(),
        standard::<pursuit_msgs::builtin_interfaces::Time>(),
    ]);
    specs
}
