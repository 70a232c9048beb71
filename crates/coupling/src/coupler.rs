//! The coupled time step of SPEC §3, in one place.
//!
//! One coupling step t^m → t^{m+1} = t^m + Δt_CFD, Δt_CFD = n Δt_DEM:
//!
//! 1. **fluid solve** with the current φ_s, U_s and drag source S (built in step 4 of the previous
//!    coupling step);
//! 2. **fluid force on the particles** from the new fluid: F_i = F_drag,i − V_p,i (∇p)_i with the
//!    drag law at the particle's fluid fraction and slip Ũ_f − U_p (host cell, or trilinear);
//! 3. **n DEM sub-steps** with the fluid frozen; the force is re-evaluated every k sub-steps
//!    (default k = n, once per coupling step, as SediFoam) and held constant in between;
//! 4. **coarse graining** of the new particle state (PCM deposit, then diffusion): φ_s, φ_s U_s and
//!    the drag source, which is minus the sub-step average of the drag actually applied to each
//!    particle, deposited at its new host cell.
//!
//! The checked momentum identity: the impulse the fluid receives from S over a coupling step
//! (Σ_c S_c V_c Δt_CFD, V_c the fluid volume of the cell) equals minus the drag impulse the particles
//! received over the sub-steps S was deposited from (one coupling step of lag, by this order).
//! Fixed particles are invisible to the fluid; held particles are averaged and receive drag.

use std::collections::HashMap;
use std::time::Instant;

use jamflow_core::vec3::{add, dot, norm, scale, sub, V3};
use jamflow_dem::{ContactModel, DemError, DemWorld, State};
use jamflow_fluid::config::{Bc, InletProfile};
use jamflow_fluid::{FluidError, FluidSolver};
use serde::Serialize;

use crate::coarse::{CoarseError, CoarseGrid, SmoothingOptions};
use crate::config::{CouplingConfig, Lookup};
use crate::drag::{Carrier, DragLaw};

