//! `experiments replay` on bags written here from in-process episodes (no DDS): the states an
//! episode publishes, written as a recorder writes them, replay to the episode's own result and
//! trace; a bag whose states and result disagree, or that is not a bag, is refused in one line.

use experiments::episode::run_episode_observed;
use experiments::network::{Observer, Role};
use experiments::replay::{replay, ReplayError};
use pursuit_bag::episode::{ScenarioRecord, SCENARIO_RECORD};
use pursuit_bag::{cdr, Bag, BagOptions, BagTopic, BagWriter};
use pursuit_msgs::{topics, EpisodeResult as ResultMsg, Message, WorldState};
use std::path::{Path, PathBuf};
use std::process::Command;
use world::{Case, Scenario, WorldMachine};

/// Every state the world publishes (the final one repeated, as it goes out).
struct States(Vec<WorldState>);
impl Observer for States {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        if let Message::WorldState(state) = message {
            self.0.push(state.clone());
        }
    }
}

struct Dir(PathBuf);
impl Dir {
    fn new(tag: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("pursuit-replay-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
}
impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn small(seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/small.toml");
    let mut s = Scenario::load(&path).unwrap();
    s.organizer.case = Case::SofmAgrmf;
    s.seed = seed;
    s
}

/// What the recorder stores about the scenario, built the way the trace header lists it.
fn record_of(s: &Scenario) -> ScenarioRecord {
    let header = WorldMachine::new(s).trace_header(s.organizer.case.name(), s.seed, &s.name);
    ScenarioRecord {
        name: s.name.clone(),
        case: s.organizer.case.name().to_string(),
        seed: s.seed,
        width: s.world.width,
        height: s.world.height,
        pursuers: s.agents.pursuers,
        evaders: s.agents.evaders,
        obstacles: serde_json::from_value(header["obstacles"].clone()).unwrap(),
    }
}

/// A bag of the episode: the states given (an episode's as its world published them, the
/// final one repeated), the given result, and the scenario record if `record`.
fn bag_of(
    dir: &Path,
    s: &Scenario,
    states: &[WorldState],
    result: ResultMsg,
    record: bool,
) -> PathBuf {
    let out = dir.join("bag");
    let mut w = BagWriter::create(&out, &BagOptions::default()).unwrap();
    let state_id = w
        .add_topic(&BagTopic::from_table(
            &topics::WORLD_STATE,
            "/pursuit/world_state",
        ))
        .unwrap();
    let result_id = w
        .add_topic(&BagTopic::from_table(&topics::RESULT, "/pursuit/result"))
        .unwrap();
    if record {
        w.add_metadata(SCENARIO_RECORD, record_of(s).entries())
            .unwrap();
    }
    let mut t = 1_000_000u64;
    for st in states {
        t += 1000;
        w.write(state_id, t, &cdr::encode(st).unwrap()).unwrap();
    }
    w.write(result_id, t + 1, &cdr::encode(&result).unwrap())
        .unwrap();
    w.finish().unwrap();
    out
}

fn episode(seed: u64) -> (Scenario, Vec<WorldState>, world::EpisodeResult, String) {
    let s = small(seed);
    let mut states = States(Vec::new());
    let mut trace = Vec::new();
    let run = run_episode_observed(&s, Some(&mut trace), None, Some(&mut states)).unwrap();
    (s, states.0, run.result, String::from_utf8(trace).unwrap())
}

#[test]
fn an_episodes_states_replay_to_its_result_and_trace() {
    let dir = Dir::new("ok");
    let (s, states, result, trace) = episode(3);
    let bag = bag_of(&dir.0, &s, &states, result.clone().into(), true);
    let r = replay(&Bag::open(&bag).unwrap()).unwrap();
    assert_eq!(r.result, result);
    assert_eq!(r.states.len() as u64, result.iterations + 1);
    // Every copy the world published is read: the final state goes out a few times.
    assert_eq!(r.state_messages, states.len() as u64);
    assert!(
        r.state_messages > r.states.len() as u64,
        "the final repeats"
    );
    let mut out = Vec::new();
    r.write_trace(&mut out).unwrap();
    assert_eq!(String::from_utf8(out).unwrap(), trace);

    // The command line: the result on stdout, the same trace file as `run --trace`.
    let trace_file = dir.0.join("t.jsonl");
    let o = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .arg("replay")
        .arg(&bag)
        .arg("--trace")
        .arg(&trace_file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: world::EpisodeResult = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed, result);
    assert_eq!(std::fs::read_to_string(&trace_file).unwrap(), trace);
}

#[test]
fn a_bag_whose_states_do_not_give_its_hash_is_refused() {
    let dir = Dir::new("mismatch");
    let (s, states, result, _) = episode(4);
    let mut msg: ResultMsg = result.into();
    msg.trajectory_hash = "0".repeat(64);
    let bag = bag_of(&dir.0, &s, &states, msg, true);
    let e = replay(&Bag::open(&bag).unwrap()).err().unwrap();
    assert!(matches!(e, ReplayError::HashMismatch { .. }), "{e}");
    let o = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .arg("replay")
        .arg(&bag)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("trajectory hash mismatch"), "{err}");
    assert!(o.stdout.is_empty());
}

#[test]
fn missing_ticks_conflicts_and_missing_records_are_named() {
    let dir = Dir::new("gaps");
    let (s, states, result, _) = episode(3);
    let msg: ResultMsg = result.into();

    let mut gap = states.clone();
    gap.retain(|s| s.tick != 5);
    let bag = bag_of(&dir.0, &s, &gap, msg.clone(), true);
    let e = replay(&Bag::open(&bag).unwrap()).err().unwrap();
    assert!(matches!(e, ReplayError::Gap { missing: 5, .. }), "{e}");
    std::fs::remove_dir_all(&bag).unwrap();

    let unfinished: Vec<WorldState> = states.iter().filter(|s| !s.finished).cloned().collect();
    let bag = bag_of(&dir.0, &s, &unfinished, msg.clone(), true);
    let e = replay(&Bag::open(&bag).unwrap()).err().unwrap();
    assert!(matches!(e, ReplayError::Unfinished(_)), "{e}");
    std::fs::remove_dir_all(&bag).unwrap();

    let mut conflicting = states.clone();
    let mut other = states[2].clone();
    other.pursuers[0].cell.x += 1;
    conflicting.insert(3, other);
    let bag = bag_of(&dir.0, &s, &conflicting, msg.clone(), true);
    let e = replay(&Bag::open(&bag).unwrap()).err().unwrap();
    assert!(matches!(e, ReplayError::Conflict(2)), "{e}");
    std::fs::remove_dir_all(&bag).unwrap();

    // A run of two episodes (both start at tick 0) is named as such, not as a conflict.
    let mut two = states.clone();
    two.extend(states.iter().cloned().map(|mut st| {
        st.episode = 1;
        st
    }));
    let bag = bag_of(&dir.0, &s, &two, msg.clone(), true);
    let e = replay(&Bag::open(&bag).unwrap()).err().unwrap();
    assert!(matches!(e, ReplayError::SeveralEpisodes(2)), "{e}");
    std::fs::remove_dir_all(&bag).unwrap();

    // Without the scenario record the hash still checks; only the trace cannot be written.
    let bag = bag_of(&dir.0, &s, &states, msg.clone(), false);
    let r = replay(&Bag::open(&bag).unwrap()).unwrap();
    let e = r.write_trace(&mut Vec::new()).err().unwrap();
    assert!(matches!(e, ReplayError::NoScenario), "{e}");
    std::fs::remove_dir_all(&bag).unwrap();

    // A record of another scenario is caught, not written into a wrong header.
    let mut other_scenario = s.clone();
    other_scenario.world.width += 1;
    let bag = bag_of(&dir.0, &other_scenario, &states, msg, true);
    let r = replay(&Bag::open(&bag).unwrap()).unwrap();
    let e = r.write_trace(&mut Vec::new()).err().unwrap();
    assert!(matches!(e, ReplayError::ScenarioMismatch(_)), "{e}");
}

#[test]
fn bad_bags_and_flags_are_one_line_errors() {
    let dir = Dir::new("bad");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(env!("CARGO_BIN_EXE_experiments"))
            .arg("replay")
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("experiments: "), "{err}");
        (o.status.code(), err)
    };
    let missing = dir.0.join("nothing");
    assert_eq!(run(&[missing.as_os_str()]).0, Some(2));
    assert_eq!(run(&[]).0, Some(2));
    // A directory that is not a bag, a file that is not MCAP, a truncated bag.
    assert_eq!(run(&[dir.0.as_os_str()]).0, Some(1));
    let junk = dir.0.join("junk.mcap");
    std::fs::write(&junk, b"no bag here").unwrap();
    let (code, err) = run(&[junk.as_os_str()]);
    assert_eq!(code, Some(1));
    assert!(err.contains("not an MCAP file"), "{err}");
    let (s, states, result, _) = episode(3);
    let bag = bag_of(&dir.0, &s, &states, result.into(), true);
    let file = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() * 2 / 3]).unwrap();
    assert_eq!(run(&[bag.as_os_str()]).0, Some(1));
}
