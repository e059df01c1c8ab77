//! The episode's timeline from the nodes' event stamps (`--stats`, ros_node::stats): when the
//! world joined and finished its first tick, how long each tick took, and for every coalition
//! round how long each leg took — the world's state reaching the organizer, the inquiry and
//! the 33 responses, the organizer's coalition work, the payoff maps reaching every pursuer,
//! the pursuers' Q-learning and moves. All stamps read one realtime clock, so stamps of
//! different processes can be subtracted.

use crate::launch::{Node, Role};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;

#[derive(Debug, Deserialize)]
struct Line {
    /// The node, in the file of a process hosting several (`None`: the process's one node).
    #[serde(default)]
    node: Option<String>,
    event: String,
    n: u64,
    of: Option<u64>,
    ns: u64,
}

/// One node's stamps, in the order recorded.
#[derive(Debug, Default)]
pub struct Stamps(Vec<Line>);

impl Stamps {
    /// A process's stamps, node by node (in the order each first appears; a line without a
    /// node is the process's own, `None`). A missing file (a process that never got going) is
    /// an empty timeline, not an error.
    pub fn read_nodes(path: &Path) -> std::io::Result<Vec<(Option<String>, Self)>> {
        let mut by_node: Vec<(Option<String>, Self)> = Vec::new();
        for line in Self::read(path)?.0 {
            match by_node.iter_mut().find(|(n, _)| *n == line.node) {
                Some((_, s)) => s.0.push(line),
                None => by_node.push((line.node.clone(), Self(vec![line]))),
            }
        }
        Ok(by_node)
    }

    fn read(path: &Path) -> std::io::Result<Self> {
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Self::default()),
            Err(e) => return Err(e),
        };
        let mut lines = Vec::new();
        for line in std::io::BufReader::new(file).lines() {
            let line = line?;
            let parsed: Line = serde_json::from_str(&line).map_err(|e| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("{}: {e}", path.display()),
                )
            })?;
            lines.push(parsed);
        }
        Ok(Self(lines))
    }

    fn of<'a>(&'a self, event: &'a str) -> impl Iterator<Item = &'a Line> + 'a {
        self.0.iter().filter(move |l| l.event == event)
    }

    fn first(&self, event: &str, n: u64) -> Option<u64> {
        self.of(event).find(|l| l.n == n).map(|l| l.ns)
    }

    /// When the last group's map of `round` first arrived.
    fn all_maps(&self, round: u64) -> Option<u64> {
        let mut first: BTreeMap<Option<u64>, u64> = BTreeMap::new();
        for l in self.of("map").filter(|l| l.n == round) {
            first.entry(l.of).or_insert(l.ns);
        }
        first.into_values().max()
    }

    fn count(&self, event: &str) -> usize {
        self.of(event).count()
    }
}

/// Milliseconds from `a` to `b` (both epoch nanoseconds).
fn ms(a: u64, b: u64) -> f64 {
    (b as f64 - a as f64) / 1e6
}

#[derive(Debug, Clone, Copy)]
pub struct TickTime {
    pub tick: u64,
    /// From the state's first publication to the last move in (or the deadline).
    pub ms: f64,
    pub round: bool,
}

/// The legs of one coalition round, in ms; a leg is `None` when a stamp is missing.
#[derive(Debug, Clone, Copy)]
pub struct RoundTime {
    pub round: u64,
    pub tick: u64,
    /// World publishes the state of the round's tick → the organizer has sent the inquiry.
    pub state_to_inquiry: Option<f64>,
    /// Inquiry sent → the last response received.
    pub responses: Option<f64>,
    /// Last response → coalitions and maps computed.
    pub compute: Option<f64>,
    /// Computed → assignment and every map handed to DDS.
    pub publish: Option<f64>,
    /// Inquiry sent → every pursuer has received every payoff map: the round itself.
    pub round_ms: Option<f64>,
    /// Every map received → the last pursuer's move sent (Q-learning, waiting for a core).
    pub moves: Option<f64>,
    /// Last pursuer move sent → the world has all moves.
    pub to_world: Option<f64>,
    /// The world's whole tick (state → all moves in).
    pub tick_ms: Option<f64>,
}

