//! Fuzzing the decoders of every message of the protocol (docs/RELIABILITY.md): each kind
//! of `pursuit_msgs::Message` gets generated samples — arbitrary messages encoded, their CDR
//! bytes mutated, random bytes, both byte orders — and decodes them as the nodes'
//! subscriptions do (RustDDS's CDR deserializer, `cdr-encoding`). No input may panic, and
//! whatever decodes must encode and decode back to the same bytes.
//!
//! Inputs per kind: 100 000 by default (about a second in all); `PURSUIT_FUZZ_INPUTS=1000000`
//! for the full run of docs/RELIABILITY.md.

mod fuzz;

use arbitrary::Unstructured;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
const HEADER_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// One sample for kind `kind`.
fn sample(rng: &mut ChaCha8Rng, kind: usize) -> Vec<u8> {
    let header = if rng.random_bool(0.1) {
        HEADER_BE
    } else {
        HEADER_LE
    };
    let mut body = match rng.random_range(0..10) {
        // Random bytes.
        0 | 1 => {
            let mut b = vec![0u8; rng.random_range(0..160)];
            rng.fill_bytes(&mut b);
            b
        }
        // An arbitrary message of this kind, encoded: valid, or mutated.
        _ => {
            let mut raw = vec![0u8; rng.random_range(0..512)];
            rng.fill_bytes(&mut raw);
            let message = fuzz::arbitrary_of(kind, &mut Unstructured::new(&raw))
                .expect("arbitrary never fails on enough bytes");
            let mut body = fuzz::encode(&message);
            if rng.random_bool(0.8) {
                fuzz::mutate(rng, &mut body);
            }
            body
        }
    };
    if rng.random_bool(0.02) {
        body.clear();
    }
    let mut out = header.to_vec();
    out.extend_from_slice(&body);
    if rng.random_bool(0.02) {
        out.truncate(rng.random_range(0..4));
    }
    out
}

/// Decodes `sample`; what decodes re-encodes to bytes that decode to the same encoding.
fn check(kind: usize, sample: &[u8]) -> bool {
    let Some(message) = fuzz::decode_sample(kind, sample) else {
        return false;
    };
    assert_eq!(fuzz::kind(&message), kind);
    let body = fuzz::encode(&message);
    let (again, used) = fuzz::decode(kind, &body, false).expect("an encoding decodes");
    assert_eq!(used, body.len(), "the whole encoding is used");
    assert_eq!(fuzz::encode(&again), body, "decode(encode(m)) encodes as m");
    true
}

#[test]
fn every_message_kind_decodes_any_sample_without_panicking() {
    let wanted = fuzz::inputs(100_000);
    let started = std::time::Instant::now();
    for kind in 0..fuzz::KINDS {
        let mut decoded = 0u64;
        let target = format!("decode/{kind}");
        let (inputs, _) = fuzz::run_cases(&target, wanted, |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((kind as u64) << 56));
            for _ in 0..1000 {
                let s = sample(&mut rng, kind);
                decoded += u64::from(check(kind, &s));
            }
            1000
        });
        eprintln!("{target}: {inputs} samples, {decoded} decoded");
        assert!(
            decoded > inputs / 20,
            "{target}: the generator decodes too rarely"
        );
    }
    eprintln!(
        "{} kinds x {wanted} samples in {:.1} s",
        fuzz::KINDS,
        started.elapsed().as_secs_f64()
    );
}
