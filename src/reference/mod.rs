//! References and error metrics: how wrong a frame is, next to what it cost.

pub mod exact;
pub mod metrics;
pub mod smooth;
