//! The world node: the world's driver (`world::driver::WorldDriver`: the join, the lockstep,
//! re-sends, deadlines, the final repeats and the result) on DDS through the pump. At the end
//! it writes the result JSON (the shared result plus the run's `timing`) and the trace.

use clap::Parser;
use evader::EvaderDriver;
use organizer::{OrganizerConfig, OrganizerDriver};
use pursuer::PursuerDriver;
use pursuit_bag::BagCompression;
use pursuit_nodes::params;
use pursuit_nodes::recorder::{Options, Recorder, Stop};
use ros_node::pump;
use ros_node::{CommonArgs, Exit, Launch, ParamTable, RosNode};
use std::cell::Cell;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use world::driver::checkpoint::Persist;
use world::driver::{Driver, Ending, Report, WorldConfig, WorldDriver};
use world::plan::RunPlan;
use world::result::Timing;
use world::{EpisodeResult, Scenario};

#[derive(Debug, Parser)]
#[command(
    name = "world",
    about = "The pursuit world as a ROS 2 node: runs one episode in lockstep with the organizer, \
             pursuer and evader nodes",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1 -p seed:=3); \
                  see docs/RUNNING.md."
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Write the episode result (JSON) here at the end. Parameter `result`.
    #[arg(long, value_name = "OUT.json")]
    result: Option<PathBuf>,
    /// Write the trace (JSONL: header, then one line per tick from tick 0) here. Parameter `trace`.
    #[arg(long, value_name = "TRACE.jsonl")]
    trace: Option<PathBuf>,
    /// Least wait before re-publishing a state whose moves are missing, in ms [default: 10];
    /// the first wait is twice the recent typical tick when that is longer, and the gap then
    /// doubles up to --resend-max-ms. Parameter `resend_ms`.
    #[arg(long, value_name = "MS")]
    resend_ms: Option<u64>,
    /// Largest gap between re-publishes of one state, in ms [default: 250]. Parameter
    /// `resend_max_ms`.
    #[arg(long, value_name = "MS")]
    resend_max_ms: Option<u64>,
    /// A progress line every N ticks, 0 for none [default: 50]. Parameter `progress_every`.
    #[arg(long, value_name = "N")]
    progress_every: Option<u64>,
    /// How the run's nodes are laid out over processes: `process` (one per node, the
    /// paper's shape), `composed` (the pursuers in one process and the evaders in another,
    /// one node each) or `all-in-one` (this process hosts every node, each its own ROS 2
    /// node on one participant). Recorded in the result's `timing`. Parameter `layout`.
    #[arg(long, value_name = "LAYOUT")]
    layout: Option<String>,
    /// With `--layout composed`: at most N agent nodes per process (run_scenario.sh
    /// --per-process), for the count of processes in the result's `timing`; 0: all of a
    /// role in one [default: 0]. Parameter `per_process`.
    #[arg(long, value_name = "N")]
    per_process: Option<u64>,
    /// Wall time per tick in ms, so a person can watch the run; 0: as fast as the lockstep
    /// allows [default: the scenario's `world.tick_period_ms`, 0]. The sim time on /clock
    /// advances by it each tick (by 100 ms when unpaced). Parameter `tick_period_ms`.
    #[arg(long, value_name = "MS")]
    tick_period_ms: Option<u64>,
    /// The run id every message of the run carries, so that a stale transient-local sample of
    /// an earlier run (or one of another run on the domain) is ignored by every node; 0..=
    /// 4294967295 [default: drawn at random for each run]. Parameter `run_id`.
    #[arg(long, value_name = "ID")]
    run_id: Option<u32>,
    /// Stay this long after the run's result, in seconds, so a late `ros2 topic echo
    /// /pursuit/result` still gets it [default: 0.3]. Parameter `linger_s`.
    #[arg(long, value_name = "S")]
    linger_s: Option<f64>,
    /// Hold the episode until this file exists: every hosted node and its endpoints are up,
    /// the world's driver waits (hosted agents say their hellos; at most the links' limit,
    /// then the episode starts anyway).
    /// run_scenario.sh --record passes the recorder's matched file, so the bag holds the
    /// episode from its first message in every layout. Parameter `hold_until`.
    #[arg(long, value_name = "FILE", conflicts_with = "record")]
    hold_until: Option<PathBuf>,
    /// Record the run into this bag directory (new, or empty) with a recorder hosted in this
    /// process: a node `recorder` on the world's DDS participant, so the run's writers send it
    /// nothing more than they send the world (docs/BAGS.md). The episode is held until its
    /// readers have matched every node's writers and it has heard every hello; it stops a
    /// second after the run's last result. Parameter `record`.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// With --record: record the visualizer's topics too (and wait for its writers).
    #[arg(long, requires = "record")]
    record_viz: bool,
    /// Write the world's checkpoint journal here, so that a world killed mid-run can be
    /// started again with --resume: as each episode starts (and as a resumed world goes on)
    /// the file is replaced atomically (a temp file beside it, fsync, rename), then each
    /// tick's record is appended and fsynced before its state goes out. Parameter
    /// `checkpoint`.
    #[arg(long, value_name = "FILE")]
    checkpoint: Option<PathBuf>,
    /// Go on with the run of this checkpoint (the same scenario and flags otherwise): the
    /// agents re-bind to this new world after the old one's silence (docs/PROTOCOL.md, "A
    /// world that restarts"); its run id is the checkpoint's. A corrupt or foreign checkpoint
    /// is refused (exit 2). The trace file, if any, is cut to the lines the checkpoint counts
    /// and continued. Later checkpoints go to --checkpoint, or to this file. Parameter
    /// `resume`.
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
    /// Print the scenario's agent counts as "PURSUERS EVADERS" and exit (no DDS).
    #[arg(long)]
    print_agents: bool,
    /// Print the RIHS01 type hash of every message type the nodes use, one `TYPE HASH` line
    /// each, and exit (no DDS).
    #[arg(long)]
    print_type_hashes: bool,
}

