//! The coupling validation suite (`jamflow validate coupling`): V7 packed bed, V8 drag table, V9
//! coarse graining, V14 terminal velocity, V17 minimum fluidisation and the SPEC §3 momentum
//! identity. Every check is reported, failures included.

use jamflow_core::vec3::V3;
use jamflow_core::Check;
use jamflow_dem::neighbor::BoxDims;
use jamflow_dem::packing::{pack, PackingOptions, PackingRegion};
use jamflow_dem::timestep::{self, StepRuleInput};
use jamflow_dem::{ContactModel, DemParams, DemWorld, HookeHistory, Particles, PlaneWall, State};
use jamflow_fluid::config::{
    Bc, Boundaries, Convection, FluidConfig, GridConfig, InletConfig, InletProfile, Numerics,
    Physics,
};
use jamflow_fluid::FluidSolver;

use crate::config::CouplingConfig;
use crate::coupler::{CoupledSystem, CouplingError};
use crate::drag::predict::{
    bed_pressure_gradient, ergun_pressure_gradient, minimum_fluidisation_velocity,
    terminal_velocity,
};
use crate::drag::{syamlal_obrien, Carrier, DragLawName};

pub const WATER: Carrier = Carrier {
    rho: 1000.0,
    nu: 1e-6,
};
pub const RHO_SAND: f64 = 2650.0;

/// A fluid configuration on a box (Δt is set by the coupling).
pub fn fluid_box(
    cells: [usize; 3],
    size: [f64; 3],
    boundaries: Boundaries,
    gravity: V3,
) -> FluidConfig {
    let mut num = Numerics::with_dt(1e-4); // Δt is set by the coupling
    num.convection = Convection::LimitedLinear;
    num.p_tolerance = 1e-9;
    FluidConfig {
        grid: GridConfig {
            cells,
            size,
            origin: [0.0; 3],
        },
        boundaries,
        physics: Physics {
            rho: WATER.rho,
            nu: WATER.nu,
            gravity,
            ..Physics::default()
        },
        numerics: num,
        solid: None,
    }
}

/// A DEM world with the paper's Table 1 contact law; returns it with the largest allowed step
/// (SPEC §1 rule, N_c = 20).
pub fn dem_box(
    particles: Particles,
    bx: BoxDims,
    walls: Vec<PlaneWall>,
    gravity: V3,
) -> (DemWorld<HookeHistory>, f64) {
    let model = HookeHistory::paper_table1();
    let mut masses: Vec<f64> = (0..particles.len())
        .filter(|&i| particles.state[i].is_moving())
        .map(|i| particles.mass[i])
        .collect();
    if masses.is_empty() {
        masses = particles.mass.clone();
    }
    masses.sort_by(f64::total_cmp);
    let inp = StepRuleInput {
        m1: masses[0],
        m2: masses.get(1).copied(),
        has_immobile_or_walls: true,
    };
    let t0 = timestep::hooke_t0(5000.0, &inp);
    let dt_max = timestep::max_dt(t0, 20, model.max_gamma_n(timestep::min_meff(&inp)));
    let dmin = 2.0
        * particles
            .radius
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
    let params = DemParams {
        dt: dt_max,
        skin: 0.1 * dmin,
        gravity,
        bx,
        walls,
        no_immobile_wrap: [false; 3],
        sort_every: 20,
        max_overlap_fraction: 0.1,
        escape_margin: 0.0,
        reflect_lo: [false; 3],
        queued_reentry: [false; 3],
    };
    (DemWorld::new(params, model, particles, 1), dt_max)
}

/// `n` moving sand spheres of diameter `d` placed by the seeded packer in `region`.
pub fn packed_spheres(
    region: &PackingRegion,
    n: usize,
    d: f64,
    seed: u64,
) -> Result<Particles, CouplingError> {
    let pk = pack(
        region,
        &vec![0.5 * d; n],
        &[],
        &PackingOptions {
            seed,
            ..PackingOptions::default()
        },
    )
    .map_err(|e| CouplingError::Setup(format!("packing: {e}")))?;
    let mut p = Particles::default();
    for (i, x) in pk.centres.iter().enumerate() {
        p.push(
            i as u64,
            *x,
            [0.0; 3],
            [0.0; 3],
            0.5 * d,
            RHO_SAND,
            State::Moving,
        );
    }
    Ok(p)
}

