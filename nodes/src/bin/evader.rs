//! An evader node: the `EvaderMachine` on DDS. Every world state gets the machine's move for
//! its tick; a repeated state gets the same move again (the machine draws once per tick), which
//! is how the world repairs a lost move.

use clap::Parser;
use evader::EvaderMachine;
use futures::StreamExt;
use pursuit_msgs::{topics, EpisodeResult, Hello, Move, WorldState};
use ros_node::{
    links_limit, settle, Common, CommonArgs, Exit, Heartbeat, Launch, Links, ParamTable, Stamps,
    WorldWatch, HELLO_PERIOD,
};
use std::process::ExitCode;
use std::time::Instant;
use tokio::time::sleep_until;
use world::Scenario;

#[derive(Debug, Parser)]
#[command(
    name = "evader",
    about = "One evader as a ROS 2 node (node name evader_<id>)",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    /// Which evader this is (0-based, below the scenario's evader count). Parameter `agent_id`.
    #[arg(long, value_name = "N")]
    id: Option<u32>,
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("evader", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let id = ros_node::agent_id(args.id, &ros, "evader")?;
    let launch = Launch::new(&format!("evader_{id}"), ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let scenario = load_scenario(&common)?;
    if id >= scenario.agents.evaders {
        return Err(Exit::usage(format!(
            "evader id {id} is out of range: the scenario has {} evaders",
            scenario.agents.evaders
        )));
    }
    let mut params = ParamTable::new();
    params.int("agent_id", i64::from(id));
    scenario_params(&mut params, &common, &scenario);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = serve(&mut node, EvaderMachine::new(&scenario, id), &common).await;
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
    t.string("scenario", &common.scenario_param())
        .string("scenario_name", &s.name)
        .string("case", s.organizer.case.name())
        .unsigned("seed", s.seed)
        .int("deadline_ms", common.deadline.as_millis() as i64)
        .double("join_timeout_s", common.join_timeout.as_secs_f64())
        .string("stats", &common.stats_param())
        .string("evader.policy", s.evader.policy.name())
        .int("evader.flee_radius", i64::from(s.evader.flee_radius))
        .int(
            "evader.learning.radius",
            i64::from(s.evader.learning.radius),
        )
        .double("evader.learning.sigma", s.evader.learning.sigma)
        .double("evader.learning.discount", s.evader.learning.discount)
        .int(
            "evader.learning.max_sweeps",
            i64::from(s.evader.learning.max_sweeps),
        );
}

async fn serve(
    node: &mut ros_node::RosNode,
    mut machine: EvaderMachine,
    common: &Common,
) -> Result<(), Exit> {
    let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
    let state_sub = node
        .subscription::<WorldState>(&topics::WORLD_STATE)
        .map_err(fail)?;
    let result_sub = node
        .subscription::<EpisodeResult>(&topics::RESULT)
        .map_err(fail)?;
    let move_pub = node.publisher::<Move>(&topics::MOVES).map_err(fail)?;
    let hello_pub = node.publisher::<Hello>(&topics::HELLO).map_err(fail)?;
    let terminated = ros_node::terminated();
    tokio::pin!(terminated);
    {
        let n = node.node();
        let mut links = Links::new();
        links.reader(n, &topics::WORLD_STATE, &state_sub, 1).writer(
            n,
            &topics::MOVES,
            &move_pub,
            1,
        );
        let limit = links_limit(common.join_timeout);
        settle(&mut links, limit, terminated.as_mut(), "evader").await?;
    }
    let mut heartbeat = Heartbeat::start(
        hello_pub,
        Hello {
            role: Hello::ROLE_EVADER,
            id: machine.id(),
            node_name: node.fully_qualified_name(),
        },
        HELLO_PERIOD,
    );
    let states = state_sub.async_stream();
    let results = result_sub.async_stream();
    tokio::pin!(states, results);
    let mut watch = WorldWatch::new(common.join_timeout, common.deadline, Instant::now());
    let mut stamps = Stamps::new(common.stats.clone());
    // The loop's every exit goes through here, so the stats are written whatever the ending.
    let ended = async {
        loop {
            tokio::select! {
                code = &mut terminated => {
                    tracing::warn!("stopped by signal before the episode ended");
                    return Err(Exit::quiet(code));
                }
                Some(s) = states.next() => {
                    let Some(state) = ros_node::sample(s, "world state") else { continue };
                    stamps.mark("state", state.tick);
                    watch.saw_state(Instant::now());
                    heartbeat.stop();
                    // The machine validates first: only a state that fits the scenario may
                    // end the episode.
                    match machine.on_world_state(&state) {
                        Ok(_) if state.finished => {
                            tracing::info!("episode finished at tick {}", state.tick);
                            return Ok(());
                        }
                        Ok(Some(m)) => {
                            if let Err(e) = move_pub.publish(m) {
                                tracing::warn!("tick {}: move not published: {e}", state.tick);
                            }
                            stamps.mark("move_out", state.tick);
                        }
                        Ok(None) => {}
                        Err(e) => tracing::warn!("tick {}: {e}", state.tick),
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
    if let Err(e) = stamps.write() {
        tracing::warn!("stats not written: {e}");
    }
    ended
}