/// How the nodes are spread over processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    Process,
    Composed,
    AllInOne,
}

impl Layout {
    fn parse(s: &str) -> Result<Self, Exit> {
        match s {
            "process" => Ok(Layout::Process),
            "composed" => Ok(Layout::Composed),
            "all-in-one" => Ok(Layout::AllInOne),
            other => Err(Exit::usage(format!(
                "--layout `{other}`: expected process, composed or all-in-one"
            ))),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Layout::Process => "process",
            Layout::Composed => "composed",
            Layout::AllInOne => "all-in-one",
        }
    }

    /// Node processes in the run: the world, the organizer, the pursuers and the evaders
    /// (composed: in processes of at most `per_process` nodes, 0 for all in one).
    fn processes(self, s: &Scenario, per_process: u64) -> u32 {
        let parts = |n: u32| match per_process {
            0 => 1,
            per => u64::from(n).div_ceil(per).max(1) as u32,
        };
        match self {
            Layout::Process => 2 + s.agents.pursuers + s.agents.evaders,
            Layout::Composed => 2 + parts(s.agents.pursuers) + parts(s.agents.evaders),
            Layout::AllInOne => 1,
        }
    }
}

/// Time left for reliable delivery of the last samples (the result) before the process
/// exits, unless `--linger-s` says otherwise.
const LINGER_S: f64 = 0.3;

struct Settings {
    common: ros_node::Common,
    result: Option<PathBuf>,
    trace: Option<PathBuf>,
    hold_until: Option<PathBuf>,
    resend: Duration,
    resend_max: Duration,
    progress_every: u64,
    layout: Layout,
    per_process: u64,
    tick_period: Option<Duration>,
    linger: Duration,
    run_id: u32,
    checkpoint: Option<PathBuf>,
    resume: Option<PathBuf>,
    record: Option<PathBuf>,
    record_viz: bool,
}

