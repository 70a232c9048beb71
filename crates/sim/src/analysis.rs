//! Study analysis: the aggregates over seeds of a sweep folder (SPEC §4 "Aggregates over seeds",
//! §5 silo), for `jamflow validate study` and the report.
//!
//! [`analyse`] reads `DIR/sweep.json` and `DIR/results.csv` (finished or partial; columns are
//! looked up by name, so tables with fewer or more summary columns work) and, where present,
//! each jammed trial's `trials/<stem>/contact_stress.csv`. [`write_tables`] writes the result as
//! CSV tables and `analysis.json`. Definitions are in `docs/sweeps.md` ("Study statistics"):
//!
//! * **Point** = one combination of axis values (all its seeds). n trials, failed (status
//!   `failed`: unstable run, left out of everything else), jammed; P_jam with the 95 % Wilson
//!   interval over the completed trials; N_p: the right-censored geometric MLE Σ N_p / n_jammed
//!   and the naive jammed-only mean ± sd ([`jamflow_study::censored`]); dn/dt mean ± sd over
//!   completed trials with a rate; T*_jam and T_jam over jammed trials; arch A over jammed trials
//!   with a fit; jam-type counts.
//! * **Group** = the points that share every axis value except φ0's (per R and/or U_b): the
//!   data zone boundaries φ_threshold, φ_critical with brackets ([`jamflow_study::zones`]), the
//!   Firth logistic fit of P_jam(φ0) and its φ0 at P = 0.05 / 0.95 ([`jamflow_study::logistic`]),
//!   and **dn/dt_max** = mean ± sd of dn/dt over the completed trials of the group at
//!   φ0 ≥ φ_threshold (data), or at the largest tested φ0 when φ_threshold is undecided-below
//!   (the first point already jams) or absent.
//! * **ln⟨N_p⟩ vs R**, per series of points sharing every axis but R's: line fit of ln of the
//!   censored mean against R; points without a jam (no estimate) or with ⟨N_p⟩ = 0 are skipped
//!   and listed.
//! * **dn/dt_max vs X(R)** = R(R−1)^{5/2}/D_o (D_o = R·d of the trials) through the origin, per
//!   series of groups sharing every axis but R's; **dn/dt_max vs U_b** likewise over U_b.
//! * **A vs U_b** per series of points sharing every axis but U_b's: mean ± sd of A per U_b,
//!   Spearman ρ of the per-velocity means over the velocities with ≥ 5 jammed trials with an arch
//!   fit (V34), and over all velocities with a mean.
//! * **σ_con(x)** per point: mean ± sd over its jammed trials' `contact_stress.csv` (trials whose
//!   x stations differ from the first one's are left out and counted).
//! * **Silo** (a study whose `silo_diameter_m` column is non-empty): per group of points sharing
//!   every axis but R's, the bracket of the critical ratio (largest tested R where every seed
//!   jams, smallest where none does) and the Firth logistic fit of P_jam(R) with R at P = 0.5.
//!
//! Axis roles are read from the data, not from axis names: an axis *drives* R (or φ0, U_b) when
//! two points that differ only in that axis have different resolved `trial_r_ratio` (`trial_phi0`,
//! `trial_ub_m_s`).

pub mod synthetic;
pub mod tables;
pub mod validate;

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use jamflow_study::stats::Z95;
use jamflow_study::{
    censored_mean, fit_logistic, jam_bracket_decreasing, line_fit, line_fit_through_origin,
    mean_sd, spearman, wilson_interval, BinomialPoint, Boundary, CensoredMean, LineFit,
    LogisticFit, LogisticMethod, MeanSd, Proportion, XAtP, Zones,
};
use serde::Serialize;

pub use tables::write_tables;

use crate::sweep::table::{read_results, Manifest};

/// Fewest jammed trials with an arch fit for a velocity to count in V34's Spearman ρ.
pub const ARCH_MIN_JAMS: usize = 5;

/// What a study varies (from the resolved trial values) and whether it is a silo study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct StudyKind {
    pub varies_r: bool,
    pub varies_phi0: bool,
    pub varies_ub: bool,
    pub silo: bool,
}

/// Which resolved quantities an axis drives.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AxisRole {
    pub name: String,
    pub drives_r: bool,
    pub drives_phi0: bool,
    pub drives_ub: bool,
}

/// Jam-type counts over jammed trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct JamTypes {
    pub dome: usize,
    pub sequential: usize,
    /// Jammed without a recorded type.
    pub unknown: usize,
}

