//! What the fuzz tests share (docs/RELIABILITY.md): how many inputs a run makes, the CDR codec
//! of every message of the protocol, generated messages (arbitrary ones, and mutations of the
//! genuine messages of an episode made on their CDR bytes, so that they stay well typed and
//! stay close to what a driver expects), and the replay of kept seeds.
//!
//! Nothing here names a message's fields: the messages come from `pursuit_msgs`'
//! `with_every_message!` and `arbitrary`, the mutations work on the wire format, so a field
//! added to a `.msg` file is fuzzed without a change here.

#![allow(dead_code, unused_imports)]

use arbitrary::{Arbitrary, Unstructured};
use byteorder::{BigEndian, LittleEndian};
use pursuit_msgs::Message;
use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Inputs per fuzz target: `PURSUIT_FUZZ_INPUTS` if set (the documented full run sets
/// 1000000), else `default`, the count of the ordinary test run.
pub fn inputs(default: u64) -> u64 {
    match std::env::var("PURSUIT_FUZZ_INPUTS") {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("PURSUIT_FUZZ_INPUTS={v}: not a count")),
        Err(_) => default,
    }
}

/// The seed of a run's first case: `PURSUIT_FUZZ_SEED`, else a fixed one, so that the
/// ordinary run is the same every time and a failure names the case seed that replays it.
pub fn base_seed() -> u64 {
    std::env::var("PURSUIT_FUZZ_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0x5eed_f022)
}

/// The kept case seeds of `target` (`tests/fuzz/regressions.txt`: `target seed` per line,
/// `#` comments): cases that once failed, replayed before the generated ones.
pub fn kept_seeds(target: &str) -> Vec<u64> {
    include_str!("regressions.txt")
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter_map(|l| l.split_once(char::is_whitespace))
        .filter(|(t, _)| *t == target)
        .map(|(_, s)| {
            s.trim()
                .parse()
                .unwrap_or_else(|_| panic!("regressions.txt: bad seed `{s}`"))
        })
        .collect()
}

/// Runs `case(seed)` for the kept seeds of `target`, then for generated seeds until `case`
/// has reported `wanted` inputs in all. A panic names the case seed (and the input, if the
/// case printed it first) and fails the test: put `target seed` in regressions.txt once
/// fixed. Returns the number of inputs and cases run.
pub fn run_cases(target: &str, wanted: u64, mut case: impl FnMut(u64) -> u64) -> (u64, u64) {
    let mut done = 0u64;
    let mut cases = 0u64;
    let mut run = |seed: u64, done: &mut u64| {
        match catch_unwind(AssertUnwindSafe(|| case(seed))) {
            Ok(n) => *done += n,
            Err(_) => panic!(
                "fuzz target `{target}` panicked on case seed {seed}; replay it with \
                 PURSUIT_FUZZ_SEED={seed} (one case) and keep it in tests/fuzz/regressions.txt"
            ),
        }
        cases += 1;
    };
    for seed in kept_seeds(target) {
        run(seed, &mut done);
    }
    let base = base_seed();
    let mut i = 0u64;
    while done < wanted {
        run(base.wrapping_add(i), &mut done);
        i += 1;
    }
    (done, cases)
}

macro_rules! codec {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// The number of message kinds (variants of `Message`).
        pub const KINDS: usize = [$(stringify!($variant)),*].len();

        /// The variant number of a message, in `with_every_message!` order.
        pub fn kind(m: &Message) -> usize {
            let mut i = 0;
            $(
                if let Message::$variant(_) = m {
                    return i;
                }
                i += 1;
            )*
            unreachable!("{i} kinds")
        }

        /// A message's CDR body, little endian, as ros2-client writes it after the header.
        pub fn encode(m: &Message) -> Vec<u8> {
            match m {
                $(Message::$variant(v) => cdr_encoding::to_vec::<$ty, LittleEndian>(v)
                    .expect("every message encodes"),)*
            }
        }

        /// Decodes a body as message kind `kind`, little or big endian: what RustDDS does with
        /// a received sample (its CDR adapter runs this deserializer). Returns the message and
        /// the bytes it used.
        pub fn decode(kind: usize, body: &[u8], big_endian: bool) -> Option<(Message, usize)> {
            let mut i = 0;
            $(
                if kind == i {
                    let decoded = if big_endian {
                        cdr_encoding::from_bytes::<$ty, BigEndian>(body)
                    } else {
                        cdr_encoding::from_bytes::<$ty, LittleEndian>(body)
                    };
                    return decoded.ok().map(|(v, used)| (Message::$variant(v), used));
                }
                i += 1;
            )*
            let _ = i;
            None
        }

        /// An arbitrary message of kind `kind`.
        pub fn arbitrary_of(kind: usize, u: &mut Unstructured) -> Option<Message> {
            let mut i = 0;
            $(
                if kind == i {
                    return <$ty>::arbitrary(u).ok().map(Message::$variant);
                }
                i += 1;
            )*
            let _ = i;
            None
        }
    };
}

