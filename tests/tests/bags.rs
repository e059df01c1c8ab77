//! Bags of real runs, each inside its own network namespace: `run_scenario.sh --record` of
//! the small and the paper scenario, in every layout (with the visualizer's topics in one),
//! gives a bag that rosbags (from the bag's own definitions) and the mcap reader open and
//! agree on, that holds every tick's state and the result, everything an independent rclpy
//! subscriber received, and that `experiments replay` turns back into the in-process episode
//! (result, trajectory hash, trace), episode by episode for a run of several. `bag_play` publishes a bag again and an rclpy subscriber
//! receives it message for message. The recorder's and the player's bad input ends in one line
//! before any DDS starts.

mod common;

use common::{read_jsonl, Episode, Fleet};
use pursuit_bag::Bag;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Duration;
use system_tests::{
    assert_same_result, release_bin, ros_env, ros_tests_enabled, run_scenario, run_scenario_in,
    venv_python, Scratch,
};
use world::Case;

/// `tests/ros/check_bag.py` on `bag`: both readers agree, or the test fails with its line.
fn check_bag(bag: &Path) -> Value {
    let mut cmd = Command::new(venv_python());
    cmd.arg(system_tests::repo_root().join("tests/ros/check_bag.py"))
        .arg(bag);
    ros_env(&mut cmd);
    let out = cmd.output().expect("run check_bag.py");
    assert!(
        out.status.success(),
        "check_bag.py {}: {}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("check_bag.py prints JSON")
}

/// `experiments replay BAG --trace OUT`: the printed result and the trace lines.
fn replay(bag: &Path, trace: &Path) -> (Value, Vec<Value>) {
    let out = Command::new(release_bin("experiments"))
        .arg("replay")
        .arg(bag)
        .arg("--trace")
        .arg(trace)
        .output()
        .expect("run experiments replay");
    assert!(
        out.status.success(),
        "experiments replay {}: {}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let result = serde_json::from_slice(&out.stdout).expect("replay prints the result");
    (result, read_jsonl(trace))
}

/// The checks every recorded episode passes: readers agree, every tick and the result are in
/// the bag, and the replay is the in-process episode.
fn check_recorded(episode: &Episode, bag: &Path, node_result: &Value, dir: &Scratch) -> Value {
    let (expected, expected_trace) = episode.in_process();
    assert_same_result(node_result, &expected.result, &episode.scenario);
    let report = check_bag(bag);
    let iterations = expected.result.iterations;
    let ticks: Vec<u64> = serde_json::from_value(report["ticks"].clone()).unwrap();
    assert_eq!(
        ticks,
        (0..=iterations).collect::<Vec<_>>(),
        "every tick's state is recorded"
    );
    assert_eq!(report["finished"], true);
    let results = report["results"].as_array().expect("results");
    assert!(!results.is_empty(), "the result is recorded");
    assert_eq!(
        results[0]["trajectory_hash"],
        expected.result.trajectory_hash.as_str()
    );
    let counts = &report["counts"];
    let count = |t: &str| counts[t].as_u64().unwrap_or(0);
    // Each state at least once (re-sent ones more often); every live agent moves every tick.
    assert!(count("/pursuit/world_state") > iterations);
    assert!(count("/pursuit/moves") >= iterations * u64::from(episode.pursuers()));
    // Every node says hello at least once, and every round has its assignment.
    let nodes = 1 + episode.pursuers() + episode.evaders();
    assert!(count("/pursuit/hello") >= u64::from(nodes), "{counts}");
    assert!(count("/coalition/assignment") >= u64::from(expected.result.rounds));
    assert!(count("/coalition/inquiry") >= u64::from(expected.result.rounds));
    assert!(count("/rosout") > 0, "the nodes' log lines are recorded");
    assert_eq!(
        report["mcap"]["metadata_records"],
        serde_json::json!(["pursuit_scenario", "rosbag2"])
    );

    protocol_complete(episode, bag, &expected.result);

    let (replayed, trace) = replay(bag, &dir.path("replay.jsonl"));
    let want = serde_json::to_value(&expected.result).unwrap();
    assert_eq!(replayed, want, "the replayed result is the in-process one");
    assert_eq!(trace.len(), expected_trace.len(), "trace lengths differ");
    for (i, (a, b)) in trace.iter().zip(&expected_trace).enumerate() {
        assert_eq!(a, b, "replayed trace line {i} differs");
    }
    report
}

/// Nothing the publishers sent is missing from the bag, by the protocol's own accounting:
/// every node's hello, every live agent's move for every tick, every pursuer's response in
/// every round, each round's inquiry, assignment and its coalitions' payoff maps, one result.
/// (run_scenario.sh holds the episode until the recorder has matched every node's writers
/// and heard every node's hello, so the recorder listens before anything of the episode is
/// sent; best-effort topics included, since the namespace loses nothing.)
fn protocol_complete(episode: &Episode, bag: &Path, result: &world::EpisodeResult) {
    use pursuit_msgs::*;
    use std::collections::BTreeSet;
    let bag = Bag::open(bag).expect("bag opens");
    let mut states: BTreeMap<u64, WorldState> = BTreeMap::new();
    let mut moves: BTreeMap<u64, BTreeSet<(u8, u32)>> = BTreeMap::new();
    let mut hellos = BTreeSet::new();
    let mut responses = BTreeSet::new();
    let mut inquiries = BTreeSet::new();
    let mut assignments: BTreeMap<u32, CoalitionAssignment> = BTreeMap::new();
    let mut maps = BTreeSet::new();
    let mut results = 0;
    for m in bag.messages() {
        let m = m.expect("message reads");
        let ty = m
            .type_name()
            .strip_prefix("pursuit_msgs/msg/")
            .unwrap_or("");
        match ty {
            "WorldState" => {
                let s: WorldState = m.decode().unwrap();
                states.entry(s.tick).or_insert(s);
            }
            "Move" => {
                let mv: Move = m.decode().unwrap();
                moves
                    .entry(mv.tick)
                    .or_default()
                    .insert((mv.role, mv.agent_id));
            }
            "Hello" => {
                let h: Hello = m.decode().unwrap();
                hellos.insert((h.role, h.id));
            }
            "InquiryResponse" => {
                let r: InquiryResponse = m.decode().unwrap();
                responses.insert((r.round, r.pursuer_id));
            }
            "CoalitionInquiry" => {
                inquiries.insert(m.decode::<CoalitionInquiry>().unwrap().round);
            }
            "CoalitionAssignment" => {
                let a: CoalitionAssignment = m.decode().unwrap();
                assignments.entry(a.round).or_insert(a);
            }
            "PayoffMap" => {
                let p: PayoffMap = m.decode().unwrap();
                maps.insert((p.round, p.group_id));
            }
            "EpisodeResult" => results += 1,
            _ => {}
        }
    }
    assert_eq!(results, 1, "the world publishes its result once");
    let (p, e) = (episode.pursuers(), episode.evaders());
    let mut want_hellos: BTreeSet<(u8, u32)> = BTreeSet::from([(Hello::ROLE_ORGANIZER, 0)]);
    want_hellos.extend((0..p).map(|i| (Hello::ROLE_PURSUER, i)));
    want_hellos.extend((0..e).map(|i| (Hello::ROLE_EVADER, i)));
    // The organizer's id is whatever it says; only the pursuers' and evaders' are fixed.
    let hellos: BTreeSet<(u8, u32)> = hellos
        .into_iter()
        .map(|(r, id)| {
            if r == Hello::ROLE_ORGANIZER {
                (r, 0)
            } else {
                (r, id)
            }
        })
        .collect();
    assert_eq!(hellos, want_hellos, "every node's hello is recorded");
    for tick in 0..result.iterations {
        let state = &states[&tick];
        let mut live: BTreeSet<(u8, u32)> = (0..p).map(|i| (Move::ROLE_PURSUER, i)).collect();
        live.extend(
            state
                .evaders
                .iter()
                .filter(|ev| !ev.captured)
                .map(|ev| (Move::ROLE_EVADER, ev.id)),
        );
        let got = moves.get(&tick).cloned().unwrap_or_default();
        assert_eq!(
            got, live,
            "tick {tick}: every live agent's move is recorded"
        );
    }
    let rounds: BTreeSet<u32> = (0..result.rounds).collect();
    assert_eq!(inquiries, rounds, "every round's inquiry is recorded");
    assert_eq!(
        assignments.keys().copied().collect::<BTreeSet<_>>(),
        rounds,
        "every round's assignment is recorded"
    );
    let want_responses: BTreeSet<(u32, u32)> = rounds
        .iter()
        .flat_map(|&r| (0..p).map(move |i| (r, i)))
        .collect();
    assert_eq!(
        responses, want_responses,
        "every pursuer's response in every round"
    );
    for (round, a) in &assignments {
        for c in a.coalitions.iter().filter(|c| !c.pursuer_ids.is_empty()) {
            assert!(
                maps.contains(&(*round, c.group_id)),
                "round {round}: no payoff map of group {} recorded",
                c.group_id
            );
        }
    }
}

/// The small scenario, recorded, with an rclpy subscriber beside the recorder.
#[test]
fn small_scenario_bag_replays_to_the_in_process_episode() {
    if !ros_tests_enabled("small_scenario_bag_replays_to_the_in_process_episode") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let mut f = Fleet::new("bag-small");
    let echo_ready = f.path("echo.ready");
    let echo_out = f.path("echo.jsonl");
    f.python(
        "echo_all",
        "echo_all.py",
        &[
            "--depth",
            "10000",
            "--duration",
            "240",
            "--linger",
            "3",
            "--ready-file",
            echo_ready.to_str().unwrap(),
            "--output",
            echo_out.to_str().unwrap(),
        ]
        .map(String::from),
    );
    f.wait_for_file(&echo_ready, "echo_all", Duration::from_secs(60));
    let bag = f.path("bag");
    let result = f.path("result.json");
    let args = episode.args(&[
        "--record",
        bag.to_str().unwrap(),
        "--result",
        result.to_str().unwrap(),
    ]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, stdout, stderr) = run_scenario_in(&f.ns, &args, Duration::from_secs(300));
    assert!(
        status.success(),
        "run_scenario.sh --record failed ({status})\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let echo = f.wait("echo_all", Duration::from_secs(240));
    assert!(echo.success(), "echo_all: {}", f.context());
    let node_result = system_tests::read_json(&result);
    check_recorded(&episode, &bag, &node_result, &f.dir);
    subset_of_the_bag(&read_jsonl(&echo_out), &bag);
}

/// What a second, independent subscriber (rclpy, started before the run like the recorder)
/// received is in the bag too. Counted per message, not per topic: everything of the episode
/// comes after the hold, which waits for the recorder only, so rclpy may have fewer of those
/// (had it matched a writer late) but never one the bag lacks. The hellos come before the
/// hold, and each node repeats its hello until the first state, so rclpy may have heard
/// repeats from before the recorder's match: those are compared as the set of nodes heard.
fn subset_of_the_bag(echoed: &[Value], bag: &Path) {
    let key = |topic: &str, msg: &Value| -> String {
        if topic == "/pursuit/hello" {
            format!("{}/{}", msg["role"], msg["id"])
        } else {
            canonical(msg)
        }
    };
    let mut recorded: BTreeMap<(String, String), u64> = BTreeMap::new();
    for m in Bag::open(bag).expect("the bag opens").messages() {
        let m = m.expect("message reads");
        if let Some(v) = as_json(m.type_name(), m.data()) {
            *recorded
                .entry((m.topic().to_string(), key(m.topic(), &v)))
                .or_default() += 1;
        }
    }
    let mut seen: BTreeMap<(String, String), u64> = BTreeMap::new();
    for line in echoed {
        let topic = line["topic"].as_str().unwrap();
        *seen
            .entry((topic.to_string(), key(topic, &line["msg"])))
            .or_default() += 1;
    }
    let results = seen.keys().filter(|(t, _)| t == "/pursuit/result").count();
    assert_eq!(results, 1, "rclpy received one result");
    for ((topic, what), n) in &seen {
        let in_bag = recorded.get(&(topic.clone(), what.clone())).copied();
        let enough = match in_bag {
            Some(r) => topic == "/pursuit/hello" || r >= *n,
            None => false,
        };
        assert!(
            enough,
            "{topic}: rclpy received {n} × {what}, the bag holds {in_bag:?}"
        );
    }
}

/// The paper's 44 processes, recorded (the recorder a 45th participant).
#[test]
fn paper_scenario_bag_replays_to_the_in_process_episode() {
    if !ros_tests_enabled("paper_scenario_bag_replays_to_the_in_process_episode") {
        return;
    }
    let episode = Episode::shipped("scenarios/paper.toml", Case::SofmAgrmf, 1);
    let dir = Scratch::new("bag-paper");
    let (bag, result) = record_run(&episode, &[], &dir, Duration::from_secs(900));
    check_recorded(&episode, &bag, &result, &dir);
}

/// `run_scenario.sh --record` of `episode` with `extra` flags, in its own namespace: the bag
/// and the world's result.
fn record_run(
    episode: &Episode,
    extra: &[&str],
    dir: &Scratch,
    limit: Duration,
) -> (std::path::PathBuf, Value) {
    let bag = dir.path("bag");
    let result = dir.path("result.json");
    let mut flags = vec![
        "--record",
        bag.to_str().unwrap(),
        "--result",
        result.to_str().unwrap(),
    ];
    flags.extend_from_slice(extra);
    let args = episode.args(&flags);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, stdout, stderr) = run_scenario(&args, limit);
    assert!(
        status.success(),
        "run_scenario.sh {args:?} failed ({status})\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    (bag, system_tests::read_json(&result))
}

/// A recorded run of `episode` in `layout` (plus `extra` flags): the bag's report, after
/// every check of [`check_recorded`].
fn record_in_layout(episode: &Episode, layout: &str, extra: &[&str], dir: &Scratch) -> Value {
    let mut flags = vec!["--layout", layout];
    flags.extend_from_slice(extra);
    let (bag, result) = record_run(episode, &flags, dir, Duration::from_secs(300));
    assert_eq!(result["timing"]["layout"], layout, "{result}");
    check_recorded(episode, &bag, &result, dir)
}

/// A run of three episodes (`--episodes 3`, seeds 3, 4, 5 of the small scenario) records into
/// one bag; `experiments replay` checks every episode, one line each, against the in-process
/// episode of its seed, and with `--episode K` rebuilds episode K alone: its result, and its
/// trace, line for line the in-process one.
#[test]
fn a_run_of_several_episodes_replays_episode_by_episode() {
    if !ros_tests_enabled("a_run_of_several_episodes_replays_episode_by_episode") {
        return;
    }
    const EPISODES: u64 = 3;
    let first = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let dir = Scratch::new("bag-episodes");
    let (bag, _) = record_run(
        &first,
        &["--episodes", &EPISODES.to_string()],
        &dir,
        Duration::from_secs(300),
    );
    let expected: Vec<world::EpisodeResult> = (0..EPISODES)
        .map(|k| {
            let e = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3 + k);
            e.in_process().0.result
        })
        .collect();

    let out = Command::new(release_bin("experiments"))
        .arg("replay")
        .arg(&bag)
        .output()
        .expect("run experiments replay");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "experiments replay {}: {}\n{stdout}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines.len(),
        EPISODES as usize,
        "one line per episode:\n{stdout}"
    );
    for (k, (line, want)) in lines.iter().zip(&expected).enumerate() {
        assert!(
            line.starts_with(&format!("episode {k}: SOFM+AGRMF seed {}: ", 3 + k))
                && line.contains(&want.trajectory_hash),
            "episode {k}: {line} (in process: {})",
            want.trajectory_hash
        );
    }

    let k = 1;
    let trace = dir.path("episode1.jsonl");
    let out = Command::new(release_bin("experiments"))
        .arg("replay")
        .arg(&bag)
        .args(["--episode", &k.to_string(), "--trace"])
        .arg(&trace)
        .output()
        .expect("run experiments replay --episode");
    assert!(
        out.status.success(),
        "experiments replay --episode {k}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result: Value = serde_json::from_slice(&out.stdout).expect("replay prints the result");
    let e = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3 + k as u64);
    let (run, want_trace) = e.in_process();
    assert_eq!(
        result["trajectory_hash"],
        run.result.trajectory_hash.as_str()
    );
    assert_eq!(result["iterations"], run.result.iterations);
    assert_eq!(result["seed"], e.seed);
    assert_eq!(read_jsonl(&trace), want_trace, "episode {k}'s trace");

    // An episode the run did not have, and a trace without naming the episode: one line.
    for args in [
        vec!["--episode".to_string(), EPISODES.to_string()],
        vec![
            "--trace".to_string(),
            dir.path("all.jsonl").display().to_string(),
        ],
    ] {
        let out = Command::new(release_bin("experiments"))
            .arg("replay")
            .arg(&bag)
            .args(&args)
            .output()
            .expect("run experiments replay");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains("episode"), "{args:?}: {stderr}");
    }
}

