//! The world's checkpoint (docs/PROTOCOL.md, "A world that restarts"): what a world restarted
//! after a crash needs to go on with the run where it stopped, produced by the driver as an
//! output each time a tick opens, before its state goes out, so no agent ever sees a state
//! that the checkpoint does not hold. A world started from it replays the episode's moves on a
//! fresh machine — which gives the same positions, generator and trajectory hash as the
//! machine that died — and opens the checkpoint's tick again.
//!
//! The checkpoint is a journal, so that a tick costs what one tick holds however long the
//! episode: a header line `pursuit-world-checkpoint <version> <sha256 of the run plan>`, then
//! one record a line, `<sha256 of the record> <record as JSON>`. The first record is a
//! [`Checkpoint`] whole (a [`Persist::Replace`] of the file: temp file, fsync, rename), written
//! as each episode starts and when a world resumes; every later tick appends a [`TickRecord`]
//! (a [`Persist::Append`], fsynced): the moves of the tick that closed and what else changed.
//! Read back, the records fold into the [`Checkpoint`] of the last tick. A last record cut
//! short (no end of line: the crash came while it was written, so its state never went out)
//! is dropped and its tick opened again; any other record that is not whole, does not match
//! its digest or does not follow the tick before it is refused, as is a file of another
//! version, or of another scenario or run plan, or whose moves do not replay to its own
//! trajectory hash.

use super::{Participant, Peer};
use crate::grid::Action;
use crate::machine::WorldMachine;
use crate::moves::MoveBook;
use crate::plan::RunPlan;
use crate::result::{EpisodeResult, Timing};
use crate::rules::Side;
use crate::schedule::{LedgerDelta, RoundLedger};
use pursuit_msgs::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The first word of a checkpoint file.
pub const MAGIC: &str = "pursuit-world-checkpoint";
/// The version this build writes and reads (1: the whole checkpoint rewritten every tick).
pub const VERSION: u32 = 2;

/// What the node does with a checkpoint output, before it carries out anything after it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Persist {
    /// A new journal: the file replaced by these bytes atomically (temp file, fsync, rename).
    Replace(Vec<u8>),
    /// One tick's record: appended to the file, and the file fsynced.
    Append(Vec<u8>),
}

impl Persist {
    /// The bytes to write.
    pub fn bytes(&self) -> &[u8] {
        match self {
            Persist::Replace(b) | Persist::Append(b) => b,
        }
    }

    /// A file's bytes after this write.
    pub fn apply_to(self, file: &mut Vec<u8>) {
        match self {
            Persist::Replace(b) => *file = b,
            Persist::Append(b) => file.extend(b),
        }
    }
}

/// Everything a restarted world takes from the one that died: a journal's first record, and
/// what its records fold into.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The SHA-256 of the run plan (scenario, cases, episodes): a checkpoint resumes only the
    /// run it was written by. The file's header carries it.
    #[serde(skip)]
    pub plan: String,
    pub run_id: u32,
    /// The episode in play, and the ticks of the run's earlier episodes (for the sim time).
    pub episode: u32,
    pub ticks_before: u64,
    /// The tick whose state was about to go out.
    pub tick: u64,
    /// The episode's moves, one string per tick played: each pursuer's action by id, then
    /// each evader's (`U`, `D`, `L`, `R`, `S`, `-` for none).
    pub moves: Vec<String>,
    /// The world's record of the coalition rounds, as the tick opened.
    pub rounds: RoundLedger,
    /// The trajectory hash of the episode up to `tick`, which the replay must give.
    pub trajectory_hash: String,
    /// The stamp of `tick`'s state, which its repeats keep.
    pub stamp: Time,
    /// Who speaks for which node: each participant bound at the hellos (the organizer's
    /// re-bound at each failover).
    pub bound: Vec<(String, String)>,
    /// The organizer failover epochs announced in the run: (epoch, pursuer, tick), oldest
    /// first; the epoch in force is the last one's (0 for none).
    pub epochs: Vec<(u32, u32, u64)>,
    /// The results of the run's earlier episodes.
    pub reports: Vec<SavedReport>,
    /// How many trace lines the world had written (the node cuts the trace file to these).
    pub trace_lines: u64,
    /// Whether reading the journal dropped a last record cut short.
    #[serde(skip)]
    pub torn: bool,
}