mod types {
    use super::*;
    use pursuit_msgs::*;
    pursuit_msgs::with_every_message!(codec);
}
pub use types::{arbitrary_of, decode, encode, kind, KINDS};

/// Decodes a whole sample (the 4-byte encapsulation header, then the body) the way the nodes'
/// subscriptions do: CDR little endian (0x0001) or big endian (0x0000), anything else
/// refused.
pub fn decode_sample(kind: usize, sample: &[u8]) -> Option<Message> {
    let (header, body) = (sample.get(..4)?, &sample[4..]);
    match [header[0], header[1]] {
        [0x00, 0x01] => decode(kind, body, false).map(|(m, _)| m),
        [0x00, 0x00] => decode(kind, body, true).map(|(m, _)| m),
        _ => None,
    }
}

/// An arbitrary message of any kind, from `len` random bytes.
pub fn arbitrary_message(rng: &mut ChaCha8Rng, len: usize) -> Option<Message> {
    let mut bytes = vec![0u8; len];
    rng.fill_bytes(&mut bytes);
    let mut u = Unstructured::new(&bytes);
    Message::arbitrary(&mut u).ok()
}

/// Values that break code: the ends of the integer types, around zero, NaN and infinities.
fn interesting_u32(rng: &mut ChaCha8Rng, old: u32) -> u32 {
    match rng.random_range(0..14) {
        0 => 0,
        1 => 1,
        2 => 2,
        3 => u32::MAX,
        4 => u32::MAX - 1,
        5 => i32::MAX as u32,
        6 => i32::MIN as u32,
        7 => old.wrapping_add(1),
        8 => old.wrapping_sub(1),
        9 => old.wrapping_add(rng.random_range(2..1000)),
        10 => f32::NAN.to_bits(),
        11 => f32::INFINITY.to_bits(),
        12 => (-1.0f32).to_bits(),
        _ => rng.random(),
    }
}

fn interesting_u64(rng: &mut ChaCha8Rng, old: u64) -> u64 {
    match rng.random_range(0..10) {
        0 => 0,
        1 => u64::MAX,
        2 => i64::MAX as u64,
        3 => old.wrapping_add(1),
        4 => old.wrapping_sub(1),
        5 => old.wrapping_add(rng.random_range(2..1_000_000)),
        6 => f64::NAN.to_bits(),
        7 => f64::NEG_INFINITY.to_bits(),
        8 => 1e300f64.to_bits(),
        _ => rng.random(),
    }
}

/// One to three mutations of a CDR body: a 4- or 8-byte aligned word set to an interesting
/// value (a count, a tick, an id, a float, a sequence length), a bit flipped, a byte set, a
/// run of random bytes written, the body cut short or extended.
pub fn mutate(rng: &mut ChaCha8Rng, body: &mut Vec<u8>) {
    for _ in 0..rng.random_range(1..=3) {
        let len = body.len();
        match rng.random_range(0..10) {
            0..=3 if len >= 4 => {
                let at = rng.random_range(0..len / 4) * 4;
                let old = u32::from_le_bytes(body[at..at + 4].try_into().unwrap());
                let new = interesting_u32(rng, old);
                body[at..at + 4].copy_from_slice(&new.to_le_bytes());
            }
            4 | 5 if len >= 8 => {
                let at = rng.random_range(0..len / 8) * 8;
                let old = u64::from_le_bytes(body[at..at + 8].try_into().unwrap());
                let new = interesting_u64(rng, old);
                body[at..at + 8].copy_from_slice(&new.to_le_bytes());
            }
            6 if len > 0 => {
                let at = rng.random_range(0..len);
                body[at] ^= 1 << rng.random_range(0..8);
            }
            7 if len > 0 => {
                let at = rng.random_range(0..len);
                let n = rng.random_range(1..=16).min(len - at);
                rng.fill_bytes(&mut body[at..at + n]);
            }
            8 if len > 0 => body.truncate(rng.random_range(0..len)),
            _ => {
                let n = rng.random_range(1..=32);
                body.extend((0..n).map(|_| rng.random::<u8>()));
            }
        }
    }
}

/// A well-typed message near `genuine`: its CDR bytes mutated and decoded back as the same
/// kind; `None` when the mutation does not decode.
pub fn mutated(rng: &mut ChaCha8Rng, genuine: &Message) -> Option<Message> {
    let mut body = encode(genuine);
    mutate(rng, &mut body);
    decode(kind(genuine), &body, false).map(|(m, _)| m)
}
