//! The figures of the study (Sun et al., IJMF 2019, Figs 5–10, 13–15, 17, 19, the zones per
//! U_b beside Fig. 13, and the silo of Appendix B), built from [`StudyFigureData`].
//!
//! One builder per figure (panel), each returning a [`StudyFigure`] (id, caption, [`Figure`])
//! or [`NotDrawn`] saying which data were missing. [`study_figures`] runs them all in paper
//! order. Units: lengths in mm, velocities in m/s, rates in 1/s, stresses in Pa; φ0, R, N_p,
//! P_jam and T* are dimensionless.

use crate::format::fmt_sig;
use crate::grouping::{busiest_key, distinct, group_by, same};
use crate::study_data::{
    Estimate, MeanSd, PointRow, RateMaxRow, StudyFigureData, ZoneAxis, ZoneRow,
};
use crate::{palette_color, CellMap, Figure, Series, Style, XSpan};

/// A drawn study figure: its file id, its caption and the figure.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyFigure {
    /// File stem and anchor, e.g. `"fig06"` (ASCII letters, digits and `_` only).
    pub id: String,
    /// One or two sentences: what is shown, at which fixed parameters, what bars mean.
    pub caption: String,
    /// The figure to render.
    pub figure: Figure,
}

/// A figure that was not drawn, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotDrawn {
    /// The id the figure would have had.
    pub id: String,
    /// Which data were missing.
    pub reason: String,
}

/// What every builder returns.
pub type Built = Result<StudyFigure, NotDrawn>;

/// Paper (Appendix B) DEM bracket of the silo's critical R: jams for R ≤ 4.85, flows for R ≥ 4.88.
pub const SILO_PAPER_BRACKET: (f64, f64) = (4.85, 4.88);
/// Experiment (Zuriguel et al. 2005): R_c = 4.94 ± 0.03.
pub const SILO_EXPERIMENT_RC: (f64, f64) = (4.94, 0.03);

const R_LABEL: &str = "R = D_o/d";
const PHI_LABEL: &str = "φ0";
const UB_LABEL: &str = "U_b (m/s)";
const RATE_LABEL: &str = "dn/dt (1/s)";
const RATE_MAX_LABEL: &str = "dn/dt_max (1/s)";
/// Fixed y range of probability plots.
const P_RANGE: (f64, f64) = (-0.05, 1.05);
/// Colours of the φ_threshold and φ_critical lines (visible on viridis and on white).
const THRESHOLD_RGB: [u8; 3] = [86, 180, 233];
const CRITICAL_RGB: [u8; 3] = [213, 94, 0];

/// Every builder, in paper order.
pub fn study_figures(d: &StudyFigureData) -> Vec<Built> {
    vec![
        fig05_np_vs_r(d),
        fig06_pjam_vs_phi(d),
        fig07a_pjam_map(d),
        fig07b_zones_vs_r(d),
        fig08a_np_vs_phi(d),
        fig08b_rate_vs_phi(d),
        fig09a_rate_max_vs_r(d),
        fig09b_rate_max_vs_x(d),
        fig10_tjam_vs_phi(d),
        fig13_pjam_vs_phi_by_ub(d),
        fig13b_zones_vs_ub(d),
        fig14_rate_vs_phi_by_ub(d),
        fig15_rate_max_vs_ub(d),
        fig17_arch_vs_ub(d),
        fig19_stress_profiles(d),
        silo_discharged_vs_r(d),
        silo_pjam_vs_r(d),
    ]
}

fn not_drawn(id: &str, reason: impl Into<String>) -> NotDrawn {
    NotDrawn {
        id: id.to_string(),
        reason: reason.into(),
    }
}

fn built(id: &str, caption: String, figure: Figure) -> Built {
    Ok(StudyFigure {
        id: id.to_string(),
        caption,
        figure,
    })
}

fn num(v: f64) -> String {
    fmt_sig(v, 3)
}

