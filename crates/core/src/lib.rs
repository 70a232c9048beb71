//! jamflow-core: shared small types used by every jamflow crate.
//!
//! * [`Check`] — one validation check as printed by `jamflow validate … --json`.
//! * [`atomic_write`] — write a result file through a temporary file and a rename, so that a killed
//!   run never leaves a half-written file that looks complete.
//! * [`vec3`] — tiny `[f64; 3]` helpers used in hot loops (no allocation, no trait objects).

pub mod check;
pub mod fsio;
pub mod vec3;

pub use check::Check;
pub use fsio::{atomic_write, atomic_write_with};

/// Floating-point type used everywhere (SPEC: f64 everywhere).
pub type Real = f64;