/// Coupling failures.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    #[error("coupling set-up: {0}")]
    Setup(String),
    #[error("fluid: {0}")]
    Fluid(#[from] FluidError),
    #[error("DEM: {0}")]
    Dem(#[from] DemError),
    #[error("coarse graining: {0}")]
    Coarse(#[from] CoarseError),
    #[error("coupling step {step}: non-finite fluid force on particle id {id} at {x:?}")]
    NonFinite { step: u64, id: u64, x: V3 },
}

/// The chosen time steps.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct StepPlan {
    /// DEM step (s).
    pub dt_dem: f64,
    /// Coupling (fluid) step (s), = substeps × dt_dem.
    pub dt_cfd: f64,
    /// DEM steps per coupling step n.
    pub substeps: u64,
    /// DEM steps between fluid-force evaluations k.
    pub force_interval: u64,
    /// Velocity scale of the Courant estimate, per axis (m/s).
    pub velocity_estimate: V3,
    /// Estimated Courant number max over axes of velocity_estimate × dt_cfd / h.
    pub courant_estimate: f64,
    /// Particle response time at the densest fluid copy (1 − cap), Re → 0 (s).
    pub particle_response_time: f64,
    /// Whether dt_cfd was chosen automatically.
    pub auto: bool,
}

/// Inputs of [`plan_steps`].
#[derive(Debug, Clone, Copy)]
pub struct PlanInput {
    /// DEM step fixed by the case (already checked against the collision rule), or None.
    pub dem_dt: Option<f64>,
    /// Largest DEM step the collision rule allows (s).
    pub dem_dt_max: f64,
    /// Velocity scale for the Courant limit, per axis (m/s).
    pub velocity: V3,
    /// Fluid cell size per axis (m).
    pub h: V3,
    /// The fluid's Courant limit.
    pub max_courant: f64,
    /// Particle response time (s), see [`StepPlan::particle_response_time`].
    pub response_time: f64,
}

/// Choose Δt_DEM, n and k (SPEC §3): Δt_CFD an integer multiple of Δt_DEM; automatic Δt_CFD from
/// the Courant target, at most `max_substeps` DEM steps; a case whose steps break the Courant
/// limit, or whose force interval is longer than the particle response time (explicit particle
/// drag would overshoot), is refused with the key and the reason.
pub fn plan_steps(cfg: &CouplingConfig, inp: PlanInput) -> Result<StepPlan, (String, String)> {
    let dem_limit = inp.dem_dt.unwrap_or(inp.dem_dt_max);
    let tau = inp.response_time;
    let (dt_dem, n, auto) = match cfg.dt_cfd.value() {
        Some(dt_cfd) => {
            if let Some(dd) = inp.dem_dt {
                let n = (dt_cfd / dd).round().max(1.0);
                if ((n * dd - dt_cfd) / dt_cfd).abs() > 1e-9 {
                    return Err((
                        "coupling.dt_cfd".into(),
                        format!(
                            "Δt_CFD = {dt_cfd:e} s is not an integer multiple of run.dt = {dd:e} s"
                        ),
                    ));
                }
                (dd, n as u64, false)
            } else {
                let n = (dt_cfd / inp.dem_dt_max * (1.0 - 1e-12)).ceil().max(1.0) as u64;
                (dt_cfd / n as f64, n, false)
            }
        }
        None => {
            let co_dt = (0..3)
                .filter(|&a| inp.velocity[a] > 0.0)
                .map(|a| cfg.courant_target * inp.h[a] / inp.velocity[a])
                .fold(f64::INFINITY, f64::min);
            let k_cap = if tau.is_finite() {
                (0.5 * tau / dem_limit).floor()
            } else {
                f64::INFINITY
            };
            let n = (co_dt / dem_limit)
                .floor()
                .min(cfg.max_substeps as f64)
                .min(match cfg.force_interval {
                    Some(_) => f64::INFINITY,
                    None => k_cap,
                })
                .max(1.0) as u64;
            (dem_limit, n, true)
        }
    };
    let dt_cfd = n as f64 * dt_dem;
    let k = cfg.force_interval.unwrap_or(n);
    if k > n {
        return Err((
            "coupling.force_interval".into(),
            format!("{k} DEM steps is longer than the coupling step ({n} DEM steps)"),
        ));
    }
    let (co, axis) = (0..3)
        .map(|a| (inp.velocity[a] * dt_cfd / inp.h[a], a))
        .fold((0.0, 0), |m, x| if x.0 > m.0 { x } else { m });
    if co > inp.max_courant {
        return Err((
            "coupling.dt_cfd".into(),
            format!(
                "Δt_CFD = {dt_cfd:e} s gives an estimated Courant number {co:.3} (velocity scale \
                 {:.4} m/s along {}, cell {:.3e} m) above the limit {}",
                inp.velocity[axis],
                ["x", "y", "z"][axis],
                inp.h[axis],
                inp.max_courant
            ),
        ));
    }
    if k as f64 * dt_dem > tau {
        return Err((
            "coupling.force_interval".into(),
            format!(
                "the fluid force is held for {:e} s, longer than the particle response time \
                 {tau:e} s at φ_f = 1 − phi_s_cap (the explicit drag would overshoot); lower \
                 dt_cfd or force_interval",
                k as f64 * dt_dem
            ),
        ));
    }
    Ok(StepPlan {
        dt_dem,
        dt_cfd,
        substeps: n,
        force_interval: k,
        velocity_estimate: inp.velocity,
        courant_estimate: co,
        particle_response_time: tau,
        auto,
    })
}

/// Velocity scale per axis for the Courant estimate: along an inlet's axis, the largest mean
/// velocity times the profile's peak factor (at least 2.1, a developed duct or pipe) times the ratio
/// of the inlet area to the smallest open cross-section along that axis; on every axis the largest
/// current face velocity of the fluid and `extra` (particle speeds, a case's `velocity_scale`).
pub fn velocity_estimate(fluid: &FluidSolver, extra: f64) -> V3 {
    let g = *fluid.grid();
    let cfg = fluid.config();
    let mut out = [extra; 3];
    for (a, ua) in out.iter_mut().enumerate() {
        let mut u = *ua;
        u = u.max(
            fluid
                .face_velocity(a)
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs())),
        );
        for s in 0..2 {
            if let Bc::Inlet(inl) = cfg.boundaries.get(a, s) {
                let mean = match &inl.mean_velocity_table {
                    Some(t) => t.iter().fold(0.0f64, |m, r| m.max(r[1].abs())),
                    None => inl.mean_velocity.unwrap_or(0.0).abs(),
                };
                let peak: f64 = match inl.profile {
                    InletProfile::SquareDuctExact => 2.0963,
                    InletProfile::ParabolaProduct => 2.25,
                    InletProfile::Uniform => 1.0,
                };
                let (t1, t2) = ((a + 1) % 3, (a + 2) % 3);
                let a_in = cfg.grid.size[t1] * cfg.grid.size[t2];
                let open = fluid.face_open_fraction(a);
                let nf = g.nf(a);
                let af = g.face_area(a);
                let mut a_min = f64::INFINITY;
                for i in 0..nf[a] {
                    let mut s_open = 0.0;
                    for j in 0..nf[t1] {
                        for k in 0..nf[t2] {
                            let mut idx = [0usize; 3];
                            idx[a] = i;
                            idx[t1] = j;
                            idx[t2] = k;
                            s_open += open[g.face(a, idx)] * af;
                        }
                    }
                    if s_open > 0.0 {
                        a_min = a_min.min(s_open);
                    }
                }
                let ratio = if a_min.is_finite() { a_in / a_min } else { 1.0 };
                u = u.max(mean * peak.max(2.1) * ratio.max(1.0));
            }
        }
        *ua = u;
    }
    out
}

