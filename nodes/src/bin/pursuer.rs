//! A pursuer node: the `PursuerMachine` on DDS. World states, inquiries, outcomes, assignments
//! and payoff maps go to the machine in whatever order DDS delivers them (the topics are
//! separate, so there is no order across them); the machine buffers until it holds what a tick
//! or a round needs and answers repeated inputs with the same outputs, which is all the repair
//! the world's and the organizer's re-sends require.

use clap::Parser;
use futures::StreamExt;
use pursuer::{PursuerMachine, PursuerOutput, PursuerRejection};
use pursuit_msgs::{
    topics, CoalitionAssignment, CoalitionInquiry, CoalitionOutcome, EpisodeResult, Hello,
    InquiryResponse, Move, PayoffMap, WorldState,
};
use ros_node::ros2_client::Publisher;
use ros_node::{
    links_limit, sample, settle, Common, CommonArgs, Exit, Heartbeat, Launch, Links, ParamTable,
    Stamps, WorldWatch, HELLO_PERIOD,
};
use std::process::ExitCode;
use std::time::Instant;
use tokio::time::sleep_until;
use world::Scenario;

#[derive(Debug, Parser)]
#[command(
    name = "pursuer",
    about = "One pursuer as a ROS 2 node (node name pursuer_<id>)",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    /// Which pursuer this is (0-based, below the scenario's pursuer count). Parameter `agent_id`.
    #[arg(long, value_name = "N")]
    id: Option<u32>,
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("pursuer", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let id = ros_node::agent_id(args.id, &ros, "pursuer")?;
    let launch = Launch::new(&format!("pursuer_{id}"), ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let scenario = load_scenario(&common)?;
    if id >= scenario.agents.pursuers {
        return Err(Exit::usage(format!(
            "pursuer id {id} is out of range: the scenario has {} pursuers",
            scenario.agents.pursuers
        )));
    }
    let mut params = ParamTable::new();
    params.int("agent_id", i64::from(id));
    scenario_params(&mut params, &common, &scenario);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = serve(&mut node, PursuerMachine::new(&scenario, id), &common).await;
        node.shutdown().await;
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

fn scenario_params(t: &mut ParamTable, common: &Common, s: &Scenario) {
    let q = &s.pursuer.qlearning;
    t.string("scenario", &common.scenario_param())
        .string("scenario_name", &s.name)
        .string("case", s.organizer.case.name())
        .unsigned("seed", s.seed)
        .int("deadline_ms", common.deadline.as_millis() as i64)
        .double("join_timeout_s", common.join_timeout.as_secs_f64())
        .string("stats", &common.stats_param())
        .double("pursuer.pursuit_range", s.pursuer.pursuit_range)
        .double("pursuer.qlearning.discount", q.discount)
        .int("pursuer.qlearning.max_sweeps", i64::from(q.max_sweeps))
        .int("pursuer.engage_radius", i64::from(s.pursuer.engage_radius));
}

struct Outputs {
    response_pub: Publisher<InquiryResponse>,
    move_pub: Publisher<Move>,
    stamps: Stamps,
}

impl Outputs {
    fn publish(&mut self, result: Result<Vec<PursuerOutput>, PursuerRejection>, what: &str) {
        match result {
            Ok(out) => {
                for o in out {
                    let sent = match o {
                        PursuerOutput::Response(r) => {
                            let round = u64::from(r.round);
                            let sent = self.response_pub.publish(r).map_err(|e| e.to_string());
                            self.stamps.mark("response_out", round);
                            sent
                        }
                        PursuerOutput::Move(m) => {
                            let tick = m.tick;
                            let sent = self.move_pub.publish(m).map_err(|e| e.to_string());
                            self.stamps.mark("move_out", tick);
                            sent
                        }
                    };
                    if let Err(e) = sent {
                        tracing::warn!("not published: {e}");
                    }
                }
            }
            // Older inputs are what re-sending and reordering produce; not worth a warning.
            Err(PursuerRejection::Stale(why)) => tracing::debug!("{what} ignored: {why}"),
            Err(e) => tracing::warn!("{what} rejected: {e}"),
        }
    }
}

async fn serve(
    node: &mut ros_node::RosNode,
    mut machine: PursuerMachine,
    common: &Common,
) -> Result<(), Exit> {
    let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
    let state_sub = node
        .subscription::<WorldState>(&topics::WORLD_STATE)
        .map_err(fail)?;
    let inquiry_sub = node
        .subscription::<CoalitionInquiry>(&topics::INQUIRY)
        .map_err(fail)?;
    let outcome_sub = node
        .subscription::<CoalitionOutcome>(&topics::OUTCOME)
        .map_err(fail)?;
    let assignment_sub = node
        .subscription::<CoalitionAssignment>(&topics::ASSIGNMENT)
        .map_err(fail)?;
    let map_sub = node
        .subscription::<PayoffMap>(&topics::PAYOFF_MAP)
        .map_err(fail)?;
    let result_sub = node
        .subscription::<EpisodeResult>(&topics::RESULT)
        .map_err(fail)?;
    let mut out = Outputs {
        response_pub: node.publisher(&topics::RESPONSE).map_err(fail)?,
        move_pub: node.publisher(&topics::MOVES).map_err(fail)?,
        stamps: Stamps::new(common.stats.clone()),
    };
    let hello_pub = node.publisher::<Hello>(&topics::HELLO).map_err(fail)?;
    let terminated = ros_node::terminated();
    tokio::pin!(terminated);
    {
        let n = node.node();
        let mut links = Links::new();
        links
            .reader(n, &topics::WORLD_STATE, &state_sub, 1)
            .reader(n, &topics::INQUIRY, &inquiry_sub, 1)
            .reader(n, &topics::OUTCOME, &outcome_sub, 1)
            .reader(n, &topics::ASSIGNMENT, &assignment_sub, 1)
            .reader(n, &topics::PAYOFF_MAP, &map_sub, 1)
            .writer(n, &topics::RESPONSE, &out.response_pub, 1)
            .writer(n, &topics::MOVES, &out.move_pub, 1);
        let limit = links_limit(common.join_timeout);
        settle(&mut links, limit, terminated.as_mut(), "pursuer").await?;
    }
    let mut heartbeat = Heartbeat::start(
        hello_pub,
        Hello {
            role: Hello::ROLE_PURSUER,
            id: machine.id(),
            node_name: node.fully_qualified_name(),
        },
        HELLO_PERIOD,
    );
    let states = state_sub.async_stream();
    let inquiries = inquiry_sub.async_stream();
    let outcomes = outcome_sub.async_stream();
    let assignments = assignment_sub.async_stream();
    let maps = map_sub.async_stream();
    let results = result_sub.async_stream();
    tokio::pin!(states, inquiries, outcomes, assignments, maps, results);
    let mut watch = WorldWatch::new(common.join_timeout, common.deadline, Instant::now());
    // The loop's every exit goes through here, so the stats are written whatever the ending.
    let ended = async {
        loop {
            tokio::select! {
                code = &mut terminated => {
                    tracing::warn!("stopped by signal before the episode ended");
                    return Err(Exit::quiet(code));
                }
                Some(s) = states.next() => {
                    let Some(state) = sample(s, "world state") else { continue };
                    out.stamps.mark("state", state.tick);
                    watch.saw_state(Instant::now());
                    heartbeat.stop();
                    // The machine validates first: only a state that fits the scenario may
                    // end the episode.
                    let taken = machine.on_world_state(&state);
                    let valid = taken.is_ok();
                    out.publish(taken, "world state");
                    if state.finished && valid {
                        let (s, t, b) = machine.counters();
                        tracing::info!(
                            "episode finished at tick {}; successes {s}, tasks {t}, abandoned {b}",
                            state.tick
                        );
                        return Ok(());
                    }
                }
                Some(q) = inquiries.next() => {
                    if let Some(q) = sample(q, "inquiry") {
                        out.stamps.mark("inquiry", u64::from(q.round));
                        out.publish(machine.on_inquiry(&q), "inquiry");
                    }
                }
                Some(o) = outcomes.next() => {
                    if let Some(o) = sample(o, "outcome") {
                        out.stamps.mark("outcome", u64::from(o.round));
                        out.publish(machine.on_outcome(&o), "outcome");
                    }
                }
                Some(a) = assignments.next() => {
                    if let Some(a) = sample(a, "assignment") {
                        out.stamps.mark("assignment", u64::from(a.round));
                        out.publish(machine.on_assignment(&a), "assignment");
                    }
                }
                Some(m) = maps.next() => {
                    if let Some(m) = sample(m, "payoff map") {
                        out.stamps.mark_of("map", u64::from(m.round), u64::from(m.group_id));
                        out.publish(machine.on_payoff_map(&m), "payoff map");
                    }
                }
                Some(r) = results.next() => {
                    if r.is_ok() {
                        tracing::info!("episode result received");
                        return Ok(());
                    }
                }
                _ = sleep_until(watch.gives_up_at().into()) => {
                    return Err(Exit::failure(watch.reason()));
                }
            }
        }
    }
    .await;
    if let Err(e) = out.stamps.write() {
        tracing::warn!("stats not written: {e}");
    }
    ended
}