/// The world node's result JSON: the result both runners report, then the node's own
/// wall-clock figures (docs/TRACE.md).
#[derive(serde::Serialize)]
struct ResultFile<'a> {
    #[serde(flatten)]
    result: &'a EpisodeResult,
    timing: &'a Timing,
}

fn main() -> ExitCode {
    ros_node::finish("world", run())
}

fn run() -> Result<(), Exit> {
    // The result's `timing` counts the start-up from here, the process's launch, so that DDS
    // start-up is part of the join time.
    let launched = Instant::now();
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    if args.print_type_hashes {
        print!("{}", ros_node::type_service::hash_lines());
        return Ok(());
    }
    let mut launch = Launch::new("world", ros)?;
    launch.publishes_clock();
    let settings = settings(&args, &launch)?;
    let plan = settings.common.load_plan()?;
    let scenario = plan.scenario(0);
    if args.print_agents {
        println!("{} {}", scenario.agents.pursuers, scenario.agents.evaders);
        return Ok(());
    }
    let checkpoint_file = settings.checkpoint.clone().or(settings.resume.clone());
    if let Some(dir) = &settings.record {
        pursuit_nodes::recorder::check_output(dir)?;
        if settings.hold_until.is_some() {
            return Err(Exit::usage(
                "--record holds the episode for its own recorder; --hold-until is for a \
                 recorder of its own process",
            ));
        }
    }
    for path in [
        &settings.result,
        &settings.trace,
        &settings.common.stats,
        &checkpoint_file,
    ]
    .into_iter()
    .flatten()
    {
        check_writable(path)?;
    }
    // A resumed run: the checkpoint, checked whole before anything starts.
    let resume = match &settings.resume {
        Some(p) => {
            let bytes = std::fs::read(p)
                .map_err(|e| Exit::usage(format!("--resume {}: {e}", p.display())))?;
            let cp = world::driver::checkpoint::Checkpoint::decode(&bytes)
                .and_then(|cp| cp.replay(&plan).map(|_| cp))
                .map_err(|e| Exit::usage(format!("--resume {}: {e}", p.display())))?;
            Some((bytes, cp.trace_lines))
        }
        None => None,
    };
    let mut trace = match (&settings.trace, &resume) {
        (Some(p), Some((_, lines))) => Some(BufWriter::new(continue_trace(p, *lines)?)),
        (Some(p), None) => {
            Some(BufWriter::new(File::create(p).map_err(|e| {
                Exit::failure(format!("cannot create {}: {e}", p.display()))
            })?))
        }
        (None, _) => None,
    };
    let timeouts = settings.common.timeouts();
    let config = WorldConfig {
        timeouts,
        resend: settings.resend,
        resend_max: settings.resend_max,
        progress_every: settings.progress_every,
        layout: settings.layout.name().to_string(),
        processes: settings.layout.processes(&scenario, settings.per_process),
        tick_period: settings.tick_period,
        run_id: settings.run_id,
        stamps: pump::stamp_clock(launch.use_sim_time),
        checkpoints: checkpoint_file.is_some(),
    };
    let nodes = nodes(&settings, &scenario);
    let common = &settings.common;
    let pursuers = scenario.agents.pursuers as usize;
    // Node 0 is the world; with every node hosted here, then the organizer, the pursuers
    // and the evaders, in the order `nodes` lists them.
    // This process is its pursuers' host: one store of memos for all of them.
    let memos = pursuer::MemoStore::new();
    let driver_of = |i: usize, node: &RosNode| -> Box<dyn Driver> {
        let now = Instant::now();
        let fqn = node.fully_qualified_name();
        match i {
            0 => match &resume {
                // Checked above: the same bytes on the same plan resume.
                Some((bytes, _)) => {
                    match WorldDriver::resume(plan.clone(), config.clone(), bytes, launched, now) {
                        Ok(w) => Box::new(w),
                        Err(e) => unreachable!("a checked checkpoint resumes: {e}"),
                    }
                }
                None => Box::new(WorldDriver::new(
                    plan.clone(),
                    config.clone(),
                    launched,
                    now,
                )),
            },
            1 => Box::new(OrganizerDriver::new(
                plan.clone(),
                OrganizerConfig::new(timeouts),
                &fqn,
                now,
            )),
            i if i < 2 + pursuers => Box::new(PursuerDriver::new(
                plan.clone(),
                (i - 2) as u32,
                timeouts,
                &fqn,
                now,
                memos.clone(),
            )),
            i => Box::new(EvaderDriver::new(
                plan.clone(),
                (i - 2 - pursuers) as u32,
                timeouts,
                &fqn,
                now,
                (),
            )),
        }
    };
    let mut journal = None;
    let mut write_checkpoint = |persist: &Persist| match &checkpoint_file {
        Some(path) => persist_checkpoint(path, &mut journal, persist),
        None => Ok(()),
    };
    let files = pump::Files {
        trace: trace.as_mut().map(|t| t as &mut dyn Write),
        checkpoint: Some(&mut write_checkpoint),
    };
    let pumped = match &settings.record {
        Some(dir) => {
            let options = Options {
                output: dir.clone(),
                compression: BagCompression::None,
                grace: RECORD_GRACE,
                stop_on_result: true,
                viz: settings.record_viz,
            };
            let mut recorder_params = ParamTable::new();
            params::shared(&mut recorder_params, common, &scenario);
            recorder_params
                .string("output", &dir.display().to_string())
                .int("grace_ms", RECORD_GRACE.as_millis() as i64)
                .boolean("viz", settings.record_viz);
            params::describe(&mut recorder_params, params::RECORDER);
            let recording = Recording {
                options: &options,
                params: recorder_params,
                scenario: &scenario,
                results: plan.len(),
            };
            host_recording(
                &launch,
                common,
                &nodes,
                &driver_of,
                files,
                settings.linger,
                recording,
            )?
        }
        None => {
            let file = settings.hold_until.clone();
            let appeared = || file.as_deref().is_some_and(Path::exists);
            let what = file
                .as_deref()
                .map(|f| format!("{} to appear", f.display()))
                .unwrap_or_default();
            let pumped = pump::host(
                &launch,
                common,
                &nodes,
                &driver_of,
                files,
                // The world's driver (node 0) starts the episode; hosted agents say their
                // hellos.
                file.as_ref().map(|_| pump::Hold {
                    released: &appeared,
                    what: &what,
                    driver: 0,
                }),
                settings.linger,
            )?;
            pursuit_nodes::cpu::log_line("");
            pumped
        }
    };
    if let Some(w) = trace.as_mut() {
        w.flush()
            .map_err(|e| Exit::failure(format!("writing the trace: {e}")))?;
    }
    let failure = pumped.failure();
    match pumped.endings.first().map(|(_, e)| e) {
        Some(Ending::Finished) if pumped.reports.len() == plan.len() as usize => {
            write_result(&settings, &plan, pumped.reports)?
        }
        Some(Ending::Failed(why)) => return Err(Exit::failure(why.clone())),
        _ => return Err(Exit::failure("the world ended without a result")),
    }
    // A hosted agent that gave up fails the run as its own process would.
    failure.map_or(Ok(()), Err)
}

