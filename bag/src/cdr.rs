//! Message payloads as a bag stores them: the 4-byte encapsulation header (representation
//! identifier, then two option bytes) followed by the CDR body, exactly what travels in a DDS
//! sample. Encoding is ros2-client's (RustDDS's `CDRSerializerAdapter` little endian, which
//! is `cdr_encoding::to_writer` behind the header), so a re-serialized message is the sample
//! its publisher sent.

use serde::{de::DeserializeOwned, Serialize};

/// CDR little endian, options 0: what ros2-client and rclpy on x86 write.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// CDR big endian (a reader must accept it; nothing here writes it).
const CDR_BE_ID: [u8; 2] = [0x00, 0x00];

/// A payload that does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("payload of {0} byte(s) is shorter than its encapsulation header")]
    Short(usize),
    #[error("not plain CDR (encapsulation {0:02x} {1:02x})")]
    Encapsulation(u8, u8),
    #[error("CDR: {0}")]
    Codec(String),
}

/// The payload of `message`: header and little-endian body.
pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut out, message)
        .map_err(|e| CdrError::Codec(e.to_string()))?;
    Ok(out)
}

/// Decodes a payload of either byte order. Trailing bytes (alignment padding some writers
/// add) are ignored, as every DDS reader does.
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::Short(payload.len()));
    }
    let body = &payload[4..];
    let decoded = match [payload[0], payload[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body),
        id if id == CDR_BE_ID => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body),
        [a, b] => return Err(CdrError::Encapsulation(a, b)),
    };
    decoded
        .map(|(value, _)| value)
        .map_err(|e| CdrError::Codec(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::{GridCell, Hello, Move};

    #[test]
    fn round_trip_with_the_header() {
        let m = Hello {
            role: 2,
            id: 11,
            node_name: "pursuer_11".to_string(),
        };
        let bytes = encode(&m).unwrap();
        assert_eq!(bytes[..4], CDR_LE_HEADER);
        assert_eq!(decode::<Hello>(&bytes).unwrap(), m);
        // u8 role, padding, u32 id, u32 length, the string with its NUL.
        assert_eq!(bytes.len(), 4 + 4 + 4 + 4 + 11);
    }

    #[test]
    fn trailing_padding_is_ignored_and_bad_input_is_an_error() {
        let m = Move {
            episode: 0,
            run_id: 0,
            tick: 42,
            role: 1,
            agent_id: 7,
            action: 4,
        };
        let mut bytes = encode(&m).unwrap();
        bytes.extend([0, 0, 0]);
        assert_eq!(decode::<Move>(&bytes).unwrap(), m);
        assert_eq!(decode::<Move>(&bytes[..3]), Err(CdrError::Short(3)));
        assert!(matches!(
            decode::<Move>(&[0, 7, 0, 0, 1]),
            Err(CdrError::Encapsulation(0, 7))
        ));
        assert!(matches!(
            decode::<GridCell>(&CDR_LE_HEADER),
            Err(CdrError::Codec(_))
        ));
    }
}
