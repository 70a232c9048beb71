//! Steps the `bench cfd --grid orifice` solver alone, for profiling and instruction counts:
//! `cargo run --release -p jamflow-fluid --example orifice_steps -- STEPS [moving]`
//! runs 100 untimed warm-up steps, then STEPS timed ones (single phase, or with the bench's
//! moving grain cloud), and prints the time per step and a digest of p and u_x, which is the
//! same for builds whose steps are bitwise the same. Instructions per step (as in
//! docs/performance.md): `valgrind --tool=cachegrind` on STEPS = 600 minus a run with STEPS = 0.

use jamflow_fluid::bench::{orifice_bench_solver, GrainCloud};

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let steps: usize = arg(1).and_then(|s| s.parse().ok()).unwrap_or(600);
    let moving = arg(2).as_deref() == Some("moving");
    let mut s = orifice_bench_solver().unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let blobs = GrainCloud::default();
    let mut timed = 0.0;
    for k in 0..100 + steps {
        if moving {
            blobs.apply(&mut s, k);
        }
        let t = std::time::Instant::now();
        if let Err(e) = s.step() {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        if k >= 100 {
            timed += t.elapsed().as_secs_f64();
        }
    }
    let digest: f64 = s.pressure().iter().sum::<f64>() + s.face_velocity(0).iter().sum::<f64>();
    println!(
        "{}",
        serde_json::json!({"steps": steps, "moving": moving,
            "ms_per_step": 1e3 * timed / steps.max(1) as f64, "digest": digest})
    );
}
