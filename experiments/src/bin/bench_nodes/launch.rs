//! Starting one episode's processes and reaping them with `wait4`, which hands over each
//! child's own CPU time and peak resident set exactly (no sampling of /proc, nothing lost at
//! exit). A watchdog stops the stragglers once the world is done, and everything at a hard
//! limit, so one stuck node cannot hang the benchmark.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::udp::{self, Udp};
use world::cli::EXIT_STALLED as STALLED;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    World,
    Organizer,
    Pursuer,
    Evader,
}

/// One node process of the episode (in the composed and all-in-one layouts, a process that
/// hosts several ROS 2 nodes; `ids` are its agents).
#[derive(Debug, Clone)]
pub struct Node {
    pub role: Role,
    pub ids: std::ops::Range<u32>,
    pub name: String,
    pub stats: PathBuf,
    pub log: PathBuf,
}

impl Node {
    /// The ROS 2 node `name` hosted by the process `host` (for its timeline).
    pub fn named(name: &str, host: &Node) -> Node {
        let (role, id) = match name.rsplit_once('_') {
            Some(("pursuer", id)) => (Role::Pursuer, id.parse().ok()),
            Some(("evader", id)) => (Role::Evader, id.parse().ok()),
            _ if name == "organizer" => (Role::Organizer, Some(0)),
            _ if name == "world" => (Role::World, Some(0)),
            _ => (host.role, None),
        };
        let ids = id.map_or(host.ids.clone(), |i| i..i + 1);
        Node {
            role,
            ids,
            name: name.to_string(),
            ..host.clone()
        }
    }
}

/// Which processes host the nodes (run_scenario.sh --layout).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Layout {
    /// One process per node: the paper's shape.
    Process,
    /// The world, the organizer, one process for all pursuers and one for all evaders.
    Composed,
    /// The world's process hosts every node.
    AllInOne,
}

impl Layout {
    pub fn name(self) -> &'static str {
        match self {
            Layout::Process => "process",
            Layout::Composed => "composed",
            Layout::AllInOne => "all-in-one",
        }
    }
}

/// What `wait4` reported for a node.
#[derive(Debug, Clone, Copy, Default)]
pub struct Usage {
    pub user: Duration,
    pub system: Duration,
    pub max_rss_kib: u64,
    /// Exit status, or 128 + signal.
    pub status: i32,
    /// When it ended, from the launch.
    pub ended: Duration,
}

impl Usage {
    pub fn cpu(&self) -> Duration {
        self.user + self.system
    }
}

pub struct Plan<'a> {
    pub bin_dir: &'a Path,
    /// Flags every node gets (scenario, case, seed, deadline, join timeout).
    pub common: &'a [String],
    /// Flags for the world only.
    pub world: &'a [String],
    pub pursuers: u32,
    pub evaders: u32,
    pub layout: Layout,
    pub dir: &'a Path,
    /// Everything still running this long after the launch is stopped.
    pub limit: Duration,
    /// Pause between two process starts (0: all at once).
    pub stagger: Duration,
    /// When not zero: the agents' processes start first, the world and the organizer this
    /// long after them (else the world first, as run_scenario.sh starts them).
    pub agents_first: Duration,
}

pub struct Launched {
    /// Nanoseconds since the epoch just before the first process was started.
    pub launched_ns: u64,
    pub nodes: Vec<(Node, Usage)>,
    pub result: PathBuf,
    /// Launch to the last exit.
    pub wall: Duration,
    /// CPU time the whole machine spent busy meanwhile (/proc/stat), the nodes included:
    /// what else ran shows up as the difference.
    pub machine_busy: Option<Duration>,
    /// The nodes' CPU time together, sampled every [`SAMPLE`]: (epoch ns, CPU seconds so far).
    pub cpu_samples: Vec<(u64, f64)>,
    /// The namespace's UDP counters, sampled with the CPU.
    pub udp_samples: Vec<(u64, Udp)>,
    /// The UDP counters' change from the launch to the last exit.
    pub udp_total: Option<Udp>,
    /// The nodes started again because their start stalled (status 75, ros_node::startup),
    /// as run_scenario.sh does.
    pub restarted: Vec<String>,
}

