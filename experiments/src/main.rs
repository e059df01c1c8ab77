//! `experiments`: the command line of the in-process runner. Its flags and output formats are
//! a contract other tools rely on (docs/EXPERIMENTS.md).

use clap::{Args, Parser, Subcommand};
use experiments::grouping::{self, GroupingError};
use experiments::paper::{format_table, run_paper};
use experiments::sweep::{self, Grid, SweepPlan};
use experiments::{bench, plots, run_episode};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use world::plan::RunPlan;
use world::{Case, EvaderPolicy, Scenario};

#[derive(Parser)]
#[command(
    name = "experiments",
    version,
    about = "In-process runner of the pursuit experiments (paper Section 6)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct ScenarioArgs {
    /// Scenario file (TOML); default: the paper's setup (scenarios/paper.toml).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override the evader policy: random, flee, static or learning.
    #[arg(long, value_parser = parse_policy)]
    evader_policy: Option<EvaderPolicy>,
}

#[derive(Subcommand)]
// Each command takes a negative number as a value, not a flag, so `--seed -1` is refused as
// a seed rather than as an unknown argument.
enum Command {
    /// Run the paper's cases over many episodes and print the comparison table.
    #[command(allow_negative_numbers = true)]
    Paper {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Episodes per case.
        #[arg(long, default_value_t = 100)]
        runs: u64,
        /// Seed of the first episode; episode i uses seed + i in every case.
        #[arg(long, default_value_t = 1, value_parser = parse_seed)]
        seed: u64,
        /// Comma-separated cases (default: all five).
        #[arg(long, value_delimiter = ',', value_parser = parse_case)]
        cases: Option<Vec<Case>>,
        /// Write the full report as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write PNG figures (Fig. 5–8 style) into this directory.
        #[arg(long)]
        plots: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Run the cases at every point of a parameter grid (docs/EXPERIMENTS.md, `sweep`).
    #[command(allow_negative_numbers = true)]
    Sweep {
        /// Grid file (TOML): axes and points of scenario overrides.
        #[arg(long)]
        grid: PathBuf,
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Episodes per case and point.
        #[arg(long)]
        runs: u64,
        /// Seed of the first episode; episode i uses seed + i at every point and in every case.
        #[arg(long, default_value_t = 1, value_parser = parse_seed)]
        seed: u64,
        /// Comma-separated cases (default: the grid's `cases`, else all five).
        #[arg(long, value_delimiter = ',', value_parser = parse_case)]
        cases: Option<Vec<Case>>,
        /// Write the report as JSON.
        #[arg(long)]
        json: PathBuf,
        /// Write the table as Markdown (default: the JSON path with extension .md).
        #[arg(long)]
        markdown: Option<PathBuf>,
        /// Write the summary figure (default: the JSON path with extension .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Run one episode.
    #[command(allow_negative_numbers = true)]
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Case (default: the scenario's).
        #[arg(long, value_parser = parse_case)]
        case: Option<Case>,
        /// Seed (default: the scenario's).
        #[arg(long, value_parser = parse_seed)]
        seed: Option<u64>,
        /// Write the result JSON here (it is printed to stdout as well).
        #[arg(long)]
        result: Option<PathBuf>,
        /// Write the JSONL trace here (docs/TRACE.md).
        #[arg(long)]
        trace: Option<PathBuf>,
    },
    /// Draw one coalition round of one episode: agents, groups, coalitions and payoff maps.
    #[command(allow_negative_numbers = true)]
    Grouping {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Case (default: the scenario's).
        #[arg(long, value_parser = parse_case)]
        case: Option<Case>,
        /// Seed (default: the scenario's).
        #[arg(long, value_parser = parse_seed)]
        seed: Option<u64>,
        /// The coalition round to draw, counted from 0 (the first).
        #[arg(long, default_value_t = 0)]
        round: u32,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw an episode from its trace: an animated GIF (--out) and/or PNG frames (--png).
    Render(RenderArgs),
    /// Rebuild an episode from a recorded bag (docs/BAGS.md): check its states against its
    /// result's trajectory hash, print the result, optionally write its trace. A bag of a run
    /// of several episodes: every episode is checked, one line each, or the one --episode names.
    Replay {
        /// The bag: its directory or its .mcap file.
        bag: PathBuf,
        /// The episode of the run to rebuild (0-based, as the messages number them).
        #[arg(long)]
        episode: Option<u32>,
        /// Write the JSONL trace here, as `run --trace` writes it (docs/TRACE.md).
        #[arg(long)]
        trace: Option<PathBuf>,
    },
    /// Measure the full experiment and each kernel; prints figures (docs/BENCHMARKS.md).
    #[command(allow_negative_numbers = true)]
    Bench {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Episodes per case for the full-experiment figure.
        #[arg(long, default_value_t = 100)]
        runs: u64,
        #[arg(long)]
        jobs: Option<usize>,
        /// Instead: one episode per case of this scenario and of --scenario (the baseline),
        /// each in its own process, with iterations/s and peak RSS (docs/BENCHMARKS.md, "Scale").
        #[arg(long)]
        scale: Option<PathBuf>,
    },
}

fn parse_case(s: &str) -> Result<Case, String> {
    s.parse()
}

fn parse_policy(s: &str) -> Result<EvaderPolicy, String> {
    s.parse()
}

fn parse_seed(s: &str) -> Result<u64, String> {
    world::cli::parse_seed(s)
}

/// A bad command line in one line on stderr, exit status 2, as for every other bad input
/// (clap's own rendering spans a usage block and a tip); help and version print as usual.
fn command_line_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let message = world::cli::clap_error_line(&e.render().to_string());
    usage_error(format!("{message}; see --help"))
}

fn usage_error(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("experiments: {message}");
    ExitCode::from(2)
}

fn load(args: &ScenarioArgs) -> Result<Scenario, ExitCode> {
    let mut scenario = match &args.scenario {
        Some(path) => Scenario::load(path).map_err(usage_error)?,
        None => Scenario::paper(),
    };
    if let Some(p) = args.evader_policy {
        scenario.evader.policy = p;
    }
    Ok(scenario)
}

/// The scenario of one episode: the file (or the paper's setup) with `--case` and `--seed`.
fn load_episode(
    args: &ScenarioArgs,
    case: Option<Case>,
    seed: Option<u64>,
) -> Result<Scenario, ExitCode> {
    let mut scenario = load(args)?;
    if let Some(c) = case {
        scenario.organizer.case = c;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    Ok(scenario)
}

fn thread_pool(jobs: Option<usize>) -> Result<(), ExitCode> {
    if let Some(j) = jobs {
        if j == 0 {
            return Err(usage_error("--jobs must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(j)
            .build_global()
            .map_err(usage_error)?;
    }
    Ok(())
}

fn write_file(path: &PathBuf, text: &str) -> Result<(), ExitCode> {
    std::fs::write(path, text).map_err(|e| {
        eprintln!("experiments: cannot write {}: {e}", path.display());
        ExitCode::FAILURE
    })
}

/// Makes `path` ready to be written at the end of a long run: its directory exists and the file
/// can be opened for writing. Checked before the first episode, so a typo in an output path
/// costs nothing. An existing file is left as it is; a probe file is removed again.
fn prepare_output(path: &Path) -> Result<(), ExitCode> {
    let fail =
        |e: &dyn std::fmt::Display| usage_error(format!("cannot write {}: {e}", path.display()));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(&e))?;
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| fail(&e))?;
    if !existed {
        std::fs::remove_file(path).map_err(|e| fail(&e))?;
    }
    Ok(())
}

/// The episode progress bar, drawn only when stdout is a terminal.
fn progress_bar(total: u64) -> ProgressBar {
    if std::io::stdout().is_terminal() {
        let b = ProgressBar::new(total);
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} episodes {elapsed_precise} eta {eta}",
            )
            .expect("valid template"),
        );
        b
    } else {
        ProgressBar::hidden()
    }
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`experiments run | head`), as Unix tools do, instead of
    // panicking on the next print.
    // SAFETY: called first thing in main, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return command_line_error(e),
    };
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}

