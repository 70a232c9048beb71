//! Syamlal–O'Brien drag, in the corrected form of SPEC §3 (the law of the reference paper).
//!
//! Sources:
//! * M. Syamlal, T. J. O'Brien (1989), "Computer simulation of bubbles in a fluidized bed",
//!   AIChE Symposium Series 85(270), 22–31; written out in M. Syamlal, W. Rogers, T. J. O'Brien
//!   (1993), "MFIX documentation: Theory guide", DOE/METC-94/1004, U.S. Department of Energy,
//!   Morgantown (the form SediFoam's `dragModels/SyamlalOBrien` implements).
//! * The terminal-velocity ratio V_r is the Garside–Al-Dibouni fit: J. Garside, M. R. Al-Dibouni
//!   (1977), "Velocity-voidage relationships for fluidization and sedimentation in solid–liquid
//!   systems", Ind. Eng. Chem. Process Des. Dev. 16(2), 206–214; the single-sphere curve is
//!   Dalla Valle's: J. M. Dalla Valle (1948), *Micromeritics*, 2nd ed., Pitman, London.
//! * As used by H. Sun, S. Xu, X. Pan, L. Shi, X. Geng, Y. Cai (2019), Int. J. Multiphase Flow,
//!   doi 10.1016/j.ijmultiphaseflow.2019.01.017, Eqs. 7–9, with the four typos corrected (SPEC §3).
//!
//! The law (SPEC §3, exactly):
//!
//! ```text
//! Re  = |u_r| d/ν                               (interstitial slip, no φ_f)
//! A   = φ_f^4.14,   B = 0.8 φ_f^1.28 (φ_f ≤ 0.85) or φ_f^2.65 (φ_f > 0.85)
//! V_r = ½ [A − 0.06 Re + √((0.06 Re)² + 0.12 Re (2B − A) + A²)]
//! C_d = (0.63 + 4.8 √(V_r/Re))²
//! J_d = ¾ C_d ρ_f |u_r|/(d V_r²),     F_drag = J_d φ_f V_p u_r
//! ```
//!
//! **Evaluation.** With |u_r| = Re ν/d and C_d Re = (0.63 √Re + 4.8 √V_r)², the code evaluates
//! the algebraically identical J_d = ¾ ρ_f ν (0.63 √Re + 4.8 √V_r)²/(d² V_r²), finite at Re = 0
//! where it is the SPEC low-Re limit 17.28 ρ_f ν/(d² V_r) with V_r = A (C_d → 23.04 V_r/Re). V_r
//! is evaluated without cancellation: for x = 0.06 Re > A it uses
//! V_r = 2xB/(√(…) + x − A), the same number (the square root minus (x − A) is 4xB/(√(…) + x − A)).
//! V_r increases from A (Re → 0) to B (Re → ∞).
//!
//! **Limits.** φ_f = 1 gives V_r = 1 and Dalla Valle's C_d for every Re; its Stokes limit is
//! 23.04/Re, so the dilute low-Re drag is 0.96 × 3π μ d u_r (Dalla Valle's fit is 4 % below Stokes).
//! In a packed bed, φ_s J_d u_r with u_r = U/φ_f is within a few per cent of Ergun for
//! U ≥ 0.1 m/s at d = 1 mm (validation target V7).

use super::{clamp_phi_f, Carrier, DragLaw};

/// Syamlal–O'Brien (SPEC §3 corrected form). Case-file name `syamlal_obrien`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SyamlalObrien;

/// The Garside–Al-Dibouni constants (A, B) at fluid fraction φ_f (clamped to (0, 1]).
pub fn a_b(phi_f: f64) -> (f64, f64) {
    let phi = clamp_phi_f(phi_f);
    let a = phi.powf(4.14);
    let b = if phi <= 0.85 {
        0.8 * phi.powf(1.28)
    } else {
        phi.powf(2.65)
    };
    (a, b)
}

/// Terminal-velocity ratio V_r(φ_f, Re), evaluated without cancellation at large Re.
pub fn vr(phi_f: f64, re: f64) -> f64 {
    let (a, b) = a_b(phi_f);
    let x = 0.06 * re.abs();
    if x <= a {
        let s = (x * x + 2.0 * x * (2.0 * b - a) + a * a).sqrt();
        0.5 * (a - x + s)
    } else {
        // (x − A)² + 4xB = x² + 2x(2B − A) + A², so √(…) − (x − A) = 4xB/(√(…) + x − A)
        let xa = x - a;
        let s = (xa * xa + 4.0 * x * b).sqrt();
        2.0 * x * b / (s + xa)
    }
}