/// Per-coupling-step diagnostics (SPEC §3 / issue: the CSV time series).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct CouplingStats {
    pub step: u64,
    pub time: f64,
    /// Σ F_drag on the coupled particles at the last force evaluation (N).
    pub drag_on_particles: V3,
    /// Σ_c S_c V_c of the source the fluid integrated in this step (N).
    pub drag_on_fluid: V3,
    /// |I_fluid + I_particles| / max(|I_fluid|, |I_particles|) of this step (0 without drag).
    pub momentum_mismatch: f64,
    /// Σ φ_s V_c (m³) of the smoothed, uncapped field.
    pub solid_volume_grid: f64,
    /// Σ V_p of the coupled (moving and held) particles with a host cell (m³).
    pub solid_volume_particles: f64,
    pub max_phi_s: f64,
    /// Cells where the φ_s cap acted in the fluid's copy.
    pub capped_cells: u64,
    /// Largest particle Reynolds number |u_r| d/ν.
    pub max_particle_re: f64,
    /// Fluid Courant number of this step.
    pub courant: f64,
    /// Coupled particles without a host cell (outside the fluid grid): no fluid force.
    pub uncoupled_particles: u64,
}

/// Accumulated wall-clock split (s).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct TimeSplit {
    pub dem_s: f64,
    pub cfd_s: f64,
    /// Averaging, drag, exchange.
    pub coupling_s: f64,
    pub steps: u64,
    /// Largest momentum mismatch seen.
    pub max_momentum_mismatch: f64,
    /// Coupling steps in which the φ_s cap acted somewhere.
    pub capped_steps: u64,
    /// Coupling steps whose fluid solve was sub-cycled (`coupling.fluid_subcycling`).
    pub fluid_subcycled_steps: u64,
    /// Largest number of fluid sub-steps in one coupling step (0 = never sub-cycled).
    pub max_fluid_subcycles: u64,
}

