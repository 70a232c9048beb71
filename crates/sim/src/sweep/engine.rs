//! Running a study (or one shard of it) into a sweep folder: trials in parallel, one DEM
//! thread each, each finished trial recorded atomically, resume by skipping recorded trials.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use jamflow_core::atomic_write;
use serde::Serialize;

use super::study::{CaseKind, Keep, Shard, Study, Trial};
use super::table::{
    check_records, read_records, record_path, summary_values, write_results, Manifest, TrialRecord,
    FORMAT, SUMMARY_COLUMNS,
};
use crate::run::RunOptions;
use crate::silo::run_silo;
use crate::trial::run_trial;

/// Options of `jamflow sweep STUDY`.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// The sweep folder.
    pub out: PathBuf,
    /// Trials run at once (each with 1 DEM thread); 0 = one per core.
    pub jobs: usize,
    /// Run only this shard's trials.
    pub shard: Option<Shard>,
    /// No progress bar and no per-trial lines.
    pub quiet: bool,
}

/// What a sweep did.
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    pub study: String,
    /// Trials of the study.
    pub trials: usize,
    /// Trials of the shard (= `trials` without a shard).
    pub selected: usize,
    /// Selected trials already recorded when the sweep started (skipped).
    pub skipped: usize,
    /// Trials run and recorded now.
    pub ran: usize,
    /// Recorded trials (now or before) whose status is "failed" (an unstable run: recorded,
    /// it is deterministic).
    pub failed_status: usize,
    /// Trials that could not be run (set-up error, panic); not recorded, run again on resume.
    pub errors: Vec<(String, String)>,
    pub jobs: usize,
    pub wall_clock_s: f64,
}

/// `DIR/sweep.lock`: refuses a second sweep in the same folder while one runs. A lock left by
/// a killed sweep (its process is gone) is taken over.
struct Lock(PathBuf);

fn process_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    if !proc.is_dir() {
        return None;
    }
    match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
        Ok(s) => {
            // state is the field after the parenthesised command name; Z = zombie (dead)
            let state = s
                .rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next());
            Some(state != Some("Z") && state != Some("X"))
        }
        Err(_) => Some(false),
    }
}

impl Lock {
    /// The pid in `dir`'s lock file if that process is alive.
    fn live_holder(dir: &Path) -> Option<u32> {
        std::fs::read_to_string(dir.join("sweep.lock"))
            .ok()
            .and_then(|t| t.trim().parse::<u32>().ok())
            .filter(|&pid| process_alive(pid) == Some(true))
    }

