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
    let (settle, rounds, steps) = (num(2, 4000), num(3, 20), num(4, 300));
    let text = std::fs::read_to_string(case_file)?;
    let case = jamflow_io::parse_case(&text, case_file)?;
    let dir = Path::new(case_file).parent().unwrap_or(Path::new("."));
    let built = build(&case, case_file, dir)?;
    let AnyModel::Hooke(model) = built.model else {
        anyhow::bail!("{case_file}: the four-lane law exists for the Hooke model only");
    };
    let mut w = DemWorld::new(built.params.clone(), model, built.particles.clone(), 1);
    w.run(settle)?;
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        for (simd, t) in [(true, &mut on), (false, &mut off)] {
            w.use_simd(simd);
            let t0 = Instant::now();
            w.run(steps)?;
            t.push(t0.elapsed().as_secs_f64() * 1e6 / steps as f64);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b) = (median(&mut on), median(&mut off));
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
