//! One gravity-silo trial end to end (SPEC §5, paper Appendix B; `docs/silo.md`): the fixed-sphere
//! base, hole and side wall, a seeded fill that settles on a frictional plate over the base, the
//! plate's removal, the discharge (beads that fall `removal_depth` d below the base are counted and
//! removed), the jam rule (no bead leaves for `quiet_window` with beads above the hole) and the
//! outputs: `summary.json`, `discharge.csv`, `timeseries.csv`, particle frames.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use jamflow_core::atomic_write;
use jamflow_dem::{ContactModel, DemWorld};
use jamflow_geom::silo::SiloWalls;
use jamflow_io::case::{
    Boundary, Case, DomainSection, ParticleGroup, Source, StateName, WallSection,
};
use jamflow_io::vtk::PvdSeries;
use jamflow_io::SiloCase;
use serde::Serialize;

use crate::run::{write_particle_frame, RunOptions, RunOutcome, StepSchedule};
use crate::setup::{build, AnyModel};
use crate::silo_fill::{fill_cylinder, FillRegion};

/// The derived geometry of a silo trial (m; the base's sphere centres lie in z = 0).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SiloLayout {
    pub hole_diameter_m: f64,
    pub diameter_m: f64,
    pub wall_sphere_diameter_m: f64,
    /// Plate surface height (just above the base spheres' tops).
    pub plate_z_m: f64,
    /// Lowest and highest bead centre of the fill cloud.
    pub fill_z_lo_m: f64,
    pub fill_z_hi_m: f64,
    pub wall_height_m: f64,
    /// Beads whose centre is below this height are discharged (removed).
    pub removal_z_m: f64,
    pub rim_spheres: usize,
}

/// The layout of a silo case.
pub fn layout_of(sc: &SiloCase) -> SiloLayout {
    let s = &sc.silo;
    let db = s.wall_sphere();
    let plate_z = 0.5 * db + 0.01 * s.d;
    let fill = fill_region(sc, plate_z);
    let z_hi = fill.z_lo + fill.height(s.inventory).max(s.d);
    let wall_h = z_hi + s.d;
    let walls = SiloWalls {
        hole_diameter: s.hole_diameter(),
        silo_diameter: s.silo_diameter(),
        sphere_diameter: db,
        wall_height: wall_h,
    };
    SiloLayout {
        hole_diameter_m: s.hole_diameter(),
        diameter_m: s.silo_diameter(),
        wall_sphere_diameter_m: db,
        plate_z_m: plate_z,
        fill_z_lo_m: fill.z_lo,
        fill_z_hi_m: z_hi,
        wall_height_m: wall_h,
        removal_z_m: -s.removal_depth * s.d,
        rim_spheres: walls.rim_count(),
    }
}

fn fill_region(sc: &SiloCase, plate_z: f64) -> FillRegion {
    let s = &sc.silo;
    FillRegion {
        // a bead touches the wall spheres (clear radius D_s/2) when its centre is at D_s/2 − d/2
        radius: 0.5 * s.silo_diameter() - 0.5 * s.d - 0.01 * s.d,
        z_lo: plate_z + 0.5 * s.d + 0.01 * s.d,
        d: s.d,
        fraction: s.fill_fraction,
    }
}

fn walls_of(sc: &SiloCase, l: &SiloLayout) -> SiloWalls {
    SiloWalls {
        hole_diameter: l.hole_diameter_m,
        silo_diameter: l.diameter_m,
        sphere_diameter: l.wall_sphere_diameter_m,
        wall_height: l.wall_height_m.max(sc.silo.d),
    }
}

