//! Validation cases shared by the unit tests and `jamflow validate cfd`.
//! Each returns measured numbers; the caller compares them with the analytic targets.

use jamflow_geom::{OrificePipe, PipeShape, Solid};

use crate::config::Convection;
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
    Boundaries {
        x_min: Bc::Periodic,
        x_max: Bc::Periodic,
        ..Default::default()
    }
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
        return 0.25
            * (v[m - 1 + n * (m - 1)] + v[m + n * (m - 1)] + v[m - 1 + n * m] + v[m + n * m]);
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
        grid: GridConfig {
            cells: [1, n, n],
            size: [1.0 / n as f64, 1.0, 1.0],
            origin: [0.0; 3],
        },
        boundaries: periodic_x_walls(),
        physics: Physics {
            rho: 1.0,
            nu: 1.0,
            gravity: [0.0; 3],
            pressure_gradient: [-1.0, 0.0, 0.0],
        },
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
    Ok(Developed {
        mean_velocity: um,
        umax_ratio: umax / um,
        flow_rate: q,
        steps: 2,
    })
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
        of: Box::new(Solid::Cylinder {
            base: [-1.0, c, c],
            axis: [1.0, 0.0, 0.0],
            length: 3.0,
            radius: 0.5,
        }),
    };
    let cfg = FluidConfig {
        grid: GridConfig {
            cells: [1, nb, nb],
            size: [h, side, side],
            origin: [0.0; 3],
        },
        boundaries: periodic_x_walls(),
        physics: Physics {
            rho: 1.0,
            nu: 1.0,
            gravity: [0.0; 3],
            pressure_gradient: [-1.0, 0.0, 0.0],
        },
        numerics: Numerics {
            cut_face_samples: face_samples,
            ..steady_numerics(1e6)
        },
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
    Ok(Developed {
        mean_velocity: um,
        umax_ratio: umax / um,
        flow_rate: q,
        steps: 2,
    })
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
pub fn orifice_config(
    refine: usize,
    ub: f64,
    shape: PipeShape,
    profile: InletProfile,
    dt: f64,
) -> FluidConfig {
    let r = refine.max(1);
    let mut num = Numerics::with_dt(dt);
    num.max_courant = 1.0;
    FluidConfig {
        grid: GridConfig {
            cells: [72 * r, 9 * r, 9 * r],
            size: [0.072, 0.0072, 0.0072],
            origin: [0.0; 3],
        },
        boundaries: Boundaries {
            x_min: Bc::Inlet(InletConfig {
                profile,
                mean_velocity: Some(ub),
                mean_velocity_table: None,
            }),
            x_max: Bc::Outlet { pressure: 0.0 },
            ..Default::default()
        },
        physics: Physics::default(),
        numerics: num,
        solid: Some(Solid::OrificePipe(OrificePipe {
            pipe_shape: shape,
            ..Default::default()
        })),
    }
}

/// Copy the inlet-plane x-velocity along x for all free faces with x < `x_end` (initial condition).
pub fn extrude_inlet(s: &mut FluidSolver, x_end: f64) {
    let g = *s.grid();
    let d = g.nf(0);
    let u = s.face_velocity(0).to_vec();
    let open = s.face_open_fraction(0).to_vec();
    let uu = s.face_velocity_mut(0);
    for k in 0..d[2] {
        for j in 0..d[1] {
            let v0 = u[g.face(0, [0, j, k])];
            for i in 1..d[0] {
                let f = g.face(0, [i, j, k]);
                if g.origin[0] + i as f64 * g.h[0] < x_end && open[f] > 0.0 {
                    uu[f] = v0;
                }
            }
        }
    }
}

/// u_max/u_mean on the x-face plane nearest to `x` (centre value interpolated, mean = flux / duct area).
pub fn umax_ratio_at(s: &FluidSolver, x: f64, duct_area: f64) -> f64 {
    let g = *s.grid();
    let d = g.nf(0);
    let i = ((x - g.origin[0]) / g.h[0]).round() as usize;
    let mut plane = vec![0.0; d[1] * d[2]];
    let mut q = 0.0;
    for k in 0..d[2] {
        for j in 0..d[1] {
            let f = g.face(0, [i, j, k]);
            plane[j + d[1] * k] = s.face_velocity(0)[f];
            q += s.face_flux(0, f);
        }
    }
    centre_value(&plane, d[1]) / (q / duct_area)
}

/// Plane-averaged pressure at x (linear interpolation of the layer averages).
pub fn plane_pressure_at(s: &FluidSolver, x: f64) -> f64 {
    let pa = s.plane_averages();
    if pa.len() < 2 {
        return pa.first().map(|r| r[1]).unwrap_or(f64::NAN);
    }
    let g = s.grid();
    let xi = (x - g.origin[0]) / g.h[0] - 0.5;
    let i0 = (xi.floor().max(0.0) as usize).min(pa.len() - 2);
    let t = xi - i0 as f64;
    pa[i0][1] * (1.0 - t) + pa[i0 + 1][1] * t
}

/// Orifice run result.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OrificeResult {
    pub ub: f64,
    pub refine: usize,
    pub steps: usize,
    pub dt: f64,
    /// Time-averaged (second half of the run) ΔP from x = 45 mm to the outlet (Pa).
    pub dp_mean: f64,
    /// Standard deviation of ΔP over the averaging window (Pa): > 0 means unsteady.
    pub dp_std: f64,
    pub seconds_per_step: f64,
    pub max_mass_imbalance: f64,
}

