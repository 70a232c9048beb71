//! `jamflow report DIR`: a finished (or partial) sweep folder → its statistics
//! ([`crate::analysis::analyse`]), the tables as CSV ([`crate::analysis::write_tables`]) and the
//! paper's figures with one self-contained page ([`jamflow_report::write_report`]).
//!
//! The figures are drawn from plain data ([`StudyFigureData`]); this module is the one place
//! that maps the statistics onto it:
//!
//! * **Points** (Figs 6, 8, 10, 13, 14): P_jam with its 95 % Wilson interval over the completed
//!   trials; N_p is the censored (geometric) maximum-likelihood mean — unjammed trials count as
//!   right-censored at their discharged count — with the standard deviation of the jammed
//!   trials' N_p as its bar; dn/dt and T*_jam are mean ± sd over the trials that have them.
//! * **Zones** (Fig. 7): φ_threshold / φ_critical per R (or per U_b) twice, from the data
//!   (bracketed by the neighbouring tested φ0; only where decided, i.e. inside the tested range)
//!   and from the Firth logistic fit (P = 0.05 and 0.95, delta-method 95 % interval).
//! * **ln N_p vs R** (Fig. 5): the censored means and their intervals with the least-squares line.
//! * **dn/dt_max** (Figs 9, 15): per group, with X(R) = R(R−1)^{5/2}/D_o in 1/mm and the fit
//!   through the origin of the first series over R.
//! * **Arch** (Fig. 17), **σ_con(x)** (Fig. 19, x in mm), **silo** (Appendix B) as analysed.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use jamflow_report::{
    write_report, ArchRow, Estimate, MeanSd as FigMeanSd, NpFitRow, NpPoint as FigNpPoint,
    PointRow, RateMaxFit, RateMaxRow, ReportMeta, ReportSummary, SiloRow, StressRow,
    StudyFigureData, ZoneAxis, ZoneRow,
};
use jamflow_study::stats::MeanSd;
use jamflow_study::zones::Boundary;

use crate::analysis::{analyse, write_tables, StudyAnalysis};

/// What [`report_dir`] wrote.
#[derive(Debug, Clone)]
pub struct StudyReport {
    pub analysis: StudyAnalysis,
    pub out: PathBuf,
    pub tables: Vec<PathBuf>,
    pub page: ReportSummary,
}

fn fig_msd(m: &Option<MeanSd>) -> Option<FigMeanSd> {
    m.as_ref().map(|m| FigMeanSd {
        mean: m.mean,
        sd: m.sd.unwrap_or(f64::NAN),
    })
}

/// A decided boundary with its bracket (an undecided one — beyond the tested range — is left
/// out of the figures; the tables keep it with its reason).
fn bracket(b: &Boundary) -> Option<Estimate> {
    b.value.filter(|_| b.decided).map(|v| Estimate {
        value: v,
        lo: b.bracket_lo.unwrap_or(f64::NAN),
        hi: b.bracket_hi.unwrap_or(f64::NAN),
    })
}

