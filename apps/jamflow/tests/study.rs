//! `jamflow validate study DIR --json` through the real binary on tiny synthetic sweep folders:
//! a silo study that decides V36, one that cannot (no R = 6: pass false with a reason, exit 1),
//! and the error without a folder.

use std::process::Command;

use jamflow_sim::analysis::synthetic::{write_folder, SyntheticTrial};
use serde_json::{json, Value};

fn jamflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_jamflow"))
}

/// R ∈ rs × 2 seeds: every seed jams for R ≤ 4.5, one of two at 5, none above.
fn silo(rs: &[f64]) -> Vec<SyntheticTrial> {
    let mut out = Vec::new();
    for &r in rs {
        for s in 0..2u64 {
            let jam = r <= 4.5 || (r == 5.0 && s == 0);
            out.push(SyntheticTrial {
                point: vec![r],
                seed: s + 1,
                summary: json!({
                    "status": "completed", "jammed": jam, "censored": !jam,
                    "n_p": if jam { 30 } else { 4000 }, "discharged": if jam { 30 } else { 4000 },
                    "trial": {"r_ratio": r, "d_m": 1e-3, "seed": s + 1},
                    "silo": {"diameter_m": 0.06, "inventory": 4000},
                }),
                stress: None,
            });
        }
    }
    out
}

fn run_json(dir: &std::path::Path) -> (i32, Value) {
    let o = jamflow()
        .args(["validate", "study"])
        .arg(dir)
        .arg("--json")
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (o.status.code().unwrap(), v)
}

#[test]
fn validate_study_json_on_a_tiny_silo_folder() {
    let base = std::env::temp_dir().join(format!("jamflow-study-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let ok = base.join("ok");
    write_folder(
        &ok,
        "silo-tiny",
        &["r_ratio"],
        &silo(&[3.0, 4.5, 5.0, 5.5, 6.0]),
        |_| true,
    )
    .unwrap();
    let (code, v) = run_json(&ok);
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 1, "{v}");
    assert_eq!(a[0]["id"], "V36-silo-bracket");
    assert_eq!(a[0]["pass"], true, "{v}");
    assert_eq!(a[0]["measured"]["r_all_jam"], 4.5);
    assert_eq!(a[0]["measured"]["r_none_jam"], 5.5);
    assert_eq!(code, 0);

    // no R = 6: cannot decide → pass false with a reason, exit status 1
    let no6 = base.join("no6");
    write_folder(
        &no6,
        "silo-no6",
        &["r_ratio"],
        &silo(&[3.0, 4.5, 5.0, 5.5]),
        |_| true,
    )
    .unwrap();
    let (code, v) = run_json(&no6);
    assert_eq!(v[0]["pass"], false);
    assert!(v[0]["measured"]["reason"]
        .as_str()
        .unwrap()
        .contains("R = 6 not tested"));
    assert_eq!(code, 1);

    // no folder, and a folder that is not a sweep folder: clear errors, exit status 2
    let o = jamflow().args(["validate", "study"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs the sweep folder"));
    let o = jamflow()
        .args(["validate", "study"])
        .arg(&base)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep.json"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn report_cli_writes_figures_tables_and_a_self_contained_page() {
    let base = std::env::temp_dir().join(format!("jamflow-report-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let dir = base.join("silo");
    write_folder(
        &dir,
        "silo-tiny",
        &["r_ratio"],
        &silo(&[3.0, 4.0, 4.5, 5.0, 5.5, 6.0]),
        |_| true,
    )
    .unwrap();
    let o = jamflow()
        .arg("report")
        .arg(&dir)
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let drawn: Vec<&str> = v["drawn"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(drawn.iter().any(|d| d.starts_with("silo")), "{v}");
    // the orifice figures cannot be drawn from a silo study and are listed with a reason
    assert!(v["not_drawn"]
        .as_array()
        .unwrap()
        .iter()
        .all(|n| !n["reason"].as_str().unwrap_or("").is_empty()));
    let rep = dir.join("report");
    let html = std::fs::read_to_string(rep.join("report.html")).unwrap();
    assert!(!html.contains("src=\"http") && html.contains("<svg"));
    assert!(rep.join("report.md").exists());
    assert!(rep.join("tables/points.csv").exists());
    for d in drawn {
        assert!(rep.join(format!("figures/{d}.png")).exists());
        assert!(rep.join(format!("figures/{d}.svg")).exists());
    }
    // not a sweep folder: a clear error, exit 2
    let o = jamflow().arg("report").arg(&base).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep.json"));
    let _ = std::fs::remove_dir_all(&base);
}
