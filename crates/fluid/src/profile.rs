//! Analytic inlet profiles and the laminar rectangular-duct series solution.

use std::f64::consts::PI;

/// Odd terms kept in the series (error in face means < 1e-10 relative).
const N_TERMS: usize = 1500;

/// Mean velocity of the rectangular-duct series per unit (−dp/dx)/μ, half-widths a (y), b (z):
/// U_m = a²/3 [1 − 192 a/(π⁵ b) Σ tanh(nπb/2a)/n⁵].
pub fn duct_mean_coeff(a: f64, b: f64) -> f64 {
    let mut s = 0.0;
    for m in 0..N_TERMS {
        let n = (2 * m + 1) as f64;
        s += (n * PI * b / (2.0 * a)).tanh() / n.powi(5);
    }
    a * a / 3.0 * (1.0 - 192.0 * a / (PI.powi(5) * b) * s)
}

/// sinh(x)/cosh(bb) for |x| ≤ bb without overflow.
fn sinh_over_cosh(x: f64, bb: f64) -> f64 {
    ((x - bb).exp() - (-x - bb).exp()) / (1.0 + (-2.0 * bb).exp())
}
fn cosh_over_cosh(x: f64, bb: f64) -> f64 {
    ((x.abs() - bb).exp() + (-x.abs() - bb).exp()) / (1.0 + (-2.0 * bb).exp())
}

/// Series velocity per unit (−dp/dx)/μ at (y, z) measured from the duct axis.
pub fn duct_velocity_coeff(a: f64, b: f64, y: f64, z: f64) -> f64 {
    let mut s = 0.0;
    for m in 0..N_TERMS {
        let n = (2 * m + 1) as f64;
        let k = n * PI / (2.0 * a);
        let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
        s += sign / n.powi(3) * (1.0 - cosh_over_cosh(k * z, k * b)) * (k * y).cos();
    }
    16.0 * a * a / PI.powi(3) * s
}

/// Exact average of the series velocity (per unit (−dp/dx)/μ) over [y1,y2]×[z1,z2] (axis-centred coordinates).
pub fn duct_face_average_coeff(a: f64, b: f64, y1: f64, y2: f64, z1: f64, z2: f64) -> f64 {
    let mut s = 0.0;
    for m in 0..N_TERMS {
        let n = (2 * m + 1) as f64;
        let k = n * PI / (2.0 * a);
        let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
        let cy = ((k * y2).sin() - (k * y1).sin()) / (k * (y2 - y1));
        let cz =
            1.0 - (sinh_over_cosh(k * z2, k * b) - sinh_over_cosh(k * z1, k * b)) / (k * (z2 - z1));
        s += sign / n.powi(3) * cy * cz;
    }
    16.0 * a * a / PI.powi(3) * s
}

/// u_max / u_mean of the exact square-duct solution (2.0963).
pub fn square_duct_umax_ratio() -> f64 {
    duct_velocity_coeff(1.0, 1.0, 0.0, 0.0) / duct_mean_coeff(1.0, 1.0)
}

/// Darcy f·Re of the exact rectangular duct (56.91 for a square): f Re = 2 D_h² / U_m-coefficient... .
pub fn duct_darcy_f_re(a: f64, b: f64) -> f64 {
    let dh = 4.0 * (2.0 * a) * (2.0 * b) / (2.0 * (2.0 * a + 2.0 * b));
    // f = G D_h / (½ ρ U²), Re = U D_h/ν, U = G·coeff/μ  →  f Re = 2 D_h² / coeff
    2.0 * dh * dh / duct_mean_coeff(a, b)
}

/// Average of (1 − s²) over [s1, s2].
pub fn parabola_average(s1: f64, s2: f64) -> f64 {
    1.0 - (s2.powi(3) - s1.powi(3)) / (3.0 * (s2 - s1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_reproduces_shah_london_constants() {
        assert!(
            (square_duct_umax_ratio() - 2.0963).abs() < 1e-4,
            "{}",
            square_duct_umax_ratio()
        );
        assert!(
            (duct_darcy_f_re(1.0, 1.0) - 56.91).abs() < 0.01,
            "{}",
            duct_darcy_f_re(1.0, 1.0)
        );
    }

    #[test]
    fn face_averages_sum_to_the_mean() {
        let (a, b) = (1.0, 1.0);
        let n = 7;
        let h = 2.0 / n as f64;
        let mut s = 0.0;
        for j in 0..n {
            for k in 0..n {
                let (y1, z1) = (-1.0 + j as f64 * h, -1.0 + k as f64 * h);
                s += duct_face_average_coeff(a, b, y1, y1 + h, z1, z1 + h);
            }
        }
        let mean = s / (n * n) as f64;
        assert!(
            (mean / duct_mean_coeff(a, b) - 1.0).abs() < 1e-9,
            "{}",
            mean / duct_mean_coeff(a, b)
        );
    }
}
