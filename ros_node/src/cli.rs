//! What the four binaries share on the command line: the split of `--ros-args` from their own
//! flags, the flags every node has, one-line errors with exit status 2 for bad input, and the
//! exit statuses themselves.

use crate::params::Overrides;
use crate::ros_args::{split_ros_args, RosArgs};
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Exit status for bad flags, a bad scenario or bad ROS arguments.
pub const EXIT_USAGE: u8 = 2;
/// Exit status for a run that could not complete (peers missing, DDS failure).
pub const EXIT_FAILURE: u8 = 1;

/// Default per-tick deadline: long enough to cover a coalition round of the paper's setup.
pub const DEFAULT_DEADLINE_MS: u64 = 2000;
/// Default wait for the peers (world: every node's hello; agents: the first state).
pub const DEFAULT_JOIN_TIMEOUT_S: f64 = 60.0;

/// How a binary ends when it does not end normally.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exit {
    pub code: u8,
    /// One line, printed after the binary's name; empty prints nothing.
    pub message: String,
}

impl Exit {
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_USAGE,
            message: message.into(),
        }
    }

    pub fn failure(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_FAILURE,
            message: message.into(),
        }
    }

    /// An exit that has already said what it had to (help text, a signal).
    pub fn quiet(code: u8) -> Self {
        Self {
            code,
            message: String::new(),
        }
    }
}

/// Prints the error, if any, as `bin: message` and turns the result into the exit status.
pub fn finish(bin: &str, result: Result<(), Exit>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if !e.message.is_empty() {
                eprintln!("{bin}: {}", e.message.replace('\n', " "));
            }
            ExitCode::from(e.code)
        }
    }
}

/// Parses the process's command line: ROS arguments out, then the binary's own flags.
pub fn parse_command_line<T: clap::Parser>() -> Result<(T, RosArgs), Exit> {
    parse_from(std::env::args_os())
}

/// As [`parse_command_line`], for a given argument list (program name first).
pub fn parse_from<T: clap::Parser>(
    args: impl IntoIterator<Item = OsString>,
) -> Result<(T, RosArgs), Exit> {
    let (own, ros) = split_ros_args(args).map_err(|e| Exit::usage(e.to_string()))?;
    // Every flag takes a negative number as its value, so that `--seed -1` is refused as a
    // seed instead of as an unknown argument `-1`.
    let parsed = T::command()
        .mut_args(|a| a.allow_negative_numbers(true))
        .try_get_matches_from(own)
        .and_then(|m| T::from_arg_matches(&m));
    match parsed {
        Ok(t) => Ok((t, ros)),
        Err(e) => {
            use clap::error::ErrorKind;
            match e.kind() {
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    let _ = e.print();
                    Err(Exit::quiet(0))
                }
                _ => Err(Exit::usage(clap_one_line(&e))),
            }
        }
    }
}

/// clap's error in one line (`world::cli::clap_error_line`), plus where to look for more.
fn clap_one_line(e: &clap::Error) -> String {
    format!(
        "{} (see --help)",
        world::cli::clap_error_line(&e.render().to_string())
    )
}