/// The points of the φ0–R study and their U_b.
fn plane_points(d: &StudyFigureData) -> Option<(f64, Vec<&PointRow>)> {
    let all: Vec<&PointRow> = d.points.iter().collect();
    let ub = d
        .plane_ub
        .or_else(|| busiest_key(&all, |p| p.ub, |p| p.r))?;
    let pts: Vec<&PointRow> = all.into_iter().filter(|p| same(p.ub, ub)).collect();
    (!pts.is_empty()).then_some((ub, pts))
}

/// The points of the U_b study and their R (at least two distinct U_b).
fn ub_points(d: &StudyFigureData) -> Result<(f64, Vec<&PointRow>), String> {
    let all: Vec<&PointRow> = d.points.iter().collect();
    let r = d
        .ub_study_r
        .or_else(|| busiest_key(&all, |p| p.r, |p| p.ub))
        .ok_or("no sweep points")?;
    let pts: Vec<&PointRow> = all.into_iter().filter(|p| same(p.r, r)).collect();
    let n_ub = distinct(pts.iter().map(|p| p.ub)).len();
    if n_ub < 2 {
        return Err(format!(
            "the U_b study needs points at two or more U_b at one R (R = {}: {n_ub})",
            num(r)
        ));
    }
    Ok((r, pts))
}

/// Trials-per-point range for captions, e.g. "10 trials per point" or "8–10 trials per point".
fn trials_note(pts: &[&PointRow]) -> String {
    let lo = pts.iter().map(|p| p.n_trials).min().unwrap_or(0);
    let hi = pts.iter().map(|p| p.n_trials).max().unwrap_or(0);
    if lo == hi {
        format!("{lo} trials per point")
    } else {
        format!("{lo}–{hi} trials per point")
    }
}

/// One series per group of `pts` (grouped by `group`), x = φ0 ascending, y and bars from `val`;
/// groups with no value are left out.
fn series_by<F>(
    pts: &[&PointRow],
    group: impl Fn(&PointRow) -> f64,
    label: impl Fn(f64) -> String,
    val: F,
) -> Vec<Series>
where
    F: Fn(&PointRow) -> Option<(f64, (f64, f64))>,
{
    group_by(pts, group)
        .into_iter()
        .filter_map(|(k, mut g)| {
            g.sort_by(|a, b| a.phi0.total_cmp(&b.phi0));
            let vals: Vec<(f64, (f64, f64, f64))> = g
                .iter()
                .filter_map(|p| val(p).map(|(y, bar)| (p.phi0, (y, bar.0, bar.1))))
                .collect();
            if vals.is_empty() {
                return None;
            }
            Some(
                Series::new(
                    label(k),
                    vals.iter().map(|&(x, (y, _, _))| (x, y)).collect(),
                    Style::LineAndPoints,
                )
                .with_y_err(vals.iter().map(|&(_, (_, lo, hi))| (lo, hi)).collect()),
            )
        })
        .collect()
}

fn mean_sd(m: Option<MeanSd>) -> Option<(f64, (f64, f64))> {
    m.filter(|m| m.mean.is_finite())
        .map(|m| (m.mean, m.interval()))
}

fn p_jam(p: &PointRow) -> Option<(f64, (f64, f64))> {
    p.p_jam.is_finite().then_some((p.p_jam, (p.p_lo, p.p_hi)))
}

fn r_label(r: f64) -> String {
    format!("R = {}", num(r))
}

fn ub_label(ub: f64) -> String {
    format!("U_b = {} m/s", num(ub))
}

fn with_series(mut fig: Figure, series: Vec<Series>) -> Figure {
    fig.series.extend(series);
    fig
}

/// A figure of per-group curves over φ0 from the φ0–R study.
fn plane_curves<F>(
    d: &StudyFigureData,
    id: &str,
    what: &str,
    title: &str,
    y_label: &str,
    val: F,
) -> Result<(f64, Figure, String), NotDrawn>
where
    F: Fn(&PointRow) -> Option<(f64, (f64, f64))>,
{
    let (ub, pts) = plane_points(d).ok_or_else(|| not_drawn(id, "no sweep points"))?;
    let series = series_by(&pts, |p| p.r, r_label, val);
    if series.is_empty() {
        return Err(not_drawn(id, format!("no {what} at U_b = {} m/s", num(ub))));
    }
    let fig = with_series(Figure::new(title, PHI_LABEL, y_label), series);
    Ok((ub, fig, trials_note(&pts)))
}

