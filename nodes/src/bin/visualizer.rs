//! The visualizer node: listens to the episode (world states, coalition assignments, payoff
//! maps, the result) and publishes it for RViz2 and Foxglove as standard messages: markers on
//! `/pursuit/markers`, the obstacles on `/pursuit/map`, each group's payoff map on
//! `/pursuit/payoff/group_<k>` and the frame `map` on `/tf_static` (docs/PROTOCOL.md,
//! "Visualization"). What to publish is computed by `viz::Scene`; this file is only the DDS
//! side. It takes no part in the protocol (no hello, no moves), so a run with or without it
//! is the same episode.

use clap::Parser;
use futures::StreamExt;
use pursuit_msgs::{topics, CoalitionAssignment, EpisodeResult, PayoffMap, WorldState};
use ros_node::ros2_client::Publisher;
use ros_node::{Common, CommonArgs, Exit, Launch, ParamTable};
use ros_std_msgs::builtin_interfaces::Time;
use ros_std_msgs::nav_msgs::OccupancyGrid;
use ros_std_msgs::tf2_msgs::TFMessage;
use ros_std_msgs::visualization_msgs::MarkerArray;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tokio::time::sleep_until;
use viz::Scene;
use world::driver::{Admit, Episodes, WorldWatch};

#[derive(Debug, Parser)]
#[command(
    name = "visualizer",
    about = "Publishes a pursuit episode for RViz2 and Foxglove (node name visualizer)",
    after_help = "ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/run1); see \
                  docs/RUNNING.md."
)]
struct Args {
    /// Seconds to stay after the episode's result, still serving the last markers and grids to
    /// viewers that join late [default: 0]. Parameter `linger_s`.
    #[arg(long, value_name = "S")]
    linger_s: Option<f64>,
    #[command(flatten)]
    common: CommonArgs,
}

fn main() -> ExitCode {
    ros_node::finish("visualizer", run())
}

fn run() -> Result<(), Exit> {
    let (args, ros) = ros_node::parse_command_line::<Args>()?;
    let launch = Launch::new("visualizer", ros)?;
    let common = args.common.resolve(&launch.overrides)?;
    let linger = match args.linger_s {
        Some(s) => s,
        None => launch
            .overrides
            .number("linger_s")
            .map_err(|e| Exit::usage(e.to_string()))?
            .unwrap_or(0.0),
    };
    if !(linger.is_finite() && (0.0..=86_400.0).contains(&linger)) {
        return Err(Exit::usage(format!(
            "--linger-s must be in [0, 86400] (got {linger})"
        )));
    }
    let plan = common.load_plan()?;
    let scenario = plan.scenario(0);
    let mut params = ParamTable::new();
    pursuit_nodes::params::shared(&mut params, &common, &scenario);
    params
        .double("linger_s", linger)
        .string("frame_id", viz::FRAME);
    pursuit_nodes::params::describe(&mut params, pursuit_nodes::params::VISUALIZER);
    let rt = ros_node::runtime()?;
    rt.block_on(async {
        let mut node = launch.start_node(&params)?;
        let result = serve(
            &mut node,
            Episodes::new(plan),
            &common,
            linger,
            launch.startup(),
        )
        .await;
        node.shutdown().await;
        result
    })
}

/// Now, as a ROS time stamp.
fn now() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    Time::from_nanos(ns)
}

struct Outputs {
    markers: Publisher<MarkerArray>,
    map: Publisher<OccupancyGrid>,
    /// Indexed by group id.
    payoff: Vec<Publisher<OccupancyGrid>>,
    tf_static: Publisher<TFMessage>,
}

impl Outputs {
    fn markers(&self, scene: &Scene) {
        if let Err(e) = self.markers.publish(scene.markers(now())) {
            tracing::warn!("markers not published: {e}");
        }
    }

    fn payoff(&self, scene: &Scene, group: u32) {
        if let Some(p) = self.payoff.get(group as usize) {
            if let Err(e) = p.publish(scene.payoff_grid(group, now())) {
                tracing::warn!("payoff grid of group {group} not published: {e}");
            }
        }
    }
}

/// Follows the run from episode to episode: `false` for a sample of an episode that is over;
/// a later episode's first sample starts its scene afresh (and sends its obstacle map).
fn follow(episodes: &mut Episodes, scene: &mut Scene, out: &Outputs, episode: u32) -> bool {
    match episodes.admit_episode(Some(episode)) {
        Admit::Current => true,
        Admit::Other => false,
        Admit::Next(k) => {
            *scene = Scene::new(&episodes.start(k));
            if let Err(e) = out.map.publish(scene.obstacle_grid(now())) {
                tracing::warn!("obstacle map not published: {e}");
            }
            true
        }
    }
}

