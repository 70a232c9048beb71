//! The `[coupling]` table of a case file (SPEC §3). Every key is documented in
//! `docs/case-file.md` (section "Coupled cases"); defaults are SPEC's [D] choices.

use serde::{Deserialize, Serialize};

use crate::coarse::SmoothingMethod;
use crate::drag::DragLawName;

/// How the fluid values are taken at a particle centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lookup {
    /// Host-cell values of the smoothed fields (SediFoam, SPEC §3 [D]).
    #[default]
    HostCell,
    /// Trilinear interpolation of the cell-centred fields (falls back to the host cell next to
    /// walls and solid cells).
    Trilinear,
}

/// `dt_cfd = 1e-4` or `dt_cfd = "auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(untagged)]
pub enum CfdStep {
    Value(f64),
    #[default]
    #[serde(skip)]
    Auto,
    Word(AutoWord),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    Auto,
}

impl CfdStep {
    pub fn value(&self) -> Option<f64> {
        match self {
            CfdStep::Value(v) => Some(*v),
            _ => None,
        }
    }
}

/// Coupling settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingConfig {
    /// Drag law (default Syamlal–O'Brien in the corrected form of SPEC §3).
    #[serde(default)]
    pub drag: DragLawName,
    /// Apply the −V_p ∇p force on particles (default on).
    #[serde(default = "yes")]
    pub pressure_gradient_force: bool,
    /// Diffusion bandwidth b (m); default 2 × the mean diameter of the coupled particles; 0 = PCM.
    #[serde(default)]
    pub bandwidth: Option<f64>,
    /// Implicit-Euler pseudo-time steps N (default 4).
    #[serde(default = "four")]
    pub diffusion_steps: usize,
    /// `split` (default: each backward-Euler pseudo-time step applied axis by axis with exact
    /// tridiagonal solves) or `implicit` (the full 3-D backward-Euler step solved by CG). Both
    /// conserve to round-off and give variance b²/2 per axis; split is ~25× cheaper (see
    /// docs/coupling.md).
    #[serde(default = "split")]
    pub smoothing: SmoothingMethod,
    /// Smooth φ_f U_f before it is looked up at the particles (SediFoam `UfSmooth`, default on).
    #[serde(default = "yes")]
    pub smooth_fluid_velocity: bool,
    /// `host_cell` (default) or `trilinear`.
    #[serde(default)]
    pub lookup: Lookup,
    /// Cap on the φ_s copy the fluid equations use (φ_f ≥ 1 − cap), default 0.70.
    #[serde(default = "cap")]
    pub phi_s_cap: f64,
    /// Fluid step Δt_CFD (s) or "auto" (from the Courant target and the DEM step).
    #[serde(default)]
    pub dt_cfd: CfdStep,
    /// DEM steps between re-evaluations of the fluid force (k); default n (once per coupling step).
    #[serde(default)]
    pub force_interval: Option<u64>,
    /// Courant number the automatic Δt_CFD aims at (≤ the fluid's `max_courant`), default 0.4;
    /// the inlet-based velocity estimate is conservative (the paper's pipe reaches ≈ 0.7 of it).
    #[serde(default = "co_target")]
    pub courant_target: f64,
    /// Largest number of DEM steps per coupling step for the automatic choice, default 100.
    #[serde(default = "max_sub")]
    pub max_substeps: u64,
    /// Sub-cycle the fluid (default true): when the fluid's Courant number over a coupling step
    /// would exceed `courant_target` (the flow has outgrown the step plan, e.g. interstitial flow
    /// through a crowded pipe), the fluid takes m = ⌈Co/courant_target⌉ equal steps of Δt_CFD/m
    /// with the same coupling inputs; the coupling interval and the DEM are unchanged.
    #[serde(default = "yes")]
    pub fluid_subcycling: bool,
    /// Velocity scale (m/s) for the automatic Courant estimate, added to the inlet-based estimate.
    #[serde(default)]
    pub velocity_scale: Option<f64>,
}

fn yes() -> bool {
    true
}
fn split() -> SmoothingMethod {
    SmoothingMethod::Split
}
fn four() -> usize {
    4
}
fn cap() -> f64 {
    0.7
}
fn co_target() -> f64 {
    0.4
}
fn max_sub() -> u64 {
    100
}

impl Default for CouplingConfig {
    fn default() -> Self {
        CouplingConfig {
            drag: DragLawName::default(),
            pressure_gradient_force: true,
            bandwidth: None,
            diffusion_steps: 4,
            smoothing: SmoothingMethod::Split,
            smooth_fluid_velocity: true,
            lookup: Lookup::default(),
            phi_s_cap: 0.7,
            dt_cfd: CfdStep::Auto,
            force_interval: None,
            courant_target: 0.4,
            max_substeps: 100,
            fluid_subcycling: true,
            velocity_scale: None,
        }
    }
}

impl CouplingConfig {
    /// Range checks; `Err((key, reason))`.
    pub fn check(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, r: String| Err((k.to_string(), r));
        if let Some(b) = self.bandwidth {
            if !(b >= 0.0 && b.is_finite()) {
                return bad("bandwidth", format!("must be ≥ 0 (got {b})"));
            }
        }
        if self.diffusion_steps == 0 || self.diffusion_steps > 100 {
            return bad(
                "diffusion_steps",
                format!("must be 1–100 (got {})", self.diffusion_steps),
            );
        }
        if !(self.phi_s_cap > 0.0 && self.phi_s_cap < 1.0) {
            return bad(
                "phi_s_cap",
                format!("must be in (0, 1) (got {})", self.phi_s_cap),
            );
        }
        if let Some(dt) = self.dt_cfd.value() {
            if !(dt > 0.0 && dt.is_finite()) {
                return bad(
                    "dt_cfd",
                    format!("must be a positive number or \"auto\" (got {dt})"),
                );
            }
        }
        if self.force_interval == Some(0) {
            return bad("force_interval", "must be ≥ 1 DEM step".into());
        }
        if !(self.courant_target > 0.0 && self.courant_target <= 1.0) {
            return bad(
                "courant_target",
                format!("must be in (0, 1] (got {})", self.courant_target),
            );
        }
        if self.max_substeps == 0 {
            return bad("max_substeps", "must be ≥ 1".into());
        }
        if let Some(v) = self.velocity_scale {
            if !(v >= 0.0 && v.is_finite()) {
                return bad("velocity_scale", format!("must be ≥ 0 (got {v})"));
            }
        }
        Ok(())
    }
}