/// One process hosts every node, so the world cannot start after the recorder's match: it
/// holds the episode until then, and the bag still has everything from the first message.
#[test]
fn an_all_in_one_run_is_recorded_from_its_first_message() {
    if !ros_tests_enabled("an_all_in_one_run_is_recorded_from_its_first_message") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 5);
    record_in_layout(&episode, "all-in-one", &[], &Scratch::new("bag-all-in-one"));
}

/// The composed layout (the pursuers' nodes share one participant, the evaders' another)
/// with the visualizer: the bag also holds the visualizer's topics, which rosbags decodes from
/// the bag's own definitions of the standard types.
#[test]
fn a_composed_run_with_the_visualizer_records_its_topics() {
    if !ros_tests_enabled("a_composed_run_with_the_visualizer_records_its_topics") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::Agrmf, 2);
    let report = record_in_layout(
        &episode,
        "composed",
        &["--viz"],
        &Scratch::new("bag-composed-viz"),
    );
    let counts = &report["counts"];
    let count = |t: &str| counts[t].as_u64().unwrap_or(0);
    let (expected, _) = episode.in_process();
    assert!(
        count("/pursuit/markers") > expected.result.iterations,
        "a marker array per state: {counts}"
    );
    for t in ["/pursuit/map", "/tf_static", "/pursuit/payoff/group_0"] {
        assert!(count(t) >= 1, "{t}: {counts}");
    }
    let w = &episode.scenario.world;
    assert_eq!(
        report["grids"]["/pursuit/map"],
        serde_json::json!([w.width, w.height, "map"]),
        "{report}"
    );
    let namespaces: Vec<&str> = report["marker_namespaces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    for ns in [
        "bounds",
        "obstacles",
        "pursuers",
        "evaders",
        "targets",
        "tick",
    ] {
        assert!(namespaces.contains(&ns), "{ns} in {namespaces:?}");
    }
}

