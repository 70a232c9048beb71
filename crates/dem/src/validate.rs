//! The DEM validation suite (`jamflow validate dem`): analytic collisions (V1, V3–V6),
//! conservation, periodic wrap, determinism, restart. Each function measures by running the real
//! engine; `cargo test` calls the same functions and asserts their checks.

use jamflow_core::vec3::V3;
use jamflow_core::Check;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::contact::{hooke_analytic, ContactModel, Damping, HertzMindlin, HookeHistory};
use crate::neighbor::BoxDims;
use crate::particles::{Particles, State};
use crate::walls::PlaneWall;
use crate::world::{DemParams, DemWorld};
use crate::{checkpoint, timestep};

pub const RHO: f64 = 2650.0;
/// The paper's moving-particle diameters (m).
pub const PAPER_DIAMETERS: [f64; 8] = [
    0.75e-3, 0.86e-3, 1.0e-3, 1.09e-3, 1.2e-3, 1.33e-3, 1.6e-3, 2.0e-3,
];

/// Parameters of an open (non-periodic, wall-free) box large enough for a test.
pub fn open_params(dt: f64, lo: V3, hi: V3) -> DemParams {
    DemParams {
        dt,
        skin: 1e-4,
        gravity: [0.0; 3],
        bx: BoxDims {
            lo,
            hi,
            periodic: [false; 3],
        },
        walls: vec![],
        no_immobile_wrap: [false; 3],
        sort_every: 0,
        max_overlap_fraction: 0.5,
        escape_margin: 1.0,
        reflect_lo: [false; 3],
        queued_reentry: [false; 3],
    }
}

/// What the other body in a binary collision is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// An identical moving sphere approaching with the opposite velocity.
    Pair,
    /// A flat wall.
    Wall,
    /// A fixed sphere of the given diameter.
    Fixed(f64),
}

/// Result of a binary collision.
#[derive(Debug, Clone, Copy)]
pub struct Collision {
    /// Restitution −v_n,after / v_n,before (0 if the bodies never separate in the window).
    pub e: f64,
    /// Contact duration (s), interpolated at δ = 0 crossings; ∞ if they never separate.
    pub tc: f64,
    pub max_overlap: f64,
}

/// Head-on normal collision of a sphere of diameter `d` with `target` at relative speed `v`.
pub fn binary_collision<M: ContactModel>(
    model: M,
    d: f64,
    v: f64,
    target: Target,
    dt: f64,
    t_max: f64,
) -> Collision {
    let r = 0.5 * d;
    let mut p = Particles::default();
    // start a few steps before contact
    let gap = 3.5 * v * dt;
    let mut walls = vec![];
    let rel_speed = v;
    match target {
        Target::Pair => {
            p.push(
                0,
                [-(r + gap / 2.0), 0.0, 0.0],
                [0.5 * v, 0.0, 0.0],
                [0.0; 3],
                r,
                RHO,
                State::Moving,
            );
            p.push(
                1,
                [r + gap / 2.0, 0.0, 0.0],
                [-0.5 * v, 0.0, 0.0],
                [0.0; 3],
                r,
                RHO,
                State::Moving,
            );
        }
        Target::Wall => {
            p.push(
                0,
                [-(r + gap), 0.0, 0.0],
                [v, 0.0, 0.0],
                [0.0; 3],
                r,
                RHO,
                State::Moving,
            );
            walls.push(PlaneWall::axis(0, 0.0, false));
        }
        Target::Fixed(df) => {
            let rf = 0.5 * df;
            p.push(
                0,
                [-(r + gap), 0.0, 0.0],
                [v, 0.0, 0.0],
                [0.0; 3],
                r,
                RHO,
                State::Moving,
            );
            p.push(1, [rf, 0.0, 0.0], [0.0; 3], [0.0; 3], rf, RHO, State::Fixed);
        }
    }
    let mut params = open_params(dt, [-0.02; 3], [0.02; 3]);
    params.walls = walls;
    let mut w = DemWorld::new(params, model, p, 1);
    let overlap = |w: &DemWorld<M>| -> f64 {
        let p = &w.state.p;
        match target {
            Target::Pair | Target::Fixed(_) => {
                let dx = p.x[0][0] - p.x[1][0];
                p.radius[0] + p.radius[1] - dx.abs()
            }
            Target::Wall => p.radius[0] - (0.0 - p.x[0][0]),
        }
    };
    let rel_v = |w: &DemWorld<M>| -> f64 {
        let p = &w.state.p;
        match target {
            Target::Pair => p.v[0][0] - p.v[1][0],
            _ => p.v[0][0],
        }
    };
    w.setup().expect("setup");
    let nmax = (t_max / dt).ceil() as u64;
    let mut t_in = None;
    let mut t_out = None;
    let mut prev = overlap(&w);
    let mut max_ov: f64 = 0.0;
    for _ in 0..nmax {
        w.step().expect("collision step");
        let ov = overlap(&w);
        max_ov = max_ov.max(ov);
        let t = w.time();
        if t_in.is_none() && ov > 0.0 && prev <= 0.0 {
            t_in = Some(t - dt * ov / (ov - prev));
        }
        if t_in.is_some() && ov <= 0.0 && prev > 0.0 {
            t_out = Some(t - dt * ov / (ov - prev));
            break;
        }
        prev = ov;
    }
    match (t_in, t_out) {
        (Some(a), Some(b)) => Collision {
            e: -rel_v(&w) / rel_speed,
            tc: b - a,
            max_overlap: max_ov,
        },
        _ => Collision {
            e: 0.0f64.max(-rel_v(&w) / rel_speed),
            tc: f64::INFINITY,
            max_overlap: max_ov,
        },
    }
}

