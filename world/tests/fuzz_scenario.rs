//! Fuzzing the scenario parser (docs/RELIABILITY.md): the shipped scenario files mutated —
//! every key of the scenario set to values of the wrong type, out of range, at the ends of the
//! integer types, NaN and infinities, cells of the wrong length; lines deleted, doubled,
//! swapped, cut; random characters inserted — and fed to `Scenario::from_toml`. No text may
//! panic; a refusal is one line naming a key; an accepted scenario validates, survives its own
//! TOML round trip and, on grids small enough to build fast, places its agents on distinct
//! free cells.
//!
//! Texts: 20 000 by default (under 2 s); `PURSUIT_FUZZ_INPUTS=1000000` for the full run of
//! docs/RELIABILITY.md. A failure names its case seed; keep it in
//! `tests/fuzz_scenario_regressions.txt` once fixed (replayed first in every run), as the
//! texts of issue 11 are kept in `KEPT`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use world::{Scenario, WorldMachine};

const BASES: &[&str] = &[
    include_str!("../../scenarios/paper.toml"),
    include_str!("../../scenarios/small.toml"),
    include_str!("../../scenarios/paper-faithful.toml"),
    include_str!("../../scenarios/paper-faithful-closest.toml"),
    include_str!("../../scenarios/paper-engineered.toml"),
    include_str!("../../scenarios/small-faithful.toml"),
    "",
];

const VALUES: &[&str] = &[
    "0",
    "1",
    "2",
    "-1",
    "3",
    "4",
    "5",
    "30",
    "4096",
    "4097",
    "65536",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "-9223372036854775809",
    "0.0",
    "-0.0",
    "1e-170",
    "1e-310",
    "0.01",
    "0.009",
    "0.5",
    "1.0",
    "1e4",
    "10000.5",
    "1e300",
    "1.7976931348623157e308",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "true",
    "false",
    "\"\"",
    "\"x\"",
    "\"SOFM+AGRMF\"",
    "\"AGR\"",
    "\"static\"",
    "\"learning\"",
    "\"clustered\"",
    "\"bottleneck\"",
    "\"whole\"",
    "\"hold\"",
    "\"pursuers_first\"",
    "\"after_each_phase\"",
    "[]",
    "[1, 2]",
    "[[1, 2]]",
    "[[1, 2, 3, 4, 5]]",
    "[[1]]",
    "[[-1, 0]]",
    "[[0, 0], [0, 0]]",
    "[[0, 0, 99], [5, 5, \"x\"]]",
    "[[2147483647, 0]]",
    "[2, 3, 4]",
    "[0, 5]",
    "{}",
    "{ x = 1 }",
    "1979-05-27",
    "'''x'''",
    "0x10",
    "1_000",
];

/// Texts that once went wrong (issue 11): each is checked before the generated ones.
const KEPT: &[&str] = &[
    "[organizer.sofm]\nrows = 65536\ncols = 65536",
    "[organizer.sofm]\nrows = 4294967295\ncols = 4294967295",
    "[payoff]\nsigma = 1e-170",
    "[payoff]\nsigma = 1e300",
    "[evader.learning]\nsigma = 1e300",
    "[world]\nobstacles = [[1,2,3,4,5]]",
    "[agents]\npursuers = 2\npursuer_cells = [[0,0,99],[5,5,\"x\"]]",
    "name = \"x\"\n[organizer]\ncase = SOFM",
    "[world]\nwidth = 9223372036854775808",
    "seed = 6\n[agents]\nevader_cells = [[10, 10], [20, 20], [30, 30], [40, 40], [50, 50], \
     [60, 60], [70, 70], [80, 80], [90, 90]]",
];

