//! `jamflow validate study DIR`: the statements V25–V34 and V36 of the validation targets on a
//! finished (or partial) sweep folder, from its [`StudyAnalysis`].
//!
//! Which statements apply is read from the study (from the resolved trial values, not the axis
//! names): a study that varies R gets the Case 1 set (V25–V30), one that varies U_b the Case 2
//! set (V31–V34), a silo study (non-empty `silo_diameter_m`) V36; when none of these is detected
//! every statement is reported. A statement the data cannot decide (points missing, too few
//! jams, …) is reported with `pass = false` and the reason in `measured.reason` and the note;
//! nothing is skipped. Ids, pass rules and their sources: `docs/sweeps.md` ("validate study").

use std::path::Path;

use anyhow::Result;
use jamflow_core::Check;
use jamflow_study::line_fit_through_origin;
use serde_json::{json, Value};

use super::{analyse, ArchSeries, StudyAnalysis, ARCH_MIN_JAMS};

/// Relative tolerance of a "plateau" / "stays constant" (V28, V29) **\[D\]**.
pub const PLATEAU_REL_TOL: f64 = 0.15;
/// R² of the ln⟨N_p⟩–R line (V25).
pub const V25_MIN_R2: f64 = 0.9;
/// R² of dn/dt_max against X(R) through the origin (V30).
pub const V30_MIN_R2: f64 = 0.95;
/// V31: the low-velocity points within ±10 % of the line through the origin; the high-velocity
/// ratio at most 1.1.
pub const V31_LINE_TOL: f64 = 0.10;
pub const V31_MAX_RATIO: f64 = 1.1;
/// V36: the bracket of the critical ratio must lie inside this range.
pub const V36_RANGE: (f64, f64) = (4.4, 5.5);

/// The ids, in report order.
pub const CASE1_IDS: [&str; 7] = [
    "V25-np-loglinear",
    "V26-zones-rise-with-R",
    "V27-R3.2-never-jams",
    "V27-R2.8-jams",
    "V28-rate-plateau",
    "V29-tjam-decreases",
    "V30-rate-max-vs-X",
];
pub const CASE2_IDS: [&str; 4] = [
    "V31-rate-max-vs-ub",
    "V32-pjam-vs-ub",
    "V33-jam-type",
    "V34-arch-vs-ub",
];
pub const SILO_IDS: [&str; 1] = ["V36-silo-bracket"];

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

fn undecided(
    id: &str,
    quantity: &str,
    expected: Value,
    mut measured: Value,
    reason: String,
) -> Check {
    if let Value::Object(m) = &mut measured {
        m.insert("reason".into(), json!(reason));
    } else {
        measured = json!({"reason": reason});
    }
    Check::boolean(id, quantity, expected, measured, false)
        .with_note(format!("cannot decide: {reason}"))
}

/// The checks of `dir` (analyse, then [`checks`]).
pub fn validate_dir(dir: &Path) -> Result<Vec<Check>> {
    Ok(checks(&analyse(dir)?))
}

/// The statements that apply to the study (module doc).
pub fn checks(a: &StudyAnalysis) -> Vec<Check> {
    let k = a.kind;
    let none = !k.varies_r && !k.varies_ub && !k.silo;
    let mut out = Vec::new();
    if (k.varies_r && !k.silo) || none {
        out.extend([v25(a), v26(a), v27_32(a), v27_28(a), v28(a), v29(a), v30(a)]);
    }
    if k.varies_ub || none {
        out.extend([v31(a), v32(a), v33(a), v34(a)]);
    }
    if k.silo || none {
        out.push(v36(a));
    }
    if none {
        for c in &mut out {
            let n = c.note.take().unwrap_or_default();
            c.note = Some(format!(
                "study kind not detected (it varies neither R nor U_b and has no silo columns): {n}"
            ));
        }
    }
    out
}