/// V1: two 1 mm spheres with the Table 1 law at 0.1 and 0.5 m/s.
pub fn v1() -> Vec<Check> {
    let model = HookeHistory::paper_table1();
    let mut out = vec![];
    for v in [0.1, 0.5] {
        let coarse = binary_collision(model, 1e-3, v, Target::Pair, 45.6e-6 / 50.0, 1e-3);
        let c = binary_collision(model, 1e-3, v, Target::Pair, 45.6e-6 / 200.0, 1e-3);
        out.push(
            Check::numeric("V1-restitution", &format!("e, 1 mm pair at {v} m/s"), 0.1042, c.e, 0.002).with_note(format!(
                "dt = t_c/200; e = -v_rel,after / v_rel,before. The explicit velocity damping of velocity Verlet \
                 (as in LAMMPS) converges at first order in dt: at dt = t_c/50, e = {:.4}, t_c = {:.2} µs",
                coarse.e,
                coarse.tc * 1e6
            )),
        );
        out.push(Check::numeric(
            "V1-contact-time",
            &format!("t_c (µs), 1 mm pair at {v} m/s"),
            45.6,
            c.tc * 1e6,
            0.456,
        ));
    }
    out
}

/// V3: restitution for every paper diameter against pairs, flat walls and fixed spheres, in
/// `gamma` mode (analytic expectation from the same law), and the `restitution` mode's target.
pub fn v3() -> Vec<Check> {
    let mut out = vec![];
    let lit = HookeHistory::paper_table1();
    for &d in &PAPER_DIAMETERS {
        let m = Particles::sphere_mass(0.5 * d, RHO);
        for (target, meff, label) in [
            (Target::Pair, 0.5 * m, "p-p"),
            (Target::Wall, m, "p-wall"),
            (Target::Fixed(0.45e-3), m, "p-fixed"),
        ] {
            let (e_exp, tc) = hooke_analytic(lit.kn, lit.gamma_n, meff);
            let t0 = std::f64::consts::PI * (meff / lit.kn).sqrt();
            let dt = if tc.is_finite() {
                tc / 1000.0
            } else {
                t0 / 1000.0
            };
            let c = binary_collision(lit, d, 0.2, target, dt, 40.0 * t0);
            out.push(Check::numeric(
                "V3-restitution",
                &format!(
                    "e, gamma mode, d = {:.2} mm, {label}{}",
                    d * 1e3,
                    if tc.is_finite() {
                        ""
                    } else {
                        " (overdamped: no rebound)"
                    }
                ),
                e_exp,
                c.e,
                0.005,
            ));
        }
        let target_e = 0.1;
        let rmod = HookeHistory::new(
            5000.0,
            1428.0,
            99200.0,
            49600.0,
            0.4,
            Damping::Restitution { e: target_e },
        );
        for (target, meff, label) in [(Target::Pair, 0.5 * m, "p-p"), (Target::Wall, m, "p-wall")] {
            let t0 = std::f64::consts::PI * (meff / rmod.kn).sqrt();
            let dt = t0 / 1000.0;
            let c = binary_collision(rmod, d, 0.2, target, dt, 10.0 * t0);
            out.push(Check::numeric(
                "V3-restitution-mode",
                &format!(
                    "e, restitution mode (target 0.1), d = {:.2} mm, {label}",
                    d * 1e3
                ),
                target_e,
                c.e,
                0.005,
            ));
        }
    }
    out
}

