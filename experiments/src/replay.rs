//! `experiments replay`: an episode rebuilt from a recorded bag alone, without DDS. The
//! bag's `WorldState` messages are the trajectory (the world re-publishes a state whose moves
//! are late, so a tick may be recorded more than once: every copy must be equal); hashed by
//! `world::trajectory`, as the world hashes its own positions, they must give the trajectory
//! hash of the bag's `EpisodeResult`. The trace is written by `world::trace`, the world's own
//! trace functions, from the states and the bag's scenario record.

use pursuit_bag::episode::{ScenarioRecord, SCENARIO_RECORD};
use pursuit_bag::{Bag, BagError};
use pursuit_msgs::{EpisodeResult as ResultMsg, RosMessage, WorldState};
use std::collections::BTreeMap;
use std::io::Write;
use world::trace::{captured_between, header, state_line, EpisodeHeader};
use world::EpisodeResult;

/// Why a bag does not replay; one line each.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{0}")]
    Bag(#[from] BagError),
    #[error("{topic}: message {index} does not decode as {type_name}: {why}")]
    Decode {
        topic: String,
        index: u64,
        type_name: String,
        why: String,
    },
    #[error("the bag has no WorldState messages")]
    NoStates,
    #[error("the bag holds a run of {0} episodes; replay rebuilds the bag of one episode")]
    SeveralEpisodes(usize),
    #[error("the bag has no state for tick {missing} (its states run from tick {first} to {last}, {count} distinct)")]
    Gap {
        missing: u64,
        first: u64,
        last: u64,
        count: usize,
    },
    #[error("the bag ends before the episode does: its last state, tick {0}, is not final")]
    Unfinished(u64),
    #[error("the bag holds two different states for tick {0}")]
    Conflict(u64),
    #[error("the state of tick {tick} {why}")]
    BadState { tick: u64, why: String },
    #[error("the bag has no EpisodeResult message")]
    NoResult,
    #[error("the bag holds two different EpisodeResult messages")]
    TwoResults,
    #[error("trajectory hash mismatch: the bag's {states} states hash to {computed}, its result says {recorded}")]
    HashMismatch {
        states: usize,
        computed: String,
        recorded: String,
    },
    #[error("the bag's states end at tick {last}, its result says {iterations} iterations")]
    IterationsMismatch { last: u64, iterations: u64 },
    #[error("cannot write the trace without the bag's {SCENARIO_RECORD} record (record with the recorder's --scenario/--case/--seed)")]
    NoScenario,
    #[error("the bag's {SCENARIO_RECORD} record does not describe its episode: {0}")]
    ScenarioMismatch(String),
    #[error("{0}")]
    Record(String),
    #[error("writing the trace: {0}")]
    Io(#[from] std::io::Error),
}

/// An episode as the bag holds it.
pub struct Replayed {
    /// One state per tick, tick 0 first.
    pub states: Vec<WorldState>,
    /// State messages recorded (repeats included).
    pub state_messages: u64,
    /// The recorded result, whose trajectory hash the states reproduce.
    pub result: EpisodeResult,
    pub scenario: Option<ScenarioRecord>,
}

fn check_state(s: &WorldState, first: &WorldState) -> Result<(), ReplayError> {
    let bad = |why: String| ReplayError::BadState { tick: s.tick, why };
    if (s.width, s.height) != (first.width, first.height) {
        return Err(bad(format!(
            "has a {}x{} grid, tick {} had {}x{}",
            s.width, s.height, first.tick, first.width, first.height
        )));
    }
    if s.pursuers.len() != first.pursuers.len() || s.evaders.len() != first.evaders.len() {
        return Err(bad("has a different number of agents".into()));
    }
    // The hash covers the agents in id order, which is the order the world publishes.
    if s.pursuers
        .iter()
        .enumerate()
        .any(|(i, p)| p.id as usize != i)
        || s.evaders
            .iter()
            .enumerate()
            .any(|(i, e)| e.id as usize != i)
    {
        return Err(bad("does not list its agents in id order".into()));
    }
    Ok(())
}

/// How many episodes the bag's states belong to.
fn count_episodes(bag: &Bag) -> Result<usize, ReplayError> {
    let mut episodes = std::collections::BTreeSet::new();
    for m in bag.messages() {
        let m = m?;
        if m.type_name() == WorldState::ros_type_name() {
            if let Ok(s) = m.decode::<WorldState>() {
                episodes.insert(s.episode);
            }
        }
    }
    Ok(episodes.len())
}

/// Reads the episode out of `bag` and checks its states against its result.
pub fn replay(bag: &Bag) -> Result<Replayed, ReplayError> {
    let state_type = WorldState::ros_type_name();
    let result_type = ResultMsg::ros_type_name();
    let mut states: BTreeMap<u64, WorldState> = BTreeMap::new();
    let mut state_messages = 0u64;
    let mut result: Option<ResultMsg> = None;
    let mut episodes = std::collections::BTreeSet::new();
    for (i, m) in bag.messages().enumerate() {
        let m = m?;
        let index = i as u64 + 1;
        let decode_err = |why: String| ReplayError::Decode {
            topic: m.topic().to_string(),
            index,
            type_name: m.type_name().to_string(),
            why,
        };
        if m.type_name() == state_type {
            let s: WorldState = m.decode().map_err(|e| decode_err(e.to_string()))?;
            state_messages += 1;
            episodes.insert(s.episode);
            if episodes.len() > 1 {
                // Every episode starts at tick 0: told apart here, not as a conflict.
                continue;
            }
            match states.get(&s.tick) {
                Some(seen) if *seen != s => return Err(ReplayError::Conflict(s.tick)),
                Some(_) => {}
                None => {
                    states.insert(s.tick, s);
                }
            }
        } else if m.type_name() == result_type {
            let r: ResultMsg = m.decode().map_err(|e| decode_err(e.to_string()))?;
            episodes.insert(r.episode);
            if episodes.len() > 1 {
                continue;
            }
            match &result {
                Some(seen) if *seen != r => return Err(ReplayError::TwoResults),
                Some(_) => {}
                None => result = Some(r),
            }
        }
    }
    if episodes.len() > 1 {
        return Err(ReplayError::SeveralEpisodes(count_episodes(bag)?));
    }
    let (first, last) = match (states.keys().next(), states.keys().next_back()) {
        (Some(&f), Some(&l)) => (f, l),
        _ => return Err(ReplayError::NoStates),
    };
    let count = states.len();
    if let Some(missing) = (0..=last).find(|t| !states.contains_key(t)) {
        return Err(ReplayError::Gap {
            missing,
            first,
            last,
            count,
        });
    }
    let states: Vec<WorldState> = states.into_values().collect();
    for s in &states {
        check_state(s, &states[0])?;
    }
    if !states[states.len() - 1].finished {
        return Err(ReplayError::Unfinished(last));
    }
    let result: EpisodeResult = result.ok_or(ReplayError::NoResult)?.into();
    let computed = world::trajectory::hash_of_states(&states);
    if computed != result.trajectory_hash {
        return Err(ReplayError::HashMismatch {
            states: states.len(),
            computed,
            recorded: result.trajectory_hash,
        });
    }
    if result.iterations != last {
        return Err(ReplayError::IterationsMismatch {
            last,
            iterations: result.iterations,
        });
    }
    let scenario = bag
        .metadata_record(SCENARIO_RECORD)?
        .map(|e| ScenarioRecord::from_entries(&e))
        .transpose()
        .map_err(ReplayError::Record)?;
    Ok(Replayed {
        states,
        state_messages,
        result,
        scenario,
    })
}

impl Replayed {
    /// The trace (docs/TRACE.md) of the replayed episode, line for line what the world and
    /// `experiments run --trace` write for it.
    pub fn write_trace(&self, out: &mut dyn Write) -> Result<(), ReplayError> {
        let rec = self.scenario.as_ref().ok_or(ReplayError::NoScenario)?;
        let s0 = &self.states[0];
        let r = &self.result;
        let mut differences = Vec::new();
        if (rec.width, rec.height) != (s0.width, s0.height) {
            differences.push(format!(
                "grid {}x{} against {}x{}",
                rec.width, rec.height, s0.width, s0.height
            ));
        }
        if rec.pursuers as usize != s0.pursuers.len() || rec.evaders as usize != s0.evaders.len() {
            differences.push(format!(
                "{} pursuers and {} evaders against {} and {}",
                rec.pursuers,
                rec.evaders,
                s0.pursuers.len(),
                s0.evaders.len()
            ));
        }
        if rec.case != r.case || rec.seed != r.seed {
            differences.push(format!(
                "case {} seed {} against the result's {} seed {}",
                rec.case, rec.seed, r.case, r.seed
            ));
        }
        if !differences.is_empty() {
            return Err(ReplayError::ScenarioMismatch(differences.join("; ")));
        }
        let obstacles: Vec<world::Cell> = rec
            .obstacles
            .iter()
            .map(|[x, y]| world::Cell::new(*x, *y))
            .collect();
        let difficulties: Vec<u8> = s0.evaders.iter().map(|e| e.difficulty).collect();
        let head = header(&EpisodeHeader {
            scenario: &rec.name,
            case: &r.case,
            seed: r.seed,
            width: s0.width,
            height: s0.height,
            obstacles: &obstacles,
            pursuers: s0.pursuers.len(),
            difficulties: &difficulties,
        });
        writeln!(out, "{head}")?;
        writeln!(out, "{}", state_line(s0, &[]))?;
        for pair in self.states.windows(2) {
            writeln!(
                out,
                "{}",
                state_line(&pair[1], &captured_between(&pair[0], &pair[1]))
            )?;
        }
        Ok(())
    }
}
