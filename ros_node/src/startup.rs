//! A deadline on a node process's start, from its first line of code to its nodes and their
//! DDS endpoints being up.
//!
//! A launch of the paper's 44 processes once failed because one pursuer never got going: its
//! log stayed empty (it never reached "node up"), and the world gave up after its 60 s join
//! timeout. A process hosting a pursuer and the organizer standing by beside it (organizer
//! failover) stalled in the same way a little later: both nodes up, then nothing, its hello
//! never sent, its own join timeout never reached — its event loop blocked in RustDDS, most
//! likely while the pump made the nodes' endpoints (docs/RELIABILITY.md). Whatever blocks a
//! start (setup, the participant, the nodes, their endpoints), a process that is not up long
//! after every other one will not come up. So a watch thread ends it with [`EXIT_STALLED`] and
//! one line that names the stage it was stuck in (with `PURSUIT_STALL_BACKTRACES` set, every
//! thread's backtrace too); the launchers (`run_scenario.sh`, `bench_nodes`, the system tests'
//! fleet) start a process that ended so again, and the new one still joins well within the
//! join timeout. A normal start takes under 5 s even on a machine loaded 15-fold.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a process may take from its start to its nodes being up.
pub const STARTUP_DEADLINE: Duration = Duration::from_secs(20);

/// What each node beyond the first adds to the deadline of a process hosting several (about
/// ten times what one node and its endpoints take on a quiet machine, both
/// [`crate::launch::NODE_PACING`]s included).
pub const PER_NODE: Duration = Duration::from_millis(500);

pub use world::cli::EXIT_STALLED;

/// Where a start is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Stage {
    /// Flags, environment, logging, scenario.
    Setup = 0,
    /// Creating the DDS participant.
    Participant = 1,
    /// Creating the ROS 2 node(s) on it.
    Nodes = 2,
    /// Creating the nodes' DDS readers and writers of the protocol (the pump).
    Endpoints = 3,
}

impl Stage {
    fn from_u8(v: u8) -> Self {
        match v {
            1 => Stage::Participant,
            2 => Stage::Nodes,
            3 => Stage::Endpoints,
            _ => Stage::Setup,
        }
    }

    fn doing(self) -> &'static str {
        match self {
            Stage::Setup => "setting up (flags, environment, logging)",
            Stage::Participant => "creating its DDS participant",
            Stage::Nodes => "creating its ROS 2 nodes",
            Stage::Endpoints => "creating its DDS endpoints",
        }
    }
}

/// The watch on one process's start (see the module docs). Cloning shares it.
#[derive(Debug, Clone)]
pub struct StartupWatch {
    /// The process's name, as its line says it.
    process: Arc<str>,
    stage: Arc<AtomicU8>,
    up: Arc<AtomicBool>,
    /// Milliseconds added to the deadline ([`Self::allow`]).
    extra_ms: Arc<AtomicU64>,
}

impl StartupWatch {
    /// Starts the watch on the process `process` (its name in the line it would print).
    pub fn arm(process: &str, deadline: Duration) -> Self {
        let watch = Self {
            process: process.into(),
            stage: Arc::new(AtomicU8::new(Stage::Setup as u8)),
            up: Arc::new(AtomicBool::new(false)),
            extra_ms: Arc::new(AtomicU64::new(0)),
        };
        let seen = watch.clone();
        let process = process.to_string();
        let armed = Instant::now();
        let spawned = std::thread::Builder::new()
            .name("startup-watch".into())
            .spawn(move || {
                while !seen.up.load(Ordering::SeqCst) {
                    let extra = Duration::from_millis(seen.extra_ms.load(Ordering::SeqCst));
                    let left = (deadline + extra).saturating_sub(armed.elapsed());
                    if left.is_zero() {
                        let stage = Stage::from_u8(seen.stage.load(Ordering::SeqCst));
                        stalled(&process, deadline + extra, stage);
                    }
                    std::thread::park_timeout(left.min(Duration::from_millis(500)));
                }
            });
        if let Err(e) = spawned {
            // Without the watch the process runs as it did before it existed.
            tracing::warn!("no start-up watch: {e}");
        }
        watch
    }

