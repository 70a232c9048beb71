//! The DEM world and its time step (SPEC §1, LAMMPS `fix nve/sphere` semantics):
//!
//! ```text
//! step():
//!   1. initial_integrate   v += Δt/2 F/m;  x += Δt v;  ω += Δt/2 T/I        (moving only)
//!   2. neighbour check     rebuild if any particle moved > skin/2 (wrap periodic, transfer history)
//!   3. forces              pairs (half list, per-entry force buffer) → gather → walls → F_ext → m g
//!   4. final_integrate     v += Δt/2 F/m;  ω += Δt/2 T/I; health checks (finite, inside, overlap)
//! ```
//!
//! Determinism: the pair loop writes one force per list entry and every particle then sums its own
//! entries in a fixed order, so results are bit-identical for any thread count.

use jamflow_core::vec3::V3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::contact::{lane_of, lanes, lanes3, ContactForce, ContactModel, Kin, Kin4, Lanes};
use crate::neighbor::{self, BoxDims, BuildInput, NeighborList, ZERO_CODE};
use crate::particles::{Particles, State};
use crate::walls::PlaneWall;

mod remove;

/// Numerical and geometric parameters of a DEM world.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DemParams {
    pub dt: f64,
    /// Verlet skin (m); the list holds pairs closer than R_i + R_j + skin.
    pub skin: f64,
    pub gravity: V3,
    pub bx: BoxDims,
    pub walls: Vec<PlaneWall>,
    /// Axes through which moving–immobile contacts are never taken (SPEC §4 [D]).
    pub no_immobile_wrap: [bool; 3],
    /// Reorder particles spatially every this many neighbour rebuilds (0 = never).
    pub sort_every: u64,
    /// Stop when a contact overlap exceeds this fraction of the smaller diameter (SPEC: 0.10).
    pub max_overlap_fraction: f64,
    /// A centre may lie this far outside a non-periodic box face before it counts as escaped (m).
    pub escape_margin: f64,
    /// Periodic axes whose lower face moving particles may not leave backwards: a centre that
    /// drifts below `lo` is mirrored back (x → 2 lo − x, v → −v: a specular reflection, at most
    /// 2 v Δt of travel) in the same step (the orifice trial's inlet, SPEC §4 [D]: the periodic
    /// image of the inlet is the pipe outlet, and a duct particle wrapped there would land inside
    /// the pipe wall). Leaving through the upper face still wraps.
    pub reflect_lo: [bool; 3],
    /// Periodic axes with a queued re-entry (the orifice trial's `reentry = "queued"`, SPEC §4
    /// [D] option): no contact of any kind is taken through the boundary, and a moving particle
    /// whose centre has crossed the upper face is parked ([`State::Parked`]) until the place it
    /// re-enters at — the same transverse coordinates, shifted by one period, so its overshoot is
    /// kept — overlaps no other particle and no wall; it then re-enters with the velocity it left
    /// with. Tried at every neighbour build, oldest first.
    #[serde(default)]
    pub queued_reentry: [bool; 3],
}

/// A particle waiting at a queued re-entry face (see [`DemParams::queued_reentry`]).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct ParkedParticle {
    pub id: u64,
    pub axis: u8,
    /// Velocity and angular velocity when it crossed the face (restored at re-entry).
    pub v: V3,
    pub omega: V3,
    /// Time at which it crossed (s).
    pub since: f64,
}

/// Everything that evolves; serialised whole into checkpoints so that a restart continues
/// bit-identically.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct DemState {
    pub p: Particles,
    pub nl: NeighborList,
    /// Tangential history of particle i with wall w at index i·n_walls + w.
    pub wall_shear: Vec<V3>,
    /// (particle, wall) pairs closer than R_i + skin at the last neighbour build (only those
    /// walls can touch the particle before the next build), ordered by particle.
    pub wall_pairs: Vec<(u32, u8)>,
    /// Offsets into `wall_pairs` of each particle block.
    pub wall_block_offs: Vec<u32>,
    /// Positions at the last neighbour build.
    pub x_ref: Vec<V3>,
    /// Force of every list entry on its i particle and its `tor` vector (last evaluation).
    pub pair_force: Vec<[f64; 6]>,
    /// 1 where the entry was touching at the last evaluation (its `pair_force` is valid).
    pub touch: Vec<u8>,
    /// Per list entry: the effective mass, 1/(2 min(R_i, R_j)) and R_i + R_j (derived from the
    /// list and the particles at each build, so the contact loop divides only where the law does
    /// and the distance test reads its contact distance in list order).
    #[serde(skip)]
    pub pair_aux: Vec<[f64; 3]>,
    pub step: u64,
    /// Time at step 0 (s); t = t0 + step·Δt.
    pub t0: f64,
    pub rebuilds: u64,
    /// Reflections at a `reflect_lo` face.
    pub reflections: u64,
    /// Particles waiting at a queued re-entry face, oldest first.
    #[serde(default)]
    pub parked: Vec<ParkedParticle>,
    /// Crossings of a queued re-entry face, and how many of them found no room at once.
    #[serde(default)]
    pub reentries: u64,
    #[serde(default)]
    pub reentry_waits: u64,
    pub setup_done: bool,
    /// Counters of the last force evaluation.
    pub last: ForceStats,
}

/// Counters of one force evaluation.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct ForceStats {
    pub pair_contacts: u64,
    pub wall_contacts: u64,
    /// Largest overlap divided by the smaller diameter of the pair (wall: by the diameter).
    pub max_overlap_ratio: f64,
}

/// A run that went unstable: names the particle, step and quantity.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum DemError {
    #[error("step {step}: particle {id}: {quantity} is not finite ({value})")]
    NonFinite {
        step: u64,
        id: u64,
        quantity: &'static str,
        value: String,
    },
    #[error("step {step}: particle {id} left the domain: {axis}-coordinate {coord:.6e} m outside [{lo:.6e}, {hi:.6e}]")]
    Escaped {
        step: u64,
        id: u64,
        axis: char,
        coord: f64,
        lo: f64,
        hi: f64,
    },
    #[error("step {step}: overlap between particle {id_i} and {other} is {ratio:.4} of the diameter (limit {limit})")]
    Overlap {
        step: u64,
        id_i: u64,
        other: String,
        ratio: f64,
        limit: f64,
    },
}

/// Energies and momentum of the moving particles.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Energies {
    pub kinetic: f64,
    pub rotational: f64,
    /// Elastic energy stored in the contacts (normal + tangential springs).
    pub elastic: f64,
    pub momentum: V3,
}

/// Fixed number of rows per parallel block: block boundaries never depend on the thread count.
const BLOCK: usize = 256;

pub struct DemWorld<M: ContactModel> {
    pub params: DemParams,
    pub model: M,
    pub state: DemState,
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// Per-block scratch lists of touching entries (kept between steps to avoid allocation).
    scratch: Vec<Vec<u32>>,
    /// The j-side force and `tor` sums of every particle, accumulated by the pair pass itself in
    /// list order (the order in which pass 2 would gather them) — on one thread by every block,
    /// on several by the pushing segment (see [`Self::forces`]) — so that pass 2 adds one record
    /// per particle instead of reading every incoming entry's buffer: the force sums and the
    /// `tor` sums, two arrays that pass 2 adds as flat component arrays. One record per computed
    /// row (`n_computed`) plus one that takes the pushes for the fixed rows behind them and is
    /// never read; all zero between evaluations (pass 2 clears each record it adds).
    incoming: [Vec<V3>; 2],
    /// Per particle (Δt/2)/m and (Δt/2)/(0.4 R² m), the LAMMPS `dtfm` and `dtirotate`, computed
    /// once with LAMMPS's expressions (so the kicks are bitwise those of computing them every
    /// step); zero for particles that never move, which makes the kick loops branch-free.
    coef: KickCoef,
    /// One past the last moving particle (set with `coef`): the integration loops stop there, as
    /// the particles behind it never move (the spatial sort puts them at the end).
    n_active: usize,
    /// Rows whose forces the two passes compute at every step (set with `coef`): every particle
    /// block up to the last one that holds a particle other than [`State::Fixed`]. The blocks
    /// behind it hold only fixed particles, whose forces move nothing; they are completed on
    /// demand by [`Self::complete_fixed_forces`] (see [`Self::use_fixed_forces_on_demand`]).
    n_computed: usize,
    /// `Some(n_computed)` after a force evaluation that left the forces of the fixed particles
    /// from that row on to be completed.
    fixed_stale_from: Option<usize>,
    /// Whether the trailing fixed-only blocks are left out of the per-step passes.
    fixed_on_demand: bool,
    /// Evaluate the contact law four contacts at a time where the CPU has the four-lane
    /// instructions ([`lanes`]); bitwise the same results as one at a time.
    simd: bool,
    /// With several threads, let the first blocks of the pair pass add the j-side sums as they go
    /// and split both passes front/back (see [`Self::forces`]); `false`: the previous scheme.
    pushing_segment: bool,
}

impl<M: ContactModel> DemWorld<M> {
    /// New world from particles. `threads` = 0 uses rayon's default.
    pub fn new(params: DemParams, model: M, particles: Particles, threads: usize) -> Self {
        let n = particles.len();
        let nw = params.walls.len();
        let state = DemState {
            p: particles,
            wall_shear: vec![[0.0; 3]; n * nw],
            x_ref: Vec::new(),
            ..Default::default()
        };
        Self::from_state(params, model, state, threads)
    }