/// The DEM case a silo trial stands for: no periodic axis and no box walls (a bead that leaves
/// the box is an escape), the plate as the only flat wall (index 0), the fixed spheres and the
/// fill as `list` groups, gravity along −z.
pub fn silo_to_case(sc: &SiloCase) -> Result<Case> {
    let s = &sc.silo;
    let l = layout_of(sc);
    let walls = walls_of(sc, &l);
    walls
        .validate()
        .map_err(|e| anyhow::anyhow!("[silo]: walls: {e}"))?;
    let seed = s.seed.unwrap_or(sc.run.seed);
    let beads = fill_cylinder(&fill_region(sc, l.plate_z_m), s.inventory, seed)
        .map_err(|e| anyhow::anyhow!("[silo]: fill: {e}"))?;
    let mut run = sc.run.clone();
    run.seed = seed;
    let half = 0.5 * l.diameter_m + 2.0 * l.wall_sphere_diameter_m + s.d;
    let fixed = ParticleGroup {
        source: Source::List,
        state: StateName::Fixed,
        density: Some(s.rho_s),
        diameter: Some(l.wall_sphere_diameter_m),
        diameters: None,
        phi: None,
        region: None,
        positions: Some(walls.centres()),
        velocity: None,
        velocity_rms: 0.0,
        file: None,
        fixed_types: Vec::new(),
    };
    let moving = ParticleGroup {
        source: Source::List,
        state: StateName::Moving,
        density: Some(s.rho_s),
        diameter: Some(s.d),
        diameters: None,
        phi: None,
        region: None,
        positions: Some(beads),
        velocity: None,
        velocity_rms: 0.0,
        file: None,
        fixed_types: Vec::new(),
    };
    Ok(Case {
        run,
        domain: DomainSection {
            lo: [
                -half,
                -half,
                l.removal_z_m - 4.0 * s.d - l.wall_sphere_diameter_m,
            ],
            hi: [half, half, l.wall_height_m + 4.0 * s.d],
            boundary: [Boundary::None; 3],
            gravity: [0.0, 0.0, -s.gravity],
        },
        contact: sc.contact.clone(),
        walls: vec![WallSection {
            point: [0.0, 0.0, l.plate_z_m],
            normal: [0.0, 0.0, 1.0],
        }],
        particles: vec![fixed, moving],
        output: sc.output.clone(),
        fluid: None,
        coupling: None,
    })
}

/// One row of `timeseries.csv` (every `check_interval`).
#[derive(Debug, Clone, Serialize)]
pub struct SiloRow {
    pub time: f64,
    /// "settle" (plate in) or "discharge".
    pub phase: &'static str,
    pub discharged: usize,
    pub moving: usize,
    pub above_hole: usize,
    pub rms_speed: f64,
    pub kinetic_energy: f64,
    pub contacts: u64,
    pub max_overlap_over_d: f64,
}

/// Run a silo trial into its output folder. Returns Err only for set-up problems; an unstable
/// run returns Ok with status "failed" after writing its summary and final frame.
pub fn run_silo(
    sc: &SiloCase,
    case_file: &Path,
    case_text: &str,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    let case = silo_to_case(sc)?;
    let file = case_file.display().to_string();
    let dir = case_file.parent().unwrap_or(Path::new("."));
    let built = build(&case, &file, dir).map_err(|e| anyhow::anyhow!("{e}"))?;
    match built.model {
        AnyModel::Hooke(m) => run_generic(sc, &case, case_file, case_text, built, m, opts),
        AnyModel::Hertz(m) => run_generic(sc, &case, case_file, case_text, built, m, opts),
    }
}

/// How the discharge ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SiloStop {
    /// No bead left for the quiet window while beads remained above the hole.
    Jammed,
    /// Every bead left.
    InventoryExhausted,
    /// No bead left for the quiet window and none remained above the hole (the rest rests in
    /// the flat bottom's dead zones).
    Drained,
    /// Still flowing at `max_discharge_time` after the release.
    MaxDischargeTime,
    /// `run.duration` reached.
    Duration,
    /// The DEM went unstable.
    Unstable,
}

