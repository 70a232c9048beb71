//! Signed-distance CSG solids.

use serde::Deserialize;

/// Errors in a geometry description.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeomError {
    #[error("geometry: {what} must be finite and positive, got {value}")]
    NotPositive { what: &'static str, value: f64 },
    #[error("geometry: box min {min:?} must be below max {max:?} on every axis")]
    EmptyBox { min: [f64; 3], max: [f64; 3] },
    #[error("geometry: {0} has no parts")]
    NoParts(&'static str),
    #[error("geometry: a direction vector must be non-zero and finite, got {0:?}")]
    BadDirection([f64; 3]),
    #[error("geometry: orifice pipe {0}")]
    Orifice(String),
}

/// Cross-section of the orifice pipe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PipeShape {
    /// Circular pipe of diameter `pipe_diameter` (embedded boundary; SPEC default).
    #[default]
    Circle,
    /// Square pipe of side `pipe_diameter` (the 3 x 3-cell block of the paper's mesh).
    Square,
}

fn d_duct_length() -> f64 {
    0.050
}
fn d_duct_width() -> f64 {
    0.0072
}
fn d_pipe_diameter() -> f64 {
    0.0024
}
fn d_pipe_end() -> f64 {
    0.072
}

/// The paper's geometry: a square duct x in [0, duct_length], y, z in [0, duct_width], followed by a
/// pipe of diameter `pipe_diameter` on the duct axis from x = duct_length to x = pipe_end.
/// The *solid* is everything outside duct ∪ pipe.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrificePipe {
    /// Duct length in m (default 0.050).
    #[serde(default = "d_duct_length")]
    pub duct_length: f64,
    /// Duct side (y and z) in m (default 0.0072).
    #[serde(default = "d_duct_width")]
    pub duct_width: f64,
    /// Pipe diameter (or square side) D_o in m (default 0.0024).
    #[serde(default = "d_pipe_diameter")]
    pub pipe_diameter: f64,
    /// x of the pipe end (outlet) in m (default 0.072).
    #[serde(default = "d_pipe_end")]
    pub pipe_end: f64,
    /// `circle` (default) or `square`.
    #[serde(default)]
    pub pipe_shape: PipeShape,
}

impl Default for OrificePipe {
    fn default() -> Self {
        OrificePipe {
            duct_length: d_duct_length(),
            duct_width: d_duct_width(),
            pipe_diameter: d_pipe_diameter(),
            pipe_end: d_pipe_end(),
            pipe_shape: PipeShape::Circle,
        }
    }
}

impl OrificePipe {
    /// The CSG tree of the solid.
    pub fn to_solid(&self) -> Solid {
        let w = self.duct_width;
        let c = 0.5 * w;
        let r = 0.5 * self.pipe_diameter;
        // Extend the fluid shapes a little beyond the domain so that inlet and outlet faces are open.
        let ext = 10.0 * w;
        let duct = Solid::Box {
            min: [-ext, 0.0, 0.0],
            max: [self.duct_length, w, w],
        };
        let pipe = match self.pipe_shape {
            PipeShape::Circle => Solid::Cylinder {
                base: [self.duct_length - 0.5 * r, c, c],
                axis: [1.0, 0.0, 0.0],
                length: self.pipe_end - self.duct_length + 0.5 * r + ext,
                radius: r,
            },
            PipeShape::Square => Solid::Box {
                min: [self.duct_length - 0.5 * r, c - r, c - r],
                max: [self.pipe_end + ext, c + r, c + r],
            },
        };
        Solid::Complement {
            of: Box::new(Solid::Union {
                parts: vec![duct, pipe],
            }),
        }
    }

    fn validate(&self) -> Result<(), GeomError> {
        for (what, v) in [
            ("duct_length", self.duct_length),
            ("duct_width", self.duct_width),
            ("pipe_diameter", self.pipe_diameter),
            ("pipe_end", self.pipe_end),
        ] {
            pos(what, v)?;
        }
        if self.pipe_diameter >= self.duct_width {
            return Err(GeomError::Orifice(format!(
                "diameter {} must be smaller than the duct width {}",
                self.pipe_diameter, self.duct_width
            )));
        }
        if self.pipe_end <= self.duct_length {
            return Err(GeomError::Orifice(format!(
                "end {} must lie beyond the duct length {}",
                self.pipe_end, self.duct_length
            )));
        }
        Ok(())
    }
}

/// A solid described by a signed distance (negative inside). Written in a case file as a table
/// with a `type` key, e.g. `{ type = "cylinder", base = [0,0,0], axis = [1,0,0], length = 0.02, radius = 0.0012 }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Solid {
    /// Axis-aligned box [min, max] (m).
    Box { min: [f64; 3], max: [f64; 3] },
    /// Finite capped cylinder: axis from `base` along `axis` (normalised here) over `length`, radius `radius` (m).
    Cylinder {
        base: [f64; 3],
        axis: [f64; 3],
        length: f64,
        radius: f64,
    },
    /// Half-space: the solid lies on the side opposite to `normal` (which points into the fluid).
    HalfSpace { point: [f64; 3], normal: [f64; 3] },
    /// Union of solids (min of distances).
    Union { parts: Vec<Solid> },
    /// Intersection of solids (max of distances).
    Intersection { parts: Vec<Solid> },
    /// `base` minus `subtract`.
    Difference {
        base: Box<Solid>,
        subtract: Box<Solid>,
    },
    /// Everything outside `of`.
    Complement { of: Box<Solid> },
    /// The paper's duct + orifice pipe (the solid is the outside of duct ∪ pipe).
    OrificePipe(OrificePipe),
}

