//! The coalition organizer (Sections 3–5 of the paper): evader priority (eq. 1), the AGRMF
//! membership degree (eq. 3), grouping of evaders (one per evader, SOFM, k-means, DBSCAN),
//! greedy coalition formation, coalition lifetime with rewards and punishments, the
//! flexibility degree, and each group's immediate payoff map (eq. 4). Pure and deterministic:
//! its only randomness is its own generator seeded from the scenario.

pub mod coalition;
pub mod dbscan;
pub mod driver;
pub mod flexibility;
pub mod grouping;
pub mod kmeans;
pub mod machine;
pub mod membership;
pub mod outcome;
pub mod payoff;
pub mod points;
pub mod priority;
pub mod round;
/// The round schedule lives in `world` (the world node applies it too); re-exported here
/// where the organizer's users have always found it.
pub use world::schedule;
pub mod sofm;

pub use driver::{OrganizerConfig, OrganizerDriver};
pub use machine::{OrganizerMachine, OrganizerOutput, OrganizerRejection};
pub use round::{plan_round, RoundInput, RoundPlan};
pub use schedule::{round_due, RoundClock, RoundTrigger};
