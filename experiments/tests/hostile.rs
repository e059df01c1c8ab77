//! Hostile peers on the in-memory pump (issue 11's list of attacks, docs/RELIABILITY.md): a
//! stranger that hears every message, copies the run id and the episode from them (as any
//! participant of the domain can), and sends one well-formed attack from a participant of no
//! node. Each run must be the unattacked run, trajectory hash and result alike, and the
//! rejection counted and logged by the node it was aimed at. Fast and without root; the
//! namespace test `tests/tests/hostile_peers.rs` runs the same attacks over DDS.

use experiments::episode::{network_of, virtual_limit};
use experiments::network::{Conditions, Intruder, NetworkRun, Role};
use pursuit_msgs::{
    AgentPose, CoalitionAssignment, CoalitionInquiry, EpisodeResult, Hello, InquiryResponse,
    Message, Move, WorldState,
};
use std::path::Path;
use std::time::Instant;
use world::driver::{reason, Ending, Level, Sender};
use world::{Case, Scenario};

fn small() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/small.toml");
    let mut s = Scenario::load(&path).expect("scenario");
    s.organizer.case = Case::SofmAgrmf;
    s.seed = 3;
    s
}

/// The tick the attacks land on: mid-episode, after the first coalition rounds.
const AT_TICK: u64 = 12;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Attack {
    InquiryFuture,
    AssignmentFuture,
    AssignmentFlex,
    StateFuture,
    StateFinished,
    StateTeleport,
    ResultForged,
    ResultStale,
    MovesImpersonate,
    ResponsesImpersonate,
    MovesFlood,
    HelloImpostor,
}

/// The stranger: it waits for the world's state of [`AT_TICK`] (the stale result goes out at
/// the first hello, before the run starts), then attacks.
struct Stranger {
    attack: Attack,
    pursuers: u32,
    evaders: u32,
    sent: usize,
    last_inquiry: Option<CoalitionInquiry>,
    last_assignment: Option<CoalitionAssignment>,
    state: Option<WorldState>,
    fired: bool,
}

impl Stranger {
    fn new(attack: Attack, s: &Scenario) -> Self {
        Self {
            attack,
            pursuers: s.agents.pursuers,
            evaders: s.agents.evaders,
            sent: 0,
            last_inquiry: None,
            last_assignment: None,
            state: None,
            fired: false,
        }
    }

    fn moves(&self, s: &WorldState, tick: u64, action: u8) -> Vec<Message> {
        let one = |role, agent_id| {
            Message::Move(Move {
                run_id: s.run_id,
                episode: s.episode,
                tick,
                role,
                agent_id,
                action,
            })
        };
        (0..self.pursuers)
            .map(|i| one(Move::ROLE_PURSUER, i))
            .chain((0..self.evaders).map(|i| one(Move::ROLE_EVADER, i)))
            .collect()
    }

    fn attack_on(&mut self, s: &WorldState) -> Vec<Message> {
        let (run_id, episode, tick) = (s.run_id, s.episode, s.tick);
        match self.attack {
            Attack::InquiryFuture => {
                let mut q = self
                    .last_inquiry
                    .clone()
                    .expect("an inquiry before the attack");
                q.round += 1000;
                q.tick = tick;
                vec![Message::Inquiry(q)]
            }
            Attack::AssignmentFuture | Attack::AssignmentFlex => {
                let mut a = self
                    .last_assignment
                    .clone()
                    .expect("an assignment before the attack");
                if self.attack == Attack::AssignmentFuture {
                    a.round += 1000;
                } else {
                    a.round += 1;
                    a.flexibility = u32::MAX;
                    a.flexibility_retargets = u32::MAX;
                }
                a.tick = tick;
                a.expires_tick = tick + 10;
                vec![Message::Assignment(a)]
            }
            Attack::StateFuture => {
                let mut f = s.clone();
                f.tick += 1000;
                vec![Message::WorldState(f)]
            }
            Attack::StateFinished => {
                let mut f = s.clone();
                f.finished = true;
                vec![Message::WorldState(f)]
            }
            Attack::StateTeleport => (1..=5)
                .map(|ahead| {
                    let mut f = s.clone();
                    f.tick = tick + ahead;
                    f.pursuers = f
                        .pursuers
                        .iter()
                        .map(|p| {
                            let mut p: AgentPose = p.clone();
                            p.cell.x = (p.cell.x + 1) % s.width as i32;
                            p
                        })
                        .collect();
                    Message::WorldState(f)
                })
                .collect(),
            Attack::ResultForged => vec![Message::Result(EpisodeResult {
                run_id,
                episode,
                iterations: tick,
                captured_all: true,
                trajectory_hash: "0".repeat(64),
                ..EpisodeResult::default()
            })],
            Attack::MovesImpersonate => (tick..tick + 5)
                .flat_map(|t| self.moves(s, t, Move::ACTION_LEFT))
                .collect(),
            Attack::MovesFlood => (0..10_000u64)
                .map(|k| {
                    let t = if k % 2 == 0 {
                        tick.saturating_sub(3)
                    } else {
                        tick + 1000 + k
                    };
                    let (role, n) = if k % 3 == 0 {
                        (Move::ROLE_EVADER, self.evaders)
                    } else {
                        (Move::ROLE_PURSUER, self.pursuers)
                    };
                    Message::Move(Move {
                        run_id,
                        episode,
                        tick: t,
                        role,
                        agent_id: (k % u64::from(n)) as u32,
                        action: Move::ACTION_UP,
                    })
                })
                .collect(),
            Attack::HelloImpostor => vec![Message::Hello(Hello {
                role: Hello::ROLE_PURSUER,
                id: 0,
                node_name: "/pursuer_0".to_string(),
            })],
            // Sent elsewhere: before the run, and on an inquiry.
            Attack::ResultStale | Attack::ResponsesImpersonate => Vec::new(),
        }
    }
}