    /// World from a saved state (checkpoint).
    pub fn from_state(params: DemParams, model: M, state: DemState, threads: usize) -> Self {
        let pool = if threads == 1 {
            None
        } else {
            Some(std::sync::Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("thread pool"),
            ))
        };
        DemWorld {
            params,
            model,
            state,
            pool,
            scratch: Vec::new(),
            incoming: [Vec::new(), Vec::new()],
            coef: KickCoef::default(),
            n_active: 0,
            n_computed: 0,
            fixed_stale_from: None,
            fixed_on_demand: true,
            simd: true,
            pushing_segment: true,
        }
    }

    /// Whether the forces of the fixed particles in the trailing fixed-only blocks (the lining
    /// spheres of an orifice trial, behind the moving and held particles after the spatial sort)
    /// are computed at the end of [`Self::run`] / [`Self::step`] / [`Self::compute_forces`] and
    /// before a neighbour build (the default, `true`) instead of at every step (`false`). Their
    /// forces act on nothing (fixed particles never move and the fluid does not see them), so
    /// only the work differs: every force and torque, theirs included, is bitwise the same
    /// whenever the world is seen from outside (test
    /// `fixed_forces_on_demand_give_bitwise_the_same_run`).
    pub fn use_fixed_forces_on_demand(&mut self, on: bool) {
        self.complete_fixed_forces();
        self.fixed_on_demand = on;
        self.coef.clear();
    }

    /// Whether the pair and wall contacts may be evaluated four at a time where the CPU has AVX2
    /// (the default, `true`); `false` keeps the one-contact law. Results are bitwise the same either
    /// way (test `four_lane_and_scalar_pair_passes_give_bitwise_the_same_run`).
    pub fn use_simd(&mut self, on: bool) {
        self.simd = on;
    }

    /// With several threads, whether the first blocks of the pair pass sum the j-side forces as
    /// they go and both passes split their blocks between one thread from the front and the others
    /// from the back (the default, `true`), or every j-side sum is gathered from the entries'
    /// buffers in pass 2 and rayon splits the blocks (`false`, the scheme before 2026-12-21).
    /// Bitwise the same results either way (the `cases/dem_bed.toml` `state_digest` on 1 and 2
    /// threads); only the work differs. One thread always sums as it goes.
    pub fn use_pushing_segment(&mut self, on: bool) {
        self.pushing_segment = on;
    }

    /// Whether contacts are evaluated four at a time on this CPU.
    pub fn simd_active(&self) -> bool {
        self.simd && lanes::available()
    }

    /// Heap bytes of the state plus the world's per-step work arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.state.memory_bytes()
            + (self.incoming[0].capacity() + self.incoming[1].capacity()) * size_of::<V3>()
            + self.coef.heap_bytes()
            + self
                .scratch
                .iter()
                .map(|v| v.capacity() * size_of::<u32>())
                .sum::<usize>()
    }

    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// The world's thread pool (None on one thread), to lend to work that runs while the DEM
    /// waits (the coupled fluid step).
    pub fn pool(&self) -> Option<std::sync::Arc<rayon::ThreadPool>> {
        self.pool.clone()
    }

    /// Runs `a` and `b` on the world's thread pool, possibly at the same time, when it has more
    /// than one thread; one after the other on the calling thread otherwise. For work beside the
    /// DEM (the coupling's smoothing) that should use the threads the case asked for, no more.
    pub fn join<RA: Send, RB: Send>(
        &self,
        a: impl FnOnce() -> RA + Send,
        b: impl FnOnce() -> RB + Send,
    ) -> (RA, RB) {
        match &self.pool {
            Some(pool) => pool.join(a, b),
            None => (a(), b()),
        }
    }

    pub fn time(&self) -> f64 {
        self.state.t0 + self.state.step as f64 * self.params.dt
    }

    /// LAMMPS `run` setup: build the neighbour list and evaluate forces without advancing the
    /// tangential history. Does nothing when already done (e.g. after a restart).
    pub fn setup(&mut self) -> Result<(), DemError> {
        if self.state.setup_done {
            return Ok(());
        }
        self.rebuild();
        self.check_inside()?;
        self.compute_forces(false);
        self.state.setup_done = true;
        self.check_overlap()?;
        Ok(())
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<bool, DemError> {
        let r = match self.pool.clone() {
            // run the whole step on a pool thread: the parallel loops inside then start without
            // waking the pool from outside (which costs more than a small system's step)
            Some(pool) => pool.install(|| self.step_inner()),
            None => self.step_inner(),
        };
        self.complete_fixed_forces();
        r
    }

    fn step_inner(&mut self) -> Result<bool, DemError> {
        if !self.state.setup_done {
            self.setup()?;
        }
        let rebuilt = self.initial_integrate();
        if rebuilt {
            self.rebuild();
            self.check_inside()?;
        }
        // forces and the final half kick in one pass over the particles
        let finite = self.forces(true, true);
        self.state.step += 1;
        self.final_integrate(finite)?;
        self.check_overlap()?;
        Ok(rebuilt)
    }

    /// Advance `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), DemError> {
        let go = |w: &mut Self| -> Result<(), DemError> {
            for _ in 0..n {
                w.step_inner()?;
            }
            Ok(())
        };
        let r = match self.pool.clone() {
            Some(pool) => pool.install(|| go(self)),
            None => go(self),
        };
        self.complete_fixed_forces();
        r
    }

    /// First half kick and drift (moving particles); returns whether any particle has moved more
    /// than half the skin since the last neighbour build.
    fn initial_integrate(&mut self) -> bool {
        let dt = self.params.dt;
        let trig = 0.25 * self.params.skin * self.params.skin;
        if self.state.x_ref.len() != self.state.p.x.len() {
            return true;
        }
        self.refresh_coef();
        let p = &mut self.state.p;
        let xr = &self.state.x_ref;
        let na = self.n_active;
        let (cv, cw) = (&self.coef.v[..na], &self.coef.w[..na]);
        let (x, v, omega, f, torque, xr) = (
            &mut p.x[..na],
            &mut p.v[..na],
            &mut p.omega[..na],
            &p.f[..na],
            &p.torque[..na],
            &xr[..na],
        );
        let simd = self.simd;
        let maxd = match &self.pool {
            None => kick_drift(x, v, omega, (f, torque), (cv, cw), xr, dt, simd),
            Some(pool) => pool.install(|| {
                const C: usize = INTEGRATE_CHUNK;
                x.par_chunks_mut(C)
                    .zip(v.par_chunks_mut(C))
                    .zip(omega.par_chunks_mut(C))
                    .zip(f.par_chunks(C).zip(torque.par_chunks(C)))
                    .zip((cv.par_chunks(C).zip(cw.par_chunks(C))).zip(xr.par_chunks(C)))
                    .map(|((((x, v), w), ft), (c, x0))| kick_drift(x, v, w, ft, c, x0, dt, simd))
                    .reduce(|| 0.0, f64::max)
            }),
        };
        let mut maxd = maxd;
        for (a, &on) in self.params.reflect_lo.iter().enumerate() {
            if !on {
                continue;
            }
            let lo = self.params.bx.lo[a];
            for ((x, v), x0) in p.x[..na].iter_mut().zip(&mut p.v[..na]).zip(&xr[..na]) {
                if x[a] < lo {
                    x[a] = 2.0 * lo - x[a];
                    v[a] = -v[a];
                    self.state.reflections += 1;
                    let d = (0..3).map(|b| (x[b] - x0[b]) * (x[b] - x0[b])).sum::<f64>();
                    maxd = maxd.max(d);
                }
            }
        }
        maxd > trig
    }

    /// End of LAMMPS `final_integrate`: the second half kick was applied with the forces (see
    /// [`Self::forces`]); `finite`, whether every kicked velocity is finite, is true exactly when
    /// every state stayed finite.
    fn final_integrate(&mut self, finite: bool) -> Result<(), DemError> {
        if finite {
            return Ok(());
        }
        Err(self.diagnose_state())
    }

    /// Find the first bad particle (rare path, after a failed cheap check).
    fn diagnose_state(&self) -> DemError {
        let p = &self.state.p;
        let step = self.state.step;
        let bx = self.params.bx;
        for i in 0..p.len() {
            for (name, val) in [
                ("position", p.x[i]),
                ("velocity", p.v[i]),
                ("angular velocity", p.omega[i]),
                ("force", p.f[i]),
            ] {
                if !val.iter().all(|c| c.is_finite()) {
                    return DemError::NonFinite {
                        step,
                        id: p.id[i],
                        quantity: name,
                        value: format!("{val:?}"),
                    };
                }
            }
        }
        for i in 0..p.len() {
            if p.state[i] != State::Moving {
                continue;
            }
            for a in 0..3 {
                let x = p.x[i][a];
                if !bx.periodic[a]
                    && (x < bx.lo[a] - self.params.escape_margin
                        || x > bx.hi[a] + self.params.escape_margin)
                {
                    return DemError::Escaped {
                        step,
                        id: p.id[i],
                        axis: ['x', 'y', 'z'][a],
                        coord: x,
                        lo: bx.lo[a],
                        hi: bx.hi[a],
                    };
                }
            }
        }
        DemError::NonFinite {
            step,
            id: u64::MAX,
            quantity: "state sum",
            value: "non-finite".into(),
        }
    }

    /// Escape check, done at every neighbour build (a particle moves less than half the skin
    /// between builds, so an escape is caught within that distance) and at setup.
    pub fn check_inside(&self) -> Result<(), DemError> {
        let bx = self.params.bx;
        let m = self.params.escape_margin;
        let p = &self.state.p;
        let out = p.x.iter().zip(p.state.iter()).any(|(x, s)| {
            s.is_moving()
                && (0..3).any(|a| !bx.periodic[a] && (x[a] < bx.lo[a] - m || x[a] > bx.hi[a] + m))
        });
        if out {
            Err(self.diagnose_state())
        } else {
            Ok(())
        }
    }

    fn check_overlap(&self) -> Result<(), DemError> {
        let lim = self.params.max_overlap_fraction;
        if self.state.last.max_overlap_ratio <= lim {
            return Ok(());
        }
        // locate the worst contact
        let p = &self.state.p;
        let nl = &self.state.nl;
        let mut worst = (0.0, 0usize, String::new());
        for i in 0..p.len() {
            for k in nl.row(i) {
                let j = nl.j[k] as usize;
                let d = self.pair_del(i, j, nl.code[k]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let ov = (p.radius[i] + p.radius[j] - r) / (2.0 * p.radius[i].min(p.radius[j]));
                if ov > worst.0 {
                    worst = (ov, i, format!("particle {}", p.id[j]));
                }
            }
            for (w, wall) in self.params.walls.iter().enumerate() {
                let ov = (p.radius[i] - wall.distance(p.x[i])) / (2.0 * p.radius[i]);
                if p.state[i].is_moving() && ov > worst.0 {
                    worst = (ov, i, format!("wall {w}"));
                }
            }
        }
        Err(DemError::Overlap {
            step: self.state.step,
            id_i: p.id[worst.1],
            other: worst.2,
            ratio: worst.0,
            limit: lim,
        })
    }

    #[inline(always)]
    fn pair_del(&self, i: usize, j: usize, code: u8) -> V3 {
        let p = &self.state.p;
        let s = self.state.nl.shifts[code as usize];
        [
            p.x[i][0] - (p.x[j][0] - s[0]),
            p.x[i][1] - (p.x[j][1] - s[1]),
            p.x[i][2] - (p.x[j][2] - s[2]),
        ]
    }

    /// The per-particle constants of the kicks and of the force pass ([`KickCoef`]), recomputed
    /// when the particle set, Δt or gravity changed since they were computed.
    fn refresh_coef(&mut self) {
        let (n, dt, g) = (self.state.p.len(), self.params.dt, self.params.gravity);
        if !self.coef.valid_for(n, dt, g) {
            self.coef = kick_coefficients(&self.state.p, dt, g);
            self.n_active = active_len(&self.state.p);
            let st = &self.state.p.state;
            self.n_computed = if self.fixed_on_demand {
                let last = st
                    .iter()
                    .rposition(|&s| s != State::Fixed)
                    .map_or(0, |k| k + 1);
                (last.div_ceil(BLOCK) * BLOCK).min(n)
            } else {
                n
            };
        }
    }

    /// Reorder (or compact) the particles by `perm` (new → old), with their wall histories; the
    /// kick coefficients are recomputed at the next step.
    fn permute_particles(&mut self, perm: &[u32]) {
        self.state.p.permute(perm);
        let nw = self.params.walls.len();
        let old = std::mem::take(&mut self.state.wall_shear);
        self.state.wall_shear = perm
            .iter()
            .flat_map(|&o| old[o as usize * nw..(o as usize + 1) * nw].iter().copied())
            .collect();
        self.coef.clear();
    }

    /// Wrap periodic coordinates, optionally reorder spatially, rebuild the list and carry the
    /// tangential history over.
    pub fn rebuild(&mut self) {
        self.rebuild_mapped(None);
    }

    /// [`Self::rebuild`] after the particle arrays were compacted or reordered outside a build:
    /// `prior[i_new]` is the index particle `i_new` had in the current neighbour list.
    fn rebuild_mapped(&mut self, prior: Option<Vec<u32>>) {
        // the entries' force buffers of the last evaluation are about to go
        self.complete_fixed_forces();
        let bx = self.params.bx;
        if self.params.queued_reentry.iter().any(|&q| q) && self.queued_reentry() {
            self.coef.clear();
        }
        let p = &mut self.state.p;
        for i in 0..p.len() {
            if p.state[i] == State::Parked {
                continue;
            }
            for a in 0..3 {
                if !bx.periodic[a] {
                    continue;
                }
                let prd = bx.hi[a] - bx.lo[a];
                let x = &mut p.x[i][a];
                if *x < bx.lo[a] {
                    *x += prd;
                    p.image[i][a] -= 1;
                }
                if *x >= bx.hi[a] {
                    *x -= prd;
                    *x = x.max(bx.lo[a]);
                    p.image[i][a] += 1;
                }
            }
        }
        let mut perm: Option<Vec<u32>> = prior;
        if self.params.sort_every > 0 && self.state.rebuilds.is_multiple_of(self.params.sort_every)
        {
            let pm = spatial_order(
                &p.x,
                &p.state,
                &bx,
                2.0 * p.radius.iter().cloned().fold(0.0, f64::max) + self.params.skin,
            );
            if pm.iter().enumerate().any(|(a, &b)| a as u32 != b) {
                self.permute_particles(&pm);
                perm = Some(match perm {
                    Some(pr) => pm.iter().map(|&o| pr[o as usize]).collect(),
                    None => pm,
                });
            }
        }
        let p = &mut self.state.p;
        let immobile: Vec<bool> = p.state.iter().map(|s| !s.is_moving()).collect();
        let absent: Vec<bool> = p.state.iter().map(|s| *s == State::Parked).collect();
        let threads = self.pool.as_ref().map_or(1, |t| t.current_num_threads());
        let inp = BuildInput {
            x: &p.x,
            radius: &p.radius,
            immobile: &immobile,
            absent: &absent,
            bx: &bx,
            skin: self.params.skin,
            no_immobile_wrap: self.params.no_immobile_wrap,
            no_wrap: self.params.queued_reentry,
            threads,
        };
        let mut nl = match &self.pool {
            Some(pool) => pool.install(|| neighbor::build(&inp)),
            None => neighbor::build(&inp),
        };
        if !self.state.nl.offs.is_empty() {
            match &self.pool {
                Some(pool) => {
                    pool.install(|| nl.transfer_history(&self.state.nl, perm.as_deref(), true))
                }
                None => nl.transfer_history(&self.state.nl, perm.as_deref(), false),
            }
        }
        self.state.nl = nl;
        // walls that can be reached before the next build
        let skin = self.params.skin;
        let nw = self.params.walls.len();
        let mut pairs = Vec::new();
        let mut boffs = vec![0u32];
        for i in 0..p.len() {
            if i > 0 && i % BLOCK == 0 {
                boffs.push(pairs.len() as u32);
            }
            for (w, wall) in self.params.walls.iter().enumerate() {
                if p.state[i].is_moving() && wall.distance(p.x[i]) < p.radius[i] + skin {
                    pairs.push((i as u32, w as u8));
                } else {
                    self.state.wall_shear[i * nw + w] = [0.0; 3];
                }
            }
        }
        boffs.push(pairs.len() as u32);
        self.state.wall_pairs = pairs;
        self.state.wall_block_offs = boffs;
        self.state.x_ref = p.x.clone();
        self.state.pair_force.clear();
        self.state.pair_force.resize(self.state.nl.len(), [0.0; 6]);
        self.state.pair_aux = pair_aux(&self.state.p, &self.state.nl);
        // entries that carry history are marked touching, so that the next evaluation clears it
        // if the pair separated during the drift that triggered this build
        self.state.touch = self
            .state
            .nl
            .shear
            .iter()
            .map(|s| (s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0) as u8)
            .collect();
        self.state.rebuilds += 1;
    }

    /// The queued re-entry of [`DemParams::queued_reentry`], run at the start of every neighbour
    /// build: park the moving particles beyond an upper face, then let the parked ones re-enter,
    /// oldest first, where they overlap nothing. Returns whether any particle changed state.
    fn queued_reentry(&mut self) -> bool {
        let bx = self.params.bx;
        let len = bx.len();
        let t = self.time();
        let st = &mut self.state;
        let p = &mut st.p;
        let mut changed = false;
        for i in 0..p.len() {
            if p.state[i] != State::Moving {
                continue;
            }
            for a in 0..3 {
                if self.params.queued_reentry[a] && bx.periodic[a] && p.x[i][a] >= bx.hi[a] {
                    st.parked.push(ParkedParticle {
                        id: p.id[i],
                        axis: a as u8,
                        v: p.v[i],
                        omega: p.omega[i],
                        since: t,
                    });
                    p.state[i] = State::Parked;
                    p.v[i] = [0.0; 3];
                    p.omega[i] = [0.0; 3];
                    p.f_ext[i] = [0.0; 3];
                    st.reentries += 1;
                    changed = true;
                    break;
                }
            }
        }
        if st.parked.is_empty() {
            return changed;
        }
        // index of every parked particle (ids are unique)
        let mut where_parked: Vec<(u64, usize)> = (0..p.len())
            .filter(|&i| p.state[i] == State::Parked)
            .map(|i| (p.id[i], i))
            .collect();
        where_parked.sort_unstable();
        let index = |id: u64| -> usize {
            let k = where_parked
                .binary_search_by_key(&id, |e| e.0)
                .expect("every queued particle is parked");
            where_parked[k].1
        };
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        let walls = &self.params.walls;
        // the particles that can overlap a re-entry place: within reach of a lower face (the
        // places lie within the overshoot of the parked particles past the upper face)
        let mut near: [Vec<usize>; 3] = Default::default();
        for (a, near_a) in near.iter_mut().enumerate() {
            let over = st
                .parked
                .iter()
                .filter(|e| e.axis as usize == a)
                .map(|e| p.x[index(e.id)][a] - bx.hi[a])
                .fold(f64::NEG_INFINITY, f64::max);
            if over == f64::NEG_INFINITY {
                continue;
            }
            let limit = bx.lo[a] + over + 2.0 * rmax;
            *near_a = (0..p.len())
                .filter(|&k| p.state[k] != State::Parked && p.x[k][a] < limit)
                .collect();
        }
        let mut waiting = Vec::with_capacity(st.parked.len());
        for e in std::mem::take(&mut st.parked) {
            let i = index(e.id);
            let a = e.axis as usize;
            let mut c = p.x[i];
            c[a] -= len[a];
            let ri = p.radius[i];
            let blocked = walls.iter().any(|w| w.distance(c) < ri)
                || near[a].iter().any(|&k| {
                    let mut d2 = 0.0;
                    for b in 0..3 {
                        let mut d = c[b] - p.x[k][b];
                        if b != a && bx.periodic[b] {
                            d -= len[b] * (d / len[b]).round();
                        }
                        d2 += d * d;
                    }
                    let rs = ri + p.radius[k];
                    d2 < rs * rs
                });
            if blocked {
                if e.since == t {
                    st.reentry_waits += 1;
                }
                waiting.push(e);
                continue;
            }
            p.x[i] = c;
            p.image[i][a] += 1;
            p.v[i] = e.v;
            p.omega[i] = e.omega;
            p.state[i] = State::Moving;
            near[a].push(i);
            changed = true;
        }
        st.parked = waiting;
        changed
    }

    /// Evaluate all forces and torques at the current positions and velocities.
    ///
    /// Pass 1 (entry blocks = the rows of a fixed block of particles): every pair (i, j > i) of the
    /// flat half list; the force on i is summed into i (its row belongs to the block), the force on
    /// j stays in the entry's buffer, and the blocks of the pushing segment (all on one thread; on
    /// several, the prefix of blocks that one thread takes from the front while the others take
    /// blocks from the back) also add it to j's running j-side sum. Pass 2 (same particle
    /// blocks): each particle's j-side sum continued with its incoming entries from the other
    /// blocks (transposed list, in list order), the nearby walls, then F_ext + m g and
    /// T = −R Σ tor. Blocks never depend on the thread count, and every sum runs in list order
    /// wherever the segment ends, so no result depends on the thread count.
    pub fn compute_forces(&mut self, update: bool) {
        self.forces(update, false);
        self.complete_fixed_forces();
    }

    /// The forces and torques of the fixed particles that the last force evaluation left out
    /// (rows from `n_computed` on, see [`Self::use_fixed_forces_on_demand`]), from the entries'
    /// force buffers of that evaluation, with the operations of pass 2 in the same order: each
    /// row starts from zero (pass 1), adds its incoming entries in list order (as the one-thread
    /// j-side sums and the gather of pass 2 do), then T = −R τ and F + (F_ext + m g). Fixed
    /// particles have no entries of their own and no wall contacts.
    fn complete_fixed_forces(&mut self) {
        let Some(m) = self.fixed_stale_from.take() else {
            return;
        };
        let st = &mut self.state;
        let (in_offs, in_k, pf) = (&st.nl.in_offs, &st.nl.in_k, &st.pair_force);
        let p = &mut st.p;
        let mg = &self.coef.mg;
        for j in m..p.len() {
            debug_assert_eq!(p.state[j], State::Fixed);
            let (q0, q1) = (in_offs[j] as usize, in_offs[j + 1] as usize);
            let (af, at) = add_incoming(([0.0; 3], [0.0; 3]), &in_k[q0..q1], pf);
            let r = p.radius[j];
            let (fe, g) = (p.f_ext[j], mg[j]);
            let mut f = [0.0f64; 3];
            let mut t = [0.0f64; 3];
            for c in 0..3 {
                f[c] += af[c];
                t[c] += at[c];
                t[c] *= -r;
                f[c] += fe[c] + g[c];
            }
            p.f[j] = f;
            p.torque[j] = t;
        }
    }

    /// [`Self::compute_forces`], and with `kick` also the second half kick v += Δt/2 F/m,
    /// ω += Δt/2 T/I of each particle block right after its forces are complete (one pass over
    /// the particles instead of two). Returns whether every kicked velocity and angular velocity
    /// is finite (true without `kick`).
    fn forces(&mut self, update: bool, kick: bool) -> bool {
        let dt = self.params.dt;
        self.refresh_coef();
        let (coef, n_active): (&KickCoef, usize) = (&self.coef, self.n_active);
        // rows the passes compute: the blocks behind `n` hold fixed particles only (no entries of
        // their own, no wall contacts; see `n_computed`), completed on demand
        let n = self.n_computed;
        let n_all = self.state.p.len();
        debug_assert!(
            n == n_all || self.state.nl.offs[n] == self.state.nl.offs[n_all],
            "fixed rows own no list entries"
        );
        let st = &mut self.state;
        let ne = st.nl.j.len();
        st.pair_force.resize(ne, [0.0; 6]);
        st.touch.resize(ne, 0);
        if st.pair_aux.len() != ne {
            // after a restart (not kept in checkpoints: derived from the list and the particles)
            st.pair_aux = pair_aux(&st.p, &st.nl);
        }
        let nl = &mut st.nl;
        let model = &self.model;
        let nblocks = n.div_ceil(BLOCK);

        // --- pass 1 ---------------------------------------------------------------------------
        type Job<'a> = (
            usize,
            &'a mut [V3],
            &'a mut [[f64; 6]],
            &'a mut [u8],
            &'a mut [V3],
            &'a mut [V3],
            &'a mut Vec<u32>,
        );
        let mut jobs: Vec<Job> = Vec::with_capacity(nblocks);
        self.scratch.resize_with(nblocks, Vec::new);
        {
            let mut scratch = self.scratch.iter_mut();
            let mut shear_rest: &mut [V3] = &mut nl.shear;
            let mut pf_rest: &mut [[f64; 6]] = &mut st.pair_force;
            let mut touch_rest: &mut [u8] = &mut st.touch;
            let mut f_rest: &mut [V3] = &mut st.p.f;
            let mut t_rest: &mut [V3] = &mut st.p.torque;
            for b in 0..nblocks {
                let e0 = nl.offs[b * BLOCK] as usize;
                let e1 = nl.offs[((b + 1) * BLOCK).min(n)] as usize;
                let rows = BLOCK.min(n - b * BLOCK);
                let (s, sr) = std::mem::take(&mut shear_rest).split_at_mut(e1 - e0);
                let (f, fr) = std::mem::take(&mut pf_rest).split_at_mut(e1 - e0);
                let (t, tr) = std::mem::take(&mut touch_rest).split_at_mut(e1 - e0);
                let (fo, fo_r) = std::mem::take(&mut f_rest).split_at_mut(rows);
                let (to, to_r) = std::mem::take(&mut t_rest).split_at_mut(rows);
                shear_rest = sr;
                pf_rest = fr;
                touch_rest = tr;
                f_rest = fo_r;
                t_rest = to_r;
                jobs.push((
                    b,
                    s,
                    f,
                    t,
                    fo,
                    to,
                    scratch.next().expect("one scratch list per block"),
                ));
            }
        }
        // plain slices (pointer + length in registers), not &Vec, so that the loops below do not
        // reload vector headers after every store
        let (px, pv, pw): (&[V3], &[V3], &[V3]) = (&st.p.x, &st.p.v, &st.p.omega);
        let prad: &[f64] = &st.p.radius;
        let offs: &[u32] = &nl.offs;
        let paux: &[[f64; 3]] = &st.pair_aux;
        let eis: &[u32] = &nl.i;
        let js: &[u32] = &nl.j;
        let codes: &[u8] = &nl.code;
        let shifts: [V3; 27] = nl.shifts[..27].try_into().expect("27 image shifts");
        let pin = PairInputs {
            px,
            pv,
            pw,
            prad,
            paux,
            eis,
            js,
            codes,
            shifts: &shifts,
            dt,
            update,
        };
        let simd = self.simd;
        let block_job = |(b, shear, pf, touch, fo, to, list): Job,
                         incoming: Option<(&mut [V3], &mut [V3])>|
         -> (u64, f64) {
            let e0 = offs[b * BLOCK] as usize;
            let e1 = e0 + shear.len();
            let i0 = b * BLOCK;
            // phase A: distance test of every entry, without data-dependent branches; the
            // touching entries are collected in a compact list. Invariant: an entry that does not
            // touch has zero history and a zero force buffer. Compiled in the four-lane (AVX2)
            // context when that is on: the same scalar arithmetic, ≈ 2 % faster on the dense
            // anchor (docs/performance.md, DEM, 2026-12-25).
            if list.len() < e1 - e0 {
                list.resize(e1 - e0, 0);
            }
            lanes::dispatch_if(
                simd,
                #[inline(always)]
                |_| {
                    for (kk, ((((&ii, &jj), &code), aux), tk)) in eis[e0..e1]
                        .iter()
                        .zip(js[e0..e1].iter())
                        .zip(codes[e0..e1].iter())
                        .zip(paux[e0..e1].iter())
                        .zip(touch.iter_mut())
                        .enumerate()
                    {
                        let i = ii as usize;
                        let j = jj as usize;
                        let [d0, d1, d2] = pin.delta(i, j, code);
                        let rsq = d0 * d0 + d1 * d1 + d2 * d2;
                        // R_i + R_j of the build (`pair_aux`), the same sum as prad[i] + prad[j]
                        let radsum = aux[2];
                        let t = rsq < radsum * radsum;
                        if *tk != 0 && !t {
                            // contact opened: history is lost (LAMMPS)
                            shear[kk] = [0.0; 3];
                            pf[kk] = [0.0; 6];
                        }
                        *tk = t as u8;
                    }
                },
            );
            // compaction in a separate pass: the running count then depends only on bytes already
            // in L1, not on the neighbour loads of the distance test (no loop-carried latency chain)
            let mut nt = 0usize;
            for (kk, &tk) in touch.iter().enumerate() {
                list[nt] = kk as u32;
                nt += tk as usize;
            }
            // phase B: the contact law on touching entries only (see `contact_pass`)
            let list = &list[..nt];
            fo.fill([0.0; 3]);
            to.fill([0.0; 3]);
            let out = (shear, pf, incoming, (fo, to, i0));
            let maxov = lanes::dispatch_if(
                simd,
                #[inline(always)]
                |ln| contact_pass(model, &pin, e0, list, out, ln),
            );
            (nt as u64, maxov)
        };
        // The j-side sums. The blocks before `bm` (the "pushing" segment, run in order by one
        // thread) add each touching entry's force into the j-side records `incoming` as they go,
        // in list order; the blocks from `bm` on only keep the force in the entry's buffer, and
        // pass 2 continues each record with those entries, again in list order. Every record is
        // thus the same running sum in list order for any `bm` — so for any thread count (one
        // thread: `bm` = all blocks) — and the thread that gathers a record reads only entries of
        // the non-pushing blocks, which it or its neighbour wrote.
        //
        // The records are zero when an evaluation starts: pass 2 sets each one back to zero once
        // it has added it (a store to a line it has just read, instead of a pass over all of
        // them here). One more record, `n`, takes the pushes for the fixed rows that pass 2 does
        // not compute (their sums are gathered on demand from the entries' buffers); it is never
        // read.
        let [inc_f, inc_t] = &mut self.incoming;
        for v in [&mut *inc_f, &mut *inc_t] {
            if v.len() != n + 1 {
                v.clear();
                v.resize(n + 1, [0.0; 3]);
            } else {
                v[n] = [0.0; 3];
            }
        }
        let (bm, results): (usize, Vec<(u64, f64)>) = match &self.pool {
            Some(pool) if self.pushing_segment => {
                // one thread takes blocks from the front and pushes, the others take blocks from
                // the back and store, until they meet: the pushing blocks are a prefix whose
                // length follows the actual speed of the threads
                front_and_back(
                    pool,
                    jobs,
                    |job| block_job(job, Some((&mut inc_f[..], &mut inc_t[..]))),
                    |job| block_job(job, None),
                )
            }
            Some(pool) => {
                let res = pool.install(|| {
                    jobs.into_par_iter()
                        .map(|job| block_job(job, None))
                        .collect()
                });
                (0, res)
            }
            None => {
                let res = jobs
                    .into_iter()
                    .map(|job| block_job(job, Some((&mut inc_f[..], &mut inc_t[..]))))
                    .collect();
                (nblocks, res)
            }
        };
        // first entry of the non-pushing blocks
        let k_push_end = nl.offs[(bm * BLOCK).min(n)];
        let mut stats = ForceStats::default();
        for (c, m) in results {
            stats.pair_contacts += c;
            stats.max_overlap_ratio = stats.max_overlap_ratio.max(m);
        }

        // --- pass 2: incoming entries, walls, external force, gravity, torque -----------------
        let pf: &[[f64; 6]] = &st.pair_force;
        // the j-side records hold pushed sums only when a pushing block ran (otherwise they are
        // all zero and stay so)
        let [inc_f, inc_t] = &mut self.incoming;
        let mut records = (bm > 0).then(|| {
            inc_f[..n]
                .chunks_mut(BLOCK)
                .zip(inc_t[..n].chunks_mut(BLOCK))
        });
        let in_offs: &[u32] = &st.nl.in_offs;
        let in_k: &[u32] = &st.nl.in_k;
        let walls: &[PlaneWall] = &self.params.walls;
        let nw = walls.len();
        let wall_pairs: &[(u32, u8)] = &st.wall_pairs;
        let wall_offs: &[u32] = &st.wall_block_offs;
        let p = &mut st.p;
        let (radius, mass): (&[f64], &[f64]) = (&p.radius, &p.mass);
        let (x, f_ext): (&[V3], &[V3]) = (&p.x, &p.f_ext);
        type GJob<'a> = (
            usize,
            &'a mut [V3],
            &'a mut [V3],
            &'a mut [V3],
            &'a mut [V3],
            &'a mut [V3],
            Option<(&'a mut [V3], &'a mut [V3])>,
        );
        let mut gjobs: Vec<GJob> = Vec::with_capacity(nblocks);
        {
            let mut fr: &mut [V3] = &mut p.f;
            let mut tr: &mut [V3] = &mut p.torque;
            let mut wr: &mut [V3] = &mut st.wall_shear;
            let mut vr: &mut [V3] = &mut p.v;
            let mut or: &mut [V3] = &mut p.omega;
            for b in 0..nblocks {
                let len = BLOCK.min(n - b * BLOCK);
                let (a, r1) = std::mem::take(&mut fr).split_at_mut(len);
                let (c, r2) = std::mem::take(&mut tr).split_at_mut(len);
                let (d, r3) = std::mem::take(&mut wr).split_at_mut(len * nw);
                let (e, r4) = std::mem::take(&mut vr).split_at_mut(len);
                let (g, r5) = std::mem::take(&mut or).split_at_mut(len);
                fr = r1;
                tr = r2;
                wr = r3;
                vr = r4;
                or = r5;
                let rec = records.as_mut().and_then(Iterator::next);
                gjobs.push((b, a, c, d, e, g, rec));
            }
        }
        let gather_block = |(b, f, t, ws, vb, wb, rec): GJob| -> (u64, f64, bool) {
            let i0 = b * BLOCK;
            // incoming entries of each particle
            let pushed = rec.as_ref().map(|(inf, int)| (&inf[..], &int[..]));
            // (b < bm implies that a pushing block ran)
            if let Some((inf, int)) = pushed.filter(|_| b < bm) {
                // every incoming entry is in a pushing block: summed by pass 1 in this very order
                lanes::dispatch_if(
                    simd,
                    #[inline(always)]
                    |_| {
                        add_flat(f, inf);
                        add_flat(t, int);
                    },
                );
            } else {
                // the pushed part, continued with the entries of the non-pushing blocks (the
                // incoming entries are in list order); without branches on the contact state
                // (non-touching entries hold zero force buffers)
                for (li, (fj, tj)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                    let j = i0 + li;
                    let q0 = in_offs[j] as usize;
                    let q1 = in_offs[j + 1] as usize;
                    let ks = &in_k[q0..q1];
                    let first = ks.partition_point(|&k| k < k_push_end);
                    let start =
                        pushed.map_or(([0.0; 3], [0.0; 3]), |(inf, int)| (inf[li], int[li]));
                    let (af, at) = add_incoming(start, &ks[first..], pf);
                    fj[0] += af[0];
                    fj[1] += af[1];
                    fj[2] += af[2];
                    tj[0] += at[0];
                    tj[1] += at[1];
                    tj[2] += at[2];
                }
            }
            // the block's records are added: zero again for the next evaluation
            if let Some((inf, int)) = rec {
                inf.fill([0.0; 3]);
                int.fill([0.0; 3]);
            }
            let (w0, w1) = if nw > 0 {
                (wall_offs[b] as usize, wall_offs[b + 1] as usize)
            } else {
                (0, 0)
            };
            let win = WallInputs {
                walls,
                pairs: &wall_pairs[w0..w1],
                radius,
                x,
                mass,
                i0,
                nw,
                dt,
                update,
            };
            let (wc, wov) = lanes::dispatch_if(
                simd,
                #[inline(always)]
                |ln| wall_pass(model, &win, (ws, vb, wb, f, t), ln),
            );
            // torque, external force and gravity, then the second half kick of the block's
            // moving particles
            let i1 = i0 + f.len();
            let na = if kick { n_active.clamp(i0, i1) - i0 } else { 0 };
            let blk = BlockIn {
                f_ext: &f_ext[i0..i1],
                radius: &radius[i0..i1],
                mg: &coef.mg[i0..i1],
                cv: &coef.v[i0..i0 + na],
                cw: &coef.w[i0..i0 + na],
            };
            let ok = lanes::dispatch_if(
                simd,
                #[inline(always)]
                |_| finish_block(&blk, (f, t), (&mut vb[..na], &mut wb[..na])),
            );
            (wc, wov, ok)
        };
        let wres: Vec<(u64, f64, bool)> = match &self.pool {
            // as pass 1: one thread from the front (the blocks whose j-side sums it pushed, still
            // in its cache), the others from the back
            Some(pool) if self.pushing_segment => {
                front_and_back(pool, gjobs, gather_block, gather_block).1
            }
            Some(pool) => pool.install(|| gjobs.into_par_iter().map(gather_block).collect()),
            None => gjobs.into_iter().map(gather_block).collect(),
        };
        let mut finite = true;
        for (c, m, ok) in wres {
            stats.wall_contacts += c;
            stats.max_overlap_ratio = stats.max_overlap_ratio.max(m);
            finite &= ok;
        }
        st.last = stats;
        self.fixed_stale_from = (n < n_all).then_some(n);
        finite
    }

    /// Kinetic, rotational and elastic energy and linear momentum of the moving particles.
    pub fn energies(&self) -> Energies
    where
        M: Potential,
    {
        let p = &self.state.p;
        let mut e = Energies::default();
        for i in 0..p.len() {
            if !p.state[i].is_moving() {
                continue;
            }
            let m = p.mass[i];
            let v = p.v[i];
            let w = p.omega[i];
            let inertia = 0.4 * m * p.radius[i] * p.radius[i];
            e.kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            e.rotational += 0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            for a in 0..3 {
                e.momentum[a] += m * v[a];
            }
        }
        let nl = &self.state.nl;
        for i in 0..p.len() {
            for k in nl.row(i) {
                let j = nl.j[k] as usize;
                let d = self.pair_del(i, j, nl.code[k]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let delta = p.radius[i] + p.radius[j] - r;
                if delta > 0.0 {
                    e.elastic +=
                        self.model
                            .elastic_energy(delta, p.radius[i], p.radius[j], nl.shear[k]);
                }
            }
            if p.state[i].is_moving() {
                for (w, wall) in self.params.walls.iter().enumerate() {
                    let delta = p.radius[i] - wall.distance(p.x[i]);
                    if delta > 0.0 {
                        e.elastic += self.model.elastic_energy(
                            delta,
                            p.radius[i],
                            0.0,
                            self.state.wall_shear[i * self.params.walls.len() + w],
                        );
                    }
                }
            }
        }
        e
    }

    /// Index of each particle id (ids are unique).
    pub fn index_of_ids(&self) -> std::collections::HashMap<u64, usize> {
        self.state
            .p
            .id
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect()
    }

    /// Unwrapped position of particle i (adds the periodic image counters).
    pub fn unwrapped(&self, i: usize) -> V3 {
        let l = self.params.bx.len();
        let p = &self.state.p;
        [
            p.x[i][0] + p.image[i][0] as f64 * l[0],
            p.x[i][1] + p.image[i][1] as f64 * l[1],
            p.x[i][2] + p.image[i][2] as f64 * l[2],
        ]
    }

    /// Visit every touching contact: (i, j or None for a wall, force on i, contact normal n (from j to i)).
    /// Pair forces are the ones of the last force evaluation; wall forces are re-evaluated from the
    /// current state and the stored shear history without updating it (so they can differ from the
    /// applied ones by one step of history).
    pub fn for_each_contact(&self, mut f: impl FnMut(usize, Option<usize>, V3, V3)) {
        let p = &self.state.p;
        let nw = self.params.walls.len();
        for &(ii, w) in &self.state.wall_pairs {
            let i = ii as usize;
            let wall = &self.params.walls[w as usize];
            let r = p.radius[i];
            let dist = wall.distance(p.x[i]);
            if dist * dist > r * r || !p.state[i].is_moving() {
                continue;
            }
            let kin = wall.kin(dist, r, p.v[i], p.omega[i], p.mass[i]);
            let mut sh = self.state.wall_shear[i * nw + w as usize];
            let cf = self.model.force(&kin, &mut sh, self.params.dt, false);
            f(i, None, cf.f, wall.normal);
        }
        self.for_each_pair_contact(&mut f);
    }

    fn for_each_pair_contact(&self, f: &mut impl FnMut(usize, Option<usize>, V3, V3)) {
        let p = &self.state.p;
        let nl = &self.state.nl;
        for i in 0..p.len() {
            for k in nl.row(i) {
                if self.state.touch.get(k).copied().unwrap_or(0) == 0 {
                    continue;
                }
                let e = self.state.pair_force[k];
                let j = nl.j[k] as usize;
                let d = self.pair_del(i, j, nl.code[k]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                f(
                    i,
                    Some(j),
                    [e[0], e[1], e[2]],
                    [d[0] / r, d[1] / r, d[2] / r],
                );
            }
        }
    }
}

/// Particles per parallel chunk of the integration loops.
const INTEGRATE_CHUNK: usize = 512;

/// What the pair pass of [`DemWorld::forces`] reads: the particles, the neighbour list and the
/// per-entry coefficients.
struct PairInputs<'a> {
    px: &'a [V3],
    pv: &'a [V3],
    pw: &'a [V3],
    prad: &'a [f64],
    paux: &'a [[f64; 3]],
    eis: &'a [u32],
    js: &'a [u32],
    codes: &'a [u8],
    shifts: &'a [V3; 27],
    dt: f64,
    update: bool,
}

