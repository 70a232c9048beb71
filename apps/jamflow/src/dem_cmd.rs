//! `jamflow run`, `jamflow validate dem` and `jamflow bench dem`.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result};
use jamflow_core::Check;
use jamflow_dem::packing::{pack, radii_for_fraction, PackingOptions, PackingRegion};
use jamflow_dem::validate;

/// `jamflow run CASE`.
pub fn run(
    case_path: &Path,
    out: Option<PathBuf>,
    restart: Option<PathBuf>,
    threads: Option<usize>,
    stop_at: Option<f64>,
    quiet: bool,
    check: bool,
) -> Result<i32> {
    let text = std::fs::read_to_string(case_path)
        .with_context(|| format!("{}: cannot read case file", case_path.display()))?;
    let file = case_path.display().to_string();
    if jamflow_io::is_silo(&text) {
        return crate::silo_cmd::run(
            case_path, &text, out, restart, threads, stop_at, quiet, check,
        );
    }
    if jamflow_io::is_trial(&text) {
        return trial(
            case_path, &text, &file, out, restart, threads, stop_at, quiet, check,
        );
    }
    let case = jamflow_io::parse_case(&text, &file)?;
    let dir = case_path.parent().unwrap_or(Path::new("."));
    let built = jamflow_sim::build(&case, &file, dir)?;
    eprintln!(
        "{}: {} particles ({} moving), dt = {:.4e} s (max {:.4e}, t0 = {:.4e} s, N_c = {}), damping {}, skin {:.3e} m",
        case.run.name,
        built.particles.len(),
        built.particles.n_moving(),
        built.params.dt,
        built.dt_max,
        built.t0,
        case.run.collision_steps,
        built.damping_mode,
        built.params.skin
    );
    for pk in &built.packings {
        eprintln!(
            "  packing group {}: {} spheres, phi {:.4} (target {:.4}), max overlap {:.2e} d, {}",
            pk.group,
            pk.particles,
            pk.achieved_phi,
            pk.target_phi,
            pk.max_overlap_over_d,
            pk.method
        );
    }
    if check {
        return Ok(0);
    }
    let opts = jamflow_sim::RunOptions {
        out,
        restart,
        threads,
        stop_at,
        quiet,
    };
    let o = if case.fluid.is_some() {
        jamflow_sim::run_coupled(&case, case_path, &text, built, &opts)?
    } else {
        jamflow_sim::run_case(&case, case_path, &text, built, &opts)?
    };
    match &o.error {
        Some(e) => {
            eprintln!(
                "run failed: {e}\n(final frame, checkpoint and summary written to {})",
                o.out_dir.display()
            );
            Ok(3)
        }
        None => {
            eprintln!(
                "{}: {} steps, t = {:.6} s; results in {}",
                o.status,
                o.steps,
                o.time,
                o.out_dir.display()
            );
            Ok(0)
        }
    }
}

/// `jamflow run TRIAL.toml`: one orifice trial (a case with a `[trial]` table).
#[allow(clippy::too_many_arguments)]
fn trial(
    case_path: &Path,
    text: &str,
    file: &str,
    out: Option<PathBuf>,
    restart: Option<PathBuf>,
    threads: Option<usize>,
    stop_at: Option<f64>,
    quiet: bool,
    check: bool,
) -> Result<i32> {
    let tc = jamflow_io::parse_trial(text, file)?;
    if check {
        let case = jamflow_sim::trial::trial_to_case(&tc)?;
        let dir = case_path.parent().unwrap_or(Path::new("."));
        let built = jamflow_sim::build(&case, file, dir)?;
        eprintln!(
            "{}: trial, d = {:.4e} m, {} particles ({} moving), T_journey = {:.4} s, T_obs = {:.4} s",
            tc.run.name,
            tc.trial.diameter(),
            built.particles.len(),
            built.particles.n_moving(),
            tc.trial.t_journey(),
            tc.trial.t_obs()
        );
        return Ok(0);
    }
    let opts = jamflow_sim::RunOptions {
        out,
        restart,
        threads,
        stop_at,
        quiet,
    };
    let o = jamflow_sim::trial::run_trial(&tc, case_path, text, &opts)?;
    match &o.error {
        Some(e) => {
            eprintln!(
                "trial failed: {e}\n(final frames and summary written to {})",
                o.out_dir.display()
            );
            Ok(3)
        }
        None => {
            eprintln!(
                "{}: t = {:.4} s; results in {}",
                o.status,
                o.time,
                o.out_dir.display()
            );
            Ok(0)
        }
    }
}

/// Packing checks in the paper's duct (50 × 7.2 × 7.2 mm, x periodic, y/z walls, d = 1 mm).
pub fn packing_check(id: &str, phi: f64) -> Check {
    let region = PackingRegion::new([0.0; 3], [0.05, 0.0072, 0.0072], [true, false, false]);
    let radii = radii_for_fraction(&region, 1e-3, phi);
    let t = std::time::Instant::now();
    match pack(
        &region,
        &radii,
        &[],
        &PackingOptions {
            seed: 42,
            ..Default::default()
        },
    ) {
        Ok(p) => {
            let inside = p
                .centres
                .iter()
                .zip(&p.radii)
                .all(|(c, r)| (1..3).all(|a| c[a] - r >= -1e-12 && c[a] + r <= 0.0072 + 1e-12));
            let pass =
                (p.achieved_phi - phi).abs() <= 0.002 && p.max_overlap_over_d < 0.01 && inside;
            Check::boolean(
                id,
                &format!("solid fraction and max overlap/d of a seeded packing at phi0 = {phi} in the 50 x 7.2 x 7.2 mm duct"),
                serde_json::json!({"phi": phi, "phi_tolerance": 0.002, "max_overlap_over_d_below": 0.01, "inside_walls": true}),
                serde_json::json!({"phi": p.achieved_phi, "max_overlap_over_d": p.max_overlap_over_d, "inside_walls": inside, "particles": p.centres.len()}),
                pass,
            )
            .with_note(format!("{:?}, {} sweeps, {:.1} s", p.method, p.sweeps, t.elapsed().as_secs_f64()))
        }
        Err(e) => Check::failed(id, "packing", e.to_string()),
    }
}