fn run(command: Command) -> Result<(), ExitCode> {
    match command {
        Command::Paper {
            scenario,
            runs,
            seed,
            cases,
            json,
            plots: plot_dir,
            jobs,
        } => {
            let scenario = load(&scenario)?;
            thread_pool(jobs)?;
            if runs == 0 {
                return Err(usage_error("--runs must be at least 1"));
            }
            // Outputs are checked (and their directories made) before the first episode, so
            // a bad path fails at once instead of after the whole experiment.
            if let Some(path) = &json {
                prepare_output(path)?;
            }
            if let Some(dir) = &plot_dir {
                prepare_output(&dir.join("capture_time_vs_paper.png"))?;
            }
            let plan = RunPlan::new(
                Scenario { seed, ..scenario },
                cases.unwrap_or_else(|| Case::ALL.to_vec()),
                runs,
            )
            .ok_or_else(|| usage_error("--runs times the cases is more than 2^32 episodes"))?;
            let total = u64::from(plan.len());
            let bar = progress_bar(total);
            let started = std::time::Instant::now();
            let report = run_paper(&plan, &|| bar.inc(1)).map_err(|e| {
                bar.finish_and_clear();
                eprintln!("experiments: {e}");
                ExitCode::FAILURE
            })?;
            bar.finish_and_clear();
            print!("{}", format_table(&report));
            println!(
                "{} episodes in {:.2} s",
                total,
                started.elapsed().as_secs_f64()
            );
            if let Some(path) = json {
                write_file(
                    &path,
                    &serde_json::to_string_pretty(&report).expect("report serialises"),
                )?;
            }
            if let Some(dir) = plot_dir {
                let files = plots::write_all(&report, &dir).map_err(|e| {
                    eprintln!("experiments: plotting failed: {e}");
                    ExitCode::FAILURE
                })?;
                for f in files {
                    println!("wrote {}", f.display());
                }
            }
            Ok(())
        }
        Command::Sweep {
            grid,
            scenario,
            runs,
            seed,
            cases,
            json,
            markdown,
            plot,
            jobs,
        } => {
            if runs == 0 {
                return Err(usage_error("--runs must be at least 1"));
            }
            let parsed = Grid::load(&grid).map_err(usage_error)?;
            // The grid's base wins over the paper's default, but a second base on the command
            // line is a contradiction, not a preference: refuse it rather than ignore one.
            let base_path = match (&parsed.base, &scenario.scenario) {
                (Some(_), Some(flag)) => {
                    return Err(usage_error(format!(
                        "{} names a base scenario; drop it or --scenario {}",
                        grid.display(),
                        flag.display()
                    )))
                }
                (Some(b), None) => Some(b.clone()),
                (None, flag) => flag.clone(),
            };
            let base = load(&ScenarioArgs {
                scenario: base_path,
                evader_policy: scenario.evader_policy,
            })?;
            let points = sweep::points(&parsed, &base)
                .map_err(|e| usage_error(format!("{}: {e}", grid.display())))?;
            let markdown = markdown.unwrap_or_else(|| json.with_extension("md"));
            let plot = plot.unwrap_or_else(|| json.with_extension("png"));
            if json == markdown || json == plot || markdown == plot {
                return Err(usage_error(
                    "--json, --markdown and --plot must be three different files",
                ));
            }
            for path in [&json, &markdown, &plot] {
                prepare_output(path)?;
            }
            thread_pool(jobs)?;
            let plan = SweepPlan {
                grid: grid.display().to_string(),
                base,
                cases: cases
                    .or_else(|| parsed.cases.clone())
                    .unwrap_or_else(|| Case::ALL.to_vec()),
                points,
                runs,
                seed,
            };
            let total = (plan.points.len() * plan.cases.len()) as u64 * runs;
            let bar = progress_bar(total);
            let started = std::time::Instant::now();
            let report = sweep::run_sweep(&plan, &|| bar.inc(1)).map_err(|e| {
                bar.finish_and_clear();
                eprintln!("experiments: {e}");
                ExitCode::FAILURE
            })?;
            bar.finish_and_clear();
            let table = sweep::format_markdown(&report);
            print!("{table}");
            println!(
                "\n{} points x {} cases x {} episodes = {} episodes in {:.2} s",
                plan.points.len(),
                plan.cases.len(),
                runs,
                total,
                started.elapsed().as_secs_f64()
            );
            write_file(
                &json,
                &serde_json::to_string_pretty(&report).expect("report serialises"),
            )?;
            write_file(&markdown, &table)?;
            plots::sweep_summary(&report, &plot).map_err(|e| {
                eprintln!("experiments: plotting failed: {e}");
                ExitCode::FAILURE
            })?;
            for f in [&json, &markdown, &plot] {
                println!("wrote {}", f.display());
            }
            Ok(())
        }
        Command::Run {
            scenario,
            case,
            seed,
            result,
            trace,
        } => {
            let scenario = load_episode(&scenario, case, seed)?;
            for path in [&result, &trace].into_iter().flatten() {
                prepare_output(path)?;
            }
            let mut trace_file = match &trace {
                Some(path) => Some(std::io::BufWriter::new(
                    std::fs::File::create(path).map_err(|e| {
                        eprintln!("experiments: cannot create {}: {e}", path.display());
                        ExitCode::FAILURE
                    })?,
                )),
                None => None,
            };
            let outcome = run_episode(&scenario, trace_file.as_mut().map(|f| f as &mut dyn Write))
                .map_err(|e| {
                    eprintln!("experiments: {e}");
                    ExitCode::FAILURE
                })?;
            if let Some(mut f) = trace_file {
                f.flush().map_err(|e| {
                    eprintln!("experiments: writing the trace: {e}");
                    ExitCode::FAILURE
                })?;
            }
            let text = serde_json::to_string_pretty(&outcome).expect("result serialises");
            println!("{text}");
            if let Some(path) = result {
                write_file(&path, &text)?;
            }
            Ok(())
        }
        Command::Grouping {
            scenario,
            case,
            seed,
            round,
            out,
        } => {
            let scenario = load_episode(&scenario, case, seed)?;
            prepare_output(&out)?;
            let (result, snapshot) = grouping::record(&scenario, round).map_err(|e| match e {
                // Asking for a round the episode never reached is bad input, like a bad flag.
                GroupingError::NoSuchRound { .. } => usage_error(e),
                GroupingError::Episode(_) => {
                    eprintln!("experiments: {e}");
                    ExitCode::FAILURE
                }
            })?;
            grouping::draw(&out, &scenario, &result, &snapshot).map_err(|e| {
                eprintln!("experiments: plotting failed: {e}");
                ExitCode::FAILURE
            })?;
            println!(
                "wrote {} (round {round} of {}, opened at tick {}; groups: {})",
                out.display(),
                result.rounds,
                snapshot.state.tick,
                snapshot.maps.len()
            );
            Ok(())
        }
        Command::Render(args) => render(args),
        Command::Replay {
            bag,
            episode,
            trace,
        } => replay_bag(&bag, episode, trace.as_deref()),
        Command::Bench {
            scenario,
            runs,
            jobs,
            scale,
        } => {
            if let Some(large) = scale {
                let baseline = scenario
                    .scenario
                    .unwrap_or_else(|| PathBuf::from("scenarios/paper.toml"));
                return experiments::scale::run(&baseline, &large).map_err(|e| {
                    eprintln!("experiments: {e}");
                    ExitCode::FAILURE
                });
            }
            let scenario = load(&scenario)?;
            thread_pool(jobs)?;
            bench::run(&scenario, runs).map_err(|e| {
                eprintln!("experiments: {e}");
                ExitCode::FAILURE
            })
        }
    }
}