impl PairInputs<'_> {
    /// x_i − (x_j − s) for image shift `code`; an unshifted image (most entries) without the
    /// table lookup, as x − (y − 0) = x − y exactly.
    #[inline(always)]
    fn delta(&self, i: usize, j: usize, code: u8) -> V3 {
        let xi = self.px[i];
        let xj = self.px[j];
        if code == ZERO_CODE {
            [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]]
        } else {
            let s = self.shifts[code as usize];
            [
                xi[0] - (xj[0] - s[0]),
                xi[1] - (xj[1] - s[1]),
                xi[2] - (xj[2] - s[2]),
            ]
        }
    }

    /// Kinematics of list entry `k`, with R_i + R_j and 1/(2 min R).
    #[inline(always)]
    fn kin(&self, k: usize) -> (Kin, f64, f64) {
        let i = self.eis[k] as usize;
        let j = self.js[k] as usize;
        let del = self.delta(i, j, self.codes[k]);
        let rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
        let ri = self.prad[i];
        let rj = self.prad[j];
        let [meff, inv_2rmin, radsum] = self.paux[k];
        let vi = self.pv[i];
        let vj = self.pv[j];
        let kin = Kin {
            del,
            rsq,
            radi: ri,
            radj: rj,
            vr: [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]],
            wi: self.pw[i],
            wj: self.pw[j],
            meff,
        };
        (kin, radsum, inv_2rmin)
    }
}

