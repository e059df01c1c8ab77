//! The coalition organizer (Sections 3–5 of the paper): evader priority (eq. 1), the AGRMF
//! membership degree (eq. 3), grouping of evaders (one per evader, SOFM, k-means, DBSCAN),
//! greedy coalition formation, coalition lifetime with rewards and punishments, the
//! flexibility degree, and each group's immediate payoff map (eq. 4). Pure and deterministic:
//! its only randomness is its own generator seeded from the scenario.

pub mod machine;
pub mod schedule;

pub use machine::{OrganizerMachine, OrganizerOutput, OrganizerRejection};
pub use schedule::{round_due, RoundClock, RoundTrigger};
