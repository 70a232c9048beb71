//! The paper's orifice system (SPEC §4) assembled programmatically: embedded-boundary fluid domain
//! (duct + circular pipe), flat DEM walls at y, z = 0 and 7.2 mm, the fixed 0.45 mm lining of the
//! pipe wall and the step face, x periodic over [0, 72] mm for the particles (moving–fixed contacts
//! never through the periodic x boundary), a seeded packing of the duct to φ0 moving at U_b.

use jamflow_dem::neighbor::BoxDims;
use jamflow_dem::packing::{pack, radii_for_fraction, PackingOptions, PackingRegion};
use jamflow_dem::timestep::{self, StepRuleInput};
use jamflow_dem::{ContactModel, DemParams, DemWorld, HookeHistory, Particles, PlaneWall, State};
use jamflow_fluid::cases::{extrude_inlet, orifice_config};
use jamflow_fluid::config::InletProfile;
use jamflow_fluid::FluidSolver;
use jamflow_geom::lining::OrificeLining;
use jamflow_geom::PipeShape;

use crate::config::CouplingConfig;
use crate::coupler::{CoupledSystem, CouplingError};

/// Parameters of one orifice system.
#[derive(Debug, Clone)]
pub struct OrificeSetup {
    pub ub: f64,
    pub phi0: f64,
    pub d: f64,
    pub rho_s: f64,
    pub seed: u64,
    pub threads: usize,
    pub coupling: CouplingConfig,
}

impl Default for OrificeSetup {
    fn default() -> Self {
        OrificeSetup {
            ub: 0.1,
            phi0: 0.28,
            d: 1e-3,
            rho_s: 2650.0,
            seed: 1,
            threads: 1,
            coupling: CouplingConfig::default(),
        }
    }
}

/// Default Verlet skin of the orifice runs, in moving-particle diameters. Grains in the 2.4 mm pipe
/// move ~10× faster than in the duct (≈ 1–2 m/s), so a skin of 0.1 × the smallest (lining, 0.45 mm)
/// diameter triggered a neighbour build every ≈ 11 DEM steps and the builds took a third of the
/// DEM time. 0.2 d (the 0.2 mm skin of the LAMMPS anchor input) builds every ≈ 50 steps and made
/// the DEM part of a trial 1.65× faster (measured; 0.3 d gains nothing more). The skin changes the
/// cost, never the forces: every pair within R_i + R_j is in the list either way.
pub const ORIFICE_SKIN_OVER_D: f64 = 0.2;

/// The particles (moving packing + fixed lining) and DEM parameters of the orifice; returns them
/// with the largest DEM step of the SPEC §1 rule (N_c = 20).
pub fn orifice_particles(s: &OrificeSetup) -> Result<(Particles, DemParams, f64), CouplingError> {
    let lining = OrificeLining::paper();
    let (lx, w) = (0.072, 0.0072);
    let region = PackingRegion::new([0.0; 3], [0.05, w, w], [false; 3]);
    let radii = radii_for_fraction(&region, s.d, s.phi0);
    let pk = pack(
        &region,
        &radii,
        &[],
        &PackingOptions {
            seed: s.seed,
            ..PackingOptions::default()
        },
    )
    .map_err(|e| CouplingError::Setup(format!("packing: {e}")))?;
    let mut p = Particles::default();
    let mut id = 0u64;
    for (x, r) in pk.centres.iter().zip(&pk.radii) {
        p.push(
            id,
            *x,
            [s.ub, 0.0, 0.0],
            [0.0; 3],
            *r,
            s.rho_s,
            State::Moving,
        );
        id += 1;
    }
    let rf = 0.5 * lining.sphere_diameter;
    for x in lining.centres() {
        p.push(id, x, [0.0; 3], [0.0; 3], rf, s.rho_s, State::Fixed);
        id += 1;
    }
    let model = HookeHistory::paper_table1();
    let m = p.mass[0];
    let inp = StepRuleInput {
        m1: m,
        m2: Some(m),
        has_immobile_or_walls: true,
    };
    let t0 = timestep::hooke_t0(5000.0, &inp);
    let dt_max = timestep::max_dt(t0, 20, model.max_gamma_n(timestep::min_meff(&inp)));
    let params = DemParams {
        dt: dt_max,
        skin: ORIFICE_SKIN_OVER_D * s.d,
        gravity: [0.0; 3],
        bx: BoxDims {
            lo: [0.0; 3],
            hi: [lx, w, w],
            periodic: [true, false, false],
        },
        walls: vec![
            PlaneWall::axis(1, 0.0, true),
            PlaneWall::axis(1, w, false),
            PlaneWall::axis(2, 0.0, true),
            PlaneWall::axis(2, w, false),
        ],
        no_immobile_wrap: [true, false, false],
        sort_every: 20,
        max_overlap_fraction: 0.1,
        escape_margin: 0.0,
        reflect_lo: [true, false, false],
        queued_reentry: [false; 3],
    };
    Ok((p, params, dt_max))
}

