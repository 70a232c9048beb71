//! One orifice jamming trial end to end (SPEC §4): geometry, developed single-phase flow, the
//! coupled run with the outlet counter and the jam detector every coupling step, profiles and ΔP
//! every sample, frames, and at the end the jammed-state measurements (packed column against the
//! drag law and Ergun, arch fit, contact stress, reactions, force network) and the PNG figures.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use jamflow_core::atomic_write;
use jamflow_core::vec3::V3;
use jamflow_coupling::coupler::velocity_estimate;
use jamflow_coupling::drag::predict::bed_pressure_gradient;
use jamflow_coupling::drag::Carrier;
use jamflow_coupling::{CoupledSystem, CouplingConfig};
use jamflow_dem::{ContactModel, DemWorld, Potential, State};
use jamflow_fluid::config::{
    Bc, Boundaries, Convection, FluidConfig, GridConfig, InletConfig, InletProfile, Numerics,
    Physics,
};
use jamflow_fluid::output::VtkSeries;
use jamflow_fluid::FluidSolver;
use jamflow_geom::lining::{LiningPlacement, OrificeLining};
use jamflow_geom::{OrificePipe, PipeShape, Solid};
use jamflow_io::case::{
    Boundary, Case, ContactSection, DomainSection, ParticleGroup, RegionSection, Source, StateName,
};
use jamflow_io::trial::{
    InletProfileName, LiningPlacementName, PackingEndsName, PipeShapeName, ReentryName, StopRule,
};
use jamflow_io::vtk::{self, Array, PvdSeries};
use jamflow_io::TrialCase;
use jamflow_study::arch::{find_arch, ArchConfig};
use jamflow_study::column::{
    compare_column, find_packed_column, ColumnConfig, FluidProperties, PackedColumn, PlaneProfile,
};
use jamflow_study::crossings::OutletCounter;
use jamflow_study::jam::{JamCriterion, JamDetector, JamSample, MovingParticle, TrialState};
use jamflow_study::stress::{
    axial_force_profile, contact_stress_profile, reactions, Contact, ContactKind, StressConfig,
};
use serde::Serialize;

use crate::coupled::write_coupled_frames;
use crate::run::{RunOptions, RunOutcome, StepSchedule};
use crate::setup::{build, AnyModel};

/// The lining of a trial.
pub fn lining_of(t: &jamflow_io::trial::TrialSection) -> OrificeLining {
    OrificeLining {
        duct: [t.duct_length, t.duct_width, t.duct_width],
        pipe_diameter: t.pipe_diameter,
        pipe_length: t.pipe_length,
        sphere_diameter: t.lining_diameter,
        placement: match t.lining_placement {
            LiningPlacementName::ClearAperture => LiningPlacement::ClearAperture,
            LiningPlacementName::CentresOnDiameter => LiningPlacement::CentresOnDiameter,
        },
    }
}

