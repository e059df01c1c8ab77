//! Each role's declared parameters (what `ros2 param list` shows): the ones that select the
//! run, shared by every node, then the role's own. One table per role, used by its binary and
//! by the world when it hosts every node (`--layout all-in-one`), and one catalogue of
//! descriptions per role, which `ros2 param describe` shows. Every parameter is read-only: the
//! values are fixed for the episode (set them with a flag or `--ros-args -p` at the start).

use ros_node::{Common, ParamTable};
use std::time::Duration;
use world::Scenario;

/// What the shared parameters mean, on every node.
pub const SHARED: &[(&str, &str)] = &[
    (
        "scenario",
        "Scenario file (TOML) the node loaded; builtin:paper for the paper's setup built in.",
    ),
    ("scenario_name", "The scenario's name, from its file."),
    (
        "case",
        "The organizer's case: AGR, AGRMF, SOFM+AGRMF, KMEANS+AGRMF or DBSCAN+AGRMF.",
    ),
    (
        "seed",
        "The episode seed; every agent's random stream is derived from it (a decimal string \
         when it exceeds a ROS integer).",
    ),
    (
        "episodes",
        "Episodes per case on consecutive seeds from the scenario's (the paper's experiment on \
         one set of nodes); every node of the run is given the same.",
    ),
    (
        "cases",
        "The cases run in turn, comma-separated; empty for the scenario's case.",
    ),
    (
        "deadline_ms",
        "Per-tick deadline in ms: the world then moves on without the missing moves; agents \
         give up after ten deadlines of a silent world.",
    ),
    (
        "join_timeout_s",
        "Seconds to wait for the peers: the world for every hello, the others for the first \
         state.",
    ),
    (
        "failover_after_ms",
        "Organizer failover: a pursuer takes the organizer's role after this many ms of its \
         silence while a round is due; 0 for none. Every node of the run is given the same.",
    ),
    (
        "stats",
        "File for the node's protocol event timestamps (JSON lines), or empty for none.",
    ),
    (
        "agent_id",
        "Which agent of its role this node is (pursuer_<id>, evader_<id>).",
    ),
    (
        "agents.pursuers",
        "Number of pursuers in the scenario (agents.pursuers).",
    ),
    (
        "agents.evaders",
        "Number of evaders in the scenario (agents.evaders).",
    ),
    (
        "organizer.life",
        "Ticks a coalition round lasts before the next one opens (organizer.life).",
    ),
    (
        "evader.policy",
        "The evaders' policy: random, flee, static or learning (evader.policy).",
    ),
];

/// The organizer's own.
pub const ORGANIZER: &[(&str, &str)] = &[
    (
        "organizer.reorganize_on_capture",
        "Whether a capture opens a new coalition round at once (organizer.reorganize_on_capture).",
    ),
    (
        "payoff.sigma",
        "Width in cells of the Gaussian payoff map around each evader (eq. 4, payoff.sigma).",
    ),
    (
        "resend_ms",
        "Least wait in ms before a round whose responses are missing is published again.",
    ),
    (
        "resend_max_ms",
        "Largest gap in ms between re-publishes of one round (the gap doubles up to it).",
    ),
];

/// A pursuer's own.
pub const PURSUER: &[(&str, &str)] = &[
    (
        "pursuer.pursuit_range",
        "Cells within which a pursuer sees evaders and answers inquiries (pursuer.pursuit_range).",
    ),
    (
        "pursuer.qlearning.discount",
        "Discount factor of the pursuers' Q-learning on the payoff map.",
    ),
    (
        "pursuer.qlearning.max_sweeps",
        "Most value-iteration sweeps of the pursuers' Q-learning per decision.",
    ),
    (
        "pursuer.engage_radius",
        "Distance in cells at which a coalition switches to the joint capture step.",
    ),
];

/// An evader's own.
pub const EVADER: &[(&str, &str)] = &[
    (
        "evader.flee_radius",
        "Distance in cells within which a fleeing evader reacts to pursuers.",
    ),
    (
        "evader.learning.radius",
        "Radius in cells of the danger map a learning evader builds from nearby pursuers.",
    ),
    (
        "evader.learning.sigma",
        "Width in cells of each pursuer's danger on a learning evader's map.",
    ),
    (
        "evader.learning.discount",
        "Discount factor of a learning evader's Q-learning.",
    ),
    (
        "evader.learning.max_sweeps",
        "Most value-iteration sweeps of a learning evader's Q-learning per decision.",
    ),
];

/// The world's own.
pub const WORLD: &[(&str, &str)] = &[
    (
        "resend_ms",
        "Least wait in ms before a state whose moves are missing is published again.",
    ),
    (
        "resend_max_ms",
        "Largest gap in ms between re-publishes of one state (the gap doubles up to it).",
    ),
    (
        "progress_every",
        "A progress line every this many ticks; 0 for none.",
    ),
    (
        "layout",
        "How the run's nodes are spread over processes: process, composed or all-in-one.",
    ),
    (
        "per_process",
        "With layout composed: at most this many agent nodes per process (0: all of a role \
         in one); counts the processes in the result's timing.",
    ),
    (
        "tick_period_ms",
        "Wall time per tick in ms for a paced run (0: as fast as the lockstep allows); the \
         sim time on /clock advances by it each tick.",
    ),
    (
        "linger_s",
        "Seconds the world's writers stay after the run, for late readers of the result.",
    ),
    (
        "run_id",
        "The run id every message of the run carries (drawn at random when not given); a \
         sample of another run is ignored by every node.",
    ),
    (
        "result",
        "File the episode result (JSON) is written to at the end, or empty.",
    ),
    (
        "trace",
        "File the trace (JSON lines, one per tick) is written to, or empty.",
    ),
    (
        "hold_until",
        "File the world's driver waits for before the episode starts (a recorder's matched \
         file), or empty.",
    ),
    (
        "record",
        "Bag directory a recorder hosted in the world's process records the run into, or \
         empty.",
    ),
    (
        "record_viz",
        "Whether the hosted recorder records the visualizer's topics too.",
    ),
    (
        "checkpoint",
        "File the world's checkpoint is written to at every tick (temp file, fsync, rename), \
         or empty.",
    ),
    (
        "resume",
        "Checkpoint file the world goes on from (a restarted world), or empty.",
    ),
    ("world.width", "Grid width in cells (world.width)."),
    ("world.height", "Grid height in cells (world.height)."),
    (
        "world.max_iterations",
        "Tick cap of the episode (world.max_iterations).",
    ),
];

