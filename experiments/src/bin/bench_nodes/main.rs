//! `bench_nodes`: the node system's benchmark. Runs one episode as separate ROS 2 processes
//! (world, organizer, every pursuer and evader) a few times and prints, per run and over the
//! runs: launch to first tick, iterations per second over DDS next to the in-process runner
//! on the same episode (measured in the same invocation), the tick and coalition-round
//! latencies leg by leg, and each role's CPU time and peak RSS. Figures only, no assertions
//! (docs/BENCHMARKS.md records them).
//!
//! It starts DDS processes, so it refuses to run in the machine's own network namespace:
//! `launch_scripts/bench_nodes.sh` builds everything and runs it inside a private one.

mod launch;
mod report;
mod timeline;
mod udp;

use clap::Parser;
use launch::{Launched, Plan};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use timeline::Stamps;
use world::Scenario;

#[derive(Parser)]
#[command(
    name = "bench_nodes",
    about = "Benchmark of the ROS 2 node system (run it through launch_scripts/bench_nodes.sh)"
)]
struct Cli {
    /// Scenario file (TOML); default: the paper's setup built into the binaries.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Overrides the scenario's case.
    #[arg(long, value_name = "NAME")]
    case: Option<String>,
    /// Overrides the scenario's seed.
    #[arg(long, value_name = "N", value_parser = world::cli::parse_seed, allow_negative_numbers = true)]
    seed: Option<u64>,
    /// Episodes over DDS.
    #[arg(long, default_value_t = 3)]
    runs: u32,
    /// Where the node binaries are (default: next to this program).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Keep every node's log and stamps here (default: a temporary directory, removed).
    #[arg(long, value_name = "DIR")]
    keep: Option<PathBuf>,
    /// Also write the figures as JSON.
    #[arg(long, value_name = "OUT.json")]
    json: Option<PathBuf>,
    /// Passed to every node.
    #[arg(long, value_name = "MS")]
    deadline_ms: Option<u64>,
    /// Passed to every node [default: 30].
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    join_timeout_s: f64,
    /// Drop each datagram the namespace receives with this probability (an iptables rule on
    /// INPUT, added before the first run), to measure what loss costs.
    #[arg(long, value_name = "P", value_parser = probability)]
    drop: Option<f64>,
    /// Which processes host the nodes, as run_scenario.sh --layout.
    #[arg(long, value_enum, default_value = "process")]
    layout: launch::Layout,
    /// Pause between two process starts, in ms (0: start all at once, as run_scenario.sh does).
    #[arg(long, value_name = "MS", default_value_t = 0)]
    stagger_ms: u64,
    /// Start the agents first and the world and the organizer MS later (0: the world first).
    #[arg(long, value_name = "MS", default_value_t = 0)]
    agents_first_ms: u64,
    /// Extra flags for the world, e.g. "--resend-ms 5" (split on spaces).
    #[arg(long, value_name = "FLAGS", allow_hyphen_values = true)]
    world_flags: Option<String>,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            let message = world::cli::clap_error_line(&e.render().to_string());
            eprintln!("bench_nodes: {message}; see --help");
            return ExitCode::from(2);
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("bench_nodes: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    // A bad scenario or flag is said first, wherever the benchmark runs.
    let scenario = load(cli)?;
    in_private_netns()?;
    if let Some(p) = cli.drop {
        drop_incoming(p)?;
    }
    let bin_dir = match &cli.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .parent()
            .map(Path::to_path_buf)
            .ok_or("cannot find the binaries' directory")?,
    };
    for b in ["world", "organizer", "pursuer", "evader"] {
        if !bin_dir.join(b).is_file() {
            return Err(format!(
                "{} is missing (cargo build --release -p pursuit)",
                bin_dir.join(b).display()
            ));
        }
    }
    let common = common_flags(cli, &scenario);
    let world_flags: Vec<String> = cli
        .world_flags
        .as_deref()
        .unwrap_or("")
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let scratch = match &cli.keep {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("bench-nodes-{}", std::process::id())),
    };
    let processes = match cli.layout {
        launch::Layout::Process => 2 + scenario.agents.pursuers + scenario.agents.evaders,
        launch::Layout::Composed => {
            2 + u32::from(scenario.agents.pursuers > 0) + u32::from(scenario.agents.evaders > 0)
        }
        launch::Layout::AllInOne => 1,
    };
    println!(
        "node system: `{}` ({}, seed {}), layout {}: {processes} processes ({} pursuers, {} \
         evaders), {} runs, {} cores",
        scenario.name,
        scenario.organizer.case,
        scenario.seed,
        cli.layout.name(),
        scenario.agents.pursuers,
        scenario.agents.evaders,
        cli.runs,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    if let Some(p) = cli.drop {
        println!("the namespace drops each datagram it receives with probability {p}");
    }
    let mut runs = Vec::new();
    for i in 0..cli.runs {
        let dir = scratch.join(format!("run-{}", i + 1));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let plan = Plan {
            bin_dir: &bin_dir,
            common: &common,
            world: &world_flags,
            pursuers: scenario.agents.pursuers,
            evaders: scenario.agents.evaders,
            layout: cli.layout,
            dir: &dir,
            limit: Duration::from_secs_f64(cli.join_timeout_s) + Duration::from_secs(120),
            stagger: Duration::from_millis(cli.stagger_ms),
            agents_first: Duration::from_millis(cli.agents_first_ms),
        };
        let launched = launch::run(&plan).map_err(|e| e.to_string())?;
        let in_process = in_process(&scenario)?;
        let run = measure(i + 1, &launched, in_process)?;
        report::print_run(&run, cli.runs);
        runs.push(run);
        // Let the namespace's sockets and the kernel settle before the next start.
        std::thread::sleep(Duration::from_secs(1));
    }
    report::print_summary(&runs);
    if let Some(path) = &cli.json {
        let text = serde_json::to_string_pretty(&report::json(&scenario, &runs))
            .map_err(|e| e.to_string())?;
        std::fs::write(path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if cli.keep.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    } else {
        println!("logs and stamps in {}", scratch.display());
    }
    Ok(())
}

fn probability(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(p) if (0.0..1.0).contains(&p) => Ok(p),
        _ => Err(format!("`{text}` is not a probability in [0, 1)")),
    }
}

