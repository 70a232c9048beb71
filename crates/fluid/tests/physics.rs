//! Physics tests of the fluid solver: analytic solutions, convergence orders, conservation.

use jamflow_fluid::cases::*;
use jamflow_fluid::*;
use jamflow_geom::PipeShape;

#[test]
fn square_duct_developed_flow_converges_at_second_order_to_the_series_solution() {
    let er = profile::square_duct_umax_ratio();
    let ef = profile::duct_darcy_f_re(1.0, 1.0);
    let mut e_f = Vec::new();
    let mut e_r = Vec::new();
    for n in [9, 18, 36] {
        let d = square_duct_developed(n).unwrap();
        e_f.push(2.0 / d.mean_velocity / ef - 1.0);
        e_r.push(d.umax_ratio / er - 1.0);
    }
    assert!(
        e_f[2].abs() < 0.01 && e_r[2].abs() < 0.01,
        "36x36 errors {e_f:?} {e_r:?}"
    );
    assert!(
        observed_order(&e_f) >= 1.8,
        "fRe order {}",
        observed_order(&e_f)
    );
    assert!(
        observed_order(&e_r) >= 1.8,
        "umax order {}",
        observed_order(&e_r)
    );
}

#[test]
fn embedded_circular_pipe_gives_hagen_poiseuille_flow_rate() {
    let q = hagen_poiseuille_q();
    let e: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| pipe_embedded(n).unwrap().flow_rate / q - 1.0)
        .collect();
    assert!(e[1].abs() < 0.02, "16 cells: {e:?}");
    assert!(
        observed_order(&e) >= 1.5,
        "order {} from {e:?}",
        observed_order(&e)
    );
}

#[test]
fn mixture_continuity_holds_to_solver_tolerance_with_moving_solid_fraction() {
    let (mi, md) = mass_conservation(8, 1e-10).unwrap();
    assert!(mi < 1e-8, "in-out imbalance {mi}");
    assert!(md < 1e-8, "max mixture divergence {md}");
}

#[test]
fn darcy_drag_gives_the_analytic_pressure_gradient() {
    let (m, x) = darcy(0.5, 1e4, 0.01).unwrap();
    assert!((m / x - 1.0).abs() < 1e-6, "{m} vs {x}");
    let (m, x) = darcy(0.8, 3e3, 0.02).unwrap();
    assert!((m / x - 1.0).abs() < 1e-6, "{m} vs {x}");
}

#[test]
fn manufactured_vans_solution_with_variable_phi_f_converges_at_second_order() {
    let e16 = mms_vans(16).unwrap();
    let e32 = mms_vans(32).unwrap();
    let order = (e16 / e32).log2();
    assert!(order > 1.8, "errors {e16} {e32}, order {order}");
}

#[test]
fn exact_inlet_profile_has_the_prescribed_mean_and_follows_the_time_table() {
    let mut cfg = orifice_config(
        1,
        0.1,
        PipeShape::Circle,
        InletProfile::SquareDuctExact,
        1e-4,
    );
    let s = FluidSolver::new(cfg.clone()).unwrap();
    assert!((s.inlet_imposed_mean(0).unwrap() / 0.1 - 1.0).abs() < 1e-6);
    cfg.boundaries.x_min = Bc::Inlet(InletConfig {
        profile: InletProfile::ParabolaProduct,
        mean_velocity: None,
        mean_velocity_table: Some(vec![[0.0, 0.0], [1e-3, 0.2]]),
    });
    let mut s = FluidSolver::new(cfg).unwrap();
    for _ in 0..5 {
        s.step().unwrap();
    }
    // t = 5e-4 s: mean 0.1 m/s
    assert!(
        (s.inlet_imposed_mean(0).unwrap() / 0.1 - 1.0).abs() < 1e-9,
        "{:?}",
        s.inlet_imposed_mean(0)
    );
}

