//! Shared pieces of the system tests: the repository's paths, the release binaries, private
//! network namespaces (every DDS process of a test runs inside one, deleted afterwards even
//! when the test fails), the rclpy virtualenv, and processes that cannot outlive a test.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the repository")
        .to_path_buf()
}

/// A release binary of the workspace (the nodes' come from `pursuit`, nodes/); `tests/run_all.sh`
/// builds them before the tests run.
/// Looked up where cargo put them: `CARGO_TARGET_DIR` when set (as the launch scripts do),
/// else `target/`.
pub fn release_bin(name: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map_or_else(|| repo_root().join("target"), |d| repo_root().join(d));
    let p = target.join("release").join(name);
    assert!(
        p.exists(),
        "{} is missing: run `cargo build --release --workspace --bins` first",
        p.display()
    );
    p
}

/// The rclpy virtualenv made by `launch_scripts/setup_ros_env.sh`.
pub fn venv() -> PathBuf {
    std::env::var_os("PURSUIT_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv"))
}

/// The virtualenv's interpreter, which runs the rclpy helpers of `tests/ros/`.
pub fn venv_python() -> PathBuf {
    venv().join("bin/python")
}

/// Whether the tests that need real ROS 2 (rclpy) and namespaces run. They do unless
/// `PURSUIT_SKIP_ROS_TESTS=1` says otherwise, and then the skip is printed; without the
/// virtualenv or root they fail instead of passing silently, since CI has both.
pub fn ros_tests_enabled(test: &str) -> bool {
    if std::env::var("PURSUIT_SKIP_ROS_TESTS").is_ok_and(|v| v == "1") {
        eprintln!("note: {test} skipped (PURSUIT_SKIP_ROS_TESTS=1)");
        return false;
    }
    assert_can_use_netns();
    let python = venv_python();
    assert!(
        python.exists(),
        "{} is missing: run launch_scripts/setup_ros_env.sh (or set PURSUIT_SKIP_ROS_TESTS=1 to skip \
         the ROS 2 tests)",
        python.display()
    );
    true
}

