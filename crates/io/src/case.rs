//! The case file: TOML parsed into typed structs with `deny_unknown_fields`.
//! Every key is documented in `docs/case-file.md`. Errors name the file, the key, the line where
//! known and the reason.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub type V3 = [f64; 3];

/// A whole case.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub run: RunSection,
    pub domain: DomainSection,
    pub contact: ContactSection,
    #[serde(default)]
    pub walls: Vec<WallSection>,
    #[serde(default)]
    pub particles: Vec<ParticleGroup>,
    #[serde(default)]
    pub output: OutputSection,
    /// Fluid part of a coupled case (`docs/case-fluid.md`); absent = DEM only.
    #[serde(default, skip_serializing)]
    pub fluid: Option<jamflow_fluid::FluidConfig>,
    /// Coupling settings (`docs/case-file.md`, "Coupled cases"); defaults when `[fluid]` is given.
    #[serde(default)]
    pub coupling: Option<jamflow_coupling::CouplingConfig>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Case name (used for the default output folder `out/<name>`).
    pub name: String,
    /// Simulated time to run (s).
    pub duration: f64,
    /// DEM time step (s), or the string "auto" for the largest step the SPEC §1 rule allows.
    #[serde(default)]
    pub dt: TimeStep,
    /// N_c in Δt ≤ t_0/N_c (10–100).
    #[serde(default = "default_collision_steps")]
    pub collision_steps: u32,
    /// Threads (0 = all cores).
    #[serde(default)]
    pub threads: usize,
    /// Seed of the named generator (ChaCha8) used for packings.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_collision_steps() -> u32 {
    20
}
fn default_seed() -> u64 {
    1
}

/// `dt = 2e-6` or `dt = "auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(untagged)]
pub enum TimeStep {
    Value(f64),
    #[default]
    #[serde(skip)]
    Auto,
    Word(AutoWord),
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    Auto,
}

