//! launch/paper.launch.py starts exactly a scenario's nodes: evaluated by
//! tests/ros/launch_check.py (stand-ins for `launch` and `launch_ros`, which PyPI does not
//! have), its node list is the world, the organizer, `pursuer_<i>` for every pursuer and
//! `evader_<i>` for every evader of the scenario (and the visualizer with viz:=true), each the
//! package's executable of its role with the same scenario, case and seed, and `--id <i>` for
//! the agents. The launch file reads the counts with `world --print-agents`, which creates no
//! DDS participant.

use serde_json::Value;
use std::process::Command;
use system_tests::{release_bin, repo_root, ros_env, venv_python};
use world::Scenario;

fn evaluate(args: &[String]) -> Value {
    let mut cmd = Command::new(venv_python());
    ros_env(&mut cmd);
    cmd.arg(repo_root().join("tests/ros/launch_check.py"))
        .arg(repo_root().join("launch/paper.launch.py"));
    let bin_dir = release_bin("world").parent().unwrap().display().to_string();
    cmd.args(["--arg".to_string(), format!("bin_dir={bin_dir}")]);
    for a in args {
        cmd.args(["--arg", a]);
    }
    let out = cmd.output().expect("run launch_check.py");
    assert!(
        out.status.success(),
        "launch_check.py failed: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("launch_check.py JSON")
}

fn expected_names(s: &Scenario, viz: bool) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    if viz {
        names.push("visualizer".into());
    }
    names.extend(["world".into(), "organizer".into()]);
    names.extend((0..s.agents.pursuers).map(|i| format!("pursuer_{i}")));
    names.extend((0..s.agents.evaders).map(|i| format!("evader_{i}")));
    names
}

fn flag<'a>(args: &'a [Value], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(Value::as_str)
}

fn check(
    report: &Value,
    s: &Scenario,
    scenario: &str,
    case: Option<&str>,
    seed: Option<&str>,
    viz: bool,
) {
    let nodes = report["nodes"].as_array().unwrap();
    let names: Vec<&str> = nodes.iter().map(|n| n["name"].as_str().unwrap()).collect();
    assert_eq!(names, expected_names(s, viz), "node list");
    for n in nodes {
        let name = n["name"].as_str().unwrap();
        assert_eq!(n["package"], "pursuit", "{name}");
        let role = name.split('_').next().unwrap();
        assert_eq!(n["executable"], role, "{name}");
        let args = n["arguments"].as_array().unwrap();
        assert_eq!(flag(args, "--scenario"), Some(scenario), "{name}: {args:?}");
        assert_eq!(flag(args, "--case"), case, "{name}: {args:?}");
        assert_eq!(flag(args, "--seed"), seed, "{name}: {args:?}");
        if let Some((_, id)) = name.rsplit_once('_') {
            assert_eq!(flag(args, "--id"), Some(id), "{name}: {args:?}");
        } else {
            assert_eq!(flag(args, "--id"), None, "{name}: {args:?}");
        }
    }
}

#[test]
fn the_paper_launch_starts_the_paper_scenarios_nodes() {
    let file = repo_root().join("scenarios/paper.toml");
    let report = evaluate(&[]);
    let default = report["arguments"]["scenario"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(default.ends_with("scenarios/paper.toml"), "{default}");
    let s = Scenario::load(&file).unwrap();
    assert_eq!((s.agents.pursuers, s.agents.evaders), (33, 9));
    check(&report, &s, &default, None, None, false);
}

#[test]
fn another_scenario_case_and_seed_reach_every_node() {
    let file = repo_root().join("scenarios/small.toml");
    let path = file.display().to_string();
    let report = evaluate(&[
        format!("scenario={path}"),
        "case=AGRMF".into(),
        "seed=3".into(),
        "viz=true".into(),
    ]);
    let s = Scenario::load(&file).unwrap();
    check(&report, &s, &path, Some("AGRMF"), Some("3"), true);
}
