//! Gravity-silo trials end to end (SPEC §5; `docs/silo.md`) on tiny silos (300 beads in an
//! 8–11.5 mm cylinder, below SPEC's 10 R d, a 0.1 s quiet window): a small hole jams at once, a
//! large one drains without a jam, and a rerun is bit-identical. Seconds each in release.

use std::path::{Path, PathBuf};

use jamflow_io::parse_silo;
use jamflow_sim::silo::run_silo;
use jamflow_sim::RunOptions;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-silo-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tiny(r: f64, diameter: f64) -> String {
    format!(
        "[run]\nname = \"tiny\"\nduration = 0.0\nthreads = 1\nseed = 3\n\n[silo]\nr_ratio = {r}\n\
         inventory = 300\ndiameter = {diameter}\nquiet_window = 0.1\nmax_discharge_time = 0.5\n\
         settle_max_time = 0.15\n\n[contact]\n"
    )
}

fn run(text: &str, out: &Path) -> serde_json::Value {
    let sc = parse_silo(text, "tiny.toml").unwrap();
    let opts = RunOptions {
        out: Some(out.to_path_buf()),
        quiet: true,
        threads: Some(1),
        ..Default::default()
    };
    let o = run_silo(&sc, Path::new("tiny.toml"), text, &opts).unwrap();
    assert_eq!(o.status, "completed", "{:?}", o.error);
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn silo_small_hole_jams_with_beads_above_the_hole() {
    let d = scratch("jam");
    let s = run(&tiny(2.0, 0.008), &d);
    assert_eq!(s["stop_reason"], "jammed", "{s:#}");
    assert_eq!(s["jammed"], true);
    assert_eq!(s["censored"], false);
    assert!(s["silo"]["beads_above_hole_at_jam"].as_u64().unwrap() >= 1);
    let n_p = s["n_p"].as_u64().unwrap();
    assert!(n_p < 50, "R = 2 jams within a few beads (got {n_p})");
    assert_eq!(s["n_p"], s["discharged"]);
    assert!(s["t_jam_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(s["silo"]["settled"], true);
    // a jam is confirmed one quiet window after the last discharge
    let t_rel = s["silo"]["release_time_s"].as_f64().unwrap();
    let t_end = s["time_s"].as_f64().unwrap();
    let t_jam = s["t_jam_s"].as_f64().unwrap();
    assert!(
        (t_end - (t_rel + t_jam) - 0.1).abs() < 2e-3,
        "{t_end} {t_rel} {t_jam}"
    );
    // the contract pointers of the statistics code
    for p in [
        "/status",
        "/stop_reason",
        "/jammed",
        "/censored",
        "/n_p",
        "/discharged",
        "/t_jam_s",
        "/discharge_rate_per_s",
        "/trial/r_ratio",
        "/trial/d_m",
        "/trial/seed",
        "/case_hash",
        "/jamflow_version",
        "/moving_particles",
        "/time_s",
        "/wall_clock_s",
        "/silo/diameter_m",
        "/silo/inventory",
    ] {
        assert!(s.pointer(p).is_some(), "summary lacks {p}");
    }
    assert_eq!(s["silo"]["inventory"], 300);
    assert_eq!(s["silo"]["meets_spec_diameter"], false);
    assert!(d.join("discharge.csv").exists() && d.join("timeseries.csv").exists());
    assert!(d.join("particles.pvd").exists());
}

#[test]
fn silo_large_hole_drains_everything_that_can_leave_without_a_jam() {
    let d = scratch("flow");
    let s = run(&tiny(7.0, 0.0115), &d);
    let stop = s["stop_reason"].as_str().unwrap();
    assert!(
        stop == "drained" || stop == "inventory_exhausted",
        "R = 7 must not jam: {s:#}"
    );
    assert_eq!(s["jammed"], false);
    assert_eq!(s["censored"], true);
    assert_eq!(s["t_jam_s"], serde_json::Value::Null);
    let n = s["discharged"].as_u64().unwrap();
    let left = s["silo"]["remaining"].as_u64().unwrap();
    assert_eq!(
        n + left,
        300,
        "every bead is discharged or still in the silo"
    );
    assert!(n > 150, "most of the inventory leaves (got {n})");
    // what stays rests in the flat bottom's dead zone, outside the hole's cylinder
    let csv = std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let cols: Vec<&str> = last.split(',').collect();
    assert_eq!(cols[4], "0", "no bead above the hole at the end: {last}");
    assert!(s["discharge_rate_per_s"].as_f64().unwrap() > 100.0);
}

#[test]
fn silo_rerun_is_bit_identical() {
    let text = tiny(2.0, 0.008);
    let (a, b) = (scratch("rerun_a"), scratch("rerun_b"));
    let mut sa = run(&text, &a);
    let mut sb = run(&text, &b);
    for s in [&mut sa, &mut sb] {
        for k in ["wall_clock_s", "particle_steps_per_s"] {
            s.as_object_mut().unwrap().remove(k);
        }
    }
    assert_eq!(sa, sb);
    for f in ["timeseries.csv", "discharge.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let frame = |d: &Path| std::fs::read(d.join("frames/particles_000002.vtp")).unwrap();
    assert_eq!(frame(&a), frame(&b));
}

#[test]
fn silo_unstable_run_stops_with_a_diagnostic_and_failed_status() {
    // a contact 10^5 times too soft: the beads landing on the plate overlap > 10 % of d
    let text = tiny(2.0, 0.008).replace("[contact]\n", "[contact]\nkn = 0.05\nkt = 0.0143\n");
    let d = scratch("unstable");
    let sc = parse_silo(&text, "soft.toml").unwrap();
    let opts = RunOptions {
        out: Some(d.clone()),
        quiet: true,
        threads: Some(1),
        ..Default::default()
    };
    let o = run_silo(&sc, Path::new("soft.toml"), &text, &opts).unwrap();
    assert_eq!(o.status, "failed");
    let e = o.error.unwrap();
    assert!(e.contains("overlap"), "{e}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "failed");
    assert_eq!(s["stop_reason"], "unstable");
    assert_eq!(
        (s["jammed"].clone(), s["censored"].clone()),
        (false.into(), false.into())
    );
    assert!(d.join("particles.pvd").exists());
}