    /// The process goes on to `stage` (where a test's fault may stall it:
    /// [`injected_stall`]).
    pub fn stage(&self, stage: Stage) {
        self.stage.store(stage as u8, Ordering::SeqCst);
        injected_stall(&self.process, stage);
    }

    /// More time for the start (a process about to make many nodes).
    pub fn allow(&self, more: Duration) {
        self.extra_ms
            .fetch_add(more.as_millis() as u64, Ordering::SeqCst);
    }

    /// The process's nodes are up: the watch ends.
    pub fn up(&self) {
        self.up.store(true, Ordering::SeqCst);
    }
}

/// Ends the process with [`EXIT_STALLED`]. The line goes straight to stderr with one write,
/// and the process ends without running exit handlers: whatever is stuck may hold the locks
/// that the standard library's stderr or exit would take.
fn stalled(process: &str, deadline: Duration, stage: Stage) -> ! {
    let line = format!(
        "{process}: start-up stalled for {} s while {}; exiting with status {EXIT_STALLED} so \
         that the launcher starts it again\n",
        deadline.as_secs_f64().round(),
        stage.doing()
    );
    // SAFETY: write(2) of a valid buffer to fd 2.
    unsafe {
        libc::write(2, line.as_ptr().cast(), line.len());
    }
    dump_threads();
    // SAFETY: _exit never returns.
    unsafe { libc::_exit(EXIT_STALLED) }
}

/// With `PURSUIT_STALL_BACKTRACES` set (a diagnosis, off in every normal run), every thread's
/// backtrace, from `gdb` attached to this process, onto stderr before the process ends: what
/// each thread of RustDDS and ros2-client was waiting for when the start stalled. A child
/// process does it (a stuck process cannot unwind its own threads); a missing gdb leaves a
/// line saying so.
fn dump_threads() {
    if std::env::var_os("PURSUIT_STALL_BACKTRACES").is_none() {
        return;
    }
    use std::os::fd::AsFd;
    use std::process::{Command, Stdio};
    let pid = std::process::id().to_string();
    // gdb's report onto stderr too, beside the line above (no lock taken: a new descriptor).
    let onto_stderr = std::io::stderr().as_fd().try_clone_to_owned();
    let dumped = onto_stderr.and_then(|fd| {
        Command::new("gdb")
            .args(["-p", &pid, "-batch", "-nx", "-ex", "thread apply all bt"])
            .stdin(Stdio::null())
            .stdout(Stdio::from(fd))
            .stderr(Stdio::inherit())
            .status()
    });
    if let Err(e) = dumped {
        let line = format!("no thread backtraces (gdb: {e})\n");
        // SAFETY: write(2) of a valid buffer to fd 2.
        unsafe {
            libc::write(2, line.as_ptr().cast(), line.len());
        }
    }
}

/// Fault injection for the tests of the watch: `PURSUIT_FAULT_STALL_STARTUP=NAME:MARKER` makes
/// the process named `NAME` stall as it goes on to the stage `PURSUIT_FAULT_STALL_STAGE`
/// (`participant`, the default, or `endpoints`) as long as the file `MARKER` does not exist —
/// it creates the file first, so the process started again goes through. Unset in every
/// normal run.
fn injected_stall(process: &str, stage: Stage) {
    let Ok(spec) = std::env::var("PURSUIT_FAULT_STALL_STARTUP") else {
        return;
    };
    let Some((name, marker)) = spec.split_once(':') else {
        return;
    };
    let at = match std::env::var("PURSUIT_FAULT_STALL_STAGE").as_deref() {
        Ok("endpoints") => Stage::Endpoints,
        _ => Stage::Participant,
    };
    if name == process && stage == at && std::fs::File::create_new(marker).is_ok() {
        tracing::warn!("PURSUIT_FAULT_STALL_STARTUP: stalling the start of {process}");
        loop {
            std::thread::park();
        }
    }
}