/// V4: Coulomb plateau |F_t| = μ|F_n| (F_n including its damping part), measured on a sphere
/// pressed onto a wall by a constant force and pulled along it hard enough to keep sliding.
pub fn v4() -> Vec<Check> {
    let model = HookeHistory::paper_table1();
    let d = 1e-3;
    let r = 0.5 * d;
    let fnorm = 0.05; // N
    let mut p = Particles::default();
    p.push(
        0,
        [0.0, 0.0, r - fnorm / model.kn],
        [0.0; 3],
        [0.0; 3],
        r,
        RHO,
        State::Moving,
    );
    // T > 3.5 μ F_n keeps the contact slipping (otherwise the sphere would start rolling)
    p.f_ext[0] = [2.0 * fnorm, 0.0, -fnorm];
    let mut params = open_params(1e-7, [-1.0; 3], [1.0; 3]);
    params.walls = vec![PlaneWall::axis(2, 0.0, true)];
    let mut w = DemWorld::new(params, model, p, 1);
    w.setup().unwrap();
    let mut worst: f64 = 0.0;
    for s in 0..20000 {
        w.step().unwrap();
        if s > 10000 {
            let p = &w.state.p;
            let fw = [
                p.f[0][0] - p.f_ext[0][0],
                p.f[0][1] - p.f_ext[0][1],
                p.f[0][2] - p.f_ext[0][2],
            ];
            let ft = (fw[0] * fw[0] + fw[1] * fw[1]).sqrt();
            let fnn = fw[2].abs();
            worst = worst.max((ft / (0.4 * fnn) - 1.0).abs());
        }
    }
    vec![Check::at_most(
        "V4-friction-cap",
        "max | |F_t| / (0.4 |F_n|) - 1 | while sliding",
        worst,
        1e-6,
    )
    .with_note("sphere on a flat wall, F_n = 0.05 N, pulled with 0.1 N")]
}

/// V5: a sphere launched sliding on a flat wall under gravity ends rolling at 5/7 v0.
pub fn v5() -> Vec<Check> {
    let model = HookeHistory::paper_table1();
    let r = 0.5e-3;
    let m = Particles::sphere_mass(r, RHO);
    let g = 9.81;
    let v0 = 0.1;
    let mut p = Particles::default();
    p.push(
        0,
        [0.0, 0.0, r - m * g / model.kn],
        [v0, 0.0, 0.0],
        [0.0; 3],
        r,
        RHO,
        State::Moving,
    );
    let mut params = open_params(1e-6, [-1.0; 3], [1.0; 3]);
    params.walls = vec![PlaneWall::axis(2, 0.0, true)];
    params.gravity = [0.0, 0.0, -g];
    let mut w = DemWorld::new(params, model, p, 1);
    w.setup().unwrap();
    let t_slide = 2.0 * v0 / (7.0 * 0.4 * g);
    let steps = (3.0 * t_slide / 1e-6) as u64;
    w.run(steps).unwrap();
    let vx = w.state.p.v[0][0];
    let wy = w.state.p.omega[0][1];
    vec![
        Check::numeric(
            "V5-rolling-speed",
            "final v/v0 of a sliding sphere (expect 5/7)",
            5.0 / 7.0,
            vx / v0,
            0.01 * 5.0 / 7.0,
        ),
        Check::at_most(
            "V5-no-slip",
            "|v - ω R| / v at the end (rolling without slip)",
            (vx - wy * r).abs() / vx,
            0.01,
        ),
    ]
}

