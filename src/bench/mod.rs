//! Benchmarks: the frame loop with a sweep around it. Not tests: they report, they assert
//! nothing about speed.

pub mod distribution;
pub mod knob;
pub mod perf;
pub mod plot;
pub mod probe;
pub mod report;
pub mod soak;
pub mod stats;
pub mod stress;
pub mod sweep;
