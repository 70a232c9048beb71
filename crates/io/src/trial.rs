//! The orifice-trial case file (SPEC §4, paper Table 1): a case with a `[trial]` table. The
//! geometry (duct + pipe, flat walls, fixed-sphere lining, fluid grid with the embedded pipe), the
//! packing and the fluid are built from it; every SPEC [D] choice is a key with its default.
//! Documented key by key in `docs/case-file.md` ("Orifice trials").

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

use crate::case::{CaseError, ContactSection, OutputSection, RunSection};

/// A whole trial case.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrialCase {
    pub run: RunSection,
    pub trial: TrialSection,
    pub contact: ContactSection,
    #[serde(default)]
    pub coupling: Option<jamflow_coupling::CouplingConfig>,
    #[serde(default)]
    pub output: OutputSection,
}

/// Pipe cross-section of the fluid grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PipeShapeName {
    /// The circle through embedded boundaries (SPEC [D]).
    #[default]
    Circle,
    /// The 3 × 3-cell square block (2.4 × 2.4 mm) of the paper's "22 × 3" pipe mesh.
    Square,
}

/// Inlet profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InletProfileName {
    /// Exact laminar square-duct series, u_max/u_mean = 2.0963 (SPEC [D]).
    #[default]
    SquareDuctExact,
    ParabolaProduct,
    Uniform,
}

/// How grains leaving the outlet come back at the inlet (SPEC §4: periodic in x).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReentryName {
    /// SPEC §4 as written: x periodic for the particles; a grain re-enters as soon as its centre
    /// crosses the outlet, and moving grains touch across the boundary.
    #[default]
    Periodic,
    /// [D] option: no contact through the x boundary; a grain that crosses the outlet waits
    /// (parked, out of the flow) until the place it re-enters at overlaps nothing, then re-enters
    /// with the same y, z and velocity (`docs/jamming.md`, "Re-entry").
    Queued,
}

/// How the packer treats the duct's two x ends when it packs the grains (ambiguity A12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PackingEndsName {
    /// Flat walls at the inlet plane and at the orifice plane. Above the random-insertion range
    /// (φ0 > 0.35) the growth protocol presses a flat sheet of grains against each, one across
    /// the aperture too (`docs/packing.md`, "The duct's ends").
    #[default]
    Walls,
    /// [D] option: the packing wraps over the duct length, so neither end is a wall; only the
    /// real lining spheres of the step face and the pipe mouth shape the front, and the grains
    /// in front of the aperture are a cut through the random packing.
    Periodic,
}

/// Where the pipe-lining centres sit (ambiguity A8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LiningPlacementName {
    /// Clear aperture = D_o: centres on a circle of radius D_o/2 + d_pf/2 (SPEC [D]).
    #[default]
    ClearAperture,
    /// Centres on D_o/2 (clear aperture D_o − d_pf).
    CentresOnDiameter,
}

/// When a trial stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// Run the whole observation time T_obs (plus at most one quiet window to confirm a jam).
    #[default]
    Observation,
    /// Stop as soon as a jam is confirmed (probability runs).
    AtJam,
    /// Continue `after_jam` T_journey past the confirmed jam, then stop (jammed-state measurements).
    AfterJam,
}

/// The jam criterion of SPEC §4 [D].
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JamSection {
    /// Quiet window without outlet crossings, in units of T_journey (default 0.25).
    #[serde(default = "d_quiet")]
    pub quiet_window: f64,
    /// Moving particles with centres in [x_o − band, x_o] that make a dome (default 3).
    #[serde(default = "d_dome_n")]
    pub dome_min_particles: usize,
    /// Dome band upstream of the orifice, in particle diameters (default 2).
    #[serde(default = "d_band")]
    pub dome_band: f64,
    /// A particle inside the pipe slower than this fraction of the pipe-mean fluid speed is
    /// arrested (sequential bridging; default 0.01).
    #[serde(default = "d_slow")]
    pub slow_fraction: f64,
}

fn d_quiet() -> f64 {
    0.25
}
fn d_dome_n() -> usize {
    3
}
fn d_band() -> f64 {
    2.0
}
fn d_slow() -> f64 {
    0.01
}

impl Default for JamSection {
    fn default() -> Self {
        JamSection {
            quiet_window: d_quiet(),
            dome_min_particles: d_dome_n(),
            dome_band: d_band(),
            slow_fraction: d_slow(),
        }
    }
}

