//! `jamflow sweep`: run a study (resumable, parallel, sharded), merge shard folders, emit a
//! Slurm job-array script; and `jamflow validate sweep`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use jamflow_sim::sweep::{self, Study, SweepOptions, TrialProgress};

/// `jamflow sweep STUDY --out DIR [--jobs N] [--shard K/N] [--quiet]`,
/// `jamflow sweep STUDY --emit-slurm [--shards N]`, `jamflow sweep merge DIR… --out DIR`.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The study file (TOML; see docs/sweeps.md).
    pub study: Option<PathBuf>,
    /// Sweep folder (default out/<study name>); rerunning into it resumes.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Trials at once, each on 1 DEM thread (default: one per core; with --emit-slurm: the
    /// CPUs per array task, default 1).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only the trials with index i (in study order, from 0) where i mod N = K - 1.
    #[arg(long)]
    pub shard: Option<String>,
    /// No progress bar, no per-trial lines.
    #[arg(long)]
    pub quiet: bool,
    /// Print a Slurm job-array script for the study (one array task per shard, then a merge).
    #[arg(long = "emit-slurm")]
    pub emit_slurm: bool,
    /// Number of shards of --emit-slurm.
    #[arg(long, default_value_t = 8)]
    pub shards: usize,
    /// Print the trials (index, shard-free key) and exit, with where each stands in the --out
    /// folder (done: jammed or not and its wall clock; running; interrupted; pending) and an
    /// estimate of what is left.
    #[arg(long)]
    pub list: bool,
}

#[derive(Subcommand)]
pub enum SweepAction {
    /// Merge shard folders of one study into one (refuses different studies; a trial in
    /// several folders must have identical results).
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder.
        #[arg(long)]
        out: PathBuf,
    },
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

pub fn run(a: SweepArgs) -> Result<i32> {
    if let Some(SweepAction::Merge { dirs, out }) = a.action {
        let r = sweep::merge(&dirs, &out)?;
        println!(
            "merged {} folders of study '{}' into {}: {} trials ({} in more than one folder, identical), {} of the study missing",
            r.inputs,
            r.study,
            out.display(),
            r.trials,
            r.duplicates,
            r.missing
        );
        return Ok(0);
    }
    let file = a
        .study
        .context("name a study file: jamflow sweep STUDY --out DIR (or jamflow sweep merge DIR... --out DIR)")?;
    let study = Study::load(&file)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&study.name));
    if a.list {
        return list(&study, &out, a.jobs);
    }
    if a.emit_slurm {
        if a.shards == 0 {
            anyhow::bail!("--shards must be at least 1");
        }
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("jamflow"));
        print!(
            "{}",
            sweep::slurm::script(
                &study,
                &absolute(&file),
                &absolute(&out),
                a.shards,
                a.jobs.unwrap_or(1),
                &exe
            )
        );
        return Ok(0);
    }
    let shard = a.shard.as_deref().map(sweep::parse_shard).transpose()?;
    let rep = sweep::run_sweep(
        &study,
        &SweepOptions {
            out: out.clone(),
            jobs: a.jobs.unwrap_or(0),
            shard,
            quiet: a.quiet,
        },
    )?;
    if !a.quiet {
        eprintln!(
            "sweep {}: {} of {} selected trials recorded ({} run now, {} already done){}{}; {:.1} s; {}",
            rep.study,
            rep.skipped + rep.ran,
            rep.selected,
            rep.ran,
            rep.skipped,
            if rep.failed_status > 0 {
                format!(", {} with status failed (unstable run, recorded)", rep.failed_status)
            } else {
                String::new()
            },
            if rep.errors.is_empty() {
                String::new()
            } else {
                format!(", {} not run (rerun to retry)", rep.errors.len())
            },
            rep.wall_clock_s,
            out.join("results.csv").display()
        );
    }
    for (k, e) in &rep.errors {
        eprintln!("error: trial {k}: {e}");
    }
    Ok(if rep.errors.is_empty() { 0 } else { 1 })
}

/// `jamflow validate sweep`: the checks run this very binary.
pub fn validate(quick: bool) -> Vec<jamflow_core::Check> {
    let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    match std::env::current_exe() {
        Ok(exe) => sweep::validate::checks(&exe, quick, jobs),
        Err(e) => vec![jamflow_core::Check::failed(
            "resume-kill",
            "sweep machinery",
            format!("cannot find the jamflow binary: {e}"),
        )],
    }
}

/// `jamflow validate study DIR`: the V25–V36 statements on a sweep folder.
pub fn validate_study(dir: Option<&Path>) -> Result<Vec<jamflow_core::Check>> {
    let dir = dir.context(
        "`jamflow validate study` needs the sweep folder: jamflow validate study DIR [--json]",
    )?;
    jamflow_sim::analysis::validate::validate_dir(dir)
}

/// `--list`: the trials in study order, with their progress in `out` where it has a sweep of the
/// study (read only: a running sweep may hold the folder).
fn list(study: &Study, out: &Path, jobs: Option<usize>) -> Result<i32> {
    use std::io::Write;
    let (study, states, locked) = sweep::progress(study, out)?;
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "# study {} ({} trials, id {})",
        study.name,
        study.trials.len(),
        study.id
    );
    let (mut done, mut jammed, mut started, mut wall) = (0usize, 0usize, 0usize, 0.0f64);
    for (t, s) in study.trials.iter().zip(&states) {
        let state = match s {
            TrialProgress::Recorded(r) => {
                done += 1;
                wall += r.wall_clock_s;
                jammed += r.jammed() as usize;
                let outcome = if r.failed() {
                    "failed"
                } else if r.jammed() {
                    "jammed"
                } else {
                    "not jammed"
                };
                format!("done\t{outcome}\t{:.0} s", r.wall_clock_s)
            }
            TrialProgress::Started => {
                started += 1;
                if locked { "running" } else { "interrupted" }.to_string()
            }
            TrialProgress::Pending => "pending".to_string(),
        };
        if writeln!(o, "{}\t{}\t{state}", t.index, t.key).is_err() {
            return Ok(0); // closed pipe (| head)
        }
    }
    let _ = writeln!(
        o,
        "# {}: {done} of {} done ({jammed} jammed, {:.0} s of trial wall clock), {started} {}, {} pending{}",
        out.display(),
        study.trials.len(),
        wall,
        if locked { "running" } else { "interrupted" },
        study.trials.len() - done - started,
        if locked { "; a sweep is running in the folder" } else { "" }
    );
    let left = sweep::remaining(&study, &states);
    if left.trials > 0 {
        let jobs = jobs
            .filter(|&j| j > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let h = |s: f64| s / 3600.0;
        let est = |what: &str, s: Option<f64>| match s {
            Some(s) => format!(
                "{what} ≈ {:.2} h of trial wall clock ({:.2} h at {jobs} jobs)",
                h(s),
                h(s) / jobs.min(left.trials) as f64
            ),
            None => format!("{what}: no finished trial to scale from"),
        };
        let _ = writeln!(
            o,
            "# left, {} trials: {}; {}",
            left.trials,
            est("at the finished trials' pace", left.pace_s),
            est("if every one runs its whole T_obs", left.whole_s)
        );
    }
    Ok(0)
}
