//! A pursuer's protocol around its machine (see `world::driver`): world states, inquiries,
//! outcomes, assignments and payoff maps go to the machine in whatever order they arrive (the
//! topics are separate, so there is no order across them); the machine buffers until it holds
//! what a tick or a round needs and answers repeated inputs with the same outputs, which is
//! all the repair the world's and the organizer's re-sends require. The driver adds the hello,
//! the watch on the world, the run's episodes (a fresh machine for each), and the end.

use crate::{PursuerMachine, PursuerOutput, PursuerRejection};
use pursuit_msgs::{topics, Hello, Message};
use std::time::Instant;
use world::driver::{
    AgentLink, Driver, Ending, Endpoint, Entry, Level, Outbox, Output, Sender, Timeouts,
};
use world::plan::RunPlan;

impl From<PursuerOutput> for Message {
    fn from(o: PursuerOutput) -> Self {
        match o {
            PursuerOutput::Response(m) => Message::Response(m),
            PursuerOutput::Move(m) => Message::Move(m),
        }
    }
}

/// What a pursuer reads and writes; the same for every pursuer.
const ENDPOINTS: &[Endpoint] = &[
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

pub struct PursuerDriver {
    machine: PursuerMachine,
    id: u32,
    name: String,
    link: AgentLink,
    out: Outbox,
}

impl PursuerDriver {
    /// `node_name` is the fully qualified name the hello carries.
    pub fn new(plan: RunPlan, id: u32, timeouts: Timeouts, node_name: &str, now: Instant) -> Self {
        let hello = Hello {
            role: Hello::ROLE_PURSUER,
            id,
            node_name: node_name.to_string(),
        };
        let link = AgentLink::new(hello, plan, timeouts, now);
        Self {
            machine: PursuerMachine::new(&link.scenario(), id),
            id,
            name: format!("pursuer_{id}"),
            link,
            out: Outbox::default(),
        }
    }

    pub fn machine(&self) -> &PursuerMachine {
        &self.machine
    }

    fn take(
        &mut self,
        now: Instant,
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
                    self.out.publish(o.into());
                    self.out.stamp(event, n, now);
                }
            }
            // Older inputs are what re-sending and reordering produce; not worth a warning.
            Err(PursuerRejection::Stale(why)) => {
                self.out.log(Level::Debug, format!("{what} ignored: {why}"))
            }
            Err(e) => self.out.log(Level::Warn, format!("{what} rejected: {e}")),
        }
    }
}

impl Driver for PursuerDriver {
    fn name(&self) -> &str {
        &self.name
    }

    fn endpoints(&self) -> &[Endpoint] {
        ENDPOINTS
    }

    fn handle(&mut self, now: Instant, message: &Message, _from: Sender) {
        if self.out.is_done() {
            return;
        }
        match self.link.enter(message, &mut self.out) {
            Entry::Stale => return,
            Entry::Next(scenario) => self.machine = PursuerMachine::new(&scenario, self.id),
            Entry::Current => {}
        }
        let taken = match message {
            Message::WorldState(state) => {
                self.out.stamp("state", state.tick, now);
                self.link.saw_state(now);
                // The machine validates first: only a state that fits the scenario may end
                // the episode.
                let taken = self.machine.on_world_state(state);
                let valid = taken.is_ok();
                self.take(now, taken, "world state");
                if state.finished && valid && self.link.is_last() {
                    let (s, t, b) = self.machine.counters();
                    self.out.log(
                        Level::Info,
                        format!(
                            "episode finished at tick {}; successes {s}, tasks {t}, abandoned {b}",
                            state.tick
                        ),
                    );
                    self.out.end(Ending::Finished);
                }
                return;
            }
            Message::Inquiry(q) => {
                self.out.stamp("inquiry", u64::from(q.round), now);
                (self.machine.on_inquiry(q), "inquiry")
            }
            Message::Outcome(o) => {
                self.out.stamp("outcome", u64::from(o.round), now);
                (self.machine.on_outcome(o), "outcome")
            }
            Message::Assignment(a) => {
                self.out.stamp("assignment", u64::from(a.round), now);
                (self.machine.on_assignment(a), "assignment")
            }
            Message::PayoffMap(m) => {
                self.out
                    .stamp_of("map", u64::from(m.round), Some(u64::from(m.group_id)), now);
                (self.machine.on_payoff_map(m), "payoff map")
            }
            Message::Result(_) if self.link.is_last() => {
                self.out.log(Level::Info, "episode result received");
                self.out.end(Ending::Finished);
                return;
            }
            _ => return,
        };
        self.take(now, taken.0, taken.1);
    }

    fn handle_timeout(&mut self, now: Instant) {
        if !self.out.is_done() {
            self.link.on_timeout(now, &mut self.out);
        }
    }

    fn poll_output(&mut self) -> Option<Output> {
        self.out.pop()
    }

    fn poll_timeout(&self) -> Option<Instant> {
        (!self.out.is_done()).then(|| self.link.poll_timeout())
    }
}