#[cfg(target_arch = "x86_64")]
impl PairInputs<'_> {
    /// [`Self::kin`] of four list entries in four lanes: the same operations per lane. (No
    /// closures here: a closure is compiled outside the caller's AVX2 context, and the lane
    /// operations inside it then become calls.)
    #[inline(always)]
    fn kin4(&self, ln: Lanes, k: [usize; 4]) -> (Kin4, [f64; 4], [f64; 4]) {
        let [k0, k1, k2, k3] = k;
        let i = [
            self.eis[k0] as usize,
            self.eis[k1] as usize,
            self.eis[k2] as usize,
            self.eis[k3] as usize,
        ];
        let j = [
            self.js[k0] as usize,
            self.js[k1] as usize,
            self.js[k2] as usize,
            self.js[k3] as usize,
        ];
        let s = [
            &self.shifts[self.codes[k0] as usize],
            &self.shifts[self.codes[k1] as usize],
            &self.shifts[self.codes[k2] as usize],
            &self.shifts[self.codes[k3] as usize],
        ];
        macro_rules! gather {
            ($a:expr, $n:expr, $c:expr) => {
                ln.load([$a[$n[0]][$c], $a[$n[1]][$c], $a[$n[2]][$c], $a[$n[3]][$c]])
            };
        }
        macro_rules! del {
            ($c:expr) => {
                gather!(self.px, i, $c) - (gather!(self.px, j, $c) - gather!(s, [0, 1, 2, 3], $c))
            };
        }
        let (d0, d1, d2) = (del!(0), del!(1), del!(2));
        let rsq = d0 * d0 + d1 * d1 + d2 * d2;
        let vr = [
            (gather!(self.pv, i, 0) - gather!(self.pv, j, 0)).get(),
            (gather!(self.pv, i, 1) - gather!(self.pv, j, 1)).get(),
            (gather!(self.pv, i, 2) - gather!(self.pv, j, 2)).get(),
        ];
        let ri = ln.load([
            self.prad[i[0]],
            self.prad[i[1]],
            self.prad[i[2]],
            self.prad[i[3]],
        ]);
        let rj = ln.load([
            self.prad[j[0]],
            self.prad[j[1]],
            self.prad[j[2]],
            self.prad[j[3]],
        ]);
        let aux = [self.paux[k0], self.paux[k1], self.paux[k2], self.paux[k3]];
        let w = |n: &[usize; 4], c: usize| {
            [
                self.pw[n[0]][c],
                self.pw[n[1]][c],
                self.pw[n[2]][c],
                self.pw[n[3]][c],
            ]
        };
        let k4 = Kin4 {
            del: [d0.get(), d1.get(), d2.get()],
            rsq: rsq.get(),
            radi: ri.get(),
            radj: rj.get(),
            vr,
            wi: [w(&i, 0), w(&i, 1), w(&i, 2)],
            wj: [w(&j, 0), w(&j, 1), w(&j, 2)],
            meff: [aux[0][0], aux[1][0], aux[2][0], aux[3][0]],
        };
        (
            k4,
            [aux[0][2], aux[1][2], aux[2][2], aux[3][2]],
            [aux[0][1], aux[1][1], aux[2][1], aux[3][1]],
        )
    }
}

