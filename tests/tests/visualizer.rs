//! The visualizer over DDS, as a viewer sees it: `launch_scripts/run_scenario.sh --viz` runs
//! the small scenario in a private network namespace while an rclpy listener in the same
//! namespace decodes `/pursuit/markers` and the OccupancyGrids with the standard message types
//! (visualization_msgs, nav_msgs). Every MarkerArray must show every pursuer at its cell and
//! every evader at its cell, faded exactly when captured, at the tick it names, as the world's
//! trace has them; every payoff grid must have the size and origin of a map the organizer sent
//! that group, and the last one of each group that of the last round (empty for a group the
//! round does not have).

mod common;

use common::{read_jsonl, Fleet};
use experiments::episode::run_episode_observed;
use experiments::render::Film;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;
use system_tests::{read_json, repo_root, ros_tests_enabled, run_scenario_in};
use world::{Case, Scenario};

#[test]
fn rclpy_sees_the_episode_on_the_visualizer_topics() {
    if !ros_tests_enabled("visualizer") {
        return;
    }
    let file = repo_root().join("scenarios/small.toml");
    let mut scenario = Scenario::load(&file).unwrap();
    scenario.organizer.case = Case::SofmAgrmf;
    scenario.seed = 1;
    let mut film = Film::default();
    let run = run_episode_observed(&scenario, None, None, Some(&mut film)).unwrap();
    let groups = scenario.agents.evaders;

    let mut fleet = Fleet::new("visualizer");
    let listened = fleet.path("listen.jsonl");
    let ready = fleet.path("listen.ready");
    fleet.python(
        "listen",
        "viz_listen.py",
        &[
            "--groups".into(),
            groups.to_string(),
            "--output".into(),
            listened.display().to_string(),
            "--ready-file".into(),
            ready.display().to_string(),
            "--idle".into(),
            "5".into(),
        ],
    );
    let trace = fleet.path("trace.jsonl");
    let result = fleet.path("result.json");
    let args = [
        "--viz",
        "--viz-linger",
        "2",
        "--scenario",
        file.to_str().unwrap(),
        "--case",
        "SOFM+AGRMF",
        "--seed",
        "1",
        "--trace",
        trace.to_str().unwrap(),
        "--result",
        result.to_str().unwrap(),
    ];
    let (status, stdout, stderr) = run_scenario_in(&fleet.ns, &args, Duration::from_secs(240));
    assert!(
        status.success(),
        "run_scenario.sh --viz failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}\n{}",
        fleet.context()
    );
    assert_eq!(
        read_json(&result)["trajectory_hash"],
        run.result.trajectory_hash
    );
    let s = fleet.wait("listen", Duration::from_secs(60));
    assert!(s.success(), "listener failed: {s}\n{}", fleet.context());

    let trace = read_jsonl(&trace);
    let ticks: Vec<&Value> = trace[1..].iter().collect();
    let difficulty: Vec<u64> = trace[0]["evaders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["difficulty"].as_u64().unwrap())
        .collect();
    let records = read_jsonl(&listened);
    let mut seen_ticks = BTreeSet::new();
    let centre = |cell: &Value| {
        vec![
            cell[0].as_f64().unwrap() + 0.5,
            cell[1].as_f64().unwrap() + 0.5,
        ]
    };
    for r in records.iter().filter(|r| r["kind"] == "markers") {
        assert_eq!(r["frames"], serde_json::json!(["map"]), "{r}");
        let Some(t) = r["tick"].as_u64() else {
            continue; // the array sent before the first state: grid only
        };
        let line = ticks
            .get(t as usize)
            .unwrap_or_else(|| panic!("markers of tick {t}, past the trace's end"));
        for p in line["pursuers"].as_array().unwrap() {
            let id = p["id"].to_string();
            let at: Vec<f64> = serde_json::from_value(r["pursuers"][&id].clone())
                .unwrap_or_else(|_| panic!("tick {t}: no marker for pursuer {id}: {r}"));
            assert_eq!(at, centre(&p["cell"]), "tick {t}, pursuer {id}");
        }
        for e in line["evaders"].as_array().unwrap() {
            let id = e["id"].to_string();
            let m: Vec<f64> = serde_json::from_value(r["evaders"][&id].clone())
                .unwrap_or_else(|_| panic!("tick {t}: no marker for evader {id}: {r}"));
            assert_eq!(m[..2], centre(&e["cell"])[..], "tick {t}, evader {id}");
            assert_eq!(
                m[2] < 1.0,
                e["captured"] == true,
                "tick {t}, evader {id} fading"
            );
            let label = r["labels"][&id].as_str().unwrap_or_default();
            let d = difficulty[e["id"].as_u64().unwrap() as usize];
            assert!(
                label.starts_with(&format!("e{id} d{d}")),
                "tick {t}: label {label}"
            );
        }
        seen_ticks.insert(t);
    }
    let last = ticks.len() as u64 - 1;
    assert!(
        seen_ticks.contains(&last),
        "the last tick {last} never arrived (saw {seen_ticks:?})"
    );
    assert!(seen_ticks.len() >= 2, "saw only {seen_ticks:?}");

    // Grids: the obstacle map is the whole grid; each payoff grid is a window the organizer
    // sent that group in some round, and the last one is the last round's.
    let mut windows: BTreeMap<u32, BTreeSet<(u64, u64, i64, i64)>> = BTreeMap::new();
    for r in &film.rounds {
        for m in &r.maps {
            windows.entry(m.group_id).or_default().insert((
                u64::from(m.width),
                u64::from(m.height),
                i64::from(m.origin_x),
                i64::from(m.origin_y),
            ));
        }
    }
    let final_round = film.rounds.last().expect("a round");
    let mut last_grid: BTreeMap<String, &Value> = BTreeMap::new();
    let mut grids = 0;
    for r in records.iter().filter(|r| r["kind"] == "grid") {
        let topic = r["topic"].as_str().unwrap().to_string();
        assert_eq!(r["frame"], "map");
        assert_eq!(r["resolution"], 1.0);
        let cells = r["cells"].as_u64().unwrap();
        assert_eq!(
            cells,
            r["width"].as_u64().unwrap() * r["height"].as_u64().unwrap()
        );
        if topic == "/pursuit/map" {
            assert_eq!(
                (r["width"].as_u64(), r["height"].as_u64()),
                (Some(30), Some(30))
            );
            assert_eq!(r["max"], 0, "small.toml has no obstacles");
        } else if cells > 0 {
            let g: u32 = topic.rsplit('_').next().unwrap().parse().unwrap();
            let w = (
                r["width"].as_u64().unwrap(),
                r["height"].as_u64().unwrap(),
                r["origin"][0].as_f64().unwrap() as i64,
                r["origin"][1].as_f64().unwrap() as i64,
            );
            assert!(
                windows.get(&g).is_some_and(|s| s.contains(&w)),
                "{topic}: window {w:?} was never group {g}'s"
            );
            assert_eq!(r["max"], 100, "{topic}: scaled to its peak");
            assert!(r["min"].as_i64().unwrap() >= 0);
            grids += 1;
        }
        last_grid.insert(topic, r);
    }
    assert!(grids > 0, "no payoff grid arrived");
    for g in 0..groups {
        let topic = format!("/pursuit/payoff/group_{g}");
        let Some(r) = last_grid.get(&topic) else {
            continue; // never sent a sample while the listener was there
        };
        match final_round.maps.iter().find(|m| m.group_id == g) {
            Some(m) => assert_eq!(
                (r["width"].as_u64(), r["height"].as_u64()),
                (Some(u64::from(m.width)), Some(u64::from(m.height))),
                "{topic}: the last round's map"
            ),
            None => assert_eq!(r["cells"], 0, "{topic}: the last round has no group {g}"),
        }
    }
    let graph = records
        .iter()
        .find(|r| r["kind"] == "graph")
        .expect("graph line");
    let types = &graph["types"];
    assert_eq!(
        types["/pursuit/markers"],
        serde_json::json!(["visualization_msgs/msg/MarkerArray"])
    );
    assert_eq!(
        types["/tf_static"],
        serde_json::json!(["tf2_msgs/msg/TFMessage"])
    );
    assert_eq!(
        types["/pursuit/payoff/group_0"],
        serde_json::json!(["nav_msgs/msg/OccupancyGrid"])
    );
    eprintln!(
        "markers of {} of {} ticks and {grids} payoff grids checked",
        seen_ticks.len(),
        ticks.len()
    );
}