/// How long the hosted recorder goes on after the run's last result (the recorder binary's
/// default `--grace-ms`), for the final states and log lines still on their way.
const RECORD_GRACE: Duration = Duration::from_secs(1);

/// The recorder this process hosts (`--record`).
struct Recording<'a> {
    options: &'a Options,
    /// Its node's parameters.
    params: ParamTable,
    scenario: &'a Scenario,
    /// The run's results (one per episode): the last ends the recording.
    results: u32,
}

/// `pump::host` with a recorder beside the drivers: its node `recorder` on the same
/// participant, made last and running ros2-client's spinner, so its match counts (which the
/// participant's one spinner keeps for every node) count the world's links and its own. Its
/// readers exist before the drivers' endpoints; the world's driver (node 0) is held until
/// they have matched every node's writers and it has heard every hello. The recording ends a
/// grace period after the run's last result, or when the drivers are done without one.
fn host_recording(
    launch: &Launch,
    common: &ros_node::Common,
    nodes: &[(String, ParamTable)],
    driver_of: &dyn Fn(usize, &RosNode) -> Box<dyn Driver>,
    files: pump::Files<'_>,
    linger: Duration,
    recording: Recording<'_>,
) -> Result<pump::Pumped, Exit> {
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut all = nodes.to_vec();
        all.push(("recorder".to_string(), recording.params));
        let mut started = launch.start_nodes_spinning(&all, nodes.len()).await?;
        let mut node = started.pop().expect("the recorder's node was made");
        let recorder = Recorder::open(
            &mut node,
            recording.options,
            recording.scenario,
            recording.results,
        )
        .await?;
        let hosted = started
            .into_iter()
            .enumerate()
            .map(|(i, node)| pump::Hosted {
                driver: driver_of(i, &node),
                node,
            })
            .collect();
        let matched = Cell::new(false);
        let host_done = Cell::new(false);
        let released = || matched.get();
        let hold = pump::Hold {
            released: &released,
            what: "the recorder's matches",
            driver: 0,
        };
        let mut on_matched = |_ms: u128| {
            matched.set(true);
            Ok(())
        };
        let counter = node.node();
        let pump = async {
            let pumped = pump::serve(
                hosted,
                common,
                files,
                Some(hold),
                linger,
                launch.startup(),
                Some(counter),
            )
            .await;
            host_done.set(true);
            pumped
        };
        let record = recorder.run(
            counter,
            Some(&mut on_matched),
            Stop {
                host_done: Some(&host_done),
            },
        );
        let (pumped, recorded) = futures::join!(pump, record);
        node.shutdown().await;
        let recorded = recorded?;
        // The process's CPU with the recorder's own figures: against a run without --record,
        // what recording cost this process (docs/BENCHMARKS.md, "Recording").
        pursuit_nodes::cpu::log_line(&recorded.figures());
        pumped
    })
}