/// Only ever called inside the private namespace ([`in_private_netns`] checked), which is
/// deleted with the rule when the benchmark ends.
fn drop_incoming(p: f64) -> Result<(), String> {
    let status = std::process::Command::new("iptables")
        .args(["-A", "INPUT", "-m", "statistic", "--mode", "random"])
        .args(["--probability", &p.to_string(), "-j", "DROP"])
        .status()
        .map_err(|e| format!("--drop needs iptables (apt-get install iptables): {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("iptables refused the drop rule ({status})"))
    }
}

/// DDS multicasts on, and sends to, every interface it finds: only a namespace with nothing
/// but loopback keeps it on this machine.
fn in_private_netns() -> Result<(), String> {
    let outside = non_loopback_interfaces()?;
    if outside.is_empty() {
        return Ok(());
    }
    Err(format!(
        "this starts DDS processes and must run where only loopback exists (found {}): use \
         launch_scripts/bench_nodes.sh, which runs it in a private network namespace",
        outside.join(", ")
    ))
}

fn non_loopback_interfaces() -> Result<Vec<String>, String> {
    let mut list: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs fills a linked list that freeifaddrs releases; every node is read
    // before that, and ifa_name is a NUL-terminated string owned by the list.
    unsafe {
        if libc::getifaddrs(&mut list) != 0 {
            return Err(format!(
                "cannot list the network interfaces: {}",
                std::io::Error::last_os_error()
            ));
        }
        let mut names = Vec::new();
        let mut cur = list;
        while !cur.is_null() {
            let ifa = &*cur;
            if ifa.ifa_flags & libc::IFF_LOOPBACK as u32 == 0 && !ifa.ifa_name.is_null() {
                let name = std::ffi::CStr::from_ptr(ifa.ifa_name)
                    .to_string_lossy()
                    .into_owned();
                if !names.contains(&name) {
                    names.push(name);
                }
            }
            cur = ifa.ifa_next;
        }
        libc::freeifaddrs(list);
        Ok(names)
    }
}

fn load(cli: &Cli) -> Result<Scenario, String> {
    Scenario::resolve(cli.scenario.as_deref(), cli.case.as_deref(), cli.seed)
}

fn common_flags(cli: &Cli, scenario: &Scenario) -> Vec<String> {
    let mut f = Vec::new();
    if let Some(p) = &cli.scenario {
        let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        f.extend(["--scenario".to_string(), abs.display().to_string()]);
    }
    f.extend([
        "--case".to_string(),
        scenario.organizer.case.name().to_string(),
        "--seed".to_string(),
        scenario.seed.to_string(),
        "--join-timeout-s".to_string(),
        cli.join_timeout_s.to_string(),
    ]);
    if let Some(d) = cli.deadline_ms {
        f.extend(["--deadline-ms".to_string(), d.to_string()]);
    }
    f
}

/// The same episode in one process: enough repetitions for a stable median.
pub struct InProcess {
    pub iterations: u64,
    pub hash: String,
    pub median_ms: f64,
    pub repeats: usize,
}

fn in_process(scenario: &Scenario) -> Result<InProcess, String> {
    const MIN_REPEATS: usize = 5;
    const MIN_TIME: Duration = Duration::from_millis(500);
    let started = Instant::now();
    let mut times = Vec::new();
    let mut last = None;
    while times.len() < MIN_REPEATS || started.elapsed() < MIN_TIME {
        let t = Instant::now();
        let r = experiments::run_episode(scenario, None).map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        last = Some(r);
    }
    let r = last.ok_or("no in-process run")?;
    Ok(InProcess {
        iterations: r.result.iterations,
        hash: r.result.trajectory_hash,
        median_ms: report::percentile(&times, 0.5),
        repeats: times.len(),
    })
}

/// The sampled CPU total at `ns`, linearly between the samples around it.
fn cpu_at(samples: &[(u64, f64)], ns: u64) -> Option<f64> {
    let after = samples.iter().position(|(t, _)| *t >= ns)?;
    let (t1, c1) = samples[after];
    let Some(&(t0, c0)) = after.checked_sub(1).and_then(|i| samples.get(i)) else {
        return Some(c1);
    };
    let f = (ns - t0) as f64 / (t1 - t0).max(1) as f64;
    Some(c0 + f * (c1 - c0))
}

/// One run's figures.
pub struct Run {
    pub index: u32,
    pub world_status: i32,
    pub iterations: Option<u64>,
    pub hash: Option<String>,
    pub missed_moves: Option<u64>,
    pub timeline: timeline::Timeline,
    pub in_process: InProcess,
    pub nodes: Vec<(launch::Node, launch::Usage)>,
    pub wall: Duration,
    /// Nodes started again after a stalled start.
    pub restarted: Vec<String>,
    /// Cores' worth of CPU that other processes used during the run (a noisy machine).
    pub others_cores: Option<f64>,
    /// The nodes' CPU seconds from the join to the last tick (sampled, interpolated).
    pub episode_cpu_s: Option<f64>,
    /// The same from the end of the first tick (the rest of discovery runs into it).
    pub steady_cpu_s: Option<f64>,
    /// The namespace's UDP traffic over the whole run and over the episode (join → last tick).
    pub udp_total: Option<udp::Udp>,
    pub udp_episode: Option<udp::Udp>,
}

fn measure(index: u32, l: &Launched, in_process: InProcess) -> Result<Run, String> {
    // One timeline entry per ROS 2 node, whichever process hosted it.
    let mut stamped = Vec::new();
    for (n, _) in &l.nodes {
        for (name, stamps) in Stamps::read_nodes(&n.stats).map_err(|e| e.to_string())? {
            let node = match name {
                Some(name) => launch::Node::named(&name, n),
                None => n.clone(),
            };
            stamped.push((node, stamps));
        }
    }
    let timeline = timeline::build(l.launched_ns, &stamped);
    let cpu_between = |a: Option<u64>, b: Option<u64>| {
        Some(cpu_at(&l.cpu_samples, b?)? - cpu_at(&l.cpu_samples, a?)?)
    };
    let episode_cpu_s = cpu_between(timeline.joined_ns, timeline.last_tick_ns);
    let steady_cpu_s = cpu_between(timeline.first_tick_ns, timeline.last_tick_ns);
    let udp_episode = timeline
        .joined_ns
        .zip(timeline.last_tick_ns)
        .and_then(|(a, b)| udp::between(&l.udp_samples, a, b));
    let result: Option<serde_json::Value> = std::fs::read_to_string(&l.result)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let field = |k: &str| result.as_ref().and_then(|r| r.get(k).cloned());
    Ok(Run {
        index,
        world_status: l.nodes.first().map_or(-1, |(_, u)| u.status),
        iterations: field("iterations").and_then(|v| v.as_u64()),
        hash: field("trajectory_hash").and_then(|v| v.as_str().map(str::to_string)),
        missed_moves: field("missed_moves").and_then(|v| v.as_u64()),
        timeline,
        in_process,
        nodes: l.nodes.clone(),
        wall: l.wall,
        restarted: l.restarted.clone(),
        episode_cpu_s,
        steady_cpu_s,
        udp_total: l.udp_total,
        udp_episode,
        others_cores: l.machine_busy.map(|busy| {
            let ours: Duration = l.nodes.iter().map(|(_, u)| u.cpu()).sum();
            (busy.as_secs_f64() - ours.as_secs_f64()).max(0.0) / l.wall.as_secs_f64().max(1e-9)
        }),
    })
}