fn v25(a: &StudyAnalysis) -> Check {
    let id = "V25-np-loglinear";
    let q = "ln<N_p> (censored geometric MLE) linear in R per phi0, slope non-decreasing with phi0";
    let exp = json!({"r_squared_min": V25_MIN_R2, "slope": "non-decreasing in phi0 (per U_b)", "min_r_points": 3, "min_phi0_series": 2});
    let series: Vec<Value> = a
        .np_vs_r
        .iter()
        .map(|s| {
            json!({"phi0": s.phi0, "ub_m_s": s.ub_m_s,
                "n_r_with_jam": s.points.iter().filter(|p| p.included).count(),
                "skipped_r": s.points.iter().filter(|p| !p.included).map(|p| json!({"r": p.r_ratio, "why": p.skip_reason})).collect::<Vec<_>>(),
                "slope": s.fit.map(|f| f.slope), "r_squared": s.fit.map(|f| f.r_squared)})
        })
        .collect();
    let mut fitted: Vec<(f64, f64, f64, f64)> = a
        .np_vs_r
        .iter()
        .filter_map(|s| {
            let f = s.fit.filter(|f| f.n >= 3)?;
            Some((s.ub_m_s.unwrap_or(f64::NAN), s.phi0?, f.slope, f.r_squared))
        })
        .collect();
    let m = json!({"series": series});
    if fitted.len() < 2 {
        return undecided(
            id,
            q,
            exp,
            m,
            format!(
                "{} phi0 values have a fit over >= 3 R with jams; the slope trend needs >= 2",
                fitted.len()
            ),
        );
    }
    fitted.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let r2_ok = fitted.iter().all(|f| f.3 >= V25_MIN_R2);
    let same_ub = |x: f64, y: f64| (x.is_nan() && y.is_nan()) || x == y;
    let mono = fitted
        .windows(2)
        .all(|w| !same_ub(w[0].0, w[1].0) || w[1].2 >= w[0].2);
    Check::boolean(
        id,
        q,
        exp,
        json!({"series": m["series"], "all_r_squared_ok": r2_ok, "slope_non_decreasing": mono}),
        r2_ok && mono,
    )
    .with_note("unjammed trials are right-censored: <N_p> = sum N_p / n_jammed; phi0 series with < 3 jamming R are listed, not fitted")
}

/// Partition group indices by U_b (NaN = unknown as one class), each sorted by R.
fn groups_by_ub(a: &StudyAnalysis) -> Vec<Vec<usize>> {
    let mut out: Vec<(Option<f64>, Vec<usize>)> = Vec::new();
    for (i, g) in a.groups.iter().enumerate() {
        if g.r_ratio.is_none() {
            continue;
        }
        match out.iter_mut().find(|(u, _)| match (u, g.ub_m_s) {
            (Some(x), Some(y)) => near(*x, y),
            (None, None) => true,
            _ => false,
        }) {
            Some((_, v)) => v.push(i),
            None => out.push((g.ub_m_s, vec![i])),
        }
    }
    for (_, v) in &mut out {
        v.sort_by(|&x, &y| {
            a.groups[x]
                .r_ratio
                .unwrap()
                .total_cmp(&a.groups[y].r_ratio.unwrap())
        });
    }
    out.into_iter().map(|(_, v)| v).collect()
}

fn v26(a: &StudyAnalysis) -> Check {
    let id = "V26-zones-rise-with-R";
    let q = "phi_threshold and phi_critical (data, tested phi0) increase with R";
    let exp = json!({"phi_threshold": "non-decreasing in R, larger at the largest R than at the smallest (decided values, >= 2 R)", "phi_critical": "same"});
    let rows: Vec<Value> = a
        .groups
        .iter()
        .map(|g| {
            json!({"group": g.label, "r": g.r_ratio, "ub_m_s": g.ub_m_s,
                "phi_threshold": g.zones.threshold.value, "threshold_bracket": [g.zones.threshold.bracket_lo, g.zones.threshold.bracket_hi], "threshold_decided": g.zones.threshold.decided,
                "phi_critical": g.zones.critical.value, "critical_bracket": [g.zones.critical.bracket_lo, g.zones.critical.bracket_hi], "critical_decided": g.zones.critical.decided,
                "fit_phi_p05": g.fit_phi_threshold.map(|x| json!({"x": x.x, "se": x.se})),
                "fit_phi_p95": g.fit_phi_critical.map(|x| json!({"x": x.x, "se": x.se}))})
        })
        .collect();
    let rises = |v: &[f64]| v.windows(2).all(|w| w[1] >= w[0]) && v[v.len() - 1] > v[0];
    let mut decided_series = 0;
    let mut ok = true;
    let mut why = Vec::new();
    for part in groups_by_ub(a) {
        let th: Vec<f64> = part
            .iter()
            .filter(|&&g| a.groups[g].zones.threshold.decided)
            .filter_map(|&g| a.groups[g].zones.threshold.value)
            .collect();
        let cr: Vec<f64> = part
            .iter()
            .filter(|&&g| a.groups[g].zones.critical.decided)
            .filter_map(|&g| a.groups[g].zones.critical.value)
            .collect();
        if th.len() < 2 || cr.len() < 2 {
            why.push(format!(
                "U_b {}: {} R with a decided phi_threshold, {} with a decided phi_critical (need 2 each)",
                a.groups[part[0]].ub_m_s.map_or("unknown".to_string(), |u| format!("{u} m/s")),
                th.len(),
                cr.len()
            ));
            continue;
        }
        decided_series += 1;
        ok &= rises(&th) && rises(&cr);
    }
    let m = json!({"groups": rows});
    if decided_series == 0 {
        return undecided(
            id,
            q,
            exp,
            m,
            if why.is_empty() {
                "no group with an R value".into()
            } else {
                why.join("; ")
            },
        );
    }
    Check::boolean(id, q, exp, m, ok).with_note(format!(
        "zone boundaries read from the tested phi0 (resolution = their spacing; V26 compares to +-0.05){}",
        if why.is_empty() { String::new() } else { format!("; not decided: {}", why.join("; ")) }
    ))
}

