//! A deadline on a node process's start, from its first line of code to its nodes being up.
//!
//! A launch of the paper's 44 processes once failed because one pursuer never got going: its
//! log stayed empty (it never reached "node up"), and the world gave up after its 60 s join
//! timeout. Whatever blocks there (it happened once in about fifty launches on a loaded
//! machine, inside the DDS participant's or the node's creation, where RustDDS and ros2-client
//! spawn their threads and wait for them), a process that is not up long after every other
//! one will not come up. So a watch thread ends it with [`EXIT_STALLED`] and one line that
//! names the stage it was stuck in; the launchers (`run_scenario.sh`, `bench_nodes`) start a
//! process that ended so again, and the new one still joins well within the join timeout.
//! A normal start takes under 5 s even on a machine loaded 15-fold.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a process may take from its start to its nodes being up.
pub const STARTUP_DEADLINE: Duration = Duration::from_secs(20);

/// What each node beyond the first adds to the deadline of a process hosting several (about
/// ten times what one takes on a quiet machine, [`crate::launch::NODE_PACING`] included).
pub const PER_NODE: Duration = Duration::from_millis(250);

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
}

impl Stage {
    fn from_u8(v: u8) -> Self {
        match v {
            1 => Stage::Participant,
            2 => Stage::Nodes,
            _ => Stage::Setup,
        }
    }

    fn doing(self) -> &'static str {
        match self {
            Stage::Setup => "setting up (flags, environment, logging)",
            Stage::Participant => "creating its DDS participant",
            Stage::Nodes => "creating its ROS 2 nodes",
        }
    }
}

/// The watch on one process's start (see the module docs). Cloning shares it.
#[derive(Debug, Clone)]
pub struct StartupWatch {
    stage: Arc<AtomicU8>,
    up: Arc<AtomicBool>,
    /// Milliseconds added to the deadline ([`Self::allow`]).
    extra_ms: Arc<AtomicU64>,
}

impl StartupWatch {
    /// Starts the watch on the process `process` (its name in the line it would print).
    pub fn arm(process: &str, deadline: Duration) -> Self {
        let watch = Self {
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

    pub fn stage(&self, stage: Stage) {
        self.stage.store(stage as u8, Ordering::SeqCst);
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
    // SAFETY: write(2) of a valid buffer to fd 2, then _exit, which never returns.
    unsafe {
        libc::write(2, line.as_ptr().cast(), line.len());
        libc::_exit(EXIT_STALLED);
    }
}

/// Fault injection for the tests of the watch: `PURSUIT_FAULT_STALL_STARTUP=NAME:MARKER` makes
/// the process named `NAME` stall before its participant as long as the file `MARKER` does not
/// exist — it creates the file first, so the process started again goes through. Unset in
/// every normal run.
pub fn injected_stall(process: &str) {
    let Ok(spec) = std::env::var("PURSUIT_FAULT_STALL_STARTUP") else {
        return;
    };
    let Some((name, marker)) = spec.split_once(':') else {
        return;
    };
    if name == process && std::fs::File::create_new(marker).is_ok() {
        tracing::warn!("PURSUIT_FAULT_STALL_STARTUP: stalling the start of {process}");
        loop {
            std::thread::park();
        }
    }
}
