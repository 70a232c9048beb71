//! `jamflow validate jamming`: the orifice-trial targets V20–V24 and V35, particle count and bad
//! cases (validation-targets.md). Each check runs real trials through [`run_trial`] into a scratch
//! folder and reads their `summary.json`. Every check is reported, failures included.

use std::path::{Path, PathBuf};

use jamflow_core::Check;
use jamflow_io::trial::StopRule;
use jamflow_io::{parse_trial, TrialCase};
use serde_json::Value;

use crate::run::RunOptions;
use crate::trial::run_trial;

/// The trial every check starts from (paper Table 1, SPEC §4 defaults).
pub const TEMPLATE: &str = r#"
[run]
name = "validate"
duration = 0.0
dt = "auto"
seed = 1

[trial]
ub = 0.1
d = 1.0e-3
phi0 = 0.28

[contact]
model = "hooke"
kn = 5000.0
kt = 1428.0
gamma_n = 99200.0
gamma_t = 49600.0
mu = 0.4
damping = "gamma"

[coupling]
smooth_fluid_velocity = false  # as the bundled trial cases (docs/jamming.md, "U_f smoothing")
"#;

/// A trial case from the template.
pub fn template() -> TrialCase {
    parse_trial(TEMPLATE, "validate-jamming template").expect("template parses")
}

