//! Coupled physics and bookkeeping (the cheap versions of `jamflow validate coupling`).

use jamflow_coupling::config::{CfdStep, CouplingConfig};
use jamflow_coupling::coupler::{plan_steps, PlanInput};
use jamflow_coupling::drag::DragLawName;
use jamflow_coupling::validate::{momentum_run, packed_bed, settling_sphere, settling_system};

#[test]
fn packed_bed_pressure_gradient_matches_syamlal_obrien_to_1_percent_and_ergun_to_3() {
    let r = packed_bed(0.2, 40).unwrap();
    assert!((r.dpdx / r.so - 1.0).abs() < 0.01, "{r:?}");
    assert!((r.dpdx / r.ergun - 1.0).abs() < 0.03, "{r:?}");
    assert!(
        (r.phi_f - (1.0 - std::f64::consts::PI / 6.0)).abs() < 1e-3,
        "{r:?}"
    );
}

#[test]
fn momentum_identity_holds_to_round_off_while_particles_fall_collide_and_settle() {
    let (worst, steps, fmax, contacts) = momentum_run(40, 0.07).unwrap();
    assert!(steps > 100);
    assert!(fmax > 1e-5, "drag must act: {fmax}");
    assert!(contacts > 0, "particles must touch");
    assert!(worst < 1e-12, "mismatch {worst}");
}

#[test]
fn coupled_run_is_bit_identical_for_one_and_two_threads_and_on_rerun() {
    let run = |threads| {
        let mut s = settling_system(40, threads).unwrap();
        for _ in 0..60 {
            s.step().unwrap();
        }
        let mut by_id: Vec<(u64, [f64; 3], [f64; 3])> = (0..s.dem.state.p.len())
            .map(|i| (s.dem.state.p.id[i], s.dem.state.p.x[i], s.dem.state.p.v[i]))
            .collect();
        by_id.sort_by_key(|r| r.0);
        let p: Vec<u64> = s.fluid.pressure().iter().map(|v| v.to_bits()).collect();
        (by_id, p)
    };
    let a = run(1);
    let b = run(2);
    let c = run(1);
    assert!(a == b, "1 vs 2 threads differ");
    assert!(a == c, "rerun differs");
}

#[test]
fn sphere_settles_at_the_schiller_naumann_terminal_velocity() {
    let (v, pred) = settling_sphere(1e-3, DragLawName::SchillerNaumann, 1e-3, 2e-3, 0.12).unwrap();
    assert!((v / pred - 1.0).abs() < 0.03, "v = {v}, prediction {pred}");
}

fn plan_input() -> PlanInput {
    PlanInput {
        dem_dt: None,
        dem_dt_max: 2e-6,
        velocity: [2.4, 0.3, 0.3],
        h: [1e-3, 8e-4, 8e-4],
        max_courant: 0.5,
        response_time: 3.5e-3,
    }
}

#[test]
fn automatic_coupling_step_is_an_integer_multiple_within_the_courant_target() {
    let cfg = CouplingConfig::default();
    let p = plan_steps(&cfg, plan_input()).unwrap();
    assert_eq!(p.dt_cfd, p.substeps as f64 * p.dt_dem);
    assert!(p.courant_estimate <= cfg.courant_target + 1e-12);
    assert!(((p.substeps + 1) as f64 * p.dt_dem) * 2.4 / 1e-3 > cfg.courant_target);
    assert_eq!(p.force_interval, p.substeps);
}

#[test]
fn steps_that_break_the_courant_limit_or_are_not_integer_multiples_are_refused() {
    let cfg = CouplingConfig {
        dt_cfd: CfdStep::Value(3e-4),
        ..CouplingConfig::default()
    };
    let e = plan_steps(&cfg, plan_input()).unwrap_err();
    assert_eq!(e.0, "coupling.dt_cfd");
    assert!(e.1.contains("Courant"), "{}", e.1);
    let cfg = CouplingConfig {
        dt_cfd: CfdStep::Value(1.05e-5),
        ..CouplingConfig::default()
    };
    let mut inp = plan_input();
    inp.dem_dt = Some(2e-6);
    let e = plan_steps(&cfg, inp).unwrap_err();
    assert!(e.1.contains("integer multiple"), "{}", e.1);
    // a fixed Δt_CFD with automatic DEM step: n rounds up so that Δt_DEM stays below the rule
    let cfg = CouplingConfig {
        dt_cfd: CfdStep::Value(1.05e-5),
        ..CouplingConfig::default()
    };
    let p = plan_steps(&cfg, plan_input()).unwrap();
    assert_eq!(p.substeps, 6);
    assert!(p.dt_dem <= 2e-6);
}

#[test]
fn a_force_interval_longer_than_the_particle_response_time_is_refused() {
    let cfg = CouplingConfig {
        dt_cfd: CfdStep::Value(1e-4),
        ..CouplingConfig::default()
    };
    let mut inp = plan_input();
    inp.velocity = [0.1, 0.0, 0.0];
    inp.response_time = 5e-5;
    let e = plan_steps(&cfg, inp).unwrap_err();
    assert_eq!(e.0, "coupling.force_interval");
}

#[test]
fn fluid_is_sub_cycled_when_the_flow_outgrows_the_coupling_step_and_stops_on_courant_without() {
    // a flow 0.9 h/Δt_CFD fast (Courant 0.9 over one coupling step, limit 0.5, target 0.4)
    let make = |subcycling: bool| {
        let mut s = settling_system(40, 1).unwrap();
        s.cfg.fluid_subcycling = subcycling;
        let u = 0.9 * s.fluid.grid().h[2] / s.plan.dt_cfd;
        s.fluid.set_velocity(|_| [0.0, 0.0, u]);
        s
    };
    let mut s = make(true);
    let (t0, dt) = (s.time(), s.plan.dt_cfd);
    let substeps = s.plan.substeps;
    let dem_steps = s.dem.state.step;
    s.step().unwrap();
    assert_eq!(s.split.fluid_subcycled_steps, 1);
    assert_eq!(s.split.max_fluid_subcycles, 3, "m = ceil(0.9 / 0.4)");
    assert!(
        s.fluid.last_stats().courant <= 0.31,
        "each fluid sub-step at Co 0.3"
    );
    // the coupling interval and the DEM are unchanged, and so is the fluid's step afterwards
    assert!(
        (s.time() - t0 - dt).abs() < 1e-12 * dt,
        "{} vs {dt}",
        s.time() - t0
    );
    assert_eq!(s.dem.state.step - dem_steps, substeps);
    assert_eq!(s.fluid.config().numerics.dt, dt);
    for _ in 0..5 {
        let st = s.step().unwrap();
        assert!(st.momentum_mismatch < 1e-10, "{}", st.momentum_mismatch);
    }
    let mut s = make(false);
    let e = match s.step() {
        Ok(_) => panic!("Courant 0.9 > 0.5 must stop the run"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("Courant"), "{e}");
}