/// The particle/fluid case a trial stands for: x periodic over duct + pipe, flat walls at y, z,
/// the fixed lining as a `list` group, the duct packed to φ0 moving at U_b, the fluid grid with
/// the embedded pipe.
pub fn trial_to_case(tc: &TrialCase) -> Result<Case> {
    let t = &tc.trial;
    let d = t.diameter();
    let lx = t.duct_length + t.pipe_length;
    let w = t.duct_width;
    let lining = lining_of(t);
    lining
        .validate()
        .map_err(|e| anyhow::anyhow!("[trial]: lining: {e}"))?;
    let centres = lining.centres();
    let seed = t.seed.unwrap_or(tc.run.seed);
    let mut run = tc.run.clone();
    run.seed = seed;
    if run.duration <= 0.0 {
        run.duration = t.t_obs() + t.jam.quiet_window * t.t_journey();
    }
    let fixed = ParticleGroup {
        source: Source::List,
        state: StateName::Fixed,
        density: Some(t.rho_s),
        diameter: Some(t.lining_diameter),
        diameters: None,
        phi: None,
        region: None,
        positions: Some(centres),
        velocity: None,
        velocity_rms: 0.0,
        file: None,
        fixed_types: Vec::new(),
    };
    let moving = ParticleGroup {
        source: Source::Pack,
        state: StateName::Moving,
        density: Some(t.rho_s),
        diameter: Some(d),
        diameters: None,
        phi: Some(t.phi0),
        region: Some(RegionSection {
            lo: [0.0; 3],
            hi: [t.duct_length, w, w],
            periodic: match t.packing_ends {
                PackingEndsName::Walls => None,
                PackingEndsName::Periodic => Some([true, false, false]),
            },
        }),
        positions: None,
        velocity: Some([t.ub, 0.0, 0.0]),
        velocity_rms: 0.0,
        file: None,
        fixed_types: Vec::new(),
    };
    let mut num = Numerics::with_dt(1e-4);
    num.convection = Convection::LimitedLinear;
    num.momentum_predictor = t.momentum_predictor;
    let fluid = FluidConfig {
        grid: GridConfig {
            cells: t.cells,
            size: [lx, w, w],
            origin: [0.0; 3],
        },
        boundaries: Boundaries {
            x_min: Bc::Inlet(InletConfig {
                profile: match t.inlet_profile {
                    InletProfileName::SquareDuctExact => InletProfile::SquareDuctExact,
                    InletProfileName::ParabolaProduct => InletProfile::ParabolaProduct,
                    InletProfileName::Uniform => InletProfile::Uniform,
                },
                mean_velocity: Some(t.ub),
                mean_velocity_table: None,
            }),
            x_max: Bc::Outlet { pressure: 0.0 },
            ..Boundaries::default()
        },
        physics: Physics {
            rho: t.rho_f,
            nu: t.nu,
            ..Physics::default()
        },
        numerics: num,
        solid: Some(Solid::OrificePipe(OrificePipe {
            duct_length: t.duct_length,
            duct_width: w,
            pipe_diameter: t.pipe_diameter,
            pipe_end: lx,
            pipe_shape: match t.pipe_shape {
                PipeShapeName::Circle => PipeShape::Circle,
                PipeShapeName::Square => PipeShape::Square,
            },
        })),
    };
    Ok(Case {
        run,
        domain: DomainSection {
            lo: [0.0; 3],
            hi: [lx, w, w],
            boundary: [Boundary::Periodic, Boundary::Wall, Boundary::Wall],
            gravity: [0.0; 3],
        },
        contact: ContactSection {
            // the trial's default skin is set by the moving grains, not the small lining spheres
            skin: tc
                .contact
                .skin
                .or(Some(jamflow_coupling::orifice::ORIFICE_SKIN_OVER_D * d)),
            ..tc.contact.clone()
        },
        walls: Vec::new(),
        particles: vec![fixed, moving],
        output: tc.output.clone(),
        fluid: Some(fluid),
        coupling: Some(tc.coupling.clone().unwrap_or_default()),
    })
}

/// One row of the trial time series (`timeseries.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct TrialRow {
    pub time: f64,
    pub t_star: f64,
    pub discharged: i64,
    pub particles_in_duct: usize,
    pub particles_in_pipe: usize,
    /// Plane-averaged p at the inlet minus at the orifice plane (Pa).
    pub dp_duct: f64,
    /// ΔP over the packed column (Pa), 0 without a column.
    pub dp_column: f64,
    pub column_length: f64,
    pub column_phi_f: f64,
    pub kinetic_energy: f64,
    pub contacts: u64,
    pub max_overlap_over_d: f64,
    pub momentum_mismatch: f64,
    pub max_phi_s: f64,
    pub capped_cells: u64,
    pub max_particle_re: f64,
    pub courant: f64,
    pub dem_seconds: f64,
    pub cfd_seconds: f64,
    pub coupling_seconds: f64,
}

/// Plane profiles (x, p, u_x, φ_f) of the fluid.
fn profiles(sys_fluid: &FluidSolver) -> Vec<[f64; 4]> {
    sys_fluid.plane_averages()
}

fn interp(planes: &[[f64; 4]], x: f64, col: usize) -> f64 {
    if x <= planes[0][0] {
        return planes[0][col];
    }
    for w in planes.windows(2) {
        if x <= w[1][0] {
            let s = (x - w[0][0]) / (w[1][0] - w[0][0]);
            return w[0][col] + s * (w[1][col] - w[0][col]);
        }
    }
    planes[planes.len() - 1][col]
}

