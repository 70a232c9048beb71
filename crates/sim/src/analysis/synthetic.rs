//! Synthetic sweep folders: a manifest, per-trial records and `results.csv` written by the real
//! table writer ([`crate::sweep::table`]) from `summary.json`-shaped values the caller invents,
//! plus optional `contact_stress.csv` files. For tests of [`super::analyse`] and
//! `jamflow validate study` with known answers; nothing is simulated.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use jamflow_core::atomic_write;
use serde_json::Value;

use crate::sweep::study::Keep;
use crate::sweep::table::{
    record_path, summary_values, write_results, Manifest, ManifestTrial, TrialRecord, FORMAT,
    SUMMARY_COLUMNS,
};

/// One invented trial.
#[derive(Debug, Clone)]
pub struct SyntheticTrial {
    /// Axis values in axis order (formatted with `{}`).
    pub point: Vec<f64>,
    pub seed: u64,
    /// The trial's `summary.json` (only the pointers of `SUMMARY_COLUMNS` matter).
    pub summary: Value,
    /// Rows (x_m, sigma_con_xx_pa, axial_contact_force_n) of `contact_stress.csv`, if any.
    pub stress: Option<Vec<[f64; 3]>>,
}

/// Write a sweep folder for study `name` with the given axes (names as in keys) and trials.
/// Trials of the manifest that are not in `recorded` (by index) are left unrun: a partial study.
pub fn write_folder(
    dir: &Path,
    name: &str,
    axes: &[&str],
    trials: &[SyntheticTrial],
    recorded: impl Fn(usize) -> bool,
) -> Result<()> {
    std::fs::create_dir_all(dir.join("trials"))
        .with_context(|| format!("cannot create {}", dir.display()))?;
    let mut mt = Vec::new();
    let mut records = BTreeMap::new();
    let mut seeds: Vec<u64> = trials.iter().map(|t| t.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    for (i, t) in trials.iter().enumerate() {
        let point: Vec<String> = t.point.iter().map(|v| format!("{v}")).collect();
        let key = axes
            .iter()
            .zip(&point)
            .map(|(a, v)| format!("{a}={v}"))
            .chain(std::iter::once(format!("seed={}", t.seed)))
            .collect::<Vec<_>>()
            .join(";");
        let stem = key.replace(';', ",");
        let case_hash = format!("synthetic{i:08}");
        mt.push(ManifestTrial {
            key: key.clone(),
            stem: stem.clone(),
            seed: t.seed,
            point: point.clone(),
            case_hash: case_hash.clone(),
        });
        if !recorded(i) {
            continue;
        }
        let td = dir.join("trials").join(&stem);
        std::fs::create_dir_all(&td)?;
        atomic_write(
            &td.join("summary.json"),
            &serde_json::to_vec_pretty(&t.summary)?,
        )?;
        if let Some(rows) = &t.stress {
            let mut s = String::from("x_m,sigma_con_xx_pa,axial_contact_force_n\n");
            for r in rows {
                s.push_str(&format!("{:e},{:e},{:e}\n", r[0], r[1], r[2]));
            }
            atomic_write(&td.join("contact_stress.csv"), s.as_bytes())?;
        }
        let rec = TrialRecord {
            format: FORMAT,
            study: name.to_string(),
            key: key.clone(),
            stem: stem.clone(),
            seed: t.seed,
            point,
            case_hash,
            jamflow_version: crate::VERSION.to_string(),
            columns: SUMMARY_COLUMNS.iter().map(|c| c.0.to_string()).collect(),
            values: summary_values(&t.summary),
            wall_clock_s: 1.0,
        };
        atomic_write(&record_path(dir, &stem), &serde_json::to_vec_pretty(&rec)?)?;
        records.insert(key, rec);
    }
    let m = Manifest {
        format: FORMAT,
        study: name.to_string(),
        study_id: format!("synthetic-{name}"),
        description: Some("synthetic study (invented trial summaries)".into()),
        study_file: "synthetic".into(),
        base_case: "synthetic".into(),
        keep: Keep::Tables,
        jamflow_version: crate::VERSION.to_string(),
        axes: axes.iter().map(|s| s.to_string()).collect(),
        seeds,
        trials: mt,
    };
    m.write(dir)?;
    write_results(dir, &m, &records)
}
