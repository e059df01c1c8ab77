//! The world node: owns the grid and drives the episode in lockstep over DDS. It waits until
//! every expected node has said hello, then publishes the state of each tick, collects one
//! move per live agent into a `MoveBook`, steps the `WorldMachine` and publishes the next
//! state. Lost samples are repaired by re-publishing a state whose moves are late (agents
//! answer a repeat by re-sending); an agent still silent at the per-tick deadline stays in
//! place for that tick. At the end it publishes the final state and the episode result and
//! writes the result JSON and the trace.

use clap::Parser;
use futures::StreamExt;
use pursuit_msgs::{topics, CoalitionAssignment, Hello, Move, WorldState};
use ros_node::ros2_client::{MessageInfo, Publisher};
use ros_node::{
    links_limit, publisher_id, settle, Backoff, Common, CommonArgs, Exit, Launch, Links,
    ParamTable, Stamps,
};
use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tokio::time::sleep_until;
use world::coalition_checks::{self, Counts};
use world::result::Timing;
use world::schedule::RoundLedger;
use world::{EpisodeResult, MoveBook, MoveRejection, Scenario, Side, WorldMachine};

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
    /// Print the scenario's agent counts as "PURSUERS EVADERS" and exit (no DDS).
    #[arg(long)]
    print_agents: bool,
}

/// How often the final state is published before the result (the agents exit on it).
const FINAL_REPEATS: u32 = 3;
const FINAL_GAP: Duration = Duration::from_millis(50);
/// Time left for reliable delivery of the last samples before the process exits.
const LINGER: Duration = Duration::from_millis(300);
/// Weight of the newest tick in the moving average of tick times.
const TYPICAL_WEIGHT: f64 = 0.1;

struct Settings {
    common: Common,
    result: Option<PathBuf>,
    trace: Option<PathBuf>,
    resend: Duration,
    resend_max: Duration,
    progress_every: u64,
}

fn main() -> ExitCode {
    ros_node::finish("world", run())
}

fn run() -> Result<(), Exit> {
    // The result's `timing` counts the start-up from here, the process's launch, so that DDS
    // start-up is part of the join time.
    let launched = Instant::now();
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let launch = Launch::new("world", ros)?;
    let settings = settings(&args, &launch)?;
    let scenario = load_scenario(&settings.common)?;
    if args.print_agents {
        println!("{} {}", scenario.agents.pursuers, scenario.agents.evaders);
        return Ok(());
    }
    for path in [&settings.result, &settings.trace, &settings.common.stats]
        .into_iter()
        .flatten()
    {
        check_writable(path)?;
    }
    let params = params(&settings, &scenario);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let node = launch.start_node(&params)?;
        let mut world = WorldNode::new(node, scenario, settings, launched)?;
        let result = world.run().await;
        world.into_node().shutdown().await;
        result
    })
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
    let resend = num(args.resend_ms, "resend_ms", 10)?.max(1);
    let resend_max = num(args.resend_max_ms, "resend_max_ms", 250)?.max(resend);
    Ok(Settings {
        common: args.common.resolve(o)?,
        result: path(&args.result, "result")?,
        trace: path(&args.trace, "trace")?,
        resend: Duration::from_millis(resend),
        resend_max: Duration::from_millis(resend_max),
        progress_every: num(args.progress_every, "progress_every", 50)?,
    })
}

fn load_scenario(common: &Common) -> Result<Scenario, Exit> {
    Scenario::resolve(
        common.scenario.as_deref(),
        common.case.as_deref(),
        common.seed,
    )
    .map_err(Exit::usage)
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

fn params(s: &Settings, scenario: &Scenario) -> ParamTable {
    let mut t = ParamTable::new();
    let shown = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or(String::new(), |p| p.display().to_string())
    };
    t.string("scenario", &s.common.scenario_param())
        .string("scenario_name", &scenario.name)
        .string("case", scenario.organizer.case.name())
        .unsigned("seed", scenario.seed)
        .int("deadline_ms", s.common.deadline.as_millis() as i64)
        .double("join_timeout_s", s.common.join_timeout.as_secs_f64())
        .int("resend_ms", s.resend.as_millis() as i64)
        .int("resend_max_ms", s.resend_max.as_millis() as i64)
        .unsigned("progress_every", s.progress_every)
        .string("result", &shown(&s.result))
        .string("stats", &s.common.stats_param())
        .string("trace", &shown(&s.trace))
        .int("world.width", i64::from(scenario.world.width))
        .int("world.height", i64::from(scenario.world.height))
        .unsigned("world.max_iterations", scenario.world.max_iterations)
        .int("agents.pursuers", i64::from(scenario.agents.pursuers))
        .int("agents.evaders", i64::from(scenario.agents.evaders))
        .int("organizer.life", i64::from(scenario.organizer.life))
        .string("evader.policy", scenario.evader.policy.name());
    t
}

