//! A/B timing of the force passes with and without the fixed-only blocks left to on-demand
//! completion (`DemWorld::use_fixed_forces_on_demand`), in one process:
//! `cargo run --release -p jamflow-sim --example fixed_on_demand -- CASE [THREADS] [SETTLE] [ROUNDS] [STEPS] [FIXED_PERCENT]`
//! builds the case's particles (a DEM case file, default `cases/dem_bed.toml`), runs SETTLE steps
//! (default 4000), then freezes the lowest FIXED_PERCENT per cent of the particles by height
//! (default 48, the orifice trial's 1287 lining spheres among 2673 particles) as fixed spheres
//! under a resting bed, runs SETTLE steps more on THREADS threads (default 1), then ROUNDS rounds
//! (default 20) of STEPS steps (default 300) with the fixed forces on demand and STEPS with them
//! computed at every step, alternately, and prints the median µs per step of each and their ratio
//! as JSON. Alternating in one process keeps both variants under the same machine load. Both
//! variants give bitwise the same trajectory; the example checks that against a run that never
//! switches.

use jamflow_dem::{DemWorld, State};

#[path = "common/ab.rs"]
mod ab;

fn main() -> anyhow::Result<()> {
    let args = ab::Args::from_env();
    let (case_file, num) = (args.case(), |i, d| args.num(i, d));
    let (threads, settle, rounds, steps) = (num(2, 1), num(3, 4000), num(4, 20), num(5, 300));
    let fixed_percent = num(6, 48).min(95) as usize;
    let (mut built, model) = ab::load_hooke(case_file)?;
    // the frozen bed spans the periodic axis: its spheres must touch moving ones through it
    built.params.no_immobile_wrap = [false; 3];
    let mut bed = DemWorld::new(built.params.clone(), model, built.particles.clone(), 1);
    bed.run(settle)?;
    let mut p = bed.state.p.clone();
    let mut by_height: Vec<usize> = (0..p.len()).collect();
    by_height.sort_by(|&a, &b| p.x[a][2].total_cmp(&p.x[b][2]));
    for &i in &by_height[..p.len() * fixed_percent / 100] {
        p.state[i] = State::Fixed;
    }
    // everything at rest: the moving grains settle onto the fixed ones
    p.v.fill([0.0; 3]);
    p.omega.fill([0.0; 3]);
    let new = || -> anyhow::Result<DemWorld<_>> {
        let mut w = DemWorld::new(built.params.clone(), model, p.clone(), threads as usize);
        w.run(settle)?;
        Ok(w)
    };
    let mut w = new()?;
    let mut reference = new()?;
    let (a, b) = ab::alternate(&mut w, rounds, steps, |w, on| {
        w.use_fixed_forces_on_demand(on)
    })?;
    reference.run(2 * rounds * steps)?;
    let same = w.state.p.x == reference.state.p.x
        && w.state.p.v == reference.state.p.v
        && w.state.p.f == reference.state.p.f
        && w.state.p.torque == reference.state.p.torque;
    let fixed = w
        .state
        .p
        .state
        .iter()
        .filter(|&&s| s == State::Fixed)
        .count();
    println!(
        "{}",
        serde_json::json!({
            "case": case_file, "threads": threads, "particles": w.state.p.len(), "fixed": fixed,
            "contacts": w.state.last.pair_contacts, "wall_contacts": w.state.last.wall_contacts,
            "us_per_step_on_demand": a, "us_per_step_every_step": b,
            "every_step_over_on_demand": b / a, "bitwise_same_as_unswitched_run": same,
        })
    );
    Ok(())
}
