//! The organizer node: the `OrganizerMachine` on DDS. It feeds the machine every world state
//! and every pursuer response and publishes what the machine returns (outcome, inquiry,
//! assignment, payoff maps). Repairs: while responses are missing it re-publishes the round
//! (pursuers answer a repeated inquiry with the same response), and when the world repeats
//! the state of a round's opening tick (some pursuer has not moved, so it may lack the
//! assignment or its map) it re-publishes the round as well.

use clap::Parser;
use futures::StreamExt;
use organizer::{OrganizerMachine, OrganizerOutput, OrganizerRejection};
use pursuit_msgs::{
    topics, CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello,
    InquiryResponse, PayoffMap, WorldState,
};
use ros_node::ros2_client::{MessageInfo, Publisher};
use ros_node::stats::unix_ns;
use ros_node::{
    links_limit, publisher_id, settle, Backoff, Common, CommonArgs, Exit, Heartbeat, Launch, Links,
    ParamTable, Stamps, WorldWatch, HELLO_PERIOD,
};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tokio::time::sleep_until;
use world::Scenario;

#[derive(Debug, Parser)]
#[command(
    name = "organizer",
    about = "The coalition organizer as a ROS 2 node: forms the pursuers' coalitions each round \
             and hands out their payoff maps",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// First re-publish of a round whose responses are missing, in ms [default: 20]; the gap
    /// then doubles up to --resend-max-ms. Parameter `resend_ms`.
    #[arg(long, value_name = "MS")]
    resend_ms: Option<u64>,
    /// Largest gap between re-publishes of one round, in ms [default: 500]. Parameter
    /// `resend_max_ms`.
    #[arg(long, value_name = "MS")]
    resend_max_ms: Option<u64>,
}

