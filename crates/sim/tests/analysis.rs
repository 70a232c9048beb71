//! `analyse` and `validate study` on synthetic sweep folders (written by the real table writer)
//! whose statistics are known by construction: a Case 1 study that satisfies V25–V30, a Case 2
//! study that satisfies V31–V34, a silo study that satisfies V36, and studies that cannot decide
//! (a missing R, a partial folder, a study of unknown kind) → pass = false with a reason.

use std::path::PathBuf;

use jamflow_sim::analysis::synthetic::{write_folder, SyntheticTrial};
use jamflow_sim::analysis::validate::checks;
use jamflow_sim::analysis::{analyse, write_tables, x_of_r};
use serde_json::{json, Value};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-analysis-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Seed factors with mean exactly 1 (six seeds).
const F6: [f64; 6] = [0.5, 0.75, 1.0, 1.0, 1.25, 1.5];
const NOISE6: [f64; 6] = [0.95, 1.0, 1.05, 0.97, 1.03, 1.0];

#[allow(clippy::too_many_arguments)]
fn summary(
    r: f64,
    phi0: f64,
    ub: f64,
    jammed: bool,
    n_p: f64,
    rate: f64,
    t_star: f64,
    arch_a: Option<f64>,
    jam_type: &str,
) -> Value {
    let d = 2.4e-3 / r;
    json!({
        "status": "completed",
        "stop_reason": if jammed { "jam" } else { "observation time (censored)" },
        "jammed": jammed, "censored": !jammed,
        "t_jam_s": if jammed { Some(t_star * 0.05 / ub) } else { None },
        "t_star_jam": if jammed { Some(t_star) } else { None },
        "n_p": n_p.round() as i64, "n_p_is_lower_bound": !jammed,
        "discharged": n_p.round() as i64,
        "discharge_rate_per_s": rate,
        "jam_type": if jammed { Some(jam_type) } else { None },
        "arch": arch_a.map(|a| json!({"fit": {"a": a, "r_squared": 0.9}})),
        "moving_particles": 1000, "time_s": 1.0,
        "trial": {"ub_m_s": ub, "d_m": d, "r_ratio": r, "phi0": phi0, "seed": 1},
        "case_hash": "x", "jamflow_version": "0.1.0",
    })
}

/// Case 1: R × φ0 × 6 seeds at U_b = 0.1. Threshold index per R: jams start one φ0 step after
/// `thr`, P = 1 from two steps after; R = 3.2 never jams. ln N_p = ln 20 + b(φ0)(R − 2),
/// b = 2 + 20 φ0; dn/dt = 100 X(R)/X(2.4) · min(1, φ0/φ_thr); T*_jam = 2 − 2 φ0.
fn case1(rs: &[f64]) -> Vec<SyntheticTrial> {
    let phis = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let mut out = Vec::new();
    for &phi in &phis {
        for &r in rs {
            let thr: Option<f64> = match r {
                x if (x - 2.0).abs() < 1e-9 => Some(0.1),
                x if (x - 2.4).abs() < 1e-9 => Some(0.2),
                x if (x - 2.8).abs() < 1e-9 => Some(0.3),
                _ => None,
            };
            for s in 0..6 {
                let (jam, rate_scale) = match thr {
                    None => (false, 1.0),
                    Some(t) => {
                        let k = if phi <= t + 1e-9 {
                            0
                        } else if phi <= t + 0.1 + 1e-9 {
                            3
                        } else {
                            6
                        };
                        (s < k, (phi / t).min(1.0))
                    }
                };
                let rate_scale = if thr.is_none() { 1.0 } else { rate_scale };
                let b = 2.0 + 20.0 * phi;
                let n_p = (20.0f64.ln() + b * (r - 2.0)).exp() * F6[s];
                let rate = 100.0 * x_of_r(r, 2.4e-3) / x_of_r(2.4, 2.4e-3) * rate_scale * NOISE6[s];
                let t_star = 2.0 - 2.0 * phi + 0.01 * (s as f64 - 2.5);
                out.push(SyntheticTrial {
                    point: vec![phi, r],
                    seed: s as u64 + 1,
                    summary: summary(r, phi, 0.1, jam, n_p, rate, t_star, Some(-300.0), "Dome"),
                    stress: None,
                });
            }
        }
    }
    out
}

