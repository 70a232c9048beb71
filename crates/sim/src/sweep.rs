//! Parameter sweeps over orifice or silo trials (`jamflow sweep`): study files, the deterministic trial
//! list, a resumable parallel runner whose results survive `kill -9` at any moment, shards for
//! clusters, merging shard outputs, a Slurm job-array script, and the `validate sweep` checks.
//!
//! Documented for users in `docs/sweeps.md`.
//!
//! | module | what |
//! |---|---|
//! | [`study`] | study file → axes, seeds, the ordered trial list with keys and case texts |
//! | [`table`] | the on-disk layout: manifest, per-trial records, `results.csv`, merge, compare |
//! | [`engine`] | running the trials of a study (or a shard of it) into a folder, resuming |
//! | [`refine`] | adaptive refinement: rounds of trials added where P_jam is least certain |
//! | [`slurm`] | the Slurm job-array script of `--emit-slurm` |
//! | [`validate`] | `jamflow validate sweep`: resume under SIGKILL, shards 1–3 |

pub mod engine;
pub mod refine;
pub mod slurm;
pub mod study;
pub mod table;
pub mod validate;

pub use engine::{
    progress, remaining, run_sweep, Remaining, SweepOptions, SweepReport, TrialProgress,
};
pub use study::{parse_shard, Axis, CaseKind, Keep, Shard, Study, Trial};
pub use table::{compare_results, merge, Manifest, MergeReport, TrialRecord};

/// The bundled smoke study (`studies/smoke.toml`), embedded so that `validate sweep` runs from
/// any folder.
pub const SMOKE_STUDY: &str = include_str!("../../../studies/smoke.toml");
/// The base case of the smoke study (`cases/orifice_default.toml`).
pub const SMOKE_BASE: &str = include_str!("../../../cases/orifice_default.toml");
/// The bundled silo case (`cases/silo.toml`), the base of the silo studies.
pub const SILO_BASE: &str = include_str!("../../../cases/silo.toml");