/// Paper Fig. 5: ln N_p against R per φ0, with the fits ln N_p = a R + b dashed.
pub fn fig05_np_vs_r(d: &StudyFigureData) -> Built {
    let id = "fig05";
    let fits: Vec<_> = d.np_fits.iter().filter(|f| !f.points.is_empty()).collect();
    if fits.is_empty() {
        return Err(not_drawn(id, "no ln N_p vs R fits (np_fits is empty)"));
    }
    let mut fig = Figure::new(
        "Particles discharged before jamming vs R",
        R_LABEL,
        "ln N_p",
    );
    // ln of a non-positive value is NaN: that point or bar end is left out
    let ln = |v: f64| if v > 0.0 { v.ln() } else { f64::NAN };
    let mut notes = Vec::new();
    for (k, f) in fits.iter().enumerate() {
        let color = palette_color(k);
        let mut pts = f.points.clone();
        pts.sort_by(|a, b| a.r.total_cmp(&b.r));
        fig.series.push(
            Series::new(
                format!("φ0 = {}", num(f.phi0)),
                pts.iter().map(|p| (p.r, ln(p.mean))).collect(),
                Style::Points,
            )
            .with_y_err(pts.iter().map(|p| (ln(p.lo), ln(p.hi))).collect())
            .with_color(color),
        );
        let (r0, r1) = (pts[0].r, pts[pts.len() - 1].r);
        let line = vec![
            (r0, f.slope * r0 + f.intercept),
            (r1, f.slope * r1 + f.intercept),
        ];
        fig.series
            .push(Series::new("", line, Style::Dashed).with_color(color));
        notes.push(format!(
            "φ0 = {}: a = {}, b = {}, R² = {}",
            num(f.phi0),
            num(f.slope),
            num(f.intercept),
            num(f.r2)
        ));
    }
    let caption = format!(
        "ln of the mean N_p against R per φ0 (bars: ln of the given bounds); dashed: \
         least-squares fits ln N_p = a R + b ({}).",
        notes.join("; ")
    );
    built(id, caption, fig)
}

/// Paper Fig. 6(a): P_jam against φ0, one curve per R, 95 % Wilson bars.
pub fn fig06_pjam_vs_phi(d: &StudyFigureData) -> Built {
    let id = "fig06";
    let (ub, mut fig, trials) = plane_curves(
        d,
        id,
        "P_jam values",
        "Jamming probability vs solid fraction",
        "P_jam",
        p_jam,
    )?;
    fig.y_range = Some(P_RANGE);
    let caption = format!(
        "P_jam against φ0 per R at U_b = {} m/s; bars: 95 % Wilson intervals; {trials}.",
        num(ub)
    );
    built(id, caption, fig)
}

/// Picks φ_threshold or φ_critical out of a zone row.
type ZoneGetter = fn(&ZoneRow) -> Option<Estimate>;

