//! `jamflow validate sweep`: the sweep machinery through the real command line. The smoke study
//! (or, with `--quick`, a 4-trial micro study) runs in a scratch folder: once uninterrupted as the
//! reference; then killed with SIGKILL several times while trials run and resumed until done;
//! then as N = 1, 2, 3 shards merged. Tables are compared on every column but the wall clock.
//!
//! Check ids: `stats-wilson`, `stats-logistic`, `stats-firth-separated`, `stats-censored`
//! (the study statistics against hand-computed values, milliseconds), `resume-kill`,
//! `resume-skip`, `resume-other-study`, `shards-1`, `shards-2`, `shards-3`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use jamflow_core::Check;
use serde_json::json;

use super::table::{compare_results, read_results};

/// The micro study of `--quick` and of the tests: 4 trials of ≈ 2–4 s (2 φ0 × 2 seeds, a few
/// hundredths of T_journey, short quiet window).
pub const MICRO_STUDY: &str = r#"[study]
name = "micro"
description = "4 trials of a few seconds: sweep machinery tests (resume, shards)"
base = "../cases/orifice_default.toml"
seeds = 2
stop = "at_jam"
observation = 0.04

[axes]
phi0 = [0.05, 0.1]

[set]
develop_time = 0.005
jam.quiet_window = 0.04
output.frame_interval = 0.0
"#;

/// A scratch folder with `studies/study.toml` and `cases/orifice_default.toml`.
pub fn scratch(tag: &str, study_text: &str) -> std::io::Result<(PathBuf, PathBuf)> {
    let d = std::env::temp_dir().join(format!(
        "jamflow-validate-sweep-{}-{tag}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("studies"))?;
    std::fs::create_dir_all(d.join("cases"))?;
    std::fs::write(d.join("cases/orifice_default.toml"), super::SMOKE_BASE)?;
    let study = d.join("studies/study.toml");
    std::fs::write(&study, study_text)?;
    Ok((d, study))
}

/// Run `exe sweep ARGS` to its end; Err with the tail of its stderr when it fails.
fn sweep(exe: &Path, log: &Path, args: &[&str]) -> Result<(), String> {
    let err = std::fs::File::create(log).map_err(|e| e.to_string())?;
    let st = Command::new(exe)
        .arg("sweep")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::from(err))
        .status()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    if st.success() {
        Ok(())
    } else {
        let t = std::fs::read_to_string(log).unwrap_or_default();
        let tail: Vec<&str> = t.lines().rev().take(4).collect();
        Err(format!(
            "jamflow sweep {} exited with {st}: {}",
            args.join(" "),
            tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
        ))
    }
}

fn records(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("trials"))
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .filter(|e| {
                    let n = e.file_name().to_string_lossy().to_string();
                    !n.starts_with('.') && n.ends_with(".json")
                })
                .count()
        })
        .unwrap_or(0)
}

/// When to kill a run.
#[derive(Debug, Clone, Copy)]
pub enum KillAt {
    /// This long after the start.
    After(Duration),
    /// As soon as one more trial record appears than at the start (the moment between a
    /// record and the table regeneration).
    NewRecord,
}

/// The outcome of a kill-and-resume run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct KillRun {
    /// Kills that hit a running sweep.
    pub kills: usize,
    /// Records in the folder at each kill.
    pub records_at_kill: Vec<usize>,
    /// Tables read right after each kill that were inconsistent with the reference (a row
    /// differing, twice, or unparsable), with the reason.
    pub bad_tables: Vec<String>,
    /// Runs needed to finish after the kills.
    pub finishing_runs: usize,
    /// The final table compared with the reference: rows or the differences.
    pub final_compare: Result<usize, String>,
}