fn pos(what: &'static str, v: f64) -> Result<(), GeomError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GeomError::NotPositive { what, value: v })
    }
}

fn dir(v: [f64; 3]) -> Result<[f64; 3], GeomError> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !(n.is_finite() && n > 0.0) {
        return Err(GeomError::BadDirection(v));
    }
    Ok([v[0] / n, v[1] / n, v[2] / n])
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Solid {
    /// Check the description; call once after deserialising.
    pub fn validate(&self) -> Result<(), GeomError> {
        match self {
            Solid::Box { min, max } => {
                if (0..3).any(|a| !(min[a].is_finite() && max[a].is_finite() && min[a] < max[a])) {
                    return Err(GeomError::EmptyBox {
                        min: *min,
                        max: *max,
                    });
                }
                Ok(())
            }
            Solid::Cylinder {
                axis,
                length,
                radius,
                ..
            } => {
                dir(*axis)?;
                pos("cylinder length", *length)?;
                pos("cylinder radius", *radius)
            }
            Solid::HalfSpace { normal, .. } => dir(*normal).map(|_| ()),
            Solid::Union { parts } | Solid::Intersection { parts } => {
                if parts.is_empty() {
                    return Err(GeomError::NoParts(if matches!(self, Solid::Union { .. }) {
                        "union"
                    } else {
                        "intersection"
                    }));
                }
                parts.iter().try_for_each(|p| p.validate())
            }
            Solid::Difference { base, subtract } => {
                base.validate()?;
                subtract.validate()
            }
            Solid::Complement { of } => of.validate(),
            Solid::OrificePipe(o) => o.validate(),
        }
    }

    /// Replace helper variants by their CSG trees (done once; [`Solid::distance`] works either way).
    pub fn expanded(&self) -> Solid {
        match self {
            Solid::OrificePipe(o) => o.to_solid(),
            Solid::Union { parts } => Solid::Union {
                parts: parts.iter().map(|p| p.expanded()).collect(),
            },
            Solid::Intersection { parts } => Solid::Intersection {
                parts: parts.iter().map(|p| p.expanded()).collect(),
            },
            Solid::Difference { base, subtract } => Solid::Difference {
                base: Box::new(base.expanded()),
                subtract: Box::new(subtract.expanded()),
            },
            Solid::Complement { of } => Solid::Complement {
                of: Box::new(of.expanded()),
            },
            other => other.clone(),
        }
    }

    /// Signed distance from `p` to the surface (m): negative inside the solid, positive in the fluid.
    /// Exact for the primitives; a bound (correct sign, exact zero set) for CSG combinations.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        match self {
            Solid::Box { min, max } => {
                let mut q = [0.0; 3];
                for a in 0..3 {
                    let c = 0.5 * (min[a] + max[a]);
                    let h = 0.5 * (max[a] - min[a]);
                    q[a] = (p[a] - c).abs() - h;
                }
                let outside =
                    (q[0].max(0.0).powi(2) + q[1].max(0.0).powi(2) + q[2].max(0.0).powi(2)).sqrt();
                outside + q[0].max(q[1]).max(q[2]).min(0.0)
            }
            Solid::Cylinder {
                base,
                axis,
                length,
                radius,
            } => {
                let n = dir(*axis).unwrap_or([1.0, 0.0, 0.0]);
                let d = [p[0] - base[0], p[1] - base[1], p[2] - base[2]];
                let t = dot(d, n);
                let perp = [d[0] - t * n[0], d[1] - t * n[1], d[2] - t * n[2]];
                let dr = dot(perp, perp).sqrt() - radius;
                let da = (t - 0.5 * length).abs() - 0.5 * length;
                (dr.max(0.0).powi(2) + da.max(0.0).powi(2)).sqrt() + dr.max(da).min(0.0)
            }
            Solid::HalfSpace { point, normal } => {
                let n = dir(*normal).unwrap_or([1.0, 0.0, 0.0]);
                dot([p[0] - point[0], p[1] - point[1], p[2] - point[2]], n)
            }
            Solid::Union { parts } => parts
                .iter()
                .map(|s| s.distance(p))
                .fold(f64::INFINITY, f64::min),
            Solid::Intersection { parts } => parts
                .iter()
                .map(|s| s.distance(p))
                .fold(f64::NEG_INFINITY, f64::max),
            Solid::Difference { base, subtract } => base.distance(p).max(-subtract.distance(p)),
            Solid::Complement { of } => -of.distance(p),
            Solid::OrificePipe(o) => o.to_solid().distance(p),
        }
    }

    /// Unit normal at `p` pointing out of the solid (into the fluid), from a central-difference
    /// gradient of the distance with step `1e-7` m. Returns `[0,0,0]` where the gradient vanishes.
    pub fn normal(&self, p: [f64; 3]) -> [f64; 3] {
        let e = 1e-7;
        let mut g = [0.0; 3];
        for a in 0..3 {
            let mut pp = p;
            let mut pm = p;
            pp[a] += e;
            pm[a] -= e;
            g[a] = (self.distance(pp) - self.distance(pm)) / (2.0 * e);
        }
        let n = dot(g, g).sqrt();
        if n > 0.0 && n.is_finite() {
            [g[0] / n, g[1] / n, g[2] / n]
        } else {
            [0.0; 3]
        }
    }

    /// True if `p` lies in the fluid (distance > 0).
    pub fn is_fluid(&self, p: [f64; 3]) -> bool {
        self.distance(p) > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_distance_is_exact_inside_and_outside() {
        let b = Solid::Box {
            min: [0.0; 3],
            max: [1.0, 2.0, 3.0],
        };
        assert!((b.distance([0.5, 1.0, 1.0]) + 0.5).abs() < 1e-15);
        assert!((b.distance([2.0, 1.0, 1.0]) - 1.0).abs() < 1e-15);
        assert!((b.distance([2.0, 3.0, 1.0]) - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn cylinder_distance_and_normal_are_radial() {
        let c = Solid::Cylinder {
            base: [0.0; 3],
            axis: [1.0, 0.0, 0.0],
            length: 10.0,
            radius: 1.0,
        };
        assert!((c.distance([5.0, 2.0, 0.0]) - 1.0).abs() < 1e-14);
        assert!((c.distance([5.0, 0.0, 0.5]) + 0.5).abs() < 1e-14);
        let n = c.normal([5.0, 0.6, 0.8]);
        assert!((n[1] - 0.6).abs() < 1e-6 && (n[2] - 0.8).abs() < 1e-6 && n[0].abs() < 1e-6);
    }

    #[test]
    fn csg_difference_and_complement_have_the_right_sign() {
        let big = Solid::Box {
            min: [0.0; 3],
            max: [4.0; 3],
        };
        let hole = Solid::Cylinder {
            base: [2.0, 2.0, -1.0],
            axis: [0.0, 0.0, 1.0],
            length: 6.0,
            radius: 1.0,
        };
        let d = Solid::Difference {
            base: Box::new(big.clone()),
            subtract: Box::new(hole),
        };
        assert!(
            d.distance([2.0, 2.0, 2.0]) > 0.0,
            "inside the hole is fluid"
        );
        assert!(d.distance([0.5, 0.5, 2.0]) < 0.0, "the block is solid");
        let c = Solid::Complement { of: Box::new(big) };
        assert!(c.distance([2.0; 3]) > 0.0 && c.distance([5.0; 3]) < 0.0);
        let h = Solid::HalfSpace {
            point: [0.0; 3],
            normal: [0.0, 0.0, 2.0],
        };
        assert!((h.distance([1.0, 1.0, -0.25]) + 0.25).abs() < 1e-15);
    }

    #[test]
    fn orifice_pipe_has_fluid_in_duct_and_pipe_only() {
        let s = OrificePipe::default().to_solid();
        assert!(s.is_fluid([0.010, 0.001, 0.001]));
        assert!(s.is_fluid([0.060, 0.0036, 0.0036 + 1.1e-3]));
        assert!(!s.is_fluid([0.060, 0.0036, 0.0036 + 1.3e-3]));
        assert!(!s.is_fluid([0.060, 0.0005, 0.0005]));
        let sq = OrificePipe {
            pipe_shape: PipeShape::Square,
            ..Default::default()
        }
        .to_solid();
        assert!(sq.is_fluid([0.060, 0.0036 + 1.15e-3, 0.0036 + 1.15e-3]));
        assert!(!s.is_fluid([0.060, 0.0036 + 1.15e-3, 0.0036 + 1.15e-3]));
    }

    #[test]
    fn toml_description_deserialises_and_rejects_unknown_keys() {
        #[derive(Deserialize)]
        struct Case {
            solid: Solid,
        }
        let ok: Case = toml::from_str(
            "[solid]\ntype = \"difference\"\nbase = { type = \"box\", min = [0,0,0], max = [1,1,1] }\nsubtract = { type = \"orifice_pipe\", pipe_shape = \"square\" }\n",
        )
        .unwrap();
        ok.solid.validate().unwrap();
        let bad = toml::from_str::<Case>(
            "[solid]\ntype = \"box\"\nmin = [0,0,0]\nmax = [1,1,1]\nradius = 3\n",
        );
        assert!(bad.is_err());
        let neg: Case = toml::from_str(
            "[solid]\ntype = \"cylinder\"\nbase = [0,0,0]\naxis = [1,0,0]\nlength = 1\nradius = -1\n",
        )
        .unwrap();
        assert!(matches!(
            neg.solid.validate(),
            Err(GeomError::NotPositive { .. })
        ));
    }
}
