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

/// With fixed and held particles and spatial sorting (which moves the immobile particles to the
/// end of the arrays, where the integration and the neighbour build skip them), results stay
/// bit-identical for 1 and 2 threads, restarts continue bit-identically, and the immobile
/// particles never move.
#[test]
fn immobile_particles_sorted_last_keep_runs_bit_identical_and_never_move() {
    use jamflow_dem::{checkpoint, DemWorld, HookeHistory, State};
    let (mut params, mut p) = validate::test_system(900, 11);
    params.sort_every = 3;
    for i in 0..p.len() {
        match i % 7 {
            0 | 3 => immobilise(&mut p, i, State::Fixed),
            5 => immobilise(&mut p, i, State::Held),
            _ => {}
        }
    }
    let x0: std::collections::HashMap<u64, [f64; 3]> =
        (0..p.len()).map(|i| (p.id[i], p.x[i])).collect();
    let run = |threads: usize, split: Option<u64>| {
        let mut w = DemWorld::new(
            params.clone(),
            HookeHistory::paper_table1(),
            p.clone(),
            threads,
        );
        match split {
            None => w.run(2_000).unwrap(),
            Some(k) => {
                w.run(k).unwrap();
                let bytes = checkpoint::encode(&w.params, &w.state);
                let (pp, st) = checkpoint::decode(&bytes, Some(&params)).unwrap();
                w = DemWorld::from_state(pp, HookeHistory::paper_table1(), st, threads);
                w.run(2_000 - k).unwrap();
            }
        }
        w
    };
    let a = run(1, None);
    let b = run(2, None);
    let c = run(1, Some(777));
    let (da, db, dc) = (
        checkpoint::state_digest(&a.state),
        checkpoint::state_digest(&b.state),
        checkpoint::state_digest(&c.state),
    );
    assert_eq!(da, db, "1 vs 2 threads");
    assert_eq!(da, dc, "restart");
    assert!(a.state.rebuilds > 3, "the run must sort at least once");
    let st = &a.state.p.state;
    let first_immobile = st.iter().position(|s| !s.is_moving()).unwrap();
    assert!(
        st[first_immobile..].iter().all(|s| !s.is_moving()),
        "immobile particles sorted last"
    );
    assert!(a.state.p.n_moving() < a.state.p.len());
    for i in first_immobile..st.len() {
        assert_eq!(
            a.state.p.x[i], x0[&a.state.p.id[i]],
            "immobile particle moved"
        );
    }
    // the moving ones did move
    assert!((0..first_immobile).any(|i| a.state.p.x[i] != x0[&a.state.p.id[i]]));
}

/// Particle `i` made fixed or held, at rest.
fn immobilise(p: &mut jamflow_dem::Particles, i: usize, s: jamflow_dem::State) {
    p.state[i] = s;
    p.v[i] = [0.0; 3];
    p.omega[i] = [0.0; 3];
}

/// The pair pass on several threads lets one thread sum the j-side forces of the first blocks as
/// it goes and gathers the rest in pass 2 (`DemWorld::use_pushing_segment`); wherever the split
/// falls, every sum is the one-thread running sum in list order, so 1, 2 and 3 threads, with and
/// without the pushing segment, give bitwise the same run (with fixed particles, whose j-side sums
/// come from rows of both kinds of blocks).
#[test]
fn pushing_segment_keeps_runs_bitwise_those_of_one_thread() {
    use jamflow_dem::{checkpoint, DemWorld, HookeHistory, State};
    let (mut params, mut p) = validate::test_system(1500, 5);
    params.sort_every = 5;
    for i in (0..p.len()).step_by(9) {
        immobilise(&mut p, i, State::Fixed);
    }
    let run = |threads: usize, push: bool| {
        let mut w = DemWorld::new(
            params.clone(),
            HookeHistory::paper_table1(),
            p.clone(),
            threads,
        );
        w.use_pushing_segment(push);
        w.run(1_500).unwrap();
        assert!(w.state.last.pair_contacts > 0);
        checkpoint::state_digest(&w.state)
    };
    let one = run(1, true);
    for (threads, push) in [(2, true), (2, false), (3, true)] {
        assert_eq!(
            run(threads, push),
            one,
            "{threads} threads, pushing segment {push}"
        );
    }
}

/// The forces of the fixed particles behind the last moving block are computed on demand (at the
/// end of `run`/`step` and before a neighbour build) instead of at every step: every force,
/// torque and velocity — the fixed particles' included — is bitwise the same as computing them at
/// every step, on 1, 2 and 3 threads, and whether the steps are taken in one `run` or one by one.
#[test]
fn fixed_forces_on_demand_give_bitwise_the_same_run() {
    use jamflow_dem::{checkpoint, DemWorld, HookeHistory, State};
    let (mut params, mut p) = validate::test_system(1500, 5);
    params.sort_every = 5;
    // a third fixed: after the first spatial sort they fill the last blocks (the orifice trial's
    // lining spheres); held particles stay with the moving ones in the computed blocks
    for i in (0..p.len()).step_by(3) {
        immobilise(&mut p, i, State::Fixed);
    }
    immobilise(&mut p, 1, State::Held);
    let run = |threads: usize, on_demand: bool, one_by_one: bool| {
        let mut w = DemWorld::new(
            params.clone(),
            HookeHistory::paper_table1(),
            p.clone(),
            threads,
        );
        w.use_fixed_forces_on_demand(on_demand);
        if one_by_one {
            for _ in 0..1_200 {
                w.step().unwrap();
            }
        } else {
            w.run(1_000).unwrap();
            w.run(200).unwrap();
        }
        let fixed_loaded = (0..w.state.p.len())
            .filter(|&i| w.state.p.state[i] == State::Fixed)
            .filter(|&i| w.state.p.f[i] != [0.0; 3] && w.state.p.torque[i] != [0.0; 3])
            .count();
        assert!(
            fixed_loaded > 10,
            "{fixed_loaded} fixed particles carry a force"
        );
        assert_eq!(w.state.p.state.last(), Some(&State::Fixed));
        checkpoint::state_digest(&w.state)
    };
    let every_step = run(1, false, false);
    for (threads, one_by_one) in [(1, false), (1, true), (2, false), (3, true)] {
        assert_eq!(
            run(threads, true, one_by_one),
            every_step,
            "{threads} threads, one step at a time {one_by_one}"
        );
    }
    assert_eq!(run(2, false, false), every_step);
}

