//! The world's checkpoint (docs/PROTOCOL.md, "A world that restarts"): what a world restarted
//! after a crash needs to go on with the run where it stopped, produced by the driver as an
//! output each time a tick opens, before its state goes out, so no agent ever sees a state
//! that the last checkpoint does not hold. The node writes it to a file (temp file, fsync,
//! rename); a world started from it replays the episode's moves on a fresh machine — which
//! gives the same positions, generator and trajectory hash as the machine that died — and
//! opens the checkpoint's tick again.
//!
//! The format: a first line `pursuit-world-checkpoint <version> <sha256 of the body>`, then
//! the body, one JSON object ([`Checkpoint`]). A file that is not one, of another version,
//! whose body does not match its digest, of another scenario or run plan, or whose moves do
//! not replay to its own trajectory hash is refused with the reason.

use super::{Participant, Peer};
use crate::grid::Action;
use crate::machine::WorldMachine;
use crate::moves::MoveBook;
use crate::plan::RunPlan;
use crate::result::{EpisodeResult, Timing};
use crate::rules::Side;
use crate::schedule::RoundLedger;
use pursuit_msgs::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The first word of a checkpoint file.
pub const MAGIC: &str = "pursuit-world-checkpoint";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// Everything a restarted world takes from the one that died.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The SHA-256 of the run plan (scenario, cases, episodes): a checkpoint resumes only the
    /// run it was written by.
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
    /// Who speaks for which node: each participant bound at the hellos.
    pub bound: Vec<(String, String)>,
    /// The results of the run's earlier episodes.
    pub reports: Vec<SavedReport>,
    /// How many trace lines the world had written (the node cuts the trace file to these).
    pub trace_lines: u64,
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
    /// The file's bytes: the header line, then the body.
    pub fn encode(&self) -> Vec<u8> {
        let body = serde_json::to_string(self).expect("a checkpoint serializes");
        let digest = hex::encode(Sha256::digest(body.as_bytes()));
        format!("{MAGIC} {VERSION} {digest}\n{body}\n").into_bytes()
    }

    /// Reads a checkpoint file's bytes, checking its header and digest (not yet its run:
    /// see [`Checkpoint::replay`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        let text = std::str::from_utf8(bytes).map_err(|_| "not a world checkpoint (not text)")?;
        let (header, body) = text
            .split_once('\n')
            .ok_or("not a world checkpoint (no header line)")?;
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
        let digest = words.next().unwrap_or("");
        let body = body.strip_suffix('\n').unwrap_or(body);
        if hex::encode(Sha256::digest(body.as_bytes())) != digest {
            return Err("corrupt checkpoint: its body does not match its digest".to_string());
        }
        serde_json::from_str(body).map_err(|e| format!("corrupt checkpoint: {e}"))
    }

    /// The current episode's machine, rebuilt by replaying the moves on a fresh one; refused
    /// when the checkpoint is of another run plan or does not replay to its own hash.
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

    fn sample() -> (RunPlan, Checkpoint) {
        let plan = RunPlan::single(Scenario::from_toml(crate::scenario::SMALL_TOML).unwrap());
        let mut m = WorldMachine::new(&plan.scenario(0));
        let s = plan.scenario(0);
        let mut moves = Vec::new();
        for _ in 0..3 {
            let mut book = m.move_book();
            book.set(Side::Pursuer, 0, Action::Up);
            moves.push(encode_book(&book, s.agents.pursuers, s.agents.evaders));
            m.step(&book);
        }
        let cp = Checkpoint {
            plan: plan_digest(&plan),
            run_id: 5,
            episode: 0,
            ticks_before: 0,
            tick: m.tick(),
            moves,
            rounds: RoundLedger::new(false),
            trajectory_hash: m.outcome().trajectory_hash,
            stamp: Time::default(),
            bound: vec![("pursuer_0".into(), "00".repeat(12))],
            reports: vec![],
            trace_lines: 5,
        };
        (plan, cp)
    }

    #[test]
    fn a_checkpoint_replays_to_the_machine_that_wrote_it() {
        let (plan, cp) = sample();
        let back = Checkpoint::decode(&cp.encode()).unwrap();
        assert_eq!(back, cp);
        let m = back.replay(&plan).unwrap();
        assert_eq!(m.tick(), 3);
        assert_eq!(m.outcome().trajectory_hash, cp.trajectory_hash);
        assert_eq!(back.bindings().unwrap()[0].0, Peer::Pursuer(0));
    }

    #[test]
    fn corrupt_or_foreign_checkpoints_are_refused() {
        let (plan, cp) = sample();
        let bytes = cp.encode();
        let mut flipped = bytes.clone();
        let n = flipped.len() - 10;
        flipped[n] ^= 1;
        let err = |b: &[u8]| Checkpoint::decode(b).unwrap_err();
        assert!(err(&flipped).contains("corrupt"), "{}", err(&flipped));
        assert!(err(b"hello\nworld").contains("not a world checkpoint"));
        let v2 = String::from_utf8(bytes.clone())
            .unwrap()
            .replacen(" 1 ", " 2 ", 1);
        assert!(err(v2.as_bytes()).contains("version `2`"));
        let mut other = plan.scenario(0);
        other.seed += 1;
        let e = cp.replay(&RunPlan::single(other)).err().expect("refused");
        assert!(e.contains("another scenario"), "{e}");
        let mut wrong = cp.clone();
        wrong.moves[1] = wrong.moves[1].replace('U', "D");
        let e = wrong.replay(&plan).err().expect("refused");
        assert!(e.contains("do not replay"), "{e}");
    }
}
