//! An evader: `random` (uniform among legal moves, the paper's setup), `flee` (away from the
//! nearest pursuers) and `static`, each drawing only from its own seeded generator.

pub mod machine;
pub mod policy;

pub use machine::EvaderMachine;

#[cfg(test)]
mod tests;