/// The flags every node binary has.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CommonArgs {
    /// Scenario file (TOML). Default: the paper's setup (scenarios/paper.toml, built in).
    /// Parameter `scenario`.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Overrides the scenario's case: AGR, AGRMF, SOFM+AGRMF, KMEANS+AGRMF or DBSCAN+AGRMF.
    /// Parameter `case`.
    #[arg(long, value_name = "NAME")]
    pub case: Option<String>,
    /// Overrides the scenario's seed. Parameter `seed`.
    #[arg(long, value_name = "N", value_parser = world::cli::parse_seed)]
    pub seed: Option<u64>,
    /// Episodes per case, on seeds S, S+1, ... from the scenario's seed S [default: 1]: the
    /// paper's experiment on one set of running nodes, which every node must be given alike.
    /// Parameter `episodes`.
    #[arg(long, value_name = "N")]
    pub episodes: Option<u64>,
    /// The cases to run in turn, comma-separated (e.g. AGRMF,SOFM+AGRMF) [default: the
    /// scenario's case]. Parameter `cases`.
    #[arg(long, value_name = "LIST")]
    pub cases: Option<String>,
    /// Per-tick deadline in ms [default: 2000]. The world steps without the moves still missing
    /// after it; the other nodes give up when the world has been silent for ten deadlines.
    /// Parameter `deadline_ms`.
    #[arg(long, value_name = "MS")]
    pub deadline_ms: Option<u64>,
    /// How long to wait for the peers at the start, in seconds [default: 60]. The world waits
    /// for every node's hello, the other nodes for the world's first state.
    /// Parameter `join_timeout_s`.
    #[arg(long, value_name = "S")]
    pub join_timeout_s: Option<f64>,
    /// Overrides the scenario's `organizer.failover_after_ms`: with MS > 0 an organizer stands
    /// by beside each pursuer, and a pursuer takes the organizer's role after the organizer has
    /// been silent MS ms while a round is due; 0 turns failover off. Every node of the run must
    /// be given the same (docs/RELIABILITY.md). Parameter `failover_after_ms`.
    #[arg(long, value_name = "MS")]
    pub failover_after_ms: Option<u64>,
    /// Write timestamps of this node's protocol events here (JSON lines) when it ends, for the
    /// node-system benchmark. Parameter `stats`.
    #[arg(long, value_name = "FILE")]
    pub stats: Option<PathBuf>,
}

/// [`CommonArgs`] with parameters and defaults applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Common {
    pub scenario: Option<PathBuf>,
    pub case: Option<String>,
    pub seed: Option<u64>,
    /// Episodes per case (at least 1).
    pub episodes: u64,
    /// The cases in turn, as given; `None`: the scenario's.
    pub cases: Option<String>,
    pub deadline: Duration,
    pub join_timeout: Duration,
    /// The organizer failover deadline over the scenario's, as given.
    pub failover_after_ms: Option<u64>,
    pub stats: Option<PathBuf>,
}

impl CommonArgs {
    /// Flags win over parameters, parameters over defaults.
    pub fn resolve(&self, params: &Overrides) -> Result<Common, Exit> {
        let p = |e: crate::params::ParamError| Exit::usage(e.to_string());
        let scenario = match &self.scenario {
            Some(s) => Some(s.clone()),
            None => params
                .string("scenario")
                .map_err(p)?
                .filter(|s| !s.is_empty() && s != BUILTIN_SCENARIO)
                .map(PathBuf::from),
        };
        let case = match &self.case {
            Some(c) => Some(c.clone()),
            None => params.string("case").map_err(p)?,
        };
        let seed = match self.seed {
            Some(s) => Some(s),
            None => params.unsigned("seed").map_err(p)?,
        };
        let episodes = match self.episodes {
            Some(n) => n,
            None => params.unsigned("episodes").map_err(p)?.unwrap_or(1),
        };
        if episodes == 0 {
            return Err(Exit::usage("--episodes must be at least 1"));
        }
        let cases = match &self.cases {
            Some(c) => Some(c.clone()),
            None => params.string("cases").map_err(p)?.filter(|c| !c.is_empty()),
        };
        let deadline_ms = match self.deadline_ms {
            Some(d) => d,
            None => params
                .unsigned("deadline_ms")
                .map_err(p)?
                .unwrap_or(DEFAULT_DEADLINE_MS),
        };
        if deadline_ms == 0 {
            return Err(Exit::usage("--deadline-ms must be at least 1"));
        }
        let join = match self.join_timeout_s {
            Some(j) => j,
            None => params
                .number("join_timeout_s")
                .map_err(p)?
                .unwrap_or(DEFAULT_JOIN_TIMEOUT_S),
        };
        if !(join.is_finite() && join > 0.0 && join <= 86_400.0) {
            return Err(Exit::usage(format!(
                "--join-timeout-s must be in (0, 86400] (got {join})"
            )));
        }
        let failover_after_ms = match self.failover_after_ms {
            Some(ms) => Some(ms),
            None => params.unsigned("failover_after_ms").map_err(p)?,
        };
        let stats = match &self.stats {
            Some(s) => Some(s.clone()),
            None => params
                .string("stats")
                .map_err(p)?
                .filter(|s| !s.is_empty())
                .map(PathBuf::from),
        };
        Ok(Common {
            scenario,
            case,
            seed,
            episodes,
            cases,
            deadline: Duration::from_millis(deadline_ms),
            join_timeout: Duration::from_secs_f64(join),
            failover_after_ms,
            stats,
        })
    }
}

