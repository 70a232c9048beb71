//! Flat granular walls (LAMMPS `fix wall/gran … hooke/history`): a plane n·x = c with the unit
//! normal n pointing into the domain. A particle touches the wall when its centre is closer than
//! its radius; the contact uses the same law as particle pairs with R_j = 0, ω_j = 0 and
//! m_eff = m_i. Each wall keeps a tangential history per particle.

use crate::contact::Kin;
use jamflow_core::vec3::{dot, V3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct PlaneWall {
    /// Unit normal pointing into the domain.
    pub normal: V3,
    /// Plane offset: points x on the wall satisfy n·x = c.
    pub offset: f64,
    /// Wall velocity (m/s), zero for static walls.
    pub velocity: V3,
}

impl PlaneWall {
    /// Wall through `point` with (not necessarily unit) normal `normal`.
    pub fn new(point: V3, normal: V3) -> Self {
        let l = dot(normal, normal).sqrt();
        let n = [normal[0] / l, normal[1] / l, normal[2] / l];
        PlaneWall {
            normal: n,
            offset: dot(n, point),
            velocity: [0.0; 3],
        }
    }

    /// Axis-aligned wall at coordinate `c` of axis `axis`; `lower` = wall at the low side
    /// (normal +e_axis), otherwise at the high side (normal −e_axis).
    pub fn axis(axis: usize, c: f64, lower: bool) -> Self {
        let mut n = [0.0; 3];
        n[axis] = if lower { 1.0 } else { -1.0 };
        PlaneWall {
            normal: n,
            offset: if lower { c } else { -c },
            velocity: [0.0; 3],
        }
    }

    /// Signed distance of a point from the wall (positive on the domain side).
    #[inline(always)]
    pub fn distance(&self, x: V3) -> f64 {
        dot(self.normal, x) - self.offset
    }

    /// Contact kinematics of a sphere (radius `r`, velocity `v`, spin `w`, mass `m`) whose centre
    /// lies at `dist` from the wall: `del` along the normal, R_j = 0, ω_j = 0, m_eff = m.
    #[inline(always)]
    pub fn kin(&self, dist: f64, r: f64, v: V3, w: V3, m: f64) -> Kin {
        let del = [
            dist * self.normal[0],
            dist * self.normal[1],
            dist * self.normal[2],
        ];
        Kin {
            del,
            rsq: del[0] * del[0] + del[1] * del[1] + del[2] * del[2],
            radi: r,
            radj: 0.0,
            vr: [
                v[0] - self.velocity[0],
                v[1] - self.velocity[1],
                v[2] - self.velocity[2],
            ],
            wi: w,
            wj: [0.0; 3],
            meff: m,
        }
    }
}
