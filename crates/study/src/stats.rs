//! Statistics over seeds.
//!
//! SPEC §4, "Aggregates over seeds": *P_jam with a 95 % Wilson interval, … mean ± sd of N_p, dn/dt,
//! T*_jam; ln N_p vs R fit (slope, R²); dn/dt_max against X(R)*. V30/V31 ask for fits through the
//! origin and V34 for a Spearman ρ; both are here too.

use serde::{Deserialize, Serialize};

/// z for a two-sided 95 % interval (Φ⁻¹(0.975)).
pub const Z95: f64 = 1.959_963_984_540_054;

/// A proportion k/n with its Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Proportion {
    pub k: u64,
    pub n: u64,
    /// k/n.
    pub p: f64,
    /// Wilson interval bounds.
    pub lo: f64,
    pub hi: f64,
    /// z used (1.96 for 95 %).
    pub z: f64,
}

/// Wilson score interval for k successes in n trials at the given z (use [`Z95`]):
/// centre (p̂ + z²/2n)/(1 + z²/n), half-width z/(1 + z²/n)·sqrt(p̂(1−p̂)/n + z²/4n²).
/// None for n = 0 or k > n.
pub fn wilson_interval(k: u64, n: u64, z: f64) -> Option<Proportion> {
    if n == 0 || k > n {
        return None;
    }
    let nf = n as f64;
    let p = k as f64 / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Some(Proportion {
        k,
        n,
        p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
        z,
    })
}

/// Mean and sample standard deviation (n − 1 in the denominator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    pub n: usize,
    pub mean: f64,
    /// None for n = 1.
    pub sd: Option<f64>,
}

/// Mean ± sample sd; None for an empty slice.
pub fn mean_sd(xs: &[f64]) -> Option<MeanSd> {
    if xs.is_empty() {
        return None;
    }
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    let sd = (n > 1).then(|| {
        let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
        (ss / (n as f64 - 1.0)).sqrt()
    });
    Some(MeanSd { n, mean, sd })
}

/// Least-squares line y = slope·x + intercept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    pub slope: f64,
    pub intercept: f64,
    /// Coefficient of determination. For [`line_fit`]: 1 − SS_res/SS_tot (about the mean; 1 when
    /// all y are equal and fitted exactly). For [`line_fit_through_origin`]: the uncentred
    /// 1 − SS_res/Σy², the usual convention for a model without intercept.
    pub r_squared: f64,
    /// Standard error of the slope, sqrt(SS_res/(n − p)/S_xx); None when n ≤ p (p = number of
    /// fitted parameters).
    pub slope_stderr: Option<f64>,
    pub n: usize,
}

/// Ordinary least-squares line fit; None if fewer than 2 points, lengths differ, or all x equal.
pub fn line_fit(xs: &[f64], ys: &[f64]) -> Option<LineFit> {
    let n = xs.len();
    if n < 2 || ys.len() != n {
        return None;
    }
    let nf = n as f64;
    let mx = xs.iter().sum::<f64>() / nf;
    let my = ys.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&x, &y) in xs.iter().zip(ys) {
        let (dx, dy) = (x - mx, y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = xs
        .iter()
        .zip(ys)
        .map(|(&x, &y)| {
            let r = y - (slope * x + intercept);
            r * r
        })
        .sum();
    let r_squared = r2(ss_res, syy);
    let slope_stderr = (n > 2).then(|| (ss_res / (nf - 2.0) / sxx).sqrt());
    Some(LineFit {
        slope,
        intercept,
        r_squared,
        slope_stderr,
        n,
    })
}

/// Least-squares line through the origin, y = slope·x (V30, V31); intercept = 0 and R² uncentred.
/// None if empty, lengths differ, or all x are 0.
pub fn line_fit_through_origin(xs: &[f64], ys: &[f64]) -> Option<LineFit> {
    let n = xs.len();
    if n < 1 || ys.len() != n {
        return None;
    }
    let sxx: f64 = xs.iter().map(|x| x * x).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| x * y).sum();
    let syy: f64 = ys.iter().map(|y| y * y).sum();
    let slope = sxy / sxx;
    let ss_res: f64 = xs
        .iter()
        .zip(ys)
        .map(|(&x, &y)| (y - slope * x) * (y - slope * x))
        .sum();
    Some(LineFit {
        slope,
        intercept: 0.0,
        r_squared: r2(ss_res, syy),
        slope_stderr: (n > 1).then(|| (ss_res / (n as f64 - 1.0) / sxx).sqrt()),
        n,
    })
}

fn r2(ss_res: f64, ss_tot: f64) -> f64 {
    if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else if ss_res <= 1e-300 {
        1.0
    } else {
        0.0
    }
}

/// Spearman rank correlation ρ (ties get their mean rank); None if fewer than 2 points, lengths
/// differ, or one variable is constant.
pub fn spearman(xs: &[f64], ys: &[f64]) -> Option<f64> {
    if xs.len() < 2 || xs.len() != ys.len() {
        return None;
    }
    let rx = ranks(xs);
    let ry = ranks(ys);
    let n = rx.len() as f64;
    let mx = rx.iter().sum::<f64>() / n;
    let my = ry.iter().sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxx += (a - mx) * (a - mx);
        sxy += (a - mx) * (b - my);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    Some(sxy / (sxx * syy).sqrt())
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean_rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean_rank;
        }
        i = j + 1;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    // Wilson for 3/10 by hand: p̂ = 0.3, z² = 3.841459, 1 + z²/n = 1.3841459;
    // centre = (0.3 + 0.1920729)/1.3841459 = 0.3555066;
    // half = 1.959964/1.3841459 · sqrt(0.021 + 0.0096036) = 1.4160159 · 0.1749389 = 0.2477153;
    // interval [0.1077913, 0.6032219] (python3: 0.10779126740630099, 0.6032218525388546).
    #[test]
    fn wilson_three_of_ten_matches_hand_computation() {
        let p = wilson_interval(3, 10, Z95).unwrap();
        assert_eq!(p.p, 0.3);
        assert!((p.lo - 0.10779126740630099).abs() < 1e-12, "{p:?}");
        assert!((p.hi - 0.6032218525388546).abs() < 1e-12, "{p:?}");
    }
}