/// The `scenario` parameter's value when the built-in paper scenario is used.
pub const BUILTIN_SCENARIO: &str = "builtin:paper";

impl Common {
    /// The scenario the flags and parameters name (the paper's when none), a bad one as a
    /// one-line usage error.
    pub fn load_scenario(&self) -> Result<world::Scenario, Exit> {
        let mut s =
            world::Scenario::resolve(self.scenario.as_deref(), self.case.as_deref(), self.seed)
                .map_err(Exit::usage)?;
        if let Some(ms) = self.failover_after_ms {
            s.organizer.failover_after_ms = ms;
            s.validate()
                .map_err(|e| Exit::usage(format!("--failover-after-ms: {e}")))?;
        }
        Ok(s)
    }

    /// The run's episodes: the scenario's, or `--episodes` seeds of each of `--cases` in turn.
    /// Every node computes the same plan from the same flags.
    pub fn load_plan(&self) -> Result<world::plan::RunPlan, Exit> {
        let scenario = self.load_scenario()?;
        let cases = match &self.cases {
            None => vec![scenario.organizer.case],
            Some(list) => list
                .split(',')
                .map(|c| c.trim().parse::<world::Case>())
                .collect::<Result<Vec<_>, String>>()
                .map_err(|e| Exit::usage(format!("--cases: {e}")))?,
        };
        world::plan::RunPlan::new(scenario, cases, self.episodes).ok_or_else(|| {
            Exit::usage("--cases and --episodes: a run has 1 to 4294967295 episodes")
        })
    }

    /// The deadline and join timeout the drivers run with.
    pub fn timeouts(&self) -> world::driver::Timeouts {
        world::driver::Timeouts {
            deadline: self.deadline,
            join_timeout: self.join_timeout,
        }
    }

    /// The `scenario` parameter as declared.
    pub fn scenario_param(&self) -> String {
        self.scenario
            .as_ref()
            .map_or(BUILTIN_SCENARIO.to_string(), |p| p.display().to_string())
    }

    /// The `stats` parameter as declared (empty when off).
    pub fn stats_param(&self) -> String {
        self.stats
            .as_ref()
            .map_or(String::new(), |p| p.display().to_string())
    }
}

/// The id of a pursuer or evader node: `--id`, else `-p agent_id:=N`. It is needed before
/// anything else, since it is part of the node's name.
pub fn agent_id(flag: Option<u32>, ros: &RosArgs, role: &str) -> Result<u32, Exit> {
    if let Some(id) = flag {
        return Ok(id);
    }
    let from_param = ros
        .params
        .iter()
        .rev()
        .find(|p| p.node.is_none() && p.name == "agent_id");
    match from_param {
        Some(p) => p.value.trim().parse().map_err(|_| {
            Exit::usage(format!(
                "parameter `agent_id` must be a non-negative integer (got `{}`)",
                p.value
            ))
        }),
        None => Err(Exit::usage(format!(
            "missing --id: which {role} is this node? (or --ros-args -p agent_id:=N)"
        ))),
    }
}

/// The ids a pursuer or evader process hosts: `--ids LIST` (`0-32`, `0,3,5-7`), else the one of
/// [`agent_id`]. Ascending, without repeats.
pub fn agent_ids(
    id: Option<u32>,
    ids: Option<&str>,
    ros: &RosArgs,
    role: &str,
) -> Result<Vec<u32>, Exit> {
    match (id, ids) {
        (Some(_), Some(_)) => Err(Exit::usage("give --id or --ids, not both")),
        (_, Some(list)) => parse_ids(list).map_err(|why| {
            Exit::usage(format!(
                "--ids `{list}`: {why} (e.g. --ids 0-32 or --ids 0,3,5-7)"
            ))
        }),
        (id, None) => agent_id(id, ros, role).map(|id| vec![id]),
    }
}

