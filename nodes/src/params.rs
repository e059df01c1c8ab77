//! Each role's declared parameters (what `ros2 param list` shows): the ones that select the
//! run, shared by every node, then the role's own. One table per role, used by its binary and
//! by the world when it hosts every node (`--layout all-in-one`).

use ros_node::{Common, ParamTable};
use std::time::Duration;
use world::Scenario;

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
        .string("stats", &common.stats_param());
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
}