/// The threshold and critical lines of the `axis` zone rows, as `(x = φ, y = value)` series with
/// horizontal bars (for the map) or `(x = value, y = φ)` with vertical bars.
fn zone_series(zones: &[ZoneRow], axis: ZoneAxis, phi_on_x: bool) -> Vec<Series> {
    let rows: Vec<&ZoneRow> = zones.iter().filter(|z| z.axis == axis).collect();
    let mut sources: Vec<&str> = Vec::new();
    for z in &rows {
        if !sources.contains(&z.source.as_str()) {
            sources.push(z.source.as_str());
        }
    }
    let mut out = Vec::new();
    for (k, src) in sources.iter().enumerate() {
        let mut of_src: Vec<&ZoneRow> = rows.iter().copied().filter(|z| z.source == *src).collect();
        of_src.sort_by(|a, b| a.value.total_cmp(&b.value));
        let which: [(&str, [u8; 3], ZoneGetter); 2] = [
            ("φ_threshold", THRESHOLD_RGB, |z| z.threshold),
            ("φ_critical", CRITICAL_RGB, |z| z.critical),
        ];
        for (name, rgb, get) in which {
            let est: Vec<(f64, Estimate)> = of_src
                .iter()
                .filter_map(|z| get(z).filter(|e| e.value.is_finite()).map(|e| (z.value, e)))
                .collect();
            if est.is_empty() {
                continue;
            }
            let label = if src.is_empty() {
                name.to_string()
            } else {
                format!("{name} ({src})")
            };
            let bars: Vec<(f64, f64)> = est.iter().map(|(_, e)| (e.lo, e.hi)).collect();
            let style = if k == 0 {
                Style::LineAndPoints
            } else {
                Style::Dashed
            };
            let s = if phi_on_x {
                Series::new(
                    label,
                    est.iter().map(|(v, e)| (e.value, *v)).collect(),
                    style,
                )
                .with_x_err(bars)
            } else {
                Series::new(
                    label,
                    est.iter().map(|(v, e)| (*v, e.value)).collect(),
                    style,
                )
                .with_y_err(bars)
            };
            out.push(s.with_color(rgb));
        }
    }
    out
}

/// Paper Fig. 6(b) (brief: Fig. 7 map): P_jam as a cell map on the φ0–R plane with the
/// φ_threshold and φ_critical lines.
pub fn fig07a_pjam_map(d: &StudyFigureData) -> Built {
    let id = "fig07a";
    let (ub, pts) = plane_points(d).ok_or_else(|| not_drawn(id, "no sweep points"))?;
    let phis = distinct(pts.iter().map(|p| p.phi0));
    let rs = distinct(pts.iter().map(|p| p.r));
    if phis.len() < 2 || rs.len() < 2 {
        return Err(not_drawn(
            id,
            format!(
                "a map needs at least two φ0 and two R (U_b = {} m/s: {} φ0, {} R)",
                num(ub),
                phis.len(),
                rs.len()
            ),
        ));
    }
    let mut values = vec![f64::NAN; phis.len() * rs.len()];
    for p in &pts {
        let i = phis.iter().position(|&v| same(v, p.phi0));
        let j = rs.iter().position(|&v| same(v, p.r));
        if let (Some(i), Some(j)) = (i, j) {
            values[j * phis.len() + i] = p.p_jam;
        }
    }
    let missing = values.iter().filter(|v| !v.is_finite()).count();
    let mut map = CellMap::from_centres(&phis, &rs, values, "P_jam");
    map.range = Some((0.0, 1.0));
    let fig = Figure {
        map: Some(map),
        ..with_series(
            Figure::new("Jamming probability on the φ0–R plane", PHI_LABEL, R_LABEL),
            zone_series(&d.zones, ZoneAxis::R, true),
        )
    };
    let lines = if fig.series.is_empty() {
        " (no φ_threshold / φ_critical rows given)"
    } else {
        "; lines: φ_threshold and φ_critical per R with their intervals as horizontal bars"
    };
    let caption = format!(
        "P_jam per sweep point at U_b = {} m/s, one cell per (φ0, R){lines}{}.",
        num(ub),
        if missing > 0 {
            format!("; {missing} grey cells: not run")
        } else {
            String::new()
        }
    );
    built(id, caption, fig)
}

/// Paper Fig. 7: φ_threshold and φ_critical against R with their intervals.
pub fn fig07b_zones_vs_r(d: &StudyFigureData) -> Built {
    let id = "fig07b";
    let series = zone_series(&d.zones, ZoneAxis::R, false);
    if series.is_empty() {
        return Err(not_drawn(id, "no φ_threshold / φ_critical rows per R"));
    }
    let fig = with_series(
        Figure::new("Characteristic solid fractions vs R", R_LABEL, PHI_LABEL),
        series,
    );
    built(
        id,
        "φ_threshold (jamming first possible) and φ_critical (every trial jams) against R; bars: \
         their intervals."
            .to_string(),
        fig,
    )
}