/// V6: Hertz contact duration and maximum overlap, undamped, two equal spheres.
pub fn v6() -> Vec<Check> {
    let model = HertzMindlin::new(1.0e7, 0.3, 1.0, 0.0);
    let d = 1e-3;
    let m = Particles::sphere_mass(0.5 * d, RHO);
    let meff = 0.5 * m;
    let reff = 0.25 * d;
    let mut out = vec![];
    for v in [0.1, 0.5] {
        let tc = model.contact_time(meff, reff, v);
        let c = binary_collision(model, d, v, Target::Pair, tc / 200.0, 1e-2);
        out.push(Check::numeric(
            "V6-hertz-time",
            &format!("t_c (µs), Hertz E = 10 MPa, v = {v}"),
            tc * 1e6,
            c.tc * 1e6,
            0.02 * tc * 1e6,
        ));
        let dm = model.max_overlap(meff, reff, v);
        out.push(Check::numeric(
            "V6-hertz-overlap",
            &format!("δ_max (µm), v = {v}"),
            dm * 1e6,
            c.max_overlap * 1e6,
            0.02 * dm * 1e6,
        ));
    }
    out
}

/// Random non-overlapping gas of `n` spheres (diameter d) in a periodic box, random velocities.
pub fn random_gas(n: usize, d: f64, phi: f64, vrms: f64, seed: u64) -> (Particles, BoxDims) {
    let vp = std::f64::consts::PI / 6.0 * d * d * d;
    let l = (n as f64 * vp / phi).cbrt();
    let bx = BoxDims {
        lo: [0.0; 3],
        hi: [l; 3],
        periodic: [true; 3],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::default();
    let mut placed: Vec<V3> = vec![];
    while placed.len() < n {
        let c = [
            rng.gen::<f64>() * l,
            rng.gen::<f64>() * l,
            rng.gen::<f64>() * l,
        ];
        let ok = placed.iter().all(|q| {
            let mut r2 = 0.0;
            for a in 0..3 {
                let mut dd = c[a] - q[a];
                dd -= l * (dd / l).round();
                r2 += dd * dd;
            }
            r2 > (1.05 * d) * (1.05 * d)
        });
        if ok {
            placed.push(c);
        }
    }
    for (i, c) in placed.into_iter().enumerate() {
        let v = [
            vrms * (rng.gen::<f64>() - 0.5) * 3.46,
            vrms * (rng.gen::<f64>() - 0.5) * 3.46,
            vrms * (rng.gen::<f64>() - 0.5) * 3.46,
        ];
        let w = [
            200.0 * (rng.gen::<f64>() - 0.5),
            200.0 * (rng.gen::<f64>() - 0.5),
            200.0 * (rng.gen::<f64>() - 0.5),
        ];
        p.push(i as u64, c, v, w, 0.5 * d, RHO, State::Moving);
    }
    (p, bx)
}

fn periodic_params(bx: BoxDims, dt: f64) -> DemParams {
    DemParams {
        dt,
        skin: 2e-4,
        gravity: [0.0; 3],
        bx,
        walls: vec![],
        no_immobile_wrap: [false; 3],
        sort_every: 10,
        max_overlap_fraction: 0.1,
        escape_margin: 0.0,
        reflect_lo: [false; 3],
        queued_reentry: [false; 3],
    }
}

/// Energy conservation: undamped, frictionless 1000-particle gas, relative drift of the total energy.
pub fn energy_conservation(n: usize, steps: u64) -> Check {
    let (p, bx) = random_gas(n, 1e-3, 0.2, 0.5, 7);
    let model = HookeHistory::new(5000.0, 1428.0, 0.0, 0.0, 0.0, Damping::Gamma);
    let m = Particles::sphere_mass(0.5e-3, RHO);
    let t0 = std::f64::consts::PI * (0.5 * m / 5000.0).sqrt();
    // The velocity-Verlet energy error of one collision is O((ω0 Δt)²) with a random sign, so the
    // error over many collisions grows like a random walk; t0/100 keeps 10^5 steps below 1e-4.
    let dt = t0 / 100.0;
    let mut w = DemWorld::new(periodic_params(bx, dt), model, p, 1);
    w.setup().unwrap();
    let e = |w: &DemWorld<HookeHistory>| {
        let en = w.energies();
        en.kinetic + en.rotational + en.elastic
    };
    let e0 = e(&w);
    let mut worst: f64 = 0.0;
    let chunk = (steps / 100).max(1);
    let mut done = 0;
    while done < steps {
        w.run(chunk).unwrap();
        done += chunk;
        worst = worst.max(((e(&w) - e0) / e0).abs());
    }
    Check::at_most(
        "energy-conservation",
        &format!("max |E(t) - E0| / E0 over {steps} steps, {n} particles, no damping, no friction"),
        worst,
        1e-4,
    )
    .with_note(format!(
        "dt = t0/100 = {dt:.3e} s, {} neighbour rebuilds",
        w.state.rebuilds
    ))
}

/// Linear momentum with damping and friction, periodic in all axes (no walls).
pub fn momentum_conservation(n: usize, steps: u64) -> Check {
    let (mut p, bx) = random_gas(n, 1e-3, 0.3, 0.5, 11);
    for v in p.v.iter_mut() {
        v[0] += 0.1;
    }
    let model = HookeHistory::paper_table1();
    let mut w = DemWorld::new(periodic_params(bx, 2e-6), model, p, 1);
    w.setup().unwrap();
    let mom = |w: &DemWorld<HookeHistory>| -> (V3, f64) {
        let p = &w.state.p;
        let mut s = [0.0; 3];
        let mut scale = 0.0;
        for i in 0..p.len() {
            for a in 0..3 {
                s[a] += p.mass[i] * p.v[i][a];
            }
            scale += p.mass[i]
                * (p.v[i][0] * p.v[i][0] + p.v[i][1] * p.v[i][1] + p.v[i][2] * p.v[i][2]).sqrt();
        }
        (s, scale)
    };
    let (p0, scale) = mom(&w);
    w.run(steps).unwrap();
    let (p1, _) = mom(&w);
    let err = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2) + (p1[2] - p0[2]).powi(2)).sqrt()
        / scale;
    Check::at_most(
        "momentum-conservation",
        &format!(
            "|P(t) - P0| / Σ m|v| after {steps} steps, {n} particles, damping + friction, no walls"
        ),
        err,
        1e-12,
    )
    .with_note(format!(
        "{} contacts at the end",
        w.state.last.pair_contacts
    ))
}