#[test]
fn square_pipe_orifice_pressure_drop_on_the_paper_grid_is_in_the_v11_band() {
    let r = orifice_dp(1, 0.3, PipeShape::Square, Convection::LimitedLinear, 2.0).unwrap();
    let (e, _, _) = v11_expected_dp(0.3, PipeShape::Square);
    assert!((r.dp_mean / e - 1.0).abs() < 0.4, "dP {} vs {e}", r.dp_mean);
    assert!(r.max_mass_imbalance < 1e-8);
}

fn base_cfg() -> FluidConfig {
    let toml_text = r#"
[grid]
cells = [4, 3, 3]
size = [0.004, 0.003, 0.003]
[boundaries]
x_min = { type = "inlet", profile = "uniform", mean_velocity = 0.01 }
x_max = { type = "outlet" }
[numerics]
dt = 1e-4
"#;
    toml::from_str(toml_text).unwrap()
}

#[test]
fn bad_configurations_and_inputs_give_clear_errors_not_panics() {
    assert!(FluidSolver::new(base_cfg()).is_ok());
    let mut c = base_cfg();
    c.numerics.dt = -1.0;
    assert!(matches!(FluidSolver::new(c), Err(FluidError::Config(_))));
    let mut c = base_cfg();
    c.boundaries.y_min = Bc::Periodic;
    assert!(FluidSolver::new(c)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
        .contains("periodic"));
    let mut c = base_cfg();
    c.grid.cells[1] = 0;
    assert!(FluidSolver::new(c).is_err());
    let unknown = toml::from_str::<FluidConfig>(
        "[grid]\ncells=[1,1,1]\nsize=[1,1,1]\nspacing=3\n[numerics]\ndt=1\n",
    );
    assert!(unknown.is_err());
    let mut s = FluidSolver::new(base_cfg()).unwrap();
    s.inputs_mut().phi_f[0] = 0.0;
    assert!(matches!(s.step(), Err(FluidError::Input { .. })));
    let mut c = base_cfg();
    c.numerics.dt = 1.0; // inlet Courant number 0.01 * 1 / 0.001 = 10
    let mut s = FluidSolver::new(c).unwrap();
    assert!(matches!(s.step(), Err(FluidError::Courant { .. })));
}

#[test]
fn pressure_non_convergence_stops_the_run_with_the_residual_history() {
    let mut c = base_cfg();
    c.numerics.p_tolerance = 1e-300;
    c.numerics.p_max_iter = 2;
    let mut s = FluidSolver::new(c).unwrap();
    match s.step() {
        Err(FluidError::Solve {
            what: "pressure",
            source,
            ..
        }) => {
            assert_eq!(source.history.len(), 3);
            assert!(source.final_residual > 0.0);
        }
        Err(e) => panic!("expected a pressure solve error, got {e}"),
        Ok(_) => panic!("expected a pressure solve error"),
    }
}

