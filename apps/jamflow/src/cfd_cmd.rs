//! `jamflow validate cfd` and `jamflow bench cfd` (fluid solver, issue 3).

use std::path::PathBuf;

use jamflow_core::Check;

/// Options of `jamflow bench cfd`.
#[derive(Debug, Clone)]
pub struct CfdBenchOptions {
    /// `--grid NXxNYxNZ`: run only this grid (default: both anchor grids).
    pub grid: Option<String>,
    /// `--vs-openfoam`: also run icoFoam on the same case in the same invocation.
    pub vs_openfoam: bool,
    /// `--json`: print a JSON array, one object per grid.
    pub json: bool,
    /// `--anchors DIR` (default `../shared/anchors`).
    pub anchors: PathBuf,
    /// `--steps N` override (default 1000).
    pub steps: Option<usize>,
}

/// Run the CFD validation suite; every check is reported, failures included.
pub fn validate(_quick: bool) -> anyhow::Result<Vec<Check>> {
    anyhow::bail!("the CFD validation suite is not built yet")
}

/// Run the CFD benchmark.
pub fn bench(opts: &CfdBenchOptions) -> anyhow::Result<()> {
    anyhow::bail!(
        "the CFD benchmark is not built yet (grid {:?}, vs OpenFOAM {}, json {}, anchors {}, steps {:?})",
        opts.grid,
        opts.vs_openfoam,
        opts.json,
        opts.anchors.display(),
        opts.steps
    )
}