/// Paper Fig. 8 (N_p part): N_p against φ0 per R, mean ± sd.
pub fn fig08a_np_vs_phi(d: &StudyFigureData) -> Built {
    let id = "fig08a";
    let (ub, fig, trials) = plane_curves(
        d,
        id,
        "N_p values",
        "Particles discharged vs solid fraction",
        "N_p",
        |p| mean_sd(p.n_p),
    )?;
    let caption = format!(
        "N_p (discharged before the jam; unjammed trials censored at T_obs) against φ0 per R at \
         U_b = {} m/s; mean ± sd; {trials}.",
        num(ub)
    );
    built(id, caption, fig)
}

/// Paper Fig. 8 (rate part): dn/dt against φ0 per R, mean ± sd.
pub fn fig08b_rate_vs_phi(d: &StudyFigureData) -> Built {
    let id = "fig08b";
    let (ub, fig, trials) = plane_curves(
        d,
        id,
        "discharge rates",
        "Discharge rate vs solid fraction",
        RATE_LABEL,
        |p| mean_sd(p.rate),
    )?;
    let caption = format!(
        "Mean discharge rate while flowing against φ0 per R at U_b = {} m/s; mean ± sd; {trials}.",
        num(ub)
    );
    built(id, caption, fig)
}

/// Rate-max rows grouped by `key`, keeping groups with at least `min_spread` distinct `spread`.
fn rate_max_groups(
    d: &StudyFigureData,
    key: fn(&RateMaxRow) -> f64,
    spread: fn(&RateMaxRow) -> f64,
    min_spread: usize,
) -> Vec<(f64, Vec<&RateMaxRow>)> {
    let rows: Vec<&RateMaxRow> = d
        .rate_max
        .iter()
        .filter(|r| r.rate.mean.is_finite())
        .collect();
    group_by(&rows, key)
        .into_iter()
        .filter(|(_, g)| distinct(g.iter().map(|r| spread(r))).len() >= min_spread)
        .collect()
}

fn rate_series(label: String, rows: &[&RateMaxRow], x: fn(&RateMaxRow) -> f64) -> Series {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| x(a).total_cmp(&x(b)));
    Series::new(
        label,
        rows.iter().map(|r| (x(r), r.rate.mean)).collect(),
        Style::LineAndPoints,
    )
    .with_y_err(rows.iter().map(|r| r.rate.interval()).collect())
}

/// Paper Fig. 9(a): dn/dt_max against R, one curve per U_b.
pub fn fig09a_rate_max_vs_r(d: &StudyFigureData) -> Built {
    let id = "fig09a";
    let groups = rate_max_groups(d, |r| r.ub, |r| r.r, 2);
    if groups.is_empty() {
        return Err(not_drawn(
            id,
            "no dn/dt_max rows at two or more R for one U_b",
        ));
    }
    let series = groups
        .iter()
        .map(|(ub, g)| rate_series(ub_label(*ub), g, |r| r.r))
        .collect();
    let fig = with_series(
        Figure::new("Discharge capacity vs R", R_LABEL, RATE_MAX_LABEL),
        series,
    );
    built(
        id,
        "Maximum discharge rate dn/dt_max against R; mean ± sd over the trials.".to_string(),
        fig,
    )
}