/// A recorded message as JSON, decoded by its type (the shape echo_all.py writes).
fn as_json(type_name: &str, data: &[u8]) -> Option<Value> {
    use pursuit_bag::cdr::decode;
    use pursuit_msgs::*;
    fn j<T: serde::Serialize + serde::de::DeserializeOwned>(d: &[u8]) -> Value {
        serde_json::to_value(decode::<T>(d).expect("recorded message decodes")).unwrap()
    }
    let name = type_name.strip_prefix("pursuit_msgs/msg/")?;
    // Every message type of the protocol, from the one list of them.
    macro_rules! decode_json {
        ($($variant:ident($ty:ident)),* $(,)?) => {
            match name {
                $(stringify!($ty) => j::<$ty>(data),)*
                _ => return None,
            }
        };
    }
    Some(pursuit_msgs::with_every_message!(decode_json))
}

/// A message as a string that both decoders give alike: floats to 12 significant digits
/// (see [`same`]).
fn canonical(v: &Value) -> String {
    match v {
        Value::Number(n) if n.is_f64() => format!("{:.11e}", n.as_f64().unwrap()),
        Value::Array(a) => format!(
            "[{}]",
            a.iter().map(canonical).collect::<Vec<_>>().join(",")
        ),
        Value::Object(o) => format!(
            "{{{}}}",
            o.iter()
                .map(|(k, v)| format!("{k}:{}", canonical(v)))
                .collect::<Vec<_>>()
                .join(",")
        ),
        other => other.to_string(),
    }
}

