//! The `jamflow` command line.

mod cfd_cmd;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "jamflow", version, about = "Coupled CFD-DEM solver for particle jamming studies")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Validation suites (dem, cfd).
    Validate {
        /// Suite name: dem | cfd
        suite: String,
        /// Print a JSON array of checks.
        #[arg(long)]
        json: bool,
        /// Smaller versions of the expensive checks.
        #[arg(long)]
        quick: bool,
    },
    /// Benchmarks (dem, cfd).
    Bench {
        /// dem | cfd
        target: String,
        #[arg(long)]
        json: bool,
        #[arg(long, default_value = "../shared/anchors")]
        anchors: PathBuf,
        #[arg(long)]
        grid: Option<String>,
        #[arg(long = "vs-openfoam")]
        vs_openfoam: bool,
        #[arg(long)]
        steps: Option<usize>,
    },
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Validate { suite, json, quick } => {
            let checks = match suite.as_str() {
                "cfd" => cfd_cmd::validate(quick)?,
                other => anyhow::bail!("unknown validation suite '{other}'"),
            };
            let ok = checks.iter().all(|c| c.pass);
            if json {
                println!("{}", serde_json::to_string_pretty(&checks)?);
            } else {
                for c in &checks {
                    println!("{} {}: {} (expected {}, measured {}, tol {})", if c.pass { "PASS" } else { "FAIL" }, c.id, c.quantity, c.expected, c.measured, c.tolerance);
                }
            }
            if !ok {
                std::process::exit(1);
            }
        }
        Cmd::Bench { target, json, anchors, grid, vs_openfoam, steps } => match target.as_str() {
            "cfd" => cfd_cmd::bench(&cfd_cmd::CfdBenchOptions { grid, vs_openfoam, json, anchors, steps })?,
            other => anyhow::bail!("unknown benchmark '{other}'"),
        },
    }
    Ok(())
}
