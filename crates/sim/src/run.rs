//! The run driver: time loop, scheduled output (VTK frames + `.pvd`, CSV time series, checkpoints),
//! progress bar, restart, and the failure behaviour (final frame + checkpoint + summary with the
//! diagnostic, earlier output untouched). Every result file is written atomically.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use jamflow_core::atomic_write;
use jamflow_dem::checkpoint::{self, state_digest};
use jamflow_dem::{ContactModel, DemError, DemWorld, Potential};
use jamflow_io::case::Case;
use jamflow_io::vtk::{self, Array, PvdSeries};
use serde::{Deserialize, Serialize};

use crate::setup::{AnyModel, Built};

/// Command-line options of `jamflow run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder (overrides the case).
    pub out: Option<PathBuf>,
    /// Continue from this checkpoint.
    pub restart: Option<PathBuf>,
    /// Thread count (overrides the case; 0 = all cores).
    pub threads: Option<usize>,
    /// Stop (with a checkpoint) once simulated time reaches this value, before `duration`.
    pub stop_at: Option<f64>,
    /// Never draw a progress bar.
    pub quiet: bool,
}

/// One row of `timeseries.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TsRow {
    pub time: f64,
    pub step: u64,
    pub kinetic_energy: f64,
    pub rotational_energy: f64,
    pub elastic_energy: f64,
    pub contacts: u64,
    pub wall_contacts: u64,
    pub max_overlap_over_d: f64,
    pub neighbor_rebuilds: u64,
}

/// What the run driver keeps besides the DEM state; stored in checkpoints.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
struct RunMeta {
    case_hash: String,
    frames: PvdSeries,
    rows: Vec<TsRow>,
}

#[derive(Serialize, Deserialize)]
struct RunCheckpoint {
    meta: RunMeta,
    dem: Vec<u8>,
}

/// How a run ended.
#[derive(Debug, Clone, Serialize)]
pub struct RunOutcome {
    pub status: String,
    pub out_dir: PathBuf,
    pub steps: u64,
    pub time: f64,
    pub error: Option<String>,
}

/// Write a run's `summary.json` into `out` atomically and return its outcome (status "failed"
/// when the summary says so, "completed" otherwise; `error` from the summary).
pub(crate) fn finish_with_summary(
    out: PathBuf,
    summary: &serde_json::Value,
    steps: u64,
    time: f64,
) -> anyhow::Result<RunOutcome> {
    jamflow_core::atomic_write(
        &out.join("summary.json"),
        serde_json::to_string_pretty(summary)?.as_bytes(),
    )?;
    Ok(RunOutcome {
        status: if summary["status"] == "failed" {
            "failed".into()
        } else {
            "completed".into()
        },
        out_dir: out,
        steps,
        time,
        error: summary["error"].as_str().map(String::from),
    })
}

/// The step counts of a run of `duration` in steps of `dt`: the whole run, where it stops (the
/// `--stop-at` time, if any, rounded to a step and capped at the whole run), and the step interval
/// of each output.
pub(crate) struct StepSchedule {
    dt: f64,
    /// Steps of the whole run.
    pub total: u64,
    /// Step at which this invocation stops.
    pub stop: u64,
}

impl StepSchedule {
    pub(crate) fn new(duration: f64, dt: f64, stop_at: Option<f64>) -> Self {
        let total = (duration / dt).round() as u64;
        let stop = stop_at
            .map(|t| ((t / dt).round() as u64).min(total))
            .unwrap_or(total);
        StepSchedule { dt, total, stop }
    }

    /// Steps between two outputs of `interval` seconds (at least one), `default` for an interval
    /// of 0 (the case files' "off" or "default").
    pub(crate) fn every(&self, interval: f64, default: u64) -> u64 {
        if interval > 0.0 {
            ((interval / self.dt).round() as u64).max(1)
        } else {
            default
        }
    }
}

/// The run's progress bar on stderr (hidden with `quiet`; indicatif hides it when stderr is not
/// a terminal).
pub(crate) fn progress_bar(quiet: bool, len: u64, template: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    pb.set_style(ProgressStyle::with_template(template).expect("valid progress template"));
    pb
}

/// Thread count of a run: 0 means all cores.
pub fn resolve_threads(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        requested
    }
}

