//! The fixed-sphere walls of the gravity silo (SPEC §5, paper Appendix B): a flat base with a
//! circular hole and a cylindrical side wall, all of spheres of one diameter d_b.
//!
//! Geometry (the silo axis is the z axis, x = y = 0; the base's sphere centres lie in z = 0):
//!
//! * **hole rim** — ring 0 of the base: centres on the circle of radius D/2 + d_b/2, so the clear
//!   aperture (the inscribed circle of the rim in the base plane) is exactly D (the orifice
//!   lining's "clear aperture" rule, SPEC §4);
//! * **base** — concentric rings k = 0, 1, … at radius r_k = D/2 + d_b/2 + k·p with the radial
//!   pitch p = (√3/2)·d_b, each ring holding n_k = ⌈2π r_k/d_b⌉ spheres (neighbours touch or
//!   overlap slightly: chord ≤ d_b), up to the last ring with r_k ≤ D_s/2 + d_b/2;
//! * **side wall** — rings of radius D_s/2 + d_b/2 (clear inner diameter D_s) stacked with the
//!   same pitch p from z = 0 up to the wall height.
//!
//! The widest gap between two rings (two rows of touching spheres a pitch apart, centres aligned)
//! has an inscribed radius of (√(1/4 + 3/16) − 1/2)·d_b ≈ 0.16 d_b, so no bead with d ≥ 0.33 d_b
//! can pass the base or the wall except through the hole. Fixed spheres may overlap each other
//! (they never interact).

use std::f64::consts::PI;

/// Radial and vertical pitch of the rings in units of the sphere diameter.
pub const RING_PITCH: f64 = 0.866_025_403_784_438_6; // √3/2

/// Inscribed radius of the widest gap of the base or the wall over d_b, √(1/4 + 3/16) − 1/2
/// (module doc): a bead of diameter below 2 × this × d_b could pass.
pub const WIDEST_GAP_RADIUS_OVER_DB: f64 = 0.161_437_827_766_147_7;

/// The silo's fixed-sphere walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiloWalls {
    /// Clear hole diameter D (m).
    pub hole_diameter: f64,
    /// Clear inner diameter D_s of the cylinder (m).
    pub silo_diameter: f64,
    /// Diameter d_b of the fixed spheres (m).
    pub sphere_diameter: f64,
    /// Height of the side wall above the base plane (m).
    pub wall_height: f64,
}

impl SiloWalls {
    /// Radius of the hole rim's centre circle, D/2 + d_b/2.
    pub fn rim_radius(&self) -> f64 {
        0.5 * (self.hole_diameter + self.sphere_diameter)
    }

    /// Radius of the side wall's centre circle, D_s/2 + d_b/2.
    pub fn wall_radius(&self) -> f64 {
        0.5 * (self.silo_diameter + self.sphere_diameter)
    }

    fn pitch(&self) -> f64 {
        RING_PITCH * self.sphere_diameter
    }

    /// Centres of one ring of radius r at height z (the first sphere at angle `phase`).
    fn ring(&self, r: f64, z: f64, phase: f64) -> Vec<[f64; 3]> {
        let n = ((2.0 * PI * r / self.sphere_diameter).ceil() as usize).max(3);
        (0..n)
            .map(|k| {
                let a = phase + 2.0 * PI * k as f64 / n as f64;
                [r * a.cos(), r * a.sin(), z]
            })
            .collect()
    }

    /// Centres of the base, ring 0 (the hole rim) first.
    pub fn base_centres(&self) -> Vec<[f64; 3]> {
        let mut c = Vec::new();
        let r_max = self.wall_radius();
        let mut k = 0usize;
        loop {
            let r = self.rim_radius() + k as f64 * self.pitch();
            if r > r_max + 1e-12 {
                break;
            }
            // alternate the phase by half a sphere so neighbouring rings interlock
            let phase = if k.is_multiple_of(2) {
                0.0
            } else {
                0.5 * self.sphere_diameter / r
            };
            c.extend(self.ring(r, 0.0, phase));
            k += 1;
        }
        c
    }

    /// Number of spheres of the hole rim (ring 0).
    pub fn rim_count(&self) -> usize {
        self.ring(self.rim_radius(), 0.0, 0.0).len()
    }