/// What the watchdog sampled: the nodes' CPU seconds and the UDP counters, each at an epoch ns.
type Samples = (Vec<(u64, f64)>, Vec<(u64, Udp)>);

/// How often the watchdog looks at the children (and samples their CPU time).
const SAMPLE: Duration = Duration::from_millis(50);

/// How long the agents may outlive the world (they exit on its final state).
const GRACE: Duration = Duration::from_secs(3);
/// Between SIGTERM and SIGKILL.
const KILL_AFTER: Duration = Duration::from_secs(2);

pub fn run(plan: &Plan<'_>) -> std::io::Result<Launched> {
    let nodes = processes(plan);
    // The order of the starts: the world and organizer after the agents (the pause before
    // the first of them at `hubs_from`), or first as the processes are listed.
    let (order, hubs_from): (Vec<usize>, Option<usize>) = if plan.agents_first.is_zero() {
        ((0..nodes.len()).collect(), None)
    } else {
        let (hubs, agents): (Vec<usize>, Vec<usize>) =
            (0..nodes.len()).partition(|&i| matches!(nodes[i].role, Role::World | Role::Organizer));
        let from = agents.len();
        (agents.into_iter().chain(hubs).collect(), Some(from))
    };
    let result = plan.dir.join("result.json");

    let alive: Arc<Mutex<BTreeMap<i32, usize>>> = Arc::default();
    let world_done = Arc::new(AtomicBool::new(false));
    let all_done = Arc::new(AtomicBool::new(false));
    let busy_before = machine_busy();
    let udp_before = udp::read();
    let started = Instant::now();
    let launched_ns = unix_ns();
    for (k, &i) in order.iter().enumerate() {
        let n = &nodes[i];
        if k > 0 && !plan.stagger.is_zero() {
            std::thread::sleep(plan.stagger);
        }
        if k > 0 && hubs_from == Some(k) {
            std::thread::sleep(plan.agents_first);
        }
        // The reaper starts once every node runs, so no pid can end before it is known.
        match command(plan, n, &result, false).and_then(|mut c| c.spawn()) {
            Ok(child) => {
                alive
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(child.id() as i32, i);
            }
            Err(e) => {
                stop_all(&alive, libc::SIGKILL);
                reap_all(&alive);
                return Err(std::io::Error::new(
                    e.kind(),
                    format!("cannot start {}: {e}", n.name),
                ));
            }
        }
    }

    let watchdog = {
        let alive = Arc::clone(&alive);
        let world_done = Arc::clone(&world_done);
        let all_done = Arc::clone(&all_done);
        let limit = plan.limit;
        let count = nodes.len();
        std::thread::spawn(move || watch(&alive, &world_done, &all_done, started, limit, count))
    };

    let mut usage: Vec<Option<Usage>> = vec![None; nodes.len()];
    let mut restarted = Vec::new();
    loop {
        if alive.lock().unwrap_or_else(|e| e.into_inner()).is_empty() {
            break;
        }
        let Some((pid, status, ru)) = wait_any() else {
            break;
        };
        let ended = started.elapsed();
        let index = alive.lock().unwrap_or_else(|e| e.into_inner()).remove(&pid);
        if let Some(i) = index.filter(|_| {
            exit_code(status) == STALLED
                && restarted.len() < MAX_RESTARTS
                && !world_done.load(Ordering::SeqCst)
        }) {
            let n = &nodes[i];
            if let Ok(child) = command(plan, n, &result, true).and_then(|mut c| c.spawn()) {
                restarted.push(n.name.clone());
                alive
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(child.id() as i32, i);
                continue;
            }
        }
        if let Some(i) = index {
            usage[i] = Some(Usage {
                user: timeval(ru.ru_utime),
                system: timeval(ru.ru_stime),
                // Linux reports ru_maxrss in KiB.
                max_rss_kib: ru.ru_maxrss.max(0) as u64,
                status: exit_code(status),
                ended,
            });
            if nodes[i].role == Role::World {
                world_done.store(true, Ordering::SeqCst);
            }
        }
    }
    let wall = started.elapsed();
    let machine_busy = match (busy_before, self::machine_busy()) {
        (Some(a), Some(b)) => b.checked_sub(a),
        _ => None,
    };
    all_done.store(true, Ordering::SeqCst);
    let (cpu_samples, udp_samples) = watchdog.join().unwrap_or_default();
    let udp_total = match (udp_before, udp::read()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    Ok(Launched {
        launched_ns,
        nodes: nodes
            .into_iter()
            .zip(usage)
            .map(|(n, u)| (n, u.unwrap_or_default()))
            .collect(),
        result,
        wall,
        machine_busy,
        cpu_samples,
        udp_samples,
        udp_total,
        restarted,
    })
}

/// Restarts per run at most, so a node that can never start cannot keep the run going.
const MAX_RESTARTS: usize = 8;

/// utime + stime of a process in seconds, from /proc/<pid>/stat.
fn process_cpu(pid: i32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name may hold spaces; the fields after its closing parenthesis are fixed.
    let rest = &text[text.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    // SAFETY: sysconf has no memory effects.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (hz > 0).then(|| (utime + stime) as f64 / hz as f64)
}

/// Busy CPU time of all cores since boot: the `cpu` line of /proc/stat less idle and iowait.
fn machine_busy() -> Option<Duration> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let line = text.lines().find(|l| l.starts_with("cpu "))?;
    let ticks: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .filter_map(|v| v.parse().ok())
        .collect();
    // user nice system idle iowait irq softirq steal (guest time is inside user).
    let busy: u64 = ticks
        .iter()
        .take(8)
        .enumerate()
        .filter(|(i, _)| *i != 3 && *i != 4)
        .map(|(_, v)| v)
        .sum();
    // SAFETY: sysconf has no memory effects.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (hz > 0).then(|| Duration::from_secs_f64(busy as f64 / hz as f64))
}

/// The epoch clock the nodes stamp their events with.
fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// The processes of the plan's layout, the world first.
fn processes(plan: &Plan<'_>) -> Vec<Node> {
    let node = |role: Role, ids: std::ops::Range<u32>, name: String| Node {
        role,
        ids,
        stats: plan.dir.join(format!("{name}.stats.jsonl")),
        log: plan.dir.join(format!("{name}.log")),
        name,
    };
    let mut nodes = vec![node(Role::World, 0..1, "world".into())];
    match plan.layout {
        Layout::Process => {
            nodes.push(node(Role::Organizer, 0..1, "organizer".into()));
            nodes.extend(
                (0..plan.pursuers).map(|i| node(Role::Pursuer, i..i + 1, format!("pursuer_{i}"))),
            );
            nodes.extend(
                (0..plan.evaders).map(|i| node(Role::Evader, i..i + 1, format!("evader_{i}"))),
            );
        }
        Layout::Composed => {
            nodes.push(node(Role::Organizer, 0..1, "organizer".into()));
            if plan.pursuers > 0 {
                nodes.push(node(Role::Pursuer, 0..plan.pursuers, "pursuers".into()));
            }
            if plan.evaders > 0 {
                nodes.push(node(Role::Evader, 0..plan.evaders, "evaders".into()));
            }
        }
        Layout::AllInOne => {}
    }
    nodes
}

/// The node's command; `again` for a restart, whose output goes after the first start's.
fn command(plan: &Plan<'_>, n: &Node, result: &Path, again: bool) -> std::io::Result<Command> {
    let bin = match n.role {
        Role::World => "world",
        Role::Organizer => "organizer",
        Role::Pursuer => "pursuer",
        Role::Evader => "evader",
    };
    let mut cmd = Command::new(plan.bin_dir.join(bin));
    cmd.args(plan.common)
        .arg("--stats")
        .arg(&n.stats)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(if again {
            File::options().append(true).open(&n.log)?
        } else {
            File::create(&n.log)?
        });
    match n.role {
        Role::World => {
            cmd.arg("--result")
                .arg(result)
                .args(["--progress-every", "0", "--layout", plan.layout.name()])
                .args(plan.world);
        }
        Role::Organizer => {}
        Role::Pursuer | Role::Evader if n.ids.len() == 1 => {
            cmd.arg("--id").arg(n.ids.start.to_string());
        }
        Role::Pursuer | Role::Evader => {
            cmd.arg("--ids")
                .arg(format!("{}-{}", n.ids.start, n.ids.end - 1));
        }
    }
    Ok(cmd)
}

/// Blocks until some child ends; `None` when there are no children left.
fn wait_any() -> Option<(i32, i32, libc::rusage)> {
    loop {
        let mut status = 0;
        // SAFETY: plain out-parameters for the syscall; rusage is valid when zeroed.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        let pid = unsafe { libc::wait4(-1, &mut status, 0, &mut ru) };
        if pid > 0 {
            return Some((pid, status, ru));
        }
        if std::io::Error::last_os_error().raw_os_error() != Some(libc::EINTR) {
            return None;
        }
    }
}

fn exit_code(status: i32) -> i32 {
    if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else if libc::WIFSIGNALED(status) {
        128 + libc::WTERMSIG(status)
    } else {
        -1
    }
}

fn timeval(t: libc::timeval) -> Duration {
    Duration::from_secs(t.tv_sec.max(0) as u64) + Duration::from_micros(t.tv_usec.max(0) as u64)
}

fn stop_all(alive: &Mutex<BTreeMap<i32, usize>>, signal: i32) {
    for pid in alive.lock().unwrap_or_else(|e| e.into_inner()).keys() {
        // SAFETY: signalling our own children by pid.
        unsafe {
            libc::kill(*pid, signal);
        }
    }
}

fn reap_all(alive: &Mutex<BTreeMap<i32, usize>>) {
    while !alive.lock().unwrap_or_else(|e| e.into_inner()).is_empty() {
        match wait_any() {
            Some((pid, _, _)) => {
                alive.lock().unwrap_or_else(|e| e.into_inner()).remove(&pid);
            }
            None => break,
        }
    }
}

/// Every [`SAMPLE`]: samples the children's CPU time (a read of /proc/<pid>/stat each, about
/// 1% of a core for 44 nodes) and checks a few flags: after the world ends the others get
/// [`GRACE`], and at the hard limit everyone is stopped. Returns the CPU samples, where an
/// ended node keeps counting with its last reading, and the UDP counters sampled alongside.
fn watch(
    alive: &Mutex<BTreeMap<i32, usize>>,
    world_done: &AtomicBool,
    all_done: &AtomicBool,
    started: Instant,
    limit: Duration,
    nodes: usize,
) -> Samples {
    let mut udp_samples = Vec::new();
    if let Some(u) = udp::read() {
        udp_samples.push((unix_ns(), u));
    }
    let mut world_ended: Option<Instant> = None;
    let mut termed: Option<Instant> = None;
    let mut last_cpu = vec![0.0f64; nodes];
    let mut samples = Vec::new();
    while !all_done.load(Ordering::SeqCst) {
        std::thread::sleep(SAMPLE);
        let pids: Vec<(i32, usize)> = alive
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .map(|(p, i)| (*p, *i))
            .collect();
        for (pid, i) in pids {
            if let Some(c) = process_cpu(pid) {
                last_cpu[i] = c;
            }
        }
        let now_ns = unix_ns();
        samples.push((now_ns, last_cpu.iter().sum()));
        if let Some(u) = udp::read() {
            udp_samples.push((now_ns, u));
        }
        let now = Instant::now();
        if world_ended.is_none() && world_done.load(Ordering::SeqCst) {
            world_ended = Some(now);
        }
        let overdue = world_ended.is_some_and(|t| now - t > GRACE) || now - started > limit;
        match termed {
            None if overdue => {
                stop_all(alive, libc::SIGTERM);
                termed = Some(now);
            }
            Some(t) if now - t > KILL_AFTER => {
                stop_all(alive, libc::SIGKILL);
                termed = Some(now);
            }
            _ => {}
        }
    }
    (samples, udp_samples)
}