/// One episode's result file (the result and the run's timing), or for a run of several the
/// `experiments paper` report of their results, each episode's timing beside it.
fn write_result(settings: &Settings, plan: &RunPlan, reports: Vec<Report>) -> Result<(), Exit> {
    let Some(path) = &settings.result else {
        return Ok(());
    };
    let text = if let [report] = reports.as_slice() {
        serde_json::to_value(ResultFile {
            result: &report.result,
            timing: &report.timing,
        })
    } else {
        let timing: Vec<Timing> = reports.iter().map(|r| r.timing.clone()).collect();
        let results = reports.into_iter().map(|r| r.result).collect();
        let paper = experiments::paper::report_of_results(plan, results);
        serde_json::to_value(&paper).map(|mut v| {
            v["timing"] = serde_json::json!(timing);
            v
        })
    }
    .and_then(|v| serde_json::to_string_pretty(&v))
    .unwrap_or_default();
    std::fs::write(path, text + "\n")
        .map_err(|e| Exit::failure(format!("cannot write {}: {e}", path.display())))
}

fn settings(args: &Args, launch: &Launch) -> Result<Settings, Exit> {
    let o = &launch.overrides;
    let usage = |e: ros_node::params::ParamError| Exit::usage(e.to_string());
    let path = |flag: &Option<PathBuf>, name: &str| -> Result<Option<PathBuf>, Exit> {
        Ok(match flag {
            Some(p) => Some(p.clone()),
            None => o
                .string(name)
                .map_err(usage)?
                .filter(|s| !s.is_empty())
                .map(PathBuf::from),
        })
    };
    let num = |flag: Option<u64>, name: &str, default: u64| -> Result<u64, Exit> {
        Ok(match flag {
            Some(v) => v,
            None => o.unsigned(name).map_err(usage)?.unwrap_or(default),
        })
    };
    let tick_period = match args.tick_period_ms {
        Some(v) => Some(v),
        None => o.unsigned("tick_period_ms").map_err(usage)?,
    };
    if let Some(p) = tick_period.filter(|p| *p > world::scenario::MAX_TICK_PERIOD_MS) {
        return Err(Exit::usage(format!(
            "--tick-period-ms must be in 0..={} (got {p})",
            world::scenario::MAX_TICK_PERIOD_MS
        )));
    }
    let linger = match args.linger_s {
        Some(v) => v,
        None => o.number("linger_s").map_err(usage)?.unwrap_or(LINGER_S),
    };
    if !(linger.is_finite() && (0.0..=86_400.0).contains(&linger)) {
        return Err(Exit::usage(format!(
            "--linger-s must be in [0, 86400] (got {linger})"
        )));
    }
    let run_id = match args.run_id {
        Some(v) => v,
        None => match o.unsigned("run_id").map_err(usage)? {
            Some(v) => u32::try_from(v).map_err(|_| {
                Exit::usage(format!(
                    "parameter run_id must be in 0..=4294967295 (got {v})"
                ))
            })?,
            None => random_run_id(),
        },
    };
    let resend = num(args.resend_ms, "resend_ms", 10)?.max(1);
    let resend_max = num(args.resend_max_ms, "resend_max_ms", 250)?.max(resend);
    Ok(Settings {
        common: args.common.resolve(o)?,
        result: path(&args.result, "result")?,
        trace: path(&args.trace, "trace")?,
        hold_until: path(&args.hold_until, "hold_until")?,
        resend: Duration::from_millis(resend),
        resend_max: Duration::from_millis(resend_max),
        progress_every: num(args.progress_every, "progress_every", 50)?,
        layout: Layout::parse(&match &args.layout {
            Some(l) => l.clone(),
            None => o
                .string("layout")
                .map_err(usage)?
                .unwrap_or_else(|| "process".to_string()),
        })?,
        per_process: num(args.per_process, "per_process", 0)?,
        tick_period: tick_period.map(Duration::from_millis),
        linger: Duration::from_secs_f64(linger),
        run_id,
        checkpoint: path(&args.checkpoint, "checkpoint")?,
        resume: path(&args.resume, "resume")?,
        record: path(&args.record, "record")?,
        record_viz: args.record_viz,
    })
}

