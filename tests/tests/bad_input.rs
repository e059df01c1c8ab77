//! The node binaries on the bad inputs of issue 11, as a new user would give them: each ends
//! with exit status 2 and one line on stderr naming the flag or the scenario key (and the line
//! and column of a TOML syntax error), before it makes any DDS participant. Run inside a
//! private namespace all the same, in case one of them did not refuse its input.

mod common;

use common::Fleet;
use std::time::Duration;

/// (file name, text, what the one line must say)
const SCENARIOS: &[(&str, &str, &str)] = &[
    ("sigma.toml", "[payoff]\nsigma = 1e-170\n", "`payoff.sigma`"),
    ("wide.toml", "[payoff]\nsigma = 1e300\n", "`payoff.sigma`"),
    (
        "lattice.toml",
        "[organizer.sofm]\nrows = 65536\ncols = 65536\n",
        "`organizer.sofm.rows`",
    ),
    (
        "cells.toml",
        "[world]\nobstacles = [[1, 2, 3, 4, 5]]\n",
        "`world.obstacles`",
    ),
    (
        "syntax.toml",
        "name = \"x\"\n[organizer]\ncase = SOFM\n",
        "`organizer.case`: invalid string expected `\"`, `'` (line 3, column 8)",
    ),
    (
        "big.toml",
        "[world]\nwidth = 9223372036854775808\n",
        "`world.width`: number too large to fit in target type (line 2, column 9)",
    ),
];

const FLAGS: &[(&[&str], &str)] = &[
    (
        &["--seed", "-1"],
        "a seed is a whole number from 0 to 18446744073709551615",
    ),
    (&["--case", "FOO"], "unknown case `FOO`"),
    (&["--bogus"], "--bogus"),
    (&["--seed"], "--seed"),
    (&["--deadline-ms", "-5"], "--deadline-ms"),
];

#[test]
fn node_binaries_refuse_bad_input_in_one_line() {
    if std::env::var("PURSUIT_SKIP_ROS_TESTS").is_ok_and(|v| v == "1") {
        eprintln!("note: bad_input skipped (PURSUIT_SKIP_ROS_TESTS=1)");
        return;
    }
    let mut fleet = Fleet::new("bad-input");
    let mut cases: Vec<(Vec<String>, &str)> = Vec::new();
    for (file, text, needle) in SCENARIOS {
        let path = fleet.path(file);
        std::fs::write(&path, text).unwrap();
        cases.push((
            vec!["--scenario".into(), path.display().to_string()],
            needle,
        ));
    }
    for (flags, needle) in FLAGS {
        cases.push((flags.iter().map(|f| f.to_string()).collect(), needle));
    }
    let mut started = Vec::new();
    for bin in [
        "world",
        "organizer",
        "pursuer",
        "evader",
        "visualizer",
        "recorder",
    ] {
        for (i, (flags, needle)) in cases.iter().enumerate() {
            let mut args: Vec<String> = Vec::new();
            if matches!(bin, "pursuer" | "evader") {
                args.extend(["--id".to_string(), "0".to_string()]);
            }
            if bin == "recorder" {
                let bag = fleet.path(&format!("bag-{i}"));
                args.extend(["--output".to_string(), bag.display().to_string()]);
            }
            args.extend(flags.iter().cloned());
            let name = format!("{bin}-{i}");
            fleet.node(&name, bin, &args);
            started.push((name, args, *needle));
        }
    }
    for (name, args, needle) in started {
        let status = fleet.wait(&name, Duration::from_secs(20));
        let log = fleet.log(&name);
        assert_eq!(status.code(), Some(2), "{name} {args:?}: {log}");
        assert_eq!(log.trim().lines().count(), 1, "{name} {args:?}: {log}");
        assert!(
            log.contains(needle),
            "{name} {args:?}: `{needle}` not in {log}"
        );
    }
}

/// The launcher's own options: refused before anything is built or started, exit 2, one line.
#[test]
fn the_launcher_refuses_bad_options_in_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (&["--hosts", "4"], "--hosts must be 1, 2 or 3"),
        (&["--link-loss", "0.1"], "--link-loss needs --hosts"),
        (&["--hosts", "3", "--link-loss", "2"], "--link-loss must be"),
        (
            &["--hosts", "2", "--layout", "all-in-one"],
            "cannot span --hosts 2",
        ),
        (&["--layout", "pods"], "--layout must be"),
        (&["--episodes", "0"], "--episodes must be"),
        (&["--bogus"], "unknown option --bogus"),
    ];
    let script = system_tests::repo_root().join("launch_scripts/run_scenario.sh");
    for (args, needle) in cases {
        let out = std::process::Command::new("bash")
            .arg(&script)
            .args(*args)
            .stdin(std::process::Stdio::null())
            .output()
            .expect("run run_scenario.sh");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    }
}
