//! `jamflow validate cfd` and `jamflow bench cfd` (fluid solver, issue 3).

use std::path::PathBuf;
use std::time::Instant;

use jamflow_core::Check;
use jamflow_fluid::cases::{self, orifice_dp, v11_expected_dp, v11_fully_developed_dp};
use jamflow_fluid::{
    profile, Bc, Boundaries, Convection, FluidConfig, FluidSolver, GridConfig, InletConfig,
    InletProfile, Numerics, Physics,
};
use jamflow_geom::PipeShape;
use serde_json::json;

/// Options of `jamflow bench cfd`.
#[derive(Debug, Clone)]
pub struct CfdBenchOptions {
    /// `--grid NXxNYxNZ`: run only this grid (default: both anchor grids); `--grid orifice`: the
    /// step-cost benchmark on the paper's orifice grid (single phase and moving φ_f).
    pub grid: Option<String>,
    /// `--vs-openfoam`: also run icoFoam on the same case in the same invocation.
    pub vs_openfoam: bool,
    /// `--json`: print a JSON array, one object per grid.
    pub json: bool,
    /// `--anchors DIR` (default `../shared/anchors`).
    pub anchors: PathBuf,
    /// `--steps N` override (default 1000).
    pub steps: Option<usize>,
}

fn at_least(id: &str, quantity: &str, measured: f64, bound: f64) -> Check {
    Check::boolean(
        id,
        quantity,
        json!(format!(">= {bound}")),
        json!(measured),
        measured.is_finite() && measured >= bound,
    )
}

fn report(id: &str, quantity: &str, measured: f64) -> Check {
    Check::boolean(
        id,
        quantity,
        json!("reported"),
        json!(measured),
        measured.is_finite(),
    )
}

fn guard<F: FnOnce() -> anyhow::Result<Vec<Check>>>(id: &str, f: F) -> Vec<Check> {
    match f() {
        Ok(c) => c,
        Err(e) => vec![Check::failed(id, "run", format!("{e:#}"))],
    }
}