/// The experiment (paper Table 1, SPEC §4). Lengths in m, velocities in m/s.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrialSection {
    /// Bulk (mean inlet) velocity U_b.
    pub ub: f64,
    /// Initial solid fraction φ0 over the duct volume.
    pub phi0: f64,
    /// Particle diameter d; give `d` or `r_ratio` (R = D_o/d).
    #[serde(default)]
    pub d: Option<f64>,
    /// Orifice/particle ratio R = D_o/d.
    #[serde(default)]
    pub r_ratio: Option<f64>,
    /// Particle density (kg/m³).
    #[serde(default = "d_rho_s")]
    pub rho_s: f64,
    /// Fluid density (kg/m³).
    #[serde(default = "d_rho_f")]
    pub rho_f: f64,
    /// Kinematic viscosity (m²/s).
    #[serde(default = "d_nu")]
    pub nu: f64,
    /// Duct length l_x (the orifice plane), m.
    #[serde(default = "d_lx")]
    pub duct_length: f64,
    /// Duct side (y and z), m.
    #[serde(default = "d_w")]
    pub duct_width: f64,
    /// Pipe diameter D_o, m.
    #[serde(default = "d_do")]
    pub pipe_diameter: f64,
    /// Pipe length, m (outlet at duct_length + pipe_length).
    #[serde(default = "d_lp")]
    pub pipe_length: f64,
    /// Fixed lining sphere diameter d_pf, m.
    #[serde(default = "d_dpf")]
    pub lining_diameter: f64,
    #[serde(default)]
    pub lining_placement: LiningPlacementName,
    #[serde(default)]
    pub pipe_shape: PipeShapeName,
    #[serde(default)]
    pub inlet_profile: InletProfileName,
    #[serde(default)]
    pub reentry: ReentryName,
    /// [D] How the packer treats the duct's x ends (`walls`, or `periodic` over the duct length).
    #[serde(default)]
    pub packing_ends: PackingEndsName,
    /// Fluid cells per axis (paper: 1.0 × 0.8 × 0.8 mm → [72, 9, 9]).
    #[serde(default = "d_cells")]
    pub cells: [usize; 3],
    /// [D] Solve the fluid momentum equation before the PISO correctors. Off by default: the
    /// paper's solver (SediFoam, `UEqns.H`) assembles the momentum matrix but does not solve it
    /// (reference/sedifoam-algorithm.md §1, §8). Both reach the same steady flow.
    #[serde(default)]
    pub momentum_predictor: bool,
    /// Observation time T_obs in units of T_journey = duct_length/U_b (SPEC: 4).
    #[serde(default = "d_obs")]
    pub observation: f64,
    #[serde(default)]
    pub stop: StopRule,
    /// With `stop = "after_jam"`: simulated time after the confirmed jam, in T_journey.
    #[serde(default = "d_after")]
    pub after_jam: f64,
    /// Single-phase fluid development before the particles are added (s).
    #[serde(default = "d_develop")]
    pub develop_time: f64,
    /// Seed of the packing (ChaCha8); `run.seed` if absent.
    #[serde(default)]
    pub seed: Option<u64>,
    #[serde(default)]
    pub jam: JamSection,
    /// Simulated time between trial samples (crossings, jam test are every coupling step; the
    /// profiles and the ΔP time series every `sample_interval`), s. Default T_journey/200.
    #[serde(default)]
    pub sample_interval: Option<f64>,
}

fn d_rho_s() -> f64 {
    2650.0
}
fn d_rho_f() -> f64 {
    1000.0
}
fn d_nu() -> f64 {
    1e-6
}
fn d_lx() -> f64 {
    0.05
}
fn d_w() -> f64 {
    0.0072
}
fn d_do() -> f64 {
    0.0024
}
fn d_lp() -> f64 {
    0.022
}
fn d_dpf() -> f64 {
    0.45e-3
}
fn d_cells() -> [usize; 3] {
    [72, 9, 9]
}
fn d_obs() -> f64 {
    4.0
}
fn d_after() -> f64 {
    0.5
}
fn d_develop() -> f64 {
    0.05
}

impl TrialSection {
    /// Particle diameter (from `d` or `r_ratio`).
    pub fn diameter(&self) -> f64 {
        self.d
            .unwrap_or_else(|| self.pipe_diameter / self.r_ratio.unwrap_or(f64::NAN))
    }
    /// T_journey = l_x/U_b (s).
    pub fn t_journey(&self) -> f64 {
        self.duct_length / self.ub
    }
    /// T_obs (s).
    pub fn t_obs(&self) -> f64 {
        self.observation * self.t_journey()
    }
}

impl TrialCase {
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&self.run.name))
    }
}

/// Does this case text describe an orifice trial (has a `[trial]` table)?
pub fn is_trial(text: &str) -> bool {
    text.lines().any(|l| l.trim() == "[trial]")
}

/// The first of `values` (key, value) that is not a positive finite number, as the dotted key
/// `section.key` and the reason; None when all are.
pub(crate) fn first_not_positive(
    section: &str,
    values: &[(&str, f64)],
) -> Option<(String, String)> {
    values
        .iter()
        .find(|(_, v)| !(*v > 0.0 && v.is_finite()))
        .map(|(k, v)| {
            (
                format!("{section}.{k}"),
                format!("must be positive (got {v})"),
            )
        })
}

