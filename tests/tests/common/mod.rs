//! What the ROS 2 system tests share: a fleet of processes inside one private network
//! namespace (nodes and rclpy helpers, each with its log file), the episode's command-line
//! flags, and the in-process run a DDS run is compared with.
//!
//! Every test file compiles this module on its own and uses a different part of it.
#![allow(dead_code)]

use experiments::{run_episode, EpisodeRun};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use system_tests::{release_bin, repo_root, ros_env, venv_python, Guarded, Netns, Scratch};
use world::cli::EXIT_STALLED;
use world::{Case, Scenario};

/// One episode's selection, as every node must be given it.
#[derive(Debug, Clone)]
pub struct Episode {
    pub scenario_file: PathBuf,
    pub scenario: Scenario,
    pub case: Case,
    pub seed: u64,
}

impl Episode {
    pub fn new(scenario_file: &Path, case: Case, seed: u64) -> Episode {
        let mut scenario = Scenario::load(scenario_file).expect("test scenario loads");
        scenario.organizer.case = case;
        scenario.seed = seed;
        Episode {
            scenario_file: scenario_file.to_path_buf(),
            scenario,
            case,
            seed,
        }
    }

    /// A shipped scenario file, e.g. `scenarios/small.toml`.
    pub fn shipped(file: &str, case: Case, seed: u64) -> Episode {
        Episode::new(&repo_root().join(file), case, seed)
    }

    pub fn pursuers(&self) -> u32 {
        self.scenario.agents.pursuers
    }

    pub fn evaders(&self) -> u32 {
        self.scenario.agents.evaders
    }