/// Who has said hello.
struct Roster {
    organizer: bool,
    pursuers: Vec<bool>,
    evaders: Vec<bool>,
    strangers: BTreeSet<(u8, u32)>,
}

impl Roster {
    fn new(scenario: &Scenario) -> Self {
        Self {
            organizer: false,
            pursuers: vec![false; scenario.agents.pursuers as usize],
            evaders: vec![false; scenario.agents.evaders as usize],
            strangers: BTreeSet::new(),
        }
    }

    fn expected(&self) -> usize {
        1 + self.pursuers.len() + self.evaders.len()
    }

    /// Records a hello: `None` for one that names no expected node, else whether it is the
    /// node's first.
    fn mark(&mut self, h: &Hello) -> Option<bool> {
        let slot = match h.role {
            Hello::ROLE_ORGANIZER => Some(&mut self.organizer),
            Hello::ROLE_PURSUER => self.pursuers.get_mut(h.id as usize),
            Hello::ROLE_EVADER => self.evaders.get_mut(h.id as usize),
            _ => None,
        };
        slot.map(|s| !std::mem::replace(s, true))
    }

    fn missing(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.organizer {
            out.push("organizer".to_string());
        }
        let each = |v: &[bool], name: &str| -> Vec<String> {
            v.iter()
                .enumerate()
                .filter(|(_, seen)| !**seen)
                .map(|(i, _)| format!("{name}_{i}"))
                .collect()
        };
        out.extend(each(&self.pursuers, "pursuer"));
        out.extend(each(&self.evaders, "evader"));
        out
    }

    fn missing_text(&self) -> String {
        let m = self.missing();
        const SHOWN: usize = 12;
        if m.len() <= SHOWN {
            m.join(", ")
        } else {
            format!("{} and {} more", m[..SHOWN].join(", "), m.len() - SHOWN)
        }
    }
}

/// Counters reported at the end.
#[derive(Default)]
struct Stats {
    /// Wall time of each tick, from publishing its state to having its moves.
    tick_ms: Vec<f64>,
    republished: u64,
    late_ticks: u64,
    rejected: u64,
}

struct WorldNode {
    node: ros_node::RosNode,
    scenario: Scenario,
    settings: Settings,
    machine: WorldMachine,
    state_pub: Publisher<WorldState>,
    result_pub: Publisher<pursuit_msgs::EpisodeResult>,
    trace: Option<BufWriter<File>>,
    /// The assignments seen, and which round the current tick waits for.
    rounds: RoundLedger,
    stats: Stats,
    /// A moving average of the recent ticks that needed no re-send, for the first re-send.
    typical_tick: Option<Duration>,
    stamps: Stamps,
    launched: Instant,
}

/// The world node's result JSON: the result both runners report, then the node's own
/// wall-clock figures (docs/TRACE.md).
#[derive(serde::Serialize)]
struct ResultFile<'a> {
    #[serde(flatten)]
    result: &'a EpisodeResult,
    timing: Timing,
}

/// What woke the lockstep loop.
enum Wake {
    Move(Move, MessageInfo),
    Resend,
    Deadline,
    Other,
}