/// Contacts of the DEM as plain data for the analysis (i always the moving particle; wrapped
/// positions: the analysis takes minimum images through the periodic x boundary).
pub fn contacts_of<M: ContactModel>(w: &DemWorld<M>) -> Vec<Contact> {
    let p = &w.state.p;
    let mut out = Vec::new();
    w.for_each_contact(|i, j, f, _n| {
        let mi = p.state[i].is_moving();
        match j {
            None => {
                if mi {
                    out.push(Contact {
                        xi: p.x[i],
                        xj: None,
                        ri: p.radius[i],
                        rj: 0.0,
                        force_on_i: f,
                        kind: ContactKind::MovingWall,
                    });
                }
            }
            Some(j) => {
                let mj = p.state[j].is_moving();
                if !(mi || mj) {
                    return;
                }
                let kind = if mi && mj {
                    ContactKind::MovingMoving
                } else {
                    ContactKind::MovingFixed
                };
                let (a, b, fa) = if mi {
                    (i, j, f)
                } else {
                    (j, i, [-f[0], -f[1], -f[2]])
                };
                out.push(Contact {
                    xi: p.x[a],
                    xj: Some(p.x[b]),
                    ri: p.radius[a],
                    rj: p.radius[b],
                    force_on_i: fa,
                    kind,
                });
            }
        }
    });
    out
}

/// Run one trial.
pub fn run_trial(
    tc: &TrialCase,
    case_file: &Path,
    case_text: &str,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    if opts.restart.is_some() {
        anyhow::bail!("--restart: checkpoints of trials are not supported yet");
    }
    let case = trial_to_case(tc)?;
    let file = case_file.display().to_string();
    let dir = case_file.parent().unwrap_or(Path::new("."));
    let built = build(&case, &file, dir)?;
    match built.model {
        AnyModel::Hooke(m) => run_generic(tc, &case, case_file, case_text, built, m, opts),
        AnyModel::Hertz(m) => run_generic(tc, &case, case_file, case_text, built, m, opts),
    }
}