impl Intruder for Stranger {
    fn on_publish(&mut self, _from: Role, message: &Message) -> Vec<Message> {
        let out = match message {
            // An earlier run's result, offered (transient local) to every node as it joins.
            Message::Hello(_) if self.attack == Attack::ResultStale && !self.fired => {
                self.fired = true;
                vec![Message::Result(EpisodeResult {
                    run_id: 0xDEAD,
                    captured_all: true,
                    iterations: 1,
                    ..EpisodeResult::default()
                })]
            }
            Message::Inquiry(q) => {
                self.last_inquiry = Some(q.clone());
                match (&self.state, self.attack) {
                    // Every pursuer's answer, ahead of the real ones.
                    (Some(s), Attack::ResponsesImpersonate) if s.tick >= AT_TICK && !self.fired => {
                        self.fired = true;
                        (0..self.pursuers)
                            .map(|i| {
                                Message::Response(InquiryResponse {
                                    run_id: q.run_id,
                                    episode: q.episode,
                                    round: q.round,
                                    pursuer_id: i,
                                    cell: s.pursuers[i as usize].cell,
                                    confidence: 1.0,
                                    credit: 1.0,
                                    pursuit_range: 1.0,
                                })
                            })
                            .collect()
                    }
                    _ => Vec::new(),
                }
            }
            Message::Assignment(a) => {
                self.last_assignment = Some(a.clone());
                Vec::new()
            }
            Message::WorldState(s) => {
                self.state = Some(s.clone());
                if s.tick >= AT_TICK && !self.fired && self.attack != Attack::ResponsesImpersonate {
                    self.fired = true;
                    self.attack_on(s)
                } else {
                    Vec::new()
                }
            }
            _ => Vec::new(),
        };
        self.sent += out.len();
        out
    }
}

fn stranger() -> Sender {
    Sender::numbered(9_999)
}

fn run(s: &Scenario, attack: Option<Attack>) -> (NetworkRun, usize) {
    let mut intruder = attack.map(|a| Stranger::new(a, s));
    let mut net = network_of(s, Conditions::PERFECT, Instant::now());
    if let Some(i) = intruder.as_mut() {
        net.intrude(stranger(), i);
    }
    let run = net.run(virtual_limit(s)).expect("no trace to fail");
    (run, intruder.map_or(0, |i| i.sent))
}

/// Runs `attack` and checks the run is the unattacked one and that `node` counted the
/// stranger's samples for `why` (in its rate-limited lines and its totals).
fn assert_rejected(attack: Attack, node: &str, why: &str) {
    let s = small();
    let (clean, _) = run(&s, None);
    let (hit, sent) = run(&s, Some(attack));
    assert!(sent > 0, "{attack:?}: nothing was sent");
    let expected = &clean.report().expect("the clean run finished").result;
    let got = &hit
        .report()
        .unwrap_or_else(|| {
            panic!(
                "{attack:?}: the attacked run did not finish: {:?}",
                hit.logs
            )
        })
        .result;
    assert_eq!(got, expected, "{attack:?} changed the result");
    for (name, ending) in &hit.endings {
        assert!(
            matches!(ending, Some(Ending::Finished)),
            "{attack:?}: {name} ended {ending:?}"
        );
    }
    let stranger = stranger().to_string();
    let lines: Vec<_> = hit.logs.iter().filter(|l| l.node == node).collect();
    assert!(
        lines
            .iter()
            .any(|l| l.text.contains(why) && l.text.contains(&stranger)),
        "{attack:?}: {node} logged no `{why}` for the stranger: {lines:#?}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.text.starts_with("rejected samples: ")),
        "{attack:?}: {node} gave no totals: {lines:#?}"
    );
    // Nothing else went wrong: every warning is a rejection of the stranger's.
    for l in hit.logs_at(Level::Warn) {
        assert!(
            l.text.contains(&stranger),
            "{attack:?}: a warning not about the stranger: {l:?}"
        );
    }
}