/// The environment `launch_scripts/ros_env.sh` sets, for running rclpy helpers.
pub fn ros_env(cmd: &mut Command) -> &mut Command {
    let v = venv();
    let path = format!(
        "{}:{}",
        v.join("bin").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    cmd.env("VIRTUAL_ENV", &v)
        .env("PATH", path)
        .env("AMENT_PREFIX_PATH", &v)
        .env("CMAKE_PREFIX_PATH", &v)
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        .env("ROS_VERSION", "2")
        .env("ROS_PYTHON_VERSION", "3")
        .env("ROS_DISTRO", "kilted")
}

/// Whether this test may create namespaces (root with `ip`). Multi-process tests need it; CI
/// runs as root, so there a missing capability is a failure, not a skip.
pub fn assert_can_use_netns() {
    let ok = Command::new("ip")
        .args(["netns", "list"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let root = std::env::var("USER").map(|u| u == "root").unwrap_or(false) || euid_is_root();
    assert!(
        ok && root,
        "multi-process tests need root and `ip netns` (they keep DDS inside a private namespace)"
    );
}

fn euid_is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// A private network namespace with only loopback; deleted (with whatever still runs in it)
/// when dropped.
pub struct Netns {
    name: String,
}

impl Netns {
    pub fn create() -> Netns {
        assert_can_use_netns();
        let out = Command::new("bash")
            .arg(repo_root().join("launch_scripts/netns.sh"))
            .arg("create")
            .output()
            .expect("run netns.sh");
        assert!(
            out.status.success(),
            "netns.sh create failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let name = String::from_utf8_lossy(&out.stdout).trim().to_string();
        assert!(!name.is_empty(), "netns.sh create printed no name");
        Netns { name }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The processes still running inside the namespace.
    pub fn pids(&self) -> Vec<u32> {
        netns_pids(&self.name)
    }

    /// A command that runs `program` inside the namespace.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.name]).arg(program);
        c
    }

    /// From now on the namespace drops each datagram it receives with probability
    /// `probability` (an iptables `statistic` rule on INPUT; loopback traffic passes INPUT
    /// once per datagram, so a dropped multicast sample is lost to every reader). The rule
    /// lives and dies with the namespace. Needs iptables (tests/run_all.sh installs it).
    pub fn drop_incoming(&self, probability: f64) {
        let p = format!("{probability}");
        let out = self
            .command("iptables")
            .args(["-A", "INPUT", "-m", "statistic", "--mode", "random"])
            .args(["--probability", &p, "-j", "DROP"])
            .output()
            .unwrap_or_else(|e| {
                panic!("cannot run iptables ({e}); tests/run_all.sh installs it (apt-get install iptables)")
            });
        assert!(
            out.status.success(),
            "iptables refused the drop rule: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// How many datagrams the [`Netns::drop_incoming`] rule has dropped so far.
    pub fn dropped(&self) -> u64 {
        let out = self
            .command("iptables")
            .args(["-n", "-v", "-x", "-L", "INPUT"])
            .output()
            .expect("run iptables");
        // Rows after the two header lines: pkts bytes target ...
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .skip(2)
            .filter(|l| l.split_whitespace().nth(2) == Some("DROP"))
            .filter_map(|l| l.split_whitespace().next()?.parse::<u64>().ok())
            .sum()
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(repo_root().join("launch_scripts/netns.sh"))
            .args(["delete", &self.name])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
    }
}

/// The processes running inside the namespace `name`.
pub fn netns_pids(name: &str) -> Vec<u32> {
    Command::new("ip")
        .args(["netns", "pids", name])
        .stderr(Stdio::null())
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .split_whitespace()
                .filter_map(|p| p.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

/// Whether a namespace of that name exists.
pub fn netns_exists(name: &str) -> bool {
    Command::new("ip")
        .args(["netns", "list"])
        .output()
        .is_ok_and(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.split_whitespace().next() == Some(name))
        })
}

/// A child process killed when dropped, so a failing test leaves nothing running.
pub struct Guarded(pub Child);

impl Guarded {
    pub fn spawn(cmd: &mut Command) -> Guarded {
        Guarded(
            cmd.spawn()
                .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}")),
        )
    }

    pub fn pid(&self) -> u32 {
        self.0.id()
    }

    /// The exit status, if the process has ended.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        self.0.try_wait().ok().flatten()
    }

    /// Waits up to `limit`; stops the process and panics when it is exceeded: SIGTERM first,
    /// so that a launcher's cleanup runs (run_scenario.sh stops its nodes and deletes its
    /// namespace on the way out), then SIGKILL after 10 s.
    pub fn wait_for(&mut self, limit: Duration, what: &str) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.0.try_wait().expect("wait on child") {
                return status;
            }
            if start.elapsed() > limit {
                self.stop();
                panic!("{what} did not finish within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// SIGTERM, and SIGKILL if the process is still there 10 s later.
    pub fn stop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Guarded {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// A scratch directory removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("pursuit-{tag}-{}-{}", std::process::id(), nanos()));
        std::fs::create_dir_all(&dir).expect("create scratch dir");
        Scratch(dir)
    }

    pub fn path(&self, file: &str) -> PathBuf {
        self.0.join(file)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("PURSUIT_KEEP_SCRATCH").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn nanos() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0)
}

/// Reads a result JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// Checks a world node's result JSON against the in-process result of the same episode:
/// every field equal but `timing`, which holds wall-clock figures and is the node's alone
/// (only its shape is checked). `lower_bound` is not compared either: the in-process runner
/// keeps it beside the shared result, so `in_process` has none.
pub fn assert_same_result(
    node: &serde_json::Value,
    in_process: &world::EpisodeResult,
    scenario: &world::Scenario,
) {
    assert_same_result_split(node, in_process, scenario, None);
}

/// [`assert_same_result`] for a composed run whose agents were started in processes of at
/// most `per_process` nodes (run_scenario.sh --per-process; None: all of a role in one).
pub fn assert_same_result_split(
    node: &serde_json::Value,
    in_process: &world::EpisodeResult,
    scenario: &world::Scenario,
    per_process: Option<u32>,
) {
    assert_eq!(
        node["missed_moves"], 0,
        "a node missed a tick deadline: {node}"
    );
    let mut got = node
        .as_object()
        .unwrap_or_else(|| panic!("the result is not a JSON object: {node}"))
        .clone();
    let timing = got
        .remove("timing")
        .unwrap_or_else(|| panic!("no timing in the node's result: {node}"));
    let processes = match timing["layout"].as_str() {
        Some("process") => 2 + scenario.agents.pursuers + scenario.agents.evaders,
        Some("composed") => {
            let parts = |n: u32| per_process.map_or(1, |per| n.div_ceil(per).max(1));
            2 + parts(scenario.agents.pursuers) + parts(scenario.agents.evaders)
        }
        Some("all-in-one") => 1,
        other => panic!("unknown layout {other:?}: {timing}"),
    };
    assert_eq!(timing["processes"], processes, "{timing}");
    assert!(
        timing["join_s"].as_f64().is_some_and(|s| s >= 0.0),
        "{timing}"
    );
    if in_process.iterations > 0 {
        assert!(timing["first_tick_ms"].as_f64().is_some(), "{timing}");
    }
    if in_process.iterations > 1 {
        assert!(
            timing["ticks_per_s"].as_f64().is_some_and(|r| r > 0.0),
            "{timing}"
        );
    }
    let want = serde_json::to_value(in_process).expect("the result serialises");
    assert_eq!(
        serde_json::Value::Object(got),
        want,
        "the node's result differs from the in-process result"
    );
}

/// Runs `launch_scripts/run_scenario.sh` with `args` (inside its own namespace via `--netns`)
/// and returns (exit status, stdout, stderr).
pub fn run_scenario(args: &[&str], limit: Duration) -> (ExitStatus, String, String) {
    run_scenario_env(args, &[], limit)
}

/// [`run_scenario`] with these environment variables set for the launcher and every node.
pub fn run_scenario_env(
    args: &[&str],
    env: &[(&str, &str)],
    limit: Duration,
) -> (ExitStatus, String, String) {
    assert_can_use_netns();
    let mut cmd = Command::new("bash");
    cmd.arg(repo_root().join("launch_scripts/run_scenario.sh"))
        .arg("--netns")
        .args(args)
        .envs(env.iter().copied());
    run_launcher(cmd, limit)
}

/// Runs `launch_scripts/run_scenario.sh` with `args` inside `netns`, a namespace the caller
/// prepared (e.g. with a packet-drop rule), and returns (exit status, stdout, stderr).
pub fn run_scenario_in(
    netns: &Netns,
    args: &[&str],
    limit: Duration,
) -> (ExitStatus, String, String) {
    let mut cmd = netns.command("bash");
    cmd.arg(repo_root().join("launch_scripts/run_scenario.sh"))
        .args(args);
    run_launcher(cmd, limit)
}

fn run_launcher(mut cmd: Command, limit: Duration) -> (ExitStatus, String, String) {
    let out_dir = Scratch::new("launch-log");
    let stdout = std::fs::File::create(out_dir.path("stdout")).unwrap();
    let stderr = std::fs::File::create(out_dir.path("stderr")).unwrap();
    cmd.stdin(Stdio::null()).stdout(stdout).stderr(stderr);
    let mut child = Guarded::spawn(&mut cmd);
    let status = child.wait_for(limit, "run_scenario.sh");
    let read = |f: &str| std::fs::read_to_string(out_dir.path(f)).unwrap_or_default();
    (status, read("stdout"), read("stderr"))
}