/// Every `(section, key)` of a scenario, from the default's TOML, so that a key added to the
/// scenario is fuzzed too.
fn keys() -> Vec<(String, String)> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut Vec<(String, String)>) {
        for (k, v) in table {
            match v {
                toml::Value::Table(t) => {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&p, t, out);
                }
                _ => out.push((prefix.to_string(), k.clone())),
            }
        }
    }
    let table: toml::Table = toml::from_str(&Scenario::default().to_toml()).unwrap();
    let mut out = Vec::new();
    walk("", &table, &mut out);
    // Keys that default to none, and a few that are no key at all.
    for (s, k) in [
        ("agents", "evader_difficulties"),
        ("agents", "pursuer_cells"),
        ("agents", "evader_cells"),
        ("world", "widht"),
        ("", "unknown"),
        ("organizer.sofm", "size"),
    ] {
        out.push((s.to_string(), k.to_string()));
    }
    out
}

fn value(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..10) {
        0 => rng.random_range(-5i64..5000).to_string(),
        1 => format!(
            "{:e}",
            rng.random::<f64>() * 10f64.powi(rng.random_range(-320..310))
        ),
        2 => {
            let n = rng.random_range(0..12);
            let cells: Vec<String> = (0..n)
                .map(|_| {
                    format!(
                        "[{}, {}]",
                        rng.random_range(-2..40),
                        rng.random_range(-2..40)
                    )
                })
                .collect();
            format!("[{}]", cells.join(", "))
        }
        3 => {
            let n = rng.random_range(0..12);
            let ds: Vec<String> = (0..n).map(|_| rng.random_range(0..6).to_string()).collect();
            format!("[{}]", ds.join(", "))
        }
        _ => VALUES[rng.random_range(0..VALUES.len())].to_string(),
    }
}

/// Sets `key = value` in `section` of `text`: after the section's header, or in a new section
/// at the end.
fn assign(text: &str, section: &str, key: &str, value: &str) -> String {
    let header = format!("[{section}]");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    if section.is_empty() {
        lines.insert(0, format!("{key} = {value}"));
    } else if let Some(at) = lines.iter().position(|l| l.trim() == header) {
        lines.insert(at + 1, format!("{key} = {value}"));
    } else {
        lines.push(header);
        lines.push(format!("{key} = {value}"));
    }
    lines.join("\n")
}

const NOISE: &[char] = &[
    '[',
    ']',
    '=',
    '"',
    '\'',
    '\n',
    '#',
    ',',
    '.',
    '{',
    '}',
    '-',
    '+',
    'e',
    '0',
    '9',
    ' ',
    '\t',
    '\\',
    'é',
    '\u{0}',
    '\u{7f}',
    '\u{feff}',
    '\u{1F600}',
];

fn mutate(rng: &mut ChaCha8Rng, text: String, keys: &[(String, String)]) -> String {
    let mut text = text;
    for _ in 0..rng.random_range(1..=4) {
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        match rng.random_range(0..12) {
            0..=5 => {
                let (s, k) = &keys[rng.random_range(0..keys.len())];
                text = assign(&text, s, k, &value(rng));
                continue;
            }
            6 if !lines.is_empty() => {
                lines.remove(rng.random_range(0..lines.len()));
            }
            7 if !lines.is_empty() => {
                let l = lines[rng.random_range(0..lines.len())].clone();
                lines.insert(rng.random_range(0..=lines.len()), l);
            }
            8 if lines.len() > 1 => {
                let (a, b) = (
                    rng.random_range(0..lines.len()),
                    rng.random_range(0..lines.len()),
                );
                lines.swap(a, b);
            }
            9 => {
                let chars: Vec<char> = text.chars().collect();
                return chars[..rng.random_range(0..=chars.len())].iter().collect();
            }
            _ => {
                let mut chars: Vec<char> = text.chars().collect();
                for _ in 0..rng.random_range(1..=3) {
                    let at = rng.random_range(0..=chars.len());
                    chars.insert(at, NOISE[rng.random_range(0..NOISE.len())]);
                }
                text = chars.into_iter().collect();
                continue;
            }
        }
        text = lines.join("\n");
    }
    text
}