/// JSON values equal, floats to within the last bit or two: serde_json's fast float parser
/// may read Python's shortest repr of a double one unit in the last place off.
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) if x.is_f64() || y.is_f64() => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300)
        }
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

#[test]
fn a_played_bag_arrives_message_for_message() {
    if !ros_tests_enabled("a_played_bag_arrives_message_for_message") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::Agrmf, 4);
    let dir = Scratch::new("bag-play-src");
    let bag = dir.path("bag");
    let args = episode.args(&["--record", bag.to_str().unwrap()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, _, stderr) = run_scenario(&args, Duration::from_secs(300));
    assert!(status.success(), "recording failed:\n{stderr}");

    // What the bag holds, per topic, in recorded order.
    let opened = Bag::open(&bag).expect("the bag opens");
    let mut want: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for m in opened.messages() {
        let m = m.expect("message reads");
        if let Some(v) = as_json(m.type_name(), m.data()) {
            want.entry(m.topic().to_string()).or_default().push(v);
        }
    }

    let mut f = Fleet::new("bag-play");
    let ready = f.path("echo.ready");
    let out = f.path("echo.jsonl");
    let mut echo_args: Vec<String> = [
        "--depth",
        "10000",
        "--duration",
        "120",
        "--linger",
        "3",
        "--ready-file",
        ready.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    for t in pursuit_msgs::topics::ALL {
        echo_args.extend(["--ready-min".to_string(), format!("{}=1", t.name)]);
    }
    f.python("echo_all", "echo_all.py", &echo_args);
    f.node(
        "bag_play",
        "bag_play",
        &[
            bag.display().to_string(),
            "--wait-for-subscribers".to_string(),
        ],
    );
    let played = f.wait("bag_play", Duration::from_secs(120));
    assert!(played.success(), "bag_play failed: {}", f.context());
    let echo = f.wait("echo_all", Duration::from_secs(120));
    assert!(echo.success(), "echo_all: {}", f.context());
    let mut got: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for line in read_jsonl(&out) {
        got.entry(line["topic"].as_str().unwrap().to_string())
            .or_default()
            .push(line["msg"].clone());
    }
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "topics played"
    );
    for (topic, msgs) in &want {
        let received = &got[topic];
        assert_eq!(received.len(), msgs.len(), "{topic}: messages received");
        for (i, (a, b)) in received.iter().zip(msgs).enumerate() {
            assert!(same(a, b), "{topic}: message {i} differs:\n{a}\n{b}");
        }
    }
}