/// Periodic wrap: a drifting lattice crosses all three periodic boundaries ≥ 10^6 times in total;
/// no particle is lost and every unwrapped position equals x0 + v t.
pub fn periodic_wrap(target_crossings: u64) -> Check {
    let n_side = 10;
    let d = 1e-3;
    let l = n_side as f64 * 1.5 * d;
    let bx = BoxDims {
        lo: [0.0; 3],
        hi: [l; 3],
        periodic: [true; 3],
    };
    let vel = [1.0, -0.6, 0.35];
    let mut p = Particles::default();
    let mut id = 0;
    for a in 0..n_side {
        for b in 0..n_side {
            for c in 0..n_side {
                let x = [
                    (a as f64 + 0.5) * 1.5 * d,
                    (b as f64 + 0.5) * 1.5 * d,
                    (c as f64 + 0.5) * 1.5 * d,
                ];
                p.push(id, x, vel, [0.0; 3], 0.5 * d, RHO, State::Moving);
                id += 1;
            }
        }
    }
    let n = p.len();
    let x0 = p.x.clone();
    let dt = 2e-6;
    let mut w = DemWorld::new(periodic_params(bx, dt), HookeHistory::paper_table1(), p, 1);
    w.setup().unwrap();
    let per_step: f64 = vel.iter().map(|v| v.abs() * dt / l).sum::<f64>() * n as f64;
    let steps = (target_crossings as f64 / per_step).ceil() as u64;
    w.run(steps).unwrap();
    let crossings: u64 = w
        .state
        .p
        .image
        .iter()
        .map(|im| im.iter().map(|c| c.unsigned_abs() as u64).sum::<u64>())
        .sum();
    let t = w.time();
    let idx = w.index_of_ids();
    let mut worst: f64 = 0.0;
    for (id0, x) in x0.iter().enumerate() {
        let i = idx[&(id0 as u64)];
        let u = w.unwrapped(i);
        for a in 0..3 {
            worst = worst.max((u[a] - (x[a] + vel[a] * t)).abs());
        }
    }
    let bx = w.params.bx;
    let inside = w.state.p.x.iter().all(|x| {
        (0..3).all(|a| {
            x[a] >= bx.lo[a] - 0.5 * w.params.skin && x[a] < bx.hi[a] + 0.5 * w.params.skin
        })
    });
    let lost = n as i64 - w.state.p.len() as i64;
    let pass = lost == 0 && inside && crossings >= target_crossings && worst < 1e-9;
    Check::boolean(
        "periodic-wrap",
        "particles lost; crossings; max |x_unwrapped - (x0 + v t)| (m)",
        serde_json::json!({"lost": 0, "crossings_at_least": target_crossings, "max_position_error_below": 1e-9}),
        serde_json::json!({"lost": lost, "crossings": crossings, "max_position_error": worst, "all_inside": inside}),
        pass,
    )
}