/// The V8 table of the validation targets: (φ_f, Re, V_r, C_d), the table's C_d with 4–5
/// significant digits.
pub const V8_TABLE: [(f64, f64, f64, f64); 7] = [
    (1.0, 1.0, 1.0, 29.485),
    (1.0, 100.0, 1.0, 1.2321),
    (0.9, 10.0, 0.69732, 3.6006),
    (0.8, 10.0, 0.50763, 2.9291),
    (0.5, 10.0, 0.24937, 1.9265),
    (0.48, 208.33, 0.30633, 0.6627),
    (0.6, 50.0, 0.38262, 1.1023),
];

/// (V_r, C_d) at (φ_f, Re): the SPEC §3 / V8 check pair. C_d = (0.63 + 4.8 √(V_r/Re))² diverges
/// as Re → 0 and is +∞ at Re = 0 exactly (use [`SyamlalObrien::coefficient`], which is finite).
pub fn vr_cd(phi_f: f64, re: f64) -> (f64, f64) {
    let v = vr(phi_f, re);
    let s = 0.63 + 4.8 * (v / re.abs()).sqrt();
    (v, s * s)
}

/// The SPEC low-Re limit of J_d: 17.28 ρ_f ν/(d² A), A = φ_f^4.14 (kg m⁻³ s⁻¹).
pub fn low_re_coefficient(phi_f: f64, d: f64, fluid: Carrier) -> f64 {
    let (a, _) = a_b(phi_f);
    17.28 * fluid.rho * fluid.nu / (d * d * a)
}