/// What the wall contacts of one block read (see [`wall_pass`]).
struct WallInputs<'a> {
    walls: &'a [PlaneWall],
    /// The block's (particle, wall) candidate pairs, by particle.
    pairs: &'a [(u32, u8)],
    radius: &'a [f64],
    x: &'a [V3],
    mass: &'a [f64],
    /// The block's first particle.
    i0: usize,
    nw: usize,
    dt: f64,
    update: bool,
}

/// A block's wall histories (per particle and wall), velocities, spins, and force and `tor`
/// sums (per particle).
type WallOut<'a> = (
    &'a mut [V3],
    &'a mut [V3],
    &'a mut [V3],
    &'a mut [V3],
    &'a mut [V3],
);

/// The flat-wall contacts of one block: each touching pair's force and `tor` added to the
/// particle's sums (`f`, `t`, indexed from the block's first particle), in pair order, the
/// history of a pair that does not touch reset. With `lanes`, the touching pairs are evaluated
/// four at a time (bitwise the one-contact law, as in [`contact_pass`]). Returns the number of
/// wall contacts and the largest overlap / (2R).
#[inline(always)]
fn wall_pass<M: ContactModel>(
    model: &M,
    inp: &WallInputs,
    (ws, vb, wb, f, t): WallOut,
    lanes: Option<Lanes>,
) -> (u64, f64) {
    let mut wc = 0u64;
    let mut wov = 0.0f64;
    // touching pairs waiting for a group of four: (block row, history slot, kinematics)
    let mut pending: [(usize, usize, Kin); 4] = [(0, 0, Kin::default()); 4];
    let mut np = 0usize;
    macro_rules! add {
        ($li:expr, $fc:expr, $tc:expr) => {{
            let (li, fc, tc): (usize, V3, V3) = ($li, $fc, $tc);
            let fi = &mut f[li];
            fi[0] += fc[0];
            fi[1] += fc[1];
            fi[2] += fc[2];
            let ti = &mut t[li];
            ti[0] += tc[0];
            ti[1] += tc[1];
            ti[2] += tc[2];
        }};
    }
    for &(ii, w) in inp.pairs {
        let i = ii as usize;
        let li = i - inp.i0;
        let wall = &inp.walls[w as usize];
        let r = inp.radius[i];
        let dist = wall.distance(inp.x[i]);
        let slot = li * inp.nw + w as usize;
        if dist * dist > r * r {
            ws[slot] = [0.0; 3];
            continue;
        }
        let kin = wall.kin(dist, r, vb[li], wb[li], inp.mass[i]);
        wc += 1;
        wov = wov.max((r - dist) / (2.0 * r));
        match lanes {
            None => {
                let cf = model.force(&kin, &mut ws[slot], inp.dt, inp.update);
                add!(li, cf.f, cf.tor);
            }
            Some(ln) => {
                pending[np] = (li, slot, kin);
                np += 1;
                if np == 4 {
                    np = 0;
                    let [p0, p1, p2, p3] = &pending;
                    let k4 = Kin4::from_kins([&p0.2, &p1.2, &p2.2, &p3.2]);
                    let s = [p0.1, p1.1, p2.1, p3.1];
                    let mut sh = lanes3([ws[s[0]], ws[s[1]], ws[s[2]], ws[s[3]]]);
                    let out = model.force4(ln, &k4, &mut sh, inp.dt, inp.update);
                    for (l, p) in pending.iter().enumerate() {
                        ws[p.1] = lane_of(&sh, l);
                        let (fc, tc) = out.lane(l);
                        add!(p.0, fc, tc);
                    }
                }
            }
        }
    }
    // the last pairs (fewer than four) one by one, in order
    for (li, slot, kin) in &pending[..np] {
        let cf = model.force(kin, &mut ws[*slot], inp.dt, inp.update);
        add!(*li, cf.f, cf.tor);
    }
    (wc, wov)
}