impl WorldNode {
    fn new(
        mut node: ros_node::RosNode,
        scenario: Scenario,
        settings: Settings,
        launched: Instant,
    ) -> Result<Self, Exit> {
        let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
        let state_pub = node.publisher(&topics::WORLD_STATE).map_err(fail)?;
        let result_pub = node.publisher(&topics::RESULT).map_err(fail)?;
        let trace = match &settings.trace {
            Some(p) => Some(BufWriter::new(File::create(p).map_err(|e| {
                Exit::failure(format!("cannot create {}: {e}", p.display()))
            })?)),
            None => None,
        };
        let machine = WorldMachine::new(&scenario);
        let stamps = Stamps::new(settings.common.stats.clone());
        let rounds = RoundLedger::new(scenario.organizer.reorganize_on_capture);
        Ok(Self {
            node,
            scenario,
            settings,
            machine,
            state_pub,
            result_pub,
            trace,
            rounds,
            stats: Stats::default(),
            typical_tick: None,
            stamps,
            launched,
        })
    }

    async fn run(&mut self) -> Result<(), Exit> {
        let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
        let hello_sub = self
            .node
            .subscription::<Hello>(&topics::HELLO)
            .map_err(fail)?;
        let move_sub = self
            .node
            .subscription::<Move>(&topics::MOVES)
            .map_err(fail)?;
        let assignment_sub = self
            .node
            .subscription::<CoalitionAssignment>(&topics::ASSIGNMENT)
            .map_err(fail)?;
        let hellos = hello_sub.async_stream();
        let moves = move_sub.async_stream();
        let assignments = assignment_sub.async_stream();
        tokio::pin!(hellos, moves, assignments);
        let terminated = ros_node::terminated();
        tokio::pin!(terminated);

        let started = Instant::now();
        let mut roster = Roster::new(&self.scenario);
        tracing::info!(
            "episode `{}` ({}, seed {}): waiting for {} nodes",
            self.scenario.name,
            self.scenario.organizer.case,
            self.scenario.seed,
            roster.expected()
        );
        let join_deadline = started + self.settings.common.join_timeout;
        let mut last_hello = String::new();
        while !roster.missing().is_empty() {
            tokio::select! {
                code = &mut terminated => return Err(stopped(code)),
                Some(h) = hellos.next() => match h {
                    Ok((hello, info)) => match roster.mark(&hello) {
                        Some(true) => last_hello = hello.node_name,
                        Some(false) => {}
                        None => {
                            if roster.strangers.insert((hello.role, hello.id)) {
                                tracing::warn!(
                                    "hello from a node this scenario does not have: role {} id \
                                     {} `{}` (publisher {})",
                                    hello.role, hello.id, hello.node_name, publisher_id(&info)
                                );
                            }
                        }
                    },
                    Err(e) => tracing::warn!("hello not read: {e}"),
                },
                Some(a) = assignments.next() => self.on_assignment(a),
                _ = sleep_until(join_deadline.into()) => {
                    return Err(Exit::failure(format!(
                        "join timeout after {:.0} s: no hello from {}",
                        self.settings.common.join_timeout.as_secs_f64(),
                        roster.missing_text()
                    )));
                }
            }
        }
        // Both start-up figures count from the launch, like the result's `join_s`.
        let hellos_in = self.launched.elapsed();
        self.stamps.mark("hellos", 0);
        {
            let n = self.node.node();
            let agents = (self.scenario.agents.pursuers + self.scenario.agents.evaders) as usize;
            let mut links = Links::new();
            links
                .writer(n, &topics::WORLD_STATE, &self.state_pub, 1 + agents)
                .reader(n, &topics::MOVES, &move_sub, agents)
                .reader(n, &topics::ASSIGNMENT, &assignment_sub, 1);
            let limit = links_limit(self.settings.common.join_timeout);
            settle(&mut links, limit, terminated.as_mut(), "world").await?;
        }
        let joined = Instant::now();
        self.stamps.mark("links", 0);
        self.stamps.mark("joined", 0);
        tracing::info!(
            "all {} nodes joined after {:.3} s (every hello after {:.3} s, the last from {}; \
             then the world's own links)",
            roster.expected(),
            (joined - self.launched).as_secs_f64(),
            hellos_in.as_secs_f64(),
            last_hello
        );
        self.trace_header()?;

        let mut first_tick: Option<Duration> = None;
        loop {
            let state = self.machine.state();
            if state.finished {
                break;
            }
            self.stamps.mark("state", state.tick);
            self.publish_state(&state);
            let mut book = self.machine.move_book();
            let tick_start = Instant::now();
            let mut backoff =
                Backoff::new(self.first_resend(), self.settings.resend_max, tick_start);
            let deadline = tick_start + self.settings.common.deadline;
            let mut late = false;
            // A tick that opens a coalition round is done only with the round's assignment
            // in: the pursuers cannot move without it anyway, and a lost one is asked for
            // again like a lost move, by re-publishing the state.
            let mut awaited = self.rounds.awaited(&state);
            while !book.is_complete() || awaited.is_some() {
                let wake = tokio::select! {
                    code = &mut terminated => return Err(stopped(code)),
                    Some(m) = moves.next() => match m {
                        Ok((m, info)) => Wake::Move(m, info),
                        Err(e) => {
                            tracing::warn!("move not read: {e}");
                            Wake::Other
                        }
                    },
                    Some(a) = assignments.next() => {
                        self.on_assignment(a);
                        awaited = self.rounds.awaited(&state);
                        Wake::Other
                    }
                    Some(_) = hellos.next() => Wake::Other,
                    _ = sleep_until(backoff.due().into()) => Wake::Resend,
                    _ = sleep_until(deadline.into()) => Wake::Deadline,
                };
                match wake {
                    Wake::Move(m, info) => self.accept(&mut book, &m, &info),
                    Wake::Resend => {
                        self.stamps.mark("resend", state.tick);
                        self.publish_state(&state);
                        self.stats.republished += 1;
                        late = true;
                        backoff.fired(Instant::now());
                    }
                    Wake::Deadline => {
                        if !book.is_complete() {
                            tracing::warn!(
                                "tick {}: no move after {} ms from {}; they stay in place",
                                state.tick,
                                self.settings.common.deadline.as_millis(),
                                describe_missing(&book.missing())
                            );
                        }
                        if let Some(round) = awaited {
                            tracing::warn!(
                                "tick {}: no assignment of round {round} after {} ms; the \
                                 result's flexibility counts and rounds may miss it",
                                state.tick,
                                self.settings.common.deadline.as_millis()
                            );
                            self.rounds.give_up(round);
                        }
                        break;
                    }
                    Wake::Other => {}
                }
            }
            self.stats.late_ticks += u64::from(late);
            self.stamps.mark("tick", state.tick);
            let took = tick_start.elapsed();
            self.stats.tick_ms.push(took.as_secs_f64() * 1e3);
            // A late tick's time is the repair's, not the round trip's: averaging it in would
            // delay the next repair, slowing the next tick further (at 1% loss this fed back
            // to a median tick of over 100 ms in the paper's setup).
            if !late {
                self.typical_tick = Some(match self.typical_tick {
                    None => took,
                    Some(t) => t.mul_f64(1.0 - TYPICAL_WEIGHT) + took.mul_f64(TYPICAL_WEIGHT),
                });
            }
            let report = self.machine.step(&book);
            if first_tick.is_none() {
                let d = joined.elapsed();
                first_tick = Some(d);
                tracing::info!(
                    "first tick done {:.1} ms after the join",
                    d.as_secs_f64() * 1e3
                );
            }
            for id in &report.captured {
                tracing::info!("tick {}: evader {id} captured", self.machine.tick());
            }
            self.trace_line(&report.captured)?;
            self.progress(joined);
        }
        let ticks_time = joined.elapsed();
        self.finish(&mut assignments, joined, ticks_time, first_tick)
            .await
    }