/// Run a trial into `dir/name`, return its summary.
pub fn run_into(tc: &TrialCase, dir: &Path, name: &str, threads: usize) -> anyhow::Result<Value> {
    let out = dir.join(name);
    let _ = std::fs::remove_dir_all(&out);
    let opts = RunOptions {
        out: Some(out.clone()),
        restart: None,
        threads: Some(threads),
        stop_at: None,
        quiet: true,
    };
    let text = toml::to_string(tc).unwrap_or_default();
    let o = run_trial(tc, Path::new(&format!("{name}.toml")), &text, &opts)?;
    if let Some(e) = o.error {
        anyhow::bail!("trial {name} failed: {e}");
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
    Ok(s)
}

fn num(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}

fn guard<F: FnOnce() -> anyhow::Result<Vec<Check>>>(id: &str, f: F) -> Vec<Check> {
    match f() {
        Ok(v) => v,
        Err(e) => vec![Check::failed(id, "run", format!("{e:#}"))],
    }
}

/// Bad cases fail at load with the key named.
pub fn bad_case_checks() -> Vec<Check> {
    let cases = [
        ("d = 1.0e-3", "d = 2.5e-3", "trial.d"),
        ("phi0 = 0.28", "phi0 = 0.7", "trial.phi0"),
        ("ub = 0.1", "ub = 0.0", "trial.ub"),
        ("phi0 = 0.28", "phi0 = 0.28\nvelocity = 1.0", "velocity"),
    ];
    let mut ok = true;
    let mut seen = Vec::new();
    for (from, to, key) in cases {
        let text = TEMPLATE.replacen(from, to, 1);
        match parse_trial(&text, "bad.toml") {
            Ok(_) => {
                ok = false;
                seen.push(format!("{to:?}: accepted"));
            }
            Err(e) => {
                let m = e.to_string();
                ok &= m.contains(key) && m.contains("bad.toml");
                seen.push(m);
            }
        }
    }
    vec![Check::boolean(
        "bad-case",
        "a d that does not fit the pipe, φ0 above the packer's range, an inlet of 0 and an unknown key fail at load naming the file and key",
        Value::Bool(true),
        Value::Bool(ok),
        ok,
    )
    .with_note(seen.join(" | "))]
}

/// V20 (and particle count): free-flowing φ0 = 0.05, d = 1 mm, one T_journey at U_b, with the
/// trial cases' coupling (the fluid velocity unsmoothed).
fn v20(dir: &Path, ub: f64, tol: f64, threads: usize, quick: bool) -> Vec<Check> {
    let id = format!("V20-u{ub:.1}");
    guard(&id, || {
        let mut tc = template();
        tc.trial.ub = ub;
        tc.trial.phi0 = 0.05;
        tc.trial.stop = StopRule::Observation;
        tc.trial.observation = if quick { 0.6 } else { 1.0 };
        let s = run_into(&tc, dir, &format!("v20_u{ub}"), threads)?;
        let up = num(&s, "probe_mean_particle_u_m_s");
        let uf = num(&s, "probe_mean_fluid_u_m_s");
        let seen = num(&s, "probe_mean_fluid_u_seen_m_s");
        let mut out = vec![Check::numeric(
            &id,
            "mean solid x-velocity / local fluid x-velocity at x = 45 mm (free flow, φ0 = 0.05, d = 1 mm)",
            1.0,
            up / uf,
            tol,
        )
        .with_note(format!(
            "U_b = {ub} m/s, {} probe samples, particles {up:.4} m/s, fluid at their host cells {uf:.4} m/s; \
             the fluid velocity the particles see {seen:.4} m/s (particles / seen {:.3}; \
             smooth_fluid_velocity = {}); {:.2} T_journey, jammed: {}",
            s["probe_samples"],
            up / seen,
            tc.coupling
                .as_ref()
                .map_or_else(
                    || jamflow_coupling::CouplingConfig::default().smooth_fluid_velocity,
                    |c| c.smooth_fluid_velocity,
                ),
            num(&s, "t_star_end"),
            s["jammed"]
        ))];
        if (ub - 0.1).abs() < 1e-9 {
            let conserved = s["particle_count_conserved"].as_bool() == Some(true);
            let inside = s["particles_inside_lining_max"]
                .as_u64()
                .unwrap_or(u64::MAX);
            out.push(
                Check::boolean(
                    "particle-count",
                    "moving particle count conserved over the trial and no moving particle inside the fixed-particle wall",
                    serde_json::json!({"conserved": true, "inside_lining": 0}),
                    serde_json::json!({"conserved": conserved, "inside_lining": inside}),
                    conserved && inside == 0,
                )
                .with_note(format!(
                    "{} moving particles, {} outlet crossings with re-entry",
                    s["moving_particles"], s["forward_crossings"]
                )),
            );
        }
        Ok(out)
    })
}

/// V21: free flow φ0 = 0.05, R = 3.2 (d = 0.75 mm): dn/dt vs φ0 ⟨u_p⟩ A_duct / V_p.
fn v21(dir: &Path, threads: usize, quick: bool) -> Vec<Check> {
    guard("V21", || {
        let mut tc = template();
        tc.trial.d = None;
        tc.trial.r_ratio = Some(3.2);
        tc.trial.phi0 = 0.05;
        tc.trial.stop = StopRule::Observation;
        tc.trial.observation = if quick { 0.6 } else { 1.5 };
        let s = run_into(&tc, dir, "v21", threads)?;
        let d = num(&s["trial"], "d_m");
        let vp = std::f64::consts::PI / 6.0 * d * d * d;
        let up = num(&s, "duct_mean_particle_u_m_s");
        let expected = 0.05 * up * 0.0072 * 0.0072 / vp;
        let rate = num(&s, "discharge_rate_per_s");
        Ok(vec![Check::numeric(
            "V21",
            "dn/dt / (φ0 ⟨u_p⟩ A_duct / V_p), free flow φ0 = 0.05, R = 3.2, U_b = 0.1 m/s",
            1.0,
            rate / expected,
            0.25,
        )
        .with_note(format!(
            "dn/dt {rate:.1} 1/s, mass balance {expected:.1} 1/s (⟨u_p⟩ = {up:.4} m/s in the duct), {} crossings, jammed: {}",
            s["forward_crossings"], s["jammed"]
        ))])
    })
}

/// V22, V23, V35 (and V24 at 0.1 m/s): R = 2.4, φ0 = 0.28, continued after the jam; the first
/// jamming seed of 1..=max_seeds.
fn jammed_state(dir: &Path, ub: f64, threads: usize, quick: bool) -> Vec<Check> {
    let tag = format!("u{ub:.1}");
    guard(&format!("V22-{tag}"), || {
        let max_seeds = if quick { 2 } else { 5 };
        let mut found = None;
        let mut tried = 0;
        for seed in 1..=max_seeds {
            tried += 1;
            let mut tc = template();
            tc.trial.ub = ub;
            tc.trial.seed = Some(seed);
            tc.trial.stop = StopRule::AfterJam;
            tc.trial.after_jam = if (ub - 0.1).abs() < 1e-9 && !quick {
                1.0
            } else {
                0.5
            };
            tc.trial.observation = if quick { 1.0 } else { 4.0 };
            let s = run_into(&tc, dir, &format!("v22_{tag}_seed{seed}"), threads)?;
            if s["jammed"].as_bool() == Some(true) {
                found = Some((seed, s));
                break;
            }
        }
        let Some((seed, s)) = found else {
            anyhow::bail!("no jam in {tried} seeds at U_b = {ub} m/s");
        };
        let col = &s["column"];
        let cmp = &s["column_vs_predictions"];
        if col.is_null() {
            anyhow::bail!("seed {seed} jammed but no packed column (φ_s ≥ 0.40) was found");
        }
        let phi_f = num(col, "mean_phi_f");
        let prof = &s["column_vs_predictions_profile"];
        let full = &s["column_vs_predictions_profile_full"];
        let dev_so = num(prof, "syamlal_obrien_deviation_pct");
        let dev_er = num(cmp, "ergun_deviation_pct");
        let paper = match (ub * 10.0).round() as i32 {
            1 => "2.73",
            2 => "2.47",
            _ => "0.54",
        };
        let ff = s["fluid_force_on_moving_n"][0].as_f64().unwrap_or(f64::NAN);
        let rf = s["reaction_fixed_n"][0].as_f64().unwrap_or(f64::NAN);
        let rw = s["reaction_walls_n"][0].as_f64().unwrap_or(f64::NAN);
        let note = format!(
            "seed {seed} (of {tried} tried), jam type {}, T*_jam = {:.3}, N_p = {}, column L = {:.2} mm, ΔP = {:.0} Pa",
            s["jam_type"], num(&s, "t_star_jam"), s["n_p"], 1e3 * num(col, "length"), num(col, "delta_p")
        );
        let mut out = vec![
            Check::numeric(
                &format!("V22-{tag}"),
                "packed-column fluid fraction φ_f (R = 2.4, φ0 = 0.28, after the jam)",
                0.4825,
                phi_f,
                0.0075 + 0.015,
            )
            .with_note(format!("target 0.475–0.490 ± 0.015; {note}")),
            Check::at_most(
                &format!("V23-{tag}"),
                "|ΔP_jamming vs Syamlal–O'Brien over the column's measured φ_f(x) − 1|",
                dev_so.abs() / 100.0,
                0.03,
            )
            .with_note(format!(
                "between the cell layers at {:.1} and {:.1} mm (the column up to half a duct width before the orifice, where the flow starts to converge): measured {:.0} Pa, SO {:.0} Pa ({dev_so:+.2} %), Ergun {:.0} Pa ({:+.2} %); \
                 up to the last duct layer: SO {:+.2} %, Ergun {:+.2} %; \
                 at the column-mean φ_f {phi_f:.4} over the whole column: measured {:.0} Pa/m, SO {:.0} Pa/m ({:+.2} %), Ergun {:.0} Pa/m ({dev_er:+.2} %; paper {paper} %)",
                1e3 * num(prof, "x_first_m"), 1e3 * num(prof, "x_last_m"),
                num(prof, "dp_measured_pa"), num(prof, "dp_syamlal_obrien_pa"), num(prof, "dp_ergun_pa"),
                num(prof, "ergun_deviation_pct"),
                num(full, "syamlal_obrien_deviation_pct"), num(full, "ergun_deviation_pct"),
                num(cmp, "measured"), num(cmp, "closure"), num(cmp, "closure_deviation_pct"), num(cmp, "ergun")
            )),
            Check::numeric(
                &format!("V35-{tag}"),
                "axial fluid force on the moving particles / axial reaction on fixed spheres + flat walls",
                1.0,
                ff / (rf + rw),
                0.02,
            )
            .with_note(format!(
                "fluid {ff:.4e} N, fixed {rf:.4e} N, walls {rw:.4e} N; arch share (axial contact force across x = 50 mm / ΔP A_duct) {:.3}",
                num(&s, "arch_share_of_column_load")
            )),
        ];
        if (ub - 0.1).abs() < 1e-9 && !quick {
            let dp = num(col, "delta_p");
            out.push(
                Check::numeric(
                    "V24",
                    "ΔP_jamming (Pa) with the inventory backed up, U_b = 0.1 m/s",
                    3150.0,
                    dp,
                    0.15 * 3150.0 + 150.0,
                )
                .with_note(format!(
                    "target 3.0–3.3 kPa ± 15 %; measured 1 T_journey after the jam; {note}"
                )),
            );
        }
        Ok(out)
    })
}

/// The suite. `threads` for the DEM.
pub fn checks(quick: bool, threads: usize) -> Vec<Check> {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("jamflow-validate-jamming-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let mut out = bad_case_checks();
    out.extend(v20(&dir, 0.1, 0.10, threads, quick));
    out.extend(v20(&dir, 0.2, 0.15, threads, quick));
    out.extend(v21(&dir, threads, quick));
    let speeds: &[f64] = if quick { &[0.1] } else { &[0.1, 0.2, 0.3] };
    for &ub in speeds {
        out.extend(jammed_state(&dir, ub, threads, quick));
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}
