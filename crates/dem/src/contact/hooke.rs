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

use super::{zeta_for_restitution, ContactForce, ContactModel, Damping, Force4, Kin, Kin4, Lanes};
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

    /// [`Self::force`] on four lanes: the same operations in the same order per lane, the two
    /// branches of the Coulomb cap as selects (test
    /// `four_lane_hooke_law_equals_the_scalar_law_bitwise`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force4(
        &self,
        ln: Lanes,
        k: &Kin4,
        shear: &mut [[f64; 4]; 3],
        dt: f64,
        update: bool,
    ) -> Force4 {
        let sp = |x: f64| ln.splat(x);
        let [delx, dely, delz] = [ln.load(k.del[0]), ln.load(k.del[1]), ln.load(k.del[2])];
        let rsq = ln.load(k.rsq);
        let (radi, radj) = (ln.load(k.radi), ln.load(k.radj));
        let r = rsq.sqrt();
        let rinv = sp(1.0) / r;
        let rsqinv = rinv * rinv;
        let radsum = radi + radj;

        let [vr1, vr2, vr3] = [ln.load(k.vr[0]), ln.load(k.vr[1]), ln.load(k.vr[2])];
        let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
        let vt1 = vr1 - delx * vnnr * rsqinv;
        let vt2 = vr2 - dely * vnnr * rsqinv;
        let vt3 = vr3 - delz * vnnr * rsqinv;

        let [wi0, wi1, wi2] = [ln.load(k.wi[0]), ln.load(k.wi[1]), ln.load(k.wi[2])];
        let [wj0, wj1, wj2] = [ln.load(k.wj[0]), ln.load(k.wj[1]), ln.load(k.wj[2])];
        let wr1 = (radi * wi0 + radj * wj0) * rinv;
        let wr2 = (radi * wi1 + radj * wj1) * rinv;
        let wr3 = (radi * wi2 + radj * wj2) * rinv;

        let meff = ln.load(k.meff);
        let (gamman, gammat) = match self.damping {
            Damping::Gamma => (sp(self.gamma_n), sp(self.gamma_t)),
            Damping::Restitution { .. } => {
                let gn = sp(self.two_zeta) * (sp(self.kn) / meff).sqrt();
                (gn, gn * sp(self.gt_over_gn))
            }
        };
        let damp = meff * gamman * vnnr * rsqinv;
        let ccel = sp(self.kn) * (radsum - r) * rinv - damp;

        let vtr1 = vt1 - (delz * wr2 - dely * wr3);
        let vtr2 = vt2 - (delx * wr3 - delz * wr1);
        let vtr3 = vt3 - (dely * wr1 - delx * wr2);

        let [mut s0, mut s1, mut s2] = [ln.load(shear[0]), ln.load(shear[1]), ln.load(shear[2])];
        if update {
            let dt = sp(dt);
            s0 = s0 + vtr1 * dt;
            s1 = s1 + vtr2 * dt;
            s2 = s2 + vtr3 * dt;
        }
        let shrmag2 = s0 * s0 + s1 * s1 + s2 * s2;
        if update {
            let rsht = (s0 * delx + s1 * dely + s2 * delz) * rsqinv;
            s0 = s0 - rsht * delx;
            s1 = s1 - rsht * dely;
            s2 = s2 - rsht * delz;
        }

        let kt = sp(self.kt);
        let fs1 = -(kt * s0 + meff * gammat * vtr1);
        let fs2 = -(kt * s1 + meff * gammat * vtr2);
        let fs3 = -(kt * s2 + meff * gammat * vtr3);

        // the cap, where it acts in any lane: computed in every lane, kept only where it acts
        // (elsewhere `ratio` may be inf or NaN); without it every lane keeps its values
        let fs2sum = fs1 * fs1 + fs2 * fs2 + fs3 * fs3;
        let fnmax = sp(self.mu) * (ccel * r).abs();
        let cap = fs2sum.gt(fnmax * fnmax);
        let (s0, s1, s2, fs1, fs2, fs3) = if cap.any() {
            let nz = shrmag2.ne_zero();
            let reset = cap.and(nz);
            let ratio = fnmax / fs2sum.sqrt();
            let c = meff * gammat / kt;
            let zero = sp(0.0);
            (
                ln.select(reset, ratio * (s0 + c * vtr1) - c * vtr1, s0),
                ln.select(reset, ratio * (s1 + c * vtr2) - c * vtr2, s1),
                ln.select(reset, ratio * (s2 + c * vtr3) - c * vtr3, s2),
                ln.select(cap, ln.select(nz, fs1 * ratio, zero), fs1),
                ln.select(cap, ln.select(nz, fs2 * ratio, zero), fs2),
                ln.select(cap, ln.select(nz, fs3 * ratio, zero), fs3),
            )
        } else {
            (s0, s1, s2, fs1, fs2, fs3)
        };
        *shear = [s0.get(), s1.get(), s2.get()];

        Force4 {
            f: [
                (delx * ccel + fs1).get(),
                (dely * ccel + fs2).get(),
                (delz * ccel + fs3).get(),
            ],
            tor: [
                (rinv * (dely * fs3 - delz * fs2)).get(),
                (rinv * (delz * fs1 - delx * fs3)).get(),
                (rinv * (delx * fs2 - dely * fs1)).get(),
            ],
            r: r.get(),
        }
    }

    fn max_gamma_n(&self, meff_min: f64) -> f64 {
        self.gammas(meff_min).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{lanes, lanes3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random touching contact; `kind` picks a sliding one (large tangential history, so the
    /// Coulomb cap acts), one without history (cap with |shear| = 0), or a sticking one.
    fn contact(rng: &mut ChaCha8Rng, kind: u32) -> (Kin, V3) {
        let mut u = || rng.gen_range(-1.0f64..1.0);
        let dir = [u(), u(), u()];
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2])
            .sqrt()
            .max(1e-3);
        let (ri, rj) = (0.5e-3 * (1.0 + 0.2 * u()), 0.5e-3 * (1.0 + 0.2 * u()));
        let r = (ri + rj) * (1.0 - 0.004 * (1.0 + u()));
        let del = dir.map(|x| x / n * r);
        let kin = Kin {
            del,
            rsq: del[0] * del[0] + del[1] * del[1] + del[2] * del[2],
            radi: ri,
            radj: rj,
            vr: [0.2 * u(), 0.2 * u(), 0.2 * u()],
            wi: [50.0 * u(), 50.0 * u(), 50.0 * u()],
            wj: [50.0 * u(), 50.0 * u(), 50.0 * u()],
            meff: 6.9e-7 * (1.0 + 0.5 * u()),
        };
        let shear = match kind {
            0 => [2e-5 * u(), 2e-5 * u(), 2e-5 * u()],
            1 => [0.0; 3],
            _ => [1e-8 * u(), 1e-8 * u(), 1e-8 * u()],
        };
        (kin, shear)
    }

    /// Every lane of the four-lane law is bitwise the scalar law: sliding, sticking and
    /// history-free contacts mixed within one group, both damping modes, with and without the
    /// history update.
    #[test]
    fn four_lane_hooke_law_equals_the_scalar_law_bitwise() {
        if !lanes::available() {
            eprintln!(
                "no AVX2 on this CPU: the four-lane law is not used here; nothing to compare"
            );
            return;
        }
        let models = [
            HookeHistory::paper_table1(),
            HookeHistory::new(
                5000.0,
                1428.0,
                99200.0,
                49600.0,
                0.4,
                Damping::Restitution { e: 0.2 },
            ),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut capped = 0;
        for m in &models {
            for update in [true, false] {
                for _ in 0..2000 {
                    let c: [(Kin, V3); 4] = std::array::from_fn(|_| {
                        let kind = rng.gen_range(0..3);
                        contact(&mut rng, kind)
                    });
                    let k4 = Kin4::from_kins([&c[0].0, &c[1].0, &c[2].0, &c[3].0]);
                    let mut sh4 = lanes3([c[0].1, c[1].1, c[2].1, c[3].1]);
                    let dt = 1.85e-6;
                    let out = lanes::dispatch(|ln| {
                        m.force4(ln.expect("AVX2 detected above"), &k4, &mut sh4, dt, update)
                    });
                    for (l, (k, s0)) in c.iter().enumerate() {
                        let mut s = *s0;
                        let cf = m.force(k, &mut s, dt, update);
                        // without the update only the cap changes the history
                        capped += (!update && s != *s0) as usize;
                        for a in 0..3 {
                            assert_eq!(
                                out.f[a][l].to_bits(),
                                cf.f[a].to_bits(),
                                "force {a}, lane {l}"
                            );
                            assert_eq!(
                                out.tor[a][l].to_bits(),
                                cf.tor[a].to_bits(),
                                "tor {a}, lane {l}"
                            );
                            assert_eq!(sh4[a][l].to_bits(), s[a].to_bits(), "shear {a}, lane {l}");
                        }
                        assert_eq!(out.r[l].to_bits(), k.rsq.sqrt().to_bits());
                    }
                }
            }
        }
        assert!(capped > 100, "the cap acted in only {capped} lanes");
    }
}