impl TimeStep {
    pub fn value(&self) -> Option<f64> {
        match self {
            TimeStep::Value(v) => Some(*v),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Periodic axis.
    Periodic,
    /// Flat granular walls (same contact law) at both faces.
    Wall,
    /// No wall: a particle crossing the face is an escape (run stops with a diagnostic).
    None,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// Lower corner (m).
    pub lo: V3,
    /// Upper corner (m).
    pub hi: V3,
    /// Per axis: "periodic", "wall" or "none".
    pub boundary: [Boundary; 3],
    /// Gravity (m/s²).
    #[serde(default)]
    pub gravity: V3,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactModelName {
    Hooke,
    Hertz,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DampingMode {
    Gamma,
    Restitution,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// "hooke" (LAMMPS gran/hooke/history) or "hertz" (Hertz–Mindlin).
    #[serde(default = "default_model")]
    pub model: ContactModelName,
    /// Normal stiffness (N/m), Hooke.
    #[serde(default = "default_kn")]
    pub kn: f64,
    /// Tangential stiffness (N/m), Hooke.
    #[serde(default = "default_kt")]
    pub kt: f64,
    /// Normal damping (1/s), Hooke `gamma` mode.
    #[serde(default = "default_gn")]
    pub gamma_n: f64,
    /// Tangential damping (1/s), Hooke `gamma` mode.
    #[serde(default = "default_gt")]
    pub gamma_t: f64,
    /// Friction coefficient.
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// "gamma" (literal γ) or "restitution" (γ_n per pair from `restitution`).
    #[serde(default = "default_damping")]
    pub damping: DampingMode,
    /// Target restitution (restitution mode and Hertz).
    #[serde(default = "default_e")]
    pub restitution: f64,
    /// Young's modulus (Pa), Hertz.
    #[serde(default)]
    pub youngs_modulus: Option<f64>,
    /// Poisson ratio, Hertz.
    #[serde(default = "default_poisson")]
    pub poisson_ratio: f64,
    /// Largest expected impact speed for the Hertz step rule (m/s); default twice the largest
    /// initial particle speed (at least 0.1 m/s).
    #[serde(default)]
    pub impact_speed: Option<f64>,
    /// Verlet skin (m); default 0.05 × the smallest diameter (orifice trials: 0.2 × the grain
    /// diameter, see `jamflow_coupling::orifice::ORIFICE_SKIN_OVER_D`).
    #[serde(default)]
    pub skin: Option<f64>,
    /// Take contacts between moving and fixed/held particles through periodic boundaries
    /// (SPEC §4 [D]: false).
    #[serde(default)]
    pub immobile_contacts_through_periodic: bool,
    /// Stop when an overlap exceeds this fraction of the smaller diameter.
    #[serde(default = "default_max_overlap")]
    pub max_overlap: f64,
}

fn default_model() -> ContactModelName {
    ContactModelName::Hooke
}
fn default_kn() -> f64 {
    5000.0
}
fn default_kt() -> f64 {
    1428.0
}
fn default_gn() -> f64 {
    99200.0
}
fn default_gt() -> f64 {
    49600.0
}
fn default_mu() -> f64 {
    0.4
}
fn default_damping() -> DampingMode {
    DampingMode::Gamma
}
fn default_e() -> f64 {
    0.1
}
fn default_poisson() -> f64 {
    0.3
}
fn default_max_overlap() -> f64 {
    0.1
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WallSection {
    /// A point on the plane (m).
    pub point: V3,
    /// Normal pointing into the domain.
    pub normal: V3,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StateName {
    Moving,
    Fixed,
    Held,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Seeded random packing to `phi` in `region`.
    Pack,
    /// Explicit `positions` and `diameter`/`diameters`.
    List,
    /// A LAMMPS `atom_style sphere` data file.
    LammpsData,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSection {
    pub lo: V3,
    pub hi: V3,
    /// Per axis, whether the packer wraps the region over its own length there (`pack` only;
    /// default: where the domain is periodic and the region spans it). A wrapped axis needs a
    /// periodic domain axis, and only the obstacles that reach the region without wrapping are
    /// kept (`docs/case-file.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodic: Option<[bool; 3]>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleGroup {
    pub source: Source,
    #[serde(default = "default_state")]
    pub state: StateName,
    /// Density (kg/m³); for `lammps_data` the file's densities are used unless given.
    #[serde(default)]
    pub density: Option<f64>,
    /// Diameter (m) of every sphere of the group.
    #[serde(default)]
    pub diameter: Option<f64>,
    /// Per-sphere diameters (m), `list` only.
    #[serde(default)]
    pub diameters: Option<Vec<f64>>,
    /// Target solid fraction of the region, `pack` only (0.02–0.62).
    #[serde(default)]
    pub phi: Option<f64>,
    /// Region to pack (default: the domain), `pack` only.
    #[serde(default)]
    pub region: Option<RegionSection>,
    /// Sphere centres (m), `list` only.
    #[serde(default)]
    pub positions: Option<Vec<V3>>,
    /// Initial velocity of every sphere (m/s); for `lammps_data` the file's velocities are used
    /// unless given.
    #[serde(default)]
    pub velocity: Option<V3>,
    /// Random isotropic velocity fluctuation added to `velocity` (m/s, rms per component, seeded).
    #[serde(default)]
    pub velocity_rms: f64,
    /// Data file (relative to the case file), `lammps_data` only.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Atom types that become fixed particles, `lammps_data` only.
    #[serde(default)]
    pub fixed_types: Vec<u32>,
}

fn default_state() -> StateName {
    StateName::Moving
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Output folder (default `out/<run.name>`); `jamflow run --out` overrides.
    #[serde(default)]
    pub dir: Option<PathBuf>,
    /// Simulated time between VTK particle frames (s); 0 = first and last frame only.
    #[serde(default)]
    pub frame_interval: f64,
    /// Simulated time between time-series rows (s); 0 = every 100 steps.
    #[serde(default)]
    pub timeseries_interval: f64,
    /// Simulated time between checkpoints (s); 0 = only at the end.
    #[serde(default)]
    pub checkpoint_interval: f64,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            dir: None,
            frame_interval: 0.0,
            timeseries_interval: 0.0,
            checkpoint_interval: 0.0,
        }
    }
}

/// A case-file error: file, key, line (where known) and reason.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}: {reason}")]
    Parse { file: String, reason: String },
    #[error("{file}{}: key `{key}`: {reason}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Invalid {
        file: String,
        key: String,
        line: Option<usize>,
        reason: String,
    },
}

/// Load and check a case file.
pub fn load_case(path: &Path) -> Result<Case, CaseError> {
    let text = std::fs::read_to_string(path).map_err(|e| CaseError::Io {
        file: path.display().to_string(),
        reason: e.to_string(),
    })?;
    parse_case(&text, &path.display().to_string())
}

/// Parse and check case text (`file` names it in messages).
pub fn parse_case(text: &str, file: &str) -> Result<Case, CaseError> {
    let case: Case = toml::from_str(text).map_err(|e| CaseError::Parse {
        file: file.to_string(),
        reason: e
            .to_string()
            .trim_end()
            .replace("TOML parse error", "parse error"),
    })?;
    let checker = Checker { text, file };
    checker.check(&case)?;
    Ok(case)
}

struct Checker<'a> {
    text: &'a str,
    file: &'a str,
}

impl Checker<'_> {
    /// Line of `key` inside table `table` (the n-th array-of-tables entry for `[[table]]`).
    fn line_of(&self, table: &str, index: Option<usize>, key: &str) -> Option<usize> {
        let mut current = String::new();
        let mut count: i64 = -1;
        for (n, raw) in self.text.lines().enumerate() {
            let l = raw.trim();
            if let Some(h) = l.strip_prefix("[[").and_then(|h| h.strip_suffix("]]")) {
                current = h.trim().to_string();
                if current == table {
                    count += 1;
                }
                continue;
            }
            if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
                current = h.trim().to_string();
                continue;
            }
            let in_table = current == table && index.is_none_or(|i| count == i as i64);
            if in_table {
                if let Some((k, _)) = l.split_once('=') {
                    if k.trim() == key {
                        return Some(n + 1);
                    }
                }
            }
        }
        None
    }