/// Bad flags and bad bags: one line and exit 2 or 1, before any participant exists (still
/// run inside a namespace, as everything that links DDS is).
#[test]
fn recorder_and_player_refuse_bad_input_in_one_line() {
    if !ros_tests_enabled("recorder_and_player_refuse_bad_input_in_one_line") {
        return;
    }
    let f = Fleet::new("bag-bad");
    let full = f.path("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("x"), "").unwrap();
    let junk = f.path("junk.mcap");
    std::fs::write(&junk, "not a bag").unwrap();
    let cases: Vec<(&str, Vec<String>, i32, &str)> = vec![
        (
            "recorder",
            vec!["--output".into(), full.display().to_string()],
            2,
            "not empty",
        ),
        ("recorder", vec![], 2, "required"),
        (
            "recorder",
            vec![
                "--output".into(),
                f.path("new").display().to_string(),
                "--compression".into(),
                "lz5".into(),
            ],
            2,
            "lz5",
        ),
        (
            "bag_play",
            vec![f.path("missing").display().to_string()],
            1,
            "missing",
        ),
        (
            "bag_play",
            vec![junk.display().to_string()],
            1,
            "not an MCAP file",
        ),
        (
            "bag_play",
            vec![junk.display().to_string(), "--rate".into(), "0".into()],
            2,
            "--rate",
        ),
    ];
    for (bin, args, code, needle) in cases {
        let out =
            f.ns.command(release_bin(bin))
                .args(&args)
                .output()
                .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{bin} {args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{bin} {args:?}: {err}");
        assert!(err.contains(needle), "{bin} {args:?}: {err}");
    }
}

/// A recorded run whose world dies mid-episode (SIGKILL): no result comes, so run_scenario.sh
/// tells the recorder to stop (SIGINT to its process group) and the recorder finishes its bag,
/// which both readers open; the launcher ends with the world's status instead of waiting for
/// the recorder. (Before, the signal went to the job's shell and never reached the recorder,
/// and the launcher waited for it for ever.)
#[test]
fn a_recording_whose_world_dies_is_finished_by_a_signal() {
    if !ros_tests_enabled("a_recording_whose_world_dies_is_finished_by_a_signal") {
        return;
    }
    let dir = Scratch::new("bag-world-dies");
    let bag = dir.path("bag");
    let logs = dir.path("logs");
    let result = dir.path("world-dies-result.json");
    let mut cmd = Command::new("bash");
    cmd.arg(system_tests::repo_root().join("launch_scripts/run_scenario.sh"))
        .args([
            "--netns",
            "--scenario",
            "scenarios/small.toml",
            "--tick-period-ms",
            "300",
        ])
        .arg("--record")
        .arg(&bag)
        .arg("--log-dir")
        .arg(&logs)
        .arg("--result")
        .arg(&result)
        .current_dir(system_tests::repo_root())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(dir.path("stderr")).unwrap());
    let mut launcher = system_tests::Guarded::spawn(&mut cmd);
    let start = std::time::Instant::now();
    while !logs.join("recorder.matched").exists() {
        assert!(
            launcher.try_status().is_none() && start.elapsed() < Duration::from_secs(120),
            "the recorder never matched: {}",
            std::fs::read_to_string(dir.path("stderr")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // A few paced ticks in, the world dies (its command line is the only one naming `result`).
    std::thread::sleep(Duration::from_secs(2));
    let killed = Command::new("pkill")
        .args([
            "-KILL",
            "-f",
            &format!("release/world .*{}", result.display()),
        ])
        .status()
        .expect("run pkill");
    assert!(killed.success(), "no world to kill");
    let status = launcher.wait_for(Duration::from_secs(60), "run_scenario.sh");
    let stderr = std::fs::read_to_string(dir.path("stderr")).unwrap_or_default();
    assert_eq!(status.code(), Some(137), "{stderr}");
    assert!(
        stderr.contains("the world exited with status 137"),
        "{stderr}"
    );
    assert!(stderr.contains("stopped by a signal"), "{stderr}");
    let report = check_bag(&bag);
    assert!(
        report["ticks"].as_array().is_some_and(|t| !t.is_empty()),
        "{report}"
    );
}