/// What a tick adds to the journal: the tick it opens, the moves of the tick before, and what
/// else changed. The bindings and the epochs are there only when they changed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    pub tick: u64,
    pub moves: String,
    pub rounds: LedgerDelta,
    pub trajectory_hash: String,
    pub stamp: Time,
    pub trace_lines: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound: Option<Vec<(String, String)>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epochs: Option<Vec<(u32, u32, u64)>>,
}

impl TickRecord {
    /// The line the journal appends.
    pub fn append(self) -> Persist {
        Persist::Append(Record::Tick(Box::new(self)).line())
    }
}

/// A journal's line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Record {
    Start(Box<Checkpoint>),
    Tick(Box<TickRecord>),
}

impl Record {
    fn line(&self) -> Vec<u8> {
        let json = serde_json::to_string(self).expect("a checkpoint record serializes");
        let digest = hex::encode(Sha256::digest(json.as_bytes()));
        format!("{digest} {json}\n").into_bytes()
    }

    /// A whole line's record (without its end of line), checked against its digest.
    fn of_line(line: &[u8], n: usize) -> Result<Self, String> {
        let corrupt = |what: &str| format!("corrupt checkpoint: record {n} {what}");
        let text = std::str::from_utf8(line).map_err(|_| corrupt("is not text"))?;
        let (digest, json) = text
            .split_once(' ')
            .ok_or_else(|| corrupt("has no digest"))?;
        if hex::encode(Sha256::digest(json.as_bytes())) != digest {
            return Err(corrupt("does not match its digest"));
        }
        serde_json::from_str(json).map_err(|e| corrupt(&format!("is unreadable: {e}")))
    }
}

/// An earlier episode's report, as the result file needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedReport {
    pub episode: u32,
    pub result: EpisodeResult,
    pub timing: Timing,
}

/// The digest a checkpoint names its run plan by.
pub fn plan_digest(plan: &RunPlan) -> String {
    let cases: Vec<&str> = plan.cases().iter().map(|c| c.name()).collect();
    let text = serde_json::json!({
        "base": plan.base(),
        "cases": cases,
        "per_case": plan.per_case(),
    })
    .to_string();
    hex::encode(Sha256::digest(text.as_bytes()))
}

fn action_char(a: Option<Action>) -> char {
    match a {
        Some(Action::Up) => 'U',
        Some(Action::Down) => 'D',
        Some(Action::Left) => 'L',
        Some(Action::Right) => 'R',
        Some(Action::Stay) => 'S',
        None => '-',
    }
}

fn char_action(c: char) -> Result<Option<Action>, String> {
    Ok(Some(match c {
        'U' => Action::Up,
        'D' => Action::Down,
        'L' => Action::Left,
        'R' => Action::Right,
        'S' => Action::Stay,
        '-' => return Ok(None),
        other => return Err(format!("move `{other}` is no action")),
    }))
}

/// One tick's moves as a checkpoint keeps them.
pub fn encode_book(book: &MoveBook, pursuers: u32, evaders: u32) -> String {
    let p = (0..pursuers).map(|id| action_char(book.action(Side::Pursuer, id)));
    let e = (0..evaders).map(|id| action_char(book.action(Side::Evader, id)));
    p.chain(e).collect()
}

impl Checkpoint {
    /// A new journal's bytes: the header line, then this checkpoint as its first record.
    pub fn start(&self) -> Persist {
        let mut bytes = format!("{MAGIC} {VERSION} {}\n", self.plan).into_bytes();
        bytes.extend(Record::Start(Box::new(self.clone())).line());
        Persist::Replace(bytes)
    }