/// A block's histories and force buffers (one per list entry), on one thread the j-side sums of
/// every particle, and the i-side sums of the block's rows (forces, `tor`, first row).
type PairOut<'a> = (
    &'a mut [V3],
    &'a mut [[f64; 6]],
    Option<(&'a mut [V3], &'a mut [V3])>,
    (&'a mut [V3], &'a mut [V3], usize),
);

/// The contact law on the touching entries `list` (offsets from the block's first entry `e0`)
/// of one block: each entry's force buffer and history, the i-side sums of the rows (which the
/// caller has zeroed) and, on one thread, the j-side sums, all in list order. With `lanes`,
/// four entries at a time through [`ContactModel::force4`] and the rest one by one; every lane is bitwise the one-contact law, so neither the grouping nor the
/// CPU changes a result. Returns the largest overlap / (2 min R).
#[inline(always)]
fn contact_pass<M: ContactModel>(
    model: &M,
    inp: &PairInputs,
    e0: usize,
    list: &[u32],
    (shear, pf, mut incoming, (fo, to, i0)): PairOut,
    lanes: Option<Lanes>,
) -> f64 {
    let mut maxov = 0.0f64;
    // running i-side sums of row `cur`
    let mut cur = usize::MAX;
    let mut af = [0.0; 3];
    let mut at = [0.0; 3];
    // the stores of one evaluated entry; `r` = √rsq, from the law where it has it (a macro, not
    // a closure: a closure is compiled outside the AVX2 context and was not inlined)
    macro_rules! finish {
        ($kk:expr, $f:expr, $t:expr, $r:expr, $radsum:expr, $inv_2rmin:expr) => {{
            let (kk, f, t): (usize, V3, V3) = ($kk, $f, $t);
            pf[kk] = [f[0], f[1], f[2], t[0], t[1], t[2]];
            // without a branch at row ends (it mispredicts in a dense bed, one to three
            // contacts per row): the running sum restarts from 0 at a new row and is stored
            // after every contact, so the row's last store holds its sum, added in list order
            let i = inp.eis[kk + e0] as usize;
            let same = i == cur;
            cur = i;
            for c in 0..3 {
                af[c] = if same { af[c] } else { 0.0 } + f[c];
                at[c] = if same { at[c] } else { 0.0 } + t[c];
            }
            fo[i - i0] = af;
            to[i - i0] = at;
            if let Some((inf, int)) = incoming.as_mut() {
                // the same operations, in the same (list) order, as the gather of pass 2
                // the fixed rows behind the computed ones push into the last record, never read
                let j = (inp.js[kk + e0] as usize).min(inf.len() - 1);
                let e = &mut inf[j];
                e[0] -= f[0];
                e[1] -= f[1];
                e[2] -= f[2];
                let e = &mut int[j];
                e[0] += t[0];
                e[1] += t[1];
                e[2] += t[2];
            }
            let ov = ($radsum - $r) * $inv_2rmin;
            maxov = maxov.max(ov);
        }};
    }
    let rest = match lanes {
        None => list,
        #[cfg(not(target_arch = "x86_64"))]
        Some(ln) => ln.unreachable(),
        #[cfg(target_arch = "x86_64")]
        Some(ln) => {
            let quads = list.chunks_exact(4);
            let rest = quads.remainder();
            for q in quads {
                let q = [q[0] as usize, q[1] as usize, q[2] as usize, q[3] as usize];
                let (k4, radsum, inv_2rmin) =
                    inp.kin4(ln, [q[0] + e0, q[1] + e0, q[2] + e0, q[3] + e0]);
                let mut sh = lanes3([shear[q[0]], shear[q[1]], shear[q[2]], shear[q[3]]]);
                let out = model.force4(ln, &k4, &mut sh, inp.dt, inp.update);
                for (l, &kk) in q.iter().enumerate() {
                    shear[kk] = lane_of(&sh, l);
                    let (f, t) = out.lane(l);
                    finish!(kk, f, t, out.r[l], radsum[l], inv_2rmin[l]);
                }
            }
            rest
        }
    };
    for &kk in rest {
        let kk = kk as usize;
        let (kin, radsum, inv_2rmin) = inp.kin(kk + e0);
        let cf: ContactForce = model.force(&kin, &mut shear[kk], inp.dt, inp.update);
        finish!(kk, cf.f, cf.tor, kin.rsq.sqrt(), radsum, inv_2rmin);
    }
    maxov
}

/// Run `jobs` on `pool`: one thread takes them from the front, in order, with `front`, the others
/// take them from the back with `back`, until the two ends meet. Returns how many were taken from
/// the front (a prefix of `jobs`) and every result, in no particular order.
fn front_and_back<J: Send, R: Send>(
    pool: &rayon::ThreadPool,
    jobs: Vec<J>,
    mut front: impl FnMut(J) -> R + Send,
    back: impl Fn(J) -> R + Sync,
) -> (usize, Vec<R>) {
    let others = pool.current_num_threads().max(2) - 1;
    let ends = BlockEnds::new(jobs.len());
    let slots: Vec<Mutex<Option<J>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
    let take = |k: usize| {
        slots[k]
            .lock()
            .expect("job slot")
            .take()
            .expect("every job is claimed once")
    };
    let (mut a, b) = pool.install(|| {
        rayon::join(
            || {
                let mut out = Vec::new();
                while let Some(k) = ends.claim_front() {
                    out.push(front(take(k)));
                }
                out
            },
            || {
                (0..others)
                    .into_par_iter()
                    .flat_map_iter(|_| {
                        let mut out = Vec::new();
                        while let Some(k) = ends.claim_back() {
                            out.push(back(take(k)));
                        }
                        out
                    })
                    .collect::<Vec<_>>()
            },
        )
    });
    a.extend(b);
    (ends.front(), a)
}

