//! Shared by the in-process A/B examples (`contact_lanes`, `pushing_segment`): load a Hooke DEM
//! case and time two variants of a world alternately on the same state.

use jamflow_dem::{DemWorld, HookeHistory};
use jamflow_sim::setup::{build, AnyModel, Built};
use std::path::Path;
use std::time::Instant;

/// Command-line arguments: the case file first (default `cases/dem_bed.toml`), then numbers.
pub struct Args(Vec<String>);

impl Args {
    pub fn from_env() -> Self {
        Args(std::env::args().collect())
    }

    pub fn case(&self) -> &str {
        self.0.get(1).map_or("cases/dem_bed.toml", String::as_str)
    }

    /// Argument `i` as a number, `default` when absent or not a number.
    pub fn num(&self, i: usize, default: u64) -> u64 {
        self.0
            .get(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    }
}

/// The particles and parameters of a DEM case file with the Hooke law.
pub fn load_hooke(case_file: &str) -> anyhow::Result<(Built, HookeHistory)> {
    let text = std::fs::read_to_string(case_file)?;
    let case = jamflow_io::parse_case(&text, case_file)?;
    let dir = Path::new(case_file).parent().unwrap_or(Path::new("."));
    let built = build(&case, case_file, dir)?;
    let AnyModel::Hooke(model) = &built.model else {
        anyhow::bail!("{case_file}: a case with the Hooke model, please");
    };
    let model = *model;
    Ok((built, model))
}

/// `rounds` rounds of `steps` steps with `set(w, true)` then `steps` with `set(w, false)`; the
/// median µs per step of each variant.
pub fn alternate(
    w: &mut DemWorld<HookeHistory>,
    rounds: u64,
    steps: u64,
    mut set: impl FnMut(&mut DemWorld<HookeHistory>, bool),
) -> anyhow::Result<(f64, f64)> {
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        for (variant, t) in [(true, &mut on), (false, &mut off)] {
            set(w, variant);
            let t0 = Instant::now();
            w.run(steps)?;
            t.push(t0.elapsed().as_secs_f64() * 1e6 / steps as f64);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok((median(&mut on), median(&mut off)))
}