    /// `--scenario`, `--case` and `--seed`, then `extra`.
    pub fn args(&self, extra: &[&str]) -> Vec<String> {
        let mut a = vec![
            "--scenario".to_string(),
            self.scenario_file.display().to_string(),
            "--case".to_string(),
            self.case.name().to_string(),
            "--seed".to_string(),
            self.seed.to_string(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    }

    /// The same episode in one process: its result and its trace lines (header first).
    pub fn in_process(&self) -> (EpisodeRun, Vec<serde_json::Value>) {
        let mut trace = Vec::new();
        let result = run_episode(&self.scenario, Some(&mut trace)).expect("in-process run");
        let lines = String::from_utf8(trace)
            .expect("trace is UTF-8")
            .lines()
            .map(|l| serde_json::from_str(l).expect("trace line is JSON"))
            .collect();
        (result, lines)
    }
}

/// A scenario file in `dir`: the shipped `small.toml` with `max_iterations` replaced, so that
/// an episode whose agents stop answering ends in bounded time.
pub fn small_with_cap(dir: &Scratch, max_iterations: u64) -> PathBuf {
    let text = std::fs::read_to_string(repo_root().join("scenarios/small.toml"))
        .expect("read scenarios/small.toml");
    let mut replaced = false;
    let text: String = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("max_iterations") {
                replaced = true;
                format!("max_iterations = {max_iterations}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(replaced, "scenarios/small.toml has no max_iterations line");
    let path = dir.path(&format!("small_cap{max_iterations}.toml"));
    std::fs::write(&path, text + "\n").expect("write the scenario copy");
    path
}

struct Proc {
    name: String,
    child: Guarded,
    status: Option<ExitStatus>,
    /// A node binary's program and arguments, to start it again when its start stalls.
    node: Option<(PathBuf, Vec<String>)>,
    /// How often it was started again.
    restarts: u32,
}

/// How often a node whose start stalled is started again, as `run_scenario.sh` does.
const STALL_RESTARTS: u32 = 2;

/// Processes of one test inside one namespace. Dropping it kills what still runs, deletes
/// the namespace (and whatever was left in it) and removes the logs, in that order (fields
/// drop in declaration order).
pub struct Fleet {
    procs: Vec<Proc>,
    pub ns: Netns,
    pub dir: Scratch,
    /// Environment variables set for every process started from now on (a secured run's
    /// `ROS_SECURITY_*`).
    pub env: Vec<(String, String)>,
}

impl Fleet {
    pub fn new(tag: &str) -> Fleet {
        Fleet {
            procs: Vec::new(),
            ns: Netns::create(),
            dir: Scratch::new(tag),
            env: Vec::new(),
        }
    }

    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.path(file)
    }

    /// Starts a node binary (`world`, `organizer`, `pursuer`, `evader`) as `name`: stderr in
    /// `<name>.log`, stdout in `<name>.out`. A node whose start stalls ends with
    /// [`EXIT_STALLED`] (ros_node::startup: a RustDDS deadlock, docs/UPSTREAM.md) and is
    /// started again, twice at most, as the launch scripts do; its log says so.
    pub fn node(&mut self, name: &str, bin: &str, args: &[String]) {
        let program = release_bin(bin);
        let mut cmd = self.ns.command(&program);
        cmd.args(args);
        self.spawn(name, cmd);
        self.proc(name).node = Some((program, args.to_vec()));
    }

    /// Starts `tests/ros/<script>` with the virtualenv's interpreter and environment.
    pub fn python(&mut self, name: &str, script: &str, args: &[String]) {
        let mut cmd = self.ns.command(venv_python());
        cmd.arg(repo_root().join("tests/ros").join(script))
            .args(args);
        ros_env(&mut cmd);
        self.spawn(name, cmd);
    }

    /// Starts `program` with `args` as `name`, like [`Self::node`], for a binary that is not
    /// a release binary of the workspace (a test's own, `env!("CARGO_BIN_EXE_..")`).
    pub fn program(&mut self, name: &str, program: &Path, args: &[String]) {
        let mut cmd = self.ns.command(program);
        cmd.args(args);
        self.spawn(name, cmd);
    }

    fn spawn(&mut self, name: &str, cmd: Command) {
        assert!(
            self.procs.iter().all(|p| p.name != name),
            "two processes named {name}"
        );
        let child = self.start(name, cmd);
        self.procs.push(Proc {
            name: name.to_string(),
            child,
            status: None,
            node: None,
            restarts: 0,
        });
    }

    /// Starts `cmd` with its output appended to `name`'s logs.
    fn start(&self, name: &str, mut cmd: Command) -> Guarded {
        cmd.envs(self.env.iter().map(|(k, v)| (k, v)));
        let log = |file: String| {
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(self.path(&file))
                .expect("open log")
        };
        cmd.stdin(Stdio::null())
            .stdout(log(format!("{name}.out")))
            .stderr(log(format!("{name}.log")));
        Guarded::spawn(&mut cmd)
    }

    fn proc(&mut self, name: &str) -> &mut Proc {
        self.procs
            .iter_mut()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("no process named {name}"))
    }

    /// The exit status if `name` has ended (a node whose start stalled is started again
    /// instead, see [`Self::node`]).
    pub fn status(&mut self, name: &str) -> Option<ExitStatus> {
        self.supervise();
        self.proc(name).status
    }

    /// Notes every process that has ended, and starts again each node whose start stalled
    /// (while the others wait on it, whichever process a test is waiting for).
    fn supervise(&mut self) {
        for i in 0..self.procs.len() {
            let p = &mut self.procs[i];
            if p.status.is_none() {
                p.status = p.child.try_status();
            }
            let stalled = p.status.and_then(|s| s.code()) == Some(EXIT_STALLED);
            let Some((program, args)) = (stalled && p.restarts < STALL_RESTARTS)
                .then(|| p.node.clone())
                .flatten()
            else {
                continue;
            };
            let name = p.name.clone();
            let mut cmd = self.ns.command(&program);
            cmd.args(&args);
            // What the stalled start left (with PURSUIT_STALL_BACKTRACES, every thread's
            // backtrace) goes to the test's output: the logs go with the fleet.
            eprintln!(
                "fleet: {name} stalled at start-up; starting it again. Its log:\n{}",
                self.log(&name)
            );
            self.note(&name, "stalled at start-up; starting it again");
            let child = self.start(&name, cmd);
            let p = &mut self.procs[i];
            p.child = child;
            p.status = None;
            p.restarts += 1;
        }
    }

    /// Appends a line of the fleet's own to `name`'s stderr log.
    fn note(&self, name: &str, text: &str) {
        use std::io::Write;
        let log = self.path(&format!("{name}.log"));
        if let Ok(mut f) = std::fs::OpenOptions::new().append(true).open(log) {
            let _ = writeln!(f, "fleet: {name} {text}");
        }
    }

    /// How often `name` was started again after a stalled start.
    pub fn restarts(&mut self, name: &str) -> u32 {
        self.proc(name).restarts
    }

    /// Waits for `name` to end; panics with every log's tail when `limit` passes.
    pub fn wait(&mut self, name: &str, limit: Duration) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = self.status(name) {
                return s;
            }
            if start.elapsed() > limit {
                panic!("{name} did not end within {limit:?}\n{}", self.context());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Waits for every process; returns each one's status, in start order.
    pub fn wait_all(&mut self, limit: Duration) -> Vec<(String, ExitStatus)> {
        let start = Instant::now();
        let names: Vec<String> = self.procs.iter().map(|p| p.name.clone()).collect();
        names
            .into_iter()
            .map(|n| {
                let left = limit.saturating_sub(start.elapsed());
                let s = self.wait(&n, left);
                (n, s)
            })
            .collect()
    }

    /// SIGKILL, as a crash would: no clean DDS shutdown, no goodbye.
    pub fn kill9(&mut self, name: &str) {
        let pid = self.proc(name).child.pid();
        let ok = Command::new("kill")
            .args(["-9", &pid.to_string()])
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill -9 {name} ({pid}) failed");
    }

    pub fn pid(&mut self, name: &str) -> u32 {
        self.proc(name).child.pid()
    }

    /// A process's stderr so far.
    pub fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(&format!("{name}.log"))).unwrap_or_default()
    }

    /// A process's stdout so far.
    pub fn out(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(&format!("{name}.out"))).unwrap_or_default()
    }