#[allow(clippy::too_many_arguments)]
fn run_generic<M: ContactModel + Potential + Copy>(
    tc: &TrialCase,
    case: &Case,
    case_file: &Path,
    case_text: &str,
    built: crate::setup::Built,
    model: M,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    let t = &tc.trial;
    let d = t.diameter();
    let out = opts.out.clone().unwrap_or_else(|| tc.output_dir());
    std::fs::create_dir_all(out.join("frames"))
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let threads = crate::run::resolve_threads(opts.threads.unwrap_or(case.run.threads));
    let wall0 = Instant::now();

    // single-phase developed flow first
    let mut fcfg = case.fluid.clone().expect("trial has a fluid");
    fcfg.numerics.dt = 1e-4;
    let mut fluid = FluidSolver::new(fcfg).map_err(|e| anyhow::anyhow!("[trial] fluid: {e}"))?;
    jamflow_fluid::cases::extrude_inlet(&mut fluid, t.duct_length);
    let ccfg: CouplingConfig = case.coupling.clone().unwrap_or_default();
    let u_est = velocity_estimate(&fluid, t.ub);
    let g = *fluid.grid();
    let dt_dev = (0..3)
        .map(|a| ccfg.courant_target * g.h[a] / u_est[a].max(1e-12))
        .fold(f64::INFINITY, f64::min);
    fluid.set_dt(dt_dev);
    let n_dev = (t.develop_time / dt_dev).ceil() as usize;
    for _ in 0..n_dev {
        fluid
            .step()
            .map_err(|e| anyhow::anyhow!("single-phase development: {e}"))?;
    }
    let t_offset = fluid.time();
    let dp_single = {
        let pl = fluid.plane_averages();
        interp(&pl, 0.5 * g.h[0], 1) - interp(&pl, t.duct_length - 0.5 * g.h[0], 1)
    };

    // SPEC §4 [D]: grains may not leave the duct backwards through the inlet (the periodic image
    // of the inlet plane is the pipe outlet; see `DemParams::reflect_lo`)
    let params = jamflow_dem::DemParams {
        reflect_lo: [true, false, false],
        queued_reentry: [t.reentry == ReentryName::Queued, false, false],
        ..built.params.clone()
    };
    let dem = DemWorld::new(params, model, built.particles.clone(), threads);
    let mut sys = CoupledSystem::new(fluid, dem, ccfg, case.run.dt.value(), built.dt_max)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let plan = sys.plan;
    let tj = t.t_journey();
    let t_obs = t.t_obs();
    let quiet = t.jam.quiet_window * tj;
    if !opts.quiet {
        eprintln!(
        "trial {}: d = {:.3e} m (R = {:.3}), phi0 = {}, U_b = {} m/s, T_journey = {:.4} s, T_obs = {:.4} s; {} moving + {} fixed particles; dt_cfd = {:.4e} s = {} x dt_dem {:.4e} s",
        case.run.name,
        d,
        t.pipe_diameter / d,
        t.phi0,
        t.ub,
        tj,
        t_obs,
        sys.dem.state.p.n_moving(),
        sys.dem.state.p.len() - sys.dem.state.p.n_moving(),
        plan.dt_cfd,
        plan.substeps,
        plan.dt_dem
    );
    }
    let lx = t.duct_length + t.pipe_length;
    let a_duct = t.duct_width * t.duct_width;
    let a_pipe = std::f64::consts::PI * 0.25 * t.pipe_diameter * t.pipe_diameter;
    let pipe_mean_speed = t.ub * a_duct / a_pipe;
    let mut counter = OutletCounter::new(lx, lx);
    let mut jam = JamDetector::with_times(
        JamCriterion {
            quiet_window: quiet,
            dome_min_particles: t.jam.dome_min_particles,
            dome_band: t.jam.dome_band,
            slow_fraction: t.jam.slow_fraction,
            require_persistent_arrest: true,
        },
        tj,
        t_obs,
        0.0,
    );
    let sample_every = (t.sample_interval.unwrap_or(tj / 200.0) / plan.dt_cfd)
        .round()
        .max(1.0) as u64;
    let schedule = StepSchedule::new(case.run.duration, plan.dt_cfd, opts.stop_at);
    let frame_every = schedule.every(case.output.frame_interval, u64::MAX);
    let stop_steps = schedule.stop;

    let pb = crate::run::progress_bar(
        opts.quiet,
        stop_steps,
        "{spinner} [{elapsed_precise}] {bar:30} {msg}  ETA {eta}",
    );
    let mut pframes = PvdSeries::default();
    let mut fframes = VtkSeries::new(out.join("frames"), "fluid");
    let mut rows: Vec<TrialRow> = Vec::new();
    let mut profile_rows: Vec<(f64, Vec<[f64; 4]>)> = Vec::new();
    let mut failure: Option<String> = None;
    let mut jam_time_confirmed: Option<f64> = None;
    let mut stop_reason = "observation time";
    // V20 probe: moving particles within d/2 of x = 45 mm (solid vs host-cell fluid velocity);
    // duct-mean particle velocity (V21); moving particles found inside the lining (must be 0)
    let x_probe = t.duct_length - 5e-3;
    let (mut probe_up, mut probe_uf, mut probe_seen, mut probe_n) = (0.0, 0.0, 0.0, 0u64);
    let (mut duct_u, mut duct_n) = (0.0, 0u64);
    let mut inside_lining_max = 0usize;
    let ring_r = lining_of(t).ring_radius();
    let axis = 0.5 * t.duct_width;
    // parked grains (queued re-entry) keep their unwrapped x, so a crossing counts once
    let ids_x = |sys: &CoupledSystem<M>| -> Vec<(u64, f64)> {
        let p = &sys.dem.state.p;
        (0..p.len())
            .filter(|&i| p.state[i].is_mobile())
            .map(|i| (p.id[i], sys.dem.unwrapped(i)[0]))
            .collect()
    };
    counter.observe(0.0, ids_x(&sys));
    let write_frames = |sys: &CoupledSystem<M>, pf: &mut PvdSeries, ff: &mut VtkSeries| {
        write_coupled_frames(sys, &out, pf, ff)
    };
    write_frames(&sys, &mut pframes, &mut fframes)?;

    while sys.step < stop_steps {
        if let Err(e) = sys.step() {
            failure = Some(e.to_string());
            break;
        }
        let time = sys.time() - t_offset;
        counter.observe(time, ids_x(&sys));
        // jam test (SPEC §4)
        let p = &sys.dem.state.p;
        let moving: Vec<MovingParticle> = (0..p.len())
            .filter(|&i| p.state[i] == State::Moving)
            .map(|i| {
                let v = p.v[i];
                MovingParticle {
                    x: p.x[i][0],
                    speed: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                }
            })
            .collect();
        let state = jam.observe(&JamSample {
            t: time,
            last_crossing: counter.last_crossing_time(),
            particles: &moving,
            x_orifice: t.duct_length,
            x_pipe_end: lx,
            d,
            pipe_mean_speed,
        });
        if state == TrialState::Jammed && jam_time_confirmed.is_none() {
            jam_time_confirmed = Some(time);
        }
        let s = sys.step;
        if s % sample_every == 0 {
            let p = &sys.dem.state.p;
            let mut inside = 0usize;
            for i in 0..p.len() {
                if p.state[i] != State::Moving {
                    continue;
                }
                let x = p.x[i];
                let rr = ((x[1] - axis).powi(2) + (x[2] - axis).powi(2)).sqrt();
                if x[0] > t.duct_length + 0.5 * t.lining_diameter && rr > ring_r {
                    inside += 1;
                }
                if x[0] < t.duct_length {
                    duct_u += p.v[i][0];
                    duct_n += 1;
                }
                if (x[0] - x_probe).abs() < 0.5 * d {
                    if let Some(c) = sys.cg.host_cell(x) {
                        probe_up += p.v[i][0];
                        probe_uf += sys.fluid.cell_velocity(c)[0];
                        probe_seen += sys.fluid_velocity_seen()[0][c];
                        probe_n += 1;
                    }
                }
            }
            inside_lining_max = inside_lining_max.max(inside);
            let pl = profiles(&sys.fluid);
            let dp_duct =
                interp(&pl, 0.5 * g.h[0], 1) - interp(&pl, t.duct_length - 0.5 * g.h[0], 1);
            let col = column_of(&pl, t.duct_length);
            let (in_duct, in_pipe) = moving.iter().fold((0, 0), |(a, b), m| {
                if m.x < t.duct_length {
                    (a + 1, b)
                } else {
                    (a, b + 1)
                }
            });
            let e = sys.dem.energies();
            let l = &sys.last;
            rows.push(TrialRow {
                time,
                t_star: time / tj,
                discharged: counter.net_count(),
                particles_in_duct: in_duct,
                particles_in_pipe: in_pipe,
                dp_duct,
                dp_column: col.as_ref().map_or(0.0, |c| c.delta_p),
                column_length: col.as_ref().map_or(0.0, |c| c.length),
                column_phi_f: col.as_ref().map_or(0.0, |c| c.mean_phi_f),
                kinetic_energy: e.kinetic,
                contacts: sys.dem.state.last.pair_contacts,
                max_overlap_over_d: sys.dem.state.last.max_overlap_ratio,
                momentum_mismatch: l.momentum_mismatch,
                max_phi_s: l.max_phi_s,
                capped_cells: l.capped_cells,
                max_particle_re: l.max_particle_re,
                courant: l.courant,
                dem_seconds: sys.split.dem_s,
                cfd_seconds: sys.split.cfd_s,
                coupling_seconds: sys.split.coupling_s,
            });
            profile_rows.push((time, pl));
            pb.set_position(s);
            pb.set_message(format!(
                "t* = {:.3}  discharged {}  {}",
                time / tj,
                counter.net_count(),
                if state == TrialState::Jammed {
                    "JAMMED"
                } else {
                    ""
                }
            ));
        }
        if s % frame_every == 0 {
            write_frames(&sys, &mut pframes, &mut fframes)?;
        }
        if s % (sample_every * 50) == 0 {
            write_csv(&out.join("timeseries.csv"), &rows)?;
        }
        // stop rules
        match (t.stop, jam_time_confirmed) {
            (StopRule::AtJam, Some(_)) => {
                stop_reason = "jam confirmed";
                break;
            }
            (StopRule::AfterJam, Some(tc)) if time >= tc + t.after_jam * tj => {
                stop_reason = "set time after the jam";
                break;
            }
            _ => {}
        }
        if t.stop != StopRule::AfterJam || jam_time_confirmed.is_none() {
            // past T_obs a run continues at most one quiet window to confirm a jam
            if time >= t_obs && state != TrialState::Flowing {
                stop_reason = if state == TrialState::Jammed {
                    "observation time (jammed)"
                } else {
                    "observation time (censored)"
                };
                break;
            }
        }
    }
    pb.finish_and_clear();
    if failure.is_some() {
        stop_reason = "failed";
    }
    let time_end = sys.time() - t_offset;
    let _ = write_frames(&sys, &mut pframes, &mut fframes);
    write_csv(&out.join("timeseries.csv"), &rows)?;

    // ---- jammed-state / end-of-trial measurements ----
    let outcome = jam.outcome();
    let pl = profiles(&sys.fluid);
    let carrier = Carrier {
        rho: t.rho_f,
        nu: t.nu,
    };
    let law = sys.drag_law();
    let col = column_of(&pl, t.duct_length);
    let col_cmp = col.as_ref().map(|c| {
        compare_column(
            c,
            t.ub,
            d,
            &FluidProperties {
                rho: t.rho_f,
                mu: t.rho_f * t.nu,
            },
            |phi_f, u| bed_pressure_gradient(law, phi_f, u, d, carrier),
        )
    });
    // The same column against the drag law and Ergun integrated over its measured φ_f(x): the
    // pressure difference between the first and last cell layers inside the column against the
    // trapezoidal integral of the laws' −dp/dx at each layer's φ_f (comparing with the law at the
    // column-mean φ_f instead adds the convexity (Jensen) bias of the smoothed column ends). The
    // bed laws are one-dimensional: within half a duct width of the orifice the flow converges
    // into the pipe and the local superficial velocity is not U_b, so the comparison stops there
    // (`column_vs_predictions_profile`); the same comparison up to the last duct layer is
    // `column_vs_predictions_profile_full` (it never crosses the contraction's pressure jump).
    let col_profile_to = |x_hi: f64| {
        col.as_ref().and_then(|c| {
            let inside: Vec<&[f64; 4]> = pl
                .iter()
                .filter(|r| r[0] >= c.x_start && r[0] <= c.x_end.min(x_hi))
                .collect();
            if inside.len() < 3 {
                return None;
            }
            let fluid = FluidProperties {
                rho: t.rho_f,
                mu: t.rho_f * t.nu,
            };
            let (mut so, mut er) = (0.0, 0.0);
            for w in inside.windows(2) {
                let h = w[1][0] - w[0][0];
                let g_so = |r: &[f64; 4]| bed_pressure_gradient(law, r[3], t.ub, d, carrier);
                let g_er =
                    |r: &[f64; 4]| jamflow_study::column::ergun_gradient(r[3], t.ub, d, &fluid);
                so += 0.5 * h * (g_so(w[0]) + g_so(w[1]));
                er += 0.5 * h * (g_er(w[0]) + g_er(w[1]));
            }
            let (a, b) = (inside[0], inside[inside.len() - 1]);
            let dp = a[1] - b[1];
            Some(serde_json::json!({
                "x_first_m": a[0], "x_last_m": b[0], "length_m": b[0] - a[0],
                "dp_measured_pa": dp,
                "dp_syamlal_obrien_pa": so, "dp_ergun_pa": er,
                "syamlal_obrien_deviation_pct": 100.0 * (dp - so) / so,
                "ergun_deviation_pct": 100.0 * (dp - er) / er,
            }))
        })
    };
    let col_profile = col_profile_to(t.duct_length - 0.5 * t.duct_width);
    let col_profile_full = col_profile_to(t.duct_length);
    let p = &sys.dem.state.p;
    let moving_x: Vec<V3> = (0..p.len())
        .filter(|&i| p.state[i] == State::Moving)
        .map(|i| p.x[i])
        .collect();
    // The arch (SPEC §4): moving particles in the mid slab z ∈ (3.55, 3.65) mm. A slab 0.1 mm thick
    // holds a particle centre in only ~1 of 10 d × d cells of the front layer, so a particle counts
    // when its sphere cuts the slab (|z − 3.6 mm| < 0.05 mm + r), and the front is searched across
    // the aperture ± d within 4 d upstream of the orifice plane.
    let zc = 0.5 * t.duct_width;
    let mut acfg = ArchConfig::spec(d);
    acfg.x_orifice = t.duct_length;
    acfg.z_min = zc - 0.05e-3 - 0.5 * d;
    acfg.z_max = zc + 0.05e-3 + 0.5 * d;
    acfg.y_min = (zc - 0.5 * t.pipe_diameter - d).max(0.0);
    acfg.y_max = (zc + 0.5 * t.pipe_diameter + d).min(t.duct_width);
    acfg.bin_width = 0.5 * d;
    acfg.max_depth = Some(4.0 * d);
    let arch = find_arch(&moving_x, &acfg);
    let contacts = contacts_of(&sys.dem);
    let stations: Vec<f64> = (0..=((lx / (0.5 * d)) as usize))
        .map(|k| k as f64 * 0.5 * d)
        .filter(|&x| x <= lx)
        .collect();
    let scfg = StressConfig {
        a_duct,
        w: d,
        period_x: Some(lx),
        include_fixed: true,
    };
    let sigma: Vec<(f64, f64)> = contact_stress_profile(&contacts, &stations, &scfg)
        .iter()
        .map(|s| (s.x, s.sigma_xx))
        .collect();
    let axial: Vec<(f64, f64)> = axial_force_profile(&contacts, &stations, &scfg)
        .iter()
        .map(|s| (s.x, s.force))
        .collect();
    let axial_orifice = axial_force_profile(&contacts, &[t.duct_length], &scfg)[0].force;
    let reac = reactions(&contacts);
    let fluid_force: V3 =
        (0..p.len())
            .filter(|&i| p.state[i] == State::Moving)
            .fold([0.0; 3], |a, i| {
                [
                    a[0] + p.f_ext[i][0],
                    a[1] + p.f_ext[i][1],
                    a[2] + p.f_ext[i][2],
                ]
            });
    write_force_network(&out.join("force_network.vtp"), &contacts)?;
    write_profile_csv(&out.join("profiles.csv"), &profile_rows)?;
    write_pairs_csv(
        &out.join("contact_stress.csv"),
        "x_m,sigma_con_xx_pa,axial_contact_force_n",
        &sigma,
        &axial,
    )?;
    let crossing_times = counter.crossing_times();
    write_crossings(&out.join("crossings.csv"), &crossing_times)?;
    // figures
    let figs = crate::trial_plots::write_trial_figures(&out, &rows, &pl, &arch);
    let flow = counter.flow_rate(None, outcome.t_jam);
    let elapsed = wall0.elapsed().as_secs_f64();
    let split = sys.split;
    let n_moving = p.n_moving();
    let summary = serde_json::json!({
        "status": if failure.is_some() { "failed" } else { "completed" },
        "error": failure,
        "stop_reason": stop_reason,
        "case": case.run.name,
        "case_file": case_file.display().to_string(),
        "case_hash": crate::run::case_hash(case_text),
        "jamflow_version": crate::VERSION,
        "trial": {
            "ub_m_s": t.ub, "d_m": d, "r_ratio": t.pipe_diameter / d, "phi0": t.phi0,
            "rho_s_kg_m3": t.rho_s, "rho_f_kg_m3": t.rho_f, "nu_m2_s": t.nu,
            "t_journey_s": tj, "t_obs_s": t_obs, "quiet_window_s": quiet,
            "seed": t.seed.unwrap_or(tc.run.seed),
            "lining_placement": t.lining_placement, "pipe_shape": t.pipe_shape,
            "momentum_predictor": t.momentum_predictor,
        },
        "moving_particles": n_moving,
        "fixed_particles": p.len() - n_moving,
        "particle_count_conserved": n_moving == built.particles.n_moving(),
        "particles_inside_lining_max": inside_lining_max,
        "probe_x_m": x_probe,
        "probe_samples": probe_n,
        "probe_mean_particle_u_m_s": if probe_n > 0 { probe_up / probe_n as f64 } else { f64::NAN },
        "probe_mean_fluid_u_m_s": if probe_n > 0 { probe_uf / probe_n as f64 } else { f64::NAN },
        "probe_mean_fluid_u_seen_m_s": if probe_n > 0 { probe_seen / probe_n as f64 } else { f64::NAN },
        "duct_mean_particle_u_m_s": if duct_n > 0 { duct_u / duct_n as f64 } else { f64::NAN },
        "time_s": time_end,
        "t_star_end": time_end / tj,
        "discharged": counter.net_count(),
        "forward_crossings": counter.n_forward(),
        "backward_crossings": counter.n_backward(),
        "discharge_rate_per_s": flow.map(|f| f.slope),
        "discharge_rate_fit": flow,
        "jammed": outcome.jammed,
        "censored": outcome.censored,
        "t_jam_s": outcome.t_jam,
        "t_star_jam": outcome.t_star_jam,
        "n_p": match outcome.t_jam { Some(tj) => counter.discharged_at(tj), None => counter.net_count() },
        "n_p_is_lower_bound": !outcome.jammed,
        "jam_type": outcome.jam_type,
        "jam_outcome": outcome,
        "single_phase_dp_duct_pa": dp_single,
        "column": col,
        "column_vs_predictions": col_cmp,
        "column_vs_predictions_profile": col_profile,
        "column_vs_predictions_profile_full": col_profile_full,
        "arch": arch,
        "fluid_force_on_moving_n": fluid_force,
        "reaction_fixed_n": reac.fixed,
        "reaction_walls_n": reac.walls,
        "axial_contact_force_at_orifice_n": axial_orifice,
        "arch_share_of_column_load": col.as_ref().map(|c| axial_orifice / (c.delta_p * a_duct)),
        "contacts": contacts.len(),
        "dt_dem_s": plan.dt_dem, "dt_cfd_s": plan.dt_cfd, "substeps": plan.substeps,
        "dem_steps": sys.dem.state.step, "neighbor_rebuilds": sys.dem.state.rebuilds,
        "inlet_reflections": sys.dem.state.reflections,
        "reentry": t.reentry,
        "reentries": sys.dem.state.reentries,
        "reentry_waits": sys.dem.state.reentry_waits,
        "parked_at_end": sys.dem.state.parked.len(),
        "drag_law": law.name(),
        "bandwidth_m": sys.cg.options().bandwidth,
        "max_momentum_mismatch": split.max_momentum_mismatch,
        "fluid_subcycled_steps": split.fluid_subcycled_steps,
        "max_fluid_subcycles": split.max_fluid_subcycles,
        "dem_s": split.dem_s, "cfd_s": split.cfd_s, "coupling_s": split.coupling_s,
        "wall_clock_s": elapsed,
        "particle_steps_per_s": (n_moving as f64 * sys.dem.state.step as f64) / elapsed.max(1e-9),
        "figures": figs,
        "threads": sys.dem.threads(),
    });
    crate::run::finish_with_summary(out, &summary, sys.step, time_end)
}