/// Most fluid sub-steps per coupling step (`CouplingConfig::fluid_subcycling`).
pub const MAX_FLUID_SUBCYCLES: u64 = 64;

/// Fluid + particles + the exchange between them.
pub struct CoupledSystem<M: ContactModel> {
    pub fluid: FluidSolver,
    pub dem: DemWorld<M>,
    pub cg: CoarseGrid,
    pub cfg: CouplingConfig,
    pub plan: StepPlan,
    drag: Box<dyn DragLaw>,
    carrier: Carrier,
    /// Smoothed, uncapped φ_s.
    pub phi_s: Vec<f64>,
    phis_us: [Vec<f64>; 3],
    /// The drag source S on the fluid (N/m³).
    source: [Vec<f64>; 3],
    /// Ũ_f, the fluid velocity the particles see (cell field).
    uf: [Vec<f64>; 3],
    /// Per particle: Σ over the sub-steps of the applied drag (N × steps), and the ids in the order
    /// it was accumulated (the DEM may reorder particles).
    drag_sum: Vec<V3>,
    drag_ids: Vec<u64>,
    /// Drag impulse of the particles over the sub-steps the current source was deposited from.
    pending_impulse: V3,
    pub step: u64,
    pub last: CouplingStats,
    pub split: TimeSplit,
}

/// Particle response time ρ_s/(J_d φ_f) at φ_f = 1 − cap and vanishing slip (the fastest drag
/// relaxation a coupled particle can have), minimised over the coupled particles.
pub fn response_time<M: ContactModel>(
    dem: &DemWorld<M>,
    drag: &dyn DragLaw,
    carrier: Carrier,
    cap: f64,
) -> f64 {
    let p = &dem.state.p;
    let phi_f = 1.0 - cap;
    let mut tau = f64::INFINITY;
    for i in 0..p.len() {
        if p.state[i] != State::Moving {
            continue;
        }
        let d = 2.0 * p.radius[i];
        let vp = std::f64::consts::PI / 6.0 * d * d * d;
        let rho_s = p.mass[i] / vp;
        let j = drag.coefficient(phi_f, 0.0, d, carrier);
        if j > 0.0 {
            tau = tau.min(rho_s / (j * phi_f));
        }
    }
    tau
}

/// Particles the fluid sees: moving and held ones (fixed lining and parked particles are
/// invisible to it).
fn coupled(s: State) -> bool {
    matches!(s, State::Moving | State::Held)
}

fn volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