/// One point of the axes (all its seeds).
#[derive(Debug, Clone, Serialize)]
pub struct PointStats {
    /// `phi0=0.2;r_ratio=2.4` (axis order).
    pub label: String,
    pub axes: BTreeMap<String, String>,
    /// Resolved trial values (from the `trial_*` columns; None when absent).
    pub r_ratio: Option<f64>,
    pub phi0: Option<f64>,
    pub ub_m_s: Option<f64>,
    pub d_m: Option<f64>,
    pub silo_diameter_m: Option<f64>,
    pub silo_inventory: Option<f64>,
    /// Trials of the point in the manifest, recorded, with status failed, completed, jammed.
    pub n_expected: usize,
    pub n_trials: usize,
    pub n_failed: usize,
    pub n_completed: usize,
    pub n_jammed: usize,
    /// P_jam over the completed trials with the 95 % Wilson interval.
    pub p_jam: Option<Proportion>,
    /// N_p: censored geometric MLE of the mean, with the jammed-only mean ± sd inside.
    pub n_p: CensoredMean,
    /// Net discharged count at the end of the trial (completed trials).
    pub discharged: Option<MeanSd>,
    /// dn/dt (1/s), completed trials with a rate.
    pub rate_per_s: Option<MeanSd>,
    /// T*_jam and T_jam (s), jammed trials.
    pub t_star_jam: Option<MeanSd>,
    pub t_jam_s: Option<MeanSd>,
    /// Arch curvature A (1/m), jammed trials with a fit.
    pub arch_a_per_m: Option<MeanSd>,
    pub jam_types: JamTypes,
    /// Index into [`StudyAnalysis::groups`].
    pub group: usize,
}

/// dn/dt_max of a group (module doc).
#[derive(Debug, Clone, Serialize)]
pub struct RateMax {
    /// The tested φ0 whose trials were used.
    pub phi0_used: Vec<f64>,
    /// "phi0 >= phi_threshold (data)" or "largest tested phi0 (phi_threshold undecided)".
    pub rule: String,
    pub rate_per_s: MeanSd,
}

/// The points sharing every axis value but φ0's.
#[derive(Debug, Clone, Serialize)]
pub struct GroupStats {
    /// The other axes' values (`r_ratio=2.4`), or `all` for a study whose only axis is φ0.
    pub label: String,
    pub axes: BTreeMap<String, String>,
    /// Resolved values common to the group's points (None if absent or not common).
    pub r_ratio: Option<f64>,
    pub ub_m_s: Option<f64>,
    pub d_m: Option<f64>,
    /// Point indices, sorted by φ0.
    pub points: Vec<usize>,
    pub phi0: Vec<f64>,
    /// φ_threshold / φ_critical from the data.
    pub zones: Zones,
    /// Firth logistic fit of P_jam(φ0); None with `logistic_error` when it cannot be fitted.
    pub logistic: Option<LogisticFit>,
    pub logistic_error: Option<String>,
    /// φ0 where the fitted P_jam = 0.05 and 0.95 ([`fit_x_at`]: none where the fitted curve is
    /// flat or falls, or puts them outside 0 … 0.74 or with an interval wider than that).
    pub fit_phi_threshold: Option<XAtP>,
    pub fit_phi_critical: Option<XAtP>,
    pub rate_max: Option<RateMax>,
}

/// A point of ln⟨N_p⟩ vs R.
#[derive(Debug, Clone, Serialize)]
pub struct NpPoint {
    pub point: usize,
    pub r_ratio: f64,
    /// Censored mean and its 95 % interval.
    pub mean: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    pub ln_mean: Option<f64>,
    pub n_jammed: usize,
    /// Used in the fit; otherwise `skip_reason`.
    pub included: bool,
    pub skip_reason: Option<String>,
}

/// ln⟨N_p⟩ against R for the points sharing every axis but R's (one φ0, one U_b, …).
#[derive(Debug, Clone, Serialize)]
pub struct NpSeries {
    pub label: String,
    pub phi0: Option<f64>,
    pub ub_m_s: Option<f64>,
    pub points: Vec<NpPoint>,
    /// ln⟨N_p⟩ = slope·R + intercept over the included points (≥ 2).
    pub fit: Option<LineFit>,
    pub fit_error: Option<String>,
}

/// A line through the origin over a series.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesFit {
    pub label: String,
    /// Group indices, in x order.
    pub groups: Vec<usize>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub fit_through_origin: Option<LineFit>,
    /// Spearman ρ of (R or U_b, y).
    pub spearman: Option<f64>,
}

/// dn/dt_max per group and the fits over R (through X(R)) and over U_b.
#[derive(Debug, Clone, Serialize)]
pub struct RateMaxAnalysis {
    /// X(R) = R(R−1)^{5/2}/D_o (1/m) per group (None without R).
    pub x_r_per_m: Vec<Option<f64>>,
    /// Series over R: y = dn/dt_max, x = X(R).
    pub vs_x: Vec<SeriesFit>,
    /// Series over U_b: y = dn/dt_max, x = U_b.
    pub vs_ub: Vec<SeriesFit>,
}

/// A at one velocity.
#[derive(Debug, Clone, Serialize)]
pub struct ArchPoint {
    pub point: usize,
    pub ub_m_s: f64,
    pub n_jammed: usize,
    pub a_per_m: Option<MeanSd>,
}

/// A vs U_b for points sharing every axis but U_b's.
#[derive(Debug, Clone, Serialize)]
pub struct ArchSeries {
    pub label: String,
    pub phi0: Option<f64>,
    pub r_ratio: Option<f64>,
    pub points: Vec<ArchPoint>,
    /// ρ of the per-velocity means over velocities with ≥ [`ARCH_MIN_JAMS`] arch fits.
    pub spearman_qualified: Option<f64>,
    pub n_qualified: usize,
    /// ρ over every velocity with a mean.
    pub spearman_all: Option<f64>,
}