    fn take(dir: &Path) -> Result<Lock> {
        let p = dir.join("sweep.lock");
        let me = std::process::id();
        if let Some(pid) = Self::live_holder(dir).filter(|&pid| pid != me) {
            bail!(
                "{}: another sweep (pid {pid}) is running in this folder; run shards in \
                 separate folders and merge them (remove {} if that process is not a sweep)",
                dir.display(),
                p.display()
            );
        }
        atomic_write(&p, format!("{me}\n").as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
        Ok(Lock(p))
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Prepare a sweep folder for `study`: check what it holds, write the manifest and the copies,
/// regenerate `results.csv`; returns the study with the refinement rounds its records decide
/// (see [`super::refine`]), its manifest and the records already there.
pub fn open_dir(
    study: &Study,
    out: &Path,
) -> Result<(Study, Manifest, BTreeMap<String, TrialRecord>)> {
    std::fs::create_dir_all(out.join("trials"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    if let Some(old) = Manifest::read(out)? {
        if old.study != study.name {
            bail!(
                "{} holds study '{}', not '{}': use another --out folder",
                out.display(),
                old.study,
                study.name
            );
        }
    } else if out.join("results.csv").exists() {
        bail!(
            "{} has a results.csv but no sweep.json: not a sweep folder of this jamflow",
            out.display()
        );
    }
    // temp files of atomic writes a kill interrupted (this sweep holds the folder's lock)
    for d in [out.to_path_buf(), out.join("trials")] {
        if let Ok(rd) = std::fs::read_dir(&d) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with('.') && n.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    let (records, bad) = read_records(out)?;
    for b in &bad {
        eprintln!("warning: ignoring unreadable trial record {b} (the trial runs again)");
    }
    let mut builds: BTreeMap<&str, usize> = BTreeMap::new();
    for r in records.values() {
        if r.jamflow_version != crate::VERSION {
            *builds.entry(r.jamflow_version.as_str()).or_default() += 1;
        }
    }
    for (v, n) in &builds {
        eprintln!(
            "warning: {n} finished trial(s) in {} were run by build {v}, not this one ({}); \
             their rows keep their own jamflow_version",
            out.display(),
            crate::VERSION
        );
    }
    let study = super::refine::expand(study, &records)?;
    let m = Manifest::of(&study);
    check_records(out, &m, &records)?;
    m.write(out)?;
    atomic_write(&out.join("study.toml"), study.text.as_bytes())?;
    atomic_write(&out.join("base_case.toml"), study.base_text.as_bytes())?;
    write_results(out, &m, &records)?;
    Ok((study, m, records))
}

/// Remove what `keep` does not keep from a finished trial's folder.
fn prune(dir: &Path, keep: Keep) -> std::io::Result<()> {
    if keep == Keep::All {
        return Ok(());
    }
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().to_string();
        let keep_it = match keep {
            Keep::All => true,
            Keep::Summary => name == "summary.json" || name == "case.toml",
            Keep::Tables => name == "summary.json" || name == "case.toml" || name.ends_with(".csv"),
        };
        if !keep_it {
            if e.file_type()?.is_dir() {
                std::fs::remove_dir_all(e.path())?;
            } else {
                std::fs::remove_file(e.path())?;
            }
        }
    }
    Ok(())
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Run one trial into `out/trials/<stem>/` and record it. The record is written last, after
/// the trial's output is complete; a trial killed before that leaves no record and is run
/// again (its folder is cleared first).
pub fn run_one(study: &Study, t: &Trial, out: &Path) -> Result<TrialRecord> {
    let dir = out.join("trials").join(&t.stem);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot clear {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let case_path = dir.join("case.toml");
    atomic_write(&case_path, t.case_text.as_bytes())?;
    let opts = RunOptions {
        out: Some(dir.clone()),
        restart: None,
        threads: Some(1),
        stop_at: None,
        quiet: true,
    };
    let t0 = Instant::now();
    // an unstable run returns Ok (status "failed" in its summary) and is recorded as such
    let run = || -> Result<crate::run::RunOutcome> {
        match t.kind {
            CaseKind::Orifice => run_trial(&t.case()?, &case_path, &t.case_text, &opts),
            CaseKind::Silo => run_silo(&t.silo_case()?, &case_path, &t.case_text, &opts),
        }
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(run))
        .map_err(|p| anyhow!("trial panicked: {}", panic_text(p.as_ref())))??;
    let sp = dir.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&sp).with_context(|| format!("cannot read {}", sp.display()))?,
    )
    .with_context(|| format!("{}: not JSON", sp.display()))?;
    prune(&dir, study.keep).with_context(|| format!("cannot prune {}", dir.display()))?;
    let wall = summary["wall_clock_s"]
        .as_f64()
        .unwrap_or_else(|| t0.elapsed().as_secs_f64());
    let rec = TrialRecord {
        format: FORMAT,
        study: study.name.clone(),
        key: t.key.clone(),
        stem: t.stem.clone(),
        seed: t.seed,
        point: t.point.clone(),
        case_hash: t.case_hash.clone(),
        jamflow_version: crate::VERSION.to_string(),
        columns: SUMMARY_COLUMNS.iter().map(|c| c.0.to_string()).collect(),
        values: summary_values(&summary),
        wall_clock_s: wall,
    };
    atomic_write(
        &record_path(out, &t.stem),
        &serde_json::to_vec_pretty(&rec)?,
    )
    .with_context(|| format!("cannot write the record of {}", t.key))?;
    Ok(rec)
}

/// A rough upper bound of a trial's cost (DEM particle-steps over the whole observation time),
/// to start the longest trials first so that the cores stay busy to the end. Only the order in
/// which trials run depends on it, never a result or the table's order.
pub fn estimated_cost(t: &Trial) -> f64 {
    if t.kind == CaseKind::Silo {
        return silo_cost(t);
    }
    let Ok(tc) = t.case() else { return 0.0 };
    let tr = &tc.trial;
    let d = tr.diameter();
    let n = tr.phi0 * tr.duct_length * tr.duct_width * tr.duct_width
        / (std::f64::consts::PI / 6.0 * d * d * d);
    let sim = tr.t_obs() + tr.jam.quiet_window * tr.t_journey();
    let dt = (tr.rho_s * d * d * d / tc.contact.kn.max(1e-30)).sqrt();
    let c = n * sim / dt;
    if c.is_finite() {
        c
    } else {
        0.0
    }
}

/// The silo analogue of [`estimated_cost`]: the inventory over the longest trial time
/// (settling + discharge + one quiet window), larger holes first among equal inventories.
fn silo_cost(t: &Trial) -> f64 {
    let Ok(sc) = t.silo_case() else { return 0.0 };
    let s = &sc.silo;
    let sim = s.settle_max_time + s.max_discharge_time + s.quiet_window;
    let dt = (s.rho_s * s.d * s.d * s.d / sc.contact.kn.max(1e-30)).sqrt();
    let c = s.inventory as f64 * sim / dt * s.r_ratio;
    if c.is_finite() {
        c
    } else {
        0.0
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run the study's (shard's) trials that `opts.out` does not hold yet; then, for a study with
/// `[refine]` and no shard, the refinement rounds (each decided once the trials before it are
/// finished; see [`super::refine`]).
pub fn run_sweep(study: &Study, opts: &SweepOptions) -> Result<SweepReport> {
    let wall0 = Instant::now();
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let _lock = Lock::take(&opts.out)?;
    let mut report: Option<SweepReport> = None;
    loop {
        let (expanded, m, records) = open_dir(study, &opts.out)?;
        let b = run_batch(&expanded, &m, records, opts)?;
        let first = report.is_none();
        let nothing_new = b.ran == 0;
        let stop = !b.errors.is_empty() || opts.shard.is_some() || study.refine.is_none();
        let r = report.get_or_insert_with(|| b.clone());
        if !first {
            r.ran += b.ran;
            r.errors.extend(b.errors.iter().cloned());
        }
        r.trials = b.trials;
        r.selected = b.selected;
        r.failed_status = b.failed_status;
        if stop || nothing_new {
            break;
        }
    }
    let mut r = report.expect("one batch ran");
    r.wall_clock_s = wall0.elapsed().as_secs_f64();
    Ok(r)
}

/// Run the trials of `study` (as expanded so far) that have no record yet.
fn run_batch(
    study: &Study,
    m: &Manifest,
    mut records: BTreeMap<String, TrialRecord>,
    opts: &SweepOptions,
) -> Result<SweepReport> {
    let wall0 = Instant::now();
    let m = m.clone();
    let selected = study.selected(opts.shard);
    let mut todo: Vec<&Trial> = selected
        .iter()
        .copied()
        .filter(|t| !records.contains_key(&t.key))
        .collect();
    // longest first (stable: equal estimates keep study order)
    let cost: BTreeMap<usize, f64> = todo.iter().map(|t| (t.index, estimated_cost(t))).collect();
    todo.sort_by(|a, b| cost[&b.index].total_cmp(&cost[&a.index]));
    let skipped = selected.len() - todo.len();
    let jobs = if opts.jobs == 0 {
        default_jobs()
    } else {
        opts.jobs
    };
    let workers = jobs.min(todo.len());
    let shard_txt = opts
        .shard
        .map(|s| format!(" (shard {s}: {} trials)", selected.len()))
        .unwrap_or_default();
    let terminal = std::io::stderr().is_terminal();
    if !opts.quiet {
        eprintln!(
            "sweep {}: {} trials{shard_txt}; {skipped} already done, {} to run, {jobs} at a time, \
             1 DEM thread each; results in {}",
            study.name,
            study.trials.len(),
            todo.len(),
            opts.out.join("results.csv").display()
        );
    }
    let pb = if opts.quiet || !terminal || todo.is_empty() {
        ProgressBar::hidden()
    } else {
        let pb =
            ProgressBar::with_draw_target(Some(todo.len() as u64), ProgressDrawTarget::stderr());
        pb.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} trials  ETA {eta}  {msg}",
            )
            .unwrap(),
        );
        pb.enable_steady_tick(std::time::Duration::from_millis(500));
        pb
    };
    let mut ran = 0usize;
    let mut errors: Vec<(String, String)> = Vec::new();
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Result<TrialRecord>)>();
    let mut write_error: Option<anyhow::Error> = None;
    std::thread::scope(|s| -> Result<()> {
        for w in 0..workers {
            let tx = tx.clone();
            let todo = &todo;
            let next = &next;
            let out = &opts.out;
            std::thread::Builder::new()
                .name(format!("sweep-{w}"))
                .stack_size(64 << 20)
                .spawn_scoped(s, move || loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= todo.len() {
                        break;
                    }
                    let r = run_one(study, todo[i], out);
                    if tx.send((i, r)).is_err() {
                        break;
                    }
                })
                .context("cannot start a sweep thread")?;
        }
        drop(tx);
        for (i, r) in rx {
            let t = todo[i];
            match r {
                Ok(rec) => {
                    ran += 1;
                    let line = format!(
                        "[{}/{}] {}: {} (jammed {}, {:.1} s)",
                        ran + errors.len(),
                        todo.len(),
                        t.key,
                        rec.values[0],
                        rec.values[2],
                        rec.wall_clock_s
                    );
                    records.insert(rec.key.clone(), rec);
                    if let Err(e) = write_results(&opts.out, &m, &records) {
                        write_error.get_or_insert(e);
                    }
                    if !opts.quiet && !terminal {
                        eprintln!("{line}");
                    }
                    pb.set_message(t.key.clone());
                }
                Err(e) => {
                    let msg = format!("{e:#}");
                    if !opts.quiet {
                        pb.suspend(|| eprintln!("trial {} not run: {msg}", t.key));
                    }
                    errors.push((t.key.clone(), msg));
                }
            }
            pb.inc(1);
        }
        Ok(())
    })?;
    pb.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e);
    }
    // a last regeneration (also covers a sweep with nothing to run)
    write_results(&opts.out, &m, &records)?;
    let failed_status = selected
        .iter()
        .filter(|t| records.get(&t.key).is_some_and(|r| r.failed()))
        .count();
    Ok(SweepReport {
        study: study.name.clone(),
        trials: study.trials.len(),
        selected: selected.len(),
        skipped,
        ran,
        failed_status,
        errors,
        jobs,
        wall_clock_s: wall0.elapsed().as_secs_f64(),
    })
}