/// Kill a sweep of `study` into `out` at each moment of `plan`, then run it to completion, and
/// compare each table with `reference` (a `results.csv` text).
pub fn kill_and_resume(
    exe: &Path,
    study: &Path,
    out: &Path,
    jobs: usize,
    plan: &[KillAt],
    reference: &str,
) -> Result<KillRun, String> {
    let (_, ref_rows) = read_results(reference).map_err(|e| e.to_string())?;
    let log = out.with_extension("log");
    let s = study.display().to_string();
    let o = out.display().to_string();
    let j = jobs.to_string();
    let args = ["sweep", &s, "--out", &o, "--jobs", &j, "--quiet"];
    let mut run = KillRun {
        kills: 0,
        records_at_kill: Vec::new(),
        bad_tables: Vec::new(),
        finishing_runs: 0,
        final_compare: Err("not run".into()),
    };
    for at in plan {
        let before = records(out);
        let err = std::fs::File::create(&log).map_err(|e| e.to_string())?;
        let mut child = Command::new(exe)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::from(err))
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
        let t0 = Instant::now();
        loop {
            std::thread::sleep(Duration::from_millis(5));
            if child.try_wait().map_err(|e| e.to_string())?.is_some() {
                break; // finished before the moment came
            }
            let now = match at {
                KillAt::After(d) => t0.elapsed() >= *d,
                KillAt::NewRecord => records(out) > before,
            };
            if now {
                child.kill().map_err(|e| e.to_string())?; // SIGKILL
                let _ = child.wait();
                run.kills += 1;
                run.records_at_kill.push(records(out));
                break;
            }
        }
        // the table as the kill left it: each row once and equal to the reference's
        if let Ok(text) = std::fs::read_to_string(out.join("results.csv")) {
            match read_results(&text) {
                Err(e) => run
                    .bad_tables
                    .push(format!("after kill {}: {e}", run.kills)),
                Ok((_, rows)) => {
                    for (k, r) in rows {
                        if ref_rows.get(&k) != Some(&r) {
                            run.bad_tables
                                .push(format!("after kill {}: row {k} differs", run.kills));
                        }
                    }
                }
            }
        }
    }
    let mut last = Err("no finishing run".to_string());
    for _ in 0..3 {
        run.finishing_runs += 1;
        last = sweep(exe, &log, &args[1..]);
        if last.is_ok() {
            break;
        }
    }
    run.final_compare = match last {
        Err(e) => Err(e),
        Ok(()) => match std::fs::read_to_string(out.join("results.csv")) {
            Err(e) => Err(e.to_string()),
            Ok(t) => compare_results(&t, reference),
        },
    };
    Ok(run)
}

/// Run `study` as N shards into `base_k` (k = 1..N) and merge them into `base`; returns
/// (rows per shard, the merged table).
pub fn shards_and_merge(
    exe: &Path,
    study: &Path,
    base: &Path,
    n: usize,
    jobs: usize,
) -> Result<(Vec<usize>, String), String> {
    let s = study.display().to_string();
    let j = jobs.to_string();
    let mut dirs = Vec::new();
    let mut rows = Vec::new();
    for k in 1..=n {
        let d = PathBuf::from(format!("{}_{k}", base.display()));
        let ds = d.display().to_string();
        let sh = format!("{k}/{n}");
        sweep(
            exe,
            &d.with_extension("log"),
            &[&s, "--out", &ds, "--shard", &sh, "--jobs", &j, "--quiet"],
        )?;
        let t = std::fs::read_to_string(d.join("results.csv")).map_err(|e| e.to_string())?;
        rows.push(read_results(&t).map_err(|e| e.to_string())?.1.len());
        dirs.push(ds);
    }
    let bs = base.display().to_string();
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", &bs]);
    sweep(exe, &base.with_extension("log"), &args)?;
    let merged = std::fs::read_to_string(base.join("results.csv")).map_err(|e| e.to_string())?;
    Ok((rows, merged))
}

/// The checks: [`stats_checks`] first (milliseconds), then the machinery. `exe` is the jamflow
/// binary (`std::env::current_exe()` from the command line).
pub fn checks(exe: &Path, quick: bool, jobs: usize) -> Vec<Check> {
    let mut out = stats_checks();
    out.extend(machinery_checks(exe, quick, jobs));
    out
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    a.is_finite() && (a - b).abs() <= rel * b.abs().max(1e-300)
}

