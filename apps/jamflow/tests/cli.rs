//! End-to-end tests of the `jamflow` binary: case-file errors, failure behaviour, restart and
//! thread-count determinism through the real command line.

use std::path::{Path, PathBuf};
use std::process::Command;

fn jamflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_jamflow"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SMALL: &str = r#"
[run]
name = "small"
duration = 0.004
dt = "auto"
seed = 3

[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.012, 0.0072, 0.0072]
boundary = ["periodic", "wall", "wall"]

[contact]
model = "hooke"

[[particles]]
source = "pack"
density = 2650.0
diameter = 1.0e-3
phi = 0.35
velocity = [0.1, 0.0, 0.0]
velocity_rms = 0.2

[output]
frame_interval = 1.0e-3
checkpoint_interval = 1.0e-3
"#;

fn write_case(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn unknown_key_is_rejected_naming_file_key_and_line_and_nothing_is_written() {
    let d = scratch("unknown");
    let case = write_case(&d, &SMALL.replace("seed = 3", "seed = 3\nsead = 4"));
    let out = d.join("out");
    let o = jamflow()
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("case.toml") && err.contains("sead") && err.contains("line"),
        "{err}"
    );
    assert!(!out.exists(), "a rejected case must not write results");
}

#[test]
fn time_step_above_collision_limit_is_refused_naming_run_dt() {
    let d = scratch("dt");
    let case = write_case(&d, &SMALL.replace("dt = \"auto\"", "dt = 5.0e-6"));
    let o = jamflow()
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            d.join("out").to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("run.dt") && err.contains("t_0"), "{err}");
}

#[test]
fn overlap_blow_up_stops_with_diagnostic_after_writing_frame_checkpoint_and_summary() {
    let d = scratch("blowup");
    let text = r#"
[run]
name = "blowup"
duration = 0.001
dt = "auto"

[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.01]
boundary = ["wall", "wall", "wall"]

[contact]

[[particles]]
source = "list"
density = 2650.0
diameter = 1.0e-3
positions = [[0.004, 0.005, 0.005], [0.0052, 0.005, 0.005]]
velocity = [0.0, 0.0, 0.0]

[[particles]]
source = "list"
density = 2650.0
diameter = 1.0e-3
positions = [[0.0065, 0.005, 0.005]]
velocity = [-60.0, 0.0, 0.0]

[output]
frame_interval = 1.0e-5
"#;
    let case = write_case(&d, text);
    let out = d.join("out");
    let o = jamflow()
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("overlap") && err.contains("particle") && err.contains("step"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["error"].as_str().unwrap().contains("overlap"));
    assert!(out.join("checkpoint.bin").exists());
    assert!(
        out.join("frames/particles_000001.vtp").exists(),
        "earlier frames stay"
    );
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert!(pvd.matches("<DataSet").count() >= 2);
}

