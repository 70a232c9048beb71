//! jamflow-io: typed case files (TOML, unknown keys rejected, physical checks with the file, key and
//! line in every message) and result writers (VTK XML PolyData + ParaView `.pvd` series, CSV, JSON),
//! all written atomically.

// `!(x > 0.0)` is deliberate in the checks: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod case;
pub mod silo;
pub mod trial;
pub mod vtk;

pub use case::{load_case, parse_case, Case, CaseError};
pub use silo::{is_silo, parse_silo, SiloCase};
pub use trial::{is_trial, parse_trial, TrialCase};