/// σ_con(x) and the axial contact force averaged over a point's jammed trials.
#[derive(Debug, Clone, Serialize)]
pub struct StressProfile {
    pub point: usize,
    pub n_trials: usize,
    /// Jammed trials without a readable `contact_stress.csv`, or with other x stations.
    pub n_left_out: usize,
    pub x_m: Vec<f64>,
    pub sigma_mean_pa: Vec<f64>,
    pub sigma_sd_pa: Vec<Option<f64>>,
    pub axial_mean_n: Vec<f64>,
    pub axial_sd_n: Vec<Option<f64>>,
}

/// The silo's critical ratio for points sharing every axis but R's.
#[derive(Debug, Clone, Serialize)]
pub struct SiloGroup {
    pub label: String,
    /// Point indices sorted by R.
    pub points: Vec<usize>,
    pub r_ratio: Vec<f64>,
    /// Largest tested R with every seed jamming (at and below it).
    pub r_all_jam: Boundary,
    /// Smallest tested R with no seed jamming (at and above it).
    pub r_none_jam: Boundary,
    pub logistic: Option<LogisticFit>,
    pub logistic_error: Option<String>,
    /// R at the fitted P_jam = 0.5 ([`fit_x_at`]: the fitted P_jam falls with R, R > 1).
    pub r_half: Option<XAtP>,
}

/// Everything [`analyse`] finds in a sweep folder.
#[derive(Debug, Clone, Serialize)]
pub struct StudyAnalysis {
    pub dir: String,
    pub study: String,
    pub study_id: String,
    pub axes: Vec<String>,
    pub axis_roles: Vec<AxisRole>,
    pub kind: StudyKind,
    /// Trials in the manifest and rows of `results.csv`.
    pub trials_expected: usize,
    pub trials_recorded: usize,
    pub points: Vec<PointStats>,
    pub groups: Vec<GroupStats>,
    pub np_vs_r: Vec<NpSeries>,
    pub rate_max: RateMaxAnalysis,
    pub arch: Vec<ArchSeries>,
    pub stress: Vec<StressProfile>,
    pub silo: Vec<SiloGroup>,
    /// Things the reader should know (columns missing, trials left out, …).
    pub notes: Vec<String>,
}

/// One row of results.csv, parsed.
#[derive(Debug, Clone)]
struct Row {
    point: Vec<String>,
    stem: Option<String>,
    failed: bool,
    jammed: bool,
    n_p: Option<f64>,
    discharged: Option<f64>,
    rate: Option<f64>,
    t_star: Option<f64>,
    t_jam: Option<f64>,
    arch_a: Option<f64>,
    jam_type: Option<String>,
    r: Option<f64>,
    phi0: Option<f64>,
    ub: Option<f64>,
    d: Option<f64>,
    silo_d: Option<f64>,
    silo_inv: Option<f64>,
}

fn num(s: Option<&String>) -> Option<f64> {
    s.and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

/// X(R) = R(R−1)^{5/2}/D_o (V30).
pub fn x_of_r(r: f64, d_orifice: f64) -> f64 {
    r * (r - 1.0).max(0.0).powf(2.5) / d_orifice
}

fn first_common(vals: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<Option<f64>> = vals.collect();
    let first = (*v.first()?)?;
    v.iter()
        .all(|x| x.is_some_and(|x| (x - first).abs() <= 1e-9 * first.abs().max(1e-12)))
        .then_some(first)
}

fn label_of(
    axes: &[String],
    point: &[String],
    skip: &[usize],
) -> (String, BTreeMap<String, String>) {
    let mut m = BTreeMap::new();
    let mut parts = Vec::new();
    for (i, (a, v)) in axes.iter().zip(point).enumerate() {
        if !skip.contains(&i) {
            parts.push(format!("{a}={v}"));
            m.insert(a.clone(), v.clone());
        }
    }
    let l = if parts.is_empty() {
        "all".to_string()
    } else {
        parts.join(";")
    };
    (l, m)
}

/// Partition point indices by their axis values outside `skip` (first-seen order).
fn partition(points: &[Vec<String>], skip: &[usize]) -> Vec<Vec<usize>> {
    let mut order: Vec<Vec<String>> = Vec::new();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let k: Vec<String> = p
            .iter()
            .enumerate()
            .filter(|(j, _)| !skip.contains(j))
            .map(|(_, v)| v.clone())
            .collect();
        match order.iter().position(|o| *o == k) {
            Some(g) => out[g].push(i),
            None => {
                order.push(k);
                out.push(vec![i]);
            }
        }
    }
    out
}

/// Does axis `a` drive the quantity `q` (two points differing only in `a` differ in `q`)?
fn drives(points: &[Vec<String>], q: &[Option<f64>], a: usize) -> bool {
    partition(points, &[a]).iter().any(|g| {
        let vals: Vec<f64> = g.iter().filter_map(|&i| q[i]).collect();
        vals.iter()
            .any(|v| (v - vals[0]).abs() > 1e-9 * vals[0].abs().max(1e-12))
    })
}

