//! Cut-cell data of a Cartesian grid: fluid volume fraction per cell and open-area fraction per
//! face, by sampling the signed distance on a sub-grid of each cut cell/face.
//!
//! Only cells and faces that the surface may cross (|distance at the centre| below half the
//! diagonal) are sampled; the others are 0 or 1 from the sign at the centre. Fractions below
//! `1e-9` are snapped to 0 and above `1 − 1e-9` to 1. How the fluid solver treats small cut cells
//! is documented in `docs/fluid.md` (no equation divides by a cell's volume fraction).

use crate::Solid;

/// A Cartesian grid as the geometry sees it: `n` cells per axis of size `h` from `origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutGrid {
    pub origin: [f64; 3],
    pub h: [f64; 3],
    pub n: [usize; 3],
}

/// Fluid volume fraction per cell (index `i + nx (j + ny k)`) and open-area fraction per face
/// (`face[a]` has `n[a] + 1` entries along axis `a`, index `i + (nx+δ) (j + (ny+δ) k)`).
#[derive(Debug, Clone)]
pub struct CutCells {
    pub grid: CutGrid,
    pub volume: Vec<f64>,
    pub face: [Vec<f64>; 3],
}

fn snap(f: f64) -> f64 {
    if f < 1e-9 {
        0.0
    } else if f > 1.0 - 1e-9 {
        1.0
    } else {
        f
    }
}

impl CutGrid {
    /// Face-array dimensions for faces normal to `axis`.
    pub fn face_dims(&self, axis: usize) -> [usize; 3] {
        let mut d = self.n;
        d[axis] += 1;
        d
    }
}

impl CutCells {
    /// Sample `solid` with `cell_samples`³ points per cut cell and `face_samples`² per cut face.
    pub fn compute(
        solid: &Solid,
        grid: CutGrid,
        cell_samples: usize,
        face_samples: usize,
    ) -> CutCells {
        let s = solid.expanded();
        let [nx, ny, nz] = grid.n;
        let h = grid.h;
        let o = grid.origin;
        let half_diag = 0.5 * (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        let cs = cell_samples.max(1);
        let mut volume = vec![0.0; nx * ny * nz];
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = [
                        o[0] + (i as f64 + 0.5) * h[0],
                        o[1] + (j as f64 + 0.5) * h[1],
                        o[2] + (k as f64 + 0.5) * h[2],
                    ];
                    let d = s.distance(c);
                    let f = if d >= half_diag {
                        1.0
                    } else if d <= -half_diag {
                        0.0
                    } else {
                        let mut cnt = 0usize;
                        for c2 in 0..cs {
                            for b in 0..cs {
                                for a in 0..cs {
                                    let p = [
                                        o[0] + (i as f64 + (a as f64 + 0.5) / cs as f64) * h[0],
                                        o[1] + (j as f64 + (b as f64 + 0.5) / cs as f64) * h[1],
                                        o[2] + (k as f64 + (c2 as f64 + 0.5) / cs as f64) * h[2],
                                    ];
                                    if s.distance(p) > 0.0 {
                                        cnt += 1;
                                    }
                                }
                            }
                        }
                        cnt as f64 / (cs * cs * cs) as f64
                    };
                    volume[i + nx * (j + ny * k)] = snap(f);
                }
            }
        }
        let fs = face_samples.max(1);
        let face = std::array::from_fn(|axis| {
            let d = grid.face_dims(axis);
            let (t1, t2) = ((axis + 1) % 3, (axis + 2) % 3);
            let half = 0.5 * (h[t1] * h[t1] + h[t2] * h[t2]).sqrt();
            let mut out = vec![0.0; d[0] * d[1] * d[2]];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let idx = [i, j, k];
                        let mut c = [0.0; 3];
                        for a in 0..3 {
                            let off = if a == axis { 0.0 } else { 0.5 };
                            c[a] = o[a] + (idx[a] as f64 + off) * h[a];
                        }
                        let dc = s.distance(c);
                        let f = if dc >= half {
                            1.0
                        } else if dc <= -half {
                            0.0
                        } else {
                            let mut cnt = 0usize;
                            for b in 0..fs {
                                for a in 0..fs {
                                    let mut p = c;
                                    p[t1] = o[t1]
                                        + (idx[t1] as f64 + (a as f64 + 0.5) / fs as f64) * h[t1];
                                    p[t2] = o[t2]
                                        + (idx[t2] as f64 + (b as f64 + 0.5) / fs as f64) * h[t2];
                                    if s.distance(p) > 0.0 {
                                        cnt += 1;
                                    }
                                }
                            }
                            cnt as f64 / (fs * fs) as f64
                        };
                        out[i + d[0] * (j + d[1] * k)] = snap(f);
                    }
                }
            }
            out
        });
        CutCells { grid, volume, face }
    }

    /// Total fluid volume (m³).
    pub fn fluid_volume(&self) -> f64 {
        let h = self.grid.h;
        self.volume.iter().sum::<f64>() * h[0] * h[1] * h[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_cut_volume_and_face_area_converge_to_exact() {
        // Fluid inside a cylinder of radius 0.4 along x in a unit box: solid = complement.
        let solid = Solid::Complement {
            of: Box::new(Solid::Cylinder {
                base: [-1.0, 0.5, 0.5],
                axis: [1.0, 0.0, 0.0],
                length: 3.0,
                radius: 0.4,
            }),
        };
        let n = 20;
        let grid = CutGrid {
            origin: [0.0; 3],
            h: [1.0, 1.0 / n as f64, 1.0 / n as f64],
            n: [1, n, n],
        };
        let cc = CutCells::compute(&solid, grid, 8, 32);
        let exact = std::f64::consts::PI * 0.16;
        assert!(
            (cc.fluid_volume() - exact).abs() / exact < 2e-3,
            "{}",
            cc.fluid_volume()
        );
        let d = grid.face_dims(0);
        let a0: f64 =
            (0..n * n).map(|jk| cc.face[0][d[0] * jk]).sum::<f64>() * grid.h[1] * grid.h[2];
        assert!((a0 - exact).abs() / exact < 1e-3, "{a0}");
        // y-faces in the y-z plane of the cross-section are fully open or cut consistently
        assert!(cc.face[1].iter().all(|f| (0.0..=1.0).contains(f)));
    }
}