/// The whole DEM suite.
pub fn validate(quick: bool) -> Vec<Check> {
    let mut c = Vec::new();
    c.extend(validate::v1());
    c.push(validate::timestep_rule());
    c.extend(validate::v3());
    c.extend(validate::v4());
    c.extend(validate::v5());
    c.extend(validate::v6());
    c.extend(validate::lammps_trajectory());
    let (e_steps, m_steps, wrap, det_steps) = if quick {
        (10_000, 5_000, 100_000, 1_000)
    } else {
        (100_000, 20_000, 1_000_000, 4_000)
    };
    c.push(validate::energy_conservation(1000, e_steps));
    c.push(validate::momentum_conservation(1000, m_steps));
    c.push(validate::periodic_wrap(wrap));
    c.push(validate::determinism_threads(3000, det_steps));
    c.push(validate::restart_bitwise(1500, det_steps));
    c.push(packing_check("packing-phi005", 0.05));
    c.push(packing_check("packing-phi030", 0.30));
    c.push(packing_check("packing-phi060", 0.60));
    c
}

const SYSTEMS: [&str; 4] = [
    "phi030_N1485",
    "phi060_N2970",
    "phi030_N30000",
    "phi060_N30000",
];

/// LAMMPS particle-steps/s on the same system: runs `lmp` in a scratch copy of the anchor input.
fn lammps_rate(anchors: &Path, system: &str, steps: u64) -> Result<f64> {
    let tmp = std::env::temp_dir().join(format!("jamflow-lmp-{}-{system}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let input = anchors.join("lammps/in.dem");
    let data = anchors.join(format!("data/{system}.data")).canonicalize()?;
    let out = Command::new("lmp")
        .current_dir(&tmp)
        .env("OMP_NUM_THREADS", "1")
        .args([
            "-in",
            &input.canonicalize()?.display().to_string(),
            "-var",
            "data",
            &data.display().to_string(),
            "-var",
            "nsteps",
            &steps.to_string(),
            "-log",
            "none",
        ])
        .output()
        .context("cannot run `lmp` (install LAMMPS: apt-get install lammps)")?;
    let _ = std::fs::remove_dir_all(&tmp);
    let text = String::from_utf8_lossy(&out.stdout);
    // last "Loop time of T on P procs for N steps with A atoms"
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with("Loop time of"))
        .ok_or_else(|| {
            anyhow::anyhow!(
                "lmp printed no 'Loop time' line: {}",
                String::from_utf8_lossy(&out.stderr)
            )
        })?;
    let tok: Vec<&str> = line.split_whitespace().collect();
    let t: f64 = tok[3].parse()?;
    let n: f64 = tok[8].parse()?;
    let a: f64 = tok[11].parse()?;
    Ok(a * n / t)
}

/// `jamflow bench dem`.
pub fn bench(
    anchors: &Path,
    steps: Option<u64>,
    threads: &str,
    systems: Option<&str>,
    vs_lammps: bool,
    json: bool,
) -> Result<i32> {
    let steps = steps.unwrap_or(20_000);
    let thread_list: Vec<usize> = threads
        .split(',')
        .map(|s| s.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .context("--threads takes numbers, e.g. 1 or 1,2")?;
    let names: Vec<String> = match systems {
        Some(s) => s.split(',').map(|x| x.trim().to_string()).collect(),
        None => SYSTEMS.iter().map(|s| s.to_string()).collect(),
    };
    let mut rows = Vec::new();
    for name in &names {
        let path = anchors.join(format!("data/{name}.data"));
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {} (use --anchors DIR)", path.display()))?;
        for &t in &thread_list {
            let r = validate::bench_system(name, &text, 1000, steps, t)
                .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
            let mut v = serde_json::to_value(&r)?;
            if vs_lammps {
                match lammps_rate(anchors, name, steps) {
                    Ok(l) => {
                        v["lammps_particle_steps_per_s"] = serde_json::json!(l);
                        v["ratio_vs_lammps"] = serde_json::json!(r.particle_steps_per_s / l);
                    }
                    Err(e) => v["lammps_error"] = serde_json::json!(e.to_string()),
                }
            }
            if !json {
                let extra = match (
                    v.get("lammps_particle_steps_per_s"),
                    v.get("ratio_vs_lammps"),
                ) {
                    (Some(l), Some(q)) => format!(
                        "  LAMMPS {:.3e}  ratio {:.2}",
                        l.as_f64().unwrap_or(0.0),
                        q.as_f64().unwrap_or(0.0)
                    ),
                    _ => v
                        .get("lammps_error")
                        .map(|e| format!("  LAMMPS: {e}"))
                        .unwrap_or_default(),
                };
                println!(
                    "{:<14} {:>6} particles {:>6} steps {} thread(s): {:.3e} particle-steps/s, {:.0} B/particle{}",
                    r.system, r.particles, r.steps, r.threads, r.particle_steps_per_s, r.bytes_per_particle, extra
                );
            }
            rows.push(v);
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(0)
}
