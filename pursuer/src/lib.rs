//! A pursuer (Sections 3.1, 4.1–4.3): confidence and credit bookkeeping, path planning by
//! Q-learning on its group's immediate payoff map, and the collision-aware choice of the next
//! move, including the joint capture step near an evader. Pure and deterministic.
//!
//! How a move is chosen ([`machine`]): within its coalition a pursuer goes for the evader the
//! group's split gives it ([`targets`]: each evader gets the pursuers eq. 2 still needs,
//! closest first), so a group of several evaders divides itself. Far from that evader it
//! follows the Q table ([`qlearning`]) of its share of the group's map, the cells nearest to
//! its evader; within `engage_radius` it joins the joint capture step ([`capture`]); the
//! single moves in between are in [`steer`]. Every one of these is computed from the state
//! alone, the same by every pursuer, so teammates agree without messages and a run is the
//! same in one process and over DDS.

pub mod capability;
pub mod capture;
pub mod driver;
pub mod machine;
mod mapshare;
pub mod memo;
pub mod qcache;
pub mod qlearning;
mod share;
pub mod steer;
pub mod targets;
/// The checks on the organizer's messages live in `world` (the world node checks the
/// assignments too); re-exported under the name the pursuer has always used.
pub use world::coalition_checks as validate;

#[cfg(test)]
mod testkit;

pub use capability::Capability;
pub use driver::PursuerDriver;
pub use machine::{PursuerMachine, PursuerOutput, PursuerRejection};
pub use memo::MemoStore;
pub use qlearning::QTable;