/// The two ends of the pair pass's block range, claimed from the front by the pushing thread and
/// from the back by the others (see [`DemWorld::forces`]): front in the high, back in the low 32
/// bits, so that a claim is one compare-and-swap and every block is claimed exactly once.
struct BlockEnds(AtomicU64);

impl BlockEnds {
    fn new(nblocks: usize) -> Self {
        BlockEnds(AtomicU64::new(nblocks as u64))
    }

    fn claim(&self, from_front: bool) -> Option<usize> {
        let mut s = self.0.load(Ordering::Acquire);
        loop {
            let (f, b) = (s >> 32, s & 0xffff_ffff);
            if f >= b {
                return None;
            }
            let (next, k) = if from_front {
                (((f + 1) << 32) | b, f)
            } else {
                ((f << 32) | (b - 1), b - 1)
            };
            match self
                .0
                .compare_exchange_weak(s, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(k as usize),
                Err(now) => s = now,
            }
        }
    }

    fn claim_front(&self) -> Option<usize> {
        self.claim(true)
    }

    fn claim_back(&self) -> Option<usize> {
        self.claim(false)
    }

    /// Number of blocks claimed from the front (final once both sides have stopped).
    fn front(&self) -> usize {
        (self.0.load(Ordering::Acquire) >> 32) as usize
    }
}

/// Per-particle kick coefficients (see `DemWorld::coef`) and the force pass's constants.
fn kick_coefficients(p: &Particles, dt: f64, g: V3) -> KickCoef {
    let dtf = 0.5 * dt;
    let dtfrotate = dtf / 0.4;
    let n = p.len();
    let mut c = KickCoef {
        v: Vec::with_capacity(n),
        w: Vec::with_capacity(n),
        mg: Vec::with_capacity(n),
        dt,
        g,
    };
    for i in 0..n {
        let (m, r) = (p.mass[i], p.radius[i]);
        if p.state[i].is_moving() {
            c.v.push([dtf / m; 3]);
            c.w.push([dtfrotate / (r * r * m); 3]);
            c.mg.push([m * g[0], m * g[1], m * g[2]]);
        } else {
            c.v.push([0.0; 3]);
            c.w.push([0.0; 3]);
            // F + (F_ext + −0) = F + F_ext for every F_ext, signed zeros included
            c.mg.push([-0.0; 3]);
        }
    }
    c
}

/// Per-particle constants of the kicks and of the end of the force pass, each repeated for the
/// three components, so that those loops run over flat component arrays (`[V3]` seen as
/// `[f64]`): loops of independent element operations that the compiler vectorises, instead of
/// per-particle code with a broadcast coefficient. Every element sees the operations of the
/// per-particle code in the same order, so the state is bitwise the same.
#[derive(Debug, Clone, Default)]
struct KickCoef {
    /// (Δt/2)/m, three times per particle (0 if it does not move).
    v: Vec<V3>,
    /// (Δt/2)/(0.4 R² m), three times per particle (0 if it does not move).
    w: Vec<V3>,
    /// m g of a moving particle, −0.0 otherwise.
    mg: Vec<V3>,
    /// The Δt and gravity they were computed for.
    dt: f64,
    g: V3,
}

impl KickCoef {
    fn valid_for(&self, n: usize, dt: f64, g: V3) -> bool {
        self.v.len() == n
            && self.dt.to_bits() == dt.to_bits()
            && (0..3).all(|a| self.g[a].to_bits() == g[a].to_bits())
    }

    fn clear(&mut self) {
        self.v.clear();
        self.w.clear();
        self.mg.clear();
    }

    fn heap_bytes(&self) -> usize {
        let n = self.v.capacity() + self.w.capacity() + self.mg.capacity();
        n * std::mem::size_of::<V3>()
    }
}

/// The per-particle inputs of [`finish_block`] for one block.
struct BlockIn<'a> {
    f_ext: &'a [V3],
    radius: &'a [f64],
    mg: &'a [V3],
    /// Kick coefficients of the block's moving particles (the first `cv.len()`).
    cv: &'a [V3],
    cw: &'a [V3],
}

/// End of a block's forces: T = (−R) τ per particle, F += F_ext + m g over flat component arrays;
/// then the second half kick of the block's first `v.len()` particles (the moving ones). Returns
/// whether the kicked velocities are finite.
#[inline(always)]
fn finish_block(
    b: &BlockIn,
    (f, t): (&mut [V3], &mut [V3]),
    (v, w): (&mut [V3], &mut [V3]),
) -> bool {
    // per particle (a repeated −R array would cost 24 B per particle for no measurable gain)
    for (t, &r) in t.iter_mut().zip(b.radius) {
        *t = [-r * t[0], -r * t[1], -r * t[2]];
    }
    let ff = f.as_flattened_mut();
    for ((f, &fe), &mg) in ff
        .iter_mut()
        .zip(b.f_ext.as_flattened())
        .zip(b.mg.as_flattened())
    {
        *f += fe + mg;
    }
    let na = v.len();
    axpy_flat(v.as_flattened_mut(), b.cv, &f[..na]);
    axpy_flat(w.as_flattened_mut(), b.cw, &t[..na]);
    all_finite(v) & all_finite(w)
}

/// Per list entry the effective mass (LAMMPS: immobile partners have infinite mass, so m_eff is
/// the moving particle's mass; otherwise m_i m_j / (m_i + m_j)), the reciprocal of the smaller
/// diameter, for the overlap ratio, and R_i + R_j, the contact distance of the distance test and
/// the kinematics.
fn pair_aux(p: &Particles, nl: &NeighborList) -> Vec<[f64; 3]> {
    nl.i.iter()
        .zip(&nl.j)
        .map(|(&i, &j)| {
            let (i, j) = (i as usize, j as usize);
            let (mi, mj) = (p.mass[i], p.mass[j]);
            let meff = if !p.state[i].is_moving() {
                mj
            } else if !p.state[j].is_moving() {
                mi
            } else {
                mi * mj / (mi + mj)
            };
            [
                meff,
                1.0 / (2.0 * p.radius[i].min(p.radius[j])),
                p.radius[i] + p.radius[j],
            ]
        })
        .collect()
}

/// One past the last moving or parked particle.
fn active_len(p: &Particles) -> usize {
    p.state
        .iter()
        .rposition(|s| s.is_mobile())
        .map_or(0, |k| k + 1)
}

/// First half kick and drift (LAMMPS `fix nve/sphere` initial_integrate) of a slice of particles;
/// returns the largest squared displacement since the last neighbour build. Particles that never
/// move have zero coefficients and zero velocity, so they stay where they are.
#[allow(clippy::too_many_arguments)]
fn kick_drift(
    x: &mut [V3],
    v: &mut [V3],
    w: &mut [V3],
    ft: (&[V3], &[V3]),
    c: (&[V3], &[V3]),
    x0: &[V3],
    dt: f64,
    simd: bool,
) -> f64 {
    lanes::dispatch_if(
        simd,
        #[inline(always)]
        |_| kick_drift_flat(x, v, w, ft, c, x0, dt),
    )
}

/// Particles per chunk of [`kick_drift_flat`]: the displacement pass re-reads the chunk's
/// positions from L1.
const KICK_CHUNK: usize = 64;

/// [`kick_drift`] over flat component arrays, chunk by chunk: ω += c_ω T, then v += c_v F,
/// x += Δt v and the squared displacement of each element in one loop (vectorised where compiled
/// with AVX2; one pass over v and x instead of three), then the squared displacements summed per
/// particle as ((dx² + dy²) + dz²). Every element sees the operations of the per-particle code in
/// the same order: bitwise the same state.
#[inline(always)]
fn kick_drift_flat(
    x: &mut [V3],
    v: &mut [V3],
    w: &mut [V3],
    (f, t): (&[V3], &[V3]),
    (cv, cw): (&[V3], &[V3]),
    x0: &[V3],
    dt: f64,
) -> f64 {
    const P: usize = KICK_CHUNK;
    let mut maxd: f64 = 0.0;
    let mut sq = [0.0f64; 3 * P];
    let chunks = x
        .chunks_mut(P)
        .zip(v.chunks_mut(P))
        .zip(w.chunks_mut(P))
        .zip(f.chunks(P).zip(t.chunks(P)))
        .zip(cv.chunks(P).zip(cw.chunks(P)))
        .zip(x0.chunks(P));
    for (((((x, v), w), (f, t)), (cv, cw)), x0) in chunks {
        let (xf, vf, wf) = (
            x.as_flattened_mut(),
            v.as_flattened_mut(),
            w.as_flattened_mut(),
        );
        axpy_flat(wf, cw, t);
        // v += c_v F, x += Δt v and the squared displacement, element by element in one loop
        let sq = &mut sq[..xf.len()];
        let (cvf, ff, x0f) = (cv.as_flattened(), f.as_flattened(), x0.as_flattened());
        for (((((s, x), v), &c), &f), &x0) in sq
            .iter_mut()
            .zip(xf.iter_mut())
            .zip(vf.iter_mut())
            .zip(cvf)
            .zip(ff)
            .zip(x0f)
        {
            *v += c * f;
            *x += dt * *v;
            let d = *x - x0;
            *s = d * d;
        }
        for s in sq.chunks_exact(3) {
            maxd = maxd.max(s[0] + s[1] + s[2]);
        }
    }
    maxd
}

/// y += x over flat component arrays.
#[inline(always)]
fn add_flat(y: &mut [V3], x: &[V3]) {
    for (y, &x) in y.as_flattened_mut().iter_mut().zip(x.as_flattened()) {
        *y += x;
    }
}

/// A particle's incoming entries `ks` (list order) added to the running sums `(f, t)`: the force
/// on j is minus the entry's force on i, the entry's `tor` part adds as it is (T = −R_j τ later).
#[inline(always)]
fn add_incoming((mut af, mut at): (V3, V3), ks: &[u32], pf: &[[f64; 6]]) -> (V3, V3) {
    for &k in ks {
        let e = &pf[k as usize];
        af[0] -= e[0];
        af[1] -= e[1];
        af[2] -= e[2];
        at[0] += e[3];
        at[1] += e[4];
        at[2] += e[5];
    }
    (af, at)
}

/// y += c x, element by element over flat component arrays (`y` already flattened).
#[inline(always)]
fn axpy_flat(y: &mut [f64], c: &[V3], x: &[V3]) {
    for ((y, &c), &x) in y.iter_mut().zip(c.as_flattened()).zip(x.as_flattened()) {
        *y += c * x;
    }
}

/// Whether every component is finite (a fold the compiler vectorises).
#[inline(always)]
fn all_finite(v: &[V3]) -> bool {
    v.as_flattened()
        .iter()
        .fold(true, |ok, x| ok & x.is_finite())
}

/// Elastic energy of a contact, for conservation checks.
pub trait Potential {
    fn elastic_energy(&self, delta: f64, ri: f64, rj: f64, shear: V3) -> f64;
}