fn main() -> ExitCode {
    ros_node::finish("organizer", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let launch = Launch::new("organizer", ros)?;
    let o = &launch.overrides;
    let common = args.common.resolve(o)?;
    let usage = |e: ros_node::params::ParamError| Exit::usage(e.to_string());
    let resend = match args.resend_ms {
        Some(v) => v,
        None => o.unsigned("resend_ms").map_err(usage)?.unwrap_or(20),
    }
    .max(1);
    let resend_max = match args.resend_max_ms {
        Some(v) => v,
        None => o.unsigned("resend_max_ms").map_err(usage)?.unwrap_or(500),
    }
    .max(resend);
    let scenario = load_scenario(&common)?;
    let mut params = scenario_params(&common, &scenario);
    params
        .int("resend_ms", resend as i64)
        .int("resend_max_ms", resend_max as i64);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let node = launch.start_node(&params)?;
        let mut organizer = Organizer::new(
            node,
            &scenario,
            common,
            Duration::from_millis(resend),
            Duration::from_millis(resend_max),
        )?;
        let result = organizer.run().await;
        organizer.into_node().shutdown().await;
        result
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

fn scenario_params(common: &Common, s: &Scenario) -> ParamTable {
    let mut t = ParamTable::new();
    t.string("scenario", &common.scenario_param())
        .string("scenario_name", &s.name)
        .string("case", s.organizer.case.name())
        .unsigned("seed", s.seed)
        .int("deadline_ms", common.deadline.as_millis() as i64)
        .double("join_timeout_s", common.join_timeout.as_secs_f64())
        .string("stats", &common.stats_param())
        .int("agents.pursuers", i64::from(s.agents.pursuers))
        .int("agents.evaders", i64::from(s.agents.evaders))
        .int("organizer.life", i64::from(s.organizer.life))
        .boolean(
            "organizer.reorganize_on_capture",
            s.organizer.reorganize_on_capture,
        )
        .double("payoff.sigma", s.payoff.sigma);
    t
}

struct Organizer {
    node: ros_node::RosNode,
    machine: OrganizerMachine,
    common: Common,
    outcome_pub: Publisher<CoalitionOutcome>,
    inquiry_pub: Publisher<CoalitionInquiry>,
    assignment_pub: Publisher<CoalitionAssignment>,
    map_pub: Publisher<PayoffMap>,
    resend: Duration,
    resend_max: Duration,
    stamps: Stamps,
    pursuers: usize,
}

impl Organizer {
    fn new(
        mut node: ros_node::RosNode,
        scenario: &Scenario,
        common: Common,
        resend: Duration,
        resend_max: Duration,
    ) -> Result<Self, Exit> {
        let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
        Ok(Self {
            outcome_pub: node.publisher(&topics::OUTCOME).map_err(fail)?,
            inquiry_pub: node.publisher(&topics::INQUIRY).map_err(fail)?,
            assignment_pub: node.publisher(&topics::ASSIGNMENT).map_err(fail)?,
            map_pub: node.publisher(&topics::PAYOFF_MAP).map_err(fail)?,
            machine: OrganizerMachine::new(scenario),
            node,
            stamps: Stamps::new(common.stats.clone()),
            pursuers: scenario.agents.pursuers as usize,
            common,
            resend,
            resend_max,
        })
    }

    async fn run(&mut self) -> Result<(), Exit> {
        let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
        let state_sub = self
            .node
            .subscription::<WorldState>(&topics::WORLD_STATE)
            .map_err(fail)?;
        let response_sub = self
            .node
            .subscription::<InquiryResponse>(&topics::RESPONSE)
            .map_err(fail)?;
        let result_sub = self
            .node
            .subscription::<EpisodeResult>(&topics::RESULT)
            .map_err(fail)?;
        let hello_pub = self.node.publisher::<Hello>(&topics::HELLO).map_err(fail)?;
        let terminated = ros_node::terminated();
        tokio::pin!(terminated);
        {
            let n = self.node.node();
            let p = self.pursuers;
            let mut links = Links::new();
            links
                .reader(n, &topics::WORLD_STATE, &state_sub, 1)
                .reader(n, &topics::RESPONSE, &response_sub, p)
                .writer(n, &topics::OUTCOME, &self.outcome_pub, p)
                .writer(n, &topics::INQUIRY, &self.inquiry_pub, p)
                .writer(n, &topics::PAYOFF_MAP, &self.map_pub, p)
                // The world counts rounds and flexibility from the assignments too.
                .writer(n, &topics::ASSIGNMENT, &self.assignment_pub, p + 1);
            let limit = links_limit(self.common.join_timeout);
            settle(&mut links, limit, terminated.as_mut(), "organizer").await?;
        }
        let mut heartbeat = Heartbeat::start(
            hello_pub,
            Hello {
                role: Hello::ROLE_ORGANIZER,
                id: 0,
                node_name: self.node.fully_qualified_name(),
            },
            HELLO_PERIOD,
        );
        let states = state_sub.async_stream();
        let responses = response_sub.async_stream();
        let results = result_sub.async_stream();
        tokio::pin!(states, responses, results);

        let mut watch = WorldWatch::new(
            self.common.join_timeout,
            self.common.deadline,
            Instant::now(),
        );
        let mut last_tick: Option<u64> = None;
        let mut round_tick: Option<u64> = None;
        let mut backoff = Backoff::new(self.resend, self.resend_max, Instant::now());
        // A round whose responses are overdue is formed without the silent pursuers, well
        // before the world's per-tick deadline, so a crashed pursuer stalls one round at most.
        let response_deadline = self.common.deadline / 2;
        let mut round_opened = Instant::now();
        loop {
            let waiting = self.machine.waiting_for().is_some();
            tokio::select! {
                code = &mut terminated => {
                    tracing::warn!("stopped by signal before the episode ended");
                    return Err(Exit::quiet(code));
                }
                Some(s) = states.next() => {
                    let Some(state) = ros_node::sample(s, "world state") else { continue };
                    watch.saw_state(Instant::now());
                    heartbeat.stop();
                    if state.finished {
                        // Only a state that fits the scenario ends the episode; a malformed
                        // one claiming the end is rejected like any other.
                        if let Err(e) = self.machine.on_world_state(&state) {
                            tracing::warn!("tick {}: {e}", state.tick);
                            continue;
                        }
                        tracing::info!(
                            "episode finished at tick {}; flexibility {} ({} retargets)",
                            state.tick,
                            self.machine.flexibility(),
                            self.machine.flexibility_retargets()
                        );
                        return Ok(());
                    }
                    match last_tick {
                        Some(t) if state.tick < t => continue,
                        Some(t) if state.tick == t => {
                            // The world asks again at the round's tick: some pursuer may
                            // lack the round's messages. Answered at the backoff's pace, so
                            // a slow round is not flooded while the world keeps asking.
                            let now = Instant::now();
                            if round_tick == Some(t) && backoff.is_due(now) {
                                self.publish(self.machine.resend());
                                backoff.fired(now);
                            }
                            continue;
                        }
                        _ => {}
                    }
                    self.stamps.mark("state", state.tick);
                    match self.machine.on_world_state(&state) {
                        Ok(out) => {
                            last_tick = Some(state.tick);
                            if !out.is_empty() {
                                round_tick = Some(state.tick);
                                round_opened = Instant::now();
                                backoff.reset(Instant::now());
                            }
                            if let Some(round) = inquiry_round(&out) {
                                self.stamps.mark_of("inquiry", round, state.tick);
                            }
                            self.publish(out);
                        }
                        Err(e) => tracing::warn!("tick {}: {e}", state.tick),
                    }
                }
                Some(r) = responses.next() => match r {
                    Ok((r, info)) => self.on_response(&r, &info, &mut backoff),
                    Err(e) => tracing::warn!("response not read: {e}"),
                },
                Some(r) = results.next() => {
                    if let Ok((r, _)) = r {
                        tracing::info!(
                            "episode result: {} ticks, captured all: {}",
                            r.iterations,
                            r.captured_all
                        );
                        return Ok(());
                    }
                }
                _ = sleep_until(backoff.due().into()), if waiting => {
                    if let Some((round, missing)) = self.machine.waiting_for() {
                        tracing::debug!(
                            "round {round}: re-publishing, no response yet from pursuers {missing:?}"
                        );
                        self.stamps.mark("resend", u64::from(round));
                        self.publish(self.machine.resend());
                    }
                    backoff.fired(Instant::now());
                }
                _ = sleep_until((round_opened + response_deadline).into()), if waiting => {
                    if let Some((round, missing)) = self.machine.waiting_for() {
                        tracing::warn!(
                            "round {round}: no response from pursuers {missing:?} within {} ms; forming without them",
                            response_deadline.as_millis()
                        );
                        let out = self.machine.close_round();
                        // With no response at all nothing forms; look again a deadline later
                        // rather than spin.
                        round_opened = Instant::now();
                        if !out.is_empty() {
                            self.stamps.mark("formed", u64::from(round));
                            backoff.reset(Instant::now());
                        }
                        self.publish(out);
                    }
                }
                _ = sleep_until(watch.gives_up_at().into()) => {
                    return Err(Exit::failure(watch.reason()));
                }
            }
        }
    }

    fn on_response(&mut self, r: &InquiryResponse, info: &MessageInfo, backoff: &mut Backoff) {
        let received = unix_ns();
        match self.machine.on_response(r) {
            Ok(out) => {
                let round = u64::from(r.round);
                self.stamps
                    .record("response", round, Some(u64::from(r.pursuer_id)), received);
                let formed = !out.is_empty();
                if formed {
                    tracing::debug!("round {round} formed");
                    self.stamps.mark("formed", round);
                    // Just published: a repeat is due only a full gap later.
                    backoff.reset(Instant::now());
                }
                self.publish(out);
                if formed {
                    self.stamps.mark("published", round);
                }
            }
            Err(e) => log_rejection(&e, r, &publisher_id(info)),
        }
    }

    /// The node alone, with this node's writers gone, ready to shut down. Writes the stats.
    fn into_node(self) -> ros_node::RosNode {
        if let Err(e) = self.stamps.write() {
            tracing::warn!("stats not written: {e}");
        }
        self.node
    }

    fn publish(&self, outputs: Vec<OrganizerOutput>) {
        for out in outputs {
            let sent = match out {
                OrganizerOutput::Outcome(m) => {
                    self.outcome_pub.publish(m).map_err(|e| e.to_string())
                }
                OrganizerOutput::Inquiry(m) => {
                    self.inquiry_pub.publish(m).map_err(|e| e.to_string())
                }
                OrganizerOutput::Assignment(m) => {
                    self.assignment_pub.publish(m).map_err(|e| e.to_string())
                }
                OrganizerOutput::PayoffMap(m) => self.map_pub.publish(m).map_err(|e| e.to_string()),
            };
            if let Err(e) = sent {
                tracing::warn!("not published: {e}");
            }
        }
    }
}

fn inquiry_round(out: &[OrganizerOutput]) -> Option<u64> {
    out.iter().find_map(|o| match o {
        OrganizerOutput::Inquiry(q) => Some(u64::from(q.round)),
        _ => None,
    })
}

/// Repeats and late answers are what re-sending produces; anything else is worth a warning.
fn log_rejection(e: &OrganizerRejection, r: &InquiryResponse, publisher: &str) {
    match e {
        OrganizerRejection::Duplicate(_) => {}
        OrganizerRejection::WrongRound { got, open } if open.is_none_or(|o| *got < o) => {}
        _ => tracing::warn!(
            "response of pursuer {} for round {} rejected: {e} (publisher {publisher})",
            r.pursuer_id,
            r.round
        ),
    }
}
