//! jamflow-io: typed case files (TOML, unknown keys rejected, physical checks with the file, key and
//! line in every message) and result writers (VTK XML PolyData + ParaView `.pvd` series, CSV, JSON),
//! all written atomically.

pub mod case;
pub mod vtk;

pub use case::{load_case, parse_case, Case, CaseError};