fn points_at_r(a: &StudyAnalysis, r: f64) -> Vec<usize> {
    (0..a.points.len())
        .filter(|&i| a.points[i].r_ratio.is_some_and(|x| (x - r).abs() < 1e-6))
        .collect()
}

fn pj(a: &StudyAnalysis, i: usize) -> Value {
    let p = &a.points[i];
    json!({"point": p.label, "phi0": p.phi0, "ub_m_s": p.ub_m_s, "jammed": p.n_jammed, "completed": p.n_completed,
        "p_jam": p.p_jam.map(|q| q.p), "wilson95": p.p_jam.map(|q| [q.lo, q.hi])})
}

fn v27_32(a: &StudyAnalysis) -> Check {
    let id = "V27-R3.2-never-jams";
    let q = "R = 3.2: P_jam = 0 at every tested phi0 (up to >= 0.60)";
    let exp = json!({"jams_at_r3.2": 0, "max_phi0_tested": ">= 0.6"});
    let ps = points_at_r(a, 3.2);
    let pts: Vec<Value> = ps.iter().map(|&i| pj(a, i)).collect();
    let m = json!({"points": pts});
    if ps.is_empty() {
        return undecided(id, q, exp, m, "R = 3.2 is not in the study".into());
    }
    let completed: usize = ps.iter().map(|&i| a.points[i].n_completed).sum();
    if completed == 0 || ps.iter().any(|&i| a.points[i].n_completed == 0) {
        return undecided(
            id,
            q,
            exp,
            m,
            "a tested R = 3.2 point has no completed trial".into(),
        );
    }
    let jams: usize = ps.iter().map(|&i| a.points[i].n_jammed).sum();
    let max_phi = ps
        .iter()
        .filter_map(|&i| a.points[i].phi0)
        .fold(f64::NEG_INFINITY, f64::max);
    let m = json!({"points": pts, "jams_at_r3.2": jams, "completed": completed, "max_phi0_tested": max_phi});
    if jams == 0 && max_phi < 0.6 - 1e-9 {
        return undecided(
            id,
            q,
            exp,
            m,
            format!("no jam at R = 3.2, but phi0 was tested only up to {max_phi} (the statement is for phi0 up to 0.60)"),
        );
    }
    Check::boolean(id, q, exp, m, jams == 0)
        .with_note("with n trials at P = 0 the Wilson 95 % upper bound on P_jam is in wilson95")
}

fn v27_28(a: &StudyAnalysis) -> Check {
    let id = "V27-R2.8-jams";
    let q = "R = 2.8 jams at some tested phi0 (so R_cr in (2.8, 3.2])";
    let exp = json!({"jams_at_r2.8": ">= 1"});
    let ps = points_at_r(a, 2.8);
    let pts: Vec<Value> = ps.iter().map(|&i| pj(a, i)).collect();
    if ps.is_empty() {
        let jamming_r: Vec<f64> = a
            .groups
            .iter()
            .filter(|g| g.points.iter().any(|&p| a.points[p].n_jammed > 0))
            .filter_map(|g| g.r_ratio)
            .collect();
        return undecided(
            id,
            q,
            exp,
            json!({"jamming_r_tested": jamming_r}),
            "R = 2.8 is not in the study".into(),
        );
    }
    let jams: usize = ps.iter().map(|&i| a.points[i].n_jammed).sum();
    if jams == 0 && ps.iter().all(|&i| a.points[i].n_completed == 0) {
        return undecided(
            id,
            q,
            exp,
            json!({"points": pts}),
            "no completed R = 2.8 trial".into(),
        );
    }
    Check::boolean(
        id,
        q,
        exp,
        json!({"points": pts, "jams_at_r2.8": jams}),
        jams > 0,
    )
}

