//! The in-process experiment runner: the paper's five cases over many episodes, single
//! episodes with traces, the lower bound and the benchmarks. Every agent is still its own
//! state machine; only the transport is a function call instead of DDS.

pub mod animation;
pub mod bench;
pub mod bound;
pub mod episode;
pub mod grouping;
pub mod network;
pub mod paired;
pub mod paper;
pub mod plots;
pub mod render;
pub mod replay;
pub mod scale;
pub mod stats;
pub mod sweep;

pub use episode::{run_episode, EpisodeError, EpisodeRun};
