//! Real ROS 2 sees the episode: rclpy (Fast DDS, the Kilted wheels of the virtualenv) runs in
//! the same namespace as the separate node processes and finds every node and topic in the
//! graph with its name, namespace and `pursuit_msgs/msg/...` type, reads the nodes' parameters
//! through the ROS 2 parameter services, and records every message of the run, whose content
//! must agree with the world's trace and result and with the in-process run.
//!
//! The nodes run under the namespace `/run1`. So that the recorder misses nothing, the start
//! is held: the world waits with its first state (`--hold-until FILE`, as `run_scenario.sh
//! --record` holds it) until the recorder has matched every publisher; then the file is made
//! and the episode begins.

mod common;

use common::{agent_names, assert_no_orphans, read_jsonl, start_nodes, Episode, Fleet};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;
use system_tests::{assert_same_result, read_json, ros_tests_enabled};
use world::{Action, Case, Cell};

const NS: &str = "/run1";

#[test]
fn rclpy_sees_the_nodes_reads_parameters_and_decodes_every_message() {
    if !ros_tests_enabled("ros2_interop") {
        return;
    }
    let episode = Episode::shipped("scenarios/small.toml", Case::SofmAgrmf, 3);
    let (expected, expected_trace) = episode.in_process();
    let mut f = Fleet::new("interop");
    let echo = f.path("echo.jsonl");
    let ready = f.path("echo.ready");
    let result_file = f.path("result.json");
    let trace_file = f.path("trace.jsonl");
    let release = f.path("release");
    let p = episode.pursuers() as usize;
    let e = episode.evaders() as usize;

    // Publishers every topic has once all nodes are up.
    let publishers: BTreeMap<&str, usize> = BTreeMap::from([
        ("pursuit/hello", 1 + p + e),
        ("pursuit/world_state", 1),
        ("pursuit/moves", p + e),
        ("coalition/inquiry", 1),
        ("coalition/response", p),
        ("coalition/assignment", 1),
        ("coalition/payoff_map", 1),
        ("coalition/outcome", 1),
        ("pursuit/result", 1),
        ("pursuit/rejections", 1),
    ]);
    let mut echo_args: Vec<String> = [
        "--namespace",
        NS,
        "--duration",
        "150",
        "--linger",
        "2",
        "--depth",
        "100000",
        "--require-finished",
        "--output",
        echo.to_str().unwrap(),
        "--ready-file",
        ready.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (topic, n) in &publishers {
        echo_args.extend(["--ready-min".to_string(), format!("{topic}={n}")]);
    }
    f.python("echo_all", "echo_all.py", &echo_args);

    let world_extra = vec![
        "--result".to_string(),
        result_file.display().to_string(),
        "--trace".to_string(),
        trace_file.display().to_string(),
        "--hold-until".to_string(),
        release.display().to_string(),
    ];
    let ros_args = |_: &str| vec!["--ros-args".to_string(), "-r".into(), format!("__ns:={NS}")];
    start_nodes(
        &mut f,
        &episode,
        &["--join-timeout-s", "120"],
        &world_extra,
        &[],
        &ros_args,
    );
    f.wait_for_file(&ready, "echo_all", Duration::from_secs(90));

    check_graph(&mut f, &episode);
    check_parameters(&mut f, &episode, &result_file, &trace_file);

    // The recorder has matched every writer; the writers' side of the match follows within
    // the same discovery exchange. A moment more, then release the start.
    std::thread::sleep(Duration::from_millis(1500));
    std::fs::write(&release, b"").expect("release the start");
    let world = f.wait("world", Duration::from_secs(120));
    assert!(world.success(), "world failed: {world}\n{}", f.context());
    for (name, status) in f.wait_all(Duration::from_secs(60)) {
        assert!(status.success(), "{name} exited {status}\n{}", f.context());
    }
    assert_no_orphans(&f);

    let result = read_json(&result_file);
    assert_eq!(
        result["trajectory_hash"],
        expected.result.trajectory_hash.as_str(),
        "the DDS run differs from the in-process run: {result}"
    );
    assert_same_result(&result, &expected.result, &episode.scenario);
    let trace = read_jsonl(&trace_file);
    assert_eq!(
        trace, expected_trace,
        "the world's trace differs from the in-process trace"
    );
    let states = Trace::new(&trace, p, e);

    let records = read_jsonl(&echo);
    let by_topic = |name: &str| -> Vec<&Value> {
        let full = format!("{NS}/{name}");
        records
            .iter()
            .filter(|r| r["topic"] == full.as_str())
            .map(|r| {
                let ty = r["type"].as_str().unwrap_or_default();
                assert!(ty.starts_with("pursuit_msgs/msg/"), "type {ty} on {full}");
                &r["msg"]
            })
            .collect()
    };
    for topic in publishers.keys() {
        assert!(
            !by_topic(topic).is_empty(),
            "rclpy received nothing on {NS}/{topic}"
        );
    }
    check_world_states(&by_topic("pursuit/world_state"), &states, &result);
    check_moves(&by_topic("pursuit/moves"), &states, p, e);
    check_hellos(&by_topic("pursuit/hello"), &episode);
    let rounds = check_rounds(
        &by_topic("coalition/inquiry"),
        &by_topic("coalition/response"),
        &by_topic("coalition/assignment"),
        &states,
        p,
    );
    assert_eq!(
        Some(rounds.len() as u64),
        result["rounds"].as_u64(),
        "rounds seen by rclpy vs the result"
    );
    check_payoff_maps(&by_topic("coalition/payoff_map"), &rounds, &episode);
    check_outcomes(&by_topic("coalition/outcome"), &rounds, p);
    check_episode_result(&by_topic("pursuit/result"), &result);
}

/// Every node under `/run1` with its name, every topic with its type and exactly the
/// publishers and subscribers docs/PROTOCOL.md lists (plus the recorder's subscriptions).
fn check_graph(f: &mut Fleet, episode: &Episode) {
    let p = episode.pursuers() as usize;
    let e = episode.evaders() as usize;
    let mut nodes = vec!["world".to_string(), "organizer".to_string()];
    nodes.extend(agent_names(episode));
    let rec = 1; // the recorder subscribes to every topic
    let counts: [(&str, usize, usize); 10] = [
        ("pursuit/hello", 1 + p + e, 1 + rec),
        ("pursuit/world_state", 1, 1 + p + e + rec),
        ("pursuit/moves", p + e, 1 + rec),
        ("coalition/inquiry", 1, p + rec),
        ("coalition/response", p, 1 + rec),
        ("coalition/assignment", 1, 1 + p + rec),
        ("coalition/payoff_map", 1, p + rec),
        ("coalition/outcome", 1, p + rec),
        ("pursuit/result", 1, 1 + p + e + rec),
        ("pursuit/rejections", 1, rec),
    ];
    let mut args: Vec<String> = vec![
        "--namespace".into(),
        NS.into(),
        "--all-topics".into(),
        "--topic".into(),
        "/rosout=rcl_interfaces/msg/Log".into(),
        "--timeout".into(),
        "60".into(),
    ];
    for n in &nodes {
        args.extend(["--node".to_string(), format!("{NS}/{n}")]);
    }
    for (topic, pubs, subs) in counts {
        args.extend(["--count".to_string(), format!("{topic}={pubs}:{subs}")]);
    }
    f.python("graph_probe", "graph_probe.py", &args);
    let status = f.wait("graph_probe", Duration::from_secs(90));
    let report = f.out_json("graph_probe");
    assert!(
        status.success() && report["ok"] == true,
        "graph_probe: {report:#}"
    );
    // Nothing of the run outside its namespace (the rclpy helpers are `pursuit_<tool>_<pid>`).
    for n in report["nodes"].as_array().unwrap() {
        let n = n.as_str().unwrap();
        assert!(
            n.starts_with(&format!("{NS}/")) || n.starts_with("/pursuit_"),
            "node {n} outside {NS}"
        );
    }
    let topics = &report["topics"];
    for t in pursuit_msgs::topics::ALL {
        let full = format!("{NS}/{}", t.name);
        let types = &topics[&full]["types"];
        assert_eq!(
            types,
            &serde_json::json!([format!("pursuit_msgs/msg/{}", t.type_name)]),
            "type of {full}"
        );
    }
    let rosout = topics["/rosout"]["publishers"].as_u64().unwrap_or(0) as usize;
    assert!(
        rosout >= nodes.len(),
        "/rosout has {rosout} publishers, fewer than the {} nodes",
        nodes.len()
    );
}

/// The world's, one pursuer's and one evader's parameters through list_parameters and
/// get_parameters.
fn check_parameters(
    f: &mut Fleet,
    episode: &Episode,
    result_file: &std::path::Path,
    trace_file: &std::path::Path,
) {
    let mut read = |node: &str| -> Value {
        let name = format!("param_probe_{node}");
        f.python(
            &name,
            "param_probe.py",
            &["--node", &format!("{NS}/{node}"), "--timeout", "20"].map(String::from),
        );
        let status = f.wait(&name, Duration::from_secs(90));
        let report = f.out_json(&name);
        assert!(
            status.success() && report["ok"] == true,
            "{name}: {report:#}"
        );
        report["parameters"].clone()
    };
    let scenario = episode.scenario_file.display().to_string();
    let string = |v: &str| serde_json::json!({"type": "string", "value": v});
    let integer = |v: i64| serde_json::json!({"type": "integer", "value": v});
    let s = &episode.scenario;

    let world = read("world");
    for (name, want) in [
        ("scenario", string(&scenario)),
        ("scenario_name", string("small")),
        ("case", string("SOFM+AGRMF")),
        ("seed", integer(3)),
        ("result", string(&result_file.display().to_string())),
        ("trace", string(&trace_file.display().to_string())),
        ("world.width", integer(i64::from(s.world.width))),
        ("world.height", integer(i64::from(s.world.height))),
        ("agents.pursuers", integer(i64::from(s.agents.pursuers))),
        ("agents.evaders", integer(i64::from(s.agents.evaders))),
        ("organizer.life", integer(i64::from(s.organizer.life))),
        ("deadline_ms", integer(2000)),
        (
            "use_sim_time",
            serde_json::json!({"type": "bool", "value": false}),
        ),
    ] {
        assert_eq!(world[name], want, "world parameter {name}: {world:#}");
    }
    assert_eq!(world["join_timeout_s"]["type"], "double", "{world:#}");

    for (node, id) in [("pursuer_2", 2), ("evader_1", 1)] {
        let params = read(node);
        for (name, want) in [
            ("agent_id", integer(id)),
            ("scenario", string(&scenario)),
            ("case", string("SOFM+AGRMF")),
            ("seed", integer(3)),
        ] {
            assert_eq!(params[name], want, "{node} parameter {name}: {params:#}");
        }
    }
}

/// The positions of every tick, from the trace.
struct Trace {
    pursuers: Vec<Vec<Cell>>,
    evaders: Vec<Vec<(Cell, bool)>>,
    /// Tick at which each evader was captured.
    captured_at: BTreeMap<u64, u64>,
}

impl Trace {
    fn new(lines: &[Value], p: usize, e: usize) -> Trace {
        let cell =
            |v: &Value| Cell::new(v[0].as_i64().unwrap() as i32, v[1].as_i64().unwrap() as i32);
        let mut t = Trace {
            pursuers: Vec::new(),
            evaders: Vec::new(),
            captured_at: BTreeMap::new(),
        };
        for (k, l) in lines.iter().skip(1).enumerate() {
            assert_eq!(l["tick"], k as u64, "trace ticks are consecutive");
            let ps: Vec<Cell> = l["pursuers"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| cell(&x["cell"]))
                .collect();
            let es: Vec<(Cell, bool)> = l["evaders"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| (cell(&x["cell"]), x["captured"].as_bool().unwrap()))
                .collect();
            assert_eq!((ps.len(), es.len()), (p, e));
            for c in l["captured"].as_array().unwrap() {
                t.captured_at.insert(c.as_u64().unwrap(), k as u64);
            }
            t.pursuers.push(ps);
            t.evaders.push(es);
        }
        t
    }

    fn last_tick(&self) -> u64 {
        self.pursuers.len() as u64 - 1
    }
}

fn msg_cell(v: &Value) -> Cell {
    Cell::new(
        v["x"].as_i64().unwrap() as i32,
        v["y"].as_i64().unwrap() as i32,
    )
}

fn u(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Ticks go up by one (a repeat is a re-send and equal to the first), from 0 to the result's
/// iterations, and every state's positions are the trace's of that tick.
fn check_world_states(states: &[&Value], trace: &Trace, result: &Value) {
    let last = u(result, "iterations");
    assert_eq!(trace.last_tick(), last);
    let mut first_of: BTreeMap<u64, &Value> = BTreeMap::new();
    let mut previous: Option<u64> = None;
    for s in states {
        let tick = u(s, "tick");
        match previous {
            None => assert_eq!(tick, 0, "the first state rclpy saw is not tick 0"),
            Some(p) => assert!(
                tick == p || tick == p + 1,
                "state of tick {tick} after tick {p}"
            ),
        }
        previous = Some(tick);
        if let Some(first) = first_of.get(&tick) {
            assert_eq!(*first, *s, "a re-sent state of tick {tick} differs");
            continue;
        }
        first_of.insert(tick, s);
        assert_eq!((u(s, "width"), u(s, "height")), (30, 30));
        assert_eq!(
            s["finished"] == true,
            tick == last,
            "finished flag of tick {tick}"
        );
        let t = tick as usize;
        for (i, pose) in s["pursuers"].as_array().unwrap().iter().enumerate() {
            assert_eq!(u(pose, "id"), i as u64);
            assert_eq!(
                msg_cell(&pose["cell"]),
                trace.pursuers[t][i],
                "pursuer {i} at tick {tick}"
            );
        }
        for (i, ev) in s["evaders"].as_array().unwrap().iter().enumerate() {
            assert_eq!(u(ev, "id"), i as u64);
            let (cell, captured) = trace.evaders[t][i];
            assert_eq!(msg_cell(&ev["cell"]), cell, "evader {i} at tick {tick}");
            assert_eq!(
                ev["captured"] == true,
                captured,
                "evader {i} at tick {tick}"
            );
            if captured {
                assert_eq!(
                    Some(u(ev, "captured_tick")),
                    trace.captured_at.get(&(i as u64)).copied(),
                    "capture tick of evader {i}"
                );
            }
        }
    }
    let seen: Vec<u64> = first_of.keys().copied().collect();
    assert_eq!(
        seen,
        (0..=last).collect::<Vec<_>>(),
        "rclpy did not see every tick"
    );
}

/// One move per live agent and tick (repeats equal), and each one is what the trace shows
/// the agent did: it moved by its action or, blocked, stayed.
fn check_moves(moves: &[&Value], trace: &Trace, p: usize, e: usize) {
    let mut seen: BTreeMap<(u64, u64, u64), u64> = BTreeMap::new();
    for m in moves {
        let key = (u(m, "tick"), u(m, "role"), u(m, "agent_id"));
        let action = u(m, "action");
        if let Some(a) = seen.insert(key, action) {
            assert_eq!(a, action, "a repeated move {key:?} differs");
        }
    }
    let last = trace.last_tick();
    for (&(tick, role, id), &code) in &seen {
        assert!(tick < last, "a move for tick {tick}, after the last");
        let action = Action::from_code(code as u8)
            .unwrap_or_else(|| panic!("undefined action {code} in move {tick}/{role}/{id}"));
        let t = tick as usize;
        let (from, to) = match role {
            0 => {
                assert!((id as usize) < p);
                (
                    trace.pursuers[t][id as usize],
                    trace.pursuers[t + 1][id as usize],
                )
            }
            1 => {
                assert!((id as usize) < e);
                let (from, captured) = trace.evaders[t][id as usize];
                assert!(!captured, "a move from captured evader {id} at tick {tick}");
                (from, trace.evaders[t + 1][id as usize].0)
            }
            r => panic!("move with role {r}"),
        };
        assert!(
            to == from || to == from.step(action),
            "{} {id} at tick {tick}: {from:?} -> {to:?} after {action:?}",
            if role == 0 { "pursuer" } else { "evader" }
        );
    }
    for tick in 0..last {
        let t = tick as usize;
        for id in 0..p as u64 {
            assert!(
                seen.contains_key(&(tick, 0, id)),
                "no move of pursuer {id} for tick {tick}"
            );
        }
        for id in 0..e as u64 {
            if !trace.evaders[t][id as usize].1 {
                assert!(
                    seen.contains_key(&(tick, 1, id)),
                    "no move of evader {id} for tick {tick}"
                );
            }
        }
    }
}

/// Every node said hello with its own role, id and fully qualified name.
fn check_hellos(hellos: &[&Value], episode: &Episode) {
    let mut names = BTreeSet::new();
    for h in hellos {
        let name = h["node_name"].as_str().unwrap().to_string();
        let (role, id) = (u(h, "role"), u(h, "id"));
        let want = match role {
            1 => format!("{NS}/organizer"),
            2 => format!("{NS}/pursuer_{id}"),
            3 => format!("{NS}/evader_{id}"),
            r => panic!("hello with role {r}"),
        };
        assert_eq!(name, want, "hello role {role} id {id}");
        names.insert(name);
    }
    let mut want: BTreeSet<String> = agent_names(episode)
        .into_iter()
        .map(|n| format!("{NS}/{n}"))
        .collect();
    want.insert(format!("{NS}/organizer"));
    assert_eq!(names, want, "hellos seen");
}

/// One coalition round as rclpy saw it.
struct Round {
    tick: u64,
    assignment: Value,
}

/// Inquiries name the free evaders where the trace has them, every pursuer answers from its
/// own cell, and each assignment covers every pursuer exactly once.
fn check_rounds(
    inquiries: &[&Value],
    responses: &[&Value],
    assignments: &[&Value],
    trace: &Trace,
    p: usize,
) -> BTreeMap<u64, Round> {
    let mut inquiry_of: BTreeMap<u64, &Value> = BTreeMap::new();
    for q in inquiries {
        let r = u(q, "round");
        if let Some(first) = inquiry_of.insert(r, q) {
            assert_eq!(first, *q, "a repeated inquiry of round {r} differs");
        }
    }
    let mut rounds = BTreeMap::new();
    for a in assignments {
        let r = u(a, "round");
        if let Some(first) = rounds.get(&r).map(|x: &Round| &x.assignment) {
            assert_eq!(first, *a, "a repeated assignment of round {r} differs");
            continue;
        }
        let q = inquiry_of
            .get(&r)
            .unwrap_or_else(|| panic!("assignment of round {r} without an inquiry"));
        let tick = u(a, "tick");
        assert_eq!(
            tick,
            u(q, "tick"),
            "round {r}: assignment and inquiry ticks"
        );
        let mut pursuers = Vec::new();
        let mut evaders = Vec::new();
        for c in a["coalitions"].as_array().unwrap() {
            pursuers.extend(
                c["pursuer_ids"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap()),
            );
            evaders.extend(
                c["evader_ids"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap()),
            );
        }
        pursuers.sort_unstable();
        assert_eq!(
            pursuers,
            (0..p as u64).collect::<Vec<_>>(),
            "round {r} does not cover every pursuer exactly once: {a}"
        );
        let distinct: BTreeSet<u64> = evaders.iter().copied().collect();
        assert_eq!(
            distinct.len(),
            evaders.len(),
            "round {r} names an evader twice"
        );
        for id in &evaders {
            assert!(
                !trace.evaders[tick as usize][*id as usize].1,
                "round {r} assigns captured evader {id}"
            );
        }
        rounds.insert(
            r,
            Round {
                tick,
                assignment: (*a).clone(),
            },
        );
    }
    let numbers: Vec<u64> = rounds.keys().copied().collect();
    assert_eq!(
        numbers,
        (0..rounds.len() as u64).collect::<Vec<_>>(),
        "rounds"
    );
    // Both degrees are running totals, so neither may go down from round to round.
    for key in ["flexibility", "flexibility_retargets"] {
        let flex: Vec<u64> = rounds.values().map(|r| u(&r.assignment, key)).collect();
        assert!(
            flex.windows(2).all(|w| w[0] <= w[1]),
            "{key} went down: {flex:?}"
        );
    }

    for (r, q) in &inquiry_of {
        let tick = u(q, "tick") as usize;
        let free: Vec<u64> = (0..trace.evaders[tick].len() as u64)
            .filter(|&i| !trace.evaders[tick][i as usize].1)
            .collect();
        let named: Vec<u64> = q["evaders"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| u(s, "id"))
            .collect();
        assert_eq!(named, free, "round {r}: evaders in the inquiry");
        for s in q["evaders"].as_array().unwrap() {
            let id = u(s, "id") as usize;
            assert_eq!(
                msg_cell(&s["cell"]),
                trace.evaders[tick][id].0,
                "round {r}: evader {id}"
            );
        }
    }
    let mut answered: BTreeMap<(u64, u64), &Value> = BTreeMap::new();
    for resp in responses {
        let key = (u(resp, "round"), u(resp, "pursuer_id"));
        if let Some(first) = answered.insert(key, resp) {
            assert_eq!(first, *resp, "a repeated response {key:?} differs");
        }
        let round = rounds
            .get(&key.0)
            .unwrap_or_else(|| panic!("a response for round {} that never formed", key.0));
        assert_eq!(
            msg_cell(&resp["cell"]),
            trace.pursuers[round.tick as usize][key.1 as usize],
            "response {key:?}: the pursuer's cell"
        );
        for field in ["confidence", "credit", "pursuit_range"] {
            assert!(
                resp[field].as_f64().is_some_and(f64::is_finite),
                "{field} of {resp}"
            );
        }
    }
    for r in rounds.keys() {
        for id in 0..p as u64 {
            assert!(
                answered.contains_key(&(*r, id)),
                "no response of pursuer {id} in round {r}"
            );
        }
    }
    rounds
}

/// Each map fills its announced window (`values` is `width*height` long), lies on the grid,
/// and belongs to a coalition of its round with the same members; every coalition has one.
fn check_payoff_maps(maps: &[&Value], rounds: &BTreeMap<u64, Round>, episode: &Episode) {
    let (w, h) = (
        i64::from(episode.scenario.world.width),
        i64::from(episode.scenario.world.height),
    );
    let mut seen: BTreeMap<(u64, u64), &Value> = BTreeMap::new();
    for m in maps {
        let key = (u(m, "round"), u(m, "group_id"));
        if let Some(first) = seen.insert(key, m) {
            assert_eq!(first, *m, "a repeated map {key:?} differs");
            continue;
        }
        let (mw, mh) = (u(m, "width"), u(m, "height"));
        let values = m["values"].as_array().unwrap();
        assert_eq!(
            values.len() as u64,
            mw * mh,
            "map {key:?}: values for a {mw}x{mh} window"
        );
        assert!(values
            .iter()
            .all(|v| v.as_f64().is_some_and(f64::is_finite)));
        let (ox, oy) = (
            m["origin_x"].as_i64().unwrap(),
            m["origin_y"].as_i64().unwrap(),
        );
        assert!(
            ox >= 0 && oy >= 0 && ox + mw as i64 <= w && oy + mh as i64 <= h,
            "map {key:?}: window off the grid"
        );
        let round = rounds
            .get(&key.0)
            .unwrap_or_else(|| panic!("map {key:?} of no round"));
        let coalition = round.assignment["coalitions"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| u(c, "group_id") == key.1)
            .unwrap_or_else(|| panic!("map {key:?} of a group its round does not have"));
        assert_eq!(
            m["pursuer_ids"], coalition["pursuer_ids"],
            "map {key:?}: members"
        );
    }
    for (r, round) in rounds {
        for c in round.assignment["coalitions"].as_array().unwrap() {
            let g = u(c, "group_id");
            assert!(
                seen.contains_key(&(*r, g)),
                "no map for round {r} group {g}"
            );
        }
    }
}

/// Each outcome ends a round at the tick the next one opens and covers every pursuer once.
fn check_outcomes(outcomes: &[&Value], rounds: &BTreeMap<u64, Round>, p: usize) {
    let mut seen = BTreeSet::new();
    for o in outcomes {
        let r = u(o, "round");
        let next = rounds
            .get(&(r + 1))
            .unwrap_or_else(|| panic!("outcome of round {r}, but no round {} followed", r + 1));
        assert_eq!(u(o, "tick"), next.tick, "outcome of round {r}: tick");
        let mut ids: Vec<u64> = o["outcomes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| u(x, "pursuer_id"))
            .collect();
        ids.sort_unstable();
        assert_eq!(
            ids,
            (0..p as u64).collect::<Vec<_>>(),
            "outcome of round {r}"
        );
        seen.insert(r);
    }
    let want: BTreeSet<u64> = (0..rounds.len() as u64 - 1).collect();
    assert_eq!(seen, want, "outcomes seen");
}

/// The EpisodeResult message carries the result file's values, every one but the file's
/// `timing`: read back through the one conversion (world::result), it is the file's result.
fn check_episode_result(results: &[&Value], file: &Value) {
    assert!(!results.is_empty(), "no EpisodeResult");
    let mut want = file.clone();
    want.as_object_mut()
        .expect("the result is a JSON object")
        .remove("timing");
    for r in results {
        let msg: pursuit_msgs::EpisodeResult = serde_json::from_value((*r).clone())
            .unwrap_or_else(|e| panic!("EpisodeResult as rclpy decoded it: {e}: {r}"));
        let got = serde_json::to_value(world::EpisodeResult::from(msg)).unwrap();
        assert_eq!(got, want, "EpisodeResult vs the result file");
    }
}