/// `stats-wilson`, `stats-logistic`, `stats-firth-separated`, `stats-censored`: the study
/// statistics against values computed by hand or independently (plain Newton iterations in
/// python3, no libraries; the derivations are in the unit tests of `jamflow-study`). They run in
/// milliseconds, with and without `--quick`.
pub fn stats_checks() -> Vec<Check> {
    use jamflow_study::stats::Z95;
    use jamflow_study::{censored_mean, fit_logistic, wilson_interval, LogisticMethod};
    let mut out = Vec::new();
    // Wilson 3/10: centre 0.3555066, half-width 0.2477153
    let expect = (0.10779126740630099, 0.6032218525388546);
    let w = wilson_interval(3, 10, Z95);
    let got = w.map(|p| (p.lo, p.hi));
    out.push(
        Check::boolean(
            "stats-wilson",
            "Wilson 95 % interval of 3/10",
            json!([expect.0, expect.1]),
            json!(got.map(|g| [g.0, g.1])),
            got.is_some_and(|g| close(g.0, expect.0, 1e-12) && close(g.1, expect.1, 1e-12)),
        )
        .with_note("hand computation: (p + z^2/2n)/(1 + z^2/n) -+ z/(1 + z^2/n) sqrt(p(1-p)/n + z^2/4n^2), rel. tol 1e-12"),
    );
    // ML logistic on x = 0.1..0.5, k = 0,1,3,6,9 of 10
    let (xs, ks, ns) = ([0.1, 0.2, 0.3, 0.4, 0.5], [0, 1, 3, 6, 9], [10u64; 5]);
    let expect = [
        -5.502137466166982,
        15.160546011702232,
        1.4866042678866882,
        4.069199762032114,
        0.3629247562666907,
    ];
    let f = fit_logistic(&xs, &ks, &ns, LogisticMethod::MaximumLikelihood).ok();
    let got = f.map(|f| {
        [
            f.beta0,
            f.beta1,
            f.se_beta0,
            f.se_beta1,
            f.x_at(0.5).map_or(f64::NAN, |x| x.x),
        ]
    });
    out.push(
        Check::boolean(
            "stats-logistic",
            "ML logistic fit (beta0, beta1, se0, se1, x at P = 0.5) of k = 0,1,3,6,9 of 10 at x = 0.1..0.5",
            json!(expect),
            json!(got),
            f.is_some_and(|f| f.converged)
                && got.is_some_and(|g| g.iter().zip(&expect).all(|(a, b)| close(*a, *b, 1e-8))),
        )
        .with_note("reference: independent Newton iterations in python3; rel. tol 1e-8"),
    );
    // Firth on separated data
    let (xs, ks, ns) = ([0.1, 0.2, 0.3, 0.4], [0, 0, 10, 10], [10u64; 4]);
    let expect = [-15.120324868914887, 60.48129947565955, 0.25];
    let f = fit_logistic(&xs, &ks, &ns, LogisticMethod::Firth).ok();
    let got = f.map(|f| [f.beta0, f.beta1, f.x_at(0.5).map_or(f64::NAN, |x| x.x)]);
    out.push(
        Check::boolean(
            "stats-firth-separated",
            "Firth logistic fit of perfectly separated data (k = 0,0,10,10 of 10 at x = 0.1..0.4): finite, converged, beta0, beta1, x at P = 0.5",
            json!(expect),
            json!({"estimates": got, "converged": f.map(|f| f.converged), "se_beta1": f.map(|f| f.se_beta1)}),
            f.is_some_and(|f| f.converged && f.se_beta1.is_finite())
                && got.is_some_and(|g| g.iter().zip(&expect).all(|(a, b)| close(*a, *b, 1e-8))),
        )
        .with_note("ML has no finite estimate here; reference: python3 Newton with step halving on the penalised likelihood; x at 0.5 = 0.25 by symmetry"),
    );
    // censored mean: jammed 10, 20, 30; censored 50, 40
    let c = censored_mean(&[
        (10.0, true),
        (20.0, true),
        (50.0, false),
        (30.0, true),
        (40.0, false),
    ]);
    let expect = [50.0, 15.945512385147676, 156.78392387870872, 20.0];
    let got = [
        c.mean.unwrap_or(f64::NAN),
        c.lo.unwrap_or(f64::NAN),
        c.hi.unwrap_or(f64::NAN),
        c.jammed_only.map_or(f64::NAN, |m| m.mean),
    ];
    out.push(
        Check::boolean(
            "stats-censored",
            "censored geometric MLE of <N_p> (mean, 95 % lo, hi) and the jammed-only mean: jammed 10, 20, 30; censored at 50, 40",
            json!(expect),
            json!(got),
            got.iter().zip(&expect).all(|(a, b)| close(*a, *b, 1e-12)),
        )
        .with_note("hand computation: 150/3 = 50; 50 exp(-+1.96 sqrt(1/3 + 1/150)); (10+20+30)/3 = 20"),
    );
    out
}