    /// Re-publishing a state makes every agent answer again, so doing it before the answers
    /// could normally have arrived only adds load: on a busy machine (forty processes on two
    /// cores) the normal tick is several milliseconds. The first re-send therefore waits twice
    /// the recent typical tick, and never less than `--resend-ms`.
    fn first_resend(&self) -> Duration {
        let adaptive = self.typical_tick.map_or(Duration::ZERO, |t| t * 2);
        adaptive
            .max(self.settings.resend)
            .min(self.settings.resend_max)
    }

    fn publish_state(&self, state: &WorldState) {
        if let Err(e) = self.state_pub.publish(state.clone()) {
            tracing::warn!("tick {}: state not published: {e}", state.tick);
        }
    }

    fn accept(&mut self, book: &mut MoveBook, m: &Move, info: &MessageInfo) {
        match book.accept(m) {
            Ok(()) => {}
            // The expected echoes of re-sending: repeats, and answers to an earlier tick's
            // state that arrive after the world moved on.
            Err(MoveRejection::Duplicate) => {}
            Err(MoveRejection::WrongTick { got, expected }) if got < expected => {}
            Err(e) => {
                self.stats.rejected += 1;
                tracing::warn!(
                    "tick {}: move from {} rejected: {e}",
                    book.tick(),
                    sender(m, info)
                );
            }
        }
    }

