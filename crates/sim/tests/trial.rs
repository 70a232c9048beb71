//! The orifice trial end to end on the bundled default case (R = 2, φ0 = 0.35, U_b = 0.1 m/s,
//! stop at the jam), and the load-time refusals.

use std::path::{Path, PathBuf};

use jamflow_sim::run::RunOptions;
use jamflow_sim::trial::run_trial;
use jamflow_sim::validate_jamming::bad_case_checks;

/// Run the trial case `text` (read from `case`) into a fresh temporary folder named after `tag`;
/// returns the folder and its `summary.json`.
fn run_in_temp(case: &Path, text: &str, name: &str, tag: &str) -> (PathBuf, serde_json::Value) {
    let tc = jamflow_io::parse_trial(text, name).unwrap();
    let out = std::env::temp_dir().join(format!("jamflow-{tag}-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = run_trial(
        &tc,
        case,
        text,
        &RunOptions {
            out: Some(out.clone()),
            quiet: true,
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert!(o.error.is_none(), "{:?}", o.error);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (out, s)
}

#[test]
fn bad_trial_cases_fail_at_load_naming_the_file_and_key() {
    let c = &bad_case_checks()[0];
    assert!(c.pass, "{:?}", c.note);
}

#[test]
fn default_trial_jams_conserves_particles_and_balances_forces() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/orifice_default.toml");
    let text = std::fs::read_to_string(&case).unwrap();
    let (out, s) = run_in_temp(&case, &text, "orifice_default.toml", "trial");
    assert_eq!(s["jammed"], true, "{s}");
    assert_eq!(s["stop_reason"], "jam confirmed");
    assert_eq!(s["particle_count_conserved"], true);
    assert_eq!(s["particles_inside_lining_max"], 0);
    assert!(s["max_momentum_mismatch"].as_f64().unwrap() < 1e-12);
    // SediFoam's PISO: no momentum predictor unless the case asks for one
    assert_eq!(s["trial"]["momentum_predictor"], false);
    let tj = s["t_jam_s"].as_f64().unwrap();
    let last = std::fs::read_to_string(out.join("crossings.csv")).unwrap();
    let n = last.lines().count() - 1;
    assert_eq!(n as i64, s["n_p"].as_i64().unwrap());
    let t_last: f64 = last
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (t_last - tj).abs() < 1e-6 * tj,
        "T_jam is the last crossing"
    );
    // the column is nearly at rest when the jam is confirmed: fluid force ≈ reactions
    let ff = s["fluid_force_on_moving_n"][0].as_f64().unwrap();
    let rf =
        s["reaction_fixed_n"][0].as_f64().unwrap() + s["reaction_walls_n"][0].as_f64().unwrap();
    assert!((ff / rf - 1.0).abs() < 0.05, "fluid {ff} vs reactions {rf}");
    for f in [
        "discharge.png",
        "pressure_drop.png",
        "pressure_profile.png",
        "force_network.vtp",
        "profiles.csv",
        "contact_stress.csv",
        "timeseries.csv",
        "particles.pvd",
        "frames/fluid.pvd",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `reentry = "queued"` on a short free-flowing trial (d = 1 mm, φ0 = 0.1, 0.06 s): grains that
/// cross the outlet come back at the inlet through the queue, each crossing counted once, and no
/// grain is lost or left inside the lining.
#[test]
fn queued_reentry_trial_counts_each_crossing_once_and_conserves_particles() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/orifice_default.toml");
    let text = std::fs::read_to_string(&case)
        .unwrap()
        .replace("d = 1.2e-3 ", "d = 1.0e-3 #")
        .replace("phi0 = 0.35 ", "phi0 = 0.1 #")
        .replace("observation = 4.0 ", "observation = 0.12 #")
        .replace("stop = \"at_jam\" ", "stop = \"observation\" #")
        .replace("develop_time = 0.05 ", "develop_time = 0.01 #")
        .replace(
            "cells = [72, 9, 9]",
            "reentry = \"queued\"\ncells = [72, 9, 9]",
        );
    let (out, s) = run_in_temp(&case, &text, "queued.toml", "queued");
    assert_eq!(s["reentry"], "queued");
    assert_eq!(s["particle_count_conserved"], true);
    assert_eq!(s["particles_inside_lining_max"], 0);
    let crossings = std::fs::read_to_string(out.join("crossings.csv")).unwrap();
    let discharged = s["discharged"].as_u64().unwrap();
    assert_eq!(crossings.lines().count() as u64 - 1, discharged);
    // every crossing goes through the queue at the neighbour build that follows it (a grain past
    // the outlet may still await that build at the end)
    let reentries = s["reentries"].as_u64().unwrap();
    assert!(discharged >= 10, "{s}");
    assert!(
        reentries <= discharged && discharged - reentries <= 2,
        "{s}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Above the random-insertion range the packer's growth protocol presses grains flat against
/// every wall of its region. With `packing_ends = "walls"` (the default) one of those walls is
/// the orifice plane, so a flat sheet of grains lies across the face and the aperture at t = 0;
/// with `"periodic"` the packing wraps over the duct length and the front is a cut through the
/// random packing: a third of the sheet, grains reaching into the aperture, every centre in the
/// duct, and no grain overlapping the lining or another grain (across the real 72 mm period) by
/// 1 % of the pair's smaller diameter.
#[test]
fn periodic_packing_ends_leave_no_flat_sheet_of_grains_across_the_orifice_plane() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/orifice_default.toml");
    let base = std::fs::read_to_string(&case).unwrap();
    assert!(base.contains("phi0 = 0.35 ") && base.contains("d = 1.2e-3 "));
    let (d, lx, px, c, ro) = (1.0e-3, 0.05, 0.072, 3.6e-3, 1.2e-3);
    let mut sheets = Vec::new();
    for ends in ["walls", "periodic"] {
        let text = base
            .replace("phi0 = 0.35 ", "phi0 = 0.6 ")
            .replace("d = 1.2e-3 ", "d = 1.0e-3 ")
            .replace(
                "[trial]\n",
                &format!("[trial]\npacking_ends = \"{ends}\"\n"),
            );
        let tc = jamflow_io::parse_trial(&text, "orifice_default.toml").unwrap();
        let c0 = jamflow_sim::trial::trial_to_case(&tc).unwrap();
        let b =
            jamflow_sim::setup::build(&c0, "orifice_default.toml", case.parent().unwrap()).unwrap();
        let p = &b.particles;
        let moving: Vec<usize> = (0..p.len()).filter(|&i| p.radius[i] > 0.4e-3).collect();
        let fixed: Vec<usize> = (0..p.len()).filter(|&i| p.radius[i] < 0.4e-3).collect();
        assert_eq!(moving.len(), 2970, "phi0 0.6 of the duct in 1 mm grains");
        // largest overlaps over the pair's smaller diameter: grain-grain, grain-lining
        let (mut worst, mut worst_lining) = (0.0f64, 0.0f64);
        for (k, &i) in moving.iter().enumerate() {
            assert!((0.0..lx).contains(&p.x[i][0]), "centre outside the duct");
            for &j in &moving[k + 1..] {
                let mut dx = p.x[i][0] - p.x[j][0];
                dx -= px * (dx / px).round();
                let r2 =
                    dx * dx + (p.x[i][1] - p.x[j][1]).powi(2) + (p.x[i][2] - p.x[j][2]).powi(2);
                worst = worst.max((d - r2.sqrt()) / d);
            }
            for &j in &fixed {
                let r2 = (0..3).map(|a| (p.x[i][a] - p.x[j][a]).powi(2)).sum::<f64>();
                let dmin = 2.0 * p.radius[j];
                worst_lining = worst_lining.max((p.radius[i] + p.radius[j] - r2.sqrt()) / dmin);
            }
        }
        assert!(worst < 0.01, "{ends}: grain overlap {worst} d");
        assert!(
            worst_lining < 0.01,
            "{ends}: lining overlap {worst_lining} d_pf"
        );
        // centres within 0.02 d of the plane of grains touching x = l_x: the whole face, the
        // aperture's footprint; and grains of the footprint beyond that plane (into the pipe)
        let plane = |i: usize| (p.x[i][0] - (lx - 0.5 * d)).abs() < 0.02 * d;
        let foot = |i: usize| ((p.x[i][1] - c).powi(2) + (p.x[i][2] - c).powi(2)).sqrt() < ro;
        let face = moving.iter().filter(|&&i| plane(i)).count();
        let across = moving.iter().filter(|&&i| plane(i) && foot(i)).count();
        let into = moving
            .iter()
            .filter(|&&i| foot(i) && p.x[i][0] > lx - 0.48 * d)
            .count();
        eprintln!(
            "{ends}: {face} grains at the plane, {across} across the aperture, {into} into it"
        );
        sheets.push((face, across, into));
    }
    let ((wf, _, wi), (pf, pa, pi)) = (sheets[0], sheets[1]);
    // the walls hold every centre behind the plane and half the face's monolayer on it (the
    // lining's tips would hold a few: 0.45 mm spheres leave hollows a 1 mm grain sinks into);
    // periodic ends let grains into the aperture and leave a third of that on the plane
    assert!(wf >= 25 && wi == 0, "walls: {:?}", sheets[0]);
    assert!(
        pf * 3 <= wf && pa <= 1 && pi >= 1,
        "periodic: {:?}",
        sheets[1]
    );
}
