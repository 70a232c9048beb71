//! `jamflow sweep` end to end through the real binary: a 4-trial micro study run uninterrupted,
//! killed with SIGKILL mid-run and resumed, and run as 2 shards merged — the tables must agree
//! on every column but the wall clock, each trial exactly once. Plus study-file errors, the
//! refusals (another study in the same folder, merging different studies), --emit-slurm, and
//! the result hash of the same trials under two study names.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use jamflow_sim::sweep::table::read_results;
use jamflow_sim::sweep::validate::MICRO_STUDY;
use jamflow_sim::sweep::{compare_results, SMOKE_BASE};

fn jamflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_jamflow"))
}

/// A scratch folder with `studies/micro.toml` (the given text) and `cases/orifice_default.toml`.
fn scratch(name: &str, study: &str) -> (PathBuf, PathBuf) {
    let d = std::env::temp_dir().join(format!("jamflow-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("studies")).unwrap();
    std::fs::create_dir_all(d.join("cases")).unwrap();
    std::fs::write(d.join("cases/orifice_default.toml"), SMOKE_BASE).unwrap();
    let s = d.join("studies/micro.toml");
    std::fs::write(&s, study).unwrap();
    (d, s)
}

fn sweep(args: &[&str]) -> Output {
    jamflow().arg("sweep").args(args).output().unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "jamflow sweep failed: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

fn records(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("trials")).map_or(0, |rd| {
        rd.filter_map(Result::ok)
            .filter(|e| {
                let n = e.file_name().to_string_lossy().to_string();
                !n.starts_with('.') && n.ends_with(".json")
            })
            .count()
    })
}

fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("results.csv")).unwrap()
}

