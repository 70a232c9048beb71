//! Contact force models behind one trait, one model per file.
//!
//! Every model sees the same kinematics as LAMMPS's granular pair styles: `del = x_i − x_j`
//! (or wall → particle for flat walls), `vr = v_i − v_j`, the two angular velocities and radii,
//! and the effective mass (fixed and held particles and walls have infinite mass, so `m_eff` is the
//! mass of the moving one). A model returns the force on `i` and the "tor" vector from which LAMMPS
//! forms the torques: `T_i = −R_i tor`, `T_j = −R_j tor` (equivalently `T = −R n × F_t`).
//!
//! Dispatch is resolved once per run (generic monomorphisation), never per contact.

pub mod hertz;
pub mod hooke;
pub mod lanes;

pub use hertz::HertzMindlin;
pub use hooke::HookeHistory;
pub use lanes::Lanes;

use jamflow_core::vec3::V3;

/// Kinematics of one contact candidate (`rsq < (R_i + R_j)²` has already been checked).
#[derive(Debug, Clone, Copy, Default)]
pub struct Kin {
    /// x_i − x_j (minimum image), or (x_i − wall point) along the wall normal for walls.
    pub del: V3,
    pub rsq: f64,
    pub radi: f64,
    /// 0 for a flat wall.
    pub radj: f64,
    /// v_i − v_j (v_j = wall velocity for walls).
    pub vr: V3,
    pub wi: V3,
    /// zero for a flat wall.
    pub wj: V3,
    pub meff: f64,
}

/// Output of one contact evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactForce {
    /// Force on particle i (the other body gets −f).
    pub f: V3,
    /// LAMMPS `tor` vector: T_i = −R_i·tor, T_j = −R_j·tor.
    pub tor: V3,
    /// Normal force magnitude along n (positive = repulsive), including damping.
    pub fn_mag: f64,
}

/// Kinematics of four contacts, one per lane (structure of arrays): lane `l` of every field is
/// the [`Kin`] of contact `l`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kin4 {
    pub del: [[f64; 4]; 3],
    pub rsq: [f64; 4],
    pub radi: [f64; 4],
    pub radj: [f64; 4],
    pub vr: [[f64; 4]; 3],
    pub wi: [[f64; 4]; 3],
    pub wj: [[f64; 4]; 3],
    pub meff: [f64; 4],
}

/// Four vectors as three lanes of four: `out[a][l] = v[l][a]` (component-major).
#[inline(always)]
pub fn lanes3(v: [V3; 4]) -> [[f64; 4]; 3] {
    [
        [v[0][0], v[1][0], v[2][0], v[3][0]],
        [v[0][1], v[1][1], v[2][1], v[3][1]],
        [v[0][2], v[1][2], v[2][2], v[3][2]],
    ]
}

/// Vector `l` of three lanes of four (the inverse of [`lanes3`]).
#[inline(always)]
pub fn lane_of(a: &[[f64; 4]; 3], l: usize) -> V3 {
    [a[0][l], a[1][l], a[2][l]]
}

impl Kin4 {
    /// Four contacts' kinematics in lanes (the inverse of [`Kin4::lane`]).
    #[inline(always)]
    pub fn from_kins(k: [&Kin; 4]) -> Kin4 {
        Kin4 {
            del: lanes3([k[0].del, k[1].del, k[2].del, k[3].del]),
            rsq: [k[0].rsq, k[1].rsq, k[2].rsq, k[3].rsq],
            radi: [k[0].radi, k[1].radi, k[2].radi, k[3].radi],
            radj: [k[0].radj, k[1].radj, k[2].radj, k[3].radj],
            vr: lanes3([k[0].vr, k[1].vr, k[2].vr, k[3].vr]),
            wi: lanes3([k[0].wi, k[1].wi, k[2].wi, k[3].wi]),
            wj: lanes3([k[0].wj, k[1].wj, k[2].wj, k[3].wj]),
            meff: [k[0].meff, k[1].meff, k[2].meff, k[3].meff],
        }
    }