#[test]
fn an_inquiry_of_a_far_round_is_not_the_organizers() {
    assert_rejected(Attack::InquiryFuture, "pursuer_0", reason::NOT_BOUND);
}

#[test]
fn an_assignment_of_a_far_round_is_not_the_organizers() {
    assert_rejected(Attack::AssignmentFuture, "world", reason::NOT_BOUND);
    assert_rejected(Attack::AssignmentFuture, "pursuer_3", reason::NOT_BOUND);
}

#[test]
fn an_assignment_ahead_of_the_organizer_inflates_no_flexibility() {
    assert_rejected(Attack::AssignmentFlex, "world", reason::NOT_BOUND);
}

#[test]
fn states_from_a_stranger_move_no_agent() {
    assert_rejected(Attack::StateFuture, "pursuer_0", reason::NOT_BOUND);
    assert_rejected(Attack::StateFinished, "organizer", reason::NOT_BOUND);
    assert_rejected(Attack::StateFinished, "evader_1", reason::NOT_BOUND);
    assert_rejected(Attack::StateTeleport, "pursuer_5", reason::NOT_BOUND);
}

#[test]
fn a_forged_result_ends_nobody() {
    assert_rejected(Attack::ResultForged, "organizer", reason::NOT_BOUND);
    assert_rejected(Attack::ResultForged, "evader_0", reason::NOT_BOUND);
}

#[test]
fn a_stale_result_of_an_earlier_run_ends_nobody() {
    assert_rejected(Attack::ResultStale, "pursuer_2", reason::BEFORE_WORLD);
    assert_rejected(Attack::ResultStale, "organizer", reason::BEFORE_WORLD);
}

#[test]
fn moves_and_responses_on_behalf_of_real_agents_are_refused() {
    assert_rejected(Attack::MovesImpersonate, "world", reason::NOT_BOUND);
    assert_rejected(Attack::ResponsesImpersonate, "organizer", reason::NOT_BOUND);
}

#[test]
fn a_hello_for_a_node_that_joined_is_an_impostor() {
    assert_rejected(Attack::HelloImpostor, "world", reason::IMPOSTOR);
}

/// Ten thousand stale and far-future moves: counted one by one, but a line per second only.
#[test]
fn a_flood_of_moves_is_counted_and_logged_a_line_a_second() {
    assert_rejected(Attack::MovesFlood, "world", reason::NOT_BOUND);
    let s = small();
    let (hit, sent) = run(&s, Some(Attack::MovesFlood));
    assert_eq!(sent, 10_000);
    let world: Vec<_> = hit
        .logs
        .iter()
        .filter(|l| l.node == "world" && l.level == Level::Warn)
        .collect();
    // The flood arrives at one virtual instant: one line for the one (reason, publisher).
    assert_eq!(world.len(), 1, "{world:#?}");
    let totals = hit
        .logs
        .iter()
        .find(|l| l.node == "world" && l.text.starts_with("rejected samples: "))
        .expect("the world's totals");
    assert!(
        totals.text.contains("rejected samples: 10000 in all"),
        "{totals:?}"
    );
    // The counters went out on their topic at the end, holding the whole flood.
    let mut seen = None;
    struct Counters<'a>(&'a mut Option<pursuit_msgs::RejectionCounts>);
    impl experiments::network::Observer for Counters<'_> {
        fn on_publish(&mut self, _: Role, m: &Message) {
            if let Message::Rejections(r) = m {
                *self.0 = Some(r.clone());
            }
        }
    }
    let mut stranger_attack = Stranger::new(Attack::MovesFlood, &s);
    let mut observer = Counters(&mut seen);
    let mut net = network_of(&s, Conditions::PERFECT, Instant::now());
    net.intrude(stranger(), &mut stranger_attack)
        .observe(&mut observer);
    net.run(virtual_limit(&s)).expect("runs");
    let last = seen.expect("the world published its counters");
    assert_eq!(last.total, 10_000);
    assert_eq!(last.counts.len(), 1);
    assert_eq!(last.counts[0].reason, reason::NOT_BOUND);
    assert_eq!(last.counts[0].publisher, stranger().to_string());
}

/// The unattacked run publishes its (empty) counters once, at the end, and nothing else
/// changes: the trajectory is the in-process run's.
#[test]
fn an_unattacked_run_counts_nothing() {
    let s = small();
    let (clean, _) = run(&s, None);
    assert_eq!(clean.logs_at(Level::Warn).count(), 0);
    assert!(!clean
        .logs
        .iter()
        .any(|l| l.text.contains(" rejected: ") || l.text.starts_with("rejected samples")));
    assert_eq!(
        clean.report().unwrap().result.trajectory_hash,
        experiments::run_episode(&s, None)
            .unwrap()
            .result
            .trajectory_hash
    );
}
