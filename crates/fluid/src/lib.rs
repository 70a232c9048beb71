//! jamflow-fluid: finite-volume volume-averaged Navier–Stokes (SPEC §2, Model A) on a Cartesian
//! staggered (MAC) grid with embedded boundaries.
//!
//! Module map (equations ↔ code, see `docs/fluid.md`):
//! * [`config`] — case-file structs ([`FluidConfig`]).
//! * [`grid`] — [`Grid`]: cells, faces, per-axis cell size.
//! * [`solver`] — [`FluidSolver`]: momentum (implicit viscous + linearised convection), PISO
//!   pressure correctors with φ_f, φ_s U_s, drag and body forces in the face fluxes.
//! * [`linsolve`] — DIC-PCG and BiCGStab with residual histories.
//! * [`profile`] — exact laminar duct series and inlet profiles.
//! * [`bench`] — step-cost benchmark on the orifice grid (single phase and moving φ_f).
//! * [`output`] — VTK (`.vtr` + `.pvd`), plane-average CSV, summary.json.

// Index loops over several parallel arrays are the clearest form for the stencil kernels.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod boxmg;
pub mod cases;
pub mod config;
pub mod grid;
pub mod linsolve;
pub mod output;
pub mod profile;
pub mod solver;

pub use config::{
    Bc, Boundaries, Convection, FluidConfig, GridConfig, InletConfig, InletProfile, Numerics,
    Physics,
};
pub use grid::Grid;
pub use linsolve::{SolveError, SolveStats};
pub use solver::{CouplingInputs, FluidSolver, RunTotals, StepStats};

/// Errors of the fluid solver.
#[derive(Debug, thiserror::Error)]
pub enum FluidError {
    #[error("fluid config: {0}")]
    Config(String),
    #[error(transparent)]
    Geometry(#[from] jamflow_geom::GeomError),
    #[error(
        "Courant number {courant:.3} exceeds the limit {limit} at step {step} (reduce numerics.dt)"
    )]
    Courant {
        courant: f64,
        limit: f64,
        step: usize,
    },
    #[error("step {step}: {what} solve failed: {source}")]
    Solve {
        step: usize,
        what: &'static str,
        #[source]
        source: SolveError,
    },
    #[error("step {step}: non-finite {what}")]
    NonFinite { step: usize, what: &'static str },
    #[error("coupling input {what}: {msg}")]
    Input { what: &'static str, msg: String },
    #[error("output: {0}")]
    Io(#[from] std::io::Error),
}