/// What must hold for any text.
fn check(text: &str) -> bool {
    match Scenario::from_toml(text) {
        Err(e) => {
            let line = e.to_string();
            assert!(
                !e.field.is_empty() && !e.message.is_empty(),
                "{text:?}: {line}"
            );
            assert!(!line.contains('\n'), "{text:?}: two lines: {line}");
            false
        }
        Ok(s) => {
            s.validate().expect("an accepted scenario validates");
            // What issue 11's inputs broke: eq. 4's 2σ² (NaN maps), the window margin, the
            // SOFM lattice's size.
            for sigma in [s.payoff.sigma, s.evader.learning.sigma] {
                let two_s2 = 2.0 * sigma * sigma;
                assert!(two_s2.is_normal() && two_s2 > 0.0, "{text:?}: σ = {sigma}");
            }
            assert!(
                (3.0 * s.payoff.sigma).ceil() < f64::from(u32::MAX),
                "{text:?}"
            );
            let lattice = u64::from(s.organizer.sofm.rows) * u64::from(s.organizer.sofm.cols);
            assert!((1..=1024).contains(&lattice), "{text:?}: lattice {lattice}");
            let again = Scenario::from_toml(&s.to_toml()).expect("its own TOML parses");
            assert_eq!(again, s, "{text:?}: the TOML round trip changed it");
            let cells = u64::from(s.world.width) * u64::from(s.world.height);
            if cells <= 40_000 && s.agents.pursuers + s.agents.evaders <= 500 {
                let w = WorldMachine::new(&s);
                let mut taken: Vec<_> = w.pursuers().to_vec();
                taken.extend(w.evaders().iter().map(|e| e.cell));
                for c in &taken {
                    assert!(w.grid().is_free(*c), "{text:?}: an agent starts on {c:?}");
                }
                let n = taken.len();
                taken.sort_by_key(|c| (c.x, c.y));
                taken.dedup();
                assert_eq!(taken.len(), n, "{text:?}: two agents start on one cell");
            }
            true
        }
    }
}

#[test]
fn the_scenario_parser_survives_any_text() {
    let wanted: u64 = std::env::var("PURSUIT_FUZZ_INPUTS")
        .ok()
        .map(|v| v.trim().parse().expect("PURSUIT_FUZZ_INPUTS is a count"))
        .unwrap_or(20_000);
    let base: u64 = std::env::var("PURSUIT_FUZZ_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0x5eed_f022);
    let kept: Vec<u64> = include_str!("fuzz_scenario_regressions.txt")
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .map(|l| l.parse().expect("a case seed"))
        .collect();
    for text in KEPT {
        check(text);
    }
    let keys = keys();
    let started = std::time::Instant::now();
    let (mut done, mut accepted) = (0u64, 0u64);
    let per_case = 100;
    let seeds = kept.into_iter().chain((0..).map(|i| base.wrapping_add(i)));
    for seed in seeds {
        if done >= wanted {
            break;
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut ok = 0;
            for _ in 0..per_case {
                let text = BASES[rng.random_range(0..BASES.len())].to_string();
                let text = mutate(&mut rng, text, &keys);
                ok += u64::from(check(&text));
            }
            ok
        }));
        match outcome {
            Ok(ok) => accepted += ok,
            Err(_) => panic!(
                "the scenario parser panicked on case seed {seed}; replay it with \
                 PURSUIT_FUZZ_SEED={seed} PURSUIT_FUZZ_INPUTS=1 and keep it in \
                 tests/fuzz_scenario_regressions.txt"
            ),
        }
        done += per_case;
    }
    eprintln!(
        "scenario: {done} texts, {accepted} accepted, {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(
        accepted > done / 50,
        "the mutations are accepted too rarely"
    );
    assert!(accepted < done, "nothing was refused");
}
