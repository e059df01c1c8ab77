//! An evader: `random` (uniform among legal moves, the paper's setup), `flee` (away from the
//! nearest pursuers), `learning` (Q-learning on a danger map of the pursuers in sight) and
//! `static`, each drawing only from its own seeded generator.

pub mod driver;
pub mod learning;
pub mod machine;
pub mod policy;

pub use driver::EvaderDriver;
pub use machine::EvaderMachine;

#[cfg(test)]
mod tests;