/// The visualizer's own.
pub const VISUALIZER: &[(&str, &str)] = &[
    (
        "linger_s",
        "Seconds the visualizer stays up after the episode result.",
    ),
    (
        "frame_id",
        "The frame every marker and grid is published in.",
    ),
];

/// The recorder's own.
pub const RECORDER: &[(&str, &str)] = &[
    ("output", "The bag directory the recording is written to."),
    (
        "grace_ms",
        "Milliseconds the recorder goes on after the run's last result.",
    ),
    ("viz", "Whether the visualizer's topics are recorded too."),
];

/// The player's own.
pub const PLAYER: &[(&str, &str)] = &[
    ("bag", "The bag played."),
    ("rate", "Pace relative to the recording."),
];

/// Describes every parameter of `t` from the shared catalogue and `own`.
pub fn describe(t: &mut ParamTable, own: &[(&str, &str)]) {
    t.describe_from(SHARED).describe_from(own);
}

/// The parameters that select the run, shared by every node.
pub fn shared(t: &mut ParamTable, common: &Common, s: &Scenario) {
    t.string("scenario", &common.scenario_param())
        .string("scenario_name", &s.name)
        .string("case", s.organizer.case.name())
        .unsigned("seed", s.seed)
        .unsigned("episodes", common.episodes)
        .string("cases", common.cases.as_deref().unwrap_or(""))
        .int("deadline_ms", common.deadline.as_millis() as i64)
        .double("join_timeout_s", common.join_timeout.as_secs_f64())
        .unsigned("failover_after_ms", s.organizer.failover_after_ms)
        .string("stats", &common.stats_param());
    t.describe_from(SHARED);
}

pub fn organizer(
    common: &Common,
    s: &Scenario,
    resend: Duration,
    resend_max: Duration,
) -> ParamTable {
    let mut t = ParamTable::new();
    shared(&mut t, common, s);
    t.int("agents.pursuers", i64::from(s.agents.pursuers))
        .int("agents.evaders", i64::from(s.agents.evaders))
        .int("organizer.life", i64::from(s.organizer.life))
        .boolean(
            "organizer.reorganize_on_capture",
            s.organizer.reorganize_on_capture,
        )
        .double("payoff.sigma", s.payoff.sigma)
        .int("resend_ms", resend.as_millis() as i64)
        .int("resend_max_ms", resend_max.as_millis() as i64);
    describe(&mut t, ORGANIZER);
    t
}

/// A pursuer's, besides `agent_id`.
pub fn pursuer(t: &mut ParamTable, common: &Common, s: &Scenario) {
    let q = &s.pursuer.qlearning;
    shared(t, common, s);
    t.double("pursuer.pursuit_range", s.pursuer.pursuit_range)
        .double("pursuer.qlearning.discount", q.discount)
        .int("pursuer.qlearning.max_sweeps", i64::from(q.max_sweeps))
        .int("pursuer.engage_radius", i64::from(s.pursuer.engage_radius));
    describe(t, PURSUER);
}

/// An evader's, besides `agent_id`.
pub fn evader(t: &mut ParamTable, common: &Common, s: &Scenario) {
    let l = &s.evader.learning;
    shared(t, common, s);
    t.string("evader.policy", s.evader.policy.name())
        .int("evader.flee_radius", i64::from(s.evader.flee_radius))
        .int("evader.learning.radius", i64::from(l.radius))
        .double("evader.learning.sigma", l.sigma)
        .double("evader.learning.discount", l.discount)
        .int("evader.learning.max_sweeps", i64::from(l.max_sweeps));
    describe(t, EVADER);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn common() -> Common {
        ros_node::CommonArgs::default()
            .resolve(&ros_node::Overrides::default())
            .unwrap()
    }

    #[test]
    fn every_role_parameter_has_a_description() {
        let c = common();
        let s = c.load_scenario().unwrap();
        let o = organizer(
            &c,
            &s,
            Duration::from_millis(20),
            Duration::from_millis(500),
        );
        assert!(
            o.undescribed().is_empty(),
            "organizer: {:?}",
            o.undescribed()
        );
        let mut p = ParamTable::new();
        p.int("agent_id", 0);
        pursuer(&mut p, &c, &s);
        assert!(p.undescribed().is_empty(), "pursuer: {:?}", p.undescribed());
        let mut e = ParamTable::new();
        e.int("agent_id", 0);
        evader(&mut e, &c, &s);
        assert!(e.undescribed().is_empty(), "evader: {:?}", e.undescribed());
        assert!(e.read_only("evader.policy") && !e.read_only("no_such"));
    }

    #[test]
    fn catalogues_name_each_parameter_once_and_say_something() {
        for cat in [SHARED, ORGANIZER, PURSUER, EVADER, WORLD, VISUALIZER] {
            let mut names: Vec<&str> = cat.iter().map(|(n, _)| *n).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), cat.len());
            for (n, d) in cat {
                assert!(d.len() > 10 && d.ends_with('.'), "{n}: {d}");
            }
        }
    }
}