fn v28(a: &StudyAnalysis) -> Check {
    let id = "V28-rate-plateau";
    let q = "dn/dt rises with phi0 and saturates at dn/dt_max for phi0 >= phi_threshold";
    let exp = json!({"rise": "mean rate at the lowest phi0 < dn/dt_max", "plateau": format!("every point at phi0 >= phi_threshold within +-{}% of dn/dt_max", PLATEAU_REL_TOL * 100.0)});
    let mut rows = Vec::new();
    let mut why = Vec::new();
    let mut ok = true;
    let mut decided = 0;
    for g in &a.groups {
        let th = g
            .zones
            .threshold
            .value
            .filter(|_| g.zones.threshold.decided);
        let Some(th) = th else {
            why.push(format!(
                "{}: phi_threshold not decided ({})",
                g.label, g.zones.threshold.reason
            ));
            continue;
        };
        let rate = |p: usize| a.points[p].rate_per_s.map(|s| s.mean);
        let below: Vec<(f64, f64)> = g
            .points
            .iter()
            .filter_map(|&p| Some((a.points[p].phi0?, rate(p)?)))
            .filter(|x| x.0 < th - 1e-12)
            .collect();
        let plateau: Vec<(f64, f64)> = g
            .points
            .iter()
            .filter_map(|&p| Some((a.points[p].phi0?, rate(p)?)))
            .filter(|x| x.0 >= th - 1e-12)
            .collect();
        let Some(rm) = g.rate_max.as_ref() else {
            why.push(format!("{}: no dn/dt_max", g.label));
            continue;
        };
        if below.is_empty() || plateau.len() < 2 {
            why.push(format!(
                "{}: {} tested phi0 below phi_threshold = {th} and {} at or above it with a rate (need 1 and 2)",
                g.label,
                below.len(),
                plateau.len()
            ));
            continue;
        }
        decided += 1;
        let max = rm.rate_per_s.mean;
        let rise = below[0].1 < max;
        let flat = plateau
            .iter()
            .all(|x| (x.1 - max).abs() <= PLATEAU_REL_TOL * max.abs());
        // N_p peak (reported)
        let peak = g
            .points
            .iter()
            .filter_map(|&p| Some((a.points[p].phi0?, a.points[p].n_p.mean?)))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map(|x| x.0);
        ok &= rise && flat;
        rows.push(json!({"group": g.label, "phi_threshold": th, "rate_max_per_s": max, "below": below, "plateau": plateau,
            "rise": rise, "flat": flat, "n_p_peak_phi0": peak, "phi_critical": g.zones.critical.value}));
    }
    let m = json!({"groups": rows, "not_decided": why});
    if decided == 0 {
        return undecided(
            id,
            q,
            exp,
            m,
            "no group with a decided phi_threshold, a point below it and 2 at or above it".into(),
        );
    }
    Check::boolean(id, q, exp, m, ok).with_note(
        "dn/dt_max = mean rate over trials at phi0 >= phi_threshold; plateau tolerance is a [D] choice; N_p peak phi0 reported next to phi_critical",
    )
}