#[derive(Debug)]
pub struct Timeline {
    /// Launch → the world has every hello.
    pub hellos_ms: Option<f64>,
    /// Launch → the world's own links are matched too.
    pub links_ms: Option<f64>,
    /// Launch → discovery has settled: the episode starts.
    pub joined_ms: Option<f64>,
    /// Launch → the first tick is done.
    pub first_tick_ms: Option<f64>,
    /// The join → the last tick done: the world's "ticks/s" interval.
    pub episode_ms: Option<f64>,
    /// The end of the first tick → the last tick done: the rate once running.
    pub after_first_ms: Option<f64>,
    pub ticks: Vec<TickTime>,
    pub rounds: Vec<RoundTime>,
    pub republished: usize,
    pub organizer_resends: usize,
    /// Epoch ns of the join and of the last tick's end (to cut other series to the episode).
    pub joined_ns: Option<u64>,
    pub first_tick_ns: Option<u64>,
    pub last_tick_ns: Option<u64>,
}

pub fn build(launched_ns: u64, nodes: &[(Node, Stamps)]) -> Timeline {
    let empty = Stamps::default();
    let by_role = |r: Role| nodes.iter().find(|(n, _)| n.role == r).map(|(_, s)| s);
    let world = by_role(Role::World).unwrap_or(&empty);
    let organizer = by_role(Role::Organizer).unwrap_or(&empty);
    let pursuers: Vec<&Stamps> = nodes
        .iter()
        .filter(|(n, _)| n.role == Role::Pursuer)
        .map(|(_, s)| s)
        .collect();

    // round -> tick it opened on, from the organizer's inquiries.
    let round_ticks: BTreeMap<u64, (u64, u64)> = organizer
        .of("inquiry")
        .filter_map(|l| l.of.map(|t| (l.n, (t, l.ns))))
        .collect();
    let round_at: std::collections::BTreeSet<u64> = round_ticks.values().map(|(t, _)| *t).collect();

    let ticks: Vec<TickTime> = world
        .of("tick")
        .filter_map(|l| {
            world.first("state", l.n).map(|s| TickTime {
                tick: l.n,
                ms: ms(s, l.ns),
                round: round_at.contains(&l.n),
            })
        })
        .collect();

    let joined = world.of("joined").next().map(|l| l.ns);
    let first_done = world.first("tick", 0);
    let last_done = world.of("tick").map(|l| l.ns).max();

    let rounds = round_ticks
        .iter()
        .map(|(&round, &(tick, inquiry))| {
            let state = world.first("state", tick);
            let last_response = organizer
                .of("response")
                .filter(|l| l.n == round)
                .map(|l| l.ns)
                .max();
            let formed = organizer.first("formed", round);
            let published = organizer.first("published", round);
            // When every pursuer held every map of the round (the first copy of each group's
            // map counts; re-sent copies arrive later and mean nothing here).
            let maps: Option<Vec<u64>> = pursuers.iter().map(|p| p.all_maps(round)).collect();
            let all_maps = maps.and_then(|m| m.into_iter().max());
            let moves: Option<Vec<u64>> =
                pursuers.iter().map(|p| p.first("move_out", tick)).collect();
            let last_move = moves.and_then(|m| m.into_iter().max());
            let done = world.first("tick", tick);
            let leg = |a: Option<u64>, b: Option<u64>| Some(ms(a?, b?));
            RoundTime {
                round,
                tick,
                state_to_inquiry: leg(state, Some(inquiry)),
                responses: leg(Some(inquiry), last_response),
                compute: leg(last_response, formed),
                publish: leg(formed, published),
                round_ms: leg(Some(inquiry), all_maps),
                moves: leg(all_maps, last_move),
                to_world: leg(last_move, done),
                tick_ms: leg(state, done),
            }
        })
        .collect();

    let since = |a: Option<u64>, b: Option<u64>| Some(ms(a?, b?));
    let at = |event: &str| world.of(event).next().map(|l| l.ns);
    Timeline {
        hellos_ms: since(Some(launched_ns), at("hellos")),
        links_ms: since(Some(launched_ns), at("links")),
        joined_ms: since(Some(launched_ns), joined),
        first_tick_ms: since(Some(launched_ns), first_done),
        episode_ms: since(joined, last_done),
        after_first_ms: since(first_done, last_done),
        ticks,
        rounds,
        republished: world.count("resend"),
        organizer_resends: organizer.count("resend"),
        joined_ns: joined,
        first_tick_ns: first_done,
        last_tick_ns: last_done,
    }
}
