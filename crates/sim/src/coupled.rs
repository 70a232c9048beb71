//! The run driver of coupled cases (a case with a `[fluid]` table): the SPEC §3 coupling loop of
//! `jamflow_coupling::CoupledSystem`, with particle frames (`particles.pvd`), fluid frames
//! (`frames/fluid.pvd`), the CSV time series with the coupling diagnostics, `summary.json`, progress and
//! the failure behaviour (final frames + summary with the diagnostic, exit status 3). Every result
//! file is written atomically. Checkpoint/restart is DEM-only so far (refused for coupled cases).

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use jamflow_core::atomic_write;
use jamflow_coupling::{CoupledSystem, CouplingConfig, CouplingStats};
use jamflow_dem::{ContactModel, DemWorld, Potential};
use jamflow_fluid::output::VtkSeries;
use jamflow_fluid::FluidSolver;
use jamflow_io::case::Case;
use jamflow_io::vtk::PvdSeries;
use serde::Serialize;

use crate::run::{write_particle_frame, write_rows, RunOptions, RunOutcome, StepSchedule};
use crate::setup::{AnyModel, Built};

/// One particle frame (`particles.pvd`) and one fluid frame (`frames/fluid.pvd`) of a coupled
/// system, written into `out`.
pub(crate) fn write_coupled_frames<M: ContactModel>(
    sys: &CoupledSystem<M>,
    out: &Path,
    particles: &mut PvdSeries,
    fluid: &mut VtkSeries,
) -> Result<()> {
    write_particle_frame(&sys.dem, out, particles)?;
    fluid
        .write_frame(&sys.fluid)
        .with_context(|| format!("cannot write fluid frame in {}", out.display()))?;
    Ok(())
}

/// One row of `timeseries.csv` of a coupled run.
#[derive(Debug, Clone, Serialize)]
pub struct CoupledRow {
    pub time: f64,
    pub coupling_step: u64,
    pub dem_step: u64,
    pub kinetic_energy: f64,
    pub contacts: u64,
    pub wall_contacts: u64,
    pub max_overlap_over_d: f64,
    pub neighbor_rebuilds: u64,
    pub drag_on_particles_x: f64,
    pub drag_on_particles_y: f64,
    pub drag_on_particles_z: f64,
    pub drag_on_fluid_x: f64,
    pub drag_on_fluid_y: f64,
    pub drag_on_fluid_z: f64,
    pub momentum_mismatch: f64,
    pub solid_volume_grid: f64,
    pub solid_volume_particles: f64,
    pub max_phi_s: f64,
    pub capped_cells: u64,
    pub max_particle_re: f64,
    pub courant: f64,
    pub uncoupled_particles: u64,
    pub dem_seconds: f64,
    pub cfd_seconds: f64,
    pub coupling_seconds: f64,
}

fn row<M: ContactModel + Potential>(sys: &CoupledSystem<M>) -> CoupledRow {
    let s: &CouplingStats = &sys.last;
    let e = sys.dem.energies();
    CoupledRow {
        time: sys.time(),
        coupling_step: sys.step,
        dem_step: sys.dem.state.step,
        kinetic_energy: e.kinetic,
        contacts: sys.dem.state.last.pair_contacts,
        wall_contacts: sys.dem.state.last.wall_contacts,
        max_overlap_over_d: sys.dem.state.last.max_overlap_ratio,
        neighbor_rebuilds: sys.dem.state.rebuilds,
        drag_on_particles_x: s.drag_on_particles[0],
        drag_on_particles_y: s.drag_on_particles[1],
        drag_on_particles_z: s.drag_on_particles[2],
        drag_on_fluid_x: s.drag_on_fluid[0],
        drag_on_fluid_y: s.drag_on_fluid[1],
        drag_on_fluid_z: s.drag_on_fluid[2],
        momentum_mismatch: s.momentum_mismatch,
        solid_volume_grid: s.solid_volume_grid,
        solid_volume_particles: s.solid_volume_particles,
        max_phi_s: s.max_phi_s,
        capped_cells: s.capped_cells,
        max_particle_re: s.max_particle_re,
        courant: s.courant,
        uncoupled_particles: s.uncoupled_particles,
        dem_seconds: sys.split.dem_s,
        cfd_seconds: sys.split.cfd_s,
        coupling_seconds: sys.split.coupling_s,
    }
}

/// Run a coupled case.
pub fn run_coupled(
    case: &Case,
    case_file: &Path,
    case_text: &str,
    built: Built,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    match built.model {
        AnyModel::Hooke(m) => run_generic(case, case_file, case_text, built, m, opts),
        AnyModel::Hertz(m) => run_generic(case, case_file, case_text, built, m, opts),
    }
}

/// Couple the case's fluid and particles (time steps chosen or checked; errors name the key).
pub fn build_system<M: ContactModel>(
    case: &Case,
    built: &Built,
    model: M,
    threads: usize,
) -> Result<CoupledSystem<M>> {
    let mut fcfg = case
        .fluid
        .clone()
        .context("not a coupled case (no [fluid] table)")?;
    // placeholder: the coupling sets Δt_CFD once the geometry is known
    fcfg.numerics.dt = 1e-4;
    let fluid = FluidSolver::new(fcfg).map_err(|e| anyhow::anyhow!("[fluid]: {e}"))?;
    let dem = DemWorld::new(
        built.params.clone(),
        model,
        built.particles.clone(),
        threads,
    );
    let cfg: CouplingConfig = case.coupling.clone().unwrap_or_default();
    let sys = CoupledSystem::new(fluid, dem, cfg, case.run.dt.value(), built.dt_max)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(sys)
}

