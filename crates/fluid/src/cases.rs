//! Validation cases shared by the unit tests and `jamflow validate cfd`.
//! Each returns measured numbers; the caller compares them with the analytic targets.

use jamflow_geom::{OrificePipe, PipeShape, Solid};

use crate::config::*;
use crate::{FluidError, FluidSolver};

/// Result of a developed-flow (periodic, fixed pressure gradient) run.
#[derive(Debug, Clone, Copy)]
pub struct Developed {
    pub mean_velocity: f64,
    pub umax_ratio: f64,
    pub flow_rate: f64,
    pub steps: usize,
}

fn steady_numerics(dt: f64) -> Numerics {
    let mut n = Numerics::with_dt(dt);
    n.u_tolerance = 1e-13;
    n.p_tolerance = 1e-13;
    n.p_rel_tol = 0.0;
    n.u_max_iter = 20000;
    n.p_max_iter = 20000;
    n.max_courant = 1e30;
    n
}

fn periodic_x_walls() -> Boundaries {
    Boundaries { x_min: Bc::Periodic, x_max: Bc::Periodic, ..Default::default() }
}

/// Centre value of a cross-section stored as `v[j + n k]`: the node value for odd n, tensor cubic
/// Lagrange interpolation of the 4 × 4 nearest nodes for even n.
pub fn centre_value(v: &[f64], n: usize) -> f64 {
    if n % 2 == 1 {
        return v[n / 2 + n * (n / 2)];
    }
    let w = [-1.0 / 16.0, 9.0 / 16.0, 9.0 / 16.0, -1.0 / 16.0];
    let m = n / 2;
    if n < 4 {
        return 0.25 * (v[m - 1 + n * (m - 1)] + v[m + n * (m - 1)] + v[m - 1 + n * m] + v[m + n * m]);
    }
    let mut s = 0.0;
    for (b, wb) in w.iter().enumerate() {
        for (a, wa) in w.iter().enumerate() {
            s += wa * wb * v[(m - 2 + a) + n * (m - 2 + b)];
        }
    }
    s
}

/// Square duct of side 1 (ν = ρ = 1, −dp/dx = 1), `n` × `n` cells, periodic in x with one cell.
pub fn square_duct_developed(n: usize) -> Result<Developed, FluidError> {
    let cfg = FluidConfig {
        grid: GridConfig { cells: [1, n, n], size: [1.0 / n as f64, 1.0, 1.0], origin: [0.0; 3] },
        boundaries: periodic_x_walls(),
        physics: Physics { rho: 1.0, nu: 1.0, gravity: [0.0; 3], pressure_gradient: [-1.0, 0.0, 0.0] },
        numerics: steady_numerics(1e6),
        solid: None,
    };
    let mut s = FluidSolver::new(cfg)?;
    for _ in 0..2 {
        s.step()?;
    }
    let g = *s.grid();
    let q: f64 = (0..g.nfaces(0)).map(|f| s.face_flux(0, f)).sum::<f64>();
    let um = q / 1.0;
    let u = s.face_velocity(0);
    let umax = centre_value(u, n);
    Ok(Developed { mean_velocity: um, umax_ratio: umax / um, flow_rate: q, steps: 2 })
}

/// Circular pipe of diameter D = 1 (ν = ρ = 1, −dp/dx = 1) as an embedded boundary in a square box
/// with `n_across` cells across D (box = D + 2 cells), periodic in x. Returns the flow rate.
pub fn pipe_embedded(n_across: usize) -> Result<Developed, FluidError> {
    pipe_embedded_with(n_across, 16)
}

/// [`pipe_embedded`] with a chosen number of cut-face samples per axis.
pub fn pipe_embedded_with(n_across: usize, face_samples: usize) -> Result<Developed, FluidError> {
    let h = 1.0 / n_across as f64;
    let nb = n_across + 2;
    let side = nb as f64 * h;
    let c = 0.5 * side;
    let solid = Solid::Complement {
        of: Box::new(Solid::Cylinder { base: [-1.0, c, c], axis: [1.0, 0.0, 0.0], length: 3.0, radius: 0.5 }),
    };
    let cfg = FluidConfig {
        grid: GridConfig { cells: [1, nb, nb], size: [h, side, side], origin: [0.0; 3] },
        boundaries: periodic_x_walls(),
        physics: Physics { rho: 1.0, nu: 1.0, gravity: [0.0; 3], pressure_gradient: [-1.0, 0.0, 0.0] },
        numerics: Numerics { cut_face_samples: face_samples, ..steady_numerics(1e6) },
        solid: Some(solid),
    };
    let mut s = FluidSolver::new(cfg)?;
    for _ in 0..2 {
        s.step()?;
    }
    let g = *s.grid();
    let q: f64 = (0..g.nfaces(0)).map(|f| s.face_flux(0, f)).sum::<f64>();
    let area = std::f64::consts::PI * 0.25;
    let um = q / area;
    let umax = centre_value(s.face_velocity(0), nb);
    Ok(Developed { mean_velocity: um, umax_ratio: umax / um, flow_rate: q, steps: 2 })
}

/// Hagen–Poiseuille flow rate π R⁴ G / (8 μ) for the [`pipe_embedded`] case.
pub fn hagen_poiseuille_q() -> f64 {
    std::f64::consts::PI * 0.5f64.powi(4) / 8.0
}

/// Observed order from errors at h, h/2, h/4: least-squares slope of log e vs log h.
pub fn observed_order(errors: &[f64]) -> f64 {
    let n = errors.len() as f64;
    let xs: Vec<f64> = (0..errors.len()).map(|i| -(i as f64) * 2f64.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.abs().ln()).collect();
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// The paper's orifice case config: duct 50 × 7.2 × 7.2 mm + pipe to 72 mm, `refine` × the paper's grid
/// (dx = 1 mm, dy = dz = 0.8 mm), inlet with mean `ub`, outlet p = 0.
pub fn orifice_config(refine: usize, ub: f64, shape: PipeShape, profile: InletProfile, dt: f64) -> FluidConfig {
    let r = refine.max(1);
    let mut num = Numerics::with_dt(dt);
    num.max_courant = 1.0;
    FluidConfig {
        grid: GridConfig { cells: [72 * r, 9 * r, 9 * r], size: [0.072, 0.0072, 0.0072], origin: [0.0; 3] },
        boundaries: Boundaries {
            x_min: Bc::Inlet(InletConfig { profile, mean_velocity: Some(ub), mean_velocity_table: None }),
            x_max: Bc::Outlet { pressure: 0.0 },
            ..Default::default()
        },
        physics: Physics::default(),
        numerics: num,
        solid: Some(Solid::OrificePipe(OrificePipe { pipe_shape: shape, ..Default::default() })),
    }
}