/// A walled, periodic-in-x system with friction and damping used by the determinism checks.
pub fn test_system(n: usize, seed: u64) -> (DemParams, Particles) {
    let (mut p, bx) = random_gas(n, 1e-3, 0.3, 0.3, seed);
    let l = bx.hi[0];
    // squeeze y, z inside walls
    for x in p.x.iter_mut() {
        x[1] = 0.6e-3 + x[1] / l * (l - 1.2e-3);
        x[2] = 0.6e-3 + x[2] / l * (l - 1.2e-3);
    }
    let mut params = periodic_params(
        BoxDims {
            lo: [0.0; 3],
            hi: [l; 3],
            periodic: [true, false, false],
        },
        2e-6,
    );
    params.walls = vec![
        PlaneWall::axis(1, 0.0, true),
        PlaneWall::axis(1, l, false),
        PlaneWall::axis(2, 0.0, true),
        PlaneWall::axis(2, l, false),
    ];
    params.max_overlap_fraction = 0.5;
    (params, p)
}

/// Bit-identical results for 1 and 2 threads and on rerun.
pub fn determinism_threads(n: usize, steps: u64) -> Check {
    let (params, p) = test_system(n, 3);
    let run = |threads: usize| {
        let mut w = DemWorld::new(
            params.clone(),
            HookeHistory::paper_table1(),
            p.clone(),
            threads,
        );
        w.run(steps).unwrap();
        checkpoint::state_digest(&w.state)
    };
    let a = run(1);
    let b = run(2);
    let c = run(1);
    Check::boolean(
        "determinism-threads",
        &format!("state digest after {steps} steps, {n} particles: 1 thread, 2 threads, rerun"),
        serde_json::json!("all equal"),
        serde_json::json!([
            format!("{a:016x}"),
            format!("{b:016x}"),
            format!("{c:016x}")
        ]),
        a == b && a == c,
    )
}

/// A run restarted from a checkpoint continues bit-identically.
pub fn restart_bitwise(n: usize, steps: u64) -> Check {
    let (params, p) = test_system(n, 5);
    let mut full = DemWorld::new(params.clone(), HookeHistory::paper_table1(), p.clone(), 1);
    full.run(steps).unwrap();
    let mut first = DemWorld::new(params.clone(), HookeHistory::paper_table1(), p, 1);
    first.run(steps / 2).unwrap();
    let bytes = checkpoint::encode(&first.params, &first.state);
    drop(first);
    let (pp, st) = checkpoint::decode(&bytes, Some(&params)).unwrap();
    let mut second = DemWorld::from_state(pp, HookeHistory::paper_table1(), st, 1);
    second.run(steps - steps / 2).unwrap();
    let a = checkpoint::state_digest(&full.state);
    let b = checkpoint::state_digest(&second.state);
    Check::boolean(
        "restart-bitwise",
        &format!(
            "state digest after {steps} steps vs {} + restart + {}",
            steps / 2,
            steps - steps / 2
        ),
        serde_json::json!("equal"),
        serde_json::json!([format!("{a:016x}"), format!("{b:016x}")]),
        a == b,
    )
}

