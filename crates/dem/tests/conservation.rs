//! Conservation, periodic wrap, determinism and restart (smaller versions of the
//! `jamflow validate dem` checks, which run the full sizes).

use jamflow_dem::validate;

fn assert_check(c: jamflow_core::Check) {
    assert!(
        c.pass,
        "{} failed: {} expected {} measured {} tol {} {:?}",
        c.id, c.quantity, c.expected, c.measured, c.tolerance, c.note
    );
}

#[test]
fn energy_is_conserved_without_damping_or_friction() {
    assert_check(validate::energy_conservation(1000, 10_000));
}

#[test]
fn linear_momentum_is_conserved_to_round_off_with_damping_and_friction() {
    assert_check(validate::momentum_conservation(500, 5_000));
}

#[test]
fn periodic_wrap_loses_no_particle() {
    assert_check(validate::periodic_wrap(100_000));
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads_and_on_rerun() {
    assert_check(validate::determinism_threads(1200, 1_000));
}

#[test]
fn restart_from_checkpoint_is_bit_identical() {
    assert_check(validate::restart_bitwise(600, 1_000));
}
