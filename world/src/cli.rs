//! What every binary's command line shares, the in-process runner's and the nodes' alike: the
//! seed flag's parser, clap's errors in one line, and the exit status of a stalled start.
//! Kept here, beside `Scenario::resolve`, so that `experiments` and the node binaries word a
//! bad command line the same way.

/// The exit status of a node process whose start stalled (EX_TEMPFAIL, "try again"):
/// `ros_node::startup` ends such a process with it, and the launchers (`bench_nodes`, and
/// `run_scenario.sh`, which spells the number) start a process that ended so again.
pub const EXIT_STALLED: i32 = 75;

/// A seed as given on a command line: a whole number from 0 to 2⁶⁴ − 1, so that `--seed -1`
/// is refused as a seed.
pub fn parse_seed(text: &str) -> Result<u64, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("a seed is a whole number from 0 to {}", u64::MAX))
}

/// clap's rendered error (`clap::Error::render`) as one line: the error without its `error: `
/// prefix, then what it lists (e.g. the missing arguments) up to the usage block, then clap's
/// tip in parentheses. Its closing "For more information, try '--help'." is left out; the
/// caller says where to look.
pub fn clap_error_line(rendered: &str) -> String {
    let lines: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    let body: Vec<&str> = lines
        .iter()
        .copied()
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("tip: "))
        .collect();
    let first = body.first().copied().unwrap_or("bad command line");
    let mut message = first.strip_prefix("error: ").unwrap_or(first).to_string();
    if body.len() > 1 {
        message.push(' ');
        message.push_str(&body[1..].join(", "));
    }
    if let Some(tip) = lines.iter().find_map(|l| l.strip_prefix("tip: ")) {
        message.push_str(&format!(" ({tip})"));
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_whole_numbers_of_64_bits() {
        assert_eq!(parse_seed("7"), Ok(7));
        assert_eq!(parse_seed("18446744073709551615"), Ok(u64::MAX));
        for bad in ["-1", "18446744073709551616", "1.5", "x", ""] {
            let e = parse_seed(bad).unwrap_err();
            assert!(e.contains("a seed is a whole number"), "{bad}: {e}");
        }
    }

    #[test]
    fn clap_errors_become_one_line() {
        let rendered = "error: the following required arguments were not provided:\n  \
                        --grid <GRID>\n  --runs <RUNS>\n\nUsage: experiments sweep --grid \
                        <GRID>\n\nFor more information, try '--help'.\n";
        assert_eq!(
            clap_error_line(rendered),
            "the following required arguments were not provided: --grid <GRID>, --runs <RUNS>"
        );
        let rendered = "error: invalid value '-1' for '--seed <SEED>': a seed is a whole \
                        number\n\nFor more information, try '--help'.\n";
        assert_eq!(
            clap_error_line(rendered),
            "invalid value '-1' for '--seed <SEED>': a seed is a whole number"
        );
        let rendered = "error: unexpected argument '--case' found\n\n  tip: a similar argument \
                        exists: '--cases'\n\nUsage: experiments paper\n";
        assert_eq!(
            clap_error_line(rendered),
            "unexpected argument '--case' found (a similar argument exists: '--cases')"
        );
    }
}