#[allow(clippy::too_many_arguments)]
fn run_generic<M: ContactModel + Copy>(
    sc: &SiloCase,
    case: &Case,
    case_file: &Path,
    case_text: &str,
    built: crate::setup::Built,
    model: M,
    opts: &RunOptions,
) -> Result<RunOutcome> {
    let s = &sc.silo;
    let l = layout_of(sc);
    let out = opts.out.clone().unwrap_or_else(|| sc.output_dir());
    std::fs::create_dir_all(out.join("frames"))
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let threads = crate::run::resolve_threads(opts.threads.unwrap_or(case.run.threads));
    let wall0 = Instant::now();
    let n_fixed = built.particles.len() - built.particles.n_moving();
    let dt = built.params.dt;
    let mut w = DemWorld::new(built.params.clone(), model, built.particles, threads);

    let planned = s.settle_max_time + s.max_discharge_time + s.quiet_window;
    let t_limit = if case.run.duration > 0.0 {
        case.run.duration
    } else {
        planned
    };
    let t_limit = opts.stop_at.map_or(t_limit, |x| x.min(t_limit));
    let schedule = StepSchedule::new(t_limit, dt, None);
    let check_steps = schedule.every(s.check_interval, 1); // check_interval > 0 (validated)
    let frame_steps = schedule.every(case.output.frame_interval, u64::MAX);
    let pb = crate::run::progress_bar(
        opts.quiet,
        schedule.total,
        "{spinner} [{elapsed_precise}] {bar:30} {msg}  ETA {eta}",
    );
    let mut frames = PvdSeries::default();
    write_particle_frame(&w, &out, &mut frames)?;

    let r_hole2 = (0.5 * l.hole_diameter_m).powi(2);
    let above_hole = |w: &DemWorld<M>| -> usize {
        let p = &w.state.p;
        (0..p.len())
            .filter(|&i| {
                p.state[i].is_moving()
                    && p.x[i][0] * p.x[i][0] + p.x[i][1] * p.x[i][1] < r_hole2
                    && p.x[i][2] > -s.d
            })
            .count()
    };
    let rms_speed = |w: &DemWorld<M>| -> (f64, f64, usize) {
        let p = &w.state.p;
        let (mut v2, mut ke, mut n) = (0.0, 0.0, 0usize);
        for i in 0..p.len() {
            if p.state[i].is_moving() {
                let v = p.v[i];
                let q = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                v2 += q;
                ke += 0.5 * p.mass[i] * q;
                n += 1;
            }
        }
        (if n > 0 { (v2 / n as f64).sqrt() } else { 0.0 }, ke, n)
    };

    let mut rows: Vec<SiloRow> = Vec::new();
    let mut discharge_times: Vec<(f64, usize)> = Vec::new();
    let mut failure: Option<String> = None;
    let mut t_release: Option<f64> = None;
    let mut settled = false;
    let mut bed_top = f64::NAN;
    let mut discharged = 0usize;
    let mut t_first: Option<f64> = None;
    let mut t_last: Option<f64> = None;
    let stop: SiloStop;
    let mut jam_above = 0usize;
    let mut step: u64 = 0;
    'run: loop {
        if let Err(e) = w.run(check_steps) {
            failure = Some(e.to_string());
            stop = SiloStop::Unstable;
            break;
        }
        step += check_steps;
        if step % frame_steps.max(1) < check_steps && frame_steps != u64::MAX {
            write_particle_frame(&w, &out, &mut frames)?;
        }
        let t = w.time();
        pb.set_position(step);
        // discharge: beads below the removal height leave the world
        let removal_z = l.removal_z_m;
        let gone: Vec<bool> = {
            let p = &w.state.p;
            (0..p.len())
                .map(|i| p.state[i].is_moving() && p.x[i][2] < removal_z)
                .collect()
        };
        let n_gone = w.remove_particles(&gone);
        if n_gone > 0 {
            discharged += n_gone;
            t_first.get_or_insert(t);
            t_last = Some(t);
            discharge_times.push((t, discharged));
        }
        let (vrms, ke, n_moving) = rms_speed(&w);
        let ah = above_hole(&w);
        rows.push(SiloRow {
            time: t,
            phase: if t_release.is_some() {
                "discharge"
            } else {
                "settle"
            },
            discharged,
            moving: n_moving,
            above_hole: ah,
            rms_speed: vrms,
            kinetic_energy: ke,
            contacts: w.state.last.pair_contacts + w.state.last.wall_contacts,
            max_overlap_over_d: w.state.last.max_overlap_ratio,
        });
        pb.set_message(format!(
            "t = {t:.3} s  discharged {discharged}  above hole {ah}"
        ));
        match t_release {
            None => {
                let quiet = t >= s.settle_min_time && vrms < s.settle_speed;
                if quiet || t >= s.settle_max_time {
                    settled = quiet;
                    bed_top = bed_height(&w, s.d);
                    // remove the plate: move its plane far below the box (no contact again)
                    w.params.walls[0].offset = w.params.bx.lo[2] - 1.0;
                    t_release = Some(t);
                    write_particle_frame(&w, &out, &mut frames)?;
                }
            }
            Some(tr) => {
                if n_moving == 0 {
                    stop = SiloStop::InventoryExhausted;
                    break 'run;
                }
                let since = t - t_last.unwrap_or(tr);
                if since >= s.quiet_window - 0.5 * dt {
                    if ah > 0 {
                        stop = SiloStop::Jammed;
                        jam_above = ah;
                    } else {
                        stop = SiloStop::Drained;
                    }
                    break 'run;
                }
                // past the discharge limit: stop unless a quiet window that began before it is
                // still running (so that a jam whose last discharge came in time is confirmed)
                let deadline = tr + s.max_discharge_time;
                if t >= deadline && t_last.unwrap_or(tr) >= deadline - s.check_interval {
                    stop = SiloStop::MaxDischargeTime;
                    break 'run;
                }
            }
        }
        if t >= t_limit - 0.5 * dt {
            stop = if t_release.is_some() && t >= t_release.unwrap() + s.max_discharge_time {
                SiloStop::MaxDischargeTime
            } else {
                SiloStop::Duration
            };
            break;
        }
    }
    pb.finish_and_clear();
    write_particle_frame(&w, &out, &mut frames)?;
    crate::run::write_rows(&out, &rows)?;
    write_discharge(&out.join("discharge.csv"), t_release, &discharge_times)?;

    let time_end = w.time();
    let jammed = stop == SiloStop::Jammed;
    let tr = t_release.unwrap_or(f64::NAN);
    let t_jam = if jammed {
        Some(t_last.unwrap_or(tr) - tr)
    } else {
        None
    };
    // mean rate between the first and the last check that counted beads: the beads counted
    // after the first such check over the time between the two
    let rate = match (t_first, t_last, discharge_times.first()) {
        (Some(a), Some(b), Some(&(_, n_first))) if b > a => {
            Some((discharged - n_first) as f64 / (b - a))
        }
        _ => None,
    };
    let elapsed = wall0.elapsed().as_secs_f64();
    let remaining = w.state.p.n_moving();
    let summary = serde_json::json!({
        "status": if failure.is_some() { "failed" } else { "completed" },
        "error": failure,
        "stop_reason": stop,
        "case": case.run.name,
        "case_file": case_file.display().to_string(),
        "case_hash": crate::run::case_hash(case_text),
        "jamflow_version": crate::VERSION,
        "trial": {
            "kind": "silo",
            "r_ratio": s.r_ratio, "d_m": s.d, "rho_s_kg_m3": s.rho_s, "gravity_m_s2": s.gravity,
            "seed": s.seed.unwrap_or(sc.run.seed),
            "quiet_window_s": s.quiet_window,
            "max_discharge_time_s": s.max_discharge_time,
        },
        "silo": {
            "diameter_m": l.diameter_m,
            "inventory": s.inventory,
            "hole_diameter_m": l.hole_diameter_m,
            "diameter_over_hole": l.diameter_m / l.hole_diameter_m,
            "meets_spec_diameter": s.meets_spec_diameter(),
            "wall_sphere_diameter_m": l.wall_sphere_diameter_m,
            "rim_spheres": l.rim_spheres,
            "fixed_spheres": n_fixed,
            "plate_z_m": l.plate_z_m,
            "fill_cloud_top_m": l.fill_z_hi_m,
            "wall_height_m": l.wall_height_m,
            "removal_z_m": l.removal_z_m,
            "settled": settled,
            "release_time_s": t_release,
            "bed_height_m": bed_top,
            "beads_above_hole_at_jam": if jammed { Some(jam_above) } else { None },
            "remaining": remaining,
        },
        "moving_particles": remaining,
        "fixed_particles": n_fixed,
        "time_s": time_end,
        "discharged": discharged,
        "n_p": discharged,
        "n_p_is_lower_bound": !jammed,
        "jammed": jammed,
        "censored": !jammed && failure.is_none(),
        "t_jam_s": t_jam,
        "t_first_discharge_s": t_first.map(|a| a - tr),
        "t_last_discharge_s": t_last.map(|a| a - tr),
        "discharge_rate_per_s": rate,
        "dt_dem_s": dt,
        "steps": w.state.step,
        "damping_mode": built.damping_mode,
        "wall_clock_s": elapsed,
        "particle_steps_per_s": (s.inventory as f64 * w.state.step as f64) / elapsed.max(1e-9),
        "threads": w.threads(),
    });
    crate::run::finish_with_summary(out, &summary, w.state.step, time_end)
}

/// Height of the settled bed: the 95th percentile of the bead tops (m above the base plane).
fn bed_height<M: ContactModel>(w: &DemWorld<M>, d: f64) -> f64 {
    let p = &w.state.p;
    let mut z: Vec<f64> = (0..p.len())
        .filter(|&i| p.state[i].is_moving())
        .map(|i| p.x[i][2])
        .collect();
    if z.is_empty() {
        return 0.0;
    }
    z.sort_by(f64::total_cmp);
    z[((z.len() - 1) as f64 * 0.95).round() as usize] + 0.5 * d
}

/// `discharge.csv`: one row per check that counted new beads (time since the release, total).
fn write_discharge(path: &Path, t_release: Option<f64>, rows: &[(f64, usize)]) -> Result<()> {
    let mut s = String::from("time_s,time_since_release_s,discharged\n");
    let tr = t_release.unwrap_or(0.0);
    for (t, n) in rows {
        s.push_str(&format!("{t},{},{n}\n", t - tr));
    }
    atomic_write(path, s.as_bytes())?;
    Ok(())
}
