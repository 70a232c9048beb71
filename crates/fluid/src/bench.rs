//! Step-cost benchmark on the paper's orifice grid (72 × 9 × 9 cells, embedded circular pipe,
//! U_b = 0.1 m/s, Δt = 1.5e-4 s, limitedLinear convection): single phase, and with the inputs a
//! coupled run writes before every step — a smooth φ_f field of moving blobs (0.48 ≤ φ_f ≤ 1) with
//! U_s and an explicit drag force density — so that anything built from φ_f is stale every step.
//!
//! Both solvers are stepped alternately in chunks in the same process, so machine noise hits both
//! alike; only [`FluidSolver::step`] is timed (input generation is not).

use jamflow_geom::PipeShape;

use crate::cases::{extrude_inlet, orifice_config};
use crate::config::{Convection, InletProfile};
use crate::{FluidError, FluidSolver};

/// The benchmark configuration (the grid and settings of the coupled orifice runs).
pub fn orifice_bench_config() -> crate::FluidConfig {
    let mut cfg = orifice_config(
        1,
        0.1,
        PipeShape::Circle,
        InletProfile::SquareDuctExact,
        1.5e-4,
    );
    cfg.numerics.convection = Convection::LimitedLinear;
    // as the trials (`trial.momentum_predictor`, default false) and SediFoam: PISO without a
    // momentum predictor
    cfg.numerics.momentum_predictor = false;
    cfg
}

/// A solver on [`orifice_bench_config`] with the duct filled with the inlet profile.
pub fn orifice_bench_solver() -> Result<FluidSolver, FluidError> {
    let mut s = FluidSolver::new(orifice_bench_config())?;
    extrude_inlet(&mut s, 0.050);
    Ok(s)
}

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, top 53 bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A cloud of moving "grains", each a Gaussian kernel (σ = 1 mm, cut off at 3σ) of volume
/// `vol`, coarse grained onto the cells as a coupling would: φ_s, the kernel-weighted grain velocity
/// U_s, and an Ergun-like drag on the fluid. 600 grains stream through the duct (x wraps from
/// 50 mm back to 0), 150 jiggle in a jammed layer before the orifice (45–50 mm).
pub struct GrainCloud {
    /// x, y, z, vx, vy, vz, jiggle phase
    grains: Vec<[f64; 7]>,
    vol: f64,
}

impl Default for GrainCloud {
    fn default() -> Self {
        Self::new(600, 150, 7)
    }
}

const DUCT: [f64; 3] = [0.050, 0.0072, 0.0072];

impl GrainCloud {
    /// `moving` streaming and `jammed` jiggling grains, positions and velocities from `seed`; the
    /// grain volume makes the mean φ_s over the 50 mm duct 0.3.
    pub fn new(moving: usize, jammed: usize, seed: u64) -> Self {
        let mut r = Lcg(seed);
        let mut grains = Vec::with_capacity(moving + jammed);
        for i in 0..moving + jammed {
            let jam = i >= moving;
            let x = if jam {
                0.045 + 0.005 * r.next()
            } else {
                DUCT[0] * r.next()
            };
            let y = 0.0006 + 0.006 * r.next();
            let z = 0.0006 + 0.006 * r.next();
            let v = if jam {
                [0.0; 3]
            } else {
                [
                    0.05 + 0.1 * r.next(),
                    0.04 * (r.next() - 0.5),
                    0.04 * (r.next() - 0.5),
                ]
            };
            grains.push([x, y, z, v[0], v[1], v[2], std::f64::consts::TAU * r.next()]);
        }
        let vol = 0.3 * DUCT[0] * DUCT[1] * DUCT[2] / (moving + jammed).max(1) as f64;
        GrainCloud { grains, vol }
    }

    /// Grain centre and velocity at time t.
    fn state(&self, g: &[f64; 7], t: f64) -> ([f64; 3], [f64; 3]) {
        if g[3] == 0.0 {
            // jammed: ±0.2 mm jiggle at 20 Hz
            let w = std::f64::consts::TAU * 20.0;
            let s = (w * t + g[6]).sin();
            let c = (w * t + g[6]).cos();
            return (
                [g[0] + 2e-4 * s, g[1] + 2e-4 * c, g[2] - 2e-4 * s],
                [2e-4 * w * c, -2e-4 * w * s, -2e-4 * w * c],
            );
        }
        let refl = |x0: f64, v: f64, lo: f64, hi: f64| -> (f64, f64) {
            let l = hi - lo;
            let u = (x0 - lo + v * t).rem_euclid(2.0 * l);
            if u < l {
                (lo + u, v)
            } else {
                (lo + 2.0 * l - u, -v)
            }
        };
        let (y, vy) = refl(g[1], g[4], 0.0006, 0.0066);
        let (z, vz) = refl(g[2], g[5], 0.0006, 0.0066);
        (
            [(g[0] + g[3] * t).rem_euclid(DUCT[0]), y, z],
            [g[3], vy, vz],
        )
    }