    fn err(&self, table: &str, index: Option<usize>, key: &str, reason: String) -> CaseError {
        let full = match index {
            Some(i) => format!("{table}[{i}].{key}"),
            None => format!("{table}.{key}"),
        };
        CaseError::Invalid {
            file: self.file.to_string(),
            key: full,
            line: self.line_of(table, index, key),
            reason,
        }
    }

    fn positive(
        &self,
        table: &str,
        index: Option<usize>,
        key: &str,
        v: f64,
    ) -> Result<(), CaseError> {
        if !(v > 0.0 && v.is_finite()) {
            return Err(self.err(
                table,
                index,
                key,
                format!("must be a positive number (got {v})"),
            ));
        }
        Ok(())
    }

    fn non_negative(
        &self,
        table: &str,
        index: Option<usize>,
        key: &str,
        v: f64,
    ) -> Result<(), CaseError> {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(self.err(table, index, key, format!("must be ≥ 0 (got {v})")));
        }
        Ok(())
    }

    fn check(&self, c: &Case) -> Result<(), CaseError> {
        // run
        self.positive("run", None, "duration", c.run.duration)?;
        if let TimeStep::Value(dt) = c.run.dt {
            self.positive("run", None, "dt", dt)?;
        }
        if let Some(why) = collision_steps_error(c.run.collision_steps) {
            return Err(self.err("run", None, "collision_steps", why));
        }
        // domain
        for a in 0..3 {
            if !(c.domain.hi[a] > c.domain.lo[a]) {
                return Err(self.err(
                    "domain",
                    None,
                    "hi",
                    format!(
                        "must exceed `lo` on every axis (axis {}: {} ≤ {})",
                        ["x", "y", "z"][a],
                        c.domain.hi[a],
                        c.domain.lo[a]
                    ),
                ));
            }
        }
        // contact
        let ct = &c.contact;
        match ct.model {
            ContactModelName::Hooke => {
                self.positive("contact", None, "kn", ct.kn)?;
                self.positive("contact", None, "kt", ct.kt)?;
                self.non_negative("contact", None, "gamma_n", ct.gamma_n)?;
                self.non_negative("contact", None, "gamma_t", ct.gamma_t)?;
            }
            ContactModelName::Hertz => {
                let e = ct.youngs_modulus.ok_or_else(|| {
                    self.err(
                        "contact",
                        None,
                        "youngs_modulus",
                        "is required for model = \"hertz\"".into(),
                    )
                })?;
                self.positive("contact", None, "youngs_modulus", e)?;
                if !(ct.poisson_ratio > -1.0 && ct.poisson_ratio < 0.5) {
                    return Err(self.err(
                        "contact",
                        None,
                        "poisson_ratio",
                        format!("must be in (-1, 0.5) (got {})", ct.poisson_ratio),
                    ));
                }
            }
        }
        self.non_negative("contact", None, "mu", ct.mu)?;
        if (ct.damping == DampingMode::Restitution || ct.model == ContactModelName::Hertz)
            && !(ct.restitution > 0.0 && ct.restitution <= 1.0)
        {
            return Err(self.err(
                "contact",
                None,
                "restitution",
                format!("must be in (0, 1] (got {})", ct.restitution),
            ));
        }
        if let Some(s) = ct.skin {
            self.positive("contact", None, "skin", s)?;
        }
        if let Some(v) = ct.impact_speed {
            self.positive("contact", None, "impact_speed", v)?;
        }
        self.positive("contact", None, "max_overlap", ct.max_overlap)?;
        // walls
        for (i, w) in c.walls.iter().enumerate() {
            let n2 = w.normal.iter().map(|x| x * x).sum::<f64>();
            if !(n2 > 0.0) {
                return Err(self.err(
                    "walls",
                    Some(i),
                    "normal",
                    "must be a non-zero vector".into(),
                ));
            }
        }
        // particles
        if c.particles.is_empty() {
            return Err(CaseError::Invalid {
                file: self.file.to_string(),
                key: "particles".into(),
                line: None,
                reason: "at least one [[particles]] group is required".into(),
            });
        }
        for (i, g) in c.particles.iter().enumerate() {
            self.check_group(c, i, g)?;
        }
        self.non_negative("output", None, "frame_interval", c.output.frame_interval)?;
        self.non_negative(
            "output",
            None,
            "timeseries_interval",
            c.output.timeseries_interval,
        )?;
        self.non_negative(
            "output",
            None,
            "checkpoint_interval",
            c.output.checkpoint_interval,
        )?;
        self.check_coupled(c)?;
        Ok(())
    }

    /// `[fluid]` / `[coupling]`: the fluid grid must be the particle domain; the coupling step
    /// replaces `fluid.numerics.dt`.
    fn check_coupled(&self, c: &Case) -> Result<(), CaseError> {
        let Some(f) = &c.fluid else {
            if c.coupling.is_some() {
                return Err(CaseError::Invalid {
                    file: self.file.to_string(),
                    key: "coupling".into(),
                    line: self.line_of_table("coupling"),
                    reason: "needs a [fluid] table (a coupled case)".into(),
                });
            }
            return Ok(());
        };
        if f.numerics.dt != 0.0 {
            return Err(self.err(
                "fluid.numerics",
                None,
                "dt",
                "leave it out in a coupled case: the fluid step is coupling.dt_cfd".into(),
            ));
        }
        let mut fv = f.clone();
        fv.numerics.dt = 1.0;
        if let Err(e) = fv.validate() {
            return Err(CaseError::Invalid {
                file: self.file.to_string(),
                key: "fluid".into(),
                line: self.line_of_table("fluid"),
                reason: e.to_string(),
            });
        }
        for a in 0..3 {
            let lo = f.grid.origin[a];
            let hi = lo + f.grid.size[a];
            let tol = 1e-9 * (c.domain.hi[a] - c.domain.lo[a]);
            if (lo - c.domain.lo[a]).abs() > tol || (hi - c.domain.hi[a]).abs() > tol {
                return Err(self.err(
                    "fluid.grid",
                    None,
                    "size",
                    format!(
                        "the fluid grid spans [{lo}, {hi}] on axis {} but the particle domain is                          [{}, {}]; they must coincide",
                        ["x", "y", "z"][a],
                        c.domain.lo[a],
                        c.domain.hi[a]
                    ),
                ));
            }
            let fg = f.physics.gravity[a];
            if (fg - c.domain.gravity[a]).abs() > 1e-12 * (1.0 + fg.abs()) {
                return Err(self.err(
                    "fluid.physics",
                    None,
                    "gravity",
                    format!(
                        "must equal domain.gravity {:?} (buoyancy enters through −V_p∇p)",
                        c.domain.gravity
                    ),
                ));
            }
        }
        if let Some(cp) = &c.coupling {
            if let Err((k, r)) = cp.check() {
                return Err(self.err("coupling", None, &k, r));
            }
        }
        Ok(())
    }

    fn line_of_table(&self, table: &str) -> Option<usize> {
        let head = format!("[{table}]");
        self.text
            .lines()
            .position(|l| l.trim() == head)
            .map(|n| n + 1)
    }

    fn check_group(&self, c: &Case, i: usize, g: &ParticleGroup) -> Result<(), CaseError> {
        let t = "particles";
        let ix = Some(i);
        let forbid = |key: &str, present: bool| -> Result<(), CaseError> {
            if present {
                Err(self.err(
                    t,
                    ix,
                    key,
                    format!("is not used by source = \"{}\"", source_name(g.source)),
                ))
            } else {
                Ok(())
            }
        };
        if let Some(d) = g.density {
            self.positive(t, ix, "density", d)?;
        }
        if let Some(d) = g.diameter {
            self.positive(t, ix, "diameter", d)?;
        }
        self.non_negative(t, ix, "velocity_rms", g.velocity_rms)?;
        if g.state != StateName::Moving
            && (g.velocity_rms > 0.0 || g.velocity.is_some_and(|v| v != [0.0; 3]))
        {
            return Err(self.err(
                t,
                ix,
                "velocity",
                "fixed and held particles never move: give no velocity".into(),
            ));
        }
        match g.source {
            Source::Pack => {
                forbid("positions", g.positions.is_some())?;
                forbid("file", g.file.is_some())?;
                forbid("diameters", g.diameters.is_some())?;
                if g.density.is_none() {
                    return Err(self.err(t, ix, "density", "is required".into()));
                }
                let d = g.diameter.ok_or_else(|| {
                    self.err(
                        t,
                        ix,
                        "diameter",
                        "is required for source = \"pack\"".into(),
                    )
                })?;
                let phi = g.phi.ok_or_else(|| {
                    self.err(t, ix, "phi", "is required for source = \"pack\"".into())
                })?;
                if !(0.02..=0.62).contains(&phi) {
                    return Err(self.err(
                        t,
                        ix,
                        "phi",
                        format!("must be in [0.02, 0.62] (got {phi})"),
                    ));
                }
                if let Some(r) = &g.region {
                    for a in 0..3 {
                        if !(r.hi[a] > r.lo[a]) {
                            return Err(self.err(
                                t,
                                ix,
                                "region",
                                format!("hi must exceed lo on axis {}", ["x", "y", "z"][a]),
                            ));
                        }
                        if r.lo[a] < c.domain.lo[a] - 1e-12 || r.hi[a] > c.domain.hi[a] + 1e-12 {
                            return Err(self.err(
                                t,
                                ix,
                                "region",
                                format!("lies outside the domain on axis {}", ["x", "y", "z"][a]),
                            ));
                        }
                        let axis = ["x", "y", "z"][a];
                        let wrap_error = if !r.periodic.is_some_and(|p| p[a]) {
                            None
                        } else if c.domain.boundary[a] != Boundary::Periodic {
                            Some(format!(
                                "wraps axis {axis} where the domain is not periodic (grains \
                                 would cross its walls)"
                            ))
                        } else if r.hi[a] - r.lo[a] < 2.0 * d {
                            Some(format!(
                                "wraps axis {axis}, which is shorter than two diameters"
                            ))
                        } else {
                            None
                        };
                        if let Some(reason) = wrap_error {
                            return Err(self.err(t, ix, "region.periodic", reason));
                        }
                        if r.hi[a] - r.lo[a] < d && c.domain.boundary[a] != Boundary::Periodic {
                            return Err(self.err(
                                t,
                                ix,
                                "region",
                                format!(
                                    "is thinner than one diameter on axis {}",
                                    ["x", "y", "z"][a]
                                ),
                            ));
                        }
                    }
                }
            }
            Source::List => {
                forbid("phi", g.phi.is_some())?;
                forbid("region", g.region.is_some())?;
                forbid("file", g.file.is_some())?;
                if g.density.is_none() {
                    return Err(self.err(t, ix, "density", "is required".into()));
                }
                let pos = g.positions.as_ref().ok_or_else(|| {
                    self.err(
                        t,
                        ix,
                        "positions",
                        "is required for source = \"list\"".into(),
                    )
                })?;
                let diams: Vec<f64> = match (&g.diameters, g.diameter) {
                    (Some(ds), None) => {
                        if ds.len() != pos.len() {
                            return Err(self.err(
                                t,
                                ix,
                                "diameters",
                                format!("has {} entries but positions has {}", ds.len(), pos.len()),
                            ));
                        }
                        ds.clone()
                    }
                    (None, Some(d)) => vec![d; pos.len()],
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            t,
                            ix,
                            "diameters",
                            "give either `diameter` or `diameters`, not both".into(),
                        ))
                    }
                    (None, None) => {
                        return Err(self.err(
                            t,
                            ix,
                            "diameter",
                            "is required (or `diameters`)".into(),
                        ))
                    }
                };
                for (k, (p, d)) in pos.iter().zip(&diams).enumerate() {
                    if !(*d > 0.0) {
                        return Err(self.err(
                            t,
                            ix,
                            "diameters",
                            format!("entry {k} must be positive (got {d})"),
                        ));
                    }
                    if let Some(a) = outside(c, *p, 0.5 * d) {
                        return Err(self.err(
                            t,
                            ix,
                            "positions",
                            format!("sphere {k} at {:?} lies outside the domain along {} (or crosses its wall)", p, ["x", "y", "z"][a]),
                        ));
                    }
                }
            }
            Source::LammpsData => {
                forbid("phi", g.phi.is_some())?;
                forbid("region", g.region.is_some())?;
                forbid("positions", g.positions.is_some())?;
                if g.file.is_none() {
                    return Err(self.err(
                        t,
                        ix,
                        "file",
                        "is required for source = \"lammps_data\"".into(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Axis along which a sphere (centre p, radius r) is outside the domain or crosses a wall face.
pub fn outside(c: &Case, p: V3, r: f64) -> Option<usize> {
    (0..3).find(|&a| match c.domain.boundary[a] {
        Boundary::Periodic => p[a] < c.domain.lo[a] || p[a] > c.domain.hi[a],
        Boundary::Wall => p[a] - r < c.domain.lo[a] - 1e-12 || p[a] + r > c.domain.hi[a] + 1e-12,
        Boundary::None => p[a] < c.domain.lo[a] || p[a] > c.domain.hi[a],
    })
}

fn source_name(s: Source) -> &'static str {
    match s {
        Source::Pack => "pack",
        Source::List => "list",
        Source::LammpsData => "lammps_data",
    }
}

impl Case {
    /// Output folder: `output.dir`, else `out/<run.name>`.
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&self.run.name))
    }
}

/// The SPEC §1 range of `run.collision_steps` (N_c, Δt ≤ t_0/N_c): the reason when `n` is
/// outside 10–100. One rule for DEM, trial and silo cases.
pub(crate) fn collision_steps_error(n: u32) -> Option<String> {
    (!(10..=100).contains(&n)).then(|| format!("must be in 10–100 (got {n})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[run]
name = "t"
duration = 0.001
dt = "auto"

[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.0072, 0.0072]
boundary = ["periodic", "wall", "wall"]

[contact]
kn = 5000.0

[[particles]]
source = "pack"
density = 2650.0
diameter = 1e-3
phi = 0.3
"#;

    #[test]
    fn good_case_parses_with_defaults() {
        let c = parse_case(GOOD, "good.toml").unwrap();
        assert_eq!(c.run.collision_steps, 20);
        assert_eq!(c.run.dt, TimeStep::Word(AutoWord::Auto));
        assert_eq!(c.contact.gamma_n, 99200.0);
    }

    #[test]
    fn unknown_key_is_rejected_with_file_line_and_key() {
        let bad = GOOD.replace("kn = 5000.0", "kn = 5000.0\nkm = 3.0");
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("km") && e.contains("line"),
            "{e}"
        );
    }

    #[test]
    fn non_positive_stiffness_names_key_and_line() {
        let bad = GOOD.replace("kn = 5000.0", "kn = -5.0");
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains("contact.kn") && e.contains("line 13") && e.contains("positive"),
            "{e}"
        );
    }

    #[test]
    fn phi_outside_allowed_range_is_rejected() {
        let bad = GOOD.replace("phi = 0.3", "phi = 0.7");
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(e.contains("particles[0].phi") && e.contains("0.62"), "{e}");
    }

    #[test]
    fn a_packing_region_wrapped_on_a_walled_axis_is_rejected() {
        let region = "phi = 0.3\nregion = { lo = [0.0, 0.0, 0.0], hi = [0.005, 0.0072, 0.0072], \
                      periodic = [true, false, false] }";
        let ok = GOOD.replace("phi = 0.3", region);
        let c = parse_case(&ok, "ok.toml").unwrap();
        let r = c.particles[0].region.as_ref().unwrap();
        assert_eq!(r.periodic, Some([true, false, false]));
        let bad = ok.replace(
            "periodic = [true, false, false]",
            "periodic = [false, true, false]",
        );
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains("particles[0].region.periodic") && e.contains("axis y"),
            "{e}"
        );
    }

    #[test]
    fn particle_outside_domain_is_rejected() {
        let bad = GOOD.replace(
            "source = \"pack\"\ndensity = 2650.0\ndiameter = 1e-3\nphi = 0.3",
            "source = \"list\"\nstate = \"fixed\"\ndensity = 2650.0\ndiameter = 1e-3\npositions = [[0.005, 0.0001, 0.003]]",
        );
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains("particles[0].positions") && e.contains("outside"),
            "{e}"
        );
    }

    #[test]
    fn collision_steps_out_of_range_is_rejected() {
        let bad = GOOD.replace("dt = \"auto\"", "dt = \"auto\"\ncollision_steps = 5");
        let e = parse_case(&bad, "bad.toml").unwrap_err().to_string();
        assert!(
            e.contains("run.collision_steps") && e.contains("10–100"),
            "{e}"
        );
    }

    #[test]
    fn bad_dt_word_is_a_parse_error() {
        let bad = GOOD.replace("dt = \"auto\"", "dt = \"fast\"");
        assert!(parse_case(&bad, "bad.toml").is_err());
    }
}
