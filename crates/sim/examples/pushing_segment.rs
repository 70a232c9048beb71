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
use jamflow_sim::setup::{build, AnyModel};
use std::path::Path;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let case_file = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("cases/dem_bed.toml");
    let num = |i: usize, d: u64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (threads, settle, rounds, steps) = (num(2, 2), num(3, 4000), num(4, 20), num(5, 300));
    let text = std::fs::read_to_string(case_file)?;
    let case = jamflow_io::parse_case(&text, case_file)?;
    let dir = Path::new(case_file).parent().unwrap_or(Path::new("."));
    let built = build(&case, case_file, dir)?;
    let AnyModel::Hooke(model) = built.model else {
        anyhow::bail!("{case_file}: a Hooke case, please");
    };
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
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        for (push, t) in [(true, &mut on), (false, &mut off)] {
            w.use_pushing_segment(push);
            let t0 = Instant::now();
            w.run(steps)?;
            t.push(t0.elapsed().as_secs_f64() * 1e6 / steps as f64);
        }
    }
    reference.run(2 * rounds * steps)?;
    let same = w.state.p.x == reference.state.p.x && w.state.p.v == reference.state.p.v;
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b) = (median(&mut on), median(&mut off));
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
