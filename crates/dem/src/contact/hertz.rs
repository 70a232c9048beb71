//! Hertz–Mindlin (no-slip) contact with viscoelastic damping and Coulomb cap.
//!
//! Normal: F_n = (4/3) E* √R* δ^{3/2} − 2√(5/6) β √(S_n m*) v_n, S_n = 2E*√(R*δ);
//! tangential: incremental spring k_t = S_t = 8 G* √(R*δ) on the shear history with damping
//! −2√(5/6) β √(S_t m*) v_t, capped at μ|F_n| exactly as the Hooke model does.
//! β = ln e / √(ln² e + π²). References: Hertz (1882); Mindlin & Deresiewicz (1953);
//! Tsuji, Tanaka & Ishida, Powder Technol. 71 (1992) 239; the same form as LIGGGHTS
//! `model hertz` / `tangential history`.
//!
//! Contact duration of the undamped normal impact (SPEC V6):
//! t_c = 2.87 (m*² / (R* E*² v))^{1/5}.

use super::{ContactForce, ContactModel, Kin};
use jamflow_core::vec3::V3;

#[derive(Debug, Clone, Copy)]
pub struct HertzMindlin {
    /// Effective Young's modulus E* = E / (2(1 − ν²)) for two equal materials (Pa).
    pub e_star: f64,
    /// Effective shear modulus G* = E / (4(2 − ν)(1 + ν)) for two equal materials (Pa).
    pub g_star: f64,
    /// β = ln e / √(ln² e + π²) (≤ 0).
    pub beta: f64,
    pub mu: f64,
}

impl HertzMindlin {
    /// From Young's modulus E (Pa), Poisson ratio ν, restitution e and friction μ.
    pub fn new(youngs: f64, poisson: f64, restitution: f64, mu: f64) -> Self {
        let e_star = youngs / (2.0 * (1.0 - poisson * poisson));
        let g = youngs / (2.0 * (1.0 + poisson));
        let g_star = g / (2.0 * (2.0 - poisson));
        let l = restitution.ln();
        let beta = if restitution >= 1.0 {
            0.0
        } else {
            l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
        };
        HertzMindlin {
            e_star,
            g_star,
            beta,
            mu,
        }
    }

    /// Undamped Hertz contact duration for an impact at relative normal speed `v`.
    pub fn contact_time(&self, meff: f64, reff: f64, v: f64) -> f64 {
        2.87 * (meff * meff / (reff * self.e_star * self.e_star * v)).powf(0.2)
    }

    /// Undamped maximum overlap for an impact at relative normal speed `v`.
    pub fn max_overlap(&self, meff: f64, reff: f64, v: f64) -> f64 {
        (15.0 * meff * v * v / (16.0 * self.e_star * reff.sqrt())).powf(0.4)
    }
}

const SQRT_5_6: f64 = 0.912_870_929_175_276_8;

impl ContactModel for HertzMindlin {
    #[inline(always)]
    fn force(&self, k: &Kin, shear: &mut V3, dt: f64, update: bool) -> ContactForce {
        let [delx, dely, delz] = k.del;
        let r = k.rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = 1.0 / k.rsq;
        let radsum = k.radi + k.radj;
        let delta = radsum - r;
        // flat wall: radj = 0 means infinite radius → R* = R_i
        let reff = if k.radj > 0.0 {
            k.radi * k.radj / radsum
        } else {
            k.radi
        };
        let sqrt_rd = (reff * delta).sqrt();
        let sn = 2.0 * self.e_star * sqrt_rd;
        let st = 8.0 * self.g_star * sqrt_rd;
        let meff = k.meff;
        let gn = -2.0 * SQRT_5_6 * self.beta * (sn * meff).sqrt();
        let gt = -2.0 * SQRT_5_6 * self.beta * (st * meff).sqrt();

        let [vr1, vr2, vr3] = k.vr;
        let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
        let vt = [
            vr1 - delx * vnnr * rsqinv,
            vr2 - dely * vnnr * rsqinv,
            vr3 - delz * vnnr * rsqinv,
        ];
        let wr = [
            (k.radi * k.wi[0] + k.radj * k.wj[0]) * rinv,
            (k.radi * k.wi[1] + k.radj * k.wj[1]) * rinv,
            (k.radi * k.wi[2] + k.radj * k.wj[2]) * rinv,
        ];
        // normal: elastic (4/3)E*√R* δ^{3/2} = (2/3) S_n δ, divided by r like LAMMPS's ccel
        let ccel = ((2.0 / 3.0) * sn * delta - gn * vnnr * rinv) * rinv;
        let vtr = [
            vt[0] - (delz * wr[1] - dely * wr[2]),
            vt[1] - (delx * wr[2] - delz * wr[0]),
            vt[2] - (dely * wr[0] - delx * wr[1]),
        ];
        if update {
            for a in 0..3 {
                shear[a] += vtr[a] * dt;
            }
            let rsht = (shear[0] * delx + shear[1] * dely + shear[2] * delz) * rsqinv;
            shear[0] -= rsht * delx;
            shear[1] -= rsht * dely;
            shear[2] -= rsht * delz;
        }
        let shrmag = (shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2]).sqrt();
        let mut fs = [
            -(st * shear[0] + gt * vtr[0]),
            -(st * shear[1] + gt * vtr[1]),
            -(st * shear[2] + gt * vtr[2]),
        ];
        let fsm = (fs[0] * fs[0] + fs[1] * fs[1] + fs[2] * fs[2]).sqrt();
        let fnmax = self.mu * (ccel * r).abs();
        if fsm > fnmax {
            if shrmag != 0.0 && st > 0.0 {
                let ratio = fnmax / fsm;
                for a in 0..3 {
                    let c = gt * vtr[a] / st;
                    shear[a] = ratio * (shear[a] + c) - c;
                    fs[a] *= ratio;
                }
            } else {
                fs = [0.0; 3];
            }
        }
        ContactForce {
            f: [
                delx * ccel + fs[0],
                dely * ccel + fs[1],
                delz * ccel + fs[2],
            ],
            tor: [
                rinv * (dely * fs[2] - delz * fs[1]),
                rinv * (delz * fs[0] - delx * fs[2]),
                rinv * (delx * fs[1] - dely * fs[0]),
            ],
            fn_mag: ccel * r,
        }
    }

    fn max_gamma_n(&self, _meff_min: f64) -> f64 {
        // Hertz damping rate γ = gn/m* grows with √δ; bounded by the time-step rule on t_c.
        0.0
    }
}