/// A run id of its own for each run: the drivers draw nothing, so the node does, from the
/// standard library's per-process random hash keys, the process id and the time.
fn random_run_id() -> u32 {
    use std::hash::BuildHasher;
    let at = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let h = std::collections::hash_map::RandomState::new().hash_one((std::process::id(), at));
    (h ^ (h >> 32)) as u32
}

/// Carries out one checkpoint output on the journal at `path`: a new journal replaces the
/// file atomically and is kept open to append to; a tick's record is appended and fsynced
/// (its data and the file's length: `sync_data`), so that a crash leaves the records before it
/// whole and at most this one cut short, which the resumed world drops.
fn persist_checkpoint(
    path: &Path,
    journal: &mut Option<File>,
    persist: &Persist,
) -> std::io::Result<()> {
    match persist {
        Persist::Replace(bytes) => {
            write_atomically(path, bytes)?;
            *journal = Some(std::fs::OpenOptions::new().append(true).open(path)?);
            Ok(())
        }
        Persist::Append(bytes) => {
            let f = journal.as_mut().ok_or_else(|| {
                std::io::Error::other("a tick's record before the journal was started")
            })?;
            f.write_all(bytes)?;
            f.sync_data()
        }
    }
}

/// Writes `bytes` to `path` so that a crash at any point leaves either the old file or the
/// new one whole: a temp file beside it, fsync, rename over it, fsync of the directory.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = File::create(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    File::open(dir)?.sync_all()
}

