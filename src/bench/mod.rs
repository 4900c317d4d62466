//! Benchmarks: the frame loop with a sweep around it (`sweep`, `perf`), their statistics,
//! reports and plots. Not tests: they report, they assert nothing about speed. The
//! diagnostics (pixel probe, soak, stress) are in `diagnose`.

pub mod distribution;
pub mod environment;
pub mod interval;
pub mod knob;
pub mod measure;
pub mod perf;
pub mod plot;
pub mod references;
pub mod report;
pub mod rounds;
pub mod stats;
pub mod sweep;
pub mod work;
