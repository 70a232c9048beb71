//! Analytic DEM tests (validation targets V1, V3–V6). Each calls the same measuring function as
//! `jamflow validate dem` and asserts every check it returns.

use jamflow_dem::validate;

fn assert_all(checks: Vec<jamflow_core::Check>) {
    for c in &checks {
        assert!(
            c.pass,
            "{} failed: {} expected {} measured {} tol {} {:?}",
            c.id, c.quantity, c.expected, c.measured, c.tolerance, c.note
        );
    }
    assert!(!checks.is_empty());
}

#[test]
fn v1_one_mm_pair_restitution_0_1042_and_contact_time_45_6_us() {
    assert_all(validate::v1());
}

#[test]
fn v1_t0_of_one_mm_pair_is_37_us() {
    assert_all(vec![validate::timestep_rule()]);
}

#[test]
fn v3_restitution_matches_analytic_for_every_paper_diameter_and_contact_type() {
    assert_all(validate::v3());
}

#[test]
fn v4_tangential_force_plateaus_at_mu_times_total_normal_force() {
    assert_all(validate::v4());
}

#[test]
fn v5_sliding_sphere_ends_rolling_at_five_sevenths() {
    assert_all(validate::v5());
}

#[test]
fn v6_hertz_contact_time_and_overlap_match_analytic() {
    assert_all(validate::v6());
}

#[test]
fn trajectory_matches_committed_lammps_reference_to_1e_8_d() {
    let checks = validate::lammps_trajectory();
    for c in &checks {
        eprintln!("{} {} {}", c.id, c.measured, c.pass);
    }
    assert_all(checks);
}

#[test]
fn held_spheres_never_move_and_collide_like_fixed_ones() {
    use jamflow_dem::validate::{open_params, RHO};
    use jamflow_dem::{DemWorld, HookeHistory, Particles, State};
    let run = |state: State| {
        let mut p = Particles::default();
        p.push(
            1,
            [-0.00051, 0.0, 0.0],
            [0.3, 0.0, 0.0],
            [0.0; 3],
            0.5e-3,
            RHO,
            State::Moving,
        );
        p.push(
            2,
            [0.0005, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            0.5e-3,
            RHO,
            state,
        );
        let mut w = DemWorld::new(
            open_params(1e-7, [-0.01; 3], [0.01; 3]),
            HookeHistory::paper_table1(),
            p,
            1,
        );
        w.run(3000).unwrap();
        (
            w.state.p.v[0],
            w.state.p.x[1],
            w.state.p.v[1],
            w.state.p.f[1],
        )
    };
    let (v_fixed, x_fixed, _, _) = run(State::Fixed);
    let (v_held, x_held, v_h, f_h) = run(State::Held);
    assert_eq!(
        v_fixed, v_held,
        "a held sphere has infinite mass in contacts, like a fixed one"
    );
    assert_eq!(x_held, [0.0005, 0.0, 0.0], "held spheres never move");
    assert_eq!(v_h, [0.0; 3]);
    assert!(v_fixed[0] < 0.0, "the moving sphere rebounded");
    let _ = (x_fixed, f_h);
}

#[test]
fn non_finite_external_force_stops_the_run_naming_particle_step_and_quantity() {
    use jamflow_dem::validate::{open_params, RHO};
    use jamflow_dem::{DemError, DemWorld, HookeHistory, Particles, State};
    let mut p = Particles::default();
    p.push(7, [0.0; 3], [0.0; 3], [0.0; 3], 0.5e-3, RHO, State::Moving);
    p.push(
        8,
        [0.002, 0.0, 0.0],
        [0.0; 3],
        [0.0; 3],
        0.5e-3,
        RHO,
        State::Moving,
    );
    let mut w = DemWorld::new(
        open_params(1e-6, [-0.01; 3], [0.01; 3]),
        HookeHistory::paper_table1(),
        p,
        1,
    );
    w.run(5).unwrap();
    let i = w.index_of_ids()[&8];
    w.state.p.f_ext[i] = [f64::NAN, 0.0, 0.0];
    match w.step() {
        Err(DemError::NonFinite {
            step, id, quantity, ..
        }) => {
            assert_eq!((step, id), (6, 8));
            assert_eq!(quantity, "velocity");
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
}

#[test]
fn particle_leaving_through_an_open_face_is_reported_as_escaped() {
    use jamflow_dem::validate::{open_params, RHO};
    use jamflow_dem::{DemError, DemWorld, HookeHistory, Particles, State};
    let mut p = Particles::default();
    p.push(
        3,
        [0.0095, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0; 3],
        0.5e-3,
        RHO,
        State::Moving,
    );
    let mut params = open_params(1e-6, [-0.01; 3], [0.01; 3]);
    params.skin = 1e-4;
    params.escape_margin = 0.0;
    let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, 1);
    let err = (0..2000)
        .find_map(|_| w.step().err())
        .expect("the particle must be caught leaving");
    match err {
        DemError::Escaped {
            id, axis, coord, ..
        } => {
            assert_eq!((id, axis), (3, 'x'));
            assert!(
                coord > 0.01 && coord < 0.01 + 1e-4,
                "caught within half a skin: {coord}"
            );
        }
        other => panic!("expected an escape, got {other:?}"),
    }
}