fn varies(q: &[Option<f64>]) -> bool {
    let v: Vec<f64> = q.iter().flatten().copied().collect();
    v.iter()
        .any(|x| (x - v[0]).abs() > 1e-9 * v[0].abs().max(1e-12))
}

/// Firth fit of P_jam(x), or why there is none. Data with no jam at all, or with every trial
/// jammed, do not identify the curve (Firth's estimate is then set by the penalty alone), so no
/// fit is reported for them.
fn logistic_of(bp: &[BinomialPoint], x_name: &str) -> (Option<LogisticFit>, Option<String>) {
    let (k, n): (u64, u64) = bp.iter().fold((0, 0), |a, p| (a.0 + p.k, a.1 + p.n));
    if n > 0 && k == 0 {
        return (
            None,
            Some(format!(
                "no jam at any tested {x_name}: the logistic curve is not identified"
            )),
        );
    }
    if n > 0 && k == n {
        return (
            None,
            Some(format!(
                "every trial jammed at every tested {x_name}: the logistic curve is not identified"
            )),
        );
    }
    match fit_logistic(
        &bp.iter().map(|p| p.x).collect::<Vec<_>>(),
        &bp.iter().map(|p| p.k).collect::<Vec<_>>(),
        &bp.iter().map(|p| p.n).collect::<Vec<_>>(),
        LogisticMethod::Firth,
    ) {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e.to_string())),
    }
}

/// Solid fractions a fitted φ_threshold / φ_critical may take: no packing of spheres holds more
/// than the densest, π/(3√2) ≈ 0.7405.
pub const PHI0_ADMISSIBLE: (f64, f64) =
    (0.0, std::f64::consts::PI / (3.0 * std::f64::consts::SQRT_2));

/// Orifice ratios a fitted silo R at P_jam = 0.5 may take: a hole wider than a bead.
pub const R_ADMISSIBLE: (f64, f64) = (1.0, f64::INFINITY);

/// The x where the fitted curve `f` has probability `p`, when that says something: the curve
/// runs the expected way (`rising`: P grows with x, as P_jam with φ0; else it falls, as P_jam
/// with R in the silo), x lies in `admissible` and its 95 % interval is narrower than that range.
/// A flat fit (P_jam the same at every tested point) has β1 ≈ 0 and puts x_p anywhere, e.g.
/// φ0 = −5e14 ± 2e30: that is no estimate of a boundary, so none is given.
pub fn fit_x_at(f: &LogisticFit, p: f64, rising: bool, admissible: (f64, f64)) -> Option<XAtP> {
    let expected_sign = if rising { f.beta1 > 0.0 } else { f.beta1 < 0.0 };
    if !expected_sign {
        return None;
    }
    let x = f.x_at(p)?;
    let (lo, hi) = admissible;
    let ok = x.x >= lo && x.x <= hi && x.se.is_finite() && (x.hi - x.lo) < hi - lo;
    ok.then_some(x)
}

fn read_stress(path: &Path) -> Result<Vec<[f64; 3]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let h: Vec<String> = r
        .headers()
        .with_context(|| format!("{}: no header", path.display()))?
        .iter()
        .map(String::from)
        .collect();
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .ok_or_else(|| anyhow!("{}: no column {name}", path.display()))
    };
    let (cx, cs, ca) = (
        col("x_m")?,
        col("sigma_con_xx_pa")?,
        col("axial_contact_force_n")?,
    );
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.with_context(|| format!("{}: malformed row", path.display()))?;
        let g = |c: usize| -> Result<f64> {
            rec.get(c)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .ok_or_else(|| anyhow!("{}: not a number in column {c}", path.display()))
        };
        out.push([g(cx)?, g(cs)?, g(ca)?]);
    }
    Ok(out)
}