/// Run the CFD validation suite; every check is reported, failures included.
pub fn validate(quick: bool) -> anyhow::Result<Vec<Check>> {
    let mut out = Vec::new();
    // V10: developed square duct.
    out.extend(guard("V10-run", || {
        let exact_ratio = profile::square_duct_umax_ratio();
        let exact_fre = profile::duct_darcy_f_re(1.0, 1.0);
        let mut e_fre = Vec::new();
        let mut e_r = Vec::new();
        let mut res = Vec::new();
        for n in [9, 18, 36] {
            let d = cases::square_duct_developed(n)?;
            let fre = 2.0 / d.mean_velocity;
            e_fre.push(fre / exact_fre - 1.0);
            e_r.push(d.umax_ratio / exact_ratio - 1.0);
            res.push((n, d.umax_ratio, fre));
        }
        let (_, r36, f36) = res[2];
        let o_f = cases::observed_order(&e_fre);
        let o_r = cases::observed_order(&e_r);
        Ok(vec![
            Check::numeric("V10-umax-ratio", "u_max/u_mean at 36x36 cells", 2.0963, r36, 0.01 * 2.0963)
                .with_note(format!("series value {exact_ratio:.5}; periodic-x duct at fixed dp/dx, 9/18/36: {:.5} {:.5} {:.5}", res[0].1, res[1].1, res[2].1)),
            Check::numeric("V10-fRe", "Darcy f*Re at 36x36 cells", 56.91, f36, 0.5691)
                .with_note(format!("9/18/36: {:.4} {:.4} {:.4}", res[0].2, res[1].2, res[2].2)),
            at_least("V10-order", "observed order of the f*Re error over 9, 18, 36 cells", o_f, 1.8)
                .with_note(format!("relative errors {:.3e} {:.3e} {:.3e}; u_max/u_mean error order {o_r:.2}", e_fre[0], e_fre[1], e_fre[2])),
            Check::at_most("V10-error-9x9", "relative f*Re error at 9x9 cells (report; expect a few %)", e_fre[0].abs(), 0.05)
                .with_note(format!("u_max/u_mean error at 9x9: {:.3e}", e_r[0])),
        ])
    }));
    // Circular pipe through embedded boundaries.
    out.extend(guard("pipe-eb", || {
        let qe = cases::hagen_poiseuille_q();
        let mut errs = Vec::new();
        for n in [8, 16, 32] {
            errs.push(cases::pipe_embedded(n)?.flow_rate / qe - 1.0);
        }
        let o = cases::observed_order(&errs);
        Ok(vec![
            Check::numeric(
                "pipe-eb",
                "Q / Q_Hagen-Poiseuille at 16 cells across D",
                1.0,
                1.0 + errs[1],
                0.02,
            )
            .with_note(format!(
                "errors at 8/16/32 cells: {:.3e} {:.3e} {:.3e}",
                errs[0], errs[1], errs[2]
            )),
            at_least(
                "pipe-eb",
                "observed order of the flow-rate error over 8, 16, 32 cells (least squares)",
                o,
                1.5,
            )
            .with_note(format!(
                "pairwise orders {:.2}, {:.2}",
                (errs[0] / errs[1]).abs().log2(),
                (errs[1] / errs[2]).abs().log2()
            )),
        ])
    }));
    // V12 mass conservation.
    out.extend(guard("V12-run", || {
        let tol = 1e-10;
        let (mi, md) = cases::mass_conservation(if quick { 20 } else { 60 }, tol)?;
        Ok(vec![
            Check::at_most("V12-mass", "max over steps of |in - out| / inflow", mi, 1e-8)
                .with_note(format!("paper orifice grid, U_b = 0.1, moving phi_s blob; pressure solver: OpenFOAM-normalised residual 1e-6 and sum|continuity residual| <= {tol:e} x inflow")),
            Check::at_most("V12-mixture", "max over steps and cells of |div(phi_s U_s + phi_f U_f)| V_c / inflow", md, 1e-8)
                .with_note("prescribed moving phi_f (Gaussian blob, peak phi_s 0.4) and sheared/oscillating U_s"),
        ])
    }));
    // V13 inlet profile.
    out.extend(guard("V13-run", || {
        let steps = if quick { 150 } else { 300 };
        let (me, r40, r45) = cases::inlet_development(2, InletProfile::SquareDuctExact, steps)?;
        let (_, _, u45) = cases::inlet_development(2, InletProfile::Uniform, steps)?;
        let (me1, r40_1, r45_1) = cases::inlet_development(1, InletProfile::SquareDuctExact, steps)?;
        Ok(vec![
            Check::at_most("V13-inlet-mean", "|mean of imposed exact profile / U_b - 1|", me.abs().max(me1.abs()), 1e-6),
            Check::numeric("V13-developed-40mm", "u_max/u_mean at x = 40 mm, exact inlet, 2x paper grid (18x18 across)", 2.0963, r40, 0.01 * 2.0963)
                .with_note(format!("{steps} steps after filling the duct with the inlet profile; paper grid (9x9): {r40_1:.4} at 40 mm, {r45_1:.4} at 45 mm")),
            report("V13-exact-45mm", "u_max/u_mean at x = 45 mm, exact inlet (contraction pull; not judged)", r45),
            report("V13-uniform-45mm", "u_max/u_mean at x = 45 mm, uniform inlet (developed: 2.0963)", u45)
                .with_note(format!("{:.1} % below developed", 100.0 * (1.0 - u45 / 2.0963))),
        ])
    }));
    // MMS
    out.extend(guard("mms-vans", || {
        let ns: &[usize] = if quick { &[16, 32] } else { &[16, 32, 64] };
        let mut e = Vec::new();
        for &n in ns {
            e.push(cases::mms_vans(n)?);
        }
        let o = cases::observed_order(&e);
        Ok(vec![at_least(
            "mms-vans",
            "observed order of the RMS velocity error (manufactured VANS, non-uniform phi_f)",
            o,
            1.8,
        )
        .with_note(format!(
            "n = {ns:?}: RMS errors {}",
            e.iter()
                .map(|x| format!("{x:.3e}"))
                .collect::<Vec<_>>()
                .join(" ")
        ))])
    }));
    // Darcy
    out.extend(guard("darcy", || {
        let (m, x) = cases::darcy(0.5, 1e4, 0.01)?;
        Ok(vec![Check::numeric(
            "darcy",
            "dp/dx (Pa/m), phi_f = 0.5, S = -K U_f, K = 1e4 kg/m^3/s, U = 0.01 m/s",
            x,
            m,
            1e-6 * x.abs(),
        )])
    }));
    // Orifice ΔP
    for shape in [PipeShape::Circle, PipeShape::Square] {
        let name = match shape {
            PipeShape::Circle => "circle",
            PipeShape::Square => "square",
        };
        for ub in [0.05, 0.1, 0.15, 0.2, 0.25, 0.3] {
            let id = "orifice-dp";
            out.extend(guard(id, || {
                let r = orifice_dp(1, ub, shape, Convection::LimitedLinear, 3.0)?;
                let (e, vo, re) = v11_expected_dp(ub, shape);
                // below Re_o = 2300 the expectation uses the developing (entrance-region) laminar
                // friction; the fully developed one, the letter of V11, is reported beside it
                let friction = if re < 2300.0 {
                    let fd = v11_fully_developed_dp(ub, shape);
                    format!(
                        "laminar pipe friction of the developing entrance region (Shah 1978); with the fully developed f = fRe/Re of V11's letter the expectation is {fd:.1} Pa ({:+.0} %)",
                        100.0 * (r.dp_mean / fd - 1.0)
                    )
                } else {
                    "Blasius pipe friction".to_string()
                };
                Ok(vec![Check::numeric(id, &format!("dP from x = 45 mm to the outlet (Pa), paper grid, {name} pipe, U_b = {ub} m/s"), e, r.dp_mean, 0.4 * e).with_note(format!(
                    "V_o = {vo:.3} m/s, Re_o = {re:.0}; time average over the 2nd half of 3 pipe transits ({} steps, dt = {:.2e} s), std {:.1} Pa; limitedLinear (TVD) convection; {friction}",
                    r.steps, r.dt, r.dp_std
                ))])
            }));
        }
        if !quick {
            let id = "orifice-dp";
            out.extend(guard(id, || {
                let r1 = orifice_dp(1, 0.1, shape, Convection::LimitedLinear, 3.0)?;
                let r2 = orifice_dp(2, 0.1, shape, Convection::LimitedLinear, 3.0)?;
                Ok(vec![report(
                    id,
                    &format!("dP(45 mm -> outlet) at 2x refinement, {name} pipe, U_b = 0.1 (Pa)"),
                    r2.dp_mean,
                )
                .with_note(format!(
                    "1x: {:.1} Pa, 2x: {:.1} Pa (std {:.1}); 4x in docs/validation-cfd.md",
                    r1.dp_mean, r2.dp_mean, r2.dp_std
                ))])
            }));
        }
    }
    Ok(out)
}