/// Where one trial of a sweep folder stands (`jamflow sweep STUDY --out DIR --list`).
#[derive(Debug, Clone, PartialEq)]
pub enum TrialProgress {
    /// Recorded: in `results.csv`, with its record.
    Recorded(Box<TrialRecord>),
    /// Its folder exists but it has no record: running now, or interrupted (it runs again, from
    /// the start, at the next sweep into the folder).
    Started,
    /// Not started.
    Pending,
}

/// What a sweep folder holds of a study, read without touching it (no lock taken, nothing
/// written): the study with the refinement rounds its records decide, each trial's progress in
/// that study's order, and whether a live sweep holds the folder.
pub fn progress(study: &Study, out: &Path) -> Result<(Study, Vec<TrialProgress>, bool)> {
    let (records, _) = read_records(out)?;
    let study = super::refine::expand(study, &records)?;
    check_records(out, &Manifest::of(&study), &records)?;
    let states = study
        .trials
        .iter()
        .map(|t| match records.get(&t.key) {
            Some(r) => TrialProgress::Recorded(Box::new(r.clone())),
            None if out.join("trials").join(&t.stem).is_dir() => TrialProgress::Started,
            None => TrialProgress::Pending,
        })
        .collect();
    Ok((study, states, Lock::live_holder(out).is_some()))
}

