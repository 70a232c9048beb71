//! jamflow-sim: turns a case into a world and runs it — the run driver with frames, time series,
//! checkpoints, progress, and the failure behaviour of the DEM foundation (a run that goes unstable
//! stops with a diagnostic after writing a final frame and checkpoint; results are atomic).

#![recursion_limit = "256"]

pub mod analysis;
pub mod coupled;
pub mod run;
pub mod setup;
pub mod silo;
pub mod silo_fill;
pub mod study_report;
pub mod sweep;
pub mod trial;
pub mod trial_plots;
pub mod validate_jamming;

pub use coupled::run_coupled;
pub use run::{run_case, RunOptions, RunOutcome};
pub use setup::{build, AnyModel, Built};
