//! The figures, as text and as JSON.

use crate::launch::{Node, Role, Usage};
use crate::timeline::RoundTime;
use crate::udp::Udp;
use crate::Run;
use serde_json::{json, Value};
use world::Scenario;

/// Nearest-rank percentile of unsorted values (`q` in 0..=1); 0 for none.
pub fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

fn median(values: &[f64]) -> f64 {
    percentile(values, 0.5)
}

impl Run {
    pub fn dds_rate(&self) -> Option<f64> {
        Some(self.iterations? as f64 / (self.timeline.episode_ms? / 1e3))
    }

    /// Ticks after the first (which carries the last of discovery) over their time.
    pub fn steady_rate(&self) -> Option<f64> {
        let n = self.iterations?.checked_sub(1)?;
        Some(n as f64 / (self.timeline.after_first_ms? / 1e3))
    }

    pub fn in_process_rate(&self) -> f64 {
        self.in_process.iterations as f64 / (self.in_process.median_ms / 1e3)
    }

    /// Cores the nodes kept busy from the join to the last tick.
    pub fn episode_cores(&self) -> Option<f64> {
        Some(self.episode_cpu_s? / (self.timeline.episode_ms? / 1e3))
    }

    pub fn steady_cores(&self) -> Option<f64> {
        Some(self.steady_cpu_s? / (self.timeline.after_first_ms? / 1e3))
    }

    pub fn same_hash(&self) -> bool {
        self.hash.as_deref() == Some(self.in_process.hash.as_str())
    }

    /// Rounds after the first: the first one also waits for the last of discovery, which
    /// the launch-to-first-tick figure reports.
    fn steady_rounds(&self) -> Vec<&RoundTime> {
        self.timeline.rounds.iter().filter(|r| r.tick > 0).collect()
    }

    fn tick_ms(&self, round: bool) -> Vec<f64> {
        self.timeline
            .ticks
            .iter()
            .filter(|t| t.round == round)
            .map(|t| t.ms)
            .collect()
    }
}

fn opt(v: Option<f64>, unit: &str, scale: f64, digits: usize) -> String {
    v.map_or("n/a".to_string(), |x| {
        format!("{:.*} {unit}", digits, x * scale)
    })
}

fn spread(v: &[f64]) -> String {
    if v.is_empty() {
        return "none".to_string();
    }
    format!(
        "median {:.1} p99 {:.1} max {:.1} ms",
        median(v),
        percentile(v, 0.99),
        percentile(v, 1.0)
    )
}