/// The sweep machinery checks (resume-*, shards-*).
pub fn machinery_checks(exe: &Path, quick: bool, jobs: usize) -> Vec<Check> {
    let jobs = jobs.max(1);
    let ids = [
        "resume-kill",
        "resume-skip",
        "resume-other-study",
        "shards-1",
        "shards-2",
        "shards-3",
    ];
    let all_failed = |why: String| -> Vec<Check> {
        ids.iter()
            .map(|id| Check::failed(id, "sweep machinery", why.clone()))
            .collect()
    };
    let (study_name, text) = if quick {
        ("micro (4 trials)", MICRO_STUDY)
    } else {
        ("smoke (studies/smoke.toml)", super::SMOKE_STUDY)
    };
    let (dir, study) = match scratch(if quick { "quick" } else { "smoke" }, text) {
        Ok(x) => x,
        Err(e) => return all_failed(format!("cannot make a scratch folder: {e}")),
    };
    let n_trials = match super::Study::load(&study) {
        Ok(s) => s.trials.len(),
        Err(e) => return all_failed(format!("the {study_name} study does not load: {e:#}")),
    };
    let s = study.display().to_string();
    let j = jobs.to_string();
    // reference: one uninterrupted run
    let rdir = dir.join("reference");
    let rs = rdir.display().to_string();
    let t0 = Instant::now();
    if let Err(e) = sweep(
        exe,
        &dir.join("reference.log"),
        &[&s, "--out", &rs, "--jobs", &j, "--quiet"],
    ) {
        return all_failed(format!("the uninterrupted reference run failed: {e}"));
    }
    let t_ref = t0.elapsed().as_secs_f64();
    let reference = match std::fs::read_to_string(rdir.join("results.csv")) {
        Ok(t) => t,
        Err(e) => return all_failed(format!("no reference results.csv: {e}")),
    };
    let ref_rows = read_results(&reference).map(|r| r.1.len()).unwrap_or(0);
    let what = format!(
        "study {study_name}: {n_trials} trials, {jobs} at a time; reference run {t_ref:.1} s, {ref_rows} rows"
    );
    let mut out = Vec::new();

    // resume-kill
    let plan = [
        KillAt::After(Duration::from_millis(1500)),
        KillAt::NewRecord,
        KillAt::After(Duration::from_millis(2500)),
        KillAt::NewRecord,
    ];
    let t0 = Instant::now();
    out.push(
        match kill_and_resume(exe, &study, &dir.join("killed"), jobs, &plan, &reference) {
            Err(e) => Check::failed("resume-kill", "SIGKILL + resume", e),
            Ok(r) => {
                let pass = r.kills >= 2
                    && r.bad_tables.is_empty()
                    && r.final_compare == Ok(n_trials)
                    && ref_rows == n_trials;
                Check::boolean(
                    "resume-kill",
                    "table after SIGKILLs mid-run and resume vs uninterrupted run (all columns but wall_clock_s)",
                    json!({"kills": ">= 2", "rows": n_trials, "each_trial_once": true, "identical": true, "tables_after_kills_consistent": true}),
                    json!({
                        "kills": r.kills,
                        "records_at_kill": r.records_at_kill,
                        "rows": r.final_compare.as_ref().ok(),
                        "each_trial_once": r.final_compare.is_ok(),
                        "identical": r.final_compare.is_ok(),
                        "tables_after_kills_consistent": r.bad_tables.is_empty(),
                        "finishing_runs": r.finishing_runs,
                    }),
                    pass,
                )
                .with_note(format!(
                    "{what}; kills at 1.5 s, at the first new record, at 2.5 s, at the next new record; {:.1} s in all{}{}",
                    t0.elapsed().as_secs_f64(),
                    r.final_compare.err().map(|e| format!("; final table: {e}")).unwrap_or_default(),
                    if r.bad_tables.is_empty() { String::new() } else { format!("; {}", r.bad_tables.join("; ")) }
                ))
            }
        },
    );

    // resume-skip: rerunning a finished folder runs nothing and leaves the table as it is
    let t0 = Instant::now();
    let rerun = sweep(
        exe,
        &dir.join("rerun.log"),
        &[&s, "--out", &rs, "--jobs", &j, "--quiet"],
    );
    let dt = t0.elapsed().as_secs_f64();
    let after = std::fs::read_to_string(rdir.join("results.csv")).unwrap_or_default();
    let same = after == reference;
    out.push(
        Check::boolean(
            "resume-skip",
            "rerun of a finished sweep: nothing run, results.csv byte-identical",
            json!({"ok": true, "identical_bytes": true}),
            json!({"ok": rerun.is_ok(), "identical_bytes": same, "seconds": dt}),
            rerun.is_ok() && same && dt < 0.5 * t_ref.max(2.0),
        )
        .with_note(format!(
            "{what}{}",
            rerun.err().map(|e| format!("; {e}")).unwrap_or_default()
        )),
    );

    // resume-other-study: another study, or the same study with another base, is refused
    let other_name = dir.join("studies/other.toml");
    let other_case = dir.join("studies/changed.toml");
    let renamed = text.replacen("name = \"", "name = \"other-", 1);
    let changed = format!("{text}\n[run]\ncollision_steps = 21\n");
    let changed = if text.contains("\n[set]\n") {
        text.replace("\n[set]\n", "\n[set]\nrun.collision_steps = 21\n")
    } else {
        changed
    };
    let w1 = std::fs::write(&other_name, renamed);
    let w2 = std::fs::write(&other_case, changed);
    let r1 = sweep(
        exe,
        &dir.join("other.log"),
        &[&other_name.display().to_string(), "--out", &rs, "--quiet"],
    );
    let r2 = sweep(
        exe,
        &dir.join("changed.log"),
        &[&other_case.display().to_string(), "--out", &rs, "--quiet"],
    );
    let after = std::fs::read_to_string(rdir.join("results.csv")).unwrap_or_default();
    let refused1 = r1.as_ref().err().is_some_and(|e| e.contains("holds study"));
    let refused2 = r2
        .as_ref()
        .err()
        .is_some_and(|e| e.contains("another case"));
    out.push(
        Check::boolean(
            "resume-other-study",
            "a different study (name, or base case) is refused in a sweep folder, which stays as it was",
            json!({"other_name_refused": true, "other_case_refused": true, "table_unchanged": true}),
            json!({"other_name_refused": refused1, "other_case_refused": refused2, "table_unchanged": after == reference}),
            w1.is_ok() && w2.is_ok() && refused1 && refused2 && after == reference,
        )
        .with_note(format!(
            "{}; {}",
            r1.err().unwrap_or_else(|| "other name: accepted".into()),
            r2.err().unwrap_or_else(|| "other case: accepted".into())
        )),
    );

    // shards-N
    for n in 1..=3usize {
        let id = format!("shards-{n}");
        let t0 = Instant::now();
        let expect: Vec<usize> = (0..n)
            .map(|k| (0..n_trials).filter(|i| i % n == k).count())
            .collect();
        out.push(match shards_and_merge(exe, &study, &dir.join(format!("shards{n}")), n, jobs) {
            Err(e) => Check::failed(&id, "shards + merge", e),
            Ok((rows, merged)) => {
                let cmp = compare_results(&merged, &reference);
                Check::boolean(
                    &id,
                    &format!("union of --shard k/{n} outputs merged vs the unsharded table (all columns but wall_clock_s)"),
                    json!({"rows_per_shard": expect, "rows": n_trials, "identical": true}),
                    json!({"rows_per_shard": rows, "rows": cmp.as_ref().ok(), "identical": cmp.is_ok()}),
                    rows == expect && cmp == Ok(n_trials),
                )
                .with_note(format!(
                    "{what}; {:.1} s{}",
                    t0.elapsed().as_secs_f64(),
                    cmp.err().map(|e| format!("; {e}")).unwrap_or_default()
                ))
            }
        });
    }
    if out.iter().all(|c| c.pass) {
        let _ = std::fs::remove_dir_all(&dir);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_checks_pass_and_run_in_milliseconds() {
        let t0 = Instant::now();
        let cs = stats_checks();
        assert!(t0.elapsed() < Duration::from_millis(200));
        let ids: Vec<&str> = cs.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "stats-wilson",
                "stats-logistic",
                "stats-firth-separated",
                "stats-censored"
            ]
        );
        for c in &cs {
            assert!(c.pass, "{}: {} vs {}", c.id, c.measured, c.expected);
        }
    }
}