impl DragLaw for SyamlalObrien {
    fn name(&self) -> &'static str {
        "syamlal_obrien"
    }

    fn reference(&self) -> &'static str {
        "Syamlal & O'Brien (1989) AIChE Symp. Ser. 85(270), 22-31; corrected form of SPEC §3"
    }

    fn coefficient(&self, phi_f: f64, slip: f64, d: f64, fluid: Carrier) -> f64 {
        let re = slip.abs() * d / fluid.nu;
        let v = vr(phi_f, re);
        let s = 0.63 * re.sqrt() + 4.8 * v.sqrt(); // √(C_d Re)
        0.75 * fluid.rho * fluid.nu * s * s / (d * d * v * v)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    /// The published (typo-corrected) form, literally: ¾ C_d ρ_f u/(d V_r²) with C_d from vr_cd.
    fn published_jd(phi: f64, u: f64, d: f64, f: Carrier) -> f64 {
        let re = u * d / f.nu;
        let (a, b) = a_b(phi);
        let x = 0.06 * re;
        let v = 0.5 * (a - x + (x * x + 0.12 * re * (2.0 * b - a) + a * a).sqrt());
        let cd = (0.63 + 4.8 * (v / re).sqrt()).powi(2);
        0.75 * cd * f.rho * u / (d * v * v)
    }

    #[test]
    fn syamlal_obrien_matches_v8_table_to_1e_4() {
        for (phi, re, v_expect, cd_expect) in V8_TABLE {
            let (v, cd) = vr_cd(phi, re);
            assert!(
                rel(v, v_expect) < 1e-4,
                "V_r({phi},{re}) = {v}, table {v_expect}"
            );
            assert!(
                rel(cd, cd_expect) < 1e-4,
                "C_d({phi},{re}) = {cd}, table {cd_expect}"
            );
        }
        // (0.5, 1e-6): V_r → A = 0.05672; (0.5, 1e6): V_r → B = 0.32943, C_d 0.4004
        let (a, b) = a_b(0.5);
        assert!(
            rel(a, 0.05672) < 1e-4 && rel(b, 0.32943) < 1e-4,
            "A={a} B={b}"
        );
        let (v, _) = vr_cd(0.5, 1e-6);
        assert!(
            rel(v, 0.05672) < 1e-4 && rel(v, a) < 1e-5,
            "V_r(0.5,1e-6) = {v}"
        );
        let (v, cd) = vr_cd(0.5, 1e6);
        assert!(
            rel(v, 0.32943) < 1e-4 && rel(v, b) < 1e-4,
            "V_r(0.5,1e6) = {v}"
        );
        assert!(rel(cd, 0.4004) < 1e-4, "C_d(0.5,1e6) = {cd}");
    }

    #[test]
    fn syamlal_obrien_at_phi_f_one_is_dalla_valle_for_every_re() {
        let mut re = 1e-8;
        while re < 1e9 {
            let (v, cd) = vr_cd(1.0, re);
            assert!((v - 1.0).abs() < 1e-14, "V_r(1, {re}) = {v}");
            assert!(rel(cd, super::super::dalla_valle_cd(re)) < 1e-13);
            re *= 3.7;
        }
    }

    #[test]
    fn syamlal_obrien_vr_rises_monotonically_from_a_to_b_without_cancellation() {
        for &phi in &[0.3, 0.45, 0.6, 0.8, 0.85, 0.9, 0.99] {
            let (a, b) = a_b(phi);
            assert!(b > a);
            let mut prev = a;
            let mut re = 1e-10;
            while re < 1e16 {
                let v = vr(phi, re);
                assert!(
                    v >= prev * (1.0 - 1e-15) && v <= b * (1.0 + 1e-15),
                    "φ={phi} Re={re}: {v}"
                );
                prev = v;
                re *= 2.0;
            }
            assert!(rel(vr(phi, 1e-12), a) < 1e-9);
            assert!(
                rel(vr(phi, 1e15), b) < 1e-9,
                "high-Re limit lost: {}",
                vr(phi, 1e15)
            );
            // same numbers as the naive formula where that one is accurate
            for &re in &[1e-3, 0.3, 1.0, 7.0, 42.0, 300.0, 2e3] {
                let x = 0.06 * re;
                let naive = 0.5 * (a - x + (x * x + 2.0 * x * (2.0 * b - a) + a * a).sqrt());
                assert!(rel(vr(phi, re), naive) < 1e-12, "φ={phi} Re={re}");
            }
        }
        // the B switch at φ_f = 0.85 is (nearly) continuous: 0.64975 vs 0.65007
        let (_, b_lo) = a_b(0.85);
        let (_, b_hi) = a_b(0.85 + 1e-12);
        assert!(rel(b_lo, 0.649750) < 1e-5 && rel(b_hi, 0.650070) < 1e-5);
    }

    #[test]
    fn syamlal_obrien_coefficient_equals_the_published_three_quarter_cd_form() {
        let d = 1e-3;
        for &phi in &[0.3, 0.48, 0.6, 0.85, 0.9, 1.0] {
            for &u in &[1e-5, 1e-3, 0.02, 0.2083, 0.5, 3.0] {
                let j = SyamlalObrien.coefficient(phi, u, d, WATER);
                assert!(
                    rel(j, published_jd(phi, u, d, WATER)) < 1e-12,
                    "φ={phi} u={u}"
                );
            }
        }
        // MFIX β = J_d φ_f φ_s against the numbers in sedifoam-algorithm.md §3 (φ_f 0.49, 1 mm)
        for (re, beta) in [(400.0, 4.355e5), (200.0, 2.555e5), (0.1, 7.91e4)] {
            let u = re * WATER.nu / d;
            let b = SyamlalObrien.coefficient(0.49, u, d, WATER) * 0.49 * 0.51;
            assert!(rel(b, beta) < 1e-3, "Re={re}: β = {b}");
        }
    }

    #[test]
    fn syamlal_obrien_low_re_limit_is_17_28_rho_nu_over_d2_a() {
        for &phi in &[0.35, 0.5, 0.8, 0.9, 1.0] {
            for &d in &[1e-4, 1e-3, 3e-3] {
                let j0 = SyamlalObrien.coefficient(phi, 0.0, d, WATER);
                let lim = 17.28 * WATER.rho * WATER.nu / (d * d * phi.powf(4.14));
                assert!(rel(j0, lim) < 1e-14, "φ={phi}: {j0} vs {lim}");
                assert!(rel(j0, low_re_coefficient(phi, d, WATER)) < 1e-14);
                // and the published form tends to it
                let u = 1e-9 * WATER.nu / d; // Re = 1e-9
                assert!(rel(published_jd(phi, u, d, WATER), lim) < 1e-3);
            }
        }
    }

    #[test]
    fn syamlal_obrien_dilute_stokes_limit_is_dalla_valle_0_96_of_stokes() {
        // φ_f → 1, Re → 0: F → (23.04/24) 3π μ d u_r, Dalla Valle's own 4 % Stokes deficit.
        for &d in &[1e-4, 1e-3] {
            let r = SyamlalObrien.coefficient(1.0, 0.0, d, WATER) / stokes_jd(1.0, d, WATER);
            assert!(rel(r, 0.96) < 1e-14, "{r}");
            let u = 1e-8 * WATER.nu / d;
            let r = SyamlalObrien.coefficient(1.0, u, d, WATER) / stokes_jd(1.0, d, WATER);
            assert!(rel(r, 0.96) < 1e-3, "{r}");
            let r = SyamlalObrien.coefficient(1.0 - 1e-9, 0.0, d, WATER)
                / stokes_jd(1.0 - 1e-9, d, WATER);
            assert!(rel(r, 0.96) < 1e-7, "{r}");
        }
    }
}
