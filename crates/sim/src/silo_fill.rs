//! The silo's fill: seeded random sequential insertion of N beads into a vertical cylinder (a
//! loose cloud that then rains onto the plate), with a uniform cell grid for the overlap test.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where the cloud goes.
#[derive(Debug, Clone, Copy)]
pub struct FillRegion {
    /// Largest distance of a bead centre from the axis (m).
    pub radius: f64,
    /// Lowest bead centre height (m).
    pub z_lo: f64,
    /// Bead diameter (m).
    pub d: f64,
    /// Solid fraction of the cloud over the cylinder of radius `radius + d/2`.
    pub fraction: f64,
}

impl FillRegion {
    /// Height of the cloud's centre region for `n` beads (m).
    pub fn height(&self, n: usize) -> f64 {
        let r = self.radius + 0.5 * self.d;
        let v_bead = std::f64::consts::PI / 6.0 * self.d.powi(3);
        n as f64 * v_bead / (self.fraction * std::f64::consts::PI * r * r)
    }
}

/// Insert `n` non-overlapping beads (gap ≥ 0) uniformly at random into the region; the result
/// depends only on the region, `n` and `seed`.
pub fn fill_cylinder(region: &FillRegion, n: usize, seed: u64) -> Result<Vec<[f64; 3]>, String> {
    let d = region.d;
    let h = region.height(n).max(d);
    let r = region.radius;
    if r <= 0.0 {
        return Err("the silo leaves no room for a bead".into());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5110_f111);
    // cells of size ≥ d over the bounding box: a bead only overlaps beads in its 27 cells
    let nc = [
        ((2.0 * r / d).floor() as usize).max(1),
        ((2.0 * r / d).floor() as usize).max(1),
        ((h / d).floor() as usize).max(1),
    ];
    let cell = [
        2.0 * r / nc[0] as f64,
        2.0 * r / nc[1] as f64,
        h / nc[2] as f64,
    ];
    let lo = [-r, -r, region.z_lo];
    let idx = |p: &[f64; 3]| -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            c[a] = (((p[a] - lo[a]) / cell[a]).floor().max(0.0) as usize).min(nc[a] - 1);
        }
        c
    };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nc[0] * nc[1] * nc[2]];
    let mut out: Vec<[f64; 3]> = Vec::with_capacity(n);
    let max_tries = 2000 * n.max(1) as u64;
    let mut tries = 0u64;
    while out.len() < n {
        tries += 1;
        if tries > max_tries {
            return Err(format!(
                "random insertion placed only {} of {n} beads; lower silo.fill_fraction",
                out.len()
            ));
        }
        let x = rng.gen_range(-r..=r);
        let y = rng.gen_range(-r..=r);
        if x * x + y * y > r * r {
            continue;
        }
        let z = region.z_lo + rng.gen::<f64>() * h;
        let p = [x, y, z];
        let c = idx(&p);
        let mut ok = true;
        'search: for i in c[0].saturating_sub(1)..=(c[0] + 1).min(nc[0] - 1) {
            for j in c[1].saturating_sub(1)..=(c[1] + 1).min(nc[1] - 1) {
                for k in c[2].saturating_sub(1)..=(c[2] + 1).min(nc[2] - 1) {
                    for &q in &grid[(i * nc[1] + j) * nc[2] + k] {
                        let o = out[q as usize];
                        let dd = (o[0] - x).powi(2) + (o[1] - y).powi(2) + (o[2] - z).powi(2);
                        if dd < d * d {
                            ok = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if ok {
            grid[(c[0] * nc[1] + c[1]) * nc[2] + c[2]].push(out.len() as u32);
            out.push(p);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silo_fill_is_seeded_inside_the_cylinder_and_overlap_free() {
        let reg = FillRegion {
            radius: 10e-3,
            z_lo: 1e-3,
            d: 1e-3,
            fraction: 0.3,
        };
        let a = fill_cylinder(&reg, 800, 7).unwrap();
        assert_eq!(a, fill_cylinder(&reg, 800, 7).unwrap());
        assert_ne!(a, fill_cylinder(&reg, 800, 8).unwrap());
        let h = reg.height(800);
        for (i, p) in a.iter().enumerate() {
            assert!(p[0].hypot(p[1]) <= reg.radius + 1e-15);
            assert!(p[2] >= reg.z_lo && p[2] <= reg.z_lo + h);
            for q in &a[..i] {
                let dd = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                assert!(dd >= 1e-6 * (1.0 - 1e-12));
            }
        }
    }
}