/// Analyse the sweep folder `dir` (module doc).
pub fn analyse(dir: &Path) -> Result<StudyAnalysis> {
    let m = Manifest::read(dir)?.ok_or_else(|| {
        anyhow!(
            "{}: not a sweep folder (no sweep.json)",
            dir.join("sweep.json").display()
        )
    })?;
    let rp = dir.join("results.csv");
    let text = std::fs::read_to_string(&rp).with_context(|| {
        format!(
            "cannot read {} (run or resume the sweep first)",
            rp.display()
        )
    })?;
    let (header, table) = read_results(&text).with_context(|| format!("{}", rp.display()))?;
    for a in &m.axes {
        if !header.contains(a) {
            bail!("{}: no column for the axis {a}", rp.display());
        }
    }
    let idx: BTreeMap<&str, usize> = header
        .iter()
        .enumerate()
        .map(|(i, h)| (h.as_str(), i))
        .collect();
    let mut notes = Vec::new();
    for c in ["status", "jammed", "n_p", "trial_phi0"] {
        if !idx.contains_key(c) {
            notes.push(format!("results.csv has no column {c}"));
        }
    }
    let stems: BTreeMap<&str, (&str, &Vec<String>)> = m
        .trials
        .iter()
        .map(|t| (t.key.as_str(), (t.stem.as_str(), &t.point)))
        .collect();
    // rows in manifest order
    let mut rows: Vec<Row> = Vec::new();
    let mut unknown = 0usize;
    let order: Vec<&str> = m.trials.iter().map(|t| t.key.as_str()).collect();
    let mut keys: Vec<&String> = table.keys().collect();
    keys.sort_by_key(|k| order.iter().position(|o| o == k).unwrap_or(usize::MAX));
    for key in keys {
        let cells = &table[key];
        let get = |c: &str| idx.get(c).and_then(|&i| cells.get(i));
        let point: Vec<String> = m
            .axes
            .iter()
            .map(|a| get(a).cloned().unwrap_or_default())
            .collect();
        let stem = stems.get(key.as_str()).map(|s| s.0.to_string());
        if stem.is_none() {
            unknown += 1;
        }
        let status = get("status").map(String::as_str).unwrap_or("");
        rows.push(Row {
            point,
            stem,
            failed: status == "failed",
            jammed: get("jammed").map(String::as_str) == Some("true"),
            n_p: num(get("n_p")),
            discharged: num(get("discharged")),
            rate: num(get("discharge_rate_per_s")),
            t_star: num(get("t_star_jam")),
            t_jam: num(get("t_jam_s")),
            arch_a: num(get("arch_a_per_m")),
            jam_type: get("jam_type").filter(|s| !s.is_empty()).cloned(),
            r: num(get("trial_r_ratio")),
            phi0: num(get("trial_phi0")),
            ub: num(get("trial_ub_m_s")),
            d: num(get("trial_d_m")),
            silo_d: num(get("silo_diameter_m")),
            silo_inv: num(get("silo_inventory")),
        });
    }
    if unknown > 0 {
        notes.push(format!(
            "{unknown} rows of results.csv are not trials of the manifest (analysed anyway)"
        ));
    }
    // points (first-seen order)
    let mut pvals: Vec<Vec<String>> = Vec::new();
    let mut prow: Vec<Vec<usize>> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        match pvals.iter().position(|p| *p == r.point) {
            Some(k) => prow[k].push(i),
            None => {
                pvals.push(r.point.clone());
                prow.push(vec![i]);
            }
        }
    }
    let common = |ix: &[usize], f: &dyn Fn(&Row) -> Option<f64>| {
        first_common(ix.iter().map(|&i| f(&rows[i])))
    };
    let pr: Vec<Option<f64>> = prow.iter().map(|ix| common(ix, &|r| r.r)).collect();
    let pphi: Vec<Option<f64>> = prow
        .iter()
        .zip(&pvals)
        .map(|(ix, pv)| {
            common(ix, &|r| r.phi0).or_else(|| {
                // fall back on an axis named phi0
                m.axes
                    .iter()
                    .position(|a| a == "phi0" || a == "trial.phi0")
                    .and_then(|k| pv[k].parse().ok())
            })
        })
        .collect();
    let pub_: Vec<Option<f64>> = prow.iter().map(|ix| common(ix, &|r| r.ub)).collect();
    let roles: Vec<AxisRole> = m
        .axes
        .iter()
        .enumerate()
        .map(|(a, name)| AxisRole {
            name: name.clone(),
            drives_r: drives(&pvals, &pr, a),
            drives_phi0: drives(&pvals, &pphi, a),
            drives_ub: drives(&pvals, &pub_, a),
        })
        .collect();
    let silo = rows.iter().any(|r| r.silo_d.is_some());
    // A partial sweep (a resumed or still running one) may have rows at one R or one U_b only;
    // the manifest's axes still say what the study varies. An orifice study's axes name trial
    // keys (`r_ratio`, `d`, `ub`, with or without `trial.`); a silo study's `r_ratio` is the
    // silo's and is told apart by the silo columns of its rows.
    let axis_varies = |names: &[&str]| {
        m.axes.iter().enumerate().any(|(k, a)| {
            let a = a.strip_prefix("trial.").unwrap_or(a);
            names.contains(&a)
                && m.trials
                    .iter()
                    .filter_map(|t| t.point.get(k))
                    .collect::<std::collections::BTreeSet<_>>()
                    .len()
                    > 1
        })
    };
    let kind = StudyKind {
        varies_r: varies(&pr) || (!silo && axis_varies(&["r_ratio", "d"])),
        varies_phi0: varies(&pphi),
        varies_ub: varies(&pub_) || (!silo && axis_varies(&["ub"])),
        silo,
    };
    let phi_axes: Vec<usize> = (0..roles.len()).filter(|&a| roles[a].drives_phi0).collect();
    let r_axes: Vec<usize> = (0..roles.len()).filter(|&a| roles[a].drives_r).collect();
    let ub_axes: Vec<usize> = (0..roles.len()).filter(|&a| roles[a].drives_ub).collect();
    let expected: BTreeMap<&Vec<String>, usize> =
        stems.values().fold(BTreeMap::new(), |mut acc, (_, p)| {
            *acc.entry(*p).or_insert(0) += 1;
            acc
        });

    // groups (all axes but φ0's)
    let gparts = partition(&pvals, &phi_axes);
    let mut group_of = vec![0usize; pvals.len()];
    for (g, ps) in gparts.iter().enumerate() {
        for &p in ps {
            group_of[p] = g;
        }
    }

    let mut points = Vec::new();
    for (k, ix) in prow.iter().enumerate() {
        let rs: Vec<&Row> = ix.iter().map(|&i| &rows[i]).collect();
        let done: Vec<&Row> = rs.iter().copied().filter(|r| !r.failed).collect();
        let jam: Vec<&Row> = done.iter().copied().filter(|r| r.jammed).collect();
        let (label, axes) = label_of(&m.axes, &pvals[k], &[]);
        let ms = |v: Vec<f64>| mean_sd(&v);
        let mut jt = JamTypes::default();
        for r in &jam {
            match r
                .jam_type
                .as_deref()
                .map(str::to_ascii_lowercase)
                .as_deref()
            {
                Some("dome") => jt.dome += 1,
                Some("sequential") => jt.sequential += 1,
                _ => jt.unknown += 1,
            }
        }
        points.push(PointStats {
            label,
            axes,
            r_ratio: pr[k],
            phi0: pphi[k],
            ub_m_s: pub_[k],
            d_m: common(ix, &|r| r.d),
            silo_diameter_m: common(ix, &|r| r.silo_d),
            silo_inventory: common(ix, &|r| r.silo_inv),
            n_expected: expected.get(&pvals[k]).copied().unwrap_or(0),
            n_trials: rs.len(),
            n_failed: rs.len() - done.len(),
            n_completed: done.len(),
            n_jammed: jam.len(),
            p_jam: wilson_interval(jam.len() as u64, done.len() as u64, Z95),
            n_p: censored_mean(
                &done
                    .iter()
                    .filter_map(|r| r.n_p.map(|n| (n, r.jammed)))
                    .collect::<Vec<_>>(),
            ),
            discharged: ms(done.iter().filter_map(|r| r.discharged).collect()),
            rate_per_s: ms(done.iter().filter_map(|r| r.rate).collect()),
            t_star_jam: ms(jam.iter().filter_map(|r| r.t_star).collect()),
            t_jam_s: ms(jam.iter().filter_map(|r| r.t_jam).collect()),
            arch_a_per_m: ms(jam.iter().filter_map(|r| r.arch_a).collect()),
            jam_types: jt,
            group: group_of[k],
        });
    }

    let mut groups = Vec::new();
    for ps in &gparts {
        let mut ps = ps.clone();
        ps.sort_by(|&a, &b| {
            points[a]
                .phi0
                .unwrap_or(f64::NAN)
                .total_cmp(&points[b].phi0.unwrap_or(f64::NAN))
        });
        let (label, axes) = label_of(&m.axes, &pvals[ps[0]], &phi_axes);
        let bp: Vec<BinomialPoint> = ps
            .iter()
            .filter_map(|&p| {
                let pt = &points[p];
                pt.phi0.map(|x| BinomialPoint {
                    x,
                    k: pt.n_jammed as u64,
                    n: pt.n_completed as u64,
                })
            })
            .collect();
        let zones = jamflow_study::zone_boundaries(&bp);
        let (logistic, logistic_error) = logistic_of(&bp, "phi0");
        // dn/dt_max
        let used: Vec<usize> = match zones.threshold.value {
            Some(th) => ps
                .iter()
                .copied()
                .filter(|&p| points[p].phi0.is_some_and(|x| x >= th - 1e-12))
                .collect(),
            None => ps.last().copied().into_iter().collect(),
        };
        let rule = if zones.threshold.value.is_some() {
            "phi0 >= phi_threshold (data)"
        } else {
            "largest tested phi0 (phi_threshold undecided)"
        };
        let rates: Vec<f64> = used
            .iter()
            .flat_map(|&p| prow[p].iter())
            .filter(|&&i| !rows[i].failed)
            .filter_map(|&i| rows[i].rate)
            .collect();
        let rate_max = mean_sd(&rates).map(|s| RateMax {
            phi0_used: used.iter().filter_map(|&p| points[p].phi0).collect(),
            rule: rule.into(),
            rate_per_s: s,
        });
        groups.push(GroupStats {
            label,
            axes,
            r_ratio: first_common(ps.iter().map(|&p| points[p].r_ratio)),
            ub_m_s: first_common(ps.iter().map(|&p| points[p].ub_m_s)),
            d_m: first_common(ps.iter().map(|&p| points[p].d_m)),
            phi0: ps.iter().filter_map(|&p| points[p].phi0).collect(),
            points: ps,
            fit_phi_threshold: logistic.and_then(|f| fit_x_at(&f, 0.05, true, PHI0_ADMISSIBLE)),
            fit_phi_critical: logistic.and_then(|f| fit_x_at(&f, 0.95, true, PHI0_ADMISSIBLE)),
            zones,
            logistic,
            logistic_error,
            rate_max,
        });
    }

    // ln⟨N_p⟩ vs R
    let mut np_vs_r = Vec::new();
    if kind.varies_r {
        for ps in partition(&pvals, &r_axes) {
            let mut ps: Vec<usize> = ps.into_iter().filter(|&p| pr[p].is_some()).collect();
            ps.sort_by(|&a, &b| pr[a].unwrap().total_cmp(&pr[b].unwrap()));
            if ps.len() < 2 {
                continue;
            }
            let (label, _) = label_of(&m.axes, &pvals[ps[0]], &r_axes);
            let mut pts = Vec::new();
            for &p in &ps {
                let c = &points[p].n_p;
                let (included, why) = match c.mean {
                    None => (false, Some("no jam: only a lower bound on N_p".to_string())),
                    Some(v) if v <= 0.0 => (false, Some("<N_p> = 0: ln undefined".to_string())),
                    Some(_) => (true, None),
                };
                pts.push(NpPoint {
                    point: p,
                    r_ratio: pr[p].unwrap(),
                    mean: c.mean,
                    lo: c.lo,
                    hi: c.hi,
                    ln_mean: c.mean.filter(|v| *v > 0.0).map(f64::ln),
                    n_jammed: c.n_jammed,
                    included,
                    skip_reason: why,
                });
            }
            let (xs, ys): (Vec<f64>, Vec<f64>) = pts
                .iter()
                .filter(|q| q.included)
                .map(|q| (q.r_ratio, q.ln_mean.unwrap()))
                .unzip();
            let fit = line_fit(&xs, &ys);
            let fit_error = fit
                .is_none()
                .then(|| format!("{} R values with a jam (a line needs 2 distinct)", xs.len()));
            np_vs_r.push(NpSeries {
                label,
                phi0: first_common(ps.iter().map(|&p| pphi[p])),
                ub_m_s: first_common(ps.iter().map(|&p| pub_[p])),
                points: pts,
                fit,
                fit_error,
            });
        }
    }

    // dn/dt_max vs X(R), vs U_b
    let x_r_per_m: Vec<Option<f64>> = groups
        .iter()
        .map(|g| {
            g.r_ratio.map(|r| {
                let d_o = g
                    .d_m
                    .map(|d| r * d)
                    .unwrap_or(jamflow_study::geometry::D_ORIFICE);
                x_of_r(r, d_o)
            })
        })
        .collect();
    let gvals: Vec<Vec<String>> = groups.iter().map(|g| pvals[g.points[0]].clone()).collect();
    let series = |skip: &[usize],
                  xq: &dyn Fn(usize) -> Option<f64>,
                  order: &dyn Fn(usize) -> Option<f64>| {
        let mut out = Vec::new();
        for gs in partition(&gvals, skip) {
            let mut gs: Vec<usize> = gs
                .into_iter()
                .filter(|&g| xq(g).is_some() && groups[g].rate_max.is_some())
                .collect();
            gs.sort_by(|&a, &b| order(a).unwrap_or(0.0).total_cmp(&order(b).unwrap_or(0.0)));
            if gs.len() < 2 {
                continue;
            }
            let x: Vec<f64> = gs.iter().map(|&g| xq(g).unwrap()).collect();
            let o: Vec<f64> = gs.iter().map(|&g| order(g).unwrap_or(0.0)).collect();
            let y: Vec<f64> = gs
                .iter()
                .map(|&g| groups[g].rate_max.as_ref().unwrap().rate_per_s.mean)
                .collect();
            let (label, _) = label_of(&m.axes, &gvals[gs[0]], &[skip, &phi_axes].concat());
            out.push(SeriesFit {
                label,
                fit_through_origin: line_fit_through_origin(&x, &y),
                spearman: spearman(&o, &y),
                groups: gs,
                x,
                y,
            });
        }
        out
    };
    let vs_x = if kind.varies_r {
        series(&r_axes, &|g| x_r_per_m[g], &|g| groups[g].r_ratio)
    } else {
        Vec::new()
    };
    let vs_ub = if kind.varies_ub {
        series(&ub_axes, &|g| groups[g].ub_m_s, &|g| groups[g].ub_m_s)
    } else {
        Vec::new()
    };

    // A vs U_b
    let mut arch = Vec::new();
    if kind.varies_ub {
        for ps in partition(&pvals, &ub_axes) {
            let mut ps: Vec<usize> = ps.into_iter().filter(|&p| pub_[p].is_some()).collect();
            ps.sort_by(|&a, &b| pub_[a].unwrap().total_cmp(&pub_[b].unwrap()));
            if ps.len() < 2 {
                continue;
            }
            let (label, _) = label_of(&m.axes, &pvals[ps[0]], &ub_axes);
            let apts: Vec<ArchPoint> = ps
                .iter()
                .map(|&p| ArchPoint {
                    point: p,
                    ub_m_s: pub_[p].unwrap(),
                    n_jammed: points[p].n_jammed,
                    a_per_m: points[p].arch_a_per_m,
                })
                .collect();
            let q: Vec<(f64, f64)> = apts
                .iter()
                .filter_map(|a| {
                    a.a_per_m
                        .filter(|s| s.n >= ARCH_MIN_JAMS)
                        .map(|s| (a.ub_m_s, s.mean))
                })
                .collect();
            let all: Vec<(f64, f64)> = apts
                .iter()
                .filter_map(|a| a.a_per_m.map(|s| (a.ub_m_s, s.mean)))
                .collect();
            let rho = |v: &[(f64, f64)]| {
                let (x, y): (Vec<f64>, Vec<f64>) = v.iter().copied().unzip();
                spearman(&x, &y)
            };
            arch.push(ArchSeries {
                label,
                phi0: first_common(ps.iter().map(|&p| pphi[p])),
                r_ratio: first_common(ps.iter().map(|&p| pr[p])),
                spearman_qualified: rho(&q),
                n_qualified: q.len(),
                spearman_all: rho(&all),
                points: apts,
            });
        }
    }

    // σ_con(x)
    let mut stress = Vec::new();
    for (k, ix) in prow.iter().enumerate() {
        let jam: Vec<&Row> = ix
            .iter()
            .map(|&i| &rows[i])
            .filter(|r| !r.failed && r.jammed)
            .collect();
        if jam.is_empty() {
            continue;
        }
        let mut profiles: Vec<Vec<[f64; 3]>> = Vec::new();
        let mut left = 0;
        for r in jam {
            let Some(stem) = &r.stem else {
                left += 1;
                continue;
            };
            let p = dir.join("trials").join(stem).join("contact_stress.csv");
            if !p.exists() {
                left += 1;
                continue;
            }
            match read_stress(&p) {
                Ok(v) if !v.is_empty() => {
                    let same = profiles.first().is_none_or(|f| {
                        f.len() == v.len()
                            && f.iter().zip(&v).all(|(a, b)| (a[0] - b[0]).abs() <= 1e-12)
                    });
                    if same {
                        profiles.push(v);
                    } else {
                        left += 1;
                    }
                }
                Ok(_) => left += 1,
                Err(e) => {
                    notes.push(format!("{e:#}"));
                    left += 1;
                }
            }
        }
        if profiles.is_empty() {
            if left > 0 {
                notes.push(format!(
                    "point {}: no contact_stress.csv among its {left} jammed trials",
                    points[k].label
                ));
            }
            continue;
        }
        let nx = profiles[0].len();
        let col = |j: usize, c: usize| -> MeanSd {
            mean_sd(&profiles.iter().map(|p| p[j][c]).collect::<Vec<_>>()).unwrap()
        };
        let s: Vec<MeanSd> = (0..nx).map(|j| col(j, 1)).collect();
        let a: Vec<MeanSd> = (0..nx).map(|j| col(j, 2)).collect();
        stress.push(StressProfile {
            point: k,
            n_trials: profiles.len(),
            n_left_out: left,
            x_m: profiles[0].iter().map(|r| r[0]).collect(),
            sigma_mean_pa: s.iter().map(|v| v.mean).collect(),
            sigma_sd_pa: s.iter().map(|v| v.sd).collect(),
            axial_mean_n: a.iter().map(|v| v.mean).collect(),
            axial_sd_n: a.iter().map(|v| v.sd).collect(),
        });
    }

    // silo
    let mut silo_groups = Vec::new();
    if silo {
        for ps in partition(&pvals, &r_axes) {
            let mut ps: Vec<usize> = ps.into_iter().filter(|&p| pr[p].is_some()).collect();
            ps.sort_by(|&a, &b| pr[a].unwrap().total_cmp(&pr[b].unwrap()));
            if ps.is_empty() {
                continue;
            }
            let (label, _) = label_of(&m.axes, &pvals[ps[0]], &r_axes);
            let bp: Vec<BinomialPoint> = ps
                .iter()
                .map(|&p| BinomialPoint {
                    x: pr[p].unwrap(),
                    k: points[p].n_jammed as u64,
                    n: points[p].n_completed as u64,
                })
                .collect();
            let (all, none) = jam_bracket_decreasing(&bp);
            let (logistic, logistic_error) = logistic_of(&bp, "R");
            silo_groups.push(SiloGroup {
                label,
                r_ratio: ps.iter().map(|&p| pr[p].unwrap()).collect(),
                points: ps,
                r_all_jam: all,
                r_none_jam: none,
                r_half: logistic.and_then(|f| fit_x_at(&f, 0.5, false, R_ADMISSIBLE)),
                logistic,
                logistic_error,
            });
        }
    }
    let failed: usize = points.iter().map(|p| p.n_failed).sum();
    if failed > 0 {
        notes.push(format!(
            "{failed} trials with status failed (unstable runs) are left out of every statistic"
        ));
    }
    if rows.len() < m.trials.len() {
        notes.push(format!(
            "partial study: {} of {} trials recorded",
            rows.len(),
            m.trials.len()
        ));
    }
    Ok(StudyAnalysis {
        dir: dir.display().to_string(),
        study: m.study.clone(),
        study_id: m.study_id.clone(),
        axes: m.axes.clone(),
        axis_roles: roles,
        kind,
        trials_expected: m.trials.len(),
        trials_recorded: rows.len(),
        points,
        groups,
        np_vs_r,
        rate_max: RateMaxAnalysis {
            x_r_per_m,
            vs_x,
            vs_ub,
        },
        arch,
        stress,
        silo: silo_groups,
        notes,
    })
}
