//! The tables of a [`StudyAnalysis`]: `points.csv`, `zones.csv`, `np_vs_r.csv`, `rate_max.csv`,
//! `arch.csv`, `stress.csv`, `silo.csv` and `analysis.json` (the whole structure), each written
//! with [`jamflow_core::atomic_write`]. Empty cell = not available. Columns: `docs/sweeps.md`.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use jamflow_core::atomic_write;
use jamflow_study::{Boundary, MeanSd};

use super::StudyAnalysis;

fn o(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}
fn mean(v: &Option<MeanSd>) -> String {
    o(v.map(|s| s.mean))
}
fn sd(v: &Option<MeanSd>) -> String {
    o(v.and_then(|s| s.sd))
}
fn b(v: bool) -> String {
    v.to_string()
}
fn boundary(x: &Boundary) -> [String; 4] {
    [o(x.value), o(x.bracket_lo), o(x.bracket_hi), b(x.decided)]
}

fn write_csv(path: &Path, header: &[&str], rows: Vec<Vec<String>>) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(&r)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow!("csv: {e}"))?;
    atomic_write(path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Write the tables and `analysis.json` into `out_dir` (created if needed); returns the files.
pub fn write_tables(a: &StudyAnalysis, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let mut files = Vec::new();
    let mut put = |name: &str, header: &[&str], rows: Vec<Vec<String>>| -> Result<()> {
        let p = out_dir.join(name);
        write_csv(&p, header, rows)?;
        files.push(p);
        Ok(())
    };

    put(
        "points.csv",
        &[
            "point",
            "group",
            "r_ratio",
            "phi0",
            "ub_m_s",
            "d_m",
            "silo_diameter_m",
            "n_expected",
            "n_trials",
            "n_failed",
            "n_completed",
            "n_jammed",
            "p_jam",
            "p_jam_lo",
            "p_jam_hi",
            "n_p_censored_mean",
            "n_p_censored_lo",
            "n_p_censored_hi",
            "n_p_lower_bound",
            "n_p_jammed_mean",
            "n_p_jammed_sd",
            "discharged_mean",
            "discharged_sd",
            "rate_mean_per_s",
            "rate_sd_per_s",
            "t_star_jam_mean",
            "t_star_jam_sd",
            "t_jam_mean_s",
            "t_jam_sd_s",
            "arch_a_mean_per_m",
            "arch_a_sd_per_m",
            "arch_a_n",
            "jam_dome",
            "jam_sequential",
            "jam_type_unknown",
        ],
        a.points
            .iter()
            .map(|p| {
                vec![
                    p.label.clone(),
                    a.groups[p.group].label.clone(),
                    o(p.r_ratio),
                    o(p.phi0),
                    o(p.ub_m_s),
                    o(p.d_m),
                    o(p.silo_diameter_m),
                    p.n_expected.to_string(),
                    p.n_trials.to_string(),
                    p.n_failed.to_string(),
                    p.n_completed.to_string(),
                    p.n_jammed.to_string(),
                    o(p.p_jam.map(|q| q.p)),
                    o(p.p_jam.map(|q| q.lo)),
                    o(p.p_jam.map(|q| q.hi)),
                    o(p.n_p.mean),
                    o(p.n_p.lo),
                    o(p.n_p.hi),
                    o(p.n_p.lower_bound),
                    mean(&p.n_p.jammed_only),
                    sd(&p.n_p.jammed_only),
                    mean(&p.discharged),
                    sd(&p.discharged),
                    mean(&p.rate_per_s),
                    sd(&p.rate_per_s),
                    mean(&p.t_star_jam),
                    sd(&p.t_star_jam),
                    mean(&p.t_jam_s),
                    sd(&p.t_jam_s),
                    mean(&p.arch_a_per_m),
                    sd(&p.arch_a_per_m),
                    p.arch_a_per_m.map_or(0, |s| s.n).to_string(),
                    p.jam_types.dome.to_string(),
                    p.jam_types.sequential.to_string(),
                    p.jam_types.unknown.to_string(),
                ]
            })
            .collect(),
    )?;

    put(
        "zones.csv",
        &[
            "group",
            "r_ratio",
            "ub_m_s",
            "d_m",
            "n_points",
            "phi_threshold",
            "phi_threshold_lo",
            "phi_threshold_hi",
            "phi_threshold_decided",
            "phi_critical",
            "phi_critical_lo",
            "phi_critical_hi",
            "phi_critical_decided",
            "logit_beta0",
            "logit_beta1",
            "logit_se_beta0",
            "logit_se_beta1",
            "logit_converged",
            "fit_phi_p05",
            "fit_phi_p05_se",
            "fit_phi_p95",
            "fit_phi_p95_se",
            "logistic_error",
        ],
        a.groups
            .iter()
            .map(|g| {
                let mut r = vec![
                    g.label.clone(),
                    o(g.r_ratio),
                    o(g.ub_m_s),
                    o(g.d_m),
                    g.points.len().to_string(),
                ];
                r.extend(boundary(&g.zones.threshold));
                r.extend(boundary(&g.zones.critical));
                let l = g.logistic;
                r.extend([
                    o(l.map(|f| f.beta0)),
                    o(l.map(|f| f.beta1)),
                    o(l.map(|f| f.se_beta0)),
                    o(l.map(|f| f.se_beta1)),
                    l.map(|f| b(f.converged)).unwrap_or_default(),
                    o(g.fit_phi_threshold.map(|x| x.x)),
                    o(g.fit_phi_threshold.map(|x| x.se)),
                    o(g.fit_phi_critical.map(|x| x.x)),
                    o(g.fit_phi_critical.map(|x| x.se)),
                    g.logistic_error.clone().unwrap_or_default(),
                ]);
                r
            })
            .collect(),
    )?;

    put(
        "np_vs_r.csv",
        &[
            "series",
            "phi0",
            "ub_m_s",
            "r_ratio",
            "n_jammed",
            "n_p_censored_mean",
            "n_p_censored_lo",
            "n_p_censored_hi",
            "ln_mean",
            "included",
            "skip_reason",
            "fit_slope",
            "fit_intercept",
            "fit_r_squared",
            "fit_n",
        ],
        a.np_vs_r
            .iter()
            .flat_map(|s| {
                s.points.iter().map(move |q| {
                    vec![
                        s.label.clone(),
                        o(s.phi0),
                        o(s.ub_m_s),
                        o(Some(q.r_ratio)),
                        q.n_jammed.to_string(),
                        o(q.mean),
                        o(q.lo),
                        o(q.hi),
                        o(q.ln_mean),
                        b(q.included),
                        q.skip_reason.clone().unwrap_or_default(),
                        o(s.fit.map(|f| f.slope)),
                        o(s.fit.map(|f| f.intercept)),
                        o(s.fit.map(|f| f.r_squared)),
                        s.fit.map(|f| f.n.to_string()).unwrap_or_default(),
                    ]
                })
            })
            .collect(),
    )?;

    put(
        "rate_max.csv",
        &[
            "group",
            "r_ratio",
            "ub_m_s",
            "d_m",
            "x_r_per_m",
            "phi0_used",
            "rule",
            "n",
            "rate_max_mean_per_s",
            "rate_max_sd_per_s",
        ],
        a.groups
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let rm = g.rate_max.as_ref();
                vec![
                    g.label.clone(),
                    o(g.r_ratio),
                    o(g.ub_m_s),
                    o(g.d_m),
                    o(a.rate_max.x_r_per_m[i]),
                    rm.map(|r| {
                        r.phi0_used
                            .iter()
                            .map(|x| x.to_string())
                            .collect::<Vec<_>>()
                            .join(" ")
                    })
                    .unwrap_or_default(),
                    rm.map(|r| r.rule.clone()).unwrap_or_default(),
                    rm.map_or(0, |r| r.rate_per_s.n).to_string(),
                    o(rm.map(|r| r.rate_per_s.mean)),
                    o(rm.and_then(|r| r.rate_per_s.sd)),
                ]
            })
            .collect(),
    )?;

    put(
        "arch.csv",
        &[
            "series",
            "phi0",
            "r_ratio",
            "ub_m_s",
            "n_jammed",
            "arch_a_n",
            "arch_a_mean_per_m",
            "arch_a_sd_per_m",
            "spearman_qualified",
            "n_qualified",
            "spearman_all",
        ],
        a.arch
            .iter()
            .flat_map(|s| {
                s.points.iter().map(move |q| {
                    vec![
                        s.label.clone(),
                        o(s.phi0),
                        o(s.r_ratio),
                        o(Some(q.ub_m_s)),
                        q.n_jammed.to_string(),
                        q.a_per_m.map_or(0, |v| v.n).to_string(),
                        mean(&q.a_per_m),
                        sd(&q.a_per_m),
                        o(s.spearman_qualified),
                        s.n_qualified.to_string(),
                        o(s.spearman_all),
                    ]
                })
            })
            .collect(),
    )?;

    put(
        "stress.csv",
        &[
            "point",
            "r_ratio",
            "phi0",
            "ub_m_s",
            "n_trials",
            "n_left_out",
            "x_m",
            "sigma_con_mean_pa",
            "sigma_con_sd_pa",
            "axial_force_mean_n",
            "axial_force_sd_n",
        ],
        a.stress
            .iter()
            .flat_map(|s| {
                let p = &a.points[s.point];
                (0..s.x_m.len()).map(move |j| {
                    vec![
                        p.label.clone(),
                        o(p.r_ratio),
                        o(p.phi0),
                        o(p.ub_m_s),
                        s.n_trials.to_string(),
                        s.n_left_out.to_string(),
                        o(Some(s.x_m[j])),
                        o(Some(s.sigma_mean_pa[j])),
                        o(s.sigma_sd_pa[j]),
                        o(Some(s.axial_mean_n[j])),
                        o(s.axial_sd_n[j]),
                    ]
                })
            })
            .collect(),
    )?;

    put(
        "silo.csv",
        &[
            "series",
            "r_all_jam",
            "r_all_jam_lo",
            "r_all_jam_hi",
            "r_all_jam_decided",
            "r_none_jam",
            "r_none_jam_lo",
            "r_none_jam_hi",
            "r_none_jam_decided",
            "r_half",
            "r_half_se",
            "logistic_error",
        ],
        a.silo
            .iter()
            .map(|s| {
                let mut r = vec![s.label.clone()];
                r.extend(boundary(&s.r_all_jam));
                r.extend(boundary(&s.r_none_jam));
                r.extend([
                    o(s.r_half.map(|x| x.x)),
                    o(s.r_half.map(|x| x.se)),
                    s.logistic_error.clone().unwrap_or_default(),
                ]);
                r
            })
            .collect(),
    )?;

    let p = out_dir.join("analysis.json");
    atomic_write(&p, &serde_json::to_vec_pretty(a)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);
    Ok(files)
}
