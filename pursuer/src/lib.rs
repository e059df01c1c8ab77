//! A pursuer (Sections 3.1, 4.1–4.3): confidence and credit bookkeeping, path planning by
//! Q-learning on its group's immediate payoff map, and the collision-aware choice of the next
//! move, including the joint capture step near an evader. Pure and deterministic.

pub mod capability;
pub mod capture;
pub mod machine;
pub mod qcache;
pub mod qlearning;
pub mod steer;
pub mod targets;
pub mod validate;

#[cfg(test)]
mod testkit;

pub use capability::Capability;
pub use machine::{PursuerMachine, PursuerOutput, PursuerRejection};
pub use qlearning::QTable;