    /// Centres of the side wall (rings from z = pitch up to the wall height; the base's outer
    /// ring or the wall's own ring at z = 0 closes the corner).
    pub fn wall_centres(&self) -> Vec<[f64; 3]> {
        let mut c = Vec::new();
        let r = self.wall_radius();
        let mut k = 0usize;
        loop {
            let z = k as f64 * self.pitch();
            if z > self.wall_height + 1e-12 {
                break;
            }
            let phase = if k.is_multiple_of(2) {
                0.0
            } else {
                0.5 * self.sphere_diameter / r
            };
            c.extend(self.ring(r, z, phase));
            k += 1;
        }
        c
    }

    /// All fixed centres: base then side wall.
    pub fn centres(&self) -> Vec<[f64; 3]> {
        let mut c = self.base_centres();
        c.extend(self.wall_centres());
        c
    }

    /// Clear aperture of the hole: twice the smallest distance from the axis to a base sphere's
    /// surface, measured in the base plane.
    pub fn clear_aperture(&self) -> f64 {
        let rb = 0.5 * self.sphere_diameter;
        2.0 * self
            .base_centres()
            .iter()
            .map(|c| (c[0] * c[0] + c[1] * c[1]).sqrt() - rb)
            .fold(f64::INFINITY, f64::min)
    }

    /// Check the geometry: positive finite sizes, a hole narrower than the silo.
    pub fn validate(&self) -> Result<(), String> {
        for (k, v) in [
            ("hole_diameter", self.hole_diameter),
            ("silo_diameter", self.silo_diameter),
            ("sphere_diameter", self.sphere_diameter),
            ("wall_height", self.wall_height),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{k} must be positive (got {v})"));
            }
        }
        if self.silo_diameter < self.hole_diameter + 2.0 * self.sphere_diameter {
            return Err(format!(
                "the silo ({:.4e} m) must be wider than the hole plus one base sphere on each \
                 side ({:.4e} m)",
                self.silo_diameter,
                self.hole_diameter + 2.0 * self.sphere_diameter
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls(r: f64) -> SiloWalls {
        SiloWalls {
            hole_diameter: r * 1e-3,
            silo_diameter: 10.0 * r * 1e-3,
            sphere_diameter: 1e-3,
            wall_height: 5e-3,
        }
    }

    #[test]
    fn hole_clear_aperture_equals_r_times_d() {
        for r in [3.0, 3.5, 4.0, 4.5, 4.85, 5.0, 6.0] {
            let w = walls(r);
            let a = w.clear_aperture();
            assert!(
                (a - r * 1e-3).abs() < 1e-12,
                "R = {r}: clear aperture {a} ≠ {}",
                r * 1e-3
            );
        }
    }

    #[test]
    fn rings_are_closed_no_bead_passes_between_base_spheres() {
        let w = walls(4.5);
        let b = w.base_centres();
        // every ring's neighbours are at most one sphere diameter apart (chord ≤ d_b)
        let n0 = w.rim_count();
        let chord = 2.0 * w.rim_radius() * (PI / n0 as f64).sin();
        assert!(chord <= 1e-3 + 1e-15, "rim chord {chord}");
        // a probe point in the base plane between the rim and the wall is always within
        // 0.5 d_b + 0.17 d_b of some base sphere centre (no gap a bead of d = d_b could pass)
        let mut worst: f64 = 0.0;
        for i in 0..400 {
            let rr = w.rim_radius() + (w.wall_radius() - w.rim_radius()) * (i as f64 + 0.5) / 400.0;
            for j in 0..64 {
                let a = 2.0 * PI * j as f64 / 64.0 + 0.01 * i as f64;
                let p = [rr * a.cos(), rr * a.sin()];
                let dmin = b
                    .iter()
                    .map(|c| ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(dmin);
            }
        }
        assert!(worst < 0.5e-3 + 0.17e-3, "largest gap radius {worst}");
    }

    #[test]
    fn side_wall_clear_diameter_and_height() {
        let w = walls(4.0);
        let c = w.wall_centres();
        let rmin = c
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!((2.0 * (rmin - 0.5e-3) - w.silo_diameter).abs() < 1e-12);
        let ztop = c.iter().map(|p| p[2]).fold(0.0, f64::max);
        assert!(ztop <= w.wall_height + 1e-12 && ztop > w.wall_height - w.pitch());
    }

    #[test]
    fn validate_rejects_a_silo_narrower_than_its_hole() {
        let mut w = walls(4.0);
        w.silo_diameter = 4.5e-3;
        assert!(w.validate().unwrap_err().contains("wider than the hole"));
        assert!(walls(4.0).validate().is_ok());
    }
}
