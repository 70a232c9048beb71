//! The queued periodic re-entry (`DemParams::queued_reentry`, the orifice trial's
//! `reentry = "queued"`): a particle leaving through the upper face waits, parked, until the place
//! it re-enters at is free, never touches anything through the boundary, and keeps its velocity.

use jamflow_dem::neighbor::BoxDims;
use jamflow_dem::{checkpoint, DemParams, DemWorld, HookeHistory, Particles, PlaneWall, State};

const R: f64 = 0.5e-3;
const L: f64 = 10e-3;

fn params(queued: bool) -> DemParams {
    DemParams {
        dt: 1e-6,
        skin: 1e-4,
        gravity: [0.0; 3],
        bx: BoxDims {
            lo: [0.0; 3],
            hi: [L, 4e-3, 4e-3],
            periodic: [true, false, false],
        },
        walls: Vec::new(),
        no_immobile_wrap: [true, false, false],
        sort_every: 20,
        max_overlap_fraction: 0.1,
        escape_margin: 0.0,
        reflect_lo: [false; 3],
        queued_reentry: [queued, false, false],
    }
}

/// A fast particle `A` (id 1) near the upper face and a slow one `B` (id 2) sitting at the lower
/// face on the same line, so that A's re-entry place is taken by B until B has moved on.
fn pair(vb: f64) -> Particles {
    let mut p = Particles::default();
    p.push(
        1,
        [L - 1.2 * R, 2e-3, 2e-3],
        [0.3, 0.0, 0.0],
        [0.0; 3],
        R,
        2650.0,
        State::Moving,
    );
    p.push(
        2,
        [1.05 * R, 2e-3, 2e-3],
        [vb, 0.0, 0.0],
        [0.0; 3],
        R,
        2650.0,
        State::Moving,
    );
    p
}

fn index(w: &DemWorld<HookeHistory>, id: u64) -> usize {
    w.state.p.id.iter().position(|&k| k == id).unwrap()
}

#[test]
fn queued_reentry_takes_no_contact_through_the_boundary_and_waits_for_room() {
    // B moves on at 0.05 m/s: the re-entry place (x ≈ 0, A's overshoot) is free once B's centre is
    // past 2R ahead of it, ≈ 19 ms after B started 1.05 R from the face
    let mut w = DemWorld::new(params(true), HookeHistory::paper_table1(), pair(0.05), 1);
    let mut parked_at = None;
    let mut entered_at = None;
    let mut x_parked = [0.0; 3];
    let mut unwrapped_parked = [0.0; 3];
    for s in 0..40_000u64 {
        w.step().unwrap();
        let a = index(&w, 1);
        let b = index(&w, 2);
        // B is never pushed through the boundary: its speed stays 0.05 until A catches up after
        // re-entering
        if entered_at.is_none() {
            assert_eq!(w.state.p.v[b], [0.05, 0.0, 0.0], "step {s}: B felt A");
            assert_eq!(w.state.p.v[a][1..], [0.0, 0.0]);
        }
        match (w.state.p.state[a], parked_at, entered_at) {
            (State::Parked, None, _) => {
                parked_at = Some(s);
                x_parked = w.state.p.x[a];
                unwrapped_parked = w.unwrapped(a);
                assert!(x_parked[0] >= L);
                assert_eq!(w.state.p.v[a], [0.0; 3]);
                assert_eq!(w.state.parked.len(), 1);
                assert_eq!(w.state.parked[0].v, [0.3, 0.0, 0.0]);
            }
            (State::Parked, Some(_), _) => {
                assert_eq!(w.state.p.x[a], x_parked, "a parked particle does not move")
            }
            (State::Moving, Some(_), None) => {
                entered_at = Some(s);
                // re-entered one period back, same transverse place, exit velocity, no overlap
                let xa = w.state.p.x[a];
                let xb = w.state.p.x[b];
                assert_eq!(w.state.p.image[a][0], 1);
                assert_eq!(xa[1..], x_parked[1..]);
                // (re-entry happens at the neighbour build after this step's drift)
                assert!((xa[0] - (x_parked[0] - L)).abs() < 1e-15);
                assert!((w.unwrapped(a)[0] - unwrapped_parked[0]).abs() < 1e-15);
                assert_eq!(w.state.p.v[a], [0.3, 0.0, 0.0]);
                assert!(xb[0] - xa[0] >= 2.0 * R, "re-entered into B");
                assert!(w.state.parked.is_empty());
            }
            _ => {}
        }
    }
    let (p, e) = (
        parked_at.expect("A parked"),
        entered_at.expect("A re-entered"),
    );
    // B needed ≈ (2R + A's overshoot − 1.05 R)/0.05 m/s ≈ 10–12 ms to clear the place
    let waited = (e - p) as f64 * 1e-6;
    assert!(waited > 5e-3 && waited < 15e-3, "waited {waited} s");
    assert_eq!(w.state.reentries, 1);
    assert_eq!(w.state.reentry_waits, 1);
    assert_eq!(w.state.p.n_moving(), 2);
    // A at 0.3 m/s then caught B up and hit it (an ordinary contact inside the box)
    assert!(w.state.p.v[index(&w, 2)][0] > 0.05);
}

