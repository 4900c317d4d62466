//! Diagnostics, not benchmarks: the pixel probe (every fragment on one pixel's ray, as the
//! GPU ran it), the soak (thousands of frames under validation, resident memory flat) and
//! the stress suite (adversarial scenes and the outcome each must have).

pub mod probe;
pub mod soak;
pub mod stress;