/// A `reflect_lo` face is one-way: a particle leaving backwards through it is mirrored back in the
/// same step and never wrapped to the far side, while without the flag it wraps; the upper face
/// still wraps either way.
#[test]
fn reflect_lo_turns_back_particles_leaving_through_the_lower_face() {
    use jamflow_dem::neighbor::BoxDims;
    use jamflow_dem::{DemParams, DemWorld, HookeHistory, Particles, State};
    let run = |reflect: bool, vx: f64| {
        let mut p = Particles::default();
        p.push(
            7,
            [0.6e-3, 2e-3, 2e-3],
            [vx, 0.0, 0.0],
            [0.0; 3],
            0.5e-3,
            2650.0,
            State::Moving,
        );
        let params = DemParams {
            dt: 1e-6,
            skin: 1e-4,
            gravity: [0.0; 3],
            bx: BoxDims {
                lo: [0.0; 3],
                hi: [10e-3, 4e-3, 4e-3],
                periodic: [true, false, false],
            },
            walls: Vec::new(),
            no_immobile_wrap: [true, false, false],
            sort_every: 20,
            max_overlap_fraction: 0.1,
            escape_margin: 0.0,
            reflect_lo: [reflect, false, false],
            queued_reentry: [false; 3],
        };
        let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, 1);
        w.run(2_000).unwrap();
        w
    };
    // 1 m/s for 2 ms: 2 mm of travel from x = 0.6 mm
    let back = run(true, -1.0);
    assert_eq!(back.state.reflections, 1);
    assert_eq!(back.state.p.v[0][0], 1.0, "speed kept, direction reversed");
    assert_eq!(back.state.p.image[0], [0, 0, 0], "never wrapped");
    let x = back.state.p.x[0][0];
    assert!(
        x > 0.0 && x < 2.0e-3,
        "back inside the box near the face: x = {x}"
    );
    let wrapped = run(false, -1.0);
    assert_eq!(wrapped.state.reflections, 0);
    assert_eq!(wrapped.state.p.image[0][0], -1, "wraps without the flag");
    assert!(wrapped.state.p.x[0][0] > 8.0e-3);
    let forward = run(true, 5.0);
    assert_eq!(forward.state.p.image[0][0], 1, "the upper face still wraps");
    assert_eq!(forward.state.reflections, 0);
}

/// The pair pass that evaluates four contacts at a time (AVX2 lanes, where the CPU has them)
/// gives bitwise the run of the one-contact law, for the Hooke law in both damping modes (its
/// own four-lane code) and for Hertz–Mindlin (four scalar calls), on one and two threads.
#[test]
fn four_lane_and_scalar_pair_passes_give_bitwise_the_same_run() {
    use jamflow_dem::{checkpoint, ContactModel, Damping, DemWorld, HertzMindlin, HookeHistory};
    let (mut params, p) = validate::test_system(1200, 7);
    params.gravity = [0.0, -9.81, -9.81];
    fn digest<M: ContactModel>(
        params: &jamflow_dem::DemParams,
        model: M,
        p: &jamflow_dem::Particles,
        threads: usize,
        simd: bool,
    ) -> (u64, u64) {
        let mut w = DemWorld::new(params.clone(), model, p.clone(), threads);
        w.use_simd(simd);
        let mut contacts = 0;
        for _ in 0..30 {
            w.run(100).unwrap();
            contacts += w.state.last.pair_contacts;
        }
        (checkpoint::state_digest(&w.state), contacts)
    }
    let restitution = HookeHistory::new(
        5000.0,
        1428.0,
        99200.0,
        49600.0,
        0.4,
        Damping::Restitution { e: 0.3 },
    );
    for threads in [1, 2] {
        let (a, contacts) = digest(&params, HookeHistory::paper_table1(), &p, threads, true);
        let (b, _) = digest(&params, HookeHistory::paper_table1(), &p, threads, false);
        assert_eq!(a, b, "Hooke gamma, {threads} thread(s)");
        // enough touching pairs per step that most are evaluated in groups of four
        assert!(contacts > 30 * 40, "only {contacts} contacts sampled");
        let (a, _) = digest(&params, restitution, &p, threads, true);
        let (b, _) = digest(&params, restitution, &p, threads, false);
        assert_eq!(a, b, "Hooke restitution, {threads} thread(s)");
        let hertz = HertzMindlin::new(5e6, 0.3, 0.5, 0.4);
        let (a, _) = digest(&params, hertz, &p, threads, true);
        let (b, _) = digest(&params, hertz, &p, threads, false);
        assert_eq!(a, b, "Hertz, {threads} thread(s)");
    }
    let w = DemWorld::new(params, HookeHistory::paper_table1(), p, 1);
    eprintln!("four lanes on this CPU: {}", w.simd_active());
}
