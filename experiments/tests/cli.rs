//! The runner's command line as other tools use it: outputs, formats, determinism, and clear
//! exit-status-2 errors on bad input.

use std::path::PathBuf;
use std::process::{Command, Output};

fn experiments(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_experiments"))
        .args(args)
        .output()
        .expect("run experiments")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pursuit-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn small() -> String {
    format!("{}/../scenarios/small.toml", env!("CARGO_MANIFEST_DIR"))
}

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = experiments(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("run prints JSON")
}

#[test]
fn run_is_deterministic_and_writes_result_and_trace() {
    let dir = scratch("run");
    let result = dir.join("r.json");
    let trace = dir.join("t.jsonl");
    let small = small();
    let a = run_json(&[
        "run",
        "--scenario",
        &small,
        "--case",
        "AGRMF",
        "--seed",
        "7",
        "--result",
        result.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    for key in [
        "case",
        "seed",
        "iterations",
        "captured_all",
        "flexibility",
        "trajectory_hash",
    ] {
        assert!(a.get(key).is_some(), "missing {key}");
    }
    assert_eq!(a["case"], "AGRMF");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    assert_eq!(written, a);
    let b = run_json(&[
        "run",
        "--scenario",
        &small,
        "--case",
        "AGRMF",
        "--seed",
        "7",
    ]);
    assert_eq!(a["trajectory_hash"], b["trajectory_hash"]);
    let c = run_json(&[
        "run",
        "--scenario",
        &small,
        "--case",
        "AGRMF",
        "--seed",
        "8",
    ]);
    assert_ne!(a["trajectory_hash"], c["trajectory_hash"]);

    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["type"], "episode");
    assert_eq!(lines[0]["width"], 30);
    assert_eq!(lines[0]["evaders"].as_array().unwrap().len(), 2);
    assert_eq!(lines[1]["tick"], 0);
    assert_eq!(lines.len() as u64 - 2, a["iterations"].as_u64().unwrap());
    assert_eq!(lines.last().unwrap()["tick"], a["iterations"]);
    for (i, l) in lines[1..].iter().enumerate() {
        assert_eq!(l["tick"], i as u64);
        assert_eq!(l["pursuers"].as_array().unwrap().len(), 6);
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn paper_writes_the_documented_json() {
    let dir = scratch("paper");
    let json = dir.join("p.json");
    let small = small();
    let out = experiments(&[
        "paper",
        "--scenario",
        &small,
        "--runs",
        "3",
        "--cases",
        "AGRMF,SOFM+AGRMF",
        "--json",
        json.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("SOFM+AGRMF") && table.contains("47.64"),
        "{table}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    assert_eq!(cases[1]["case"], "SOFM+AGRMF");
    for key in [
        "episodes",
        "captured_all",
        "mean_iterations",
        "std",
        "ci95",
        "mean_flexibility",
        "mean_flexibility_retargets",
        "paired_vs_AGRMF",
        "mean_lower_bound",
        "episodes_detail",
    ] {
        assert!(cases[0].get(key).is_some(), "missing {key}");
    }
    // Paired by seed against AGRMF: none for AGRMF itself, all three seeds for SOFM+AGRMF.
    assert!(cases[0]["paired_vs_AGRMF"].is_null());
    let paired = &cases[1]["paired_vs_AGRMF"];
    assert_eq!(paired["n"], 3);
    let ci = paired["ci95"].as_array().unwrap();
    let mean = paired["mean_diff"].as_f64().unwrap();
    assert!(ci[0].as_f64().unwrap() <= mean && mean <= ci[1].as_f64().unwrap());
    let detail = cases[0]["episodes_detail"].as_array().unwrap();
    assert_eq!(detail.len(), 3);
    assert_eq!(detail[0]["seed"], 1);
    assert_eq!(detail[2]["seed"], 3);
    for key in [
        "iterations",
        "captured_all",
        "flexibility",
        "flexibility_retargets",
        "lower_bound",
        "trajectory_hash",
    ] {
        assert!(detail[0].get(key).is_some(), "missing {key}");
    }
    assert!(report["config"]["scenario"]["world"]["width"] == 30);
    std::fs::remove_dir_all(dir).ok();
}

fn assert_usage_error(args: &[&str], needle: &str) {
    let out = experiments(args);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(needle),
        "{args:?}: expected `{needle}` in: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    let dir = scratch("bad");
    let cases = [
        ("zero.toml", "[world]\nwidth = 0\n", "world.width"),
        (
            "crowded.toml",
            "[world]\nwidth = 4\nheight = 4\n[agents]\npursuers = 15\nevaders = 9\n",
            "agents.pursuers",
        ),
        (
            "difficulty.toml",
            "[agents]\ndifficulty_max = 5\n",
            "agents.difficulty_max",
        ),
        (
            "case.toml",
            "[organizer]\ncase = \"GREEDY\"\n",
            "organizer.case",
        ),
        (
            "policy.toml",
            "[evader]\npolicy = \"teleport\"\n",
            "evader.policy",
        ),
        ("sigma.toml", "[payoff]\nsigma = -2.0\n", "payoff.sigma"),
        ("typo.toml", "[world]\nwidht = 10\n", "world.widht"),
    ];
    for (file, text, field) in cases {
        let path = dir.join(file);
        std::fs::write(&path, text).unwrap();
        let err = experiments(&["run", "--scenario", path.to_str().unwrap()]);
        assert_eq!(err.status.code(), Some(2), "{file}");
        let stderr = String::from_utf8_lossy(&err.stderr);
        assert_eq!(
            stderr.trim().lines().count(),
            1,
            "{file}: one line expected: {stderr}"
        );
        assert!(stderr.contains(field), "{file}: {stderr}");
    }
    assert_usage_error(&["run", "--case", "FOO"], "unknown case");
    assert_usage_error(
        &["paper", "--evader-policy", "fly"],
        "unknown evader policy",
    );
    assert_usage_error(&["run", "--evader-policy", "fly"], "learning");
    let help = experiments(&["run", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("static or learning"));
    assert_usage_error(&["run", "--scenario", "/nonexistent/x.toml"], "cannot read");
    assert_usage_error(&["paper", "--runs", "0"], "--runs");
    std::fs::remove_dir_all(dir).ok();
}

/// A 2-point grid on the small scenario: the factorial axis and one explicit point.
fn sweep_grid(dir: &std::path::Path) -> PathBuf {
    let grid = dir.join("grid.toml");
    std::fs::write(
        &grid,
        "cases = [\"AGRMF\", \"SOFM+AGRMF\", \"AGR\"]\n[axes]\n\"organizer.life\" = [5]\n\
         [[points]]\n\"organizer.life\" = 20\n\"payoff.sigma\" = 3.0\n",
    )
    .unwrap();
    grid
}

#[test]
fn sweep_is_deterministic_and_writes_the_documented_json() {
    let dir = scratch("sweep");
    let grid = sweep_grid(&dir);
    let small = small();
    let run = |name: &str| {
        let json = dir.join(name).join("s.json");
        let out = experiments(&[
            "sweep",
            "--grid",
            grid.to_str().unwrap(),
            "--scenario",
            &small,
            "--runs",
            "2",
            "--seed",
            "4",
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let md = std::fs::read_to_string(json.with_extension("md")).unwrap();
        assert!(json.with_extension("png").exists());
        (std::fs::read_to_string(&json).unwrap(), md)
    };
    let (json_a, md_a) = run("a");
    let (json_b, md_b) = run("b");
    assert_eq!(json_a, json_b, "same grid and seed, different JSON");
    assert_eq!(md_a, md_b, "same grid and seed, different Markdown");

    let report: serde_json::Value = serde_json::from_str(&json_a).unwrap();
    assert_eq!(report["config"]["runs"], 2);
    assert_eq!(report["config"]["seed"], 4);
    assert_eq!(report["config"]["grid"], grid.to_str().unwrap());
    assert_eq!(
        report["config"]["cases"],
        serde_json::json!(["AGRMF", "SOFM+AGRMF", "AGR"])
    );
    let points = report["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    assert_eq!(points[0]["index"], 0);
    assert_eq!(points[0]["label"], "organizer.life=5");
    assert_eq!(points[1]["label"], "organizer.life=20, payoff.sigma=3.0");
    assert_eq!(points[1]["overrides"]["payoff.sigma"], 3.0);
    for p in points {
        // Only three cases ran: the paper's ordering of five cannot hold.
        assert_eq!(p["ordering_holds"], false);
        assert!(p["sofm_beats_agrmf"].is_boolean());
        let cases = p["cases"].as_array().unwrap();
        assert_eq!(cases.len(), 3);
        for c in cases {
            for key in [
                "case",
                "episodes",
                "captured_all",
                "mean_iterations",
                "std",
                "ci95",
                "mean_flexibility",
                "mean_flexibility_retargets",
                "paired_vs_AGRMF",
            ] {
                assert!(c.get(key).is_some(), "missing {key}");
            }
            assert_eq!(c["episodes"], 2);
        }
        assert!(cases[0]["paired_vs_AGRMF"].is_null());
        // Every seed is paired, so the mean paired difference is the difference of the means,
        // case minus AGRMF.
        let agrmf = cases[0]["mean_iterations"].as_f64().unwrap();
        for c in &cases[1..] {
            let d = &c["paired_vs_AGRMF"];
            assert_eq!(d["n"], 2);
            let want = c["mean_iterations"].as_f64().unwrap() - agrmf;
            assert!(
                (d["mean_diff"].as_f64().unwrap() - want).abs() < 1e-9,
                "{d}"
            );
        }
    }
    assert!(md_a.contains("| 1 | organizer.life=20, payoff.sigma=3.0 | SOFM+AGRMF |"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn sweep_rejects_bad_grids_and_outputs_before_running() {
    let dir = scratch("sweep-bad");
    let grid = sweep_grid(&dir);
    let json = dir.join("out").join("s.json");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[axes]\n\"organizer.life\" = [5, 10]\n[[points]]\n\"payoff.sigm\" = 1.0\n",
    )
    .unwrap();
    let out = experiments(&[
        "sweep",
        "--grid",
        bad.to_str().unwrap(),
        "--runs",
        "1",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("point 2") && err.contains("payoff.sigm"),
        "{err}"
    );
    assert!(!json.exists());

    // An output under a regular file can never be written: refused before any episode.
    let blocker = dir.join("file");
    std::fs::write(&blocker, "").unwrap();
    let unwritable = blocker.join("s.md");
    assert_usage_error(
        &[
            "sweep",
            "--grid",
            grid.to_str().unwrap(),
            "--runs",
            "1",
            "--json",
            json.to_str().unwrap(),
            "--markdown",
            unwritable.to_str().unwrap(),
        ],
        "cannot write",
    );
    assert!(
        !json.exists(),
        "nothing is written when an output is refused"
    );
    let grid = grid.to_str().unwrap();
    let json = json.to_str().unwrap();
    assert_usage_error(
        &["sweep", "--grid", grid, "--runs", "0", "--json", json],
        "--runs",
    );
    assert_usage_error(
        &[
            "sweep",
            "--grid",
            "/nonexistent/g.toml",
            "--runs",
            "1",
            "--json",
            json,
        ],
        "cannot read",
    );
    assert_usage_error(
        &[
            "sweep", "--grid", grid, "--runs", "1", "--json", json, "--plot", json,
        ],
        "different files",
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn grouping_draws_a_round_and_refuses_one_the_episode_never_held() {
    let dir = scratch("grouping");
    let png = dir.join("nested").join("g.png");
    let small = small();
    let out = experiments(&[
        "grouping",
        "--scenario",
        &small,
        "--round",
        "1",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).expect("the PNG is written");
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert!(String::from_utf8_lossy(&out.stdout).contains("round 1"));

    let past = dir.join("past.png");
    let err = experiments(&[
        "grouping",
        "--scenario",
        &small,
        "--round",
        "1000",
        "--out",
        past.to_str().unwrap(),
    ]);
    assert_eq!(err.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&err.stderr);
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "one line expected: {stderr}"
    );
    assert!(stderr.contains("--round 1000"), "{stderr}");
    assert!(!past.exists(), "no figure for a round that was never held");
    std::fs::remove_dir_all(dir).ok();
}

/// A fresh clone has no `out/`: the outputs' directories are made, and a path that cannot be
/// written fails before the first episode, not after the whole experiment.
#[test]
fn paper_and_run_make_output_directories_and_check_them_first() {
    let dir = scratch("outdirs");
    let small = small();
    let json = dir.join("a").join("b").join("paper.json");
    let plots = dir.join("a").join("plots");
    let out = experiments(&[
        "paper",
        "--scenario",
        &small,
        "--runs",
        "1",
        "--cases",
        "AGRMF",
        "--json",
        json.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(json.is_file());
    assert!(plots.join("capture_time_vs_paper.png").is_file());
    let result = dir.join("c").join("r.json");
    let trace = dir.join("c").join("t.jsonl");
    let out = experiments(&[
        "run",
        "--scenario",
        &small,
        "--result",
        result.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(result.is_file() && trace.is_file());
    // A directory where the file should go: refused up front, exit 2, one line, no table.
    let blocked = dir.join("a");
    let out = experiments(&[
        "paper",
        "--scenario",
        &small,
        "--runs",
        "1",
        "--json",
        blocked.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(out.stdout.is_empty(), "ran episodes before failing");
}

/// Bad flags get one line and exit status 2 like any other bad input (docs/EXPERIMENTS.md).
#[test]
fn bad_flags_are_one_line() {
    for (args, names) in [
        (&["paper", "--case", "FOO"][..], "--cases"),
        (&["run", "--seed", "-1"][..], "--seed"),
        (&["run", "--bogus"][..], "--bogus"),
        (&["sweep"][..], "--grid"),
    ] {
        let out = experiments(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("experiments: "), "{stderr}");
        assert!(stderr.contains(names), "{args:?}: {stderr}");
        assert!(!stderr.contains("For more information"), "{stderr}");
    }
    for args in [&["run", "--seed", "-1"][..], &["paper", "--seed", "x"][..]] {
        let out = experiments(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("a seed is a whole number from 0 to 18446744073709551615"),
            "{args:?}: {stderr}"
        );
    }
    // Help still prints in full and succeeds.
    let out = experiments(&["run", "--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).lines().count() > 3);
}

/// The README's commands as a new user runs them, on a fresh checkout, as root (issue 11):
/// none begins with `sudo` (a fresh machine of this project's kind has none), and its two
/// experiment commands, with one episode a case instead of 100 and `out/` in a scratch
/// directory that does not exist yet, write their JSON and their figures.
#[test]
fn readme_commands_run_as_given() {
    let readme = include_str!("../../README.md");
    let mut in_block = false;
    let mut commands = Vec::new();
    for line in readme.lines() {
        if line.starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if in_block {
            assert!(
                !line.trim_start().starts_with("sudo "),
                "README: `{line}` needs sudo"
            );
            if let Some(args) = line.strip_prefix("cargo run --release -p experiments -- paper ") {
                commands.push(args.to_string());
            }
        }
    }
    assert_eq!(commands.len(), 2, "the README's two experiment commands");
    let root = format!("{}/..", env!("CARGO_MANIFEST_DIR"));
    let out = scratch("readme").join("fresh").join("out");
    assert!(!out.exists());
    for args in commands {
        let args = args
            .replace("--runs 100", "--runs 1")
            .replace("out/", &format!("{}/", out.display()));
        let words: Vec<&str> = std::iter::once("paper")
            .chain(args.split_whitespace())
            .collect();
        let run = Command::new(env!("CARGO_BIN_EXE_experiments"))
            .args(&words)
            .current_dir(&root)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{words:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let json = words[words.iter().position(|w| *w == "--json").unwrap() + 1];
        let plots = words[words.iter().position(|w| *w == "--plots").unwrap() + 1];
        assert!(std::path::Path::new(json).is_file(), "{json}");
        for figure in ["capture_time_vs_paper.png", "fig5_capture_time.png"] {
            assert!(
                std::path::Path::new(plots).join(figure).is_file(),
                "{plots}/{figure}"
            );
        }
    }
    std::fs::remove_dir_all(out.parent().unwrap()).ok();
}