type Leg = (&'static str, fn(&RoundTime) -> Option<f64>);

const LEGS: [Leg; 8] = [
    ("state → inquiry sent", |r| r.state_to_inquiry),
    ("inquiry → last response in", |r| r.responses),
    ("organizer: coalitions, maps", |r| r.compute),
    ("organizer: publish", |r| r.publish),
    ("ROUND: inquiry → all maps received", |r| r.round_ms),
    ("all maps → last pursuer move", |r| r.moves),
    ("last pursuer move → world", |r| r.to_world),
    ("round tick (state → all moves)", |r| r.tick_ms),
];

fn legs_table(rounds: &[&RoundTime], indent: &str) {
    println!(
        "{indent}{:<36} {:>8} {:>8} {:>8}",
        "leg (ms)", "median", "p99", "max"
    );
    for (name, get) in LEGS {
        let v: Vec<f64> = rounds.iter().filter_map(|r| get(r)).collect();
        println!(
            "{indent}{name:<36} {:>8.2} {:>8.2} {:>8.2}",
            median(&v),
            percentile(&v, 0.99),
            percentile(&v, 1.0)
        );
    }
}

/// Per role: CPU seconds and peak RSS in MiB of each node.
fn by_role(nodes: &[(Node, Usage)], role: Role) -> (Vec<f64>, Vec<f64>) {
    nodes
        .iter()
        .filter(|(n, _)| n.role == role)
        .map(|(_, u)| (u.cpu().as_secs_f64(), u.max_rss_kib as f64 / 1024.0))
        .unzip()
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

fn resources(nodes: &[(Node, Usage)], wall_s: f64, indent: &str) {
    println!(
        "{indent}{:<10} {:>22} {:>24}",
        "role", "CPU s (user+sys)", "peak RSS MiB"
    );
    for (role, name) in [
        (Role::World, "world"),
        (Role::Organizer, "organizer"),
        (Role::Pursuer, "pursuer"),
        (Role::Evader, "evader"),
    ] {
        let (cpu, rss) = by_role(nodes, role);
        if cpu.len() <= 1 {
            println!(
                "{indent}{name:<10} {:>22.2} {:>24.1}",
                mean(&cpu),
                mean(&rss)
            );
        } else {
            println!(
                "{indent}{name:<10} {:>22} {:>24}",
                format!("mean {:.2} max {:.2}", mean(&cpu), max(&cpu)),
                format!("mean {:.1} max {:.1}", mean(&rss), max(&rss))
            );
        }
    }
    let cpu: f64 = nodes.iter().map(|(_, u)| u.cpu().as_secs_f64()).sum();
    let rss: f64 = nodes
        .iter()
        .map(|(_, u)| u.max_rss_kib as f64 / 1024.0)
        .sum();
    println!(
        "{indent}all {:<6} {:>22} {:>24}",
        nodes.len(),
        format!(
            "{cpu:.1} in {wall_s:.1} s = {:.2} cores",
            cpu / wall_s.max(1e-9)
        ),
        format!("{rss:.0} (sum of peaks)")
    );
}

pub fn print_run(r: &Run, runs: u32) {
    let t = &r.timeline;
    println!();
    println!(
        "run {}/{runs}: world exit {}, {} ticks, {} missed moves, trajectory {} ({})",
        r.index,
        r.world_status,
        r.iterations.map_or("?".to_string(), |i| i.to_string()),
        r.missed_moves.map_or("?".to_string(), |i| i.to_string()),
        r.hash.as_deref().map_or("none", |h| &h[..h.len().min(16)]),
        if r.same_hash() {
            "same as in-process"
        } else {
            "DIFFERS from in-process"
        }
    );
    println!(
        "  start (after launch): every hello {}, the world's links {}, discovery settled {}, \
         first tick done {}, last tick done {}",
        opt(t.hellos_ms, "s", 1e-3, 2),
        opt(t.links_ms, "s", 1e-3, 2),
        opt(t.joined_ms, "s", 1e-3, 2),
        opt(t.first_tick_ms, "s", 1e-3, 2),
        opt(
            t.joined_ms.zip(t.episode_ms).map(|(a, b)| a + b),
            "s",
            1e-3,
            2
        )
    );
    if !r.restarted.is_empty() {
        println!(
            "  started again after a stalled start: {}",
            r.restarted.join(", ")
        );
    }
    let first_round = t
        .rounds
        .iter()
        .find(|x| x.tick == 0)
        .and_then(|x| x.tick_ms);
    println!(
        "  first tick (with the first round): {}",
        opt(first_round, "ms", 1.0, 1)
    );
    println!(
        "  rate: DDS {} (join → last tick), {} after the first tick; in-process {:.0} it/s \
         (median of {} × {:.2} ms); DDS / in-process {}",
        opt(r.dds_rate(), "it/s", 1.0, 1),
        opt(r.steady_rate(), "it/s", 1.0, 1),
        r.in_process_rate(),
        r.in_process.repeats,
        r.in_process.median_ms,
        opt(r.dds_rate().map(|d| d / r.in_process_rate()), "", 1.0, 4)
    );
    let plain = r.tick_ms(false);
    let round = r.tick_ms(true);
    println!("  plain ticks ({}): {}", plain.len(), spread(&plain));
    println!("  round ticks ({}): {}", round.len(), spread(&round));
    println!(
        "  re-sends: {} states (world), {} rounds (organizer)",
        t.republished, t.organizer_resends
    );
    println!(
        "  UDP in the namespace: whole run {}; the episode (50 ms samples around it) {}",
        udp_line(r.udp_total),
        udp_line(r.udp_episode)
    );
    println!(
        "  coalition rounds after tick 0 ({}):",
        r.steady_rounds().len()
    );
    legs_table(&r.steady_rounds(), "    ");
    println!("  resources:");
    resources(&r.nodes, r.wall.as_secs_f64(), "    ");
    println!(
        "    the episode (join → last tick): {} of CPU, {} on average, {} per tick",
        opt(r.episode_cpu_s, "s", 1.0, 2),
        opt(r.episode_cores(), "cores", 1.0, 2),
        opt(
            r.episode_cpu_s
                .zip(r.iterations)
                .map(|(c, i)| c * 1e3 / i.max(1) as f64),
            "ms",
            1.0,
            1
        )
    );
    println!(
        "    after the first tick: {} on average, {} per tick",
        opt(r.steady_cores(), "cores", 1.0, 2),
        opt(
            r.steady_cpu_s
                .zip(r.iterations)
                .map(|(c, i)| c * 1e3 / i.saturating_sub(1).max(1) as f64),
            "ms",
            1.0,
            1
        )
    );
    println!(
        "    other processes on the machine meanwhile: {}",
        opt(r.others_cores, "cores", 1.0, 2)
    );
}

fn udp_line(u: Option<Udp>) -> String {
    u.map_or("?".to_string(), |u| {
        format!(
            "{} datagrams received, {} dropped for full receive buffers ({} receive errors)",
            u.received, u.rcvbuf_drops, u.in_errors
        )
    })
}

fn udp_json(u: Option<Udp>) -> Value {
    u.map_or(Value::Null, |u| {
        json!({
            "received": u.received,
            "sent": u.sent,
            "rcvbuf_drops": u.rcvbuf_drops,
            "in_errors": u.in_errors,
        })
    })
}

pub fn print_summary(runs: &[Run]) {
    if runs.is_empty() {
        return;
    }
    let med = |f: &dyn Fn(&Run) -> Option<f64>| {
        let v: Vec<f64> = runs.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| median(&v))
    };
    println!();
    println!("summary over {} runs (medians of the runs):", runs.len());
    println!(
        "  launch → first tick {}, → last tick {}; DDS {} ({} after the first tick); \
         in-process {}; ratio {}",
        opt(med(&|r| r.timeline.first_tick_ms), "s", 1e-3, 2),
        opt(
            med(&|r| r
                .timeline
                .joined_ms
                .zip(r.timeline.episode_ms)
                .map(|(a, b)| a + b)),
            "s",
            1e-3,
            2
        ),
        opt(med(&|r| r.dds_rate()), "it/s", 1.0, 1),
        opt(med(&|r| r.steady_rate()), "it/s", 1.0, 1),
        opt(med(&|r| Some(r.in_process_rate())), "it/s", 1.0, 0),
        opt(
            med(&|r| r.dds_rate().map(|d| d / r.in_process_rate())),
            "",
            1.0,
            4
        )
    );
    println!(
        "  other processes on the machine: {} (median over the runs; 0 on a quiet machine)",
        opt(med(&|r| r.others_cores), "cores", 1.0, 2)
    );
    println!(
        "  the nodes' CPU from the join to the last tick: {} on average ({} after the first tick)",
        opt(med(&|r| r.episode_cores()), "cores", 1.0, 2),
        opt(med(&|r| r.steady_cores()), "cores", 1.0, 2)
    );
    let firsts: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.timeline.first_tick_ms)
        .collect();
    let restarts: usize = runs.iter().map(|r| r.restarted.len()).sum();
    println!(
        "  start: {} of {} runs joined (launch → first tick {}); {restarts} nodes started again \
         after a stalled start",
        firsts.len(),
        runs.len(),
        spread(&firsts)
    );
    let same = runs.iter().filter(|r| r.same_hash()).count();
    println!(
        "  trajectory hash equal to the in-process run in {same} of {} runs",
        runs.len()
    );
    let plain: Vec<f64> = runs.iter().flat_map(|r| r.tick_ms(false)).collect();
    let round: Vec<f64> = runs.iter().flat_map(|r| r.tick_ms(true)).collect();
    println!(
        "  all runs' plain ticks ({}): {}",
        plain.len(),
        spread(&plain)
    );
    println!(
        "  all runs' round ticks ({}): {}",
        round.len(),
        spread(&round)
    );
    let rounds: Vec<&RoundTime> = runs.iter().flat_map(|r| r.steady_rounds()).collect();
    println!(
        "  all runs' coalition rounds after tick 0 ({}):",
        rounds.len()
    );
    legs_table(&rounds, "    ");
    let all: Vec<(Node, Usage)> = runs.iter().flat_map(|r| r.nodes.clone()).collect();
    let wall: f64 = runs.iter().map(|r| r.wall.as_secs_f64()).sum();
    println!("  resources, all runs' nodes together (CPU per node and run):");
    resources(&all, wall, "    ");
}