fn run_generic<M: ContactModel + Potential + Copy>(
    case: &Case,
    case_file: &Path,
    case_text: &str,
    built: Built,
    model: M,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    if opts.restart.is_some() {
        anyhow::bail!("--restart: checkpoints of coupled runs are not supported yet (DEM-only cases can restart)");
    }
    let out = opts.out.clone().unwrap_or_else(|| case.output_dir());
    std::fs::create_dir_all(out.join("frames"))
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let threads = crate::run::resolve_threads(opts.threads.unwrap_or(case.run.threads));
    let hash = crate::run::case_hash(case_text);
    let mut sys = build_system(case, &built, model, threads)?;
    let plan = sys.plan;
    eprintln!(
        "coupling: dt_cfd = {:.4e} s = {} x dt_dem {:.4e} s (force every {} DEM steps), Courant estimate {:.3} (velocity scale {:.3?} m/s), drag {}, b = {:.3e} m",
        plan.dt_cfd,
        plan.substeps,
        plan.dt_dem,
        plan.force_interval,
        plan.courant_estimate,
        plan.velocity_estimate,
        sys.drag_law().name(),
        sys.cg.options().bandwidth
    );
    let dt = plan.dt_cfd;
    let schedule = StepSchedule::new(case.run.duration, dt, opts.stop_at);
    let (total_steps, stop_step) = (schedule.total, schedule.stop);
    let frame_every = schedule.every(case.output.frame_interval, u64::MAX);
    let ts_every = schedule.every(case.output.timeseries_interval, 10);

    let pb = crate::run::progress_bar(
        opts.quiet,
        stop_step,
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} coupling steps  t = {msg}  ETA {eta}",
    );
    let mut pframes = PvdSeries::default();
    let mut fframes = VtkSeries::new(out.join("frames"), "fluid");
    let mut rows = vec![row(&sys)];
    let write_frames = |sys: &CoupledSystem<M>, pf: &mut PvdSeries, ff: &mut VtkSeries| {
        write_coupled_frames(sys, &out, pf, ff)
    };
    write_frames(&sys, &mut pframes, &mut fframes)?;
    let wall0 = Instant::now();
    let mut failure: Option<String> = None;
    while sys.step < stop_step {
        if let Err(e) = sys.step() {
            failure = Some(e.to_string());
            break;
        }
        let s = sys.step;
        if s % ts_every == 0 || s == total_steps {
            rows.push(row(&sys));
        }
        if s % frame_every == 0 || s == total_steps {
            write_frames(&sys, &mut pframes, &mut fframes)?;
        }
        if s % 100 == 0 {
            write_rows(&out, &rows)?;
        }
        if s % 20 == 0 {
            pb.set_position(s);
            pb.set_message(format!("{:.5} s", sys.time()));
        }
    }
    pb.finish_and_clear();
    let elapsed = wall0.elapsed().as_secs_f64();
    let status = match (&failure, sys.step >= total_steps) {
        (Some(_), _) => "failed",
        (None, true) => "completed",
        (None, false) => "stopped",
    };
    if failure.is_some() {
        rows.push(row(&sys));
        let _ = write_frames(&sys, &mut pframes, &mut fframes);
    }
    write_rows(&out, &rows)?;
    let p = &sys.dem.state.p;
    let n_moving = p.n_moving();
    let split = sys.split;
    let total_s = split.dem_s + split.cfd_s + split.coupling_s;
    let summary = serde_json::json!({
        "status": status,
        "error": failure,
        "case": case.run.name,
        "case_file": case_file.display().to_string(),
        "case_hash": hash,
        "jamflow_version": crate::VERSION,
        "coupled": true,
        "model": match built.model { AnyModel::Hooke(_) => "hooke", AnyModel::Hertz(_) => "hertz" },
        "damping_mode": built.damping_mode,
        "drag_law": sys.drag_law().name(),
        "bandwidth_m": sys.cg.options().bandwidth,
        "dt_dem_s": plan.dt_dem,
        "dt_cfd_s": plan.dt_cfd,
        "substeps": plan.substeps,
        "force_interval": plan.force_interval,
        "courant_estimate": plan.courant_estimate,
        "velocity_estimate_m_s": plan.velocity_estimate,
        "particle_response_time_s": plan.particle_response_time,
        "coupling_steps": sys.step,
        "time_s": sys.time(),
        "particles": p.len(),
        "moving_particles": n_moving,
        "fixed_particles": p.state.iter().filter(|s| **s == jamflow_dem::State::Fixed).count(),
        "held_particles": p.state.iter().filter(|s| **s == jamflow_dem::State::Held).count(),
        "max_momentum_mismatch": split.max_momentum_mismatch,
        "capped_steps": split.capped_steps,
        "fluid_subcycled_steps": split.fluid_subcycled_steps,
        "max_fluid_subcycles": split.max_fluid_subcycles,
        "last": sys.last,
        "dem_s": split.dem_s,
        "cfd_s": split.cfd_s,
        "coupling_s": split.coupling_s,
        "coupling_fraction": if total_s > 0.0 { split.coupling_s / total_s } else { 0.0 },
        "wall_clock_s": elapsed,
        "threads": sys.dem.threads(),
        "particle_steps_per_s": if elapsed > 0.0 { (n_moving as u64 * sys.dem.state.step) as f64 / elapsed } else { 0.0 },
        "packings": built.packings,
        "frames": pframes.entries.len(),
    });
    atomic_write(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(RunOutcome {
        status: status.into(),
        out_dir: out,
        steps: sys.step,
        time: sys.time(),
        error: failure,
    })
}