    /// A helper's JSON report on stdout.
    pub fn out_json(&self, name: &str) -> serde_json::Value {
        let text = self.out(name);
        serde_json::from_str(&text).unwrap_or_else(|e| {
            panic!(
                "{name} printed no JSON report ({e}):\n{text}\n{}",
                self.context()
            )
        })
    }

    /// Waits until `file` exists, while `writer` (the process that makes it) still runs.
    pub fn wait_for_file(&mut self, file: &Path, writer: &str, limit: Duration) {
        let start = Instant::now();
        while !file.exists() {
            if let Some(s) = self.status(writer) {
                panic!(
                    "{writer} ended ({s}) before writing {}\n{}",
                    file.display(),
                    self.context()
                );
            }
            if start.elapsed() > limit {
                panic!(
                    "{} did not appear within {limit:?}\n{}",
                    file.display(),
                    self.context()
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The last lines of every log, for failure messages.
    pub fn context(&self) -> String {
        let mut s = format!("logs in {}", self.dir.0.display());
        for p in &self.procs {
            for (kind, text) in [("stderr", self.log(&p.name)), ("stdout", self.out(&p.name))] {
                let lines: Vec<&str> = text.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let tail = &lines[lines.len().saturating_sub(12)..];
                s.push_str(&format!("\n--- {} {kind} (last {}):\n", p.name, tail.len()));
                s.push_str(&tail.join("\n"));
            }
        }
        s
    }
}

/// The node binary of an agent name such as `pursuer_3`, and its `--id`.
pub fn agent_bin(name: &str) -> (&'static str, String) {
    let (role, id) = name.rsplit_once('_').expect("agent names are role_id");
    let bin = match role {
        "pursuer" => "pursuer",
        "evader" => "evader",
        other => panic!("no agent role {other}"),
    };
    (bin, id.to_string())
}

/// Starts the world, the organizer and every agent of `episode` but those in `skip`, each
/// with `common` after the episode flags; `world_extra` goes to the world only and
/// `ros_args(name)` supplies each node's ROS arguments (empty for none).
pub fn start_nodes(
    fleet: &mut Fleet,
    episode: &Episode,
    common: &[&str],
    world_extra: &[String],
    skip: &[&str],
    ros_args: &dyn Fn(&str) -> Vec<String>,
) {
    let with = |name: &str, extra: &[String]| -> Vec<String> {
        let mut a = episode.args(common);
        a.extend_from_slice(extra);
        a.extend(ros_args(name));
        a
    };
    fleet.node("world", "world", &with("world", world_extra));
    fleet.node("organizer", "organizer", &with("organizer", &[]));
    for name in agent_names(episode) {
        if skip.contains(&name.as_str()) {
            continue;
        }
        let (bin, id) = agent_bin(&name);
        fleet.node(&name, bin, &with(&name, &["--id".to_string(), id]));
    }
}

/// `pursuer_0.., evader_0..` of the episode.
pub fn agent_names(episode: &Episode) -> Vec<String> {
    (0..episode.pursuers())
        .map(|i| format!("pursuer_{i}"))
        .chain((0..episode.evaders()).map(|i| format!("evader_{i}")))
        .collect()
}

/// Reads a JSON-lines file.
pub fn read_jsonl(path: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| panic!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

/// Asserts that the namespace holds no process any more (nothing outlived the episode).
pub fn assert_no_orphans(fleet: &Fleet) {
    let left = fleet.ns.pids();
    assert!(
        left.is_empty(),
        "processes left in the namespace after the episode: {left:?}\n{}",
        fleet.context()
    );
}