/// What is left of a sweep folder's trials (the started and pending ones), in trial wall-clock
/// seconds — one core each, so divide by the jobs for the sweep's wall clock — projected from the
/// finished trials with [`estimated_cost`] as the unit: a remaining trial is taken to cost its
/// estimated cost times the finished trials' wall clock per unit of it. A started trial counts
/// whole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Remaining {
    /// Started and pending trials.
    pub trials: usize,
    /// If every remaining trial runs its whole observation time: the rate of the finished trials
    /// that did (not jammed, not failed). None before one has finished.
    pub whole_s: Option<f64>,
    /// At the rate of all finished trials (those that jammed stopped early), so as if the rest
    /// jam as the finished ones did. None before one has finished.
    pub pace_s: Option<f64>,
}

/// [`Remaining`] of `study`'s trials in the progress `states` (of [`progress`], same order).
pub fn remaining(study: &Study, states: &[TrialProgress]) -> Remaining {
    let (mut left, mut n) = (0.0, 0usize);
    let (mut wall_all, mut cost_all, mut wall_whole, mut cost_whole) = (0.0, 0.0, 0.0, 0.0);
    for (t, s) in study.trials.iter().zip(states) {
        let c = estimated_cost(t);
        match s {
            TrialProgress::Recorded(r) => {
                if r.failed() {
                    continue;
                }
                wall_all += r.wall_clock_s;
                cost_all += c;
                if !r.jammed() {
                    wall_whole += r.wall_clock_s;
                    cost_whole += c;
                }
            }
            TrialProgress::Started | TrialProgress::Pending => {
                left += c;
                n += 1;
            }
        }
    }
    let rate = |w: f64, c: f64| (c > 0.0).then(|| left * w / c);
    Remaining {
        trials: n,
        whole_s: rate(wall_whole, cost_whole),
        pace_s: rate(wall_all, cost_all),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::validate::{scratch, MICRO_STUDY};

    fn record(t: &Trial, jammed: bool, wall: f64) -> TrialProgress {
        TrialProgress::Recorded(Box::new(TrialRecord {
            format: FORMAT,
            study: "micro".into(),
            key: t.key.clone(),
            stem: t.stem.clone(),
            seed: t.seed,
            point: Vec::new(),
            case_hash: String::new(),
            jamflow_version: String::new(),
            columns: vec!["status".into(), "jammed".into()],
            values: vec!["ok".into(), jammed.to_string()],
            wall_clock_s: wall,
        }))
    }

    #[test]
    fn remaining_time_scales_the_finished_trials_rate_by_the_estimated_cost() {
        let (dir, file) = scratch("remaining", MICRO_STUDY).unwrap();
        let study = Study::load(&file).unwrap();
        let c: Vec<f64> = study.trials.iter().map(estimated_cost).collect();
        assert!(c.iter().all(|&x| x > 0.0), "{c:?}");
        let t = &study.trials;
        // nothing finished: no rate yet
        let none = remaining(&study, &vec![TrialProgress::Pending; 4]);
        assert_eq!((none.trials, none.whole_s, none.pace_s), (4, None, None));
        // trial 0 ran its whole T_obs in 10 s, trial 1 jammed after 2 s; 2 running, 3 pending
        let states = vec![
            record(&t[0], false, 10.0),
            record(&t[1], true, 2.0),
            TrialProgress::Started,
            TrialProgress::Pending,
        ];
        let r = remaining(&study, &states);
        let left = c[2] + c[3];
        assert_eq!(r.trials, 2);
        assert!((r.whole_s.unwrap() - left * 10.0 / c[0]).abs() <= 1e-9 * r.whole_s.unwrap());
        assert!(
            (r.pace_s.unwrap() - left * 12.0 / (c[0] + c[1])).abs() <= 1e-9 * r.pace_s.unwrap()
        );
        // only jammed trials finished: no whole-T_obs rate
        let states = vec![
            record(&t[0], true, 1.0),
            TrialProgress::Pending,
            TrialProgress::Pending,
            TrialProgress::Pending,
        ];
        assert_eq!(remaining(&study, &states).whole_s, None);
        let _ = std::fs::remove_dir_all(dir);
    }
}
