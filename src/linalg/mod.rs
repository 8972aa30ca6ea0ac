//! Fixed-flop linear algebra for the tick: the damped pseudo-inverse and its null-space
//! projector (method.md §7), on nalgebra's allocation-free fixed-size Cholesky.
mod pinv;

pub use pinv::{DampedPinv, PinvError, DEFAULT_DAMPING};