/// Paper Fig. 9(b): dn/dt_max against X(R) = R(R−1)^{5/2}/D_o with the fit through the origin.
pub fn fig09b_rate_max_vs_x(d: &StudyFigureData) -> Built {
    let id = "fig09b";
    let groups = rate_max_groups(d, |r| r.ub, |r| r.r, 2);
    if groups.is_empty() {
        return Err(not_drawn(
            id,
            "no dn/dt_max rows at two or more R for one U_b",
        ));
    }
    let mut series: Vec<Series> = groups
        .iter()
        .map(|(ub, g)| rate_series(ub_label(*ub), g, |r| r.x_of_r))
        .collect();
    for (k, s) in series.iter_mut().enumerate() {
        s.color = Some(palette_color(k));
        s.style = Style::Points;
    }
    let x_max = groups
        .iter()
        .flat_map(|(_, g)| g.iter().map(|r| r.x_of_r))
        .filter(|x| x.is_finite())
        .fold(0.0f64, f64::max);
    let fit_note = match d.rate_max_fit {
        Some(f) if f.slope.is_finite() => {
            series.push(
                Series::new(
                    format!("fit: dn/dt_max = {} X, R² = {}", num(f.slope), num(f.r2)),
                    vec![(0.0, 0.0), (x_max, f.slope * x_max)],
                    Style::Dashed,
                )
                .with_color(palette_color(6)),
            );
            format!(
                "; dashed: least-squares fit through the origin, slope {} (1/s)/(1/mm), R² = {}",
                num(f.slope),
                num(f.r2)
            )
        }
        _ => " (no fit given)".to_string(),
    };
    let fig = with_series(
        Figure::new(
            "Discharge capacity vs X(R)",
            "X(R) = R (R − 1)^2.5 / D_o (1/mm)",
            RATE_MAX_LABEL,
        ),
        series,
    );
    built(
        id,
        format!("dn/dt_max against Lafond et al.'s X(R); mean ± sd{fit_note}."),
        fig,
    )
}

/// Paper Fig. 10: T*_jam against φ0 per R, mean ± sd over the jammed trials.
pub fn fig10_tjam_vs_phi(d: &StudyFigureData) -> Built {
    let id = "fig10";
    let (ub, fig, trials) = plane_curves(
        d,
        id,
        "jamming times",
        "Dimensionless jamming time vs solid fraction",
        "T*_jam = T_jam / T_journey",
        |p| mean_sd(p.t_star),
    )?;
    let caption = format!(
        "T*_jam against φ0 per R at U_b = {} m/s; mean ± sd over the jammed trials; {trials}.",
        num(ub)
    );
    built(id, caption, fig)
}

/// Paper Fig. 13: P_jam against φ0 per U_b at the U_b study's R.
pub fn fig13_pjam_vs_phi_by_ub(d: &StudyFigureData) -> Built {
    let id = "fig13";
    let (r, pts) = ub_points(d).map_err(|e| not_drawn(id, e))?;
    let series = series_by(&pts, |p| p.ub, ub_label, p_jam);
    let mut fig = with_series(
        Figure::new(
            "Jamming probability vs solid fraction per U_b",
            PHI_LABEL,
            "P_jam",
        ),
        series,
    );
    fig.y_range = Some(P_RANGE);
    let caption = format!(
        "P_jam against φ0 per U_b at R = {}; bars: 95 % Wilson intervals; {}.",
        num(r),
        trials_note(&pts)
    );
    built(id, caption, fig)
}

/// Companion of Fig. 13: φ_threshold and φ_critical against U_b with their intervals.
pub fn fig13b_zones_vs_ub(d: &StudyFigureData) -> Built {
    let id = "fig13b";
    let series = zone_series(&d.zones, ZoneAxis::Ub, false);
    if series.is_empty() {
        return Err(not_drawn(id, "no φ_threshold / φ_critical rows per U_b"));
    }
    let fig = with_series(
        Figure::new(
            "Characteristic solid fractions vs bulk velocity",
            UB_LABEL,
            PHI_LABEL,
        ),
        series,
    );
    built(
        id,
        "φ_threshold and φ_critical against U_b (the U_b study); bars: their intervals."
            .to_string(),
        fig,
    )
}

/// Paper Fig. 14: dn/dt against φ0 per U_b at the U_b study's R.
pub fn fig14_rate_vs_phi_by_ub(d: &StudyFigureData) -> Built {
    let id = "fig14";
    let (r, pts) = ub_points(d).map_err(|e| not_drawn(id, e))?;
    let series = series_by(&pts, |p| p.ub, ub_label, |p| mean_sd(p.rate));
    if series.is_empty() {
        return Err(not_drawn(id, "no discharge rates in the U_b study"));
    }
    let fig = with_series(
        Figure::new(
            "Discharge rate vs solid fraction per U_b",
            PHI_LABEL,
            RATE_LABEL,
        ),
        series,
    );
    let caption = format!(
        "Mean discharge rate against φ0 per U_b at R = {}; mean ± sd; {}.",
        num(r),
        trials_note(&pts)
    );
    built(id, caption, fig)
}

