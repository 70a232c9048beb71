//! A/B timing of the DEM pair pass with and without the four-lane contact law, in one process:
//! `cargo run --release -p jamflow-sim --example contact_lanes -- CASE [SETTLE] [ROUNDS] [STEPS]`
//! builds the case's particles (a DEM case file, e.g. `cases/dem_bed.toml`), runs SETTLE steps
//! (default 4000), then ROUNDS rounds (default 20) of STEPS steps (default 300) with the
//! four-lane law and STEPS without, alternately, on one thread, and prints the median µs per
//! step of each and their ratio as JSON. Alternating in one process keeps both variants under
//! the same machine load (this host's speed drifts by tens of per cent within minutes). The two
//! variants give bitwise the same trajectory (test
//! `four_lane_and_scalar_pair_passes_give_bitwise_the_same_run`), so both see the same state.

use jamflow_dem::DemWorld;

#[path = "common/ab.rs"]
mod ab;

fn main() -> anyhow::Result<()> {
    let args = ab::Args::from_env();
    let (case_file, num) = (args.case(), |i, d| args.num(i, d));
    let (settle, rounds, steps) = (num(2, 4000), num(3, 20), num(4, 300));
    let (built, model) = ab::load_hooke(case_file)?;
    let mut w = DemWorld::new(built.params.clone(), model, built.particles.clone(), 1);
    w.run(settle)?;
    let (a, b) = ab::alternate(&mut w, rounds, steps, |w, simd| w.use_simd(simd))?;
    w.use_simd(true);
    println!(
        "{}",
        serde_json::json!({
            "case": case_file, "particles": w.state.p.len(), "contacts": w.state.last.pair_contacts,
            "wall_contacts": w.state.last.wall_contacts, "four_lanes_available": w.simd_active(),
            "us_per_step_four_lanes": a, "us_per_step_scalar": b, "scalar_over_four_lanes": b / a,
        })
    );
    Ok(())
}