#[derive(Args)]
struct RenderArgs {
    /// The JSONL trace (docs/TRACE.md) of `run --trace` or of the multi-process world.
    #[arg(long)]
    trace: PathBuf,
    /// The scenario the trace was run with (default: scenarios/<its name>.toml, or the
    /// built-in paper setup). Coalitions and maps are recomputed from it and checked
    /// against every position of the trace.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Write the animation here (GIF).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write these ticks side by side here (PNG); see --ticks.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Ticks for --png: comma-separated numbers or `last` (default: four spread evenly).
    #[arg(long)]
    ticks: Option<String>,
    /// Panels per row of --png.
    #[arg(long, default_value_t = 4)]
    columns: usize,
    /// Shade the payoff map of this evader's group (default: the group with the most free
    /// evaders).
    #[arg(long, value_name = "ID")]
    map_of_evader: Option<u32>,
    /// Animation: draw every N-th tick (and the last).
    #[arg(long, default_value_t = 1, value_name = "N")]
    every: usize,
    /// Animation: milliseconds a frame (the last is held 2 s).
    #[arg(long, default_value_t = 200)]
    delay_ms: u32,
}

fn render(a: RenderArgs) -> Result<(), ExitCode> {
    use experiments::render::{film, parse_ticks, scenario_of, Reel, RenderError, Style, Trace};
    let fail = |e: RenderError| {
        if e.is_bad_input() {
            usage_error(e)
        } else {
            eprintln!("experiments: {e}");
            ExitCode::FAILURE
        }
    };
    if a.out.is_none() && a.png.is_none() {
        return Err(usage_error(
            "render needs --out FILE.gif, --png FILE.png or both",
        ));
    }
    if a.every == 0 {
        return Err(usage_error("--every must be at least 1"));
    }
    if a.ticks.is_some() && a.png.is_none() {
        return Err(usage_error(
            "--ticks chooses the frames of --png; give --png too",
        ));
    }
    for path in [&a.out, &a.png].into_iter().flatten() {
        prepare_output(path)?;
    }
    let trace = Trace::read(&a.trace).map_err(fail)?;
    let ticks = parse_ticks(a.ticks.as_deref(), trace.last_tick()).map_err(fail)?;
    let scenario = scenario_of(&trace, a.scenario.as_deref()).map_err(fail)?;
    if let Some(e) = a.map_of_evader {
        if e >= scenario.agents.evaders {
            return Err(usage_error(format!(
                "--map-of-evader {e}: the scenario has evaders 0 to {}",
                scenario.agents.evaders.saturating_sub(1)
            )));
        }
    }
    let film = film(&trace, &scenario).map_err(fail)?;
    let style = Style {
        map_of_evader: a.map_of_evader,
    };
    let reel = Reel::new(&trace, &film, &scenario, style);
    if let Some(path) = &a.png {
        reel.png(path, &ticks, a.columns).map_err(fail)?;
        println!("wrote {} (ticks {ticks:?})", path.display());
    }
    if let Some(path) = &a.out {
        let mut buffer = Vec::new();
        reel.gif(&mut buffer, a.every, a.delay_ms).map_err(fail)?;
        std::fs::write(path, &buffer).map_err(|e| {
            eprintln!("experiments: cannot write {}: {e}", path.display());
            ExitCode::FAILURE
        })?;
        println!(
            "wrote {} ({} ticks, {} KiB)",
            path.display(),
            trace.ticks.len(),
            buffer.len() / 1024
        );
    }
    Ok(())
}