/// A closed box [0, size] with a granular wall on each of its six faces.
pub fn closed_box(size: V3) -> (BoxDims, Vec<PlaneWall>) {
    let bx = BoxDims {
        lo: [0.0; 3],
        hi: size,
        periodic: [false; 3],
    };
    let walls = (0..3)
        .flat_map(|a| {
            [
                PlaneWall::axis(a, 0.0, true),
                PlaneWall::axis(a, size[a], false),
            ]
        })
        .collect();
    (bx, walls)
}

fn periodic_bc() -> (Bc, Bc) {
    (Bc::Periodic, Bc::Periodic)
}

fn inlet_uniform(u: f64) -> Bc {
    Bc::Inlet(InletConfig {
        profile: InletProfile::Uniform,
        mean_velocity: Some(u),
        mean_velocity_table: None,
    })
}

/// Least-squares slope of p(x) over the plane averages with x in [x0, x1].
fn pressure_slope(planes: &[[f64; 4]], x0: f64, x1: f64) -> f64 {
    let pts: Vec<(f64, f64)> = planes
        .iter()
        .filter(|r| r[0] >= x0 && r[0] <= x1)
        .map(|r| (r[0], r[1]))
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

/// V7 result.
#[derive(Debug, Clone, Copy)]
pub struct BedResult {
    pub u: f64,
    pub phi_f: f64,
    pub dpdx: f64,
    pub so: f64,
    pub ergun: f64,
    pub max_mismatch: f64,
}

/// V7: a packed bed of held 1 mm spheres on a simple cubic lattice (φ_s = π/6, φ_f = 0.4764, the
/// paper's jammed range) filling x ∈ [6, 46] mm of a 52 × 6 × 6 mm duct, periodic in y and z,
/// uniform inlet of superficial velocity `u` at x = 0, outlet at x = 52 mm. Cells of 1 mm. The
/// pressure gradient is fitted over the bed core x ∈ [21, 31] mm and compared with the drag law
/// and Ergun at the measured core φ_f. (The bed must be long against the smoothing kernel: the
/// source in a cell is a kernel-weighted average of the drag of its neighbours, and within ~4 b of
/// the bed ends those neighbours see a higher φ_f and much less drag.)
pub fn packed_bed(u: f64, steps: usize) -> Result<BedResult, CouplingError> {
    let (nx, ny) = (52usize, 6usize);
    let h = 1e-3;
    let size = [nx as f64 * h, ny as f64 * h, ny as f64 * h];
    let (py0, py1) = periodic_bc();
    let (pz0, pz1) = periodic_bc();
    let fluid_cfg = fluid_box(
        [nx, ny, ny],
        size,
        Boundaries {
            x_min: inlet_uniform(u),
            x_max: Bc::Outlet { pressure: 0.0 },
            y_min: py0,
            y_max: py1,
            z_min: pz0,
            z_max: pz1,
        },
        [0.0; 3],
    );
    let fluid = FluidSolver::new(fluid_cfg)?;
    let mut p = Particles::default();
    let mut id = 0;
    for i in 6..46 {
        for j in 0..ny {
            for k in 0..ny {
                let x = [
                    (i as f64 + 0.5) * h,
                    (j as f64 + 0.5) * h,
                    (k as f64 + 0.5) * h,
                ];
                p.push(id, x, [0.0; 3], [0.0; 3], 0.5e-3, RHO_SAND, State::Held);
                id += 1;
            }
        }
    }
    let bx = BoxDims {
        lo: [0.0; 3],
        hi: size,
        periodic: [false, true, true],
    };
    let walls = vec![
        PlaneWall::axis(0, 0.0, true),
        PlaneWall::axis(0, size[0], false),
    ];
    let (dem, dt_max) = dem_box(p, bx, walls, [0.0; 3]);
    let cfg = CouplingConfig {
        dt_cfd: crate::config::CfdStep::Value(2e-4),
        ..CouplingConfig::default()
    };
    let mut sys = CoupledSystem::new(fluid, dem, cfg, None, dt_max)?;
    let mut mism: f64 = 0.0;
    for _ in 0..steps {
        let s = sys.step()?;
        mism = mism.max(s.momentum_mismatch);
    }
    let planes = sys.fluid.plane_averages();
    let (x0, x1) = (21e-3, 31e-3);
    let dpdx = -pressure_slope(&planes, x0, x1);
    let core: Vec<f64> = planes
        .iter()
        .filter(|r| r[0] >= x0 && r[0] <= x1)
        .map(|r| r[3])
        .collect();
    let phi_f = core.iter().sum::<f64>() / core.len() as f64;
    let law = DragLawName::SyamlalObrien.build();
    let so = bed_pressure_gradient(law.as_ref(), phi_f, u, 1e-3, WATER);
    let ergun = ergun_pressure_gradient(phi_f, u, 1e-3, WATER);
    Ok(BedResult {
        u,
        phi_f,
        dpdx,
        so,
        ergun,
        max_mismatch: mism,
    })
}

/// V14: one sphere settling from rest in water in a closed box (cells of `h`, walls everywhere).
/// Returns (terminal velocity measured as the mean speed over the last quarter of the run, the
/// drag-law prediction at φ_f = 1).
pub fn settling_sphere(
    d: f64,
    law: DragLawName,
    h: f64,
    bandwidth: f64,
    duration: f64,
) -> Result<(f64, f64), CouplingError> {
    let g = 9.81;
    let size = [16e-3, 16e-3, 48e-3];
    let cells = [
        (size[0] / h).round() as usize,
        (size[1] / h).round() as usize,
        (size[2] / h).round() as usize,
    ];
    let fluid = FluidSolver::new(fluid_box(
        cells,
        size,
        Boundaries::default(),
        [0.0, 0.0, -g],
    ))?;
    let mut p = Particles::default();
    p.push(
        0,
        [8e-3 + 0.13 * h, 8e-3 + 0.29 * h, 44e-3],
        [0.0; 3],
        [0.0; 3],
        0.5 * d,
        RHO_SAND,
        State::Moving,
    );
    let (bx, walls) = closed_box(size);
    let (dem, dt_max) = dem_box(p, bx, walls, [0.0, 0.0, -g]);
    let cfg = CouplingConfig {
        drag: law,
        bandwidth: Some(bandwidth),
        velocity_scale: Some(0.3),
        ..CouplingConfig::default()
    };
    let mut sys = CoupledSystem::new(fluid, dem, cfg, None, dt_max)?;
    let steps = (duration / sys.plan.dt_cfd).round() as usize;
    let mut vs = Vec::new();
    for s in 0..steps {
        sys.step()?;
        if s >= steps * 3 / 4 {
            vs.push(-sys.dem.state.p.v[0][2]);
        }
    }
    let v = vs.iter().sum::<f64>() / vs.len() as f64;
    let pred = terminal_velocity(law.build().as_ref(), d, RHO_SAND, g, WATER, 1.0);
    Ok((v, pred))
}

/// The settling system of the momentum-identity run: `n` spheres (1 mm) poured (seeded packing)
/// into the upper three quarters of a closed 8 × 8 × 16 mm box of water, gravity on.
pub fn settling_system(
    n: usize,
    threads: usize,
) -> Result<CoupledSystem<HookeHistory>, CouplingError> {
    let g = 9.81;
    let size = [8e-3, 8e-3, 16e-3];
    let fluid = FluidSolver::new(fluid_box(
        [8, 8, 16],
        size,
        Boundaries::default(),
        [0.0, 0.0, -g],
    ))?;
    let d = 1e-3;
    let region = PackingRegion::new([0.0, 0.0, 4e-3], [8e-3, 8e-3, 16e-3], [false; 3]);
    let p = packed_spheres(&region, n, d, 7)?;
    let (bx, walls) = closed_box(size);
    let (dem, dt_max) = dem_box(p, bx, walls, [0.0, 0.0, -g]);
    let dem = DemWorld::from_state(dem.params.clone(), dem.model, dem.state, threads);
    let cfg = CouplingConfig {
        velocity_scale: Some(0.3),
        ..CouplingConfig::default()
    };
    CoupledSystem::new(fluid, dem, cfg, None, dt_max)
}

/// Momentum identity run (see [`settling_system`]). Returns (largest mismatch, coupling steps,
/// largest Σ|drag| seen, contacts at the end).
pub fn momentum_run(n: usize, duration: f64) -> Result<(f64, usize, f64, u64), CouplingError> {
    let mut sys = settling_system(n, 1)?;
    let steps = (duration / sys.plan.dt_cfd).round() as usize;
    let mut worst: f64 = 0.0;
    let mut fmax: f64 = 0.0;
    for _ in 0..steps {
        let s = sys.step()?;
        worst = worst.max(s.momentum_mismatch);
        fmax = fmax.max(jamflow_core::vec3::norm(s.drag_on_fluid));
    }
    Ok((
        worst,
        steps,
        fmax,
        sys.dem.state.last.pair_contacts + sys.dem.state.last.wall_contacts,
    ))
}

fn guard<F: FnOnce() -> Result<Vec<Check>, CouplingError>>(id: &str, f: F) -> Vec<Check> {
    match f() {
        Ok(v) => v,
        Err(e) => vec![Check::failed(id, "run", e.to_string())],
    }
}

/// V8: the Syamlal–O'Brien table of the targets file (V_r and C_d to 1e-4 relative).
pub fn v8_checks() -> Vec<Check> {
    let mut worst_vr: f64 = 0.0;
    let mut worst_cd: f64 = 0.0;
    for (phi, re, vr, cd) in syamlal_obrien::V8_TABLE {
        let (v, c) = syamlal_obrien::vr_cd(phi, re);
        worst_vr = worst_vr.max((v / vr - 1.0).abs());
        // the table's C_d values carry 4–5 significant digits
        worst_cd = worst_cd.max((c / cd - 1.0).abs());
    }
    let (va, _) = syamlal_obrien::vr_cd(0.5, 1e-6);
    let (vb, _) = syamlal_obrien::vr_cd(0.5, 1e6);
    vec![
        Check::at_most(
            "V8-so-vr",
            "worst relative error of V_r over the V8 table",
            worst_vr,
            1e-4,
        ),
        Check::at_most(
            "V8-so-cd",
            "worst relative error of C_d over the V8 table",
            worst_cd,
            1e-4,
        ),
        Check::numeric(
            "V8-so-low-re-limit",
            "V_r(φ_f = 0.5, Re = 1e-6) = A = 0.5^4.14",
            0.5f64.powf(4.14),
            va,
            1e-4 * 0.5f64.powf(4.14),
        ),
        Check::numeric(
            "V8-so-high-re-limit",
            "V_r(φ_f = 0.5, Re = 1e6) → B = 0.8·0.5^1.28",
            0.32943,
            vb,
            2e-3 * 0.32943,
        )
        .with_note("V_r approaches B as Re → ∞; at Re = 1e6 it is within 0.2 %"),
    ]
}

/// V7 checks at U = 0.1, 0.2, 0.3 m/s.
pub fn v7_checks(quick: bool) -> Vec<Check> {
    let steps = if quick { 60 } else { 150 };
    let mut out = Vec::new();
    for u in [0.1, 0.2, 0.3] {
        let tag = format!("{:.1}", u);
        out.extend(guard(&format!("V7-so-u{tag}"), || {
            let r = packed_bed(u, steps)?;
            let e_so = r.dpdx / r.so - 1.0;
            let e_er = r.dpdx / r.ergun - 1.0;
            Ok(vec![
                Check::at_most(
                    &format!("V7-so-u{tag}"),
                    "|dp/dx / Syamlal–O'Brien − 1| (packed bed, held spheres)",
                    e_so.abs(),
                    0.01,
                )
                .with_note(format!(
                    "U = {u} m/s, φ_f = {:.4}, −dp/dx = {:.0} Pa/m, SO {:.0} Pa/m, Ergun {:.0} Pa/m",
                    r.phi_f, r.dpdx, r.so, r.ergun
                )),
                Check::at_most(
                    &format!("V7-ergun-u{tag}"),
                    "|dp/dx / Ergun − 1|",
                    e_er.abs(),
                    0.03,
                )
                .with_note(format!(
                    "deviation {:+.2} % (paper: 2.73 / 2.47 / 0.54 % at 0.1 / 0.2 / 0.3 m/s)",
                    100.0 * e_er
                )),
            ])
        }));
    }
    out
}

/// V14 checks. The pass/fail check uses b = 3 d (SediFoam's tutorials use 2–3 d): the sphere
/// counts its own volume in the smoothed φ_s at its host cell, so the Syamlal–O'Brien law sees a
/// hindered φ_f = 1 − V_p/(π^{3/2} b³) ≈ 0.988 at b = 2 d (0.996 at 3 d); the b = 2 d result is
/// reported in the note.
pub fn v14_checks(quick: bool) -> Vec<Check> {
    let dur = if quick { 0.15 } else { 0.25 };
    let mut out = Vec::new();
    out.extend(guard("V14-so-1mm", || {
        let (v, pred) = settling_sphere(1e-3, DragLawName::SyamlalObrien, 1e-3, 3e-3, dur)?;
        let (v2, _) = settling_sphere(1e-3, DragLawName::SyamlalObrien, 1e-3, 2e-3, dur)?;
        Ok(vec![Check::numeric(
            "V14-so-1mm",
            "terminal velocity (m/s), d = 1 mm, ρ_s = 2650, Syamlal–O'Brien, cells 1 mm, b = 3 d",
            0.1423,
            v,
            0.03 * 0.1423,
        )
        .with_note(format!(
            "drag-law prediction at φ_f = 1: {pred:.4} m/s; measured {:+.2} % at b = 3 d; at the \
             default b = 2 d: {v2:.4} m/s ({:+.2} %, self-hindrance: the sphere's own smoothed \
             φ_s ≈ 0.012 at its host cell)",
            100.0 * (v / 0.1423 - 1.0),
            100.0 * (v2 / 0.1423 - 1.0)
        ))])
    }));
    out.extend(guard("V14-sn-1mm", || {
        let (v, pred) = settling_sphere(1e-3, DragLawName::SchillerNaumann, 1e-3, 2e-3, dur)?;
        Ok(vec![Check::numeric(
            "V14-sn-1mm",
            "terminal velocity (m/s), d = 1 mm, Schiller–Naumann, cells 1 mm, b = 2 d",
            0.1551,
            v,
            0.03 * 0.1551,
        )
        .with_note(format!("drag-law prediction {pred:.4} m/s"))])
    }));
    out
}

/// Momentum identity check.
pub fn momentum_checks(quick: bool) -> Vec<Check> {
    let (n, dur) = if quick { (60, 0.05) } else { (150, 0.15) };
    guard("momentum-identity", || {
        let (worst, steps, fmax, contacts) = momentum_run(n, dur)?;
        Ok(vec![Check::at_most(
            "momentum-identity",
            "largest |I_fluid + I_particles| / |I| over all coupling steps",
            worst,
            1e-10,
        )
        .with_note(format!(
            "{n} spheres of 1 mm falling and settling in water, {steps} coupling steps, largest \
             total drag {fmax:.3e} N, {contacts} contacts at the end"
        ))])
    })
}

/// The whole suite.
pub fn checks(quick: bool) -> Vec<Check> {
    let mut out = v8_checks();
    out.extend(crate::coarse::v9_checks());
    out.extend(v7_checks(quick));
    out.extend(v14_checks(quick));
    out.extend(crate::fluidise::v17_checks(quick));
    out.extend(momentum_checks(quick));
    out
}

/// Prediction helpers re-exported for the docs and tests.
pub fn so_umf(phi_f: f64, d: f64) -> f64 {
    minimum_fluidisation_velocity(
        DragLawName::SyamlalObrien.build().as_ref(),
        phi_f,
        d,
        RHO_SAND,
        9.81,
        WATER,
    )
}
