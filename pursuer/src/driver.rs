//! A pursuer's protocol around its machine (see `world::driver`): world states, inquiries,
//! outcomes, assignments and payoff maps go to the machine in whatever order they arrive (the
//! topics are separate, so there is no order across them); the machine buffers until it holds
//! what a tick or a round needs and answers repeated inputs with the same outputs, which is
//! all the repair the world's and the organizer's re-sends require. The agent shell
//! (`world::driver::AgentDriver`) adds the hello, the watch on the world, the run's episodes
//! (a fresh machine for each), and the end.

use crate::{MemoStore, PursuerMachine, PursuerOutput, PursuerRejection};
use pursuit_msgs::{topics, Hello, Message, WorldState};
use std::time::Instant;
use world::driver::{reason, Agent, AgentDriver, Endpoint, Level, Outbox, Sender};
use world::Scenario;

impl From<PursuerOutput> for Message {
    fn from(o: PursuerOutput) -> Self {
        match o {
            PursuerOutput::Response(m) => Message::Response(m),
            PursuerOutput::Move(m) => Message::Move(m),
        }
    }
}

/// A pursuer's driver: its machine in the agent shell.
pub type PursuerDriver = AgentDriver<Pursuer>;

/// The pursuer behind the agent shell.
pub struct Pursuer {
    machine: PursuerMachine,
}

impl Pursuer {
    pub fn machine(&self) -> &PursuerMachine {
        &self.machine
    }
}

fn take(
    out: &mut Outbox,
    now: Instant,
    from: Sender,
    taken: Result<Vec<PursuerOutput>, PursuerRejection>,
    what: &str,
) {
    match taken {
        Ok(outs) => {
            for o in outs {
                let (event, n) = match &o {
                    PursuerOutput::Response(r) => ("response_out", u64::from(r.round)),
                    PursuerOutput::Move(m) => ("move_out", m.tick),
                };
                out.publish(o.into());
                out.stamp(event, n, now);
            }
        }
        // Older inputs are what re-sending and reordering produce; not worth a warning.
        Err(PursuerRejection::Stale(why)) => {
            out.log(Level::Debug, format!("{what} ignored: {why}"))
        }
        Err(e) => out.reject(now, reason::INVALID, from, || {
            format!("{what} rejected: {e}")
        }),
    }
}

impl Agent for Pursuer {
    const ROLE: u8 = Hello::ROLE_PURSUER;
    const KIND: &'static str = "pursuer";
    const ENDPOINTS: &'static [Endpoint] = &[
        Endpoint::read(&topics::WORLD_STATE, 1),
        Endpoint::read(&topics::INQUIRY, 1),
        Endpoint::read(&topics::OUTCOME, 1),
        Endpoint::read(&topics::ASSIGNMENT, 1),
        Endpoint::read(&topics::PAYOFF_MAP, 1),
        Endpoint::read(&topics::RESULT, 0),
        Endpoint::write(&topics::RESPONSE, 1),
        Endpoint::write(&topics::MOVES, 1),
        Endpoint::write(&topics::HELLO, 0),
    ];

    const FOLLOWS_ORGANIZER: bool = true;

    fn awaits_organizer(&self) -> bool {
        self.machine.awaits_organizer()
    }

    type Host = MemoStore;

    fn start(scenario: &Scenario, id: u32, memos: &MemoStore) -> Self {
        Self {
            machine: PursuerMachine::new(scenario, id, memos.clone()),
        }
    }

    fn on_state(
        &mut self,
        now: Instant,
        state: &WorldState,
        from: Sender,
        out: &mut Outbox,
    ) -> bool {
        let taken = self.machine.on_world_state(state);
        let valid = taken.is_ok();
        take(out, now, from, taken, "world state");
        valid
    }

    fn on_message(&mut self, now: Instant, message: &Message, from: Sender, out: &mut Outbox) {
        let (taken, what) = match message {
            Message::Inquiry(q) => {
                out.stamp("inquiry", u64::from(q.round), now);
                (self.machine.on_inquiry(q), "inquiry")
            }
            Message::Outcome(o) => {
                out.stamp("outcome", u64::from(o.round), now);
                (self.machine.on_outcome(o), "outcome")
            }
            Message::Assignment(a) => {
                out.stamp("assignment", u64::from(a.round), now);
                (self.machine.on_assignment(a), "assignment")
            }
            Message::PayoffMap(m) => {
                out.stamp_of("map", u64::from(m.round), Some(u64::from(m.group_id)), now);
                (self.machine.on_payoff_map(m), "payoff map")
            }
            _ => return,
        };
        take(out, now, from, taken, what);
    }

    fn finished_line(&self, state: &WorldState) -> String {
        let (s, t, b) = self.machine.counters();
        format!(
            "episode finished at tick {}; successes {s}, tasks {t}, abandoned {b}",
            state.tick
        )
    }
}
