//! `experiments replay`: an episode rebuilt from a recorded bag alone, without DDS. The
//! bag's `WorldState` messages are the trajectory (the world re-publishes a state whose moves
//! are late, so a tick may be recorded more than once: every copy must be equal); hashed by
//! `world::trajectory`, as the world hashes its own positions, they must give the trajectory
//! hash of the bag's `EpisodeResult`. The trace is written by `world::trace`, the world's own
//! trace functions, from the states and the bag's scenario record.
//!
//! A run of several episodes (`run_scenario.sh --episodes N --record DIR`) is one bag: every
//! state and result carries its episode, so each episode is told apart and checked on its own
//! ([`BagEpisodes`]).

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
    #[error("the bag holds a run of {0} episodes; name one with --episode K")]
    SeveralEpisodes(usize),
    #[error("the bag has no episode {episode} (it holds {held})")]
    NoEpisode { episode: u32, held: String },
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
    /// Its number in the run (0 for the bag of one episode).
    pub episode: u32,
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

/// One episode's messages, as read.
#[derive(Default)]
struct Collected {
    states: BTreeMap<u64, WorldState>,
    state_messages: u64,
    result: Option<ResultMsg>,
    /// The first tick recorded with two different states.
    conflict: Option<u64>,
    two_results: bool,
}

/// Every episode of a bag, read in one pass, each checked on demand.
pub struct BagEpisodes {
    episodes: BTreeMap<u32, Collected>,
    scenario: Option<ScenarioRecord>,
}

/// Reads the states and results of every episode in `bag`.
pub fn read(bag: &Bag) -> Result<BagEpisodes, ReplayError> {
    let state_type = WorldState::ros_type_name();
    let result_type = ResultMsg::ros_type_name();
    let mut episodes: BTreeMap<u32, Collected> = BTreeMap::new();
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
            let e = episodes.entry(s.episode).or_default();
            e.state_messages += 1;
            match e.states.get(&s.tick) {
                Some(seen) if *seen != s => {
                    e.conflict.get_or_insert(s.tick);
                }
                Some(_) => {}
                None => {
                    e.states.insert(s.tick, s);
                }
            }
        } else if m.type_name() == result_type {
            let r: ResultMsg = m.decode().map_err(|e| decode_err(e.to_string()))?;
            let e = episodes.entry(r.episode).or_default();
            match &e.result {
                Some(seen) if *seen != r => e.two_results = true,
                Some(_) => {}
                None => e.result = Some(r),
            }
        }
    }
    let scenario = bag
        .metadata_record(SCENARIO_RECORD)?
        .map(|e| ScenarioRecord::from_entries(&e))
        .transpose()
        .map_err(ReplayError::Record)?;
    Ok(BagEpisodes { episodes, scenario })
}

/// Reads the episode out of a bag of one episode and checks its states against its result.
pub fn replay(bag: &Bag) -> Result<Replayed, ReplayError> {
    let read = read(bag)?;
    match read.episodes().as_slice() {
        [] => Err(ReplayError::NoStates),
        [only] => read.replay(*only),
        many => Err(ReplayError::SeveralEpisodes(many.len())),
    }
}

impl BagEpisodes {
    /// The episodes the bag holds messages of, in order.
    pub fn episodes(&self) -> Vec<u32> {
        self.episodes.keys().copied().collect()
    }

    /// Episode `episode` rebuilt and checked against its result.
    pub fn replay(&self, episode: u32) -> Result<Replayed, ReplayError> {
        let e = self
            .episodes
            .get(&episode)
            .ok_or_else(|| ReplayError::NoEpisode {
                episode,
                held: held(&self.episodes()),
            })?;
        if let Some(tick) = e.conflict {
            return Err(ReplayError::Conflict(tick));
        }
        if e.two_results {
            return Err(ReplayError::TwoResults);
        }
        let (first, last) = match (e.states.keys().next(), e.states.keys().next_back()) {
            (Some(&f), Some(&l)) => (f, l),
            _ => return Err(ReplayError::NoStates),
        };
        let count = e.states.len();
        if let Some(missing) = (0..=last).find(|t| !e.states.contains_key(t)) {
            return Err(ReplayError::Gap {
                missing,
                first,
                last,
                count,
            });
        }
        let states: Vec<WorldState> = e.states.values().cloned().collect();
        for s in &states {
            check_state(s, &states[0])?;
        }
        if !states[states.len() - 1].finished {
            return Err(ReplayError::Unfinished(last));
        }
        let result: EpisodeResult = e.result.clone().ok_or(ReplayError::NoResult)?.into();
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
        Ok(Replayed {
            episode,
            states,
            state_messages: e.state_messages,
            result,
            scenario: self.scenario.clone(),
        })
    }
}

/// `0, 1 and 2`-style list of episode numbers.
fn held(episodes: &[u32]) -> String {
    match episodes {
        [] => "none".to_string(),
        [one] => format!("episode {one}"),
        [init @ .., last] => format!(
            "episodes {} and {last}",
            init.iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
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
        // The record is the run's first episode's; a later one of a run shares its scenario
        // (grid, agents, obstacles) but has its own case and seed, which its result names.
        if self.episode == 0 && (rec.case != r.case || rec.seed != r.seed) {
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
