//! The `jamflow` command line: `run`, `validate`, `bench`.

mod cfd_cmd;
mod coupled_cmd;
mod dem_cmd;
mod silo_cmd;
mod sweep_cmd;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "jamflow",
    version = jamflow_sim::VERSION,
    about = "Coupled CFD-DEM solver for particle jamming studies"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a case file.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's output.dir, else out/<run.name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue from a checkpoint written by an earlier run of the same case.
        #[arg(long)]
        restart: Option<PathBuf>,
        /// Threads (default: the case's run.threads; 0 = all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Stop (writing a checkpoint) when the simulated time reaches this value (s).
        #[arg(long = "stop-at")]
        stop_at: Option<f64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Only load and check the case, print the resolved set-up, write nothing.
        #[arg(long)]
        check: bool,
    },
    /// Validation suites: dem, cfd, coupling, jamming, sweep, study DIR. Every check is reported, failures included.
    Validate {
        /// Suite name: dem | cfd | coupling | jamming | sweep | study
        suite: String,
        /// The sweep folder (only for `study`).
        dir: Option<PathBuf>,
        /// Print a JSON array of checks.
        #[arg(long)]
        json: bool,
        /// Smaller versions of the expensive checks.
        #[arg(long)]
        quick: bool,
    },
    /// Parameter sweeps over trials: `sweep STUDY --out DIR`, `sweep merge DIR... --out DIR`.
    Sweep(sweep_cmd::SweepArgs),
    /// A sweep folder's statistics, tables and the paper's figures (PNG + SVG) with report.html
    /// and report.md.
    Report {
        /// The sweep folder (from `jamflow sweep STUDY --out DIR`).
        dir: PathBuf,
        /// Where to write (default DIR/report).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Benchmarks: dem, cfd, coupled, trial.
    Bench {
        /// dem | cfd | coupled | trial
        target: String,
        /// Print a JSON array, one object per system / grid.
        #[arg(long)]
        json: bool,
        /// Folder with the anchor inputs (LAMMPS / OpenFOAM).
        #[arg(long, default_value = "../shared/anchors")]
        anchors: PathBuf,
        /// CFD: run only this grid (e.g. 50x9x9).
        #[arg(long)]
        grid: Option<String>,
        /// CFD: also run OpenFOAM's icoFoam on the same case and print the ratio.
        #[arg(long = "vs-openfoam")]
        vs_openfoam: bool,
        /// DEM: also run LAMMPS (`lmp`) on the same systems and print the ratio.
        #[arg(long = "vs-lammps")]
        vs_lammps: bool,
        /// Timed steps (DEM default 20000, CFD default 1000).
        #[arg(long)]
        steps: Option<usize>,
        /// DEM: thread counts, comma separated (default 1).
        #[arg(long, default_value = "1")]
        threads: String,
        /// DEM: systems to run, comma separated (default: all four anchor data files).
        #[arg(long)]
        systems: Option<String>,
    },
}

fn main() {
    let code = match real_main() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e:#}");
            2
        }
    };
    std::process::exit(code);
}

fn real_main() -> anyhow::Result<i32> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run {
            case,
            out,
            restart,
            threads,
            stop_at,
            quiet,
            check,
        } => dem_cmd::run(&case, out, restart, threads, stop_at, quiet, check),
        Cmd::Validate {
            suite,
            dir,
            json,
            quick,
        } => {
            if dir.is_some() && suite != "study" {
                anyhow::bail!("only `jamflow validate study DIR` takes a folder");
            }
            let checks = match suite.as_str() {
                "study" => sweep_cmd::validate_study(dir.as_deref())?,
                "dem" => dem_cmd::validate(quick),
                "cfd" => cfd_cmd::validate(quick)?,
                "coupling" => coupled_cmd::validate(quick),
                "sweep" => sweep_cmd::validate(quick),
                "jamming" => jamflow_sim::validate_jamming::checks(
                    quick,
                    std::thread::available_parallelism().map_or(1, |n| n.get()),
                ),
                other => {
                    anyhow::bail!(
                        "unknown validation suite '{other}' (known: dem, cfd, coupling, jamming, sweep, study)"
                    )
                }
            };
            let ok = checks.iter().all(|c| c.pass);
            if json {
                println!("{}", serde_json::to_string_pretty(&checks)?);
            } else {
                for c in &checks {
                    println!(
                        "{} {:<24} {}: expected {}, measured {}, tolerance {}{}",
                        if c.pass { "PASS" } else { "FAIL" },
                        c.id,
                        c.quantity,
                        c.expected,
                        c.measured,
                        c.tolerance,
                        c.note
                            .as_ref()
                            .map(|n| format!(" ({n})"))
                            .unwrap_or_default()
                    );
                }
                let np = checks.iter().filter(|c| c.pass).count();
                println!("{} passed, {} failed", np, checks.len() - np);
            }
            Ok(if ok { 0 } else { 1 })
        }
        Cmd::Sweep(a) => sweep_cmd::run(a),
        Cmd::Report { dir, out, json } => report_cmd(&dir, out.as_deref(), json),
        Cmd::Bench {
            target,
            json,
            anchors,
            grid,
            vs_openfoam,
            vs_lammps,
            steps,
            threads,
            systems,
        } => match target.as_str() {
            "cfd" => {
                cfd_cmd::bench(&cfd_cmd::CfdBenchOptions {
                    grid,
                    vs_openfoam,
                    json,
                    anchors,
                    steps,
                })?;
                Ok(0)
            }
            "dem" => dem_cmd::bench(
                &anchors,
                steps.map(|s| s as u64),
                &threads,
                systems.as_deref(),
                vs_lammps,
                json,
            ),
            "coupled" => coupled_cmd::bench(steps, &threads, json),
            "trial" => coupled_cmd::bench_trial(&threads, json, None),
            other => anyhow::bail!("unknown benchmark '{other}' (known: dem, cfd, coupled, trial)"),
        },
    }
}

/// `jamflow report DIR`.
fn report_cmd(
    dir: &std::path::Path,
    out: Option<&std::path::Path>,
    json: bool,
) -> anyhow::Result<i32> {
    let r = jamflow_sim::study_report::report_dir(dir, out)?;
    if json {
        let v = serde_json::json!({
            "study": r.analysis.study,
            "out": r.out.display().to_string(),
            "trials_recorded": r.analysis.trials_recorded,
            "trials_expected": r.analysis.trials_expected,
            "tables": r.tables.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "files": r.page.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "drawn": r.page.drawn,
            "not_drawn": r.page.not_drawn.iter().map(|n| serde_json::json!({"id": n.id, "reason": n.reason})).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "report of study {} ({} of {} trials): {}",
            r.analysis.study,
            r.analysis.trials_recorded,
            r.analysis.trials_expected,
            r.out.join("report.html").display()
        );
        println!("  figures drawn: {}", r.page.drawn.join(", "));
        for n in &r.page.not_drawn {
            println!("  not drawn: {}: {}", n.id, n.reason);
        }
        println!("  tables: {}", r.out.join("tables").display());
    }
    Ok(0)
}
