//! `jamflow validate coupling` and `jamflow bench coupled`.

use anyhow::Result;
use jamflow_core::Check;
use jamflow_coupling::orifice::{bench_coupled, OrificeSetup};

/// The coupling suite: V7, V8, V9, V14, V17 and the momentum identity.
pub fn validate(quick: bool) -> Vec<Check> {
    jamflow_coupling::validate::checks(quick)
}

/// The paper's duct with 1386 moving particles (φ0 = 0.28, d = 1 mm, U_b = 0.1 m/s) and the fixed
/// lining: DEM, CFD and coupling seconds per simulated second against the DEM alone.
pub fn bench(steps: Option<usize>, threads: &str, json: bool) -> Result<i32> {
    let steps = steps.unwrap_or(100) as u64;
    let mut rows = Vec::new();
    for t in threads.split(',') {
        let t: usize = t
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--threads: '{t}' is not a number"))?;
        let setup = OrificeSetup {
            threads: t,
            ..OrificeSetup::default()
        };
        let b = bench_coupled(&setup, 10, steps).map_err(|e| anyhow::anyhow!("{e}"))?;
        if !json {
            println!(
                "coupled orifice duct, {} moving + {} fixed particles, {} cells, {} thread(s): dt_cfd {:.3e} s = {} x dt_dem {:.3e} s, {} coupling steps",
                b.moving_particles, b.fixed_particles, b.fluid_cells, b.threads, b.dt_cfd, b.substeps, b.dt_dem, b.coupling_steps
            );
            println!(
                "  wall s per simulated s: DEM {:.1}, CFD {:.1}, coupling {:.1}, total {:.1}; DEM alone {:.1}",
                b.dem_s_per_sim_s, b.cfd_s_per_sim_s, b.coupling_s_per_sim_s, b.total_s_per_sim_s, b.dem_only_s_per_sim_s
            );
            println!(
                "  coupling share {:.1} % (target <= 20 %), coupled / DEM-only {:.2} (target <= 1.3)",
                100.0 * b.coupling_fraction,
                b.coupled_over_dem_only
            );
            println!(
                "  neighbour-list builds per coupling step: {:.2} coupled, {:.2} DEM alone",
                b.rebuilds_per_coupling_step, b.dem_only_rebuilds_per_coupling_step
            );
        }
        rows.push(b);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(0)
}

/// `jamflow bench trial`: the R = 2.4, φ0 = 0.28, U_b = 0.1 m/s trial over the full T_obs = 2 s
/// (no early stop): wall time, DEM / CFD / coupling split, particle-steps per second.
pub fn bench_trial(threads: &str, json: bool, observation: Option<f64>) -> Result<i32> {
    let t: usize = threads
        .split(',')
        .next()
        .unwrap_or("0")
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("--threads: not a number"))?;
    let mut tc = jamflow_sim::validate_jamming::template();
    tc.run.name = "bench_trial".into();
    tc.trial.stop = jamflow_io::trial::StopRule::Observation;
    if let Some(o) = observation {
        tc.trial.observation = o;
    }
    let dir = std::env::temp_dir().join(format!("jamflow-bench-trial-{}", std::process::id()));
    let threads = if t == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        t
    };
    let wall = std::time::Instant::now();
    let s = jamflow_sim::validate_jamming::run_into(&tc, &dir, "trial", threads)?;
    let total = wall.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let row = serde_json::json!({
        "trial": "R = 2.4, phi0 = 0.28, U_b = 0.1 m/s, d = 1 mm, no early stop",
        "simulated_s": s["time_s"],
        "wall_s": total,
        "target_wall_s": 180.0,
        "dem_s": s["dem_s"], "cfd_s": s["cfd_s"], "coupling_s": s["coupling_s"],
        "particle_steps_per_s": s["particle_steps_per_s"],
        "moving_particles": s["moving_particles"], "fixed_particles": s["fixed_particles"],
        "dt_dem_s": s["dt_dem_s"], "dt_cfd_s": s["dt_cfd_s"], "threads": threads,
        "jammed": s["jammed"],
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&row)?);
    } else {
        println!(
            "bench trial ({} threads): {:.4} s simulated in {:.1} s wall (target <= 180 s); DEM {:.1} s, CFD {:.1} s, coupling {:.1} s; {:.3e} moving particle-steps/s",
            threads,
            s["time_s"].as_f64().unwrap_or(f64::NAN),
            total,
            s["dem_s"].as_f64().unwrap_or(f64::NAN),
            s["cfd_s"].as_f64().unwrap_or(f64::NAN),
            s["coupling_s"].as_f64().unwrap_or(f64::NAN),
            s["particle_steps_per_s"].as_f64().unwrap_or(f64::NAN)
        );
    }
    Ok(0)
}
