//! A small synthetic [`StudyFigureData`] shaped like the paper's results (made-up numbers, not
//! simulation output), for tests, the `study_report` example and a look at every figure's layout.

use crate::study_data::{
    ArchRow, Estimate, MeanSd, NpFitRow, NpPoint, PointRow, RateMaxFit, RateMaxRow, SiloRow,
    StressRow, StudyFigureData, ZoneAxis, ZoneRow,
};

/// Orifice diameter of the case, mm.
const D_O_MM: f64 = 2.4;

/// Smooth step 0 → 1 between `a` and `b`.
fn ramp(x: f64, a: f64, b: f64) -> f64 {
    ((x - a) / (b - a)).clamp(0.0, 1.0)
}

/// 95 % Wilson interval of `k` successes in `n`.
fn wilson(k: u32, n: u32) -> (f64, f64) {
    let (k, n, z) = (f64::from(k), f64::from(n), 1.96);
    let p = k / n;
    let den = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / den;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / den;
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// φ_threshold and φ_critical of the synthetic P_jam at size ratio `r`.
fn zone(r: f64) -> (f64, f64) {
    (0.08 * r - 0.05, 0.08 * r + 0.12)
}

fn point(r: f64, phi0: f64, ub: f64, n: u32) -> PointRow {
    let (thr, crit) = zone(r * (0.1 / ub).powf(0.1));
    let p = ramp(phi0, thr, crit);
    let k = (p * f64::from(n)).round() as u32;
    let (lo, hi) = wilson(k, n);
    let rate = 3000.0 * ub * (phi0 / 0.3).min(1.0) * (r - 1.0).max(0.1).powf(1.5);
    PointRow {
        r,
        phi0,
        ub,
        n_trials: n,
        n_jammed: k,
        p_jam: f64::from(k) / f64::from(n),
        p_lo: lo,
        p_hi: hi,
        n_p: Some(MeanSd {
            mean: 40.0 * (1.2 * r).exp() * (1.0 + phi0),
            sd: 30.0 * r * p.max(0.05),
        }),
        rate: Some(MeanSd {
            mean: rate,
            sd: 0.05 * rate + 40.0 * p,
        }),
        t_star: (k > 0).then(|| MeanSd {
            mean: 3.5 - 4.0 * (phi0 - thr).max(0.0),
            sd: 0.4,
        }),
    }
}

impl StudyFigureData {
    /// The synthetic data set (every figure drawable).
    pub fn example() -> Self {
        let rs = [1.2, 1.5, 2.0, 2.4, 2.8, 3.2];
        let phis: Vec<f64> = (1..=12).map(|i| 0.05 * f64::from(i)).collect();
        let ubs = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3];
        let mut points = Vec::new();
        for &r in &rs {
            for &phi in &phis {
                points.push(point(r, phi, 0.1, 10));
            }
        }
        for &ub in ubs.iter().filter(|&&u| u != 0.1) {
            for &phi in phis.iter().filter(|&&p| p <= 0.4) {
                points.push(point(2.4, phi, ub, 10));
            }
        }
        let r_zones = rs.iter().map(|&r| (ZoneAxis::R, r, zone(r)));
        let ub_zones = ubs
            .iter()
            .map(|&ub| (ZoneAxis::Ub, ub, zone(2.4 * (0.1 / ub).powf(0.1))));
        let zones = r_zones
            .chain(ub_zones)
            .map(|(axis, value, (t, c))| ZoneRow {
                axis,
                value,
                threshold: Some(Estimate {
                    value: t,
                    lo: t - 0.025,
                    hi: t + 0.025,
                }),
                critical: (c <= 0.6).then_some(Estimate {
                    value: c,
                    lo: c - 0.025,
                    hi: c + 0.025,
                }),
                source: String::new(),
            })
            .collect();
        let np_fits = [0.2, 0.4]
            .into_iter()
            .map(|phi0: f64| {
                let (a, b) = (1.2, (40.0 * (1.0 + phi0)).ln());
                NpFitRow {
                    phi0,
                    slope: a,
                    intercept: b,
                    r2: 0.97,
                    points: rs
                        .iter()
                        .map(|&r| {
                            let m = (a * r + b).exp() * (1.0 + 0.1 * (7.0 * r).sin());
                            NpPoint {
                                r,
                                mean: m,
                                lo: 0.7 * m,
                                hi: 1.3 * m,
                            }
                        })
                        .collect(),
                }
            })
            .collect();
        let x_of = |r: f64| r * (r - 1.0).powf(2.5) / D_O_MM;
        let slope = 900.0;
        let mut rate_max: Vec<RateMaxRow> = rs
            .iter()
            .map(|&r| RateMaxRow {
                r,
                ub: 0.2,
                x_of_r: x_of(r),
                rate: MeanSd {
                    mean: slope * x_of(r) + 20.0,
                    sd: 25.0,
                },
            })
            .collect();
        rate_max.extend(ubs.iter().map(|&ub| RateMaxRow {
            r: 2.4,
            ub,
            x_of_r: x_of(2.4),
            rate: MeanSd {
                mean: 2600.0 * (1.0 - (-ub / 0.12).exp()),
                sd: 60.0,
            },
        }));
        let arch = ubs
            .iter()
            .map(|&ub| ArchRow {
                ub,
                a: MeanSd {
                    mean: 900.0 - 1200.0 * ub,
                    sd: 80.0,
                },
                n: 8,
            })
            .collect();
        let stress = [0.1, 0.2, 0.3]
            .into_iter()
            .map(|ub: f64| {
                let x: Vec<f64> = (0..=40).map(|i| 30.0 + 0.5 * f64::from(i)).collect();
                let m: Vec<f64> = x
                    .iter()
                    .map(|&x| {
                        ub * 4000.0 * ((x - 30.0) / 20.0) + if x > 47.5 { ub * 6000.0 } else { 0.0 }
                    })
                    .collect();
                let sd = m.iter().map(|v| 0.15 * v + 20.0).collect();
                StressRow {
                    label: format!("U_b = {ub} m/s"),
                    x_mm: x,
                    sigma_mean: m,
                    sigma_sd: sd,
                    n: 6,
                }
            })
            .collect();
        let silo = [4.0, 4.4, 4.7, 4.85, 4.88, 5.0, 5.3]
            .into_iter()
            .map(|r: f64| {
                let p = 1.0 - ramp(r, 4.6, 4.95);
                let k = (p * 10.0).round() as u32;
                let (lo, hi) = wilson(k, 10);
                SiloRow {
                    r,
                    n_trials: 10,
                    n_jammed: k,
                    p_jam: f64::from(k) / 10.0,
                    p_lo: lo,
                    p_hi: hi,
                    discharged: Some(MeanSd {
                        mean: 50.0 * (2.0 * (r - 3.5)).exp(),
                        sd: 40.0,
                    }),
                }
            })
            .collect();
        Self {
            points,
            plane_ub: None,
            ub_study_r: None,
            zones,
            np_fits,
            rate_max,
            rate_max_fit: Some(RateMaxFit { slope, r2: 0.99 }),
            arch,
            stress,
            silo,
            silo_bracket: Some((4.85, 5.0)),
        }
    }
}