/// Paper Fig. 15: dn/dt_max against U_b, one curve per R.
pub fn fig15_rate_max_vs_ub(d: &StudyFigureData) -> Built {
    let id = "fig15";
    let groups = rate_max_groups(d, |r| r.r, |r| r.ub, 2);
    if groups.is_empty() {
        return Err(not_drawn(
            id,
            "no dn/dt_max rows at two or more U_b for one R",
        ));
    }
    let series = groups
        .iter()
        .map(|(r, g)| rate_series(r_label(*r), g, |row| row.ub))
        .collect();
    let fig = with_series(
        Figure::new(
            "Discharge capacity vs bulk velocity",
            UB_LABEL,
            RATE_MAX_LABEL,
        ),
        series,
    );
    built(
        id,
        "Maximum discharge rate dn/dt_max against U_b; mean ± sd over the trials.".to_string(),
        fig,
    )
}

/// Paper Fig. 17 (quantified): arch curvature A against U_b, mean ± sd.
pub fn fig17_arch_vs_ub(d: &StudyFigureData) -> Built {
    let id = "fig17";
    let mut rows: Vec<_> = d.arch.iter().filter(|a| a.a.mean.is_finite()).collect();
    if rows.is_empty() {
        return Err(not_drawn(
            id,
            "no arch fits at two or more U_b for one point (A vs U_b needs a U_b axis)",
        ));
    }
    rows.sort_by(|a, b| a.ub.total_cmp(&b.ub));
    let s = Series::new(
        "A (mean ± sd)",
        rows.iter().map(|a| (a.ub, a.a.mean)).collect(),
        Style::LineAndPoints,
    )
    .with_y_err(rows.iter().map(|a| a.a.interval()).collect());
    let fig = Figure::new(
        "Arch curvature vs bulk velocity",
        UB_LABEL,
        "arch curvature A (1/m)",
    )
    .with_series(s);
    let ns: Vec<String> = rows.iter().map(|a| a.n.to_string()).collect();
    built(
        id,
        format!(
            "Curvature A of the parabola x = A y² + B y + C fitted to the mid-slab arch, against \
             U_b; mean ± sd over the jammed trials (n = {} per U_b).",
            ns.join(", ")
        ),
        fig,
    )
}

/// Paper Fig. 19: σ_con(x) per group, mean line with a ± sd band.
pub fn fig19_stress_profiles(d: &StudyFigureData) -> Built {
    let id = "fig19";
    let mut series = Vec::new();
    for row in &d.stress {
        let n = row
            .x_mm
            .len()
            .min(row.sigma_mean.len())
            .min(row.sigma_sd.len());
        if n == 0 {
            continue;
        }
        let pts: Vec<(f64, f64)> = (0..n).map(|i| (row.x_mm[i], row.sigma_mean[i])).collect();
        let band: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                (
                    row.sigma_mean[i] - row.sigma_sd[i],
                    row.sigma_mean[i] + row.sigma_sd[i],
                )
            })
            .collect();
        let label = if row.n > 0 {
            format!("{} (n = {})", row.label, row.n)
        } else {
            row.label.clone()
        };
        series.push(Series::new(label, pts, Style::Line).with_band(band));
    }
    if series.is_empty() {
        return Err(not_drawn(id, "no contact-stress profiles"));
    }
    let fig = with_series(
        Figure::new("Contact stress along the flow", "x (mm)", "σ_con (Pa)"),
        series,
    );
    built(
        id,
        "y–z-averaged contact stress σ_con(x) (xx Love–Weber stress, compression positive), \
         averaged over the jammed trials of each group; band: ± sd."
            .to_string(),
        fig,
    )
}