    fn on_assignment(
        &mut self,
        a: Result<(CoalitionAssignment, MessageInfo), ros_node::ros2_client::ReadError>,
    ) {
        match a {
            Ok((a, info)) => {
                let counts = Counts {
                    pursuers: self.scenario.agents.pursuers,
                    evaders: self.scenario.agents.evaders,
                };
                if let Err(e) = coalition_checks::assignment(counts, &a) {
                    tracing::warn!(
                        "assignment of round {} rejected: {e} (publisher {})",
                        a.round,
                        publisher_id(&info)
                    );
                } else if !self.rounds.record(&a) {
                    tracing::warn!(
                        "assignment of round {} ignored: the next round to open is {} \
                         (publisher {})",
                        a.round,
                        self.rounds.next_round(),
                        publisher_id(&info)
                    );
                }
            }
            Err(e) => tracing::warn!("assignment not read: {e}"),
        }
    }

    fn progress(&self, joined: Instant) {
        let tick = self.machine.tick();
        let every = self.settings.progress_every;
        if every == 0 || !tick.is_multiple_of(every) {
            return;
        }
        let captured = self
            .machine
            .evaders()
            .iter()
            .filter(|e| e.captured_at.is_some())
            .count();
        let secs = joined.elapsed().as_secs_f64();
        tracing::info!(
            "tick {tick}: {captured}/{} evaders captured, flexibility {}, {} missed moves, \
             {:.1} ticks/s",
            self.machine.evaders().len(),
            self.rounds.flexibility(),
            self.machine.outcome().missed_moves,
            tick as f64 / secs.max(1e-9)
        );
    }

    fn trace_header(&mut self) -> Result<(), Exit> {
        let header = self.machine.trace_header(
            self.scenario.organizer.case.name(),
            self.scenario.seed,
            &self.scenario.name,
        );
        let first = self.machine.trace_line(&[]);
        self.write_trace(&[header, first])
    }

    fn trace_line(&mut self, captured: &[u32]) -> Result<(), Exit> {
        let line = self.machine.trace_line(captured);
        self.write_trace(&[line])
    }

    fn write_trace(&mut self, lines: &[serde_json::Value]) -> Result<(), Exit> {
        let Some(w) = self.trace.as_mut() else {
            return Ok(());
        };
        for l in lines {
            writeln!(w, "{l}").map_err(|e| Exit::failure(format!("writing the trace: {e}")))?;
        }
        Ok(())
    }

    /// The node alone, with this node's writers gone, ready to shut down.
    fn into_node(self) -> ros_node::RosNode {
        self.node
    }

