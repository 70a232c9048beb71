//! The gravity-silo case file (SPEC §5, paper Appendix B): a case with a `[silo]` table. The
//! fixed-sphere base, hole and side wall, the seeded fill, the frictional plate and its release,
//! the discharge counter and the jam rule are built from it; every choice is a key with its
//! default. Documented key by key in `docs/case-file.md` ("Silo trials") and `docs/silo.md`.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

use crate::case::{CaseError, ContactSection, OutputSection, RunSection};

/// A whole silo case.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SiloCase {
    pub run: RunSection,
    pub silo: SiloSection,
    pub contact: ContactSection,
    #[serde(default)]
    pub output: OutputSection,
}

/// The silo experiment. Lengths in m, times in s.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SiloSection {
    /// Hole/bead ratio R = D/d (clear hole diameter D = R·d).
    pub r_ratio: f64,
    /// Bead diameter d (SPEC §5: 1 mm).
    #[serde(default = "d_d")]
    pub d: f64,
    /// Bead density (SPEC §5: 2200 kg/m³, Zuriguel's "Set 1").
    #[serde(default = "d_rho")]
    pub rho_s: f64,
    /// Gravity (m/s², along −z).
    #[serde(default = "d_g")]
    pub gravity: f64,
    /// Number of beads filled into the silo.
    pub inventory: usize,
    /// Silo inner diameter D_s = diameter_factor · R · d unless `diameter` is given (SPEC §5:
    /// D_s ≥ 10 R d so that the walls do not set the flow).
    #[serde(default = "d_factor")]
    pub diameter_factor: f64,
    /// Explicit silo inner diameter (m); overrides `diameter_factor` (may break the SPEC's
    /// D_s ≥ 10 R d, which the summary then reports).
    #[serde(default)]
    pub diameter: Option<f64>,
    /// Diameter of the fixed spheres of the base, hole rim and side wall (m); default
    /// [`PAPER_WALL_SPHERE_OVER_D`] · d (0.45 mm for the SPEC's 1 mm beads).
    #[serde(default)]
    pub wall_sphere_diameter: Option<f64>,
    /// Solid fraction of the random insertion (the loose cloud that falls onto the plate).
    #[serde(default = "d_fill_phi")]
    pub fill_fraction: f64,
    /// The plate is removed once the bead rms speed is below this value (m/s) …
    #[serde(default = "d_settle_speed")]
    pub settle_speed: f64,
    /// … but not before this time (s) …
    #[serde(default = "d_settle_min")]
    pub settle_min_time: f64,
    /// … and at the latest at this time (s).
    #[serde(default = "d_settle_max")]
    pub settle_max_time: f64,
    /// Jam rule (SPEC §5): no bead leaves for this long (s) with beads above the hole.
    #[serde(default = "d_quiet")]
    pub quiet_window: f64,
    /// Beads whose centre falls this many d below the base plane are discharged and removed.
    #[serde(default = "d_removal")]
    pub removal_depth: f64,
    /// Longest discharge after the release (s); a trial still flowing then is censored.
    #[serde(default = "d_max_discharge")]
    pub max_discharge_time: f64,
    /// Simulated time between discharge checks and time-series rows (s).
    #[serde(default = "d_check")]
    pub check_interval: f64,
    /// Seed of the fill (ChaCha8); `run.seed` if absent.
    #[serde(default)]
    pub seed: Option<u64>,
}

fn d_d() -> f64 {
    1e-3
}
fn d_rho() -> f64 {
    2200.0
}
fn d_g() -> f64 {
    9.81
}
fn d_factor() -> f64 {
    10.0
}
fn d_fill_phi() -> f64 {
    0.30
}
fn d_settle_speed() -> f64 {
    0.005
}
fn d_settle_min() -> f64 {
    0.05
}
fn d_settle_max() -> f64 {
    0.5
}
fn d_quiet() -> f64 {
    0.5
}
fn d_removal() -> f64 {
    3.0
}
fn d_max_discharge() -> f64 {
    2.0
}
fn d_check() -> f64 {
    1e-3
}

/// SPEC §5: the silo is at least this many hole diameters wide.
pub const SPEC_MIN_DIAMETER_FACTOR: f64 = 10.0;

/// [D] Default fixed-sphere diameter of the silo over the bead diameter. The paper's silo
/// (Appendix B) exists to validate "the fixed particles that construct the orifice", and those
/// are its 0.45 mm lining spheres (Table 1; `trial.lining_diameter`) for its 1 mm grains, so
/// the silo's hole, base and wall are built from the same 0.45 mm spheres by default. The rim's
/// sphere size sets how sharp the hole's edge is: with d_b = d (this code's default until
/// 2026-12-21) the rounded rim let an R = 3 bed pass ≥ 841 and 280 beads before a jam (two
/// seeds), with 0.45 d it jammed after 9 (`docs/silo.md`, "The hole's fixed spheres").
pub const PAPER_WALL_SPHERE_OVER_D: f64 = 0.45;