pub fn json(scenario: &Scenario, runs: &[Run]) -> Value {
    let runs: Vec<Value> = runs
        .iter()
        .map(|r| {
            let t = &r.timeline;
            json!({
                "run": r.index,
                "world_status": r.world_status,
                "iterations": r.iterations,
                "missed_moves": r.missed_moves,
                "trajectory_hash": r.hash,
                "same_as_in_process": r.same_hash(),
                "hellos_ms": t.hellos_ms,
                "links_ms": t.links_ms,
                "joined_ms": t.joined_ms,
                "first_tick_ms": t.first_tick_ms,
                "dds_iterations_per_s": r.dds_rate(),
                "dds_iterations_per_s_after_first_tick": r.steady_rate(),
                "in_process_iterations_per_s": r.in_process_rate(),
                "in_process_median_ms": r.in_process.median_ms,
                "republished_states": t.republished,
                "organizer_resends": t.organizer_resends,
                "ticks": t.ticks.iter().map(|k| json!({
                    "tick": k.tick, "ms": k.ms, "round": k.round
                })).collect::<Vec<_>>(),
                "rounds": t.rounds.iter().map(|x| json!({
                    "round": x.round,
                    "tick": x.tick,
                    "state_to_inquiry_ms": x.state_to_inquiry,
                    "responses_ms": x.responses,
                    "compute_ms": x.compute,
                    "publish_ms": x.publish,
                    "round_ms": x.round_ms,
                    "moves_ms": x.moves,
                    "to_world_ms": x.to_world,
                    "tick_ms": x.tick_ms,
                })).collect::<Vec<_>>(),
                "nodes": r.nodes.iter().map(|(n, u)| json!({
                    "name": n.name,
                    "status": u.status,
                    "user_s": u.user.as_secs_f64(),
                    "system_s": u.system.as_secs_f64(),
                    "max_rss_kib": u.max_rss_kib,
                    "ended_s": u.ended.as_secs_f64(),
                })).collect::<Vec<_>>(),
                "wall_s": r.wall.as_secs_f64(),
                "restarted": r.restarted,
                "other_processes_cores": r.others_cores,
                "episode_cpu_s": r.episode_cpu_s,
                "after_first_tick_cpu_s": r.steady_cpu_s,
                "udp_run": udp_json(r.udp_total),
                "udp_episode": udp_json(r.udp_episode),
            })
        })
        .collect();
    json!({
        "scenario": scenario.name,
        "case": scenario.organizer.case.name(),
        "seed": scenario.seed,
        "runs": runs,
    })
}
