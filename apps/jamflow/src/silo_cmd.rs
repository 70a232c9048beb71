//! `jamflow run CASE` for a silo case (a `[silo]` table; `docs/silo.md`).

use std::path::{Path, PathBuf};

use anyhow::Result;

/// Run (or with `check`, only build and describe) a silo trial.
#[allow(clippy::too_many_arguments)]
pub fn run(
    case_path: &Path,
    text: &str,
    out: Option<PathBuf>,
    restart: Option<PathBuf>,
    threads: Option<usize>,
    stop_at: Option<f64>,
    quiet: bool,
    check: bool,
) -> Result<i32> {
    let file = case_path.display().to_string();
    let sc = jamflow_io::parse_silo(text, &file)?;
    if restart.is_some() {
        anyhow::bail!(
            "{file}: silo trials do not restart from checkpoints (a trial takes minutes; run it \
             again)"
        );
    }
    let l = jamflow_sim::silo::layout_of(&sc);
    let case = jamflow_sim::silo::silo_to_case(&sc)?;
    let dir = case_path.parent().unwrap_or(Path::new("."));
    let built = jamflow_sim::build(&case, &file, dir)?;
    eprintln!(
        "{}: silo, R = {}, hole {:.4e} m, silo diameter {:.4e} m{}, {} beads + {} fixed spheres, \
         dt = {:.4e} s",
        sc.run.name,
        sc.silo.r_ratio,
        l.hole_diameter_m,
        l.diameter_m,
        if sc.silo.meets_spec_diameter() {
            ""
        } else {
            " (below SPEC §5's 10 R d)"
        },
        built.particles.n_moving(),
        built.particles.len() - built.particles.n_moving(),
        built.params.dt
    );
    if check {
        return Ok(0);
    }
    let opts = jamflow_sim::RunOptions {
        out,
        restart: None,
        threads,
        stop_at,
        quiet,
    };
    let o = jamflow_sim::silo::run_silo(&sc, case_path, text, &opts)?;
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(o.out_dir.join("summary.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    match &o.error {
        Some(e) => {
            eprintln!(
                "silo trial failed: {e}\n(final frame and summary written to {})",
                o.out_dir.display()
            );
            Ok(3)
        }
        None => {
            eprintln!(
                "{}: t = {:.4} s, {}, {} beads discharged, jammed {}; results in {}",
                o.status,
                o.time,
                s["stop_reason"].as_str().unwrap_or("?"),
                s["discharged"],
                s["jammed"],
                o.out_dir.display()
            );
            Ok(0)
        }
    }
}
