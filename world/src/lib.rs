//! The grid world of the pursuit: geometry, the rules of one iteration (moves in phases by the
//! turn order, capture by eq. 2), the world's state machine, per-agent seeding, the trajectory
//! hash, the rule of when a coalition round opens, the episode result both runners report, and
//! the scenario files every node and the runner share. Pure: no I/O besides reading a scenario
//! file on request, no clocks.

pub mod assignment;
pub mod cli;
pub mod coalition_checks;
pub mod driver;
pub mod grid;
pub mod machine;
pub mod moves;
pub mod payoff_parts;
pub mod placement;
pub mod plan;
pub mod result;
pub mod rules;
pub mod scenario;
pub mod schedule;
pub mod seeding;
pub mod trace;
pub mod trajectory;
pub mod turns;
pub mod view;

pub use grid::{Action, Cell, Grid};
pub use machine::{Outcome, StepReport, WorldMachine};
pub use moves::{MoveBook, MoveRejection};
pub use result::EpisodeResult;
pub use rules::{CaptureRule, Side, Surroundings};
pub use scenario::{Case, EvaderPolicy, Scenario, ScenarioError};
pub use turns::TurnRules;
pub use view::{EvaderView, StateMismatch, StateView};
