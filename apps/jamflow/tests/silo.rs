//! The silo path of the `jamflow` binary: `jamflow run` refuses a bad `[silo]` key naming the
//! file, key and reason, and `jamflow sweep studies/silo_smoke.toml` runs the bundled smoke study
//! into a results table with the silo columns filled.

use std::path::PathBuf;
use std::process::Command;

fn jamflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_jamflow"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-silo-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn silo_case_with_unknown_or_bad_key_is_refused_naming_file_and_key() {
    let d = scratch("bad");
    let base = std::fs::read_to_string(repo().join("cases/silo.toml")).unwrap();
    for (text, key, reason) in [
        (
            base.replace("inventory = 3000", "inventory = 3000\nhopper_angle = 30.0"),
            "hopper_angle",
            "unknown field",
        ),
        (
            base.replace("r_ratio = 4.5", "r_ratio = -1.0"),
            "silo.r_ratio",
            "must be positive",
        ),
    ] {
        let p = d.join("bad.toml");
        std::fs::write(&p, text).unwrap();
        let o = jamflow()
            .args(["run", p.to_str().unwrap(), "--out"])
            .arg(d.join("out"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(
            e.contains("bad.toml") && e.contains(key) && e.contains(reason),
            "{e}"
        );
        assert!(!d.join("out/summary.json").exists());
    }
    // the bundled case itself is valid
    let o = jamflow()
        .args(["run", "--check"])
        .arg(repo().join("cases/silo.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn sweep_runs_the_silo_smoke_study() {
    let d = scratch("sweep");
    let o = jamflow()
        .arg("sweep")
        .arg(repo().join("studies/silo_smoke.toml"))
        .arg("--out")
        .arg(&d)
        .args(["--jobs", "2", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(d.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    let col = |n: &str| {
        head.iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    assert_eq!(head[1], "r_ratio");
    for r in &rows {
        assert_eq!(r[col("status")], "completed", "{csv}");
        assert_eq!(r[col("silo_inventory")], "300");
        assert_eq!(r[col("silo_diameter_m")], "0.0115");
        assert_eq!(r[col("trial_seed")], "3");
    }
    assert_eq!(rows[0][col("r_ratio")], "2");
    assert_eq!(rows[0][col("jammed")], "true", "{csv}");
    assert_eq!(rows[1][col("r_ratio")], "7");
    assert_eq!(rows[1][col("jammed")], "false", "{csv}");
    assert_eq!(rows[1][col("censored")], "true");
}