#[test]
fn sweep_kill_resume_and_shards_equal_the_uninterrupted_run() {
    let t0 = Instant::now();
    let (d, study) = scratch("main", MICRO_STUDY);
    let s = study.to_str().unwrap();
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();

    // uninterrupted reference
    let (rd, kd, s1, s2, md) = (
        p("ref"),
        p("killed"),
        p("shard_1"),
        p("shard_2"),
        p("merged"),
    );
    ok(&sweep(&[s, "--out", &rd, "--jobs", "2", "--quiet"]));
    let reference = table(Path::new(&rd));
    let (_, ref_rows) = read_results(&reference).unwrap();
    assert_eq!(ref_rows.len(), 4, "{reference}");
    assert!(
        Path::new(&rd).join("study.toml").exists() && Path::new(&rd).join("sweep.json").exists()
    );
    let t_ref = t0.elapsed();

    // SIGKILL as soon as the first trial is recorded (the others are in flight), then resume
    let mut child = jamflow()
        .args(["sweep", s, "--out", &kd, "--jobs", "2", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let kdir = PathBuf::from(&kd);
    let killed_mid_run = loop {
        std::thread::sleep(Duration::from_millis(5));
        if child.try_wait().unwrap().is_some() {
            break false;
        }
        if records(&kdir) >= 1 {
            child.kill().unwrap();
            child.wait().unwrap();
            break true;
        }
    };
    assert!(
        killed_mid_run,
        "the sweep finished before it could be killed"
    );
    let at_kill = records(&kdir);
    assert!(at_kill < 4, "all trials were done at the kill");
    // the table the kill left: parseable, each row once and equal to the reference's
    if let Ok(t) = std::fs::read_to_string(kdir.join("results.csv")) {
        let (_, rows) = read_results(&t).unwrap();
        for (k, r) in rows {
            assert_eq!(ref_rows.get(&k), Some(&r), "row {k} after the kill");
        }
    }
    // --list reads the folder the kill left: the recorded trials done, the others interrupted or
    // pending, no sweep running
    let listing = |dir: &str| {
        let o = sweep(&[s, "--out", dir, "--list"]);
        ok(&o);
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let l = listing(&kd);
    let rows: Vec<&str> = l.lines().filter(|r| !r.starts_with('#')).collect();
    assert_eq!(rows.len(), 4, "{l}");
    assert_eq!(
        rows.iter().filter(|r| r.contains("\tdone\t")).count(),
        at_kill,
        "{l}"
    );
    assert!(
        rows.iter().all(|r| r.contains("\tdone\t")
            || r.ends_with("\tinterrupted")
            || r.ends_with("\tpending")),
        "{l}"
    );
    assert!(
        l.contains(&format!("{at_kill} of 4 done")) && !l.contains("a sweep is running"),
        "{l}"
    );
    let o = sweep(&[s, "--out", &kd, "--jobs", "2"]);
    ok(&o);
    assert!(listing(&kd).contains("4 of 4 done"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{at_kill} already done")), "{err}");
    assert_eq!(compare_results(&table(&kdir), &reference), Ok(4));
    // a rerun of a finished folder runs nothing and keeps the table byte for byte
    let before = table(&kdir);
    ok(&sweep(&[s, "--out", &kd, "--quiet"]));
    assert_eq!(table(&kdir), before);

    // two shards + merge
    ok(&sweep(&[
        s, "--out", &s1, "--shard", "1/2", "--jobs", "2", "--quiet",
    ]));
    ok(&sweep(&[
        s, "--out", &s2, "--shard", "2/2", "--jobs", "2", "--quiet",
    ]));
    assert_eq!(read_results(&table(Path::new(&s1))).unwrap().1.len(), 2);
    assert_eq!(read_results(&table(Path::new(&s2))).unwrap().1.len(), 2);
    let o = sweep(&["merge", &s1, &s2, "--out", &md]);
    ok(&o);
    assert_eq!(compare_results(&table(Path::new(&md)), &reference), Ok(4));
    // merging the merged folder with a shard again: duplicates are identical, nothing changes
    ok(&sweep(&["merge", &md, &s1, "--out", &md]));
    assert_eq!(compare_results(&table(Path::new(&md)), &reference), Ok(4));

    // refusals: another study in the same folder; merging different studies
    let other = d.join("studies/other.toml");
    std::fs::write(
        &other,
        MICRO_STUDY.replace("name = \"micro\"", "name = \"other\""),
    )
    .unwrap();
    let o = sweep(&[other.to_str().unwrap(), "--out", &rd, "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds study 'micro', not 'other'"));
    let changed = d.join("studies/changed.toml");
    std::fs::write(
        &changed,
        MICRO_STUDY.replace("[set]\n", "[set]\nrun.collision_steps = 21\n"),
    )
    .unwrap();
    let o = sweep(&[changed.to_str().unwrap(), "--out", &rd, "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("was run with another case"));
    assert_eq!(
        table(Path::new(&rd)),
        reference,
        "a refused study changed the folder"
    );
    // a shard with no trials only writes the manifest: instant
    let od = p("other");
    ok(&sweep(&[
        other.to_str().unwrap(),
        "--out",
        &od,
        "--shard",
        "9/9",
        "--quiet",
    ]));
    let o = sweep(&["merge", &rd, &od, "--out", &p("bad_merge")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("only shards of one study merge"));

    let total = t0.elapsed();
    eprintln!(
        "reference run {:.1} s, whole test {:.1} s",
        t_ref.as_secs_f64(),
        total.as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sweep_study_errors_name_file_and_key_and_nothing_is_written() {
    let (d, study) = scratch(
        "errors",
        &MICRO_STUDY.replace("[axes]\n", "[axes]\nphi00 = [0.1]\n"),
    );
    let out = d.join("out");
    let o = sweep(&[study.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("micro.toml") && err.contains("key `axes.phi00`"),
        "{err}"
    );
    assert!(!out.exists());
    std::fs::write(
        &study,
        MICRO_STUDY.replace("[study]\n", "[study]\nseeds_per_point = 3\n"),
    )
    .unwrap();
    let o = sweep(&[study.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown field `seeds_per_point`"), "{err}");
    let o = sweep(&[study.to_str().unwrap(), "--shard", "3/2"]);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sweep_emit_slurm_is_a_job_array_with_shards_and_a_merge() {
    let (d, study) = scratch("slurm", MICRO_STUDY);
    let out = d.join("runs/micro");
    let o = sweep(&[
        study.to_str().unwrap(),
        "--emit-slurm",
        "--shards",
        "3",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    let script = String::from_utf8(o.stdout).unwrap();
    for want in [
        "#SBATCH --cpus-per-task=2",
        "--array=1-\"$SHARDS\"",
        "SHARDS=3",
        "--shard \"$K/$SHARDS\"",
        "K=$((SLURM_ARRAY_TASK_ID))",
        "sweep merge",
        "--dependency=afterok:",
    ] {
        assert!(script.contains(want), "{want:?} missing in:\n{script}");
    }
    assert!(
        script.contains(&format!("DIR='{}'", out.display())),
        "{script}"
    );
    let f = d.join("job.sh");
    std::fs::write(&f, &script).unwrap();
    if let Ok(st) = Command::new("bash").arg("-n").arg(&f).status() {
        assert!(st.success(), "bash -n rejects the script");
    }
    // the script runs a shard through the same command line (no Slurm needed to check it)
    let o = Command::new("bash")
        .arg(&f)
        .arg("shard")
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("JAMFLOW", env!("CARGO_BIN_EXE_jamflow"))
        .env("SLURM_CPUS_PER_TASK", "1")
        .output();
    if let Ok(o) = o {
        // shard 3/3 of 4 trials is trial 2 alone (a few seconds)
        ok(&o);
        let t = std::fs::read_to_string(format!("{}_3/results.csv", out.display())).unwrap();
        assert_eq!(read_results(&t).unwrap().1.len(), 1);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sweep_refine_round_runs_after_the_studys_own_trials_and_resume_adds_nothing() {
    let text = format!("{MICRO_STUDY}\n[refine]\nrounds = 1\npoints = 1\nadd_seeds = 1\n");
    let (d, study) = scratch("refine", &text);
    let out = d.join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    ok(&sweep(&[s, "--out", o, "--jobs", "2", "--quiet"]));
    // 4 own trials, then 1 more seed at the point with the widest Wilson interval
    assert_eq!(records(&out), 5);
    let (_, rows) = read_results(&table(&out)).unwrap();
    assert_eq!(rows.len(), 5);
    let added: Vec<&String> = rows.keys().filter(|k| k.ends_with("seed=3")).collect();
    assert_eq!(added.len(), 1, "{:?}", rows.keys().collect::<Vec<_>>());
    let first = table(&out);
    ok(&sweep(&[s, "--out", o, "--jobs", "2", "--quiet"]));
    assert_eq!(records(&out), 5);
    compare_results(&first, &table(&out)).unwrap();
    // shards run only the study's own trials; the refinement runs in the merged folder
    let (a, b, m) = (d.join("a"), d.join("b"), d.join("m"));
    for (k, dir) in [("1/2", &a), ("2/2", &b)] {
        ok(&sweep(&[
            s,
            "--out",
            dir.to_str().unwrap(),
            "--shard",
            k,
            "--quiet",
        ]));
    }
    assert_eq!(records(&a) + records(&b), 4);
    ok(&sweep(&[
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]));
    ok(&sweep(&[s, "--out", m.to_str().unwrap(), "--quiet"]));
    assert_eq!(records(&m), 5);
    compare_results(&first, &table(&m)).unwrap();
    let _ = std::fs::remove_dir_all(&d);
}

/// The same trials run by two studies of different names: the run name in each trial's case
/// carries the study name, so the case hashes differ, while the results and their `result_hash`
/// are the same.
#[test]
fn the_same_trials_under_another_study_name_have_the_same_result_hash() {
    let renamed = MICRO_STUDY.replacen("name = \"micro\"", "name = \"micro_renamed\"", 1);
    assert_ne!(renamed, MICRO_STUDY);
    let (d, a) = scratch("hash_a", MICRO_STUDY);
    let b = d.join("studies/renamed.toml");
    std::fs::write(&b, &renamed).unwrap();
    let (oa, ob) = (d.join("a"), d.join("b"));
    for (s, o) in [(&a, &oa), (&b, &ob)] {
        ok(&sweep(&[
            s.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--jobs",
            "2",
            "--quiet",
        ]));
    }
    let (ha, ra) = read_results(&table(&oa)).unwrap();
    let (hb, rb) = read_results(&table(&ob)).unwrap();
    assert_eq!(ha, hb);
    let col = |n: &str| ha.iter().position(|h| h == n).unwrap();
    let (rh, ch) = (col("result_hash"), col("case_hash"));
    assert_eq!(ra.len(), 4);
    for (k, row) in &ra {
        let other = &rb[k];
        assert_eq!(row[rh], other[rh], "result_hash of {k}");
        assert_ne!(row[ch], other[ch], "case_hash of {k}");
        for (i, (x, y)) in row.iter().zip(other).enumerate() {
            if i != ch {
                assert_eq!(x, y, "column {} of {k}", ha[i]);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