/// The packed column (SPEC §4 [D]: φ_s ≥ 0.40 upstream of the orifice) of plane profiles.
fn column_of(pl: &[[f64; 4]], x_orifice: f64) -> Option<PackedColumn> {
    let prof = PlaneProfile {
        x: pl.iter().map(|r| r[0]).collect(),
        p: pl.iter().map(|r| r[1]).collect(),
        phi_s: pl.iter().map(|r| 1.0 - r[3]).collect(),
    };
    find_packed_column(
        &prof,
        &ColumnConfig {
            x_orifice,
            ..ColumnConfig::default()
        },
    )
    .ok()
    .flatten()
}

fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let mut wtr = csv::Writer::from_writer(Vec::new());
    for r in rows {
        wtr.serialize(r)?;
    }
    let bytes = wtr.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?;
    atomic_write(path, &bytes)?;
    Ok(())
}

fn write_profile_csv(path: &Path, rows: &[(f64, Vec<[f64; 4]>)]) -> Result<()> {
    let mut s = String::from("time_s,x_m,p_pa,u_x_m_s,phi_f,phi_s\n");
    for (t, pl) in rows {
        for r in pl {
            s.push_str(&format!(
                "{t:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}\n",
                r[0],
                r[1],
                r[2],
                r[3],
                1.0 - r[3]
            ));
        }
    }
    atomic_write(path, s.as_bytes())?;
    Ok(())
}