#[test]
fn output_files_are_written_and_well_formed() {
    let dir = std::env::temp_dir().join(format!("jamflow-fluid-out-{}", std::process::id()));
    let mut s = FluidSolver::new(base_cfg()).unwrap();
    let mut series = output::VtkSeries::new(&dir, "fluid");
    s.step().unwrap();
    series.write_frame(&s).unwrap();
    s.step().unwrap();
    let f = series.write_frame(&s).unwrap();
    let vtr = std::fs::read_to_string(&f).unwrap();
    assert!(
        vtr.contains("RectilinearGrid")
            && vtr.contains("Name=\"p\"")
            && vtr.contains("cut_fraction")
    );
    // p has 36 values
    let p_block = vtr
        .split("Name=\"p\" NumberOfComponents=\"1\" format=\"ascii\">")
        .nth(1)
        .unwrap();
    let vals: Vec<f64> = p_block
        .split("</DataArray>")
        .next()
        .unwrap()
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(vals.len(), 36);
    let pvd = std::fs::read_to_string(dir.join("fluid.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 2);
    output::write_plane_averages(&dir.join("planes.csv"), &s).unwrap();
    let csv = std::fs::read_to_string(dir.join("planes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    let ux: f64 = csv
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!((ux - 0.01).abs() < 1e-6, "plane-mean u_x {ux}");
    output::write_summary(&dir.join("summary.json"), s.last_stats()).unwrap();
    assert!(std::fs::read_to_string(dir.join("summary.json"))
        .unwrap()
        .contains("mass_imbalance"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn coupled_like_steps_are_bitwise_reproducible() {
    // Two fresh solvers on the orifice benchmark with the moving grain-cloud inputs: the reused
    // buffers, the refreshed multigrid hierarchy and the coarse factorisation keep no hidden state
    // between runs, so the fields agree bit for bit.
    use jamflow_fluid::bench::{orifice_bench_solver, GrainCloud};
    let cloud = GrainCloud::default();
    let run = || {
        let mut s = orifice_bench_solver().unwrap();
        let mut its = Vec::new();
        for k in 0..25 {
            cloud.apply(&mut s, k);
            its.push(s.step().unwrap().p_iterations);
        }
        let mut v = s.pressure().to_vec();
        for a in 0..3 {
            v.extend_from_slice(s.face_velocity(a));
        }
        (v, its)
    };
    let (a, ia) = run();
    let (b, ib) = run();
    assert_eq!(ia, ib);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn piso_without_momentum_predictor_reaches_the_developed_orifice_flow_of_the_predictor() {
    // SediFoam's PISO (the trials' default) skips the momentum solve; at steady state both
    // schemes satisfy the same discrete equations, so on the paper's orifice grid at U_b = 0.1 the
    // developed flow and its pressure drop agree to the solver tolerance, while a single step
    // differs (the predictor is really skipped).
    let run = |predictor: bool, steps: usize| {
        let mut c = jamflow_fluid::bench::orifice_bench_config();
        c.numerics.momentum_predictor = predictor;
        let mut s = FluidSolver::new(c).unwrap();
        extrude_inlet(&mut s, 0.050);
        let mut u_its = 0;
        for _ in 0..steps {
            u_its += s.step().unwrap().u_iterations.iter().sum::<usize>();
        }
        let dp = plane_pressure_at(&s, 0.045) - plane_pressure_at(&s, 0.0715);
        (s.face_velocity(0).to_vec(), dp, u_its)
    };
    let (u1, _, its1) = run(true, 1);
    let (u0, _, its0) = run(false, 1);
    assert!(its1 > 0 && its0 == 0, "{its1} {its0}");
    let du1 = u1
        .iter()
        .zip(&u0)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let (u1, dp1, _) = run(true, 600);
    let (u0, dp0_dev, _) = run(false, 600);
    let umax = u1.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let du = u1
        .iter()
        .zip(&u0)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    eprintln!(
        "one step: max |du| = {du1:.3e} m/s; 600 steps: max |du| / u_max = {:.3e}, dp {dp1:.4} vs {dp0_dev:.4} Pa",
        du / umax
    );
    assert!(du1 > 1e-9, "the first step should differ: {du1:e}");
    assert!(du < 1e-4 * umax, "{du} of {umax}");
    assert!(
        (dp1 - dp0_dev).abs() < 1e-4 * dp1.abs(),
        "{dp1} vs {dp0_dev}"
    );
}

#[test]
fn momentum_rows_assembled_on_a_lent_two_thread_pool_give_bitwise_the_serial_steps() {
    use jamflow_fluid::bench::{orifice_bench_solver, GrainCloud};
    let cloud = GrainCloud::default();
    let run = |pool: Option<std::sync::Arc<rayon::ThreadPool>>| {
        let mut s = orifice_bench_solver().unwrap();
        s.set_pool(pool);
        for k in 0..40 {
            cloud.apply(&mut s, k);
            s.step().unwrap();
        }
        let mut bits: Vec<u64> = s.pressure().iter().map(|v| v.to_bits()).collect();
        for a in 0..3 {
            bits.extend(s.face_velocity(a).iter().map(|v| v.to_bits()));
        }
        bits
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let serial = run(None);
    assert!(serial.iter().any(|&b| f64::from_bits(b) != 0.0));
    assert!(
        serial == run(Some(std::sync::Arc::new(pool))),
        "pool changes the steps"
    );
}
