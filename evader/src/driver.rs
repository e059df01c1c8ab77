//! An evader's protocol around its machine (see `world::driver`): every world state gets the
//! machine's move for its tick; a repeated state gets the same move again (the machine draws
//! once per tick), which is how the world repairs a lost move. The agent shell
//! (`world::driver::AgentDriver`) adds the hello, the watch on the world, the run's episodes
//! (a fresh machine for each), and the end.

use crate::EvaderMachine;
use pursuit_msgs::{topics, Hello, Message, WorldState};
use std::time::Instant;
use world::driver::{reason, Agent, AgentDriver, Endpoint, Outbox, Sender};
use world::Scenario;

/// An evader's driver: its machine in the agent shell.
pub type EvaderDriver = AgentDriver<Evader>;

/// The evader behind the agent shell.
pub struct Evader {
    machine: EvaderMachine,
}

impl Agent for Evader {
    const ROLE: u8 = Hello::ROLE_EVADER;
    const KIND: &'static str = "evader";
    const ENDPOINTS: &'static [Endpoint] = &[
        Endpoint::read(&topics::WORLD_STATE, 1),
        Endpoint::read(&topics::RESULT, 0),
        Endpoint::write(&topics::MOVES, 1),
        Endpoint::write(&topics::HELLO, 0),
    ];

    type Host = ();

    fn start(scenario: &Scenario, id: u32, _: &()) -> Self {
        Self {
            machine: EvaderMachine::new(scenario, id),
        }
    }

    fn on_state(
        &mut self,
        now: Instant,
        state: &WorldState,
        from: Sender,
        out: &mut Outbox,
    ) -> bool {
        match self.machine.on_world_state(state) {
            // The final state asks for no move.
            Ok(_) if state.finished => true,
            Ok(Some(m)) => {
                out.publish(Message::Move(m));
                out.stamp("move_out", state.tick, now);
                true
            }
            Ok(None) => true,
            Err(e) => {
                out.reject(now, reason::INVALID, from, || {
                    format!("tick {}: {e}", state.tick)
                });
                false
            }
        }
    }

    fn on_message(&mut self, _: Instant, _: &Message, _: Sender, _: &mut Outbox) {}
}