impl SiloSection {
    /// Clear hole diameter D = R·d (m).
    pub fn hole_diameter(&self) -> f64 {
        self.r_ratio * self.d
    }
    /// Silo inner diameter D_s (m).
    pub fn silo_diameter(&self) -> f64 {
        self.diameter
            .unwrap_or(self.diameter_factor * self.hole_diameter())
    }
    /// Fixed-sphere diameter (m).
    pub fn wall_sphere(&self) -> f64 {
        self.wall_sphere_diameter
            .unwrap_or(PAPER_WALL_SPHERE_OVER_D * self.d)
    }
    /// Does the silo meet SPEC §5's D_s ≥ 10 R d?
    pub fn meets_spec_diameter(&self) -> bool {
        self.silo_diameter() >= SPEC_MIN_DIAMETER_FACTOR * self.hole_diameter() * (1.0 - 1e-12)
    }
}

impl SiloCase {
    pub fn output_dir(&self) -> PathBuf {
        self.output
            .dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&self.run.name))
    }
}

/// Does this case text describe a silo trial (has a `[silo]` table)?
pub fn is_silo(text: &str) -> bool {
    text.lines().any(|l| l.trim() == "[silo]")
}

/// Parse and check a silo case (`file` names it in messages).
pub fn parse_silo(text: &str, file: &str) -> Result<SiloCase, CaseError> {
    let c: SiloCase = toml::from_str(text).map_err(|e| CaseError::Parse {
        file: file.to_string(),
        reason: e
            .to_string()
            .trim_end()
            .replace("TOML parse error", "parse error"),
    })?;
    let bad = |key: &str, reason: String| Err(crate::trial::invalid(file, text, key, reason));
    let s = &c.silo;
    if !(c.run.duration >= 0.0) {
        return bad(
            "run.duration",
            "must be ≥ 0 (0 = settle_max_time + max_discharge_time + quiet_window)".into(),
        );
    }
    if let Some(why) = crate::case::collision_steps_error(c.run.collision_steps) {
        return bad("run.collision_steps", why);
    }
    if let Some((k, why)) = crate::trial::first_not_positive(
        "silo",
        &[
            ("r_ratio", s.r_ratio),
            ("d", s.d),
            ("rho_s", s.rho_s),
            ("diameter_factor", s.diameter_factor),
            ("quiet_window", s.quiet_window),
            ("removal_depth", s.removal_depth),
            ("max_discharge_time", s.max_discharge_time),
            ("check_interval", s.check_interval),
            ("settle_speed", s.settle_speed),
            ("settle_max_time", s.settle_max_time),
        ],
    ) {
        return bad(&k, why);
    }
    if !(s.gravity > 0.0 && s.gravity.is_finite()) {
        return bad(
            "silo.gravity",
            format!(
                "must be positive (the magnitude; it points along −z; got {})",
                s.gravity
            ),
        );
    }
    if s.r_ratio <= 1.0 {
        return bad(
            "silo.r_ratio",
            format!(
                "the hole must be wider than a bead (R > 1; got {})",
                s.r_ratio
            ),
        );
    }
    if s.inventory == 0 {
        return bad("silo.inventory", "must be at least 1 bead".into());
    }
    if let Some(dd) = s.diameter {
        if !(dd > 0.0 && dd.is_finite()) {
            return bad("silo.diameter", format!("must be positive (got {dd})"));
        }
    }
    if let Some(w) = s.wall_sphere_diameter {
        if !(w > 0.0 && w.is_finite()) {
            return bad(
                "silo.wall_sphere_diameter",
                format!("must be positive (got {w})"),
            );
        }
        // a bead passes the widest gap of the base or the wall when d/2 < its inscribed radius
        let w_max = s.d / (2.0 * jamflow_geom::silo::WIDEST_GAP_RADIUS_OVER_DB);
        if w > w_max {
            return bad(
                "silo.wall_sphere_diameter",
                format!(
                    "beads would pass between the wall spheres: d_b must be ≤ {w_max:.4e} m \
                     ({:.3} d; got {w})",
                    w_max / s.d
                ),
            );
        }
        if w < 0.34 * s.d {
            return bad(
                "silo.wall_sphere_diameter",
                format!(
                    "d_b must be ≥ 0.34 d ({:.4e} m; got {w}): the fixed-sphere count grows as \
                     1/d_b² (a 45 mm silo holds ≈ 13 000 spheres of 0.45 mm), smaller spheres \
                     only add cost",
                    0.34 * s.d
                ),
            );
        }
    }
    let dkey = if s.diameter.is_some() {
        "silo.diameter"
    } else {
        "silo.diameter_factor"
    };
    if s.silo_diameter() < s.hole_diameter() + 2.0 * s.wall_sphere() + 2.0 * s.d {
        return bad(
            dkey,
            format!(
                "the silo ({:.4e} m) must be wider than the hole plus a bead and a base sphere on \
                 each side ({:.4e} m)",
                s.silo_diameter(),
                s.hole_diameter() + 2.0 * s.wall_sphere() + 2.0 * s.d
            ),
        );
    }
    if !(0.01..=0.40).contains(&s.fill_fraction) {
        return bad(
            "silo.fill_fraction",
            format!(
                "must be in [0.01, 0.40] (random insertion saturates near 0.38; got {})",
                s.fill_fraction
            ),
        );
    }
    if !(s.settle_min_time >= 0.0) || s.settle_min_time > s.settle_max_time {
        return bad(
            "silo.settle_min_time",
            format!(
                "must be in [0, settle_max_time = {}] (got {})",
                s.settle_max_time, s.settle_min_time
            ),
        );
    }
    if s.check_interval > 0.1 * s.quiet_window {
        return bad(
            "silo.check_interval",
            format!(
                "must be at most a tenth of the quiet window ({} s; got {})",
                0.1 * s.quiet_window,
                s.check_interval
            ),
        );
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "[run]\nname = \"s\"\nduration = 0.0\n\n[silo]\nr_ratio = 4.5\n\
                      inventory = 500\n\n[contact]\n";

    #[test]
    fn silo_case_parses_with_spec_defaults() {
        assert!(is_silo(OK));
        assert!(!crate::is_trial(OK));
        let c = parse_silo(OK, "s.toml").unwrap();
        let s = &c.silo;
        assert_eq!((s.d, s.rho_s, s.gravity), (1e-3, 2200.0, 9.81));
        assert!((s.hole_diameter() - 4.5e-3).abs() < 1e-15);
        assert!((s.silo_diameter() - 45e-3).abs() < 1e-15);
        assert!(s.meets_spec_diameter());
        // [D] the paper's 0.45 mm orifice-lining spheres for the 1 mm beads
        assert!((s.wall_sphere() - 0.45e-3).abs() < 1e-18);
        assert_eq!(s.quiet_window, 0.5);
        assert_eq!(c.contact.mu, 0.4);
    }

    fn err(text: &str) -> String {
        parse_silo(text, "bad.toml").unwrap_err().to_string()
    }

    #[test]
    fn silo_case_errors_name_file_key_and_reason() {
        let e = err(&OK.replace("[silo]\n", "[silo]\ncolour = 1\n"));
        assert!(e.contains("bad.toml") && e.contains("colour"), "{e}");
        let e = err(&OK.replace("r_ratio = 4.5", "r_ratio = 0.8"));
        assert!(
            e.contains("bad.toml") && e.contains("silo.r_ratio") && e.contains("R > 1"),
            "{e}"
        );
        let e = err(&OK.replace("inventory = 500", "inventory = 0"));
        assert!(e.contains("silo.inventory") && e.contains("line 7"), "{e}");
        let e = err(&OK.replace("inventory = 500", "inventory = 500\ndiameter = 0.005"));
        assert!(e.contains("silo.diameter") && e.contains("wider"), "{e}");
        let e = err(&OK.replace("inventory = 500", "inventory = 500\nfill_fraction = 0.6"));
        assert!(e.contains("silo.fill_fraction"), "{e}");
        let e = err(&OK.replace("inventory = 500", "inventory = 500\nquiet_window = -1"));
        assert!(
            e.contains("silo.quiet_window") && e.contains("positive"),
            "{e}"
        );
        let e = err(&OK.replace("inventory = 500\n", ""));
        assert!(e.contains("inventory"), "{e}");
        let e = err(&OK.replace(
            "inventory = 500",
            "inventory = 500\nwall_sphere_diameter = 1e-4",
        ));
        assert!(e.contains("silo.wall_sphere_diameter"), "{e}");
        // spheres over 3.097 d leave gaps a bead falls through
        let e = err(&OK.replace(
            "inventory = 500",
            "inventory = 500\nwall_sphere_diameter = 3.1e-3",
        ));
        assert!(
            e.contains("silo.wall_sphere_diameter") && e.contains("pass between"),
            "{e}"
        );
        assert!(parse_silo(
            &OK.replace(
                "inventory = 500",
                "inventory = 500\nwall_sphere_diameter = 3.0e-3"
            ),
            "s.toml"
        )
        .is_ok());
    }

    #[test]
    fn explicit_narrow_diameter_is_reported_as_below_spec() {
        let c = parse_silo(
            &OK.replace("inventory = 500", "inventory = 500\ndiameter = 0.02"),
            "s.toml",
        )
        .unwrap();
        assert!(!c.silo.meets_spec_diameter());
    }
}