/// The trace of a resumed run: the file cut to the `lines` the checkpoint counts (the world
/// that died may have written a few more), opened to go on.
fn continue_trace(path: &Path, lines: u64) -> Result<File, Exit> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Exit::usage(format!("--resume with --trace {}: {e}", path.display())))?;
    let kept: Vec<&str> = text.split_inclusive('\n').take(lines as usize).collect();
    if (kept.len() as u64) < lines || kept.last().is_some_and(|l| !l.ends_with('\n')) {
        return Err(Exit::usage(format!(
            "--resume: the trace {} has {} whole lines, fewer than the checkpoint's {lines}",
            path.display(),
            text.lines().count()
        )));
    }
    std::fs::write(path, kept.concat())
        .map_err(|e| Exit::failure(format!("cannot write {}: {e}", path.display())))?;
    std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| Exit::failure(format!("cannot open {}: {e}", path.display())))
}

/// The output files must be creatable before the episode runs, not discovered broken after.
fn check_writable(path: &Path) -> Result<(), Exit> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.is_dir() {
        Ok(())
    } else {
        Err(Exit::usage(format!(
            "cannot write {}: {} is not a directory",
            path.display(),
            dir.display()
        )))
    }
}

/// The nodes this process hosts, with their parameters: the world, and with `all-in-one` every
/// other node too.
fn nodes(s: &Settings, scenario: &Scenario) -> Vec<(String, ParamTable)> {
    let mut nodes = vec![("world".to_string(), params(s, scenario))];
    if s.layout != Layout::AllInOne {
        return nodes;
    }
    let c = &s.common;
    let o = OrganizerConfig::new(c.timeouts());
    nodes.push((
        "organizer".to_string(),
        params::organizer(c, scenario, o.resend, o.resend_max),
    ));
    let agent = |role: &str, id: u32, fill: fn(&mut ParamTable, &ros_node::Common, &Scenario)| {
        let mut t = ParamTable::new();
        t.int("agent_id", i64::from(id));
        fill(&mut t, c, scenario);
        (format!("{role}_{id}"), t)
    };
    nodes.extend((0..scenario.agents.pursuers).map(|id| agent("pursuer", id, params::pursuer)));
    nodes.extend((0..scenario.agents.evaders).map(|id| agent("evader", id, params::evader)));
    nodes
}

fn params(s: &Settings, scenario: &Scenario) -> ParamTable {
    let mut t = ParamTable::new();
    let shown = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or(String::new(), |p| p.display().to_string())
    };
    params::shared(&mut t, &s.common, scenario);
    t.int("resend_ms", s.resend.as_millis() as i64)
        .int("resend_max_ms", s.resend_max.as_millis() as i64)
        .unsigned("progress_every", s.progress_every)
        .string("layout", s.layout.name())
        .unsigned("per_process", s.per_process)
        .unsigned(
            "tick_period_ms",
            s.tick_period
                .map_or(scenario.world.tick_period_ms, |p| p.as_millis() as u64),
        )
        .double("linger_s", s.linger.as_secs_f64())
        .unsigned("run_id", u64::from(s.run_id))
        .string("result", &shown(&s.result))
        .string("trace", &shown(&s.trace))
        .string("hold_until", &shown(&s.hold_until))
        .string("checkpoint", &shown(&s.checkpoint))
        .string("resume", &shown(&s.resume))
        .string("record", &shown(&s.record))
        .boolean("record_viz", s.record_viz)
        .int("world.width", i64::from(scenario.world.width))
        .int("world.height", i64::from(scenario.world.height))
        .unsigned("world.max_iterations", scenario.world.max_iterations)
        .int("agents.pursuers", i64::from(scenario.agents.pursuers))
        .int("agents.evaders", i64::from(scenario.agents.evaders))
        .int("organizer.life", i64::from(scenario.organizer.life))
        .string("evader.policy", scenario.evader.policy.name());
    params::describe(&mut t, params::WORLD);
    t
}