/// `experiments replay`: a missing bag is bad input (2); a bag that is not a bag, does not
/// decode or does not reproduce its result's hash is a failure (1), each in one line. A bag
/// of several episodes without `--episode` is checked episode by episode, one line each on
/// stdout, and fails if any does.
fn replay_bag(bag: &Path, episode: Option<u32>, trace: Option<&Path>) -> Result<(), ExitCode> {
    use experiments::replay::{read, ReplayError, Replayed};
    if !bag.exists() {
        return Err(usage_error(format!("no bag at {}", bag.display())));
    }
    if let Some(path) = trace {
        prepare_output(path)?;
    }
    let fail = |e: &ReplayError| match e {
        // A bag error names its file already.
        ReplayError::Bag(b) => {
            eprintln!("experiments: {b}");
            ExitCode::FAILURE
        }
        other => {
            eprintln!("experiments: replay of {}: {other}", bag.display());
            ExitCode::FAILURE
        }
    };
    let opened = pursuit_bag::Bag::open(bag).map_err(|e| {
        eprintln!("experiments: {e}");
        ExitCode::FAILURE
    })?;
    let read = read(&opened).map_err(|e| fail(&e))?;
    let held = read.episodes();
    let summary = |r: &Replayed| {
        format!(
            "{} states (ticks 0..{}, {} state messages) hash to {}, as the recorded result says",
            r.states.len(),
            r.states.len() - 1,
            r.state_messages,
            r.result.trajectory_hash
        )
    };
    let one = match (episode, held.as_slice()) {
        (Some(k), _) => k,
        (None, []) => return Err(fail(&ReplayError::NoStates)),
        (None, [only]) => *only,
        (None, many) if trace.is_some() => {
            return Err(usage_error(
                ReplayError::SeveralEpisodes(many.len()).to_string(),
            ))
        }
        (None, many) => {
            // Every episode, one line each; the run's bag fails if one of them does.
            let mut failed = 0;
            for &k in many {
                match read.replay(k) {
                    Ok(r) => println!(
                        "episode {k}: {} seed {}: {}",
                        r.result.case,
                        r.result.seed,
                        summary(&r)
                    ),
                    Err(e) => {
                        failed += 1;
                        println!("episode {k}: FAILED: {e}");
                    }
                }
            }
            if failed > 0 {
                eprintln!(
                    "experiments: replay of {}: {failed} of {} episodes do not replay",
                    bag.display(),
                    many.len()
                );
                return Err(ExitCode::FAILURE);
            }
            eprintln!("experiments: replay: all {} episodes replay", many.len());
            return Ok(());
        }
    };
    let replayed = read.replay(one).map_err(|e| fail(&e))?;
    if let Some(path) = trace {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| {
            eprintln!("experiments: cannot create {}: {e}", path.display());
            ExitCode::FAILURE
        })?);
        replayed.write_trace(&mut out).map_err(|e| fail(&e))?;
        out.flush().map_err(|e| fail(&ReplayError::Io(e)))?;
    }
    let which = match held.len() {
        1 => String::new(),
        _ => format!("episode {one}: "),
    };
    eprintln!("experiments: replay: {which}{}", summary(&replayed));
    println!(
        "{}",
        serde_json::to_string_pretty(&replayed.result).expect("result serialises")
    );
    Ok(())
}
