//! An evader's protocol around its machine (see `world::driver`): every world state gets the
//! machine's move for its tick; a repeated state gets the same move again (the machine draws
//! once per tick), which is how the world repairs a lost move. The driver adds the hello, the
//! watch on the world, the run's episodes (a fresh machine for each), and the end.

use crate::EvaderMachine;
use pursuit_msgs::{topics, Hello, Message};
use std::time::Instant;
use world::driver::{
    AgentLink, Driver, Ending, Endpoint, Entry, Level, Outbox, Output, Sender, Timeouts,
};
use world::plan::RunPlan;

/// What an evader reads and writes; the same for every evader.
const ENDPOINTS: &[Endpoint] = &[
    Endpoint::read(&topics::WORLD_STATE, 1),
    Endpoint::read(&topics::RESULT, 0),
    Endpoint::write(&topics::MOVES, 1),
    Endpoint::write(&topics::HELLO, 0),
];

pub struct EvaderDriver {
    machine: EvaderMachine,
    id: u32,
    name: String,
    link: AgentLink,
    out: Outbox,
}

impl EvaderDriver {
    /// `node_name` is the fully qualified name the hello carries.
    pub fn new(plan: RunPlan, id: u32, timeouts: Timeouts, node_name: &str, now: Instant) -> Self {
        let hello = Hello {
            role: Hello::ROLE_EVADER,
            id,
            node_name: node_name.to_string(),
        };
        let link = AgentLink::new(hello, plan, timeouts, now);
        Self {
            machine: EvaderMachine::new(&link.scenario(), id),
            id,
            name: format!("evader_{id}"),
            link,
            out: Outbox::default(),
        }
    }
}

impl Driver for EvaderDriver {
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
            Entry::Next(scenario) => self.machine = EvaderMachine::new(&scenario, self.id),
            Entry::Current => {}
        }
        match message {
            Message::WorldState(state) => {
                self.out.stamp("state", state.tick, now);
                self.link.saw_state(now);
                // The machine validates first: only a state that fits the scenario may end
                // the episode.
                match self.machine.on_world_state(state) {
                    Ok(_) if state.finished => {
                        if self.link.is_last() {
                            self.out.log(
                                Level::Info,
                                format!("episode finished at tick {}", state.tick),
                            );
                            self.out.end(Ending::Finished);
                        }
                    }
                    Ok(Some(m)) => {
                        self.out.publish(Message::Move(m));
                        self.out.stamp("move_out", state.tick, now);
                    }
                    Ok(None) => {}
                    Err(e) => self
                        .out
                        .log(Level::Warn, format!("tick {}: {e}", state.tick)),
                }
            }
            Message::Result(_) if self.link.is_last() => {
                self.out.log(Level::Info, "episode result received");
                self.out.end(Ending::Finished);
            }
            _ => {}
        }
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