impl<M: ContactModel> CoupledSystem<M> {
    /// Couple a fluid solver and a DEM world. `dem_dt` is the DEM step the case fixes (None:
    /// "auto"), `dem_dt_max` the collision-rule limit. Sets both time steps.
    pub fn new(
        mut fluid: FluidSolver,
        mut dem: DemWorld<M>,
        cfg: CouplingConfig,
        dem_dt: Option<f64>,
        dem_dt_max: f64,
    ) -> Result<Self, CouplingError> {
        cfg.check()
            .map_err(|(k, r)| CouplingError::Setup(format!("coupling.{k}: {r}")))?;
        let g = *fluid.grid();
        let gf = fluid.config().physics.gravity;
        if (0..3).any(|a| (gf[a] - dem.params.gravity[a]).abs() > 1e-12 * (1.0 + gf[a].abs())) {
            return Err(CouplingError::Setup(format!(
                "fluid gravity {gf:?} differs from the particle gravity {:?}; buoyancy enters \
                 through −V_p∇p, so they must be equal",
                dem.params.gravity
            )));
        }
        let p = &dem.state.p;
        let coupled_d: Vec<f64> = (0..p.len())
            .filter(|&i| coupled(p.state[i]))
            .map(|i| 2.0 * p.radius[i])
            .collect();
        let d_mean = if coupled_d.is_empty() {
            0.0
        } else {
            coupled_d.iter().sum::<f64>() / coupled_d.len() as f64
        };
        let b = cfg.bandwidth.unwrap_or(2.0 * d_mean);
        let open: [&[f64]; 3] = [
            fluid.face_open_fraction(0),
            fluid.face_open_fraction(1),
            fluid.face_open_fraction(2),
        ];
        let cg = CoarseGrid::new(
            &g,
            fluid.cut_fraction(),
            open,
            SmoothingOptions {
                bandwidth: b,
                steps: cfg.diffusion_steps,
                method: cfg.smoothing,
            },
        )?;
        let drag = cfg.drag.build();
        let ph = &fluid.config().physics;
        let carrier = Carrier {
            rho: ph.rho,
            nu: ph.nu,
        };
        let vmax = (0..p.len())
            .filter(|&i| p.state[i].is_moving())
            .map(|i| norm(p.v[i]))
            .fold(0.0, f64::max);
        let u_est = velocity_estimate(&fluid, vmax.max(cfg.velocity_scale.unwrap_or(0.0)));
        let tau = response_time(&dem, drag.as_ref(), carrier, cfg.phi_s_cap);
        let plan = plan_steps(
            &cfg,
            PlanInput {
                dem_dt,
                dem_dt_max,
                velocity: u_est,
                h: g.h,
                max_courant: fluid.config().numerics.max_courant,
                response_time: tau,
            },
        )
        .map_err(|(k, r)| CouplingError::Setup(format!("{k}: {r}")))?;
        fluid.set_dt(plan.dt_cfd);
        // the DEM's threads are idle while the fluid steps (SPEC §3 order: no overlap)
        fluid.set_pool(dem.pool());
        dem.params.dt = plan.dt_dem;
        let nc = g.ncells();
        let z = || std::array::from_fn(|_| vec![0.0; nc]);
        let mut sys = CoupledSystem {
            fluid,
            dem,
            cg,
            cfg,
            plan,
            drag,
            carrier,
            phi_s: vec![0.0; nc],
            phis_us: z(),
            source: z(),
            uf: z(),
            drag_sum: Vec::new(),
            drag_ids: Vec::new(),
            pending_impulse: [0.0; 3],
            step: 0,
            last: CouplingStats::default(),
            split: TimeSplit::default(),
        };
        sys.dem.setup()?;
        // the first fluid step sees the initial particle state and no drag
        sys.reset_drag_sums();
        sys.coarse_grain();
        Ok(sys)
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.fluid.time()
    }

    pub fn drag_law(&self) -> &dyn DragLaw {
        self.drag.as_ref()
    }

    /// The smoothed solid velocity field (cell, m/s) the fluid receives.
    pub fn solid_velocity(&self) -> &[Vec<f64>; 3] {
        &self.fluid.inputs().u_s
    }

    /// Ũ_f, the fluid velocity the particles see (cell field, m/s; smoothed φ_f U_f / φ_f with
    /// `smooth_fluid_velocity`).
    pub fn fluid_velocity_seen(&self) -> &[Vec<f64>; 3] {
        &self.uf
    }

    /// The drag source on the fluid (N/m³).
    pub fn source(&self) -> &[Vec<f64>; 3] {
        &self.source
    }