/// Case 2: U_b × φ0 ∈ {0.1, 0.28} × 10 seeds at R = 2.4. At φ0 = 0.28, 5 … 10 of 10 jam with
/// increasing U_b, A = 100 + 1000 U_b (± jitter); at φ0 = 0.1 one sequential jam at U_b = 0.05
/// only. dn/dt = 1500 U_b up to 0.15, then 260, 280, 290 (saturation).
fn case2() -> Vec<SyntheticTrial> {
    let ubs = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3];
    let rates = [75.0, 150.0, 225.0, 260.0, 280.0, 290.0];
    let mut out = Vec::new();
    for (iu, &ub) in ubs.iter().enumerate() {
        for &phi in &[0.1, 0.28] {
            for s in 0..10usize {
                let (jam, ty) = if phi > 0.2 {
                    (s < 5 + iu, "Dome")
                } else {
                    (iu == 0 && s == 0, "Sequential")
                };
                let a = (phi > 0.2).then_some(100.0 + 1000.0 * ub + 5.0 * (s as f64 - 4.5));
                let stress = (jam && phi > 0.2).then(|| {
                    (0..5)
                        .map(|j| {
                            let x = j as f64 * 0.01;
                            [x, 1000.0 * ub * (1.0 + s as f64 * 0.01) * x, 0.1 * ub]
                        })
                        .collect()
                });
                out.push(SyntheticTrial {
                    point: vec![phi, ub],
                    seed: s as u64 + 1,
                    summary: summary(2.4, phi, ub, jam, 50.0 + s as f64, rates[iu], 1.0, a, ty),
                    stress,
                });
            }
        }
    }
    out
}

/// Silo: R ∈ {3, 4, 4.5, 5, 5.5, 6} × 5 seeds; every seed jams up to 4.5, 2 of 5 at 5, none above.
fn silo() -> Vec<SyntheticTrial> {
    let mut out = Vec::new();
    for &r in &[3.0, 4.0, 4.5, 5.0, 5.5, 6.0] {
        for s in 0..5usize {
            let jam = r <= 4.5 || (r == 5.0 && s < 2);
            let n = if jam { 20.0 + 10.0 * s as f64 } else { 5000.0 };
            let mut v = summary(r, 0.0, 0.0, jam, n, 100.0, 1.0, None, "Dome");
            v["trial"]["d_m"] = json!(1e-3);
            v["trial"]["r_ratio"] = json!(r);
            v["trial"]["ub_m_s"] = Value::Null;
            v["trial"]["phi0"] = Value::Null;
            v["silo"] = json!({"diameter_m": 0.06, "inventory": 5000});
            out.push(SyntheticTrial {
                point: vec![r],
                seed: s as u64 + 1,
                summary: v,
                stress: None,
            });
        }
    }
    out
}

fn by_id<'a>(cs: &'a [jamflow_core::Check], id: &str) -> &'a jamflow_core::Check {
    cs.iter().find(|c| c.id == id).unwrap_or_else(|| {
        panic!(
            "no check {id} in {:?}",
            cs.iter().map(|c| &c.id).collect::<Vec<_>>()
        )
    })
}