fn write_pairs_csv(path: &Path, head: &str, a: &[(f64, f64)], b: &[(f64, f64)]) -> Result<()> {
    let mut s = format!("{head}\n");
    for (x, y) in a.iter().zip(b) {
        s.push_str(&format!("{:.6e},{:.6e},{:.6e}\n", x.0, x.1, y.1));
    }
    atomic_write(path, s.as_bytes())?;
    Ok(())
}

fn write_crossings(path: &Path, times: &[f64]) -> Result<()> {
    let mut s = String::from("crossing,time_s\n");
    for (k, t) in times.iter().enumerate() {
        s.push_str(&format!("{},{t:.6e}\n", k + 1));
    }
    atomic_write(path, s.as_bytes())?;
    Ok(())
}

/// The force network as VTK PolyData line cells (one per contact, between the two centres; walls:
/// to the contact point), coloured by |f| (cell data `force`).
fn write_force_network(path: &Path, contacts: &[Contact]) -> Result<()> {
    let mut pts: Vec<V3> = Vec::with_capacity(2 * contacts.len());
    let mut lines: Vec<(usize, usize)> = Vec::with_capacity(contacts.len());
    let mut mag: Vec<f64> = Vec::with_capacity(contacts.len());
    for c in contacts {
        let a = c.xi;
        let b = c.xj.unwrap_or_else(|| {
            let f = c.force_on_i;
            let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt().max(1e-300);
            [
                a[0] - f[0] / n * c.ri,
                a[1] - f[1] / n * c.ri,
                a[2] - f[2] / n * c.ri,
            ]
        });
        let k = pts.len();
        pts.push(a);
        pts.push(b);
        lines.push((k, k + 1));
        let f = c.force_on_i;
        mag.push((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
    }
    vtk::write_polydata(path, &pts, &[], &lines, &[Array::Scalar("force", &mag)])
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