fn v29(a: &StudyAnalysis) -> Check {
    let id = "V29-tjam-decreases";
    let q =
        "for phi0 >= phi_critical (every seed jams): T*_jam decreases with phi0, dn/dt constant";
    let exp = json!({"spearman_phi0_tstar": "< 0", "rate": format!("within +-{}% of its mean", PLATEAU_REL_TOL * 100.0)});
    let mut rows = Vec::new();
    let mut why = Vec::new();
    let mut ok = true;
    let mut decided = 0;
    for g in &a.groups {
        let Some(cr) = g.zones.critical.value else {
            why.push(format!(
                "{}: no phi_critical ({})",
                g.label, g.zones.critical.reason
            ));
            continue;
        };
        let pts: Vec<(f64, f64, Option<f64>)> = g
            .points
            .iter()
            .filter_map(|&p| {
                let pt = &a.points[p];
                let x = pt.phi0.filter(|x| *x >= cr - 1e-12)?;
                Some((x, pt.t_star_jam?.mean, pt.rate_per_s.map(|s| s.mean)))
            })
            .collect();
        if pts.len() < 2 {
            why.push(format!(
                "{}: {} tested phi0 at or above phi_critical = {cr} with T*_jam (need 2)",
                g.label,
                pts.len()
            ));
            continue;
        }
        decided += 1;
        let (x, t): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.0, p.1)).unzip();
        let rho = jamflow_study::spearman(&x, &t);
        let rates: Vec<f64> = pts.iter().filter_map(|p| p.2).collect();
        let mr = rates.iter().sum::<f64>() / rates.len().max(1) as f64;
        let flat = !rates.is_empty()
            && rates
                .iter()
                .all(|r| (r - mr).abs() <= PLATEAU_REL_TOL * mr.abs());
        let pass = rho.is_some_and(|r| r < 0.0) && flat;
        ok &= pass;
        rows.push(json!({"group": g.label, "phi_critical": cr, "phi0": x, "t_star_jam_mean": t, "rate_mean_per_s": rates,
            "spearman": rho, "rate_constant": flat, "pass": pass}));
    }
    let m = json!({"groups": rows, "not_decided": why});
    if decided == 0 {
        return undecided(
            id,
            q,
            exp,
            m,
            "no group with >= 2 tested phi0 at or above a phi_critical".into(),
        );
    }
    Check::boolean(id, q, exp, m, ok)
}

fn v30(a: &StudyAnalysis) -> Check {
    let id = "V30-rate-max-vs-X";
    let q = "dn/dt_max linear in X(R) = R(R-1)^(5/2)/D_o through the origin, increasing with R";
    let exp = json!({"r_squared_min": V30_MIN_R2, "increasing_in_r": true, "min_r": 3});
    let series: Vec<Value> = a
        .rate_max
        .vs_x
        .iter()
        .map(|s| {
            json!({"series": s.label,
                "r": s.groups.iter().map(|&g| a.groups[g].r_ratio).collect::<Vec<_>>(),
                "phi0_used": s.groups.iter().map(|&g| a.groups[g].rate_max.as_ref().map(|r| r.phi0_used.clone())).collect::<Vec<_>>(),
                "ub_m_s": s.groups.iter().map(|&g| a.groups[g].ub_m_s).collect::<Vec<_>>(),
                "x_per_m": s.x, "rate_max_per_s": s.y,
                "slope": s.fit_through_origin.map(|f| f.slope), "r_squared": s.fit_through_origin.map(|f| f.r_squared)})
        })
        .collect();
    let ok_series: Vec<&super::SeriesFit> =
        a.rate_max.vs_x.iter().filter(|s| s.x.len() >= 3).collect();
    let m = json!({"series": series});
    if ok_series.is_empty() {
        return undecided(id, q, exp, m, "no series with dn/dt_max at >= 3 R".into());
    }
    let pass = ok_series.iter().all(|s| {
        s.fit_through_origin
            .is_some_and(|f| f.r_squared >= V30_MIN_R2)
            && s.y.windows(2).all(|w| w[1] > w[0])
    });
    let ubs: Vec<f64> = ok_series
        .iter()
        .flat_map(|s| s.groups.iter().filter_map(|&g| a.groups[g].ub_m_s))
        .collect();
    let paper = ubs.iter().all(|u| near(*u, 0.2));
    Check::boolean(id, q, exp, m, pass).with_note(if paper {
        "U_b = 0.2 as in Fig. 9".to_string()
    } else {
        format!("the paper's Fig. 9 is at phi0 = 0.6, U_b = 0.2 (study case1_capacity); this study has U_b {ubs:?}")
    })
}