/// FNV-1a of the case text, as the case hash recorded in results and checkpoints.
pub fn case_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Run a case to its end (or `stop_at`). Returns Err only for set-up problems; an unstable run
/// returns Ok with status "failed" after writing its final output (the caller exits non-zero).
pub fn run_case(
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

fn run_generic<M: ContactModel + Potential + Copy>(
    case: &Case,
    case_file: &Path,
    case_text: &str,
    built: Built,
    model: M,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    let out = opts.out.clone().unwrap_or_else(|| case.output_dir());
    std::fs::create_dir_all(out.join("frames"))
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let threads = resolve_threads(opts.threads.unwrap_or(case.run.threads));
    let hash = case_hash(case_text);
    let dt = built.params.dt;

    let (mut world, mut meta) = match &opts.restart {
        Some(ck) => {
            let bytes = std::fs::read(ck)
                .with_context(|| format!("cannot read checkpoint {}", ck.display()))?;
            let rc: RunCheckpoint = bincode::deserialize(&bytes)
                .map_err(|e| anyhow::anyhow!("{}: not a jamflow checkpoint ({e})", ck.display()))?;
            if rc.meta.case_hash != hash {
                anyhow::bail!(
                    "{}: checkpoint was written for a different case file (hash {} vs {})",
                    ck.display(),
                    rc.meta.case_hash,
                    hash
                );
            }
            let (params, state) = checkpoint::decode(&rc.dem, Some(&built.params))
                .map_err(|e| anyhow::anyhow!("{}: {e}", ck.display()))?;
            (DemWorld::from_state(params, model, state, threads), rc.meta)
        }
        None => (
            DemWorld::new(
                built.params.clone(),
                model,
                built.particles.clone(),
                threads,
            ),
            RunMeta {
                case_hash: hash.clone(),
                ..Default::default()
            },
        ),
    };

    let plan = StepSchedule::new(case.run.duration, dt, opts.stop_at);
    let (total_steps, stop_step) = (plan.total, plan.stop);
    let frame_every = plan.every(case.output.frame_interval, u64::MAX);
    let ts_every = plan.every(case.output.timeseries_interval, 100);
    let ckpt_every = plan.every(case.output.checkpoint_interval, u64::MAX);

    let pb = progress_bar(
        opts.quiet,
        stop_step,
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps  t = {msg}  ETA {eta}",
    );
    pb.set_position(world.state.step);

    let wall0 = Instant::now();
    let step0 = world.state.step;
    let mut failure: Option<DemError> = None;
    if opts.restart.is_none() {
        if let Err(e) = world.setup() {
            failure = Some(e);
        } else {
            write_frame(&world, &out, &mut meta)?;
            meta.rows.push(row(&world));
        }
    }
    while failure.is_none() && world.state.step < stop_step {
        if let Err(e) = world.step() {
            failure = Some(e);
            break;
        }
        let s = world.state.step;
        if s % ts_every == 0 || s == total_steps {
            meta.rows.push(row(&world));
        }
        if s % frame_every == 0 || s == total_steps {
            write_frame(&world, &out, &mut meta)?;
        }
        if s % ckpt_every == 0 {
            write_timeseries(&out, &meta.rows)?;
            write_checkpoint(&world, &out, &meta)?;
        }
        if s % 200 == 0 {
            pb.set_position(s);
            pb.set_message(format!("{:.5} s", world.time()));
        }
    }
    pb.finish_and_clear();
    let elapsed = wall0.elapsed().as_secs_f64();

    let status = match (&failure, world.state.step >= total_steps) {
        (Some(_), _) => "failed",
        (None, true) => "completed",
        (None, false) => "stopped",
    };
    if failure.is_some() {
        // final frame of the state that failed, for inspection
        let last_row = row(&world);
        meta.rows.push(last_row);
        let _ = write_frame(&world, &out, &mut meta);
    }
    write_timeseries(&out, &meta.rows)?;
    write_checkpoint(&world, &out, &meta)?;
    let steps_done = world.state.step - step0;
    let en = world.energies();
    let p = &world.state.p;
    let n_moving = p.n_moving();
    let summary = serde_json::json!({
        "status": status,
        "error": failure.as_ref().map(|e| e.to_string()),
        "case": case.run.name,
        "case_file": case_file.display().to_string(),
        "case_hash": hash,
        "jamflow_version": crate::VERSION,
        "model": match built.model { AnyModel::Hooke(_) => "hooke", AnyModel::Hertz(_) => "hertz" },
        "damping_mode": built.damping_mode,
        "dt_s": dt,
        "dt_max_s": built.dt_max,
        "t0_s": built.t0,
        "collision_steps": case.run.collision_steps,
        "skin_m": world.params.skin,
        "steps": world.state.step,
        "time_s": world.time(),
        "particles": p.len(),
        "moving_particles": n_moving,
        "fixed_particles": p.state.iter().filter(|s| **s == jamflow_dem::State::Fixed).count(),
        "held_particles": p.state.iter().filter(|s| **s == jamflow_dem::State::Held).count(),
        "kinetic_energy_J": en.kinetic,
        "rotational_energy_J": en.rotational,
        "elastic_energy_J": en.elastic,
        "momentum_kg_m_s": en.momentum,
        "contacts": world.state.last.pair_contacts,
        "wall_contacts": world.state.last.wall_contacts,
        "max_overlap_over_d": world.state.last.max_overlap_ratio,
        "neighbor_rebuilds": world.state.rebuilds,
        "threads": world.threads(),
        "wall_clock_s": elapsed,
        "particle_steps_per_s": if elapsed > 0.0 { (n_moving as u64 * steps_done) as f64 / elapsed } else { 0.0 },
        "packings": built.packings,
        "frames": meta.frames.entries.len(),
        "state_digest": format!("{:016x}", state_digest(&world.state)),
        "restarted": opts.restart.is_some(),
    });
    atomic_write(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(RunOutcome {
        status: status.into(),
        out_dir: out,
        steps: world.state.step,
        time: world.time(),
        error: failure.map(|e| e.to_string()),
    })
}

fn row<M: ContactModel + Potential>(w: &DemWorld<M>) -> TsRow {
    let e = w.energies();
    TsRow {
        time: w.time(),
        step: w.state.step,
        kinetic_energy: e.kinetic,
        rotational_energy: e.rotational,
        elastic_energy: e.elastic,
        contacts: w.state.last.pair_contacts,
        wall_contacts: w.state.last.wall_contacts,
        max_overlap_over_d: w.state.last.max_overlap_ratio,
        neighbor_rebuilds: w.state.rebuilds,
    }
}

fn write_frame<M: ContactModel>(w: &DemWorld<M>, out: &Path, meta: &mut RunMeta) -> Result<()> {
    write_particle_frame(w, out, &mut meta.frames)
}

/// One particle frame `frames/particles_NNNNN.vtp` plus the updated `particles.pvd`.
pub(crate) fn write_particle_frame<M: ContactModel>(
    w: &DemWorld<M>,
    out: &Path,
    frames: &mut PvdSeries,
) -> Result<()> {
    let k = frames.entries.len();
    let path = vtk::frame_path(&out.join("frames"), "particles", k);
    let p = &w.state.p;
    let fixed: Vec<i64> = p
        .state
        .iter()
        .map(|s| match s {
            jamflow_dem::State::Moving => 0,
            jamflow_dem::State::Fixed => 1,
            jamflow_dem::State::Held => 2,
            jamflow_dem::State::Parked => 3,
        })
        .collect();
    let ids: Vec<i64> = p.id.iter().map(|&i| i as i64).collect();
    vtk::write_polydata(
        &path,
        &p.x,
        &[
            Array::Int("id", &ids),
            Array::Scalar("radius", &p.radius),
            Array::Vector("velocity", &p.v),
            Array::Vector("angular_velocity", &p.omega),
            Array::Vector("force", &p.f),
            Array::Int("fixed", &fixed),
        ],
        &[],
        &[],
    )
    .with_context(|| format!("cannot write {}", path.display()))?;
    frames.add(
        w.time(),
        format!("frames/{}", path.file_name().unwrap().to_string_lossy()),
    );
    frames.write(&out.join("particles.pvd"))?;
    Ok(())
}

pub(crate) fn write_rows<T: Serialize>(out: &Path, rows: &[T]) -> Result<()> {
    let mut wtr = csv::Writer::from_writer(Vec::new());
    for r in rows {
        wtr.serialize(r)?;
    }
    let bytes = wtr.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?;
    atomic_write(&out.join("timeseries.csv"), &bytes)?;
    Ok(())
}

fn write_timeseries(out: &Path, rows: &[TsRow]) -> Result<()> {
    let mut wtr = csv::Writer::from_writer(Vec::new());
    for r in rows {
        wtr.serialize(r)?;
    }
    let bytes = wtr.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?;
    atomic_write(&out.join("timeseries.csv"), &bytes)?;
    Ok(())
}

fn write_checkpoint<M: ContactModel>(w: &DemWorld<M>, out: &Path, meta: &RunMeta) -> Result<()> {
    let rc = RunCheckpoint {
        meta: meta.clone(),
        dem: checkpoint::encode(&w.params, &w.state),
    };
    atomic_write(&out.join("checkpoint.bin"), &bincode::serialize(&rc)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::StepSchedule;

    #[test]
    fn step_schedule_rounds_to_steps_caps_the_stop_and_keeps_the_default_for_zero() {
        let s = StepSchedule::new(0.01, 1.0e-4, None);
        assert_eq!((s.total, s.stop), (100, 100));
        // a stop time past the end is the end; one inside it is rounded to a step
        assert_eq!(StepSchedule::new(0.01, 1.0e-4, Some(1.0)).stop, 100);
        assert_eq!(StepSchedule::new(0.01, 1.0e-4, Some(0.00251)).stop, 25);
        assert_eq!(s.every(0.0, u64::MAX), u64::MAX);
        assert_eq!(s.every(0.001, 7), 10);
        // an interval shorter than a step still writes, once a step
        assert_eq!(s.every(1.0e-6, 7), 1);
    }
}
