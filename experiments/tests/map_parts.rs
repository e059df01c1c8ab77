//! Payoff maps in parts on the in-memory pump: groups spread over a 400 × 400 grid, whose
//! maps go out as several parts each, survive loss (a lost part is repaired late or by the
//! organizer's re-send of the round, like any message) and end in the trajectory of the
//! perfect network, and of the in-process run.

use experiments::episode::{network_of, run_episode, virtual_limit};
use experiments::network::{Conditions, NetworkRun, Observer, Role};
use pursuit_msgs::Message;
use std::collections::BTreeMap;
use std::time::Instant;
use world::driver::{Ending, Level};
use world::{Case, Scenario};

/// 400 × 400, 12 pursuers, 8 evaders spread over it: grouped, a group's map spans the grid.
fn scenario(case: Case) -> Scenario {
    let text = include_str!("../../scenarios/small.toml")
        .replace("width = 30", "width = 400")
        .replace("height = 30", "height = 400")
        .replace("max_iterations = 500", "max_iterations = 40")
        .replace("pursuers = 6", "pursuers = 12")
        .replace("evaders = 2", "evaders = 8");
    let mut s = Scenario::from_toml(&text).expect("the scenario");
    s.organizer.case = case;
    s.seed = 2;
    s
}

/// The parts per (round, group) the organizer published.
#[derive(Default)]
struct Parts(BTreeMap<(u32, u32), u32>);

impl Observer for Parts {
    fn on_publish(&mut self, from: Role, message: &Message) {
        if let (Role::Organizer, Message::PayoffMap(m)) = (from, message) {
            self.0.insert((m.round, m.group_id), m.parts);
        }
    }
}

fn run(s: &Scenario, conditions: Conditions, parts: &mut Parts) -> NetworkRun {
    let mut net = network_of(s, conditions, Instant::now());
    net.observe(parts);
    net.run(virtual_limit(s)).expect("no trace to fail")
}

fn hash(run: &NetworkRun) -> String {
    run.report()
        .expect("the world finished")
        .result
        .trajectory_hash
        .clone()
}

#[test]
fn maps_in_parts_survive_loss_with_the_same_trajectory() {
    for case in [Case::SofmAgrmf, Case::DbscanAgrmf] {
        let s = scenario(case);
        let mut parts = Parts::default();
        let perfect = run(&s, Conditions::PERFECT, &mut parts);
        assert_eq!(perfect.logs_at(Level::Warn).count(), 0, "{case}");
        assert_eq!(
            hash(&perfect),
            run_episode(&s, None).unwrap().result.trajectory_hash,
            "{case}"
        );
        let most = parts.0.values().copied().max().unwrap_or(0);
        assert!(most > 1, "{case}: every map was one part: {:?}", parts.0);
        for (seed, loss) in [(3, 0.05), (9, 0.2)] {
            let lossy = run(&s, Conditions::lossy(loss, seed), &mut Parts::default());
            assert!(lossy.traffic.lost > 0, "{case}: {:?}", lossy.traffic);
            assert_eq!(hash(&lossy), hash(&perfect), "{case}, loss {loss}");
            for (name, ending) in &lossy.endings {
                assert!(
                    matches!(ending, Some(Ending::Finished)),
                    "{case}: {name} ended {ending:?}"
                );
            }
        }
    }
}