    /// Write φ_f, U_s and the drag force density of step `k` (time k Δt, Δt = 1.5e-4 s) into the
    /// solver inputs. φ_f = 1 − 0.52 (1 − e^{−φ_s/0.52}) keeps 0.48 < φ_f ≤ 1; the drag is
    /// β (U_s − U_f) with the previous step's cell velocity, β = K φ_s² / φ_f, K = 1.5e5 kg/(m³ s).
    pub fn apply(&self, s: &mut FluidSolver, k: usize) {
        let g = *s.grid();
        let t = k as f64 * 1.5e-4;
        let nc = g.ncells();
        let mut phis = vec![0.0; nc];
        let mut mom = vec![[0.0; 3]; nc];
        let sigma: f64 = 0.001;
        let norm = self.vol / ((std::f64::consts::TAU).powf(1.5) * sigma.powi(3));
        for gr in &self.grains {
            let (x, v) = self.state(gr, t);
            let lo: [usize; 3] = std::array::from_fn(|a| {
                (((x[a] - 3.0 * sigma - g.origin[a]) / g.h[a])
                    .floor()
                    .max(0.0)) as usize
            });
            let hi: [usize; 3] = std::array::from_fn(|a| {
                ((((x[a] + 3.0 * sigma - g.origin[a]) / g.h[a])
                    .ceil()
                    .max(0.0)) as usize)
                    .min(g.n[a])
            });
            for kk in lo[2]..hi[2] {
                for j in lo[1]..hi[1] {
                    for i in lo[0]..hi[0] {
                        let c = g.cell(i, j, kk);
                        let p = g.cell_center(c);
                        let r2 =
                            (p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2);
                        let w = norm * (-0.5 * r2 / (sigma * sigma)).exp();
                        phis[c] += w;
                        for a in 0..3 {
                            mom[c][a] += w * v[a];
                        }
                    }
                }
            }
        }
        let vel: Vec<[f64; 3]> = (0..nc).map(|c| s.cell_velocity(c)).collect();
        let inp = s.inputs_mut();
        for c in 0..nc {
            let phi = 1.0 - 0.52 * (1.0 - (-phis[c] / 0.52).exp());
            let ps = 1.0 - phi;
            let beta = 1.5e5 * ps * ps / phi;
            inp.phi_f[c] = phi;
            for a in 0..3 {
                let us = if phis[c] > 1e-12 {
                    mom[c][a] / phis[c]
                } else {
                    0.0
                };
                inp.u_s[a][c] = us;
                inp.force[a][c] = beta * (us - vel[c][a]);
            }
        }
    }
}

/// Result of [`orifice_bench`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct OrificeBench {
    pub cells: usize,
    pub warmup_steps: usize,
    pub steps: usize,
    pub single_ms_per_step: f64,
    pub moving_ms_per_step: f64,
    pub single_p_iterations_per_step: f64,
    pub moving_p_iterations_per_step: f64,
    pub single_u_iterations_per_step: f64,
    pub moving_u_iterations_per_step: f64,
    /// Min / max of φ_f over the timed steps of the moving case.
    pub moving_phi_f_range: [f64; 2],
}

/// Step a single-phase and a moving-φ_f solver alternately (`chunk` steps each) for `steps` timed
/// steps after `warmup` untimed ones; times only [`FluidSolver::step`] (wall clock).
pub fn orifice_bench(
    warmup: usize,
    steps: usize,
    chunk: usize,
) -> Result<OrificeBench, FluidError> {
    let mut single = orifice_bench_solver()?;
    let mut moving = orifice_bench_solver()?;
    let blobs = GrainCloud::default();
    for k in 0..warmup {
        single.step()?;
        blobs.apply(&mut moving, k);
        moving.step()?;
    }
    let (mut ts, mut tm) = (0.0, 0.0);
    let (mut ps, mut pm, mut us, mut um) = (0usize, 0usize, 0usize, 0usize);
    let mut range = [f64::INFINITY, f64::NEG_INFINITY];
    let chunk = chunk.max(1);
    let mut done = 0;
    while done < steps {
        let n = chunk.min(steps - done);
        for _ in 0..n {
            let t0 = std::time::Instant::now();
            let st = single.step()?;
            ts += t0.elapsed().as_secs_f64();
            ps += st.p_iterations.iter().sum::<usize>();
            us += st.u_iterations.iter().sum::<usize>();
        }
        for i in 0..n {
            blobs.apply(&mut moving, warmup + done + i);
            for &v in &moving.inputs().phi_f {
                range[0] = range[0].min(v);
                range[1] = range[1].max(v);
            }
            let t0 = std::time::Instant::now();
            let st = moving.step()?;
            tm += t0.elapsed().as_secs_f64();
            pm += st.p_iterations.iter().sum::<usize>();
            um += st.u_iterations.iter().sum::<usize>();
        }
        done += n;
    }
    let k = steps.max(1) as f64;
    Ok(OrificeBench {
        cells: single.grid().ncells(),
        warmup_steps: warmup,
        steps,
        single_ms_per_step: 1e3 * ts / k,
        moving_ms_per_step: 1e3 * tm / k,
        single_p_iterations_per_step: ps as f64 / k,
        moving_p_iterations_per_step: pm as f64 / k,
        single_u_iterations_per_step: us as f64 / k,
        moving_u_iterations_per_step: um as f64 / k,
        moving_phi_f_range: range,
    })
}