    /// Reads a journal's bytes: its header, then its records folded into the checkpoint of
    /// the last tick (not yet checked against a run: see [`Checkpoint::replay`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        let (header, mut rest) = match bytes.iter().position(|&b| b == b'\n') {
            Some(i) => (&bytes[..i], &bytes[i + 1..]),
            None => return Err("not a world checkpoint (no header line)".to_string()),
        };
        let header =
            std::str::from_utf8(header).map_err(|_| "not a world checkpoint (not text)")?;
        let mut words = header.split(' ');
        if words.next() != Some(MAGIC) {
            return Err(format!("not a world checkpoint (no `{MAGIC}` header)"));
        }
        let version = words.next().unwrap_or("");
        if version != VERSION.to_string() {
            return Err(format!(
                "a checkpoint of format version `{version}`; this world reads version {VERSION}"
            ));
        }
        let plan = words.next().unwrap_or("").to_string();
        let mut cp: Option<Checkpoint> = None;
        let mut n = 0;
        while !rest.is_empty() {
            n += 1;
            let Some(end) = rest.iter().position(|&b| b == b'\n') else {
                // Cut short by the crash: its tick's state never went out.
                match &mut cp {
                    Some(cp) if n > 1 => cp.torn = true,
                    _ => return Err(format!("corrupt checkpoint: record {n} is cut short")),
                }
                break;
            };
            let record = Record::of_line(&rest[..end], n)?;
            rest = &rest[end + 1..];
            match (record, &mut cp) {
                (Record::Start(start), None) => cp = Some(*start),
                (Record::Tick(t), Some(cp)) => cp.apply(*t, n)?,
                (Record::Start(_), Some(_)) => {
                    return Err(format!(
                        "corrupt checkpoint: record {n} starts another journal"
                    ))
                }
                (Record::Tick(_), None) => {
                    return Err("corrupt checkpoint: the journal has no first record".to_string())
                }
            }
        }
        let mut cp = cp.ok_or("corrupt checkpoint: no record")?;
        cp.plan = plan;
        Ok(cp)
    }

    /// The record of tick `record.tick`, which must be the next.
    fn apply(&mut self, record: TickRecord, n: usize) -> Result<(), String> {
        if record.tick != self.tick + 1 {
            return Err(format!(
                "corrupt checkpoint: record {n} is of tick {} after tick {}",
                record.tick, self.tick
            ));
        }
        self.tick = record.tick;
        self.moves.push(record.moves);
        self.rounds.apply(record.rounds);
        self.trajectory_hash = record.trajectory_hash;
        self.stamp = record.stamp;
        self.trace_lines = record.trace_lines;
        if let Some(bound) = record.bound {
            self.bound = bound;
        }
        if let Some(epochs) = record.epochs {
            self.epochs = epochs;
        }
        Ok(())
    }

    /// For organizer failover: the last tick of the episode each pursuer's move came in for.
    pub fn last_moved(&self, pursuers: u32) -> Vec<Option<u64>> {
        (0..pursuers as usize)
            .map(|id| {
                self.moves
                    .iter()
                    .rposition(|line| line.as_bytes().get(id).is_some_and(|&c| c != b'-'))
                    .map(|t| t as u64)
            })
            .collect()
    }

    /// The current episode's machine, rebuilt by replaying the moves on a fresh one; refused
    /// when the checkpoint is of another run plan, does not replay to its own hash, or binds
    /// a role or participant that is not one.
    pub fn replay(&self, plan: &RunPlan) -> Result<WorldMachine, String> {
        if self.plan != plan_digest(plan) {
            return Err("the checkpoint is of another scenario or run plan".to_string());
        }
        if self.episode >= plan.len() {
            return Err(format!(
                "the checkpoint's episode {} is past the run plan's {}",
                self.episode,
                plan.len()
            ));
        }
        let scenario = plan.scenario(self.episode);
        let (np, ne) = (scenario.agents.pursuers, scenario.agents.evaders);
        let mut machine = WorldMachine::new(&scenario);
        for (t, line) in self.moves.iter().enumerate() {
            if line.chars().count() != (np + ne) as usize {
                return Err(format!(
                    "corrupt checkpoint: tick {t} has no move per agent"
                ));
            }
            let mut book = machine.move_book();
            for (i, c) in line.chars().enumerate() {
                let Some(action) = char_action(c)? else {
                    continue;
                };
                let i = i as u32;
                let (side, id) = if i < np {
                    (Side::Pursuer, i)
                } else {
                    (Side::Evader, i - np)
                };
                if side == Side::Evader && machine.evaders()[id as usize].captured_at.is_some() {
                    return Err(format!(
                        "corrupt checkpoint: a captured evader moves at tick {t}"
                    ));
                }
                book.set(side, id, action);
            }
            machine.step(&book);
        }
        let mut last = 0;
        for &(epoch, pursuer, tick) in &self.epochs {
            if epoch != last + 1 || pursuer >= np {
                return Err(format!(
                    "corrupt checkpoint: epoch {epoch} (pursuer {pursuer}, tick {tick}) does not \
                     follow epoch {last}"
                ));
            }
            last = epoch;
        }
        self.bindings()?;
        if machine.tick() != self.tick || machine.outcome().trajectory_hash != self.trajectory_hash
        {
            return Err(format!(
                "the checkpoint's moves do not replay to its tick {} and trajectory",
                self.tick
            ));
        }
        Ok(machine)
    }

    /// The bound participants, back from their text.
    pub fn bindings(&self) -> Result<Vec<(Peer, Participant)>, String> {
        self.bound
            .iter()
            .map(|(peer, p)| {
                let peer = Peer::parse(peer).ok_or_else(|| format!("no role `{peer}`"))?;
                let bytes = hex::decode(p).map_err(|_| format!("participant `{p}`"))?;
                let p: Participant = bytes
                    .try_into()
                    .map_err(|_| format!("participant `{p}` is not 12 bytes"))?;
                Ok((peer, p))
            })
            .collect::<Result<_, String>>()
            .map_err(|e| format!("corrupt checkpoint: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    /// A journal of three ticks (pursuer 0 moving up each time): its start at tick 0 and
    /// the three tick records, and the checkpoint they fold into.
    fn sample() -> (RunPlan, Vec<Persist>, Checkpoint) {
        let plan = RunPlan::single(Scenario::from_toml(crate::scenario::SMALL_TOML).unwrap());
        let mut m = WorldMachine::new(&plan.scenario(0));
        let s = plan.scenario(0);
        let mut cp = Checkpoint {
            plan: plan_digest(&plan),
            run_id: 5,
            episode: 0,
            ticks_before: 0,
            tick: 0,
            moves: Vec::new(),
            rounds: RoundLedger::new(false),
            trajectory_hash: m.outcome().trajectory_hash,
            stamp: Time::default(),
            bound: vec![("pursuer_0".into(), "00".repeat(12))],
            epochs: vec![],
            reports: vec![],
            trace_lines: 2,
            torn: false,
        };
        let mut writes = vec![cp.start()];
        for t in 1..=3u64 {
            let mut book = m.move_book();
            book.set(Side::Pursuer, 0, Action::Up);
            let moves = encode_book(&book, s.agents.pursuers, s.agents.evaders);
            m.step(&book);
            let record = TickRecord {
                tick: t,
                moves: moves.clone(),
                rounds: cp.rounds.since(cp.rounds.saved_to()),
                trajectory_hash: m.outcome().trajectory_hash,
                stamp: Time::from_nanos(u128::from(t)),
                trace_lines: 2 + t,
                bound: (t == 2).then(|| vec![("organizer".into(), "01".repeat(12))]),
                epochs: (t == 2).then(|| vec![(1, 0, 2)]),
            };
            cp.apply(record.clone(), 0).unwrap();
            writes.push(record.append());
        }
        (plan, writes, cp)
    }

    fn file(writes: &[Persist]) -> Vec<u8> {
        let mut f = Vec::new();
        for w in writes {
            w.clone().apply_to(&mut f);
        }
        f
    }

    #[test]
    fn a_journal_folds_into_the_checkpoint_and_replays_to_the_machine_that_wrote_it() {
        let (plan, writes, cp) = sample();
        let back = Checkpoint::decode(&file(&writes)).unwrap();
        assert_eq!(back, cp);
        assert_eq!((back.tick, back.epochs.clone()), (3, vec![(1, 0, 2)]));
        let m = back.replay(&plan).unwrap();
        assert_eq!(m.tick(), 3);
        assert_eq!(m.outcome().trajectory_hash, cp.trajectory_hash);
        assert_eq!(back.bindings().unwrap()[0].0, Peer::Organizer);
        assert_eq!(back.last_moved(2), vec![Some(2), None]);
        // A tick's record is the same size at any tick: it holds one tick.
        let sizes: Vec<usize> = writes[1..].iter().map(|w| w.bytes().len()).collect();
        assert!(sizes[2] <= sizes[0], "{sizes:?}");
        // A new journal (the next episode's, or a resumed world's) replaces the file.
        let again = file(&[writes[0].clone(), back.start()]);
        assert_eq!(Checkpoint::decode(&again).unwrap(), cp);
    }

    #[test]
    fn a_last_record_cut_short_is_dropped_and_its_tick_opened_again() {
        let (plan, writes, _) = sample();
        let whole = file(&writes);
        let last = writes[3].bytes().len();
        for cut in [1, last / 2, last - 1] {
            let back = Checkpoint::decode(&whole[..whole.len() - cut]).unwrap();
            assert!(back.torn);
            assert_eq!(back.tick, 2, "cut {cut}");
            assert_eq!(back.replay(&plan).unwrap().tick(), 2);
        }
        let cut_start = &whole[..writes[0].bytes().len() - 2];
        assert!(Checkpoint::decode(cut_start)
            .unwrap_err()
            .contains("cut short"));
    }

    #[test]
    fn corrupt_or_foreign_checkpoints_are_refused() {
        let (plan, writes, cp) = sample();
        let bytes = file(&writes);
        let err = |b: &[u8]| Checkpoint::decode(b).unwrap_err();
        // A flipped byte in a middle record, or in the last whole one.
        for at in [writes[0].bytes().len() + 70, bytes.len() - 10] {
            let mut flipped = bytes.clone();
            flipped[at] ^= 1;
            assert!(err(&flipped).contains("corrupt"), "{}", err(&flipped));
        }
        assert!(err(b"hello\nworld").contains("not a world checkpoint"));
        let v1 = String::from_utf8(bytes.clone())
            .unwrap()
            .replacen(" 2 ", " 1 ", 1);
        assert!(err(v1.as_bytes()).contains("version `1`"));
        // A record dropped from the middle, or one repeated.
        let skipped = file(&[writes[0].clone(), writes[1].clone(), writes[3].clone()]);
        assert!(
            err(&skipped).contains("of tick 3 after tick 1"),
            "{}",
            err(&skipped)
        );
        let twice = file(&[writes[0].clone(), writes[1].clone(), writes[1].clone()]);
        assert!(err(&twice).contains("of tick 1 after tick 1"));
        let mut other = plan.scenario(0);
        other.seed += 1;
        let e = cp.replay(&RunPlan::single(other)).err().expect("refused");
        assert!(e.contains("another scenario"), "{e}");
        let mut wrong = cp.clone();
        wrong.moves[1] = wrong.moves[1].replace('U', "D");
        let e = wrong.replay(&plan).err().expect("refused");
        assert!(e.contains("do not replay"), "{e}");
        let mut epochs = cp.clone();
        epochs.epochs = vec![(2, 0, 1)];
        let e = epochs.replay(&plan).err().expect("refused");
        assert!(e.contains("does not follow epoch 0"), "{e}");
    }
}
