//! The messages of a large-scenario episode against a DDS sample of 64 KiB on the wire (the
//! CDR payload ros2-client publishes, header included), in every case: states of 420 agents,
//! inquiries of 90 evaders, responses, assignments, payoff maps' parts, outcomes and the
//! result. The episode is cut short (the first rounds are the widest: every evader is
//! still free), since sizes depend on how many agents and evaders there are, not on the tick.

use experiments::episode::run_episode_observed;
use experiments::network::{Observer, Role};
use pursuit_bag::cdr;
use pursuit_msgs::Message;
use std::collections::BTreeMap;
use world::Scenario;

/// The largest payload each topic carried, and the most parts of a map.
#[derive(Default)]
struct Largest(BTreeMap<&'static str, usize>, u32);

impl Observer for Largest {
    fn on_publish(&mut self, _from: Role, message: &Message) {
        macro_rules! encode {
            ($($variant:ident($ty:ty)),* $(,)?) => {
                match message {
                    $(Message::$variant(m) => cdr::encode(m),)*
                }
            };
        }
        let size = pursuit_msgs::with_every_message!(encode)
            .expect("every message encodes")
            .len();
        if let Message::PayoffMap(m) = message {
            self.1 = self.1.max(m.parts);
        }
        let top = self.0.entry(message.kind()).or_default();
        *top = (*top).max(size);
    }
}

const LIMIT: usize = 64 * 1024;

/// The largest payload per kind of message of a short large-scenario episode of `case`.
fn largest(case: &str) -> BTreeMap<&'static str, usize> {
    let text = include_str!("../../scenarios/large.toml")
        .replace("max_iterations = 1000", "max_iterations = 12");
    let mut s = Scenario::from_toml(&text).expect("large.toml");
    s.organizer.case = case.parse().expect("a case");
    let mut largest = Largest::default();
    run_episode_observed(&s, None, None, Some(&mut largest)).expect("the episode runs");
    for kind in [
        "state",
        "inquiry",
        "response",
        "assignment",
        "map",
        "result",
    ] {
        assert!(largest.0.contains_key(kind), "{case}: no {kind} was sent");
    }
    eprintln!(
        "{case}: {:?}, a map in up to {} parts",
        largest.0, largest.1
    );
    largest.0
}

fn over(case: &str, sizes: &BTreeMap<&'static str, usize>) -> Vec<String> {
    sizes
        .iter()
        .filter(|(_, size)| **size >= LIMIT)
        .map(|(kind, size)| format!("{case}: a {kind} of {size} bytes"))
        .collect()
}

/// A group's map goes out in parts (`organizer::payoff::split`), windows around its evaders'
/// Gaussian bumps of at most 121 × 121 cells for 330 members: even a group spanning the grid
/// (DBSCAN's) sends no message of 64 KiB.
#[test]
fn a_large_episode_sends_no_message_of_64_kib() {
    let mut failures = Vec::new();
    for case in ["AGR", "AGRMF", "SOFM+AGRMF", "KMEANS+AGRMF", "DBSCAN+AGRMF"] {
        failures.extend(over(case, &largest(case)));
    }
    assert!(failures.is_empty(), "{failures:?}");
}