/// The paper's and the experiment's critical R (and this study's bracket) as x spans.
fn silo_spans(d: &StudyFigureData) -> Vec<XSpan> {
    let (rc, drc) = SILO_EXPERIMENT_RC;
    let mut spans = vec![
        XSpan {
            label: format!(
                "paper DEM bracket [{}, {}]",
                SILO_PAPER_BRACKET.0, SILO_PAPER_BRACKET.1
            ),
            lo: SILO_PAPER_BRACKET.0,
            hi: SILO_PAPER_BRACKET.1,
            color: [213, 94, 0],
        },
        XSpan {
            label: format!("experiment R_c = {rc} ± {drc}"),
            lo: rc - drc,
            hi: rc + drc,
            color: [0, 158, 115],
        },
    ];
    if let Some((lo, hi)) = d.silo_bracket {
        spans.push(XSpan {
            label: format!("this study [{}, {}]", num(lo), num(hi)),
            lo: lo.min(hi),
            hi: lo.max(hi),
            color: [0, 114, 178],
        });
    }
    spans
}

fn silo_caption_tail(d: &StudyFigureData) -> String {
    let (rc, drc) = SILO_EXPERIMENT_RC;
    let ours = match d.silo_bracket {
        Some((lo, hi)) => format!(
            "; this study: jams up to R = {}, flows from R = {}",
            num(lo),
            num(hi)
        ),
        None => String::new(),
    };
    format!(
        "Shaded: the paper's bracket (jams for R ≤ {}, flows for R ≥ {}) and the experiment's \
         R_c = {rc} ± {drc}{ours}.",
        SILO_PAPER_BRACKET.0, SILO_PAPER_BRACKET.1
    )
}

/// Paper Fig. B.20: beads discharged before a jam against R (silo), mean ± sd.
pub fn silo_discharged_vs_r(d: &StudyFigureData) -> Built {
    let id = "silo_discharged";
    let mut rows: Vec<_> = d
        .silo
        .iter()
        .filter_map(|s| {
            s.discharged
                .filter(|m| m.mean.is_finite())
                .map(|m| (s.r, m))
        })
        .collect();
    if rows.is_empty() {
        return Err(not_drawn(id, "no silo discharge counts"));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let s = Series::new(
        "discharged (mean ± sd)",
        rows.iter().map(|(r, m)| (*r, m.mean)).collect(),
        Style::LineAndPoints,
    )
    .with_y_err(rows.iter().map(|(_, m)| m.interval()).collect());
    let fig = Figure {
        x_spans: silo_spans(d),
        ..Figure::new(
            "Silo: beads discharged before a jam vs R",
            "R = D_hole/d",
            "beads discharged",
        )
        .with_series(s)
    };
    built(
        id,
        format!(
            "Gravity silo (Appendix B): beads discharged before the jam (or the end of the run) \
             against R; mean ± sd. {}",
            silo_caption_tail(d)
        ),
        fig,
    )
}

/// Silo jamming probability against R with Wilson bars and the critical-R brackets.
pub fn silo_pjam_vs_r(d: &StudyFigureData) -> Built {
    let id = "silo_pjam";
    let mut rows: Vec<_> = d.silo.iter().filter(|s| s.p_jam.is_finite()).collect();
    if rows.is_empty() {
        return Err(not_drawn(id, "no silo trials"));
    }
    rows.sort_by(|a, b| a.r.total_cmp(&b.r));
    let s = Series::new(
        "P_jam",
        rows.iter().map(|s| (s.r, s.p_jam)).collect(),
        Style::LineAndPoints,
    )
    .with_y_err(rows.iter().map(|s| (s.p_lo, s.p_hi)).collect());
    let fig = Figure {
        x_spans: silo_spans(d),
        y_range: Some(P_RANGE),
        ..Figure::new("Silo: jamming probability vs R", "R = D_hole/d", "P_jam").with_series(s)
    };
    let n: Vec<String> = rows.iter().map(|s| s.n_trials.to_string()).collect();
    built(
        id,
        format!(
            "Gravity silo: P_jam against R; bars: 95 % Wilson intervals (trials per R: {}). {}",
            n.join(", "),
            silo_caption_tail(d)
        ),
        fig,
    )
}