pub(crate) fn invalid(file: &str, text: &str, key: &str, reason: String) -> CaseError {
    let (table, k) = key.rsplit_once('.').unwrap_or(("", key));
    let mut current = String::new();
    let mut line = None;
    for (n, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            current = h.trim().to_string();
            continue;
        }
        if current == table {
            if let Some((kk, _)) = l.split_once('=') {
                if kk.trim() == k {
                    line = Some(n + 1);
                    break;
                }
            }
        }
    }
    CaseError::Invalid {
        file: file.to_string(),
        key: key.to_string(),
        line,
        reason,
    }
}

/// Parse and check a trial case (`file` names it in messages).
pub fn parse_trial(text: &str, file: &str) -> Result<TrialCase, CaseError> {
    let c: TrialCase = toml::from_str(text).map_err(|e| CaseError::Parse {
        file: file.to_string(),
        reason: e
            .to_string()
            .trim_end()
            .replace("TOML parse error", "parse error"),
    })?;
    let bad = |key: &str, reason: String| Err(invalid(file, text, key, reason));
    let t = &c.trial;
    if !(c.run.duration >= 0.0) {
        return bad(
            "run.duration",
            "must be ≥ 0 (0 = the observation time)".into(),
        );
    }
    if let Some(why) = crate::case::collision_steps_error(c.run.collision_steps) {
        return bad("run.collision_steps", why);
    }
    if !(t.ub > 0.0 && t.ub.is_finite()) {
        return bad(
            "trial.ub",
            format!("the inlet velocity must be positive (got {})", t.ub),
        );
    }
    match (t.d, t.r_ratio) {
        (Some(_), Some(_)) => {
            return bad("trial.r_ratio", "give `d` or `r_ratio`, not both".into())
        }
        (None, None) => {
            return bad(
                "trial.d",
                "give the particle diameter `d` or `r_ratio`".into(),
            )
        }
        (Some(d), None) if !(d > 0.0 && d.is_finite()) => {
            return bad("trial.d", format!("must be positive (got {d})"))
        }
        (None, Some(r)) if !(r > 0.0 && r.is_finite()) => {
            return bad("trial.r_ratio", format!("must be positive (got {r})"))
        }
        _ => {}
    }
    if let Some((k, why)) = first_not_positive(
        "trial",
        &[
            ("rho_s", t.rho_s),
            ("rho_f", t.rho_f),
            ("duct_length", t.duct_length),
            ("duct_width", t.duct_width),
            ("pipe_diameter", t.pipe_diameter),
            ("pipe_length", t.pipe_length),
            ("lining_diameter", t.lining_diameter),
            ("observation", t.observation),
        ],
    ) {
        return bad(&k, why);
    }
    if !(t.nu > 0.0) {
        return bad("trial.nu", format!("must be positive (got {})", t.nu));
    }
    if !(t.develop_time >= 0.0) || !(t.after_jam >= 0.0) {
        return bad("trial.develop_time", "must be ≥ 0".into());
    }
    if t.cells.iter().any(|&n| n < 2) {
        return bad("trial.cells", "need at least 2 cells per axis".into());
    }
    let d = t.diameter();
    if t.pipe_diameter >= t.duct_width {
        return bad(
            "trial.pipe_diameter",
            format!(
                "the pipe ({} m) must be narrower than the duct ({} m)",
                t.pipe_diameter, t.duct_width
            ),
        );
    }
    let clear = match t.lining_placement {
        LiningPlacementName::ClearAperture => t.pipe_diameter,
        LiningPlacementName::CentresOnDiameter => t.pipe_diameter - t.lining_diameter,
    };
    let key_d = if t.d.is_some() {
        "trial.d"
    } else {
        "trial.r_ratio"
    };
    if d >= clear {
        return bad(
            key_d,
            format!(
                "a particle of d = {d:.4e} m does not fit the pipe (clear aperture {clear:.4e} m)"
            ),
        );
    }
    if d > 0.5 * t.duct_width {
        return bad(
            key_d,
            format!("d = {d:.4e} m is larger than half the duct width"),
        );
    }
    if !(0.02..=0.60).contains(&t.phi0) {
        return bad(
            "trial.phi0",
            format!(
                "must be in [0.02, 0.60] (the packer reaches 0.62 in a box; the paper's range is \
                 0.05–0.60; got {})",
                t.phi0
            ),
        );
    }
    let j = &t.jam;
    if !(j.quiet_window > 0.0) || !(j.dome_band > 0.0) || !(j.slow_fraction > 0.0) {
        return bad(
            "trial.jam.quiet_window",
            "quiet_window, dome_band and slow_fraction must be positive".into(),
        );
    }
    if let Some(s) = t.sample_interval {
        if !(s > 0.0) {
            return bad(
                "trial.sample_interval",
                format!("must be positive (got {s})"),
            );
        }
    }
    if let Some(cp) = &c.coupling {
        if let Err((k, r)) = cp.check() {
            return bad(&format!("coupling.{k}"), r);
        }
    }
    Ok(c)
}