    /// One coupling step (SPEC §3).
    pub fn step(&mut self) -> Result<&CouplingStats, CouplingError> {
        // (1) fluid solve with the current φ_s, U_s and drag source
        let t = Instant::now();
        let fstats = self.fluid_step()?;
        self.split.cfd_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let fluid_force = self.source_total();
        let dt_cfd = self.plan.dt_cfd;
        let i_fluid = scale(fluid_force, dt_cfd);
        let i_part = self.pending_impulse;
        let denom = norm(i_fluid).max(norm(i_part));
        let mismatch = if denom > 0.0 {
            norm(add(i_fluid, i_part)) / denom
        } else {
            0.0
        };
        self.last.drag_on_fluid = fluid_force;
        self.last.momentum_mismatch = mismatch;
        self.last.courant = fstats.courant;
        self.split.max_momentum_mismatch = self.split.max_momentum_mismatch.max(mismatch);

        // (2) the fluid the particles see: Ũ_f from the new fluid
        self.update_fluid_velocity();
        self.reset_drag_sums();
        self.split.coupling_s += t.elapsed().as_secs_f64();

        // (3) n DEM sub-steps, fluid frozen, force re-evaluated every k sub-steps
        let n = self.plan.substeps;
        let k = self.plan.force_interval;
        let mut done = 0;
        while done < n {
            let m = k.min(n - done);
            let t = Instant::now();
            self.apply_fluid_force(m)?;
            self.split.coupling_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            self.dem.run(m)?;
            self.split.dem_s += t.elapsed().as_secs_f64();
            done += m;
        }

        // (4) coarse-grain the new particle state; the next source is the sub-step average drag
        let t = Instant::now();
        self.coarse_grain();
        self.split.coupling_s += t.elapsed().as_secs_f64();
        self.step += 1;
        self.split.steps += 1;
        self.last.step = self.step;
        self.last.time = self.time();
        Ok(&self.last)
    }

    /// Step (1): the fluid over one coupling interval Δt_CFD. With `fluid_subcycling`, when the
    /// Courant number of the current velocity over Δt_CFD exceeds `courant_target` the interval is
    /// split into m = ⌈Co/courant_target⌉ equal fluid steps (at most [`MAX_FLUID_SUBCYCLES`]; a
    /// flow that needs more is left to the fluid's own Courant check, which stops the run). The
    /// inputs φ_f, U_s and the drag source are held over the interval, so the fluid receives the
    /// same drag impulse S Δt_CFD and the momentum identity is unchanged; the DEM sub-steps and
    /// the coupling interval do not change, and a step below the target is bit-identical to an
    /// unsub-cycled one.
    fn fluid_step(&mut self) -> Result<jamflow_fluid::StepStats, CouplingError> {
        let dt = self.plan.dt_cfd;
        let co = self.fluid.courant();
        let target = self.cfg.courant_target;
        let m = if self.cfg.fluid_subcycling && co > target {
            (co / target).ceil() as u64
        } else {
            1
        };
        if m <= 1 || m > MAX_FLUID_SUBCYCLES {
            return Ok(self.fluid.step()?);
        }
        self.fluid.set_dt(dt / m as f64);
        let mut stats = None;
        for _ in 0..m {
            match self.fluid.step() {
                Ok(s) => stats = Some(s),
                Err(e) => {
                    self.fluid.set_dt(dt);
                    return Err(e.into());
                }
            }
        }
        self.fluid.set_dt(dt);
        self.split.fluid_subcycled_steps += 1;
        self.split.max_fluid_subcycles = self.split.max_fluid_subcycles.max(m);
        Ok(stats.expect("m >= 2 fluid steps ran"))
    }

    fn source_total(&self) -> V3 {
        let mut s = [0.0; 3];
        for (a, sa) in s.iter_mut().enumerate() {
            *sa = self.cg.total(&self.fluid.inputs().force[a]);
        }
        s
    }

    fn reset_drag_sums(&mut self) {
        let p = &self.dem.state.p;
        self.drag_sum.clear();
        self.drag_sum.resize(p.len(), [0.0; 3]);
        self.drag_ids.clear();
        self.drag_ids.extend_from_slice(&p.id);
    }

    /// Follow a reordering of the particles by the DEM (spatial sorting) in the per-particle sums.
    fn follow_permutation(&mut self) {
        let ids = &self.dem.state.p.id;
        if ids == &self.drag_ids {
            return;
        }
        let old: HashMap<u64, usize> = self
            .drag_ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        let sums: Vec<V3> = ids
            .iter()
            .map(|id| old.get(id).map_or([0.0; 3], |&j| self.drag_sum[j]))
            .collect();
        self.drag_sum = sums;
        self.drag_ids.clear();
        self.drag_ids.extend_from_slice(ids);
    }