async fn serve(
    node: &mut ros_node::RosNode,
    mut episodes: Episodes,
    common: &Common,
    linger: f64,
    startup: &ros_node::startup::StartupWatch,
) -> Result<(), Exit> {
    let mut scene = Scene::new(&episodes.scenario());
    let fail = |e: ros_node::NodeError| Exit::failure(e.to_string());
    let state_sub = node
        .subscription::<WorldState>(&topics::WORLD_STATE)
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
    let mut payoff = Vec::new();
    for g in 0..scene.max_groups() {
        // The table's topic names are static; one per group is made here, a few dozen at
        // most (a group has at least one evader), for the node's whole life.
        let name: &'static str = Box::leak(topics::payoff_grid_name(g).into_boxed_str());
        let topic = topics::Topic {
            name,
            ..topics::PAYOFF_GRID
        };
        payoff.push(node.publisher::<OccupancyGrid>(&topic).map_err(fail)?);
    }
    let out = Outputs {
        markers: node
            .publisher::<MarkerArray>(&topics::MARKERS)
            .map_err(fail)?,
        map: node
            .publisher::<OccupancyGrid>(&topics::MAP)
            .map_err(fail)?,
        payoff,
        tf_static: node
            .publisher::<TFMessage>(&topics::TF_STATIC)
            .map_err(fail)?,
    };
    startup.up();
    // What does not change: sent once, kept by the transient-local writers for late viewers.
    if let Err(e) = out.tf_static.publish(Scene::static_transforms(now())) {
        tracing::warn!("static transform not published: {e}");
    }
    if let Err(e) = out.map.publish(scene.obstacle_grid(now())) {
        tracing::warn!("obstacle map not published: {e}");
    }
    out.markers(&scene);

    let terminated = ros_node::terminated();
    tokio::pin!(terminated);
    let states = state_sub.async_stream();
    let assignments = assignment_sub.async_stream();
    let maps = map_sub.async_stream();
    let results = result_sub.async_stream();
    tokio::pin!(states, assignments, maps, results);
    let mut watch = WorldWatch::new(common.join_timeout, common.deadline, Instant::now());
    loop {
        tokio::select! {
            code = &mut terminated => return Err(Exit::quiet(code)),
            Some(s) = states.next() => {
                let Some(state) = ros_node::sample(s, "world state") else { continue };
                watch.saw_state(Instant::now());
                if !follow(&mut episodes, &mut scene, &out, state.episode) {
                    continue;
                }
                match scene.on_world_state(&state) {
                    Ok(()) => out.markers(&scene),
                    Err(viz::Ignored::Stale) => {}
                    Err(e) => tracing::warn!("tick {}: {e}", state.tick),
                }
            }
            Some(a) = assignments.next() => {
                let Some(a) = ros_node::sample(a, "assignment") else { continue };
                if !follow(&mut episodes, &mut scene, &out, a.episode) {
                    continue;
                }
                match scene.on_assignment(&a) {
                    Ok(()) => {
                        // Every group's grid: the new round's, and empty ones for the groups
                        // it no longer has.
                        for g in 0..scene.max_groups() {
                            out.payoff(&scene, g);
                        }
                        out.markers(&scene);
                    }
                    Err(viz::Ignored::Stale) => {}
                    Err(e) => tracing::warn!("round {}: {e}", a.round),
                }
            }
            Some(m) = maps.next() => {
                let Some(m) = ros_node::sample(m, "payoff map") else { continue };
                if !follow(&mut episodes, &mut scene, &out, m.episode) {
                    continue;
                }
                match scene.on_payoff_map(&m) {
                    Ok(Some(g)) => out.payoff(&scene, g),
                    Ok(None) | Err(viz::Ignored::Stale) => {}
                    Err(e) => tracing::warn!("round {} group {}: {e}", m.round, m.group_id),
                }
            }
            Some(r) = results.next() => {
                let Some(r) = ros_node::sample(r, "result") else { continue };
                let current = follow(&mut episodes, &mut scene, &out, r.episode);
                if current && episodes.is_last() {
                    tracing::info!("episode result received at tick {:?}", scene.tick());
                    break;
                }
            }
            _ = sleep_until(watch.gives_up_at().into()) => {
                return Err(Exit::failure(watch.reason()));
            }
        }
    }
    if linger > 0.0 {
        tokio::select! {
            code = &mut terminated => return Err(Exit::quiet(code)),
            _ = tokio::time::sleep(Duration::from_secs_f64(linger)) => {}
        }
    }
    Ok(())
}