/// Run the single-phase orifice case for `n_transits` pipe transit times (22 mm / V_o) after filling
/// the duct with the inlet profile; ΔP(45 mm → outlet) averaged over the second half.
pub fn orifice_dp(
    refine: usize,
    ub: f64,
    shape: PipeShape,
    convection: Convection,
    n_transits: f64,
) -> Result<OrificeResult, FluidError> {
    let vo = match shape {
        PipeShape::Circle => ub * 0.0072f64.powi(2) / (std::f64::consts::PI * 0.0012f64.powi(2)),
        PipeShape::Square => ub * 9.0,
    };
    let dx = 0.001 / refine as f64;
    let dt = (0.35 * dx / (2.0 * vo)).min(1e-4);
    let t_end = n_transits * 0.022 / vo;
    let steps = (t_end / dt).ceil() as usize;
    let mut cfg = orifice_config(refine, ub, shape, InletProfile::SquareDuctExact, dt);
    cfg.numerics.convection = convection;
    cfg.numerics.mass_tolerance = Some(1e-9);
    let mut s = FluidSolver::new(cfg)?;
    extrude_inlet(&mut s, 0.050);
    let mut samples = Vec::new();
    let mut mass: f64 = 0.0;
    let t0 = std::time::Instant::now();
    for k in 0..steps {
        let st = s.step()?;
        mass = mass.max(st.mass_imbalance);
        if k >= steps / 2 {
            samples.push(plane_pressure_at(&s, 0.045));
        }
    }
    let secs = t0.elapsed().as_secs_f64() / steps as f64;
    let n = samples.len() as f64;
    let m = samples.iter().sum::<f64>() / n;
    let sd = (samples.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    Ok(OrificeResult {
        ub,
        refine,
        steps,
        dt,
        dp_mean: m,
        dp_std: sd,
        seconds_per_step: secs,
        max_mass_imbalance: mass,
    })
}

/// V11 expectation for ΔP(45 mm → outlet): contraction ½ρV²(1 − σ² + K_c), K_c = 0.5(1 − σ), plus the
/// friction of the 22 mm pipe. Returns (ΔP, V_o, Re_o).
///
/// Friction: Blasius above Re_o = 2300; below it the flow is laminar and **developing** — the 22 mm
/// pipe is 9 D_o long while the laminar entrance length is ≈ 0.06 Re D_o (≈ 80 D_o at U_b = 0.05) —
/// so the apparent friction of the hydrodynamic entrance region is used
/// ([`laminar_apparent_fanning`], Shah 1978), which includes V11's "K(∞) ≈ 1.2–1.3 extra for laminar
/// development (Hagenbach)" for the part of the development that fits in the pipe. Deviation from
/// the letter of V11, which quotes the fully developed f = 64/Re there: that value
/// ([`v11_fully_developed_dp`]) is printed next to this one by `validate cfd`.
pub fn v11_expected_dp(ub: f64, shape: PipeShape) -> (f64, f64, f64) {
    v11_dp(ub, shape, true)
}

/// The V11 formula with the fully developed laminar friction f = fRe/Re below Re_o = 2300 (the
/// letter of V11; see [`v11_expected_dp`]).
pub fn v11_fully_developed_dp(ub: f64, shape: PipeShape) -> f64 {
    v11_dp(ub, shape, false).0
}

fn v11_dp(ub: f64, shape: PipeShape, developing: bool) -> (f64, f64, f64) {
    let rho = 1000.0;
    let nu = 1e-6;
    let a_duct = 0.0072f64.powi(2);
    let a_pipe = match shape {
        PipeShape::Circle => std::f64::consts::PI * 0.0012f64.powi(2),
        PipeShape::Square => 0.0024f64.powi(2),
    };
    let sigma = a_pipe / a_duct;
    let vo = ub / sigma;
    let d = 0.0024;
    let len = 0.022;
    let re = vo * d / nu;
    let q = 0.5 * rho * vo * vo;
    let kc = 0.5 * (1.0 - sigma);
    // Darcy friction factor (4 × Fanning) over the pipe length
    let f = if re >= 2300.0 {
        0.316 * re.powf(-0.25)
    } else if developing {
        4.0 * laminar_apparent_fanning(len / (d * re), shape) / re
    } else {
        4.0 * EntryConstants::of(shape).f_re / re
    };
    (q * (1.0 - sigma * sigma + kc) + f * len / d * q, vo, re)
}

/// Constants of Shah's entrance-region correlation (Shah 1978; Shah & London 1978): fully developed
/// Fanning f·Re, Hagenbach factor K(∞), and C.
struct EntryConstants {
    f_re: f64,
    k_inf: f64,
    c: f64,
}

impl EntryConstants {
    fn of(shape: PipeShape) -> Self {
        match shape {
            // circular tube
            PipeShape::Circle => EntryConstants {
                f_re: 16.0,
                k_inf: 1.25,
                c: 0.00021,
            },
            // square duct (rectangular, aspect ratio 1); f·Re = 14.227 is 56.91/4 of V10
            PipeShape::Square => EntryConstants {
                f_re: 14.227,
                k_inf: 1.43,
                c: 0.00029,
            },
        }
    }
}

/// Apparent Fanning friction × Re of laminar flow developing from a uniform inlet over a length
/// L, as a function of x⁺ = L/(D_h Re) (R. K. Shah, "A correlation for laminar hydrodynamic entry
/// length solutions for circular and noncircular ducts", J. Fluids Eng. 100 (1978) 177–179; ±2.4 %):
/// f_app Re = 3.44/√x⁺ + [K(∞)/(4x⁺) + f Re − 3.44/√x⁺] / (1 + C/x⁺²). It tends to the
/// fully developed f Re plus the Hagenbach term K(∞)/(4x⁺) for long ducts, so that
/// Δp = 4 f_app (L/D_h) ½ρu² = fully developed friction + K(∞) ½ρu².
pub fn laminar_apparent_fanning(x_plus: f64, shape: PipeShape) -> f64 {
    let k = EntryConstants::of(shape);
    let s = 3.44 / x_plus.sqrt();
    s + (k.k_inf / (4.0 * x_plus) + k.f_re - s) / (1.0 + k.c / (x_plus * x_plus))
}

/// V13 results: (imposed mean / U_b − 1, u_max/u_mean at 40 mm, at 45 mm) for the exact profile,
/// and u_max/u_mean at 45 mm with a uniform inlet; circular pipe, `refine` × the paper grid, U_b = 0.1,
/// limitedLinear convection (central produces spurious upstream wiggles at the under-resolved contraction).
pub fn inlet_development(
    refine: usize,
    profile: InletProfile,
    steps: usize,
) -> Result<(f64, f64, f64), FluidError> {
    let ub = 0.1;
    let dx = 0.001 / refine as f64;
    let dt = (0.35 * dx / (2.0 * 11.46 * ub)).min(1e-4);
    let mut cfg = orifice_config(refine, ub, PipeShape::Circle, profile, dt);
    cfg.numerics.convection = Convection::LimitedLinear;
    let mut s = FluidSolver::new(cfg)?;
    let mean_err = s.inlet_imposed_mean(0).unwrap_or(f64::NAN) / ub - 1.0;
    extrude_inlet(&mut s, 0.050);
    for _ in 0..steps {
        s.step()?;
    }
    let a = 0.0072f64.powi(2);
    Ok((
        mean_err,
        umax_ratio_at(&s, 0.040, a),
        umax_ratio_at(&s, 0.045, a),
    ))
}

/// V12: paper orifice grid, U_b = 0.1, with a Gaussian blob of solid (peak φ_s = 0.4) moving at
/// 0.1 m/s through the duct. Returns (max |in − out|/in, max |∇·(φ_s U_s + φ_f U_f)| V_c / Q_in) over the steps.
pub fn mass_conservation(steps: usize, mass_tolerance: f64) -> Result<(f64, f64), FluidError> {
    let mut cfg = orifice_config(
        1,
        0.1,
        PipeShape::Circle,
        InletProfile::SquareDuctExact,
        1e-4,
    );
    cfg.numerics.mass_tolerance = Some(mass_tolerance);
    let mut s = FluidSolver::new(cfg)?;
    let g = *s.grid();
    let (mut mi, mut md) = (0.0f64, 0.0f64);
    for k in 0..steps {
        let xc = 0.015 + 0.1 * (k as f64 + 1.0) * 1e-4 * 20.0;
        let sigma = 0.002;
        for c in 0..g.ncells() {
            let p = g.cell_center(c);
            let r2 = (p[0] - xc).powi(2) + (p[1] - 0.0036).powi(2) + (p[2] - 0.0036).powi(2);
            let phis = 0.4 * (-r2 / (sigma * sigma)).exp();
            s.inputs_mut().phi_f[c] = 1.0 - phis;
            s.inputs_mut().u_s[0][c] = 2.0 * (1.0 + (p[1] - 0.0036) * 100.0);
            s.inputs_mut().u_s[1][c] = 0.3 * (p[0] * 500.0).sin();
        }
        let st = s.step()?;
        mi = mi.max(st.mass_imbalance);
        // independent of the solver's own residual: recompute ∇·(φ_s U_s + φ_f U_f) from the fluxes
        let div = s.mixture_divergence();
        md = md.max(div.iter().fold(0.0f64, |m, v| m.max(v.abs())) / st.inflow);
    }
    Ok((mi, md))
}

/// Darcy: uniform φ_f, linear drag S = −K U_f (explicit, from the cell velocity of the previous step),
/// slip walls, uniform inlet of superficial velocity U (pure fluid enters), outlet p = 0, so the
/// interstitial velocity is U/φ_f and φ_f ∇p = S gives dp/dx = −K U/φ_f². Returns (measured dp/dx,
/// that analytic value).
pub fn darcy(phi_f: f64, k_drag: f64, u_in: f64) -> Result<(f64, f64), FluidError> {
    let mut num = Numerics::with_dt(1e-3);
    num.p_tolerance = 1e-14;
    num.p_rel_tol = 0.0;
    num.u_tolerance = 1e-14;
    let cfg = FluidConfig {
        grid: GridConfig {
            cells: [20, 3, 3],
            size: [0.02, 0.003, 0.003],
            origin: [0.0; 3],
        },
        boundaries: Boundaries {
            x_min: Bc::Inlet(InletConfig {
                profile: InletProfile::Uniform,
                mean_velocity: Some(u_in),
                mean_velocity_table: None,
            }),
            x_max: Bc::Outlet { pressure: 0.0 },
            y_min: Bc::Slip,
            y_max: Bc::Slip,
            z_min: Bc::Slip,
            z_max: Bc::Slip,
        },
        physics: Physics::default(),
        numerics: num,
        solid: None,
    };
    let mut s = FluidSolver::new(cfg)?;
    let g = *s.grid();
    for c in 0..g.ncells() {
        s.inputs_mut().phi_f[c] = phi_f;
    }
    for _ in 0..20 {
        for c in 0..g.ncells() {
            let u = s.cell_velocity(c);
            for (a, ua) in u.iter().enumerate() {
                s.inputs_mut().force[a][c] = -k_drag * ua;
            }
        }
        s.step()?;
    }
    let p = s.pressure();
    let (c1, c2) = (g.cell(5, 1, 1), g.cell(15, 1, 1));
    let gp = s.pressure_gradient(g.cell(10, 1, 1))[0];
    let fd = (p[c2] - p[c1]) / (10.0 * g.h[0]);
    if (gp / fd - 1.0).abs() > 1e-7 {
        return Err(FluidError::Config(format!(
            "cell pressure gradient {gp} disagrees with the difference quotient {fd}"
        )));
    }
    Ok((fd, -k_drag * u_in / (phi_f * phi_f)))
}

/// Manufactured VANS solution on the unit square (n × n × 1 cells), periodic in x, no-slip walls at
/// y = 0, 1, ρ = 1, ν = 0.2: φ_f = 0.7 + 0.2 sin 2πx cos 2πy,
/// φ_f u = (½ sin 2πx sin 2πy, −cos 2πx sin² πy) (so ∇·(φ_f u) = 0 and u = 0 on the walls),
/// p = 0.1 cos 2πx cos 2πy.
/// The forcing is passed through the coupling force density. Returns the RMS error of the face velocities.
pub fn mms_vans(n: usize) -> Result<f64, FluidError> {
    use std::f64::consts::PI;
    let nu = 0.2;
    let tp = 2.0 * PI;
    let phi = move |x: f64, y: f64| 0.7 + 0.2 * (tp * x).sin() * (tp * y).cos();
    let uex = move |x: f64, y: f64| {
        [
            0.5 * (tp * x).sin() * (tp * y).sin() / phi(x, y),
            -(tp * x).cos() * (PI * y).sin().powi(2) / phi(x, y),
        ]
    };
    let pex = move |x: f64, y: f64| 0.1 * (tp * x).cos() * (tp * y).cos();
    // force per unit mass f = u·∇u + ∇p − ν∇²u by 4th-order finite differences of the closed forms
    let e = 1e-3;
    let d1 = |f: &dyn Fn(f64, f64) -> f64, x: f64, y: f64, ax: usize| {
        let g = |t: f64| if ax == 0 { f(x + t, y) } else { f(x, y + t) };
        (-g(2.0 * e) + 8.0 * g(e) - 8.0 * g(-e) + g(-2.0 * e)) / (12.0 * e)
    };
    let d2 = |f: &dyn Fn(f64, f64) -> f64, x: f64, y: f64, ax: usize| {
        let g = |t: f64| if ax == 0 { f(x + t, y) } else { f(x, y + t) };
        (-g(2.0 * e) + 16.0 * g(e) - 30.0 * g(0.0) + 16.0 * g(-e) - g(-2.0 * e)) / (12.0 * e * e)
    };
    let force = |x: f64, y: f64| -> [f64; 2] {
        let u = uex(x, y);
        let comp = |c: usize| move |x: f64, y: f64| uex(x, y)[c];
        let mut out = [0.0; 2];
        for (c, o) in out.iter_mut().enumerate() {
            let fc = comp(c);
            let conv = u[0] * d1(&fc, x, y, 0) + u[1] * d1(&fc, x, y, 1);
            let lap = d2(&fc, x, y, 0) + d2(&fc, x, y, 1);
            *o = conv + d1(&pex, x, y, c) - nu * lap;
        }
        out
    };
    let h = 1.0 / n as f64;
    let mut num = Numerics::with_dt(0.1 * h);
    num.max_courant = 10.0;
    num.p_tolerance = 1e-12;
    num.p_rel_tol = 0.0;
    num.u_tolerance = 1e-12;
    num.n_correctors = 3;
    let cfg = FluidConfig {
        grid: GridConfig {
            cells: [n, n, 1],
            size: [1.0, 1.0, h],
            origin: [0.0; 3],
        },
        boundaries: Boundaries {
            x_min: Bc::Periodic,
            x_max: Bc::Periodic,
            y_min: Bc::Wall,
            y_max: Bc::Wall,
            z_min: Bc::Periodic,
            z_max: Bc::Periodic,
        },
        physics: Physics {
            rho: 1.0,
            nu,
            gravity: [0.0; 3],
            pressure_gradient: [0.0; 3],
        },
        numerics: num,
        solid: None,
    };
    let mut s = FluidSolver::new(cfg)?;
    let g = *s.grid();
    for c in 0..g.ncells() {
        let p = g.cell_center(c);
        let ph = phi(p[0], p[1]);
        let f = force(p[0], p[1]);
        let inp = s.inputs_mut();
        inp.phi_f[c] = ph;
        inp.force[0][c] = ph * f[0];
        inp.force[1][c] = ph * f[1];
    }
    s.set_velocity(|p| {
        let u = uex(p[0], p[1]);
        [u[0], u[1], 0.0]
    });
    let mut prev = s.face_velocity(0).to_vec();
    for k in 0..20000 {
        s.step()?;
        let cur = s.face_velocity(0);
        let ch = cur
            .iter()
            .zip(&prev)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        prev.copy_from_slice(cur);
        if std::env::var("MMS_DEBUG").is_ok() && k % 200 == 0 {
            eprintln!(
                "mms n {n} step {k} change {ch:.3e} p {:?}",
                s.last_stats().p_iterations
            );
        }
        if k > 10 && ch < 1e-11 {
            break;
        }
    }
    let mut se = 0.0;
    let mut cnt = 0usize;
    for a in 0..2 {
        for f in 0..g.nfaces(a) {
            let p = g.face_center(a, f);
            let ue = uex(p[0], p[1])[a];
            se += (s.face_velocity(a)[f] - ue).powi(2);
            cnt += 1;
        }
    }
    Ok((se / cnt as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shah_entrance_friction_tends_to_fully_developed_plus_hagenbach_and_matches_hand_values() {
        for (shape, f_re, k_inf) in [
            (PipeShape::Circle, 16.0, 1.25),
            (PipeShape::Square, 14.227, 1.43),
        ] {
            // long duct: f_app Re → f Re + K(∞)/(4x⁺)
            let x = 10.0;
            let f = laminar_apparent_fanning(x, shape);
            assert!(
                (f - (f_re + k_inf / (4.0 * x))).abs() < 2e-3 * f_re,
                "{shape:?}: {f}"
            );
            // very short duct: the boundary-layer limit 3.44/√x⁺ dominates
            let x = 1e-6;
            let f = laminar_apparent_fanning(x, shape);
            assert!((f * x.sqrt() / 3.44 - 1.0).abs() < 0.02, "{shape:?}: {f}");
        }
        // circle at U_b = 0.05: Re_o = 1375.1, x⁺ = 22/(2.4 Re_o) = 6.666e-3, by hand
        // 3.44/√x⁺ = 42.13, [1.25/(4x⁺) + 16 − 42.13]/(1 + 0.00021/x⁺²) = 20.75/5.726 = 3.62
        let (dp, vo, re) = v11_expected_dp(0.05, PipeShape::Circle);
        assert!(
            (re - 1375.1).abs() < 0.5 && (vo - 0.5730).abs() < 1e-3,
            "{vo} {re}"
        );
        let f = laminar_apparent_fanning(0.022 / (0.0024 * re), PipeShape::Circle);
        assert!((f - 45.75).abs() < 0.05, "{f}");
        // ΔP = ½ρV²(1 − σ² + K_c) + 4 f_app/Re (L/D) ½ρV² = 237.8 + 200.3 Pa; the fully developed
        // laminar friction gives 237.8 + 70.0 Pa (V11's 240 + 70)
        assert!((dp - 438.1).abs() < 0.5, "{dp}");
        let fd = v11_fully_developed_dp(0.05, PipeShape::Circle);
        assert!((fd - 307.8).abs() < 0.5, "{fd}");
        // above Re_o = 2300 both are the same (Blasius)
        assert_eq!(
            v11_expected_dp(0.2, PipeShape::Circle).0,
            v11_fully_developed_dp(0.2, PipeShape::Circle)
        );
    }
}