    /// Ũ_f: the host-cell fluid velocity, or S[φ_f U_f]/φ_f with `smooth_fluid_velocity`.
    fn update_fluid_velocity(&mut self) {
        let nc = self.phi_s.len();
        let cut = self.fluid.cut_fraction();
        let phi_f = &self.fluid.inputs().phi_f;
        let smooth = self.cfg.smooth_fluid_velocity;
        for c in 0..nc {
            let u = if cut[c] > 0.0 {
                self.fluid.cell_velocity(c)
            } else {
                [0.0; 3]
            };
            for (uf, ua) in self.uf.iter_mut().zip(u) {
                uf[c] = if smooth { phi_f[c] * ua } else { ua };
            }
        }
        if smooth {
            let [ux, uy, uz] = &mut self.uf;
            smooth_on(&self.dem, &self.cg, &mut [ux, uy, uz]);
            for uf in self.uf.iter_mut() {
                for (v, pf) in uf.iter_mut().zip(phi_f) {
                    *v /= pf;
                }
            }
        }
    }

    fn value_at(&self, q: &[f64], c: usize, x: V3) -> f64 {
        match self.cfg.lookup {
            Lookup::HostCell => q[c],
            Lookup::Trilinear => self.cg.interpolate(q, x),
        }
    }

    /// Step 2: F_drag and −V_p∇p on every coupled particle; held for `m` sub-steps.
    fn apply_fluid_force(&mut self, m: u64) -> Result<(), CouplingError> {
        self.follow_permutation();
        let nu = self.carrier.nu;
        let cap = self.cfg.phi_s_cap;
        let with_dp = self.cfg.pressure_gradient_force;
        let mut total = [0.0; 3];
        let mut max_re: f64 = 0.0;
        let mut uncoupled = 0;
        let n = self.dem.state.p.len();
        for i in 0..n {
            let (x, v, r, st, id) = {
                let p = &self.dem.state.p;
                (p.x[i], p.v[i], p.radius[i], p.state[i], p.id[i])
            };
            if !coupled(st) {
                self.dem.state.p.f_ext[i] = [0.0; 3];
                continue;
            }
            let Some(c) = self.cg.host_cell(x) else {
                uncoupled += 1;
                self.dem.state.p.f_ext[i] = [0.0; 3];
                continue;
            };
            let d = 2.0 * r;
            let phi_f = match self.cfg.lookup {
                Lookup::HostCell => 1.0 - self.phi_s[c].min(cap),
                Lookup::Trilinear => 1.0 - self.cg.interpolate(&self.phi_s, x).min(cap),
            };
            let uf = [
                self.value_at(&self.uf[0], c, x),
                self.value_at(&self.uf[1], c, x),
                self.value_at(&self.uf[2], c, x),
            ];
            let ur = sub(uf, v);
            let fd = self.drag.force(phi_f, ur, d, self.carrier);
            max_re = max_re.max(norm(ur) * d / nu);
            let mut f = fd;
            if with_dp {
                let gp = self.fluid.pressure_gradient(c);
                f = sub(f, scale(gp, volume(r)));
            }
            if !(dot(f, f).is_finite()) {
                return Err(CouplingError::NonFinite {
                    step: self.step,
                    id,
                    x,
                });
            }
            if st.is_moving() {
                self.dem.state.p.f_ext[i] = f;
            }
            self.drag_sum[i] = add(self.drag_sum[i], scale(fd, m as f64));
            total = add(total, fd);
        }
        self.last.drag_on_particles = total;
        self.last.max_particle_re = max_re;
        self.last.uncoupled_particles = uncoupled;
        Ok(())
    }