impl Potential for crate::contact::HookeHistory {
    fn elastic_energy(&self, delta: f64, _ri: f64, _rj: f64, s: V3) -> f64 {
        0.5 * self.kn * delta * delta + 0.5 * self.kt * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    }
}

impl Potential for crate::contact::HertzMindlin {
    fn elastic_energy(&self, delta: f64, ri: f64, rj: f64, s: V3) -> f64 {
        let reff = if rj > 0.0 { ri * rj / (ri + rj) } else { ri };
        let kt = 8.0 * self.g_star * (reff * delta).sqrt();
        8.0 / 15.0 * self.e_star * reff.sqrt() * delta.powf(2.5)
            + 0.5 * kt * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    }
}

/// Permutation (new → old) that orders particles by their cell in a grid of size ≈ `cell`, the
/// moving ones first, then the held and last the fixed ones: the particles that never move then
/// sit at the end of the arrays, where the integration loops and the neighbour build (their rows
/// hold no j > i) skip them, and the force passes skip the blocks of fixed ones.
fn spatial_order(x: &[V3], state: &[State], bx: &BoxDims, cell: f64) -> Vec<u32> {
    let l = bx.len();
    let nc: Vec<usize> = (0..3)
        .map(|a| ((l[a] / cell).floor() as usize).max(1))
        .collect();
    let key = |p: &V3| -> usize {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - bx.lo[a]) / l[a] * nc[a] as f64).floor();
            c[a] = if t < 0.0 {
                0
            } else {
                (t as usize).min(nc[a] - 1)
            };
        }
        (c[0] * nc[1] + c[1]) * nc[2] + c[2]
    };
    // mobile particles first, then held, then fixed: the fixed ones end the arrays, where the
    // force passes can leave whole blocks of them out (`DemWorld::n_computed`)
    let rank = |s: &State| match s {
        State::Moving | State::Parked => 0u8,
        State::Held => 1,
        State::Fixed => 2,
    };
    let mut keyed: Vec<(u8, usize, u32)> = x
        .iter()
        .zip(state)
        .enumerate()
        .map(|(i, (p, s))| (rank(s), key(p), i as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, _, i)| i).collect()
}

impl DemState {
    /// Heap bytes held by the state (capacity of every array), for the memory-per-particle figure.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let p = &self.p;
        let v3 = size_of::<V3>();
        p.id.capacity() * 8
            + (p.x.capacity()
                + p.v.capacity()
                + p.omega.capacity()
                + p.f.capacity()
                + p.torque.capacity()
                + p.f_ext.capacity())
                * v3
            + (p.radius.capacity() + p.mass.capacity()) * 8
            + p.state.capacity() * size_of::<State>()
            + p.image.capacity() * 12
            + self.nl.offs.capacity() * 4
            + self.nl.j.capacity() * 4
            + self.nl.code.capacity()
            + self.nl.shear.capacity() * v3
            + self.nl.in_offs.capacity() * 4
            + self.nl.in_k.capacity() * 4
            + self.nl.in_j.capacity() * 4
            + self.nl.i.capacity() * 4
            + self.wall_shear.capacity() * v3
            + self.x_ref.capacity() * v3
            + self.pair_force.capacity() * 48
            + self.pair_aux.capacity() * 24
            + self.touch.capacity()
            + self.wall_pairs.capacity() * 8
            + self.wall_block_offs.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// LAMMPS `fix nve/sphere` initial_integrate per particle (the code the flat loops replaced).
    fn reference_kick_drift(p: &mut Particles, x0: &[V3], dt: f64) -> Vec<f64> {
        let dtf = 0.5 * dt;
        let mut disp = Vec::new();
        for i in 0..p.len() {
            if p.state[i] != State::Moving {
                continue;
            }
            let (m, r) = (p.mass[i], p.radius[i]);
            let (dtfm, dtirotate) = (dtf / m, dtf / 0.4 / (r * r * m));
            for a in 0..3 {
                p.v[i][a] += dtfm * p.f[i][a];
            }
            for a in 0..3 {
                p.omega[i][a] += dtirotate * p.torque[i][a];
            }
            for a in 0..3 {
                p.x[i][a] += dt * p.v[i][a];
            }
            let d = (p.x[i][0] - x0[i][0]) * (p.x[i][0] - x0[i][0])
                + (p.x[i][1] - x0[i][1]) * (p.x[i][1] - x0[i][1])
                + (p.x[i][2] - x0[i][2]) * (p.x[i][2] - x0[i][2]);
            disp.push(d);
        }
        disp
    }

    /// The end of the force pass per particle (T = −R τ, F += F_ext (+ m g when moving)) and
    /// the final half kick.
    fn reference_finish(p: &mut Particles, g: V3, dt: f64) {
        let dtf = 0.5 * dt;
        for i in 0..p.len() {
            let r = p.radius[i];
            let t = p.torque[i];
            p.torque[i] = [-r * t[0], -r * t[1], -r * t[2]];
            let fe = p.f_ext[i];
            let m = p.mass[i];
            for a in 0..3 {
                if p.state[i].is_moving() {
                    p.f[i][a] += fe[a] + m * g[a];
                } else {
                    p.f[i][a] += fe[a];
                }
            }
            if p.state[i] == State::Moving {
                let (dtfm, dtirotate) = (dtf / m, dtf / 0.4 / (r * r * m));
                for a in 0..3 {
                    p.v[i][a] += dtfm * p.f[i][a];
                    p.omega[i][a] += dtirotate * p.torque[i][a];
                }
            }
        }
    }

    fn random_particles(n: usize, rng: &mut ChaCha8Rng) -> Particles {
        let mut p = Particles::default();
        for i in 0..n {
            let r = rng.gen_range(0.3e-3..0.6e-3);
            let x = [rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()];
            let state = match i % 7 {
                5 => State::Fixed,
                6 => State::Held,
                _ => State::Moving,
            };
            let mut v3 = |s: f64| -> V3 { std::array::from_fn(|_| s * rng.gen_range(-1.0..1.0)) };
            let (v, w) = (v3(0.5), v3(100.0));
            p.push(i as u64, x, v, w, r, 2650.0, state);
            p.f[i] = v3(1e-3);
            p.torque[i] = v3(1e-6);
            p.f_ext[i] = if i % 3 == 0 {
                [-0.0, 0.0, -0.0]
            } else {
                v3(1e-4)
            };
        }
        // immobile particles last, as the spatial sort keeps them
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&i| !p.state[i as usize].is_moving());
        p.permute(&order);
        p
    }

    fn bits(v: &[V3]) -> Vec<u64> {
        v.iter().flatten().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn block_ends_give_every_block_once_and_the_front_claims_a_prefix() {
        for nblocks in [0usize, 1, 2, 7, 64] {
            let ends = BlockEnds::new(nblocks);
            let (front, back) = std::thread::scope(|sc| {
                let f = sc.spawn(|| {
                    let mut v = Vec::new();
                    while let Some(k) = ends.claim_front() {
                        v.push(k);
                    }
                    v
                });
                let b: Vec<_> = (0..3)
                    .map(|_| {
                        sc.spawn(|| {
                            let mut v = Vec::new();
                            while let Some(k) = ends.claim_back() {
                                v.push(k);
                            }
                            v
                        })
                    })
                    .collect();
                let back: Vec<usize> = b.into_iter().flat_map(|h| h.join().unwrap()).collect();
                (f.join().unwrap(), back)
            });
            // the front thread claims 0, 1, …, front − 1 in order; the others exactly the rest
            assert_eq!(front, (0..front.len()).collect::<Vec<_>>());
            assert_eq!(ends.front(), front.len());
            let mut all: Vec<usize> = front.iter().chain(&back).copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..nblocks).collect::<Vec<_>>(), "{nblocks} blocks");
            assert!(back.iter().all(|&k| k >= front.len()));
        }
    }

    #[test]
    fn flat_component_kicks_and_force_finish_equal_the_per_particle_lammps_code_bitwise() {
        let (dt, g) = (1.85e-6, [0.0, -9.81, 0.3]);
        for simd in [false, true] {
            // 203 particles: several kick chunks and a partial one
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let p0 = random_particles(203, &mut rng);
            let x0: Vec<V3> =
                p0.x.iter()
                    .map(|x| std::array::from_fn(|a| x[a] - 1e-4 * rng.gen::<f64>()))
                    .collect();
            let c = kick_coefficients(&p0, dt, g);
            let na = active_len(&p0);
            assert!(na < p0.len(), "some immobile particles at the end");

            let mut want = p0.clone();
            let disp = reference_kick_drift(&mut want, &x0, dt);
            let maxd_want = disp.iter().fold(0.0f64, |m, &d| m.max(d));
            // every particle's squared displacement, one particle at a time
            for (i, &d) in disp.iter().enumerate() {
                let mut one = p0.clone();
                let s = i..i + 1;
                let di = kick_drift(
                    &mut one.x[s.clone()],
                    &mut one.v[s.clone()],
                    &mut one.omega[s.clone()],
                    (&one.f[s.clone()], &one.torque[s.clone()]),
                    (&c.v[s.clone()], &c.w[s.clone()]),
                    &x0[s],
                    dt,
                    simd,
                );
                assert_eq!(di.to_bits(), d.to_bits(), "particle {i}");
            }
            let mut got = p0.clone();
            let maxd = kick_drift(
                &mut got.x[..na],
                &mut got.v[..na],
                &mut got.omega[..na],
                (&got.f[..na], &got.torque[..na]),
                (&c.v[..na], &c.w[..na]),
                &x0[..na],
                dt,
                simd,
            );
            assert_eq!(maxd.to_bits(), maxd_want.to_bits());
            for (a, b) in [
                (&got.x, &want.x),
                (&got.v, &want.v),
                (&got.omega, &want.omega),
            ] {
                assert_eq!(bits(a), bits(b), "simd {simd}");
            }

            let mut want = p0.clone();
            reference_finish(&mut want, g, dt);
            let mut got = p0.clone();
            let blk = BlockIn {
                f_ext: &p0.f_ext,
                radius: &p0.radius,
                mg: &c.mg,
                cv: &c.v[..na],
                cw: &c.w[..na],
            };
            let (f, t) = (&mut got.f, &mut got.torque);
            let (v, w) = (&mut got.v[..na], &mut got.omega[..na]);
            let ok = lanes::dispatch_if(simd, |_| finish_block(&blk, (f, t), (v, w)));
            assert!(ok);
            for (a, b) in [
                (&got.f, &want.f),
                (&got.torque, &want.torque),
                (&got.v, &want.v),
                (&got.omega, &want.omega),
            ] {
                assert_eq!(bits(a), bits(b), "simd {simd}");
            }

            // a non-finite force makes the kick report it
            let mut bad = p0.clone();
            bad.f[na / 2][1] = f64::INFINITY;
            let (f, t) = (&mut bad.f, &mut bad.torque);
            assert!(!finish_block(
                &blk,
                (f, t),
                (&mut bad.v[..na], &mut bad.omega[..na])
            ));
        }
    }
}