/// CPU time of this process in seconds from /proc/self/schedstat (Linux), if available. icoFoam's
/// `ExecutionTime` is CPU time too, so the ratio compares like with like on a shared machine.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn parse_grid(s: &str) -> anyhow::Result<[usize; 3]> {
    let v: Vec<usize> = s
        .split('x')
        .map(|t| t.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--grid must look like 50x9x9, got '{s}'"))?;
    if v.len() != 3 || v.contains(&0) {
        anyhow::bail!("--grid must look like 50x9x9, got '{s}'");
    }
    Ok([v[0], v[1], v[2]])
}

/// The anchor duct: 50 x 7.2 x 7.2 mm, uniform inlet 0.1 m/s, outlet p = 0, walls, dt = 1e-4 s,
/// PISO 2 correctors, p tolerance 1e-6 (relTol 0.05, final 0), U tolerance 1e-5, central convection.
pub fn anchor_config(n: [usize; 3]) -> FluidConfig {
    let mut num = Numerics::with_dt(1e-4);
    num.p_tolerance = 1e-6;
    num.p_rel_tol = 0.05;
    num.u_tolerance = 1e-5;
    num.n_correctors = 2;
    FluidConfig {
        grid: GridConfig {
            cells: n,
            size: [0.05, 0.0072, 0.0072],
            origin: [0.0; 3],
        },
        boundaries: Boundaries {
            x_min: Bc::Inlet(InletConfig {
                profile: InletProfile::Uniform,
                mean_velocity: Some(0.1),
                mean_velocity_table: None,
            }),
            x_max: Bc::Outlet { pressure: 0.0 },
            ..Default::default()
        },
        physics: Physics::default(),
        numerics: num,
        solid: None,
    }
}