#[test]
fn case1_synthetic_study_passes_v25_to_v30_and_tables_are_written() {
    let d = scratch("case1");
    write_folder(
        &d,
        "case1-synth",
        &["phi0", "r_ratio"],
        &case1(&[2.0, 2.4, 2.8, 3.2]),
        |_| true,
    )
    .unwrap();
    let a = analyse(&d).unwrap();
    assert!(a.kind.varies_r && a.kind.varies_phi0 && !a.kind.varies_ub && !a.kind.silo);
    assert!(a.axis_roles[0].drives_phi0 && a.axis_roles[1].drives_r);
    assert_eq!(a.points.len(), 24);
    assert_eq!(a.groups.len(), 4);
    // zones of R = 2.4: P = 0 at 0.1, 0.2; 0.5 at 0.3; 1 from 0.4
    let g = a.groups.iter().find(|g| g.r_ratio == Some(2.4)).unwrap();
    assert_eq!(g.zones.threshold.value, Some(0.2));
    assert_eq!(g.zones.threshold.bracket_hi, Some(0.3));
    assert_eq!(g.zones.critical.value, Some(0.4));
    let f = g.logistic.unwrap();
    assert!(f.converged && f.beta1 > 0.0);
    let mid = f.x_at(0.5).unwrap().x;
    assert!((mid - 0.3).abs() < 0.02, "P = 0.5 at φ0 = {mid}");
    // R = 3.2 never jams: zones undecided (threshold at the top, open above), no logistic fit,
    // dn/dt_max from the largest φ0 only
    let g32 = a.groups.iter().find(|g| g.r_ratio == Some(3.2)).unwrap();
    assert_eq!(g32.zones.threshold.value, Some(0.6));
    assert!(!g32.zones.threshold.decided && g32.zones.critical.value.is_none());
    assert!(g32.logistic.is_none());
    assert!(g32
        .logistic_error
        .as_deref()
        .unwrap()
        .contains("not identified"));
    assert_eq!(g32.rate_max.as_ref().unwrap().phi0_used, vec![0.6]);
    // dn/dt_max of R = 2.4: trials at φ0 >= 0.2, mean of 100·NOISE6 = 100
    let rm = g.rate_max.as_ref().unwrap();
    assert_eq!(rm.phi0_used, vec![0.2, 0.3, 0.4, 0.5, 0.6]);
    assert!((rm.rate_per_s.mean - 100.0).abs() < 1e-9);
    // censored mean at R = 2.4, φ0 = 0.3: 3 jammed of 6, S = 6 · base → mean = 2 · base
    let p = a
        .points
        .iter()
        .find(|p| p.r_ratio == Some(2.4) && p.phi0 == Some(0.3))
        .unwrap();
    assert_eq!((p.n_jammed, p.n_completed), (3, 6));
    let base = (20.0f64.ln() + 8.0 * 0.4).exp();
    let s_total: f64 = F6.iter().map(|f| (base * f).round()).sum();
    assert!((p.n_p.mean.unwrap() - s_total / 3.0).abs() < 1e-9);
    let pj = p.p_jam.unwrap();
    assert!((pj.p - 0.5).abs() < 1e-12 && pj.lo < 0.5 && pj.hi > 0.5);
    // ln N_p vs R at φ0 = 0.6: R = 3.2 skipped (no jam), the rest exactly linear
    let s = a.np_vs_r.iter().find(|s| s.phi0 == Some(0.6)).unwrap();
    let skipped: Vec<f64> = s
        .points
        .iter()
        .filter(|q| !q.included)
        .map(|q| q.r_ratio)
        .collect();
    assert_eq!(skipped, vec![3.2]);
    let fit = s.fit.unwrap();
    assert!(
        (fit.slope - 14.0).abs() < 0.01 && fit.r_squared > 0.9999,
        "{fit:?}"
    );

    let cs = checks(&a);
    let ids: Vec<&str> = cs.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, jamflow_sim::analysis::validate::CASE1_IDS.to_vec());
    for c in &cs {
        assert!(c.pass, "{} failed: {} ({:?})", c.id, c.measured, c.note);
    }

    let out = d.join("analysis");
    let files = write_tables(&a, &out).unwrap();
    assert_eq!(files.len(), 8);
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(points.lines().count(), 25);
    let zones = std::fs::read_to_string(out.join("zones.csv")).unwrap();
    assert!(
        zones.lines().any(|l| l.starts_with("r_ratio=2.4,2.4,0.1,")),
        "{zones}"
    );
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("analysis.json")).unwrap()).unwrap();
    assert_eq!(j["groups"].as_array().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn case1_without_r28_and_partial_cannot_decide_and_says_why() {
    let d = scratch("case1-nor28");
    // R = 2.8 not in the study; and only the first half of the trials recorded
    let trials = case1(&[2.0, 2.4, 3.2]);
    let n = trials.len();
    write_folder(&d, "case1-partial", &["phi0", "r_ratio"], &trials, |i| {
        i < n / 2
    })
    .unwrap();
    let a = analyse(&d).unwrap();
    assert_eq!(a.trials_recorded, n / 2);
    assert!(a.notes.iter().any(|s| s.contains("partial study")));
    let cs = checks(&a);
    let c = by_id(&cs, "V27-R2.8-jams");
    assert!(!c.pass);
    assert!(c.measured["reason"]
        .as_str()
        .unwrap()
        .contains("R = 2.8 is not in the study"));
    // φ0 up to 0.3 only recorded: R = 3.2 never jams but the statement needs φ0 up to 0.6
    let c = by_id(&cs, "V27-R3.2-never-jams");
    assert!(!c.pass);
    assert!(
        c.measured["reason"]
            .as_str()
            .unwrap()
            .contains("only up to 0.3"),
        "{}",
        c.measured
    );
    let c = by_id(&cs, "V25-np-loglinear");
    assert!(!c.pass && c.measured["reason"].is_string());
    // every failing check of this study carries a reason or measured values; none is skipped
    assert_eq!(cs.len(), 7);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn partial_case1_with_rows_at_one_r_is_still_judged_as_case1() {
    // a sweep that has so far finished only its R = 3.2 trials (the order a running
    // case1_reduced takes): the manifest's r_ratio axis still makes it a Case 1 study
    let d = scratch("case1-one-r");
    let trials = case1(&[2.0, 2.4, 3.2]);
    let keep: Vec<bool> = trials
        .iter()
        .map(|t| (t.point[1] - 3.2).abs() < 1e-9)
        .collect();
    write_folder(&d, "case1-one-r", &["phi0", "r_ratio"], &trials, |i| {
        keep[i]
    })
    .unwrap();
    let a = analyse(&d).unwrap();
    assert!(
        a.kind.varies_r && !a.kind.varies_ub && !a.kind.silo,
        "{:?}",
        a.kind
    );
    let cs = checks(&a);
    let ids: Vec<&str> = cs.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, jamflow_sim::analysis::validate::CASE1_IDS.to_vec());
    for c in &cs {
        let note = c.note.clone().unwrap_or_default();
        assert!(
            !note.contains("study kind not detected"),
            "{}: {note}",
            c.id
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn case2_synthetic_study_passes_v31_to_v34_with_stress_profiles() {
    let d = scratch("case2");
    write_folder(&d, "case2-synth", &["phi0", "ub"], &case2(), |_| true).unwrap();
    let a = analyse(&d).unwrap();
    assert!(a.kind.varies_ub && !a.kind.varies_r);
    let cs = checks(&a);
    let ids: Vec<&str> = cs.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, jamflow_sim::analysis::validate::CASE2_IDS.to_vec());
    for c in &cs {
        assert!(c.pass, "{} failed: {} ({:?})", c.id, c.measured, c.note);
    }
    // arch series at φ0 = 0.28: 6 velocities, all with ≥ 5 jams, ρ = 1
    let s = a.arch.iter().find(|s| s.phi0 == Some(0.28)).unwrap();
    assert_eq!(s.n_qualified, 6);
    assert_eq!(s.spearman_qualified, Some(1.0));
    // σ_con(x) averaged over the jammed trials of (0.28, 0.3): 10 trials, x = 0..0.04
    let p = a
        .points
        .iter()
        .position(|p| p.phi0 == Some(0.28) && p.ub_m_s == Some(0.3))
        .unwrap();
    let st = a.stress.iter().find(|s| s.point == p).unwrap();
    assert_eq!(st.n_trials, 10);
    assert_eq!(st.x_m.len(), 5);
    // mean over s = 0..9 of 1000·0.3·(1 + 0.01 s)·0.04 = 12·1.045
    assert!(
        (st.sigma_mean_pa[4] - 12.0 * 1.045).abs() < 1e-9,
        "{:?}",
        st.sigma_mean_pa
    );
    // V33 counts: the one sequential jam is in the low corner
    assert_eq!(
        by_id(&cs, "V33-jam-type").measured["low_corner"]["sequential"],
        1
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn silo_synthetic_study_brackets_the_critical_ratio() {
    let d = scratch("silo");
    write_folder(&d, "silo-synth", &["r_ratio"], &silo(), |_| true).unwrap();
    let a = analyse(&d).unwrap();
    assert!(a.kind.silo);
    assert_eq!(a.silo.len(), 1);
    let s = &a.silo[0];
    assert_eq!(s.r_all_jam.value, Some(4.5));
    assert_eq!(s.r_none_jam.value, Some(5.5));
    let h = s.r_half.unwrap();
    assert!(h.x > 4.5 && h.x < 5.5, "{h:?}");
    // discharged before the jam at R = 3: 20, 30, 40, 50, 60 → mean 40 (no censoring)
    let p = a.points.iter().find(|p| p.r_ratio == Some(3.0)).unwrap();
    assert_eq!(p.n_p.mean, Some(40.0));
    assert_eq!(p.silo_diameter_m, Some(0.06));
    let cs = checks(&a);
    assert_eq!(cs.len(), 1);
    assert!(cs[0].pass, "{} {:?}", cs[0].measured, cs[0].note);
    // at R = 6 nothing jams: the report still gives the discharged count, as a lower bound
    let r6 = cs[0].measured["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["r"] == 6.0)
        .unwrap();
    assert_eq!(r6["discharged_lower_bound_mean_no_jam"], 5000.0);
    assert_eq!(r6["discharged_before_jam_censored_mean"], Value::Null);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn silo_without_r6_fails_with_a_reason() {
    let d = scratch("silo-nor6");
    let t: Vec<SyntheticTrial> = silo().into_iter().filter(|t| t.point[0] < 5.9).collect();
    write_folder(&d, "silo-nor6", &["r_ratio"], &t, |_| true).unwrap();
    let cs = checks(&analyse(&d).unwrap());
    assert!(!cs[0].pass);
    assert!(cs[0].measured["reason"]
        .as_str()
        .unwrap()
        .contains("R = 6 not tested"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn study_of_unknown_kind_reports_every_statement_failed_with_reasons() {
    let d = scratch("unknown");
    // only φ0 varies (like the smoke study)
    let t: Vec<SyntheticTrial> = case1(&[2.0])
        .into_iter()
        .map(|mut t| {
            t.point.truncate(1);
            t
        })
        .collect();
    write_folder(&d, "phi-only", &["phi0"], &t, |_| true).unwrap();
    let a = analyse(&d).unwrap();
    let cs = checks(&a);
    assert_eq!(cs.len(), 12);
    // statements within one R (V29: T*_jam over φ0; V33: jam types) can still be decided;
    // everything that needs R, U_b or silo variation fails with a reason
    let passed: Vec<&str> = cs
        .iter()
        .filter(|c| c.pass)
        .map(|c| c.id.as_str())
        .collect();
    assert_eq!(passed, vec!["V29-tjam-decreases", "V33-jam-type"]);
    for id in [
        "V25-np-loglinear",
        "V26-zones-rise-with-R",
        "V27-R3.2-never-jams",
        "V30-rate-max-vs-X",
        "V31-rate-max-vs-ub",
        "V34-arch-vs-ub",
        "V36-silo-bracket",
    ] {
        assert!(by_id(&cs, id).measured["reason"].is_string(), "{id}");
    }
    assert!(cs.iter().all(|c| c
        .note
        .as_deref()
        .unwrap_or("")
        .contains("study kind not detected")));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn analyse_errors_name_the_missing_file() {
    let d = scratch("empty");
    std::fs::create_dir_all(&d).unwrap();
    let e = format!("{:#}", analyse(&d).unwrap_err());
    assert!(e.contains("sweep.json"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `jamflow report`'s mapping: a synthetic Case 1 + Case 2 + silo set of folders gives the
/// figures each study can draw, the tables, and a page that names the rest with reasons.
#[test]
fn report_of_synthetic_studies_draws_their_paper_figures_and_tables() {
    use jamflow_sim::study_report::{figure_data, report_dir};
    let d1 = scratch("report-case1");
    write_folder(
        &d1,
        "case1-synth",
        &["phi0", "r_ratio"],
        &case1(&[2.0, 2.4, 2.8, 3.2]),
        |_| true,
    )
    .unwrap();
    let r = report_dir(&d1, None).unwrap();
    for id in [
        "fig05", "fig06", "fig07a", "fig07b", "fig08a", "fig08b", "fig10",
    ] {
        assert!(
            r.page.drawn.iter().any(|d| d.starts_with(id)),
            "{id} not drawn: {:?} / {:?}",
            r.page.drawn,
            r.page.not_drawn
        );
    }
    // Case 2 figures cannot be drawn from a Case 1 study, and the page says why
    assert!(r.page.not_drawn.iter().any(|n| n.id.starts_with("fig15")));
    let html = std::fs::read_to_string(r.out.join("report.html")).unwrap();
    assert!(html.contains("fig07a") && html.contains("<svg"));
    for t in ["points.csv", "zones.csv"] {
        assert!(r.out.join("tables").join(t).exists(), "{t}");
    }
    for f in &r.page.drawn {
        assert!(r.out.join("figures").join(format!("{f}.png")).exists());
        assert!(r.out.join("figures").join(format!("{f}.svg")).exists());
    }
    // the mapped data: one data-bracket and (where fitted) one logistic zone row per R
    let a = analyse(&d1).unwrap();
    let fd = figure_data(&a);
    assert_eq!(fd.points.len(), 24);
    assert!(
        fd.zones
            .iter()
            .filter(|z| z.source.starts_with("data"))
            .count()
            == 4
    );
    assert!(fd.zones.iter().any(|z| z.source.starts_with("logistic")));
    // N_p of a point is the censored mean of the analysis
    let p = &a.points[0];
    let q = fd
        .points
        .iter()
        .find(|q| Some(q.r) == p.r_ratio && Some(q.phi0) == p.phi0)
        .unwrap();
    assert_eq!(q.n_p.map(|m| m.mean), p.n_p.mean);

    let d2 = scratch("report-case2");
    write_folder(&d2, "case2-synth", &["phi0", "ub"], &case2(), |_| true).unwrap();
    let r2 = report_dir(&d2, None).unwrap();
    for id in ["fig13", "fig14", "fig15", "fig17", "fig19"] {
        assert!(
            r2.page.drawn.iter().any(|d| d.starts_with(id)),
            "{id} not drawn: {:?} / {:?}",
            r2.page.drawn,
            r2.page.not_drawn
        );
    }
    let d3 = scratch("report-silo");
    write_folder(&d3, "silo-synth", &["r_ratio"], &silo(), |_| true).unwrap();
    let out3 = d3.join("elsewhere");
    let r3 = report_dir(&d3, Some(&out3)).unwrap();
    assert!(r3.page.drawn.iter().any(|d| d.starts_with("silo")));
    assert!(out3.join("report.md").exists());
    let fd3 = figure_data(&r3.analysis);
    assert_eq!(fd3.silo_bracket, Some((4.5, 5.5)));
    if std::env::var_os("JAMFLOW_KEEP_TEST_OUTPUT").is_none() {
        for d in [d1, d2, d3] {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// A fitted zone boundary is given only where the logistic curve says something: it rises with
/// φ0 (falls with R for the silo), the boundary is a solid fraction and its interval is
/// narrower than all of them. A flat fit — P_jam = 0.8 at both tested φ0, as at U_b = 0.3 in
/// `studies/case2_transition.toml` — put φ_threshold at −5e14 ± 2e30 before.
#[test]
fn fitted_zone_boundaries_are_left_out_where_the_fit_is_flat_falls_or_leaves_the_range() {
    use jamflow_sim::analysis::{fit_x_at, PHI0_ADMISSIBLE as phi, R_ADMISSIBLE as r};
    use jamflow_study::{fit_logistic, LogisticMethod};
    let fit = |xs: &[f64], ks: &[u64], n: u64| {
        fit_logistic(xs, ks, &vec![n; xs.len()], LogisticMethod::Firth).unwrap()
    };
    // flat: the same fraction jammed at both points
    let flat = fit(&[0.15, 0.2], &[4, 4], 5);
    assert!(flat.beta1.abs() < 1e-6, "beta1 = {}", flat.beta1);
    let raw = flat.x_at(0.05);
    assert!(raw.is_none_or(|x| x.x.abs() > 1.0 || !x.se.is_finite() || x.se > 1.0));
    assert!(fit_x_at(&flat, 0.05, true, phi).is_none());
    assert!(fit_x_at(&flat, 0.95, true, phi).is_none());
    // falling with φ0
    let falling = fit(&[0.15, 0.2, 0.3], &[5, 3, 1], 5);
    assert!(falling.beta1 < 0.0);
    assert!(fit_x_at(&falling, 0.05, true, phi).is_none());
    // rising, the hand-checked data of `stats-logistic`: kept, inside the tested range
    let rising = fit(&[0.1, 0.2, 0.3, 0.4, 0.5], &[0, 1, 3, 6, 9], 10);
    let th = fit_x_at(&rising, 0.05, true, phi).unwrap();
    let cr = fit_x_at(&rising, 0.95, true, phi).unwrap();
    assert!(0.0 < th.x && th.x < cr.x && cr.x < phi.1, "{th:?} {cr:?}");
    assert_eq!(th, rising.x_at(0.05).unwrap());
    // the same data read as falling (the silo's P_jam against R) is not a falling curve
    assert!(fit_x_at(&rising, 0.5, false, r).is_none());
    let silo = fit(&[3.0, 4.0, 5.0, 6.0], &[5, 4, 1, 0], 5);
    assert!(fit_x_at(&silo, 0.5, false, r).is_some());
}