/// The U_b series of dn/dt_max (one per set of other axes).
fn v31(a: &StudyAnalysis) -> Check {
    let id = "V31-rate-max-vs-ub";
    let q = "dn/dt_max proportional to U_b for U_b <= 0.15 (line through the origin, +-10 %); dn/dt_max(0.3)/dn/dt_max(0.25) <= 1.1";
    let exp = json!({"low_ub": [0.05, 0.1, 0.15], "line_tol_rel": V31_LINE_TOL, "high_ratio_max": V31_MAX_RATIO});
    let Some(s) = a.rate_max.vs_ub.iter().max_by_key(|s| s.x.len()) else {
        return undecided(
            id,
            q,
            exp,
            json!({}),
            "no series of dn/dt_max over >= 2 U_b".into(),
        );
    };
    let mut notes = Vec::new();
    if a.rate_max.vs_ub.len() > 1 {
        notes.push(format!(
            "{} U_b series; using {}",
            a.rate_max.vs_ub.len(),
            s.label
        ));
    }
    let low: Vec<(f64, f64)> =
        s.x.iter()
            .zip(&s.y)
            .filter(|(u, _)| **u <= 0.15 + 1e-9)
            .map(|(u, y)| (*u, *y))
            .collect();
    let missing: Vec<f64> = [0.05, 0.1, 0.15]
        .into_iter()
        .filter(|u| !low.iter().any(|l| near(l.0, *u)))
        .collect();
    if !missing.is_empty() {
        notes.push(format!(
            "U_b {missing:?} not in the study; the line uses {:?}",
            low.iter().map(|l| l.0).collect::<Vec<_>>()
        ));
    }
    let all = json!({"ub_m_s": s.x, "rate_max_per_s": s.y});
    if low.len() < 2 {
        return undecided(
            id,
            q,
            exp,
            all,
            format!("{} U_b <= 0.15 with dn/dt_max (need 2)", low.len()),
        );
    }
    let (lx, ly): (Vec<f64>, Vec<f64>) = low.iter().copied().unzip();
    let Some(f) = line_fit_through_origin(&lx, &ly) else {
        return undecided(
            id,
            q,
            exp,
            all,
            "no line through the origin (every U_b is 0)".into(),
        );
    };
    let dev: Vec<f64> = low
        .iter()
        .map(|(x, y)| (y - f.slope * x) / (f.slope * x))
        .collect();
    let line_ok = dev.iter().all(|d| d.abs() <= V31_LINE_TOL);
    // high end: 0.3 / 0.25, else the two largest U_b >= 0.2
    let find = |u: f64| s.x.iter().position(|x| near(*x, u)).map(|i| (u, s.y[i]));
    let pair = match (find(0.25), find(0.3)) {
        (Some(a25), Some(a30)) => Some((a25, a30)),
        _ => {
            let hi: Vec<(f64, f64)> =
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(u, _)| **u >= 0.2 - 1e-9)
                    .map(|(u, y)| (*u, *y))
                    .collect();
            (hi.len() >= 2).then(|| {
                notes.push(format!(
                    "U_b 0.25 and/or 0.3 not in the study; the ratio uses U_b {} / {}",
                    hi[hi.len() - 1].0,
                    hi[hi.len() - 2].0
                ));
                (hi[hi.len() - 2], hi[hi.len() - 1])
            })
        }
    };
    let m = json!({"ub_m_s": s.x, "rate_max_per_s": s.y, "low_slope": f.slope, "low_rel_dev": dev, "line_ok": line_ok,
        "high_pair_ub": pair.map(|p| [p.0 .0, p.1 .0]), "high_ratio": pair.map(|p| p.1 .1 / p.0 .1)});
    let Some(((_, r0), (_, r1))) = pair else {
        return undecided(
            id,
            q,
            exp,
            m,
            "fewer than 2 U_b >= 0.2 with dn/dt_max for the saturation ratio".into(),
        );
    };
    let ratio_ok = r1 / r0 <= V31_MAX_RATIO;
    let c = Check::boolean(id, q, exp, m, line_ok && ratio_ok);
    if notes.is_empty() {
        c
    } else {
        c.with_note(notes.join("; "))
    }
}

/// The A/P_jam-vs-U_b series at φ0 = 0.28, else at the tested φ0 > 0.14 nearest to 0.28.
fn series_at_028(a: &StudyAnalysis) -> (Option<&ArchSeries>, Option<String>) {
    let cands: Vec<&ArchSeries> = a
        .arch
        .iter()
        .filter(|s| s.phi0.is_some_and(|x| x > 0.14))
        .collect();
    if let Some(s) = cands.iter().find(|s| near(s.phi0.unwrap(), 0.28)) {
        return (Some(s), None);
    }
    let best = cands.into_iter().min_by(|x, y| {
        (x.phi0.unwrap() - 0.28)
            .abs()
            .total_cmp(&(y.phi0.unwrap() - 0.28).abs())
    });
    let note = best.map(|s| {
        format!(
            "phi0 = 0.28 not in the study; using phi0 = {}",
            s.phi0.unwrap()
        )
    });
    (best, note)
}