#[test]
fn restart_from_checkpoint_gives_the_same_final_state_as_an_uninterrupted_run() {
    let d = scratch("restart");
    let case = write_case(&d, SMALL);
    let full = d.join("full");
    let part = d.join("part");
    let run = |args: &[&str]| {
        let o = jamflow().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let c = case.to_str().unwrap();
    run(&[
        "run",
        c,
        "--out",
        full.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
    ]);
    run(&[
        "run",
        c,
        "--out",
        part.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--stop-at",
        "0.002",
    ]);
    assert_eq!(summary(&part)["status"], "stopped");
    let ck = part.join("checkpoint.bin");
    run(&[
        "run",
        c,
        "--out",
        part.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--restart",
        ck.to_str().unwrap(),
    ]);
    let (a, b) = (summary(&full), summary(&part));
    assert_eq!(b["status"], "completed");
    assert_eq!(a["steps"], b["steps"]);
    assert_eq!(a["state_digest"], b["state_digest"]);
    // the time series of the resumed run equals the uninterrupted one row for row
    assert_eq!(
        std::fs::read_to_string(full.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(part.join("timeseries.csv")).unwrap()
    );
}

#[test]
fn one_and_two_threads_give_bit_identical_results() {
    let d = scratch("threads");
    let case = write_case(&d, SMALL);
    let c = case.to_str().unwrap();
    let mut digests = vec![];
    for (t, name) in [("1", "t1"), ("2", "t2"), ("1", "t1b")] {
        let out = d.join(name);
        let o = jamflow()
            .args([
                "run",
                c,
                "--out",
                out.to_str().unwrap(),
                "--quiet",
                "--threads",
                t,
            ])
            .output()
            .unwrap();
        assert!(o.status.success());
        digests.push(summary(&out)["state_digest"].clone());
    }
    assert_eq!(digests[0], digests[1]);
    assert_eq!(digests[0], digests[2]);
}

#[test]
fn bundled_default_case_loads_and_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let o = jamflow()
        .current_dir(&root)
        .args(["run", "cases/dem_duct.toml", "--check"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("1485 particles") && err.contains("dt = 1.8503e-6"),
        "{err}"
    );
}

/// Every case file shipped in `cases/` (the README's, the paper's and those the docs time) loads,
/// passes the physical checks and resolves its set-up.
#[test]
fn every_bundled_case_passes_check() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut n = 0;
    for e in std::fs::read_dir(root.join("cases")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let o = jamflow()
            .current_dir(&root)
            .arg("run")
            .arg(&path)
            .arg("--check")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        n += 1;
    }
    assert!(n >= 14, "only {n} case files found");
}

fn coupled_case() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/coupled_settling.toml");
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn bundled_coupled_case_runs_and_logs_the_coupling_diagnostics() {
    let d = scratch("coupled");
    let case = write_case(
        &d,
        &coupled_case().replace("duration = 0.2 ", "duration = 0.01"),
    );
    let out = d.join("out");
    let st = jamflow()
        .args([
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    assert_eq!(s["coupled"], true);
    assert!(s["max_momentum_mismatch"].as_f64().unwrap() < 1e-12);
    let sub = s["substeps"].as_u64().unwrap();
    let (dd, dc) = (
        s["dt_dem_s"].as_f64().unwrap(),
        s["dt_cfd_s"].as_f64().unwrap(),
    );
    assert!((sub as f64 * dd - dc).abs() < 1e-15);
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let head = ts.lines().next().unwrap();
    for col in [
        "drag_on_particles_z",
        "drag_on_fluid_z",
        "momentum_mismatch",
        "solid_volume_grid",
        "solid_volume_particles",
        "max_phi_s",
        "max_particle_re",
        "courant",
        "dem_seconds",
        "cfd_seconds",
        "coupling_seconds",
    ] {
        assert!(
            head.split(',').any(|c| c == col),
            "column {col} missing: {head}"
        );
    }
    assert!(out.join("frames/fluid.pvd").exists() && out.join("particles.pvd").exists());
}

#[test]
fn coupled_case_errors_name_the_key() {
    let d = scratch("coupled-bad");
    for (edit, key) in [
        (
            ("dt_cfd = \"auto\"", "dt_cfd = \"auto\"\nbandwith = 0.002"),
            "bandwith",
        ),
        (
            ("diffusion_steps = 4 ", "diffusion_steps = 0 "),
            "coupling.diffusion_steps",
        ),
        (
            (
                "gravity = [0.0, 0.0, -9.81]\n\n[fluid.numerics]",
                "gravity = [0.0, 0.0, 0.0]\n\n[fluid.numerics]",
            ),
            "fluid.physics.gravity",
        ),
        (
            (
                "convection = \"limited_linear\"",
                "convection = \"limited_linear\"\ndt = 1e-4",
            ),
            "fluid.numerics.dt",
        ),
        (
            (
                "size = [0.008, 0.008, 0.024]",
                "size = [0.008, 0.008, 0.02]",
            ),
            "fluid.grid.size",
        ),
    ] {
        let text = coupled_case();
        assert!(text.contains(edit.0), "{}", edit.0);
        let case = write_case(&d, &text.replacen(edit.0, edit.1, 1));
        let out = d.join("out");
        let o = jamflow()
            .args([
                "run",
                case.to_str().unwrap(),
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{key}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(key) && err.contains("case.toml"),
            "{key}: {err}"
        );
        assert!(!out.join("summary.json").exists());
    }
}
