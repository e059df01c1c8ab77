//! `experiments bench --scale FILE`: what one episode of each case costs on a large scenario,
//! against the paper's scenario measured in the same run (docs/BENCHMARKS.md, "Scale").
//!
//! Each episode runs in a child process (`experiments run`), so that its peak resident set
//! is its own: the kernel reports it with the child's CPU time when the child is reaped
//! (`wait4`), and an episode's memory is not hidden by the one before it. Figures only; the
//! targets (50 iterations/s, 500 MB) are for the reader to compare.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use world::Case;

/// One child's episode.
struct Measured {
    iterations: u64,
    wall: Duration,
    cpu: Duration,
    peak_rss_mb: f64,
}

fn timeval(t: libc::timeval) -> Duration {
    Duration::from_secs(t.tv_sec.max(0) as u64) + Duration::from_micros(t.tv_usec.max(0) as u64)
}

fn measure(scenario: &Path, case: Case) -> Result<Measured, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let started = Instant::now();
    let child = Command::new(exe)
        .args(["run", "--case", case.name(), "--scenario"])
        .arg(scenario)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("cannot start an episode: {e}"))?;
    let pid = child.id() as libc::pid_t;
    let mut out = String::new();
    if let Some(mut stdout) = child.stdout {
        std::io::Read::read_to_string(&mut stdout, &mut out)
            .map_err(|e| format!("cannot read the episode's result: {e}"))?;
    }
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of the plain C struct.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: waits for our own child, writing into the two locals above.
        let got = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
        if got == pid {
            break;
        }
        if std::io::Error::last_os_error().raw_os_error() != Some(libc::EINTR) {
            return Err("lost the episode's process".into());
        }
    }
    let wall = started.elapsed();
    if !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        return Err(format!("{}: the episode failed", case.name()));
    }
    let result: serde_json::Value =
        serde_json::from_str(&out).map_err(|e| format!("the episode's result: {e}"))?;
    let iterations = result["iterations"]
        .as_u64()
        .ok_or("the episode's result has no iterations")?;
    Ok(Measured {
        iterations,
        wall,
        cpu: timeval(ru.ru_utime) + timeval(ru.ru_stime),
        // ru_maxrss is in KiB on Linux.
        peak_rss_mb: ru.ru_maxrss as f64 / 1024.0,
    })
}

fn rate(iterations: u64, d: Duration) -> f64 {
    iterations as f64 / d.as_secs_f64().max(1e-9)
}

/// One episode per case of `baseline` (the paper's scenario) and of `large`, each case's cost
/// per iteration as a ratio to the baseline's.
pub fn run(baseline: &Path, large: &Path) -> Result<(), String> {
    println!(
        "{:<13} {:>10} {:>6} {:>8} {:>8} {:>9} {:>9} {:>9} {:>10}",
        "case",
        "scenario",
        "iter",
        "wall s",
        "cpu s",
        "it/s wall",
        "it/s cpu",
        "peak MB",
        "cpu/it x"
    );
    for case in Case::ALL {
        let base = measure(baseline, case)?;
        let big = measure(large, case)?;
        let per_it = |m: &Measured| m.cpu.as_secs_f64() / m.iterations.max(1) as f64;
        for (name, m) in [("baseline", &base), ("large", &big)] {
            println!(
                "{:<13} {:>10} {:>6} {:>8.2} {:>8.2} {:>9.1} {:>9.1} {:>9.1} {:>10}",
                case.name(),
                name,
                m.iterations,
                m.wall.as_secs_f64(),
                m.cpu.as_secs_f64(),
                rate(m.iterations, m.wall),
                rate(m.iterations, m.cpu),
                m.peak_rss_mb,
                if name == "large" {
                    format!("{:.1}", per_it(m) / per_it(&base).max(1e-12))
                } else {
                    "1".into()
                }
            );
        }
    }
    Ok(())
}
