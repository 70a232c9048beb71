//! A/B timing of the two-thread pair pass with and without its pushing segment (the first blocks
//! summing the j-side forces as they go; `DemWorld::use_pushing_segment`), in one process:
//! `cargo run --release -p jamflow-sim --example pushing_segment -- CASE [THREADS] [SETTLE] [ROUNDS] [STEPS]`
//! builds the case's particles (a DEM case file, e.g. `cases/dem_bed.toml`), runs SETTLE steps
//! (default 4000) on THREADS threads (default 2), then ROUNDS rounds (default 20) of STEPS steps
//! (default 300) with the segment and STEPS without, alternately, and prints the median µs per
//! step of each and their ratio as JSON. Alternating in one process keeps both variants under the
//! same machine load (this host's speed drifts by tens of per cent within minutes). Both variants
//! give bitwise the same trajectory, so both see the same state; the example checks that by
//! comparing the final state with a run that never switches.

use jamflow_dem::DemWorld;

#[path = "common/ab.rs"]
mod ab;

fn main() -> anyhow::Result<()> {
    let args = ab::Args::from_env();
    let (case_file, num) = (args.case(), |i, d| args.num(i, d));
    let (threads, settle, rounds, steps) = (num(2, 2), num(3, 4000), num(4, 20), num(5, 300));
    let (built, model) = ab::load_hooke(case_file)?;
    let new = || {
        DemWorld::new(
            built.params.clone(),
            model,
            built.particles.clone(),
            threads as usize,
        )
    };
    let mut w = new();
    w.run(settle)?;
    let mut reference = new();
    reference.run(settle)?;
    let (a, b) = ab::alternate(&mut w, rounds, steps, |w, push| w.use_pushing_segment(push))?;
    reference.run(2 * rounds * steps)?;
    let same = w.state.p.x == reference.state.p.x && w.state.p.v == reference.state.p.v;
    println!(
        "{}",
        serde_json::json!({
            "case": case_file, "threads": threads, "particles": w.state.p.len(),
            "contacts": w.state.last.pair_contacts, "wall_contacts": w.state.last.wall_contacts,
            "us_per_step_pushing": a, "us_per_step_gather_all": b, "gather_all_over_pushing": b / a,
            "bitwise_same_as_unswitched_run": same,
        })
    );
    Ok(())
}