/// The time-step rule itself, as a check (t_0 of two 1 mm spheres).
pub fn timestep_rule() -> Check {
    let m = Particles::sphere_mass(0.5e-3, RHO);
    let inp = timestep::StepRuleInput {
        m1: m,
        m2: Some(m),
        has_immobile_or_walls: true,
    };
    Check::numeric(
        "V1-t0",
        "t_0 = π √(m_eff/k_n) for two 1 mm spheres (µs)",
        37.0,
        timestep::hooke_t0(5000.0, &inp) * 1e6,
        0.05,
    )
}

/// The committed LAMMPS reference (tests/data/lammps): initial state and dump at steps 0 and 2000.
pub const LAMMPS_INITIAL: &str = include_str!("../../../tests/data/lammps/traj_initial.data");
pub const LAMMPS_DUMP: &str = include_str!("../../../tests/data/lammps/traj_final.dump");

/// Build particles from a LAMMPS data file: `fixed_types` become fixed particles.
pub fn particles_from_data(data: &crate::lammps::DataFile, fixed_types: &[u32]) -> Particles {
    let mut p = Particles::default();
    for a in &data.atoms {
        let state = if fixed_types.contains(&a.atom_type) {
            State::Fixed
        } else {
            State::Moving
        };
        p.push(a.id, a.x, a.v, a.omega, 0.5 * a.diameter, a.density, state);
    }
    p
}

/// The LAMMPS anchor/reference setting: x periodic, flat Table-1 walls at y, z = lo, hi.
pub fn lammps_params(data: &crate::lammps::DataFile, dt: f64) -> DemParams {
    DemParams {
        dt,
        skin: 2e-4,
        gravity: [0.0; 3],
        bx: BoxDims {
            lo: data.lo,
            hi: data.hi,
            periodic: [true, false, false],
        },
        walls: vec![
            PlaneWall::axis(1, data.lo[1], true),
            PlaneWall::axis(1, data.hi[1], false),
            PlaneWall::axis(2, data.lo[2], true),
            PlaneWall::axis(2, data.hi[2], false),
        ],
        no_immobile_wrap: [false; 3],
        sort_every: 0,
        max_overlap_fraction: 0.1,
        escape_margin: 0.0,
        reflect_lo: [false; 3],
        queued_reentry: [false; 3],
    }
}