/// The figure data of an analysis (module docs for the choices).
pub fn figure_data(a: &StudyAnalysis) -> StudyFigureData {
    let mut d = StudyFigureData::default();
    for p in &a.points {
        if p.silo_diameter_m.is_some() {
            if let (Some(r), Some(q)) = (p.r_ratio, p.p_jam) {
                d.silo.push(SiloRow {
                    r,
                    n_trials: p.n_completed as u32,
                    n_jammed: p.n_jammed as u32,
                    p_jam: q.p,
                    p_lo: q.lo,
                    p_hi: q.hi,
                    discharged: fig_msd(&p.discharged),
                });
            }
            continue;
        }
        let (Some(r), Some(phi0), Some(ub), Some(q)) = (p.r_ratio, p.phi0, p.ub_m_s, p.p_jam)
        else {
            continue;
        };
        d.points.push(PointRow {
            r,
            phi0,
            ub,
            n_trials: p.n_completed as u32,
            n_jammed: p.n_jammed as u32,
            p_jam: q.p,
            p_lo: q.lo,
            p_hi: q.hi,
            n_p: p.n_p.mean.map(|mean| FigMeanSd {
                mean,
                sd: p
                    .n_p
                    .jammed_only
                    .as_ref()
                    .and_then(|m| m.sd)
                    .unwrap_or(f64::NAN),
            }),
            rate: fig_msd(&p.rate_per_s),
            t_star: fig_msd(&p.t_star_jam),
        });
    }
    // zones and dn/dt_max per group: orifice studies only (silo groups are in `a.silo`)
    let groups = if a.kind.silo { &[][..] } else { &a.groups[..] };
    for g in groups {
        // a group is labelled by R unless the study varies U_b only
        let by_ub = a.kind.varies_ub && !a.kind.varies_r;
        let (axis, value) = match (g.r_ratio, g.ub_m_s) {
            (_, Some(u)) if by_ub => (ZoneAxis::Ub, u),
            (Some(r), _) => (ZoneAxis::R, r),
            (None, Some(u)) => (ZoneAxis::Ub, u),
            (None, None) => continue,
        };
        d.zones.push(ZoneRow {
            axis,
            value,
            threshold: bracket(&g.zones.threshold),
            critical: bracket(&g.zones.critical),
            source: "data".into(),
        });
        if g.fit_phi_threshold.is_some() || g.fit_phi_critical.is_some() {
            let est = |x: &Option<jamflow_study::XAtP>| {
                x.map(|x| Estimate {
                    value: x.x,
                    lo: x.lo,
                    hi: x.hi,
                })
            };
            d.zones.push(ZoneRow {
                axis,
                value,
                threshold: est(&g.fit_phi_threshold),
                critical: est(&g.fit_phi_critical),
                source: "logistic fit".into(),
            });
        }
        if let (Some(rm), Some(r), Some(ub)) = (&g.rate_max, g.r_ratio, g.ub_m_s) {
            let d_o_mm = g.d_m.map_or(2.4, |dm| r * dm * 1e3);
            d.rate_max.push(RateMaxRow {
                r,
                ub,
                x_of_r: crate::analysis::x_of_r(r, d_o_mm),
                rate: FigMeanSd {
                    mean: rm.rate_per_s.mean,
                    sd: rm.rate_per_s.sd.unwrap_or(f64::NAN),
                },
            });
        }
    }
    for s in &a.np_vs_r {
        let (Some(phi0), Some(fit)) = (s.phi0, s.fit) else {
            continue;
        };
        d.np_fits.push(NpFitRow {
            phi0,
            slope: fit.slope,
            intercept: fit.intercept,
            r2: fit.r_squared,
            points: s
                .points
                .iter()
                .filter(|p| p.included)
                .filter_map(|p| {
                    p.mean.map(|m| FigNpPoint {
                        r: p.r_ratio,
                        mean: m,
                        lo: p.lo.unwrap_or(f64::NAN),
                        hi: p.hi.unwrap_or(f64::NAN),
                    })
                })
                .collect(),
        });
    }
    if let Some(fit) = a
        .rate_max
        .vs_x
        .iter()
        .find_map(|s| s.fit_through_origin.as_ref())
    {
        // the analysis fits against X in 1/m; the figure's X is in 1/mm
        d.rate_max_fit = Some(RateMaxFit {
            slope: fit.slope * 1e3,
            r2: fit.r_squared,
        });
    }
    for s in &a.arch {
        for p in &s.points {
            if let Some(m) = &p.a_per_m {
                d.arch.push(ArchRow {
                    ub: p.ub_m_s,
                    a: FigMeanSd {
                        mean: m.mean,
                        sd: m.sd.unwrap_or(f64::NAN),
                    },
                    n: p.n_jammed as u32,
                });
            }
        }
    }
    for s in &a.stress {
        let p = &a.points[s.point];
        d.stress.push(StressRow {
            label: p.label.replace(';', ", "),
            x_mm: s.x_m.iter().map(|x| x * 1e3).collect(),
            sigma_mean: s.sigma_mean_pa.clone(),
            sigma_sd: s
                .sigma_sd_pa
                .iter()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect(),
            n: s.n_trials as u32,
        });
    }
    if let Some(g) = a.silo.first() {
        if let (Some(lo), Some(hi)) = (g.r_all_jam.value, g.r_none_jam.value) {
            d.silo_bracket = Some((lo, hi));
        }
    }
    d
}

/// Analyse `dir`, write its tables to `out/tables/` and its report (figures, `report.html`,
/// `report.md`) to `out` (default `dir/report`).
pub fn report_dir(dir: &Path, out: Option<&Path>) -> Result<StudyReport> {
    let analysis = analyse(dir)?;
    let out = out.map_or_else(|| dir.join("report"), Path::to_path_buf);
    let tables_dir = out.join("tables");
    let tables = write_tables(&analysis, &tables_dir)
        .with_context(|| format!("cannot write the tables to {}", tables_dir.display()))?;
    let data = figure_data(&analysis);
    let rel = |p: &Path| {
        p.strip_prefix(&out)
            .unwrap_or(p)
            .display()
            .to_string()
            .replace('\\', "/")
    };
    let mut notes = vec![format!(
        "{} of {} trials recorded; {} points. N_p is the censored (geometric) maximum-likelihood \
         mean: an unjammed trial counts as right-censored at its discharged count; its bar is \
         the standard deviation of the jammed trials. P_jam bars are 95 % Wilson intervals; zone \
         boundaries are shown from the data (bracketed by the neighbouring tested φ0) and from the \
         Firth logistic fit (φ0 at P = 0.05 and 0.95, 95 % delta-method interval).",
        analysis.trials_recorded,
        analysis.trials_expected,
        analysis.points.len()
    )];
    notes.extend(analysis.notes.iter().cloned());
    let dir_s = dir.display().to_string();
    let meta = ReportMeta {
        title: format!("jamflow study report: {}", analysis.study),
        study: format!(
            "Study `{}` (id {}) in {}: axes {}; {} trials recorded of {}.",
            analysis.study,
            analysis.study_id,
            dir_s,
            analysis.axes.join(", "),
            analysis.trials_recorded,
            analysis.trials_expected
        ),
        commands: vec![
            format!("jamflow sweep STUDY --out {dir_s}"),
            format!("jamflow report {dir_s}"),
            format!("jamflow validate study {dir_s} --json"),
        ],
        notes,
        tables: tables
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .map(|p| {
                (
                    p.file_stem()
                        .map(|s| s.to_string_lossy().to_string())
                        .unwrap_or_default(),
                    rel(p),
                )
            })
            .collect(),
    };
    let page = write_report(&out, &data, &meta)
        .with_context(|| format!("cannot write the report to {}", out.display()))?;
    Ok(StudyReport {
        analysis,
        out,
        tables,
        page,
    })
}
