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