/// `0-3,7` as [0, 1, 2, 3, 7].
pub fn parse_ids(list: &str) -> Result<Vec<u32>, String> {
    let mut out = std::collections::BTreeSet::new();
    for part in list.split(',') {
        let part = part.trim();
        let num = |s: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| format!("`{s}` is not an id"))
        };
        let (from, to) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => (num(part)?, num(part)?),
        };
        if from > to {
            return Err(format!("`{part}` is an empty range"));
        }
        if to - from >= 100_000 {
            return Err(format!("`{part}` is too many agents for one process"));
        }
        for i in from..=to {
            if !out.insert(i) {
                return Err(format!("id {i} is listed twice"));
            }
        }
    }
    Ok(out.into_iter().collect())
}

/// A small runtime: the nodes' work is one event loop, and RustDDS has its own threads.
pub fn runtime() -> Result<tokio::runtime::Runtime, Exit> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| Exit::failure(format!("cannot start the async runtime: {e}")))
}

/// Resolves when the process is asked to stop; the value is the conventional exit status
/// (130 for SIGINT, 143 for SIGTERM).
pub async fn terminated() -> u8 {
    use tokio::signal::unix::{signal, SignalKind};
    let (Ok(mut int), Ok(mut term)) = (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) else {
        return std::future::pending().await;
    };
    tokio::select! {
        _ = int.recv() => 130,
        _ = term.recv() => 143,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    #[command(name = "demo")]
    struct Demo {
        #[command(flatten)]
        common: CommonArgs,
        #[arg(long)]
        id: Option<u32>,
    }

    fn argv(args: &[&str]) -> Vec<OsString> {
        std::iter::once("demo")
            .chain(args.iter().copied())
            .map(OsString::from)
            .collect()
    }

    #[test]
    fn own_flags_and_ros_args_are_separated() {
        let (d, ros) = parse_from::<Demo>(argv(&[
            "--id",
            "3",
            "--ros-args",
            "-r",
            "__ns:=/x",
            "-p",
            "seed:=9",
            "--",
            "--seed",
            "4",
        ]))
        .unwrap();
        assert_eq!(d.id, Some(3));
        assert_eq!(d.common.seed, Some(4));
        assert_eq!(ros.params.len(), 1);
        assert_eq!(ros.for_node("demo").namespace, "/x");
    }

    #[test]
    fn bad_flags_are_one_line_usage_errors() {
        let e = parse_from::<Demo>(argv(&["--bogus"])).unwrap_err();
        assert_eq!(e.code, EXIT_USAGE);
        assert!(!e.message.contains('\n'));
        assert!(e.message.contains("--bogus"), "{}", e.message);
        let e = parse_from::<Demo>(argv(&["--ros-args", "-r", "nonsense"])).unwrap_err();
        assert_eq!(e.code, EXIT_USAGE);
        assert!(e.message.contains("nonsense"), "{}", e.message);
    }

    /// What every node binary prints for the bad flags of issue 11 (they all parse here).
    #[test]
    fn a_negative_seed_is_refused_as_a_seed_in_one_line() {
        for (args, needle) in [
            (&["--seed", "-1"][..], "a seed is a whole number"),
            (
                &["--seed", "18446744073709551616"][..],
                "a seed is a whole number",
            ),
            (&["--deadline-ms", "-5"][..], "--deadline-ms"),
            (&["--id", "-1"][..], "--id"),
            (&["--seed"][..], "--seed"),
        ] {
            let e = parse_from::<Demo>(argv(args)).unwrap_err();
            assert_eq!(e.code, EXIT_USAGE, "{args:?}");
            assert!(!e.message.contains('\n'), "{args:?}: {}", e.message);
            assert!(e.message.contains(needle), "{args:?}: {}", e.message);
            assert!(!e.message.contains("unexpected argument"), "{}", e.message);
            assert!(!e.message.contains("For more information"), "{}", e.message);
        }
        let (d, _) = parse_from::<Demo>(argv(&["--seed", "18446744073709551615"])).unwrap();
        assert_eq!(d.common.seed, Some(u64::MAX));
    }

    #[test]
    fn flags_win_over_parameters_and_defaults_fill_in() {
        let mut o = Overrides::default();
        o.insert("seed", ros2_client::ParameterValue::Integer(5));
        o.insert("deadline_ms", ros2_client::ParameterValue::Integer(300));
        o.insert(
            "scenario",
            ros2_client::ParameterValue::String("s.toml".into()),
        );
        let c = CommonArgs {
            seed: Some(7),
            ..Default::default()
        }
        .resolve(&o)
        .unwrap();
        assert_eq!(c.seed, Some(7));
        assert_eq!(c.deadline, Duration::from_millis(300));
        assert_eq!(c.join_timeout, Duration::from_secs(60));
        assert_eq!(c.scenario, Some(PathBuf::from("s.toml")));
        assert_eq!(c.scenario_param(), "s.toml");
    }

    #[test]
    fn id_lists() {
        assert_eq!(parse_ids("0-3,7").unwrap(), [0, 1, 2, 3, 7]);
        assert_eq!(parse_ids(" 5 ").unwrap(), [5]);
        assert!(parse_ids("3-1").unwrap_err().contains("empty range"));
        assert!(parse_ids("1,1").unwrap_err().contains("twice"));
        assert!(parse_ids("x").unwrap_err().contains("not an id"));
        assert!(parse_ids("").is_err());
        assert!(parse_ids("0-4294967295").unwrap_err().contains("too many"));
    }

    #[test]
    fn agent_id_from_flag_or_parameter() {
        let (_, ros) = parse_from::<Demo>(argv(&["--ros-args", "-p", "agent_id:=4"])).unwrap();
        assert_eq!(agent_id(None, &ros, "pursuer"), Ok(4));
        assert_eq!(agent_id(Some(2), &ros, "pursuer"), Ok(2));
        let e = agent_id(None, &RosArgs::default(), "evader").unwrap_err();
        assert_eq!(e.code, EXIT_USAGE);
        assert!(e.message.contains("--id"));
        let (_, ros) = parse_from::<Demo>(argv(&["--ros-args", "-p", "agent_id:=x"])).unwrap();
        assert!(agent_id(None, &ros, "pursuer").is_err());
    }

    #[test]
    fn wrong_parameter_types_and_ranges_are_usage_errors() {
        let mut o = Overrides::default();
        o.insert("seed", ros2_client::ParameterValue::String("x".into()));
        assert_eq!(
            CommonArgs::default().resolve(&o).unwrap_err().code,
            EXIT_USAGE
        );
        let bad = CommonArgs {
            deadline_ms: Some(0),
            ..Default::default()
        };
        assert!(bad.resolve(&Overrides::default()).is_err());
        let bad = CommonArgs {
            join_timeout_s: Some(f64::NAN),
            ..Default::default()
        };
        assert!(bad.resolve(&Overrides::default()).is_err());
    }

    /// `--failover-after-ms`, else the parameter, over the scenario's key; a value the
    /// scenario refuses is a one-line usage error naming the flag.
    #[test]
    fn the_failover_deadline_comes_from_the_flag_or_the_parameter() {
        let scenario = |args: CommonArgs, o: &Overrides| {
            args.resolve(o)
                .unwrap()
                .load_scenario()
                .map(|s| s.organizer.failover_after_ms)
        };
        assert_eq!(
            scenario(CommonArgs::default(), &Overrides::default()),
            Ok(0)
        );
        let mut o = Overrides::default();
        o.insert(
            "failover_after_ms",
            ros2_client::ParameterValue::Integer(700),
        );
        assert_eq!(scenario(CommonArgs::default(), &o), Ok(700));
        let flag = CommonArgs {
            failover_after_ms: Some(900),
            ..Default::default()
        };
        assert_eq!(scenario(flag, &o), Ok(900));
        let too_long = CommonArgs {
            failover_after_ms: Some(u64::MAX),
            ..Default::default()
        };
        let e = scenario(too_long, &Overrides::default()).unwrap_err();
        assert_eq!(e.code, EXIT_USAGE);
        assert!(
            e.message.starts_with("--failover-after-ms: "),
            "{}",
            e.message
        );
        assert!(!e.message.contains('\n'), "{}", e.message);
    }
}