/// Agreement with LAMMPS: the committed reference trajectory (120 spheres, 4 frozen, walls,
/// friction, 2000 steps of 2 µs) is matched from the same initial state.
pub fn lammps_trajectory() -> Vec<Check> {
    let run = || -> Result<(f64, f64, f64, usize), String> {
        let data = crate::lammps::parse_data(LAMMPS_INITIAL).map_err(|e| e.to_string())?;
        let frames = crate::lammps::parse_dump(LAMMPS_DUMP).map_err(|e| e.to_string())?;
        let last = frames.last().ok_or("empty dump")?;
        let p = particles_from_data(&data, &[2]);
        let params = lammps_params(&data, 2e-6);
        let lx = params.bx.hi[0] - params.bx.lo[0];
        let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, 1);
        w.setup().map_err(|e| e.to_string())?;
        w.run(last.step).map_err(|e| e.to_string())?;
        let idx = w.index_of_ids();
        let c = |n: &str| last.col(n).ok_or(format!("dump has no column {n}"));
        let (cid, cty, cx, cv, cw) = (c("id")?, c("type")?, c("x")?, c("vx")?, c("omegax")?);
        let (mut ex, mut ev, mut ew) = (0.0f64, 0.0f64, 0.0f64);
        let mut n = 0;
        let st = &w.state.p;
        for row in &last.rows {
            if row[cty] as u32 == 2 {
                continue;
            }
            let i = idx[&(row[cid] as u64)];
            let d = 2.0 * st.radius[i];
            for a in 0..3 {
                let mut dx = st.x[i][a] - row[cx + a];
                if a == 0 {
                    dx -= lx * (dx / lx).round();
                }
                ex = ex.max(dx.abs() / d);
                let vs = row[cv + a].abs().max(1e-3);
                ev = ev.max((st.v[i][a] - row[cv + a]).abs() / vs.max(0.1));
                ew = ew.max((st.omega[i][a] - row[cw + a]).abs() / 100.0);
            }
            n += 1;
        }
        Ok((ex, ev, ew, n))
    };
    match run() {
        Ok((ex, ev, ew, n)) => vec![Check::at_most("lammps-trajectory", "max |x - x_LAMMPS| / d after 2000 steps", ex, 1e-8).with_note(format!(
            "{n} moving + 4 frozen spheres, walls, friction, periodic x; LAMMPS 29 Sep 2021 (Debian 20220106) reference; \
             max |v - v_LAMMPS| = {:.2e} m/s, max |ω - ω_LAMMPS| = {:.2e} rad/s",
            ev * 0.1,
            ew * 100.0
        ))],
        Err(e) => vec![Check::failed("lammps-trajectory", "max |x - x_LAMMPS| / d after 2000 steps", e)],
    }
}

/// Result of one benchmark system.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchResult {
    pub system: String,
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub particle_steps_per_s: f64,
    pub seconds: f64,
    pub rebuilds: u64,
    pub skin_m: f64,
    pub contacts_end: u64,
    pub bytes_per_particle: f64,
}

/// Run an anchor system (LAMMPS data file text) for `warm` + `steps` steps with the Table-1 law.
pub fn bench_system(
    name: &str,
    data_text: &str,
    warm: u64,
    steps: u64,
    threads: usize,
) -> Result<BenchResult, String> {
    let data = crate::lammps::parse_data(data_text).map_err(|e| e.to_string())?;
    let p = particles_from_data(&data, &[]);
    let n = p.len();
    let mut params = lammps_params(&data, 2e-6);
    // the anchor systems use collision_steps = 18, for which LAMMPS's 2 µs step obeys SPEC §1
    let m1 = p.mass.iter().cloned().fold(f64::INFINITY, f64::min);
    let inp = timestep::StepRuleInput {
        m1,
        m2: Some(m1),
        has_immobile_or_walls: true,
    };
    let model = HookeHistory::paper_table1();
    let t0 = timestep::hooke_t0(model.kn, &inp);
    timestep::check_dt(params.dt, t0, 18, model.gamma_n).map_err(|e| e.to_string())?;
    params.sort_every = 20;
    // jamflow's default Verlet skin (0.05 d, as for a case without `contact.skin`); the LAMMPS
    // anchor input uses 0.2 mm. The skin changes the cost, not the physics.
    let dmin = 2.0 * p.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    params.skin = crate::neighbor::DEFAULT_SKIN_OVER_DMIN * dmin;
    let mut w = DemWorld::new(params, HookeHistory::paper_table1(), p, threads);
    w.setup().map_err(|e| e.to_string())?;
    w.run(warm).map_err(|e| e.to_string())?;
    let r0 = w.state.rebuilds;
    let t = std::time::Instant::now();
    w.run(steps).map_err(|e| e.to_string())?;
    let secs = t.elapsed().as_secs_f64();
    Ok(BenchResult {
        system: name.to_string(),
        particles: n,
        steps,
        threads,
        particle_steps_per_s: n as f64 * steps as f64 / secs,
        seconds: secs,
        rebuilds: w.state.rebuilds - r0,
        skin_m: w.params.skin,
        contacts_end: w.state.last.pair_contacts + w.state.last.wall_contacts,
        bytes_per_particle: w.memory_bytes() as f64 / n as f64,
    })
}
