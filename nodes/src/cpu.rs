//! The CPU time a process has spent, thread by thread, from `/proc/self/task`: a figure that
//! does not depend on how busy the machine is (unlike wall time or ticks per second), for the
//! recorder's report of what recording costs (docs/BENCHMARKS.md, "Recording").

use std::time::Duration;

/// One thread's name (its `comm`) and CPU time so far.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ThreadCpu {
    pub name: String,
    pub cpu: Duration,
}

/// Every thread of the process with its CPU time (user and system), or none where `/proc`
/// cannot be read. `schedstat`'s first field is the time on a CPU in nanoseconds; without it,
/// `stat`'s utime and stime in clock ticks (USER_HZ, 100 on Linux).
pub fn threads() -> Vec<ThreadCpu> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return Vec::new();
    };
    let mut out: Vec<ThreadCpu> = dir
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let path = e.path();
            let name = std::fs::read_to_string(path.join("comm")).ok()?;
            let cpu = std::fs::read_to_string(path.join("schedstat"))
                .ok()
                .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
                .map(Duration::from_nanos)
                .or_else(|| {
                    std::fs::read_to_string(path.join("stat"))
                        .ok()
                        .and_then(|s| stat_ticks(&s))
                        .map(|t| Duration::from_millis(t * 10))
                })?;
            Some(ThreadCpu {
                name: name.trim().to_string(),
                cpu,
            })
        })
        .collect();
    out.sort_by_key(|t| std::cmp::Reverse(t.cpu));
    out
}

/// utime + stime of a `/proc/.../stat` line (fields 14 and 15, counted after the command's
/// closing parenthesis, which may itself hold spaces).
fn stat_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3 (state).
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some(utime + stime)
}

/// The threads' CPU summed by name with the digits dropped (`RustDDS Participant 3` and
/// `... 4` together), largest first, as `name 12.3 ms` items.
pub fn by_kind(threads: &[ThreadCpu]) -> Vec<(String, Duration)> {
    let mut kinds: Vec<(String, Duration)> = Vec::new();
    for t in threads {
        let kind: String = t
            .name
            .trim_end_matches(|c: char| c.is_ascii_digit() || c == '-' || c == ' ')
            .to_string();
        match kinds.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, d)) => *d += t.cpu,
            None => kinds.push((kind, t.cpu)),
        }
    }
    kinds.sort_by_key(|k| std::cmp::Reverse(k.1));
    kinds
}

/// The process's CPU time so far (user and system), threads that have ended included (the
/// DDS participant's, once its nodes are shut down): `/proc/self/stat`'s utime and stime, in
/// clock ticks of 10 ms; without it, the live threads' sum.
pub fn total() -> Duration {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| stat_ticks(&s))
        .map(|t| Duration::from_millis(t * 10))
        .unwrap_or_else(|| threads().iter().map(|t| t.cpu).sum())
}

/// Logs one `cpu:` line of `key=value` figures (launch_scripts/bench_record.sh reads it): the
/// process's CPU time (`total_ms`, [`total`]), then `figures`, then each kind of live
/// thread's share. CPU time, unlike ticks per second, does not depend on how busy the machine
/// is.
pub fn log_line(figures: &str) {
    let threads = threads();
    let total = total();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let kinds: Vec<String> = by_kind(&threads)
        .iter()
        .map(|(k, d)| format!("{}:{:.1}", k.replace(' ', "_"), ms(*d)))
        .collect();
    let sep = if figures.is_empty() { "" } else { " " };
    tracing::info!(
        "cpu: total_ms={:.1}{sep}{figures} threads={}",
        ms(total),
        kinds.join(",")
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_fields_after_the_command() {
        let line = "1234 (a (weird) name) S 1 2 3 4 5 6 7 8 9 10 250 30 0 0 20 0 1 0";
        assert_eq!(stat_ticks(line), Some(280));
        assert_eq!(stat_ticks("garbage"), None);
    }

    #[test]
    fn this_process_has_a_thread_with_cpu_time() {
        let mut x = 0u64;
        for i in 0..200_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        assert_ne!(x, 1);
        let t = threads();
        assert!(!t.is_empty());
        let total: Duration = by_kind(&t).iter().map(|(_, d)| *d).sum();
        assert_eq!(total, t.iter().map(|t| t.cpu).sum());
    }
}