    async fn finish<S>(
        &mut self,
        assignments: &mut S,
        joined: Instant,
        ticks_time: Duration,
        first_tick: Option<Duration>,
    ) -> Result<(), Exit>
    where
        S: futures::Stream<
                Item = Result<(CoalitionAssignment, MessageInfo), ros_node::ros2_client::ReadError>,
            > + Unpin,
    {
        let last = self.machine.state();
        // The final state goes out a few times (agents exit on it), and late assignments are
        // still counted meanwhile.
        for _ in 0..FINAL_REPEATS {
            self.publish_state(&last);
            let until = tokio::time::Instant::now() + FINAL_GAP;
            while let Ok(Some(a)) = tokio::time::timeout_at(until, assignments.next()).await {
                self.on_assignment(a);
            }
        }
        // The same function builds the in-process runner's result, so both count alike.
        let result = EpisodeResult::of(&self.scenario, self.machine.outcome(), &self.rounds);
        if let Err(e) = self.result_pub.publish(result.clone().into()) {
            tracing::warn!("result not published: {e}");
        }
        if let Some(w) = self.trace.as_mut() {
            w.flush()
                .map_err(|e| Exit::failure(format!("writing the trace: {e}")))?;
        }
        if let Err(e) = self.stamps.write() {
            tracing::warn!("stats not written: {e}");
        }
        let timing = self.timing(&result, joined, ticks_time, first_tick);
        if let Some(path) = &self.settings.result {
            let file = ResultFile {
                result: &result,
                timing,
            };
            let text = serde_json::to_string_pretty(&file).unwrap_or_default();
            std::fs::write(path, text + "\n")
                .map_err(|e| Exit::failure(format!("cannot write {}: {e}", path.display())))?;
        }
        let ticks = result.iterations.max(1) as f64;
        let mut sorted = self.stats.tick_ms.clone();
        sorted.sort_by(f64::total_cmp);
        let pct = |q: f64| {
            sorted
                .get(((sorted.len() as f64 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        tracing::info!(
            "episode done: {} ticks, {}/{} captured, flexibility {} ({} retargets), {} missed moves; \
             join {:.3} s, first tick {:.1} ms, {:.1} ticks/s, tick median {:.2} ms p99 {:.2} ms max {:.1} ms, \
             {} re-published states on {} late ticks, {} rejected moves, total {:.2} s",
            result.iterations,
            result.evaders_captured,
            self.machine.evaders().len(),
            result.flexibility,
            result.flexibility_retargets,
            result.missed_moves,
            (joined - self.launched).as_secs_f64(),
            first_tick.unwrap_or_default().as_secs_f64() * 1e3,
            ticks / ticks_time.as_secs_f64().max(1e-9),
            pct(0.5),
            pct(0.99),
            pct(1.0),
            self.stats.republished,
            self.stats.late_ticks,
            self.stats.rejected,
            self.launched.elapsed().as_secs_f64()
        );
        tokio::time::sleep(LINGER).await;
        Ok(())
    }

    /// The start-up and tick figures of the result file. `ticks_time` runs from the join to
    /// the last tick, `first_tick` from the join to the end of the first: the first tick still
    /// carries the last of discovery, so the rate leaves it out.
    fn timing(
        &self,
        result: &EpisodeResult,
        joined: Instant,
        ticks_time: Duration,
        first_tick: Option<Duration>,
    ) -> Timing {
        let later_ticks = result.iterations.saturating_sub(1);
        let ticks_per_s = first_tick
            .and_then(|first| ticks_time.checked_sub(first))
            .filter(|d| later_ticks > 0 && !d.is_zero())
            .map(|d| later_ticks as f64 / d.as_secs_f64());
        Timing {
            join_s: (joined - self.launched).as_secs_f64(),
            first_tick_ms: first_tick.map(|d| d.as_secs_f64() * 1e3),
            ticks_per_s,
            layout: "process".to_string(),
            processes: 2 + self.scenario.agents.pursuers + self.scenario.agents.evaders,
        }
    }
}

fn stopped(code: u8) -> Exit {
    tracing::warn!("stopped by signal before the episode ended");
    Exit::quiet(code)
}

fn sender(m: &Move, info: &MessageInfo) -> String {
    let who = match m.role {
        Move::ROLE_PURSUER => format!("pursuer {}", m.agent_id),
        Move::ROLE_EVADER => format!("evader {}", m.agent_id),
        // Neither a pursuer nor an evader: say what the sample claimed, role and id apart.
        role => format!("an agent of unknown role {role} (id {})", m.agent_id),
    };
    format!("{who} (publisher {})", publisher_id(info))
}

fn describe_missing(missing: &[(Side, u32)]) -> String {
    let names: Vec<String> = missing
        .iter()
        .map(|(side, id)| match side {
            Side::Pursuer => format!("pursuer_{id}"),
            Side::Evader => format!("evader_{id}"),
        })
        .collect();
    names.join(", ")
}