#[test]
fn periodic_reentry_touches_through_the_boundary_where_queued_does_not() {
    // B at rest at the lower face: with plain periodic re-entry A hits B's image before it
    // crosses (Table-1 law, e ≈ 0.1: both then move on forward); queued, A parks and waits for
    // good while B stays at rest
    let mut plain = DemWorld::new(params(false), HookeHistory::paper_table1(), pair(0.0), 1);
    plain.run(10_000).unwrap();
    assert!(
        plain.state.p.v[index(&plain, 2)][0] > 0.1,
        "B pushed through the boundary"
    );
    assert!(
        plain.state.p.v[index(&plain, 1)][0] < 0.2,
        "A slowed by B's image"
    );
    let mut q = DemWorld::new(params(true), HookeHistory::paper_table1(), pair(0.0), 1);
    q.run(10_000).unwrap();
    let a = index(&q, 1);
    assert_eq!(q.state.p.state[a], State::Parked);
    assert_eq!(q.state.p.v[index(&q, 2)], [0.0; 3]);
    assert_eq!(q.state.p.n_moving(), 2, "a parked particle still counts");
}

/// Many particles crossing a queued face: the same states for one and two threads and across a
/// checkpoint taken while particles are parked.
#[test]
fn queued_reentry_is_bit_identical_for_threads_and_restart() {
    let gas = || {
        let mut p = Particles::default();
        let mut id = 0;
        for ix in 0..8 {
            for iy in 0..3 {
                for iz in 0..3 {
                    let x = [
                        0.6e-3 + ix as f64 * 1.2e-3,
                        0.7e-3 + iy as f64 * 1.3e-3,
                        0.7e-3 + iz as f64 * 1.3e-3,
                    ];
                    // streaming forward, with a slow block at the lower face that queues the rest
                    let vx = if ix < 2 {
                        0.05
                    } else {
                        0.4 + 0.01 * (id % 7) as f64
                    };
                    let vy = 0.01 * ((id % 5) as f64 - 2.0);
                    p.push(
                        id,
                        x,
                        [vx, vy, 0.0],
                        [0.0; 3],
                        0.5e-3,
                        2650.0,
                        State::Moving,
                    );
                    id += 1;
                }
            }
        }
        p
    };
    let mut pr = params(true);
    pr.walls = (1..3)
        .flat_map(|a| {
            [
                PlaneWall::axis(a, 0.0, true),
                PlaneWall::axis(a, 4e-3, false),
            ]
        })
        .collect();
    let digest = |w: &DemWorld<HookeHistory>| checkpoint::encode(&w.params, &w.state);
    let mut one = DemWorld::new(pr.clone(), HookeHistory::paper_table1(), gas(), 1);
    let mut two = DemWorld::new(pr.clone(), HookeHistory::paper_table1(), gas(), 2);
    one.run(8_000).unwrap();
    two.run(8_000).unwrap();
    assert!(!one.state.parked.is_empty(), "some particles wait");
    assert!(one.state.reentry_waits > 0);
    let saved = digest(&one);
    assert_eq!(saved, digest(&two));
    let (p2, s2) = checkpoint::decode(&saved, Some(&pr)).unwrap();
    let mut resumed = DemWorld::from_state(p2, HookeHistory::paper_table1(), s2, 1);
    one.run(8_000).unwrap();
    two.run(8_000).unwrap();
    resumed.run(8_000).unwrap();
    assert_eq!(digest(&one), digest(&two));
    assert_eq!(digest(&one), digest(&resumed));
    assert!(
        one.state.reentries > one.state.parked.len() as u64,
        "some re-entered"
    );
    assert_eq!(one.state.p.n_moving(), 72);
}
