//! Linear spring–dashpot with tangential history and Coulomb cap: LAMMPS
//! `pair_style gran/hooke/history kn kt γn γt μ 1` and `fix wall/gran hooke/history`
//! (Silbert et al., Phys. Rev. E 64, 051302 (2001); LAMMPS `pair_gran_hooke_history.cpp`).
//!
//! The order of operations follows LAMMPS so that trajectories agree to round-off:
//! 1. v_n = (vr·del) del / r², v_t = vr − v_n, wr = (R_i ω_i + R_j ω_j)/r;
//! 2. F_n/r = k_n (R_i + R_j − r)/r − m_eff γ_n (vr·del)/r²   (`ccel`);
//! 3. v_tr = v_t − del × wr (relative tangential velocity at the contact);
//! 4. shear += v_tr Δt, then shear −= (shear·del) del / r² (rotation onto the tangent plane);
//! 5. F_t = −(k_t shear + m_eff γ_t v_tr); if |F_t| > μ |ccel·r|, the shear is reset so that the
//!    spring holds the capped force: shear = (F_cap/|F_t|)(shear + m_eff γ_t v_tr/k_t) − m_eff γ_t v_tr/k_t,
//!    and F_t is scaled by F_cap/|F_t|;
//! 6. F_i = del·ccel + F_t; tor = (del × F_t)/r, T_i = −R_i tor, T_j = −R_j tor.
//!
//! Units: k in N/m, γ in 1/s (SPEC §1: the paper's "N/m" for γ is a typo).

use super::{zeta_for_restitution, ContactForce, ContactModel, Damping, Kin};
use jamflow_core::vec3::V3;

/// Parameters of the Hooke model with history.
#[derive(Debug, Clone, Copy)]
pub struct HookeHistory {
    pub kn: f64,
    pub kt: f64,
    pub gamma_n: f64,
    pub gamma_t: f64,
    pub mu: f64,
    pub damping: Damping,
    /// 2ζ for the restitution mode (γ_n = 2ζ √(k_n/m_eff)); unused in `gamma` mode.
    two_zeta: f64,
    /// γ_t/γ_n of the literal values, used to derive γ_t in restitution mode.
    gt_over_gn: f64,
}

impl HookeHistory {
    pub fn new(kn: f64, kt: f64, gamma_n: f64, gamma_t: f64, mu: f64, damping: Damping) -> Self {
        let two_zeta = match damping {
            Damping::Gamma => 0.0,
            Damping::Restitution { e } => 2.0 * zeta_for_restitution(e),
        };
        let gt_over_gn = if gamma_n > 0.0 {
            gamma_t / gamma_n
        } else {
            0.5
        };
        HookeHistory {
            kn,
            kt,
            gamma_n,
            gamma_t,
            mu,
            damping,
            two_zeta,
            gt_over_gn,
        }
    }

    /// The paper's Table 1 values (k_t = 1428 as in the anchor inputs).
    pub fn paper_table1() -> Self {
        Self::new(5000.0, 1428.0, 99200.0, 49600.0, 0.4, Damping::Gamma)
    }

    /// (γ_n, γ_t) for a contact with effective mass `meff`.
    #[inline(always)]
    pub fn gammas(&self, meff: f64) -> (f64, f64) {
        match self.damping {
            Damping::Gamma => (self.gamma_n, self.gamma_t),
            Damping::Restitution { .. } => {
                let gn = self.two_zeta * (self.kn / meff).sqrt();
                (gn, gn * self.gt_over_gn)
            }
        }
    }
}

impl ContactModel for HookeHistory {
    #[inline(always)]
    fn force(&self, k: &Kin, shear: &mut V3, dt: f64, update: bool) -> ContactForce {
        let [delx, dely, delz] = k.del;
        let r = k.rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = rinv * rinv;
        let radsum = k.radi + k.radj;

        // relative translational velocity
        let [vr1, vr2, vr3] = k.vr;
        let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
        let vn1 = delx * vnnr * rsqinv;
        let vn2 = dely * vnnr * rsqinv;
        let vn3 = delz * vnnr * rsqinv;
        let vt1 = vr1 - vn1;
        let vt2 = vr2 - vn2;
        let vt3 = vr3 - vn3;

        // relative rotational velocity
        let wr1 = (k.radi * k.wi[0] + k.radj * k.wj[0]) * rinv;
        let wr2 = (k.radi * k.wi[1] + k.radj * k.wj[1]) * rinv;
        let wr3 = (k.radi * k.wi[2] + k.radj * k.wj[2]) * rinv;

        let meff = k.meff;
        let (gamman, gammat) = self.gammas(meff);

        // normal forces = Hookian contact + normal velocity damping
        let damp = meff * gamman * vnnr * rsqinv;
        let ccel = self.kn * (radsum - r) * rinv - damp;

        // relative velocities at the contact
        let vtr1 = vt1 - (delz * wr2 - dely * wr3);
        let vtr2 = vt2 - (delx * wr3 - delz * wr1);
        let vtr3 = vt3 - (dely * wr1 - delx * wr2);

        // shear history
        if update {
            shear[0] += vtr1 * dt;
            shear[1] += vtr2 * dt;
            shear[2] += vtr3 * dt;
        }
        // LAMMPS tests |shear| != 0; the squared magnitude is zero exactly when |shear| is
        let shrmag2 = shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2];

        // rotate shear displacements onto the tangent plane
        let mut rsht = shear[0] * delx + shear[1] * dely + shear[2] * delz;
        rsht *= rsqinv;
        if update {
            shear[0] -= rsht * delx;
            shear[1] -= rsht * dely;
            shear[2] -= rsht * delz;
        }

        // tangential forces = shear + tangential velocity damping
        let mut fs1 = -(self.kt * shear[0] + meff * gammat * vtr1);
        let mut fs2 = -(self.kt * shear[1] + meff * gammat * vtr2);
        let mut fs3 = -(self.kt * shear[2] + meff * gammat * vtr3);

        // rescale frictional displacements and forces if needed
        // compare squares; the square root is only needed when the cap acts
        let fs2sum = fs1 * fs1 + fs2 * fs2 + fs3 * fs3;
        let fnmax = self.mu * (ccel * r).abs();
        if fs2sum > fnmax * fnmax {
            if shrmag2 != 0.0 {
                let ratio = fnmax / fs2sum.sqrt();
                let c = meff * gammat / self.kt;
                shear[0] = ratio * (shear[0] + c * vtr1) - c * vtr1;
                shear[1] = ratio * (shear[1] + c * vtr2) - c * vtr2;
                shear[2] = ratio * (shear[2] + c * vtr3) - c * vtr3;
                fs1 *= ratio;
                fs2 *= ratio;
                fs3 *= ratio;
            } else {
                fs1 = 0.0;
                fs2 = 0.0;
                fs3 = 0.0;
            }
        }

        let fx = delx * ccel + fs1;
        let fy = dely * ccel + fs2;
        let fz = delz * ccel + fs3;
        let tor1 = rinv * (dely * fs3 - delz * fs2);
        let tor2 = rinv * (delz * fs1 - delx * fs3);
        let tor3 = rinv * (delx * fs2 - dely * fs1);
        ContactForce {
            f: [fx, fy, fz],
            tor: [tor1, tor2, tor3],
            fn_mag: ccel * r,
        }
    }

    fn max_gamma_n(&self, meff_min: f64) -> f64 {
        self.gammas(meff_min).0
    }
}