fn run_openfoam(
    anchors: &std::path::Path,
    n: [usize; 3],
    steps: usize,
) -> anyhow::Result<(f64, f64)> {
    let case = anchors.join("openfoam").join("duct");
    if !case.is_dir() {
        anyhow::bail!("OpenFOAM anchor case not found at {}", case.display());
    }
    let tmp = std::env::temp_dir().join(format!(
        "jamflow-foam-{}-{}x{}x{}",
        std::process::id(),
        n[0],
        n[1],
        n[2]
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    let end = steps as f64 * 1e-4;
    let script = format!(
        "set -e; cp -r '{case}' '{tmp}'; cd '{tmp}'; sed -i 's/@NX@/{}/g; s/@NY@/{}/g; s/@NZ@/{}/g' system/blockMeshDict; \
         sed -i 's/^endTime .*/endTime {end};/; s/^writeInterval .*/writeInterval {steps};/' system/controlDict; \
         RC=$(dpkg -L openfoam | grep '/etc/bashrc$' | head -1); set +eu; . \"$RC\" >/dev/null 2>&1; set -e; \
         blockMesh > log.blockMesh 2>&1; icoFoam > log.solver 2>&1",
        n[0],
        n[1],
        n[2],
        case = case.display(),
        tmp = tmp.display()
    );
    let t0 = Instant::now();
    let st = std::process::Command::new("bash")
        .arg("-c")
        .arg(&script)
        .status()?;
    let wall = t0.elapsed().as_secs_f64();
    if !st.success() {
        anyhow::bail!(
            "icoFoam run failed (see {}/log.*); is the Debian openfoam package installed?",
            tmp.display()
        );
    }
    let log = std::fs::read_to_string(tmp.join("log.solver"))?;
    let ex: Vec<f64> = log
        .lines()
        .filter_map(|l| l.strip_prefix("ExecutionTime = "))
        .filter_map(|r| r.split_whitespace().next()?.parse().ok())
        .collect();
    let _ = std::fs::remove_dir_all(&tmp);
    let total = ex
        .last()
        .copied()
        .ok_or_else(|| anyhow::anyhow!("no ExecutionTime in the icoFoam log"))?;
    Ok((total / ex.len() as f64, wall))
}

/// `jamflow bench cfd --grid orifice`: [`jamflow_fluid::bench::orifice_bench`] (wall clock of
/// `FluidSolver::step` only, single phase and moving φ_f stepped alternately in chunks of 20).
fn bench_orifice(opts: &CfdBenchOptions) -> anyhow::Result<()> {
    if opts.vs_openfoam {
        anyhow::bail!("--vs-openfoam is not available for --grid orifice");
    }
    let b = jamflow_fluid::bench::orifice_bench(100, opts.steps.unwrap_or(1000), 20)?;
    if opts.json {
        println!("{}", serde_json::to_string_pretty(&vec![&b])?);
    } else {
        println!(
            "cfd bench orifice: {} cells, {} steps (after {} warm-up), single phase {:.3} ms/step (p iters/step {:.2}, u {:.2}), moving phi_f {:.3}..{:.3} {:.3} ms/step (p iters/step {:.2}, u {:.2})",
            b.cells,
            b.steps,
            b.warmup_steps,
            b.single_ms_per_step,
            b.single_p_iterations_per_step,
            b.single_u_iterations_per_step,
            b.moving_phi_f_range[0],
            b.moving_phi_f_range[1],
            b.moving_ms_per_step,
            b.moving_p_iterations_per_step,
            b.moving_u_iterations_per_step
        );
    }
    Ok(())
}

/// Run the CFD benchmark.
pub fn bench(opts: &CfdBenchOptions) -> anyhow::Result<()> {
    if opts.grid.as_deref() == Some("orifice") {
        return bench_orifice(opts);
    }
    let grids: Vec<[usize; 3]> = match &opts.grid {
        Some(g) => vec![parse_grid(g)?],
        None => vec![[50, 9, 9], [200, 36, 36]],
    };
    let steps = opts.steps.unwrap_or(1000);
    let mut rows = Vec::new();
    for n in grids {
        let mut s = FluidSolver::new(anchor_config(n))?;
        let cells = n[0] * n[1] * n[2];
        let (mut pit, mut uit) = (0usize, 0usize);
        let t0 = Instant::now();
        let c0 = cpu_seconds();
        for _ in 0..steps {
            let st = s.step()?;
            pit += st.p_iterations.iter().sum::<usize>();
            uit += st.u_iterations.iter().sum::<usize>();
        }
        let wall = t0.elapsed().as_secs_f64();
        let cpu = match (c0, cpu_seconds()) {
            (Some(a), Some(b)) if b > a => Some(b - a),
            _ => None,
        };
        let secs = cpu.unwrap_or(wall);
        let sps = secs / steps as f64;
        let mut row = json!({
            "grid": format!("{}x{}x{}", n[0], n[1], n[2]),
            "cells": cells,
            "steps": steps,
            "seconds_per_step": sps,
            "cell_steps_per_second": cells as f64 * steps as f64 / secs,
            "threads": 1,
            "time_basis": if cpu.is_some() { "process CPU time (as icoFoam ExecutionTime)" } else { "wall clock" },
            "wall_seconds_per_step": wall / steps as f64,
            "p_iterations_per_step": pit as f64 / steps as f64,
            "u_iterations_per_step": uit as f64 / steps as f64,
            "p_preconditioner": "multigrid",
            "final_mass_imbalance": s.last_stats().mass_imbalance,
        });
        if opts.vs_openfoam {
            match run_openfoam(&opts.anchors, n, steps) {
                Ok((of, wall)) => {
                    row["openfoam_seconds_per_step"] = json!(of);
                    row["openfoam_wall_seconds"] = json!(wall);
                    row["ratio_vs_openfoam"] = json!(sps / of);
                }
                Err(e) => row["openfoam_error"] = json!(format!("{e:#}")),
            }
        }
        if !opts.json {
            println!(
                "cfd bench {}: {} cells, {} steps, {:.3e} s/step, {:.3e} cell-steps/s, p iters/step {:.1}{}",
                row["grid"].as_str().unwrap_or(""),
                cells,
                steps,
                sps,
                cells as f64 / sps,
                pit as f64 / steps as f64,
                match (row.get("openfoam_seconds_per_step"), row.get("ratio_vs_openfoam")) {
                    (Some(o), Some(r)) => format!(", icoFoam {:.3e} s/step, ratio {:.3}", o.as_f64().unwrap_or(f64::NAN), r.as_f64().unwrap_or(f64::NAN)),
                    _ => row.get("openfoam_error").map(|e| format!(", openfoam: {e}")).unwrap_or_default(),
                }
            );
        }
        rows.push(row);
    }
    if opts.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}
