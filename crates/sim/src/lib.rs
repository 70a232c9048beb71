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

/// The version every result names (`jamflow_version` in `summary.json` and `results.csv`, and
/// `jamflow --version`): the package version plus the git commit the build was made from, with
/// `.modified` when tracked code differed from it (`build.rs`), e.g. `0.1.0+1e07f07abcde`; the
/// package version alone outside a git checkout.
pub const VERSION: &str = env!("JAMFLOW_VERSION");

#[cfg(test)]
mod tests {
    #[test]
    fn version_is_the_package_version_with_an_optional_commit() {
        let v = super::VERSION;
        let rest = v
            .strip_prefix(env!("CARGO_PKG_VERSION"))
            .expect("starts with the package version");
        if let Some(meta) = rest.strip_prefix('+') {
            let rev = meta.strip_suffix(".modified").unwrap_or(meta);
            assert_eq!(rev.len(), 12, "{v}");
            assert!(rev.bytes().all(|b| b.is_ascii_hexdigit()), "{v}");
        } else {
            assert_eq!(rest, "", "{v}");
        }
    }
}