fn v32(a: &StudyAnalysis) -> Check {
    let id = "V32-pjam-vs-ub";
    let q = "at phi0 = 0.28: P_jam(U_b = 0.3) > P_jam(U_b = 0.05)";
    let exp = json!({"p_jam_0.3_gt_p_jam_0.05": true});
    let (s, mut note) = series_at_028(a);
    let Some(s) = s else {
        return undecided(
            id,
            q,
            exp,
            json!({}),
            "no U_b series at a phi0 > 0.14".into(),
        );
    };
    let pts: Vec<Value> = s.points.iter().map(|p| pj(a, p.point)).collect();
    let with: Vec<&super::ArchPoint> = s
        .points
        .iter()
        .filter(|p| a.points[p.point].p_jam.is_some())
        .collect();
    if with.len() < 2 {
        return undecided(
            id,
            q,
            exp,
            json!({"points": pts}),
            "fewer than 2 U_b with completed trials".into(),
        );
    }
    let lo = with
        .iter()
        .find(|p| near(p.ub_m_s, 0.05))
        .copied()
        .unwrap_or(with[0]);
    let hi = with
        .iter()
        .find(|p| near(p.ub_m_s, 0.3))
        .copied()
        .unwrap_or(with[with.len() - 1]);
    if !near(lo.ub_m_s, 0.05) || !near(hi.ub_m_s, 0.3) {
        let n = format!(
            "U_b 0.05 and/or 0.3 not in the study; comparing U_b {} with {}",
            hi.ub_m_s, lo.ub_m_s
        );
        note = Some(match note {
            Some(x) => format!("{x}; {n}"),
            None => n,
        });
    }
    let (pl, ph) = (
        a.points[lo.point].p_jam.unwrap(),
        a.points[hi.point].p_jam.unwrap(),
    );
    let c = Check::boolean(
        id,
        q,
        exp,
        json!({"phi0": s.phi0, "points": pts, "low_ub": lo.ub_m_s, "high_ub": hi.ub_m_s, "p_low": pl.p, "p_high": ph.p,
            "intervals_overlap": ph.lo <= pl.hi}),
        ph.p > pl.p,
    );
    match note {
        Some(n) => c.with_note(n),
        None => c,
    }
}

fn v33(a: &StudyAnalysis) -> Check {
    let id = "V33-jam-type";
    let q = "sequential bridging only at U_b = 0.05 and phi0 < 0.14; a dome everywhere else";
    let exp = json!({"sequential_outside_low_corner": 0});
    let (mut inside, mut outside) = ([0usize; 3], [0usize; 3]);
    for p in &a.points {
        let corner = p.ub_m_s.is_some_and(|u| u <= 0.05 + 1e-9) && p.phi0.is_some_and(|x| x < 0.14);
        let t = if corner { &mut inside } else { &mut outside };
        t[0] += p.jam_types.dome;
        t[1] += p.jam_types.sequential;
        t[2] += p.jam_types.unknown;
    }
    let m = json!({"low_corner": {"dome": inside[0], "sequential": inside[1], "unknown": inside[2]},
        "elsewhere": {"dome": outside[0], "sequential": outside[1], "unknown": outside[2]}});
    if inside[0] + inside[1] + outside[0] + outside[1] == 0 {
        return undecided(
            id,
            q,
            exp,
            m,
            "no jammed trial with a recorded jam type".into(),
        );
    }
    Check::boolean(id, q, exp, m, outside[1] == 0)
        .with_note("low corner = U_b <= 0.05 and phi0 < 0.14; counts over jammed trials")
}