/// The coupled orifice system with the inlet profile extruded along the duct as the initial fluid
/// state.
pub fn orifice_system(s: &OrificeSetup) -> Result<CoupledSystem<HookeHistory>, CouplingError> {
    let (p, params, dt_max) = orifice_particles(s)?;
    let mut fcfg = orifice_config(
        1,
        s.ub,
        PipeShape::Circle,
        InletProfile::SquareDuctExact,
        1e-4, // replaced by the coupling's Δt_CFD
    );
    fcfg.numerics.max_courant = 0.5;
    fcfg.numerics.convection = jamflow_fluid::config::Convection::LimitedLinear;
    // as the trials (`trial.momentum_predictor`) and SediFoam: PISO without a momentum predictor
    fcfg.numerics.momentum_predictor = false;
    let mut fluid = FluidSolver::new(fcfg)?;
    extrude_inlet(&mut fluid, 0.05);
    let dem = DemWorld::new(params, HookeHistory::paper_table1(), p, s.threads);
    CoupledSystem::new(fluid, dem, s.coupling.clone(), None, dt_max)
}

/// A DEM-only world with the same particles and DEM step as [`orifice_system`].
pub fn orifice_dem_only(
    s: &OrificeSetup,
    dt: f64,
) -> Result<DemWorld<HookeHistory>, CouplingError> {
    let (p, mut params, _) = orifice_particles(s)?;
    params.dt = dt;
    let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, s.threads);
    w.setup()?;
    Ok(w)
}

/// Wall-clock split of a coupled run against the DEM alone.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CoupledBench {
    pub moving_particles: usize,
    pub fixed_particles: usize,
    pub fluid_cells: usize,
    pub dt_dem: f64,
    pub dt_cfd: f64,
    pub substeps: u64,
    pub coupling_steps: u64,
    pub simulated_s: f64,
    pub dem_s_per_sim_s: f64,
    pub cfd_s_per_sim_s: f64,
    pub coupling_s_per_sim_s: f64,
    pub total_s_per_sim_s: f64,
    pub dem_only_s_per_sim_s: f64,
    pub coupling_fraction: f64,
    pub coupled_over_dem_only: f64,
    /// DEM neighbour-list builds per coupling step, coupled and in the DEM-alone run.
    pub rebuilds_per_coupling_step: f64,
    pub dem_only_rebuilds_per_coupling_step: f64,
    pub threads: usize,
}

/// `jamflow bench coupled`: `steps` coupling steps of the orifice system (after `warm` untimed
/// ones), then the same number of DEM steps of the same particles without fluid.
pub fn bench_coupled(
    s: &OrificeSetup,
    warm: u64,
    steps: u64,
) -> Result<CoupledBench, CouplingError> {
    let mut sys = orifice_system(s)?;
    for _ in 0..warm {
        sys.step()?;
    }
    let before = sys.split;
    let rebuilds0 = sys.dem.state.rebuilds;
    let t0 = std::time::Instant::now();
    for _ in 0..steps {
        sys.step()?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let sim = steps as f64 * sys.plan.dt_cfd;
    let dem_s = sys.split.dem_s - before.dem_s;
    let cfd_s = sys.split.cfd_s - before.cfd_s;
    let cpl_s = sys.split.coupling_s - before.coupling_s;
    // DEM alone: same particle state, same number of DEM steps
    let mut state = sys.dem.state.clone();
    state.p.f_ext.iter_mut().for_each(|f| *f = [0.0; 3]);
    let mut dem = DemWorld::from_state(sys.dem.params.clone(), sys.dem.model, state, s.threads);
    let n_dem = steps * sys.plan.substeps;
    let t1 = std::time::Instant::now();
    dem.run(n_dem)?;
    let dem_only = t1.elapsed().as_secs_f64();
    let per_step = |r: u64| r as f64 / steps.max(1) as f64;
    let dem_only_rebuilds = per_step(dem.state.rebuilds - sys.dem.state.rebuilds);
    let rebuilds = per_step(sys.dem.state.rebuilds - rebuilds0);
    let p = &sys.dem.state.p;
    Ok(CoupledBench {
        moving_particles: p.n_moving(),
        fixed_particles: p.state.iter().filter(|s| **s == State::Fixed).count(),
        fluid_cells: sys.fluid.grid().ncells(),
        dt_dem: sys.plan.dt_dem,
        dt_cfd: sys.plan.dt_cfd,
        substeps: sys.plan.substeps,
        coupling_steps: steps,
        simulated_s: sim,
        dem_s_per_sim_s: dem_s / sim,
        cfd_s_per_sim_s: cfd_s / sim,
        coupling_s_per_sim_s: cpl_s / sim,
        total_s_per_sim_s: wall / sim,
        dem_only_s_per_sim_s: dem_only / sim,
        coupling_fraction: cpl_s / wall,
        coupled_over_dem_only: wall / dem_only,
        rebuilds_per_coupling_step: rebuilds,
        dem_only_rebuilds_per_coupling_step: dem_only_rebuilds,
        threads: sys.dem.threads(),
    })
}