    /// Step 4: PCM deposit of volume, momentum and the sub-step average drag at the particles'
    /// new host cells, diffusion, then the fluid's inputs (φ_f with the cap, U_s, S).
    fn coarse_grain(&mut self) {
        self.follow_permutation();
        for q in std::iter::once(&mut self.phi_s)
            .chain(self.phis_us.iter_mut())
            .chain(self.source.iter_mut())
        {
            q.iter_mut().for_each(|v| *v = 0.0);
        }
        let n_sub = self.plan.substeps as f64;
        let dt_dem = self.plan.dt_dem;
        let mut impulse = [0.0; 3];
        let mut vp_total = 0.0;
        let p = &self.dem.state.p;
        for i in 0..p.len() {
            if !coupled(p.state[i]) {
                continue;
            }
            let Some(c) = self.cg.host_cell(p.x[i]) else {
                continue;
            };
            let vp = volume(p.radius[i]);
            vp_total += vp;
            self.cg.deposit(&mut self.phi_s, c, vp);
            for a in 0..3 {
                self.cg.deposit(&mut self.phis_us[a], c, vp * p.v[i][a]);
                self.cg
                    .deposit(&mut self.source[a], c, -self.drag_sum[i][a] / n_sub);
            }
            impulse = add(impulse, scale(self.drag_sum[i], dt_dem));
        }
        {
            let [mx, my, mz] = &mut self.phis_us;
            let [sx, sy, sz] = &mut self.source;
            smooth_on(
                &self.dem,
                &self.cg,
                &mut [&mut self.phi_s, mx, my, mz, sx, sy, sz],
            );
        }
        self.pending_impulse = impulse;
        let cap = self.cfg.phi_s_cap;
        let mut capped = 0u64;
        let mut max_phi: f64 = 0.0;
        let cut = self.fluid.cut_fraction().to_vec();
        let inp = self.fluid.inputs_mut();
        for (c, &cut_c) in cut.iter().enumerate() {
            let ps = self.phi_s[c].max(0.0);
            max_phi = max_phi.max(ps);
            if ps > cap {
                capped += 1;
            }
            inp.phi_f[c] = if cut_c > 0.0 { 1.0 - ps.min(cap) } else { 1.0 };
            for a in 0..3 {
                inp.u_s[a][c] = if ps > 1e-10 {
                    self.phis_us[a][c] / ps
                } else {
                    0.0
                };
                inp.force[a][c] = self.source[a][c];
            }
        }
        self.last.solid_volume_grid = self.cg.total(&self.phi_s);
        self.last.solid_volume_particles = vp_total;
        self.last.max_phi_s = max_phi;
        self.last.capped_cells = capped;
        if capped > 0 {
            self.split.capped_steps += 1;
        }
    }
}

/// Smooths `fields` — the coupler's two sets, Ũ_f (3 fields) and step 4's φ_s, φ_s U_s, S (7) —
/// a set of five or more split into two groups that run side by side when the DEM has more than
/// one thread (between DEM sub-steps its threads are otherwise idle). The fields are independent
/// and each is smoothed with the same arithmetic whatever group it is in
/// (`smooth_many_equals_smoothing_each_field`), so the result does not depend on the thread
/// count. Measured on the orifice grid, two threads: seven fields
/// 540 µs as one group, 325 µs as groups of four and three; three fields (Ũ_f) 250 µs as one
/// group and 270–280 µs split (one group of three is as fast as a group of two), so sets of
/// fewer than five fields stay whole.
fn smooth_on<M: ContactModel>(dem: &DemWorld<M>, cg: &CoarseGrid, fields: &mut [&mut [f64]]) {
    if dem.threads() < 2 || fields.len() < 5 {
        cg.smooth_many(fields);
        return;
    }
    let (a, b) = fields.split_at_mut(fields.len().div_ceil(2));
    dem.join(|| cg.smooth_many(a), || cg.smooth_many(b));
}