fn v34(a: &StudyAnalysis) -> Check {
    let id = "V34-arch-vs-ub";
    let q = "arch curvature A increases with U_b at phi0 = 0.28: Spearman rho of mean A over >= 3 U_b with >= 5 jams each";
    let exp = json!({"spearman": "> 0", "min_velocities": 3, "min_jams_each": ARCH_MIN_JAMS});
    let (s, note) = series_at_028(a);
    let Some(s) = s else {
        return undecided(
            id,
            q,
            exp,
            json!({}),
            "no U_b series at a phi0 > 0.14".into(),
        );
    };
    let pts: Vec<Value> = s
        .points
        .iter()
        .map(|p| json!({"ub_m_s": p.ub_m_s, "jammed": p.n_jammed, "arch_fits": p.a_per_m.map_or(0, |v| v.n),
            "a_mean_per_m": p.a_per_m.map(|v| v.mean), "a_sd_per_m": p.a_per_m.and_then(|v| v.sd)}))
        .collect();
    let m = json!({"phi0": s.phi0, "points": pts, "spearman_qualified": s.spearman_qualified, "n_qualified": s.n_qualified, "spearman_all": s.spearman_all});
    let c = if s.n_qualified < 3 {
        undecided(
            id,
            q,
            exp,
            m,
            format!(
                "{} U_b with >= {ARCH_MIN_JAMS} jammed trials with an arch fit (need 3)",
                s.n_qualified
            ),
        )
    } else {
        Check::boolean(id, q, exp, m, s.spearman_qualified.is_some_and(|r| r > 0.0))
    };
    match note {
        Some(n) => {
            let old = c.note.clone();
            let mut c = c;
            c.note = Some(match old {
                Some(o) => format!("{n}; {o}"),
                None => n,
            });
            c
        }
        None => c,
    }
}

fn v36(a: &StudyAnalysis) -> Check {
    let id = "V36-silo-bracket";
    let q = "silo: bracket [largest R where every seed jams, smallest R where none jams] within [4.4, 5.5]; every seed jams at R = 3, none at R = 6";
    let exp =
        json!({"bracket_within": [V36_RANGE.0, V36_RANGE.1], "p_jam_r3": 1.0, "p_jam_r6": 0.0});
    let Some(s) = a.silo.first() else {
        return undecided(
            id,
            q,
            exp,
            json!({}),
            "not a silo study (no silo_diameter_m values) or no R values".into(),
        );
    };
    let pts: Vec<Value> = s
        .points
        .iter()
        .map(|&p| {
            let pt = &a.points[p];
            json!({"r": pt.r_ratio, "jammed": pt.n_jammed, "completed": pt.n_completed, "p_jam": pt.p_jam.map(|q| q.p),
                "wilson95": pt.p_jam.map(|q| [q.lo, q.hi]),
                "discharged_before_jam_censored_mean": pt.n_p.mean, "discharged_before_jam_jammed_mean": pt.n_p.jammed_only.map(|v| v.mean),
                "discharged_lower_bound_mean_no_jam": pt.n_p.lower_bound,
                "discharged_before_jam_jammed_sd": pt.n_p.jammed_only.and_then(|v| v.sd)})
        })
        .collect();
    let m = json!({"series": s.label, "points": pts,
        "r_all_jam": s.r_all_jam.value, "r_none_jam": s.r_none_jam.value,
        "r_half_logistic": s.r_half.map(|x| json!({"r": x.x, "se": x.se, "lo": x.lo, "hi": x.hi}))});
    let at = |r: f64| {
        s.points
            .iter()
            .find(|&&p| a.points[p].r_ratio.is_some_and(|x| near(x, r)))
            .map(|&p| &a.points[p])
    };
    let (p3, p6) = (at(3.0), at(6.0));
    let mut why = Vec::new();
    if p3.is_none_or(|p| p.n_completed == 0) {
        why.push("R = 3 not tested".to_string());
    }
    if p6.is_none_or(|p| p.n_completed == 0) {
        why.push("R = 6 not tested".to_string());
    }
    if s.r_all_jam.value.is_none() {
        why.push(format!(
            "no R where every seed jams ({})",
            s.r_all_jam.reason
        ));
    }
    if s.r_none_jam.value.is_none() {
        why.push(format!("no R where no seed jams ({})", s.r_none_jam.reason));
    }
    if !why.is_empty() {
        return undecided(id, q, exp, m, why.join("; "));
    }
    let (lo, hi) = (s.r_all_jam.value.unwrap(), s.r_none_jam.value.unwrap());
    let inside = |x: f64| x >= V36_RANGE.0 - 1e-9 && x <= V36_RANGE.1 + 1e-9;
    let (p3, p6) = (p3.unwrap(), p6.unwrap());
    let pass = inside(lo) && inside(hi) && p3.n_jammed == p3.n_completed && p6.n_jammed == 0;
    Check::boolean(id, q, exp, m, pass)
        .with_note("paper: R_c in [4.85, 4.88]; Zuriguel 2005: 4.94 +- 0.03; the bracket ends are tested R values")
}