    /// The [`Kin`] of lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Kin {
        Kin {
            del: lane_of(&self.del, l),
            rsq: self.rsq[l],
            radi: self.radi[l],
            radj: self.radj[l],
            vr: lane_of(&self.vr, l),
            wi: lane_of(&self.wi, l),
            wj: lane_of(&self.wj, l),
            meff: self.meff[l],
        }
    }
}

/// Forces and `tor` vectors of four contacts, one per lane (see [`ContactForce`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Force4 {
    pub f: [[f64; 4]; 3],
    pub tor: [[f64; 4]; 3],
    /// The centre distances √rsq.
    pub r: [f64; 4],
}

impl Force4 {
    /// Force and `tor` of lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> (V3, V3) {
        (lane_of(&self.f, l), lane_of(&self.tor, l))
    }
}

/// A contact force model with a 3-component tangential history (shear displacement).
pub trait ContactModel: Sync + Send {
    /// Evaluate the contact. `shear` is the pair's tangential history; it is advanced by `dt`
    /// when `update` is true (LAMMPS `shearupdate`: false during the setup force computation).
    fn force(&self, k: &Kin, shear: &mut V3, dt: f64, update: bool) -> ContactForce;

    /// Four independent contacts at once (`shear[a][l]`: component `a` of lane `l`'s history),
    /// with the four-lane instructions of `lanes`. Every lane must be bitwise the result of
    /// [`Self::force`] on that lane, so that a run does not depend on how its contacts are
    /// grouped or on the CPU. The default makes four `force` calls; a model overrides it with
    /// lane arithmetic ([`lanes`]).
    #[inline(always)]
    fn force4(
        &self,
        lanes: Lanes,
        k: &Kin4,
        shear: &mut [[f64; 4]; 3],
        dt: f64,
        update: bool,
    ) -> Force4 {
        let _ = lanes;
        let mut out = Force4::default();
        for l in 0..4 {
            let mut s = lane_of(shear, l);
            let cf = self.force(&k.lane(l), &mut s, dt, update);
            for a in 0..3 {
                shear[a][l] = s[a];
                out.f[a][l] = cf.f[a];
                out.tor[a][l] = cf.tor[a];
            }
            out.r[l] = k.rsq[l].sqrt();
        }
        out
    }

    /// Largest normal damping rate γ_n (1/s) this model can produce for contacts with effective mass
    /// ≥ `meff_min`, for the γ_n Δt ≤ 0.5 stability rule. 0 for models without such a rate.
    fn max_gamma_n(&self, meff_min: f64) -> f64;
}

/// Normal damping mode of the Hooke model (SPEC §1 [D] damping mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// Literal γ_n, γ_t (1/s) as a LAMMPS input would use them.
    Gamma,
    /// γ_n per pair from a target restitution e with that pair's m_eff; γ_t = γ_n · (γ_t/γ_n of the
    /// literal values).
    Restitution { e: f64 },
}

/// Damping ratio ζ of a linear spring–dashpot that gives restitution `e`:
/// e = exp(−πζ/√(1−ζ²))  ⇔  ζ = −ln e / √(π² + ln² e).
pub fn zeta_for_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// Analytic restitution and contact time of the linear Hooke contact with normal damping
/// (LAMMPS semantics: F_n = k_n δ − m_eff γ_n v_n). Returns (e, t_c); e = 0 and t_c = ∞ when
/// overdamped (ζ ≥ 1).
pub fn hooke_analytic(kn: f64, gamma_n: f64, meff: f64) -> (f64, f64) {
    let w0 = (kn / meff).sqrt();
    let zeta = gamma_n / (2.0 * w0);
    if zeta >= 1.0 {
        return (0.0, f64::INFINITY);
    }
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let e = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    (e, std::f64::consts::PI / wd)
}
