//! The on-disk layout of a sweep folder and the results table.
//!
//! ```text
//! DIR/sweep.json            manifest: study name and id, axes, the ordered trial list
//! DIR/study.toml            copy of the study file
//! DIR/base_case.toml        copy of the base case
//! DIR/results.csv           one row per finished trial, in study order (regenerated)
//! DIR/trials/<key>.json     the record of one finished trial (written once, atomically)
//! DIR/trials/<key>/         the trial's own output (case.toml, summary.json, tables, …)
//! DIR/sweep.lock            pid of the sweep running in DIR (while it runs)
//! ```
//!
//! A trial is finished iff its record exists. Records are written with
//! [`jamflow_core::atomic_write`] (temp file, fsync, rename) after the trial's output is
//! complete; `results.csv` is regenerated from the records (also atomically) after every
//! completion and whenever a sweep starts, so it never holds a partial or repeated row.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use jamflow_core::atomic_write;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::study::{Keep, Study};

/// Format version of `sweep.json` and the trial records.
pub const FORMAT: u32 = 1;

/// The summary columns of `results.csv` (after `key`, the axes and `seed`), each with the
/// JSON pointer into the trial's `summary.json` it comes from. Empty cell = null / absent.
/// `result_hash` is the hash of the whole `summary.json` less [`VOLATILE_SUMMARY_KEYS`], so
/// equal rows mean equal trial results, not only equal table columns.
pub const SUMMARY_COLUMNS: [(&str, &str); 28] = [
    ("status", "/status"),
    ("stop_reason", "/stop_reason"),
    ("jammed", "/jammed"),
    ("censored", "/censored"),
    ("t_jam_s", "/t_jam_s"),
    ("t_star_jam", "/t_star_jam"),
    ("n_p", "/n_p"),
    ("n_p_is_lower_bound", "/n_p_is_lower_bound"),
    ("discharged", "/discharged"),
    ("discharge_rate_per_s", "/discharge_rate_per_s"),
    ("jam_type", "/jam_type"),
    ("column_length_m", "/column/length"),
    ("column_dp_pa", "/column/delta_p"),
    ("column_mean_phi_f", "/column/mean_phi_f"),
    ("arch_a_per_m", "/arch/fit/a"),
    ("arch_r_squared", "/arch/fit/r_squared"),
    ("moving_particles", "/moving_particles"),
    ("t_end_s", "/time_s"),
    ("trial_ub_m_s", "/trial/ub_m_s"),
    ("trial_d_m", "/trial/d_m"),
    ("trial_r_ratio", "/trial/r_ratio"),
    ("trial_phi0", "/trial/phi0"),
    ("trial_seed", "/trial/seed"),
    ("result_hash", "#result_hash"),
    ("case_hash", "/case_hash"),
    ("jamflow_version", "/jamflow_version"),
    ("silo_diameter_m", "/silo/diameter_m"),
    ("silo_inventory", "/silo/inventory"),
];

/// The one column that differs between runs of the same trial; it is the last column of
/// `results.csv` and left out of every comparison.
pub const WALL_CLOCK_COLUMN: &str = "wall_clock_s";

/// One trial of the manifest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ManifestTrial {
    pub key: String,
    pub stem: String,
    pub seed: u64,
    pub point: Vec<String>,
    pub case_hash: String,
}

/// `DIR/sweep.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub format: u32,
    pub study: String,
    pub study_id: String,
    pub description: Option<String>,
    /// The study file and base case as given when the folder was last written.
    pub study_file: String,
    pub base_case: String,
    pub keep: Keep,
    pub jamflow_version: String,
    pub axes: Vec<String>,
    pub seeds: Vec<u64>,
    pub trials: Vec<ManifestTrial>,
}

impl Manifest {
    pub fn of(study: &Study) -> Manifest {
        Manifest {
            format: FORMAT,
            study: study.name.clone(),
            study_id: study.id.clone(),
            description: study.description.clone(),
            study_file: study.file.display().to_string(),
            base_case: study.base.display().to_string(),
            keep: study.keep,
            jamflow_version: crate::VERSION.to_string(),
            axes: study.axes.iter().map(|a| a.name.clone()).collect(),
            seeds: study.seeds.clone(),
            trials: study
                .trials
                .iter()
                .map(|t| ManifestTrial {
                    key: t.key.clone(),
                    stem: t.stem.clone(),
                    seed: t.seed,
                    point: t.point.clone(),
                    case_hash: t.case_hash.clone(),
                })
                .collect(),
        }
    }

    pub fn read(dir: &Path) -> Result<Option<Manifest>> {
        let p = dir.join("sweep.json");
        if !p.exists() {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a sweep manifest", p.display()))?;
        if m.format != FORMAT {
            bail!(
                "{}: format {} (this jamflow writes {FORMAT})",
                p.display(),
                m.format
            );
        }
        Ok(Some(m))
    }

    pub fn write(&self, dir: &Path) -> Result<()> {
        atomic_write(&dir.join("sweep.json"), &serde_json::to_vec_pretty(self)?)
            .with_context(|| format!("cannot write {}", dir.join("sweep.json").display()))
    }

    /// The header of `results.csv`.
    pub fn header(&self) -> Vec<String> {
        std::iter::once("key".to_string())
            .chain(self.axes.iter().cloned())
            .chain(std::iter::once("seed".to_string()))
            .chain(SUMMARY_COLUMNS.iter().map(|c| c.0.to_string()))
            .chain(std::iter::once(WALL_CLOCK_COLUMN.to_string()))
            .collect()
    }
}

/// `DIR/trials/<stem>.json`: a finished trial.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TrialRecord {
    pub format: u32,
    pub study: String,
    pub key: String,
    pub stem: String,
    pub seed: u64,
    /// Axis values as in the key, in axis order.
    pub point: Vec<String>,
    pub case_hash: String,
    pub jamflow_version: String,
    /// Names of `values` (the summary columns).
    pub columns: Vec<String>,
    /// The summary columns as they appear in `results.csv`.
    pub values: Vec<String>,
    pub wall_clock_s: f64,
}

impl TrialRecord {
    /// The record's value of summary column `column` (as in `results.csv`), if it has one.
    pub fn value(&self, column: &str) -> Option<&str> {
        self.columns
            .iter()
            .position(|c| c == column)
            .and_then(|i| self.values.get(i))
            .map(String::as_str)
    }

    /// Status "failed": an unstable run, recorded, left out of the statistics.
    pub fn failed(&self) -> bool {
        self.value("status") == Some("failed")
    }

    /// The trial jammed (`jammed` is `true`).
    pub fn jammed(&self) -> bool {
        self.value("jammed") == Some("true")
    }

    /// Everything of the record that must be equal for two runs of the same trial: all but the
    /// wall clock and the build that ran it (`jamflow_version`), so that shards run by two
    /// builds merge when the builds gave the trial the same results.
    pub fn same_result(&self, o: &TrialRecord) -> bool {
        self.key == o.key
            && self.case_hash == o.case_hash
            && self.point == o.point
            && self.seed == o.seed
            && self.columns == o.columns
            && self.values.len() == o.values.len()
            && (self.columns.iter().zip(self.values.iter().zip(&o.values)))
                .all(|(c, (a, b))| a == b || c == "jamflow_version")
    }
}

/// A JSON value as a table cell: numbers exactly as in `summary.json` (shortest round-trip
/// form), booleans `true`/`false`, strings bare, null or absent empty.
fn cell(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    }
}

/// Keys of `summary.json` that differ between runs of the same trial (timings), name the
/// folder it ran in, name the build (`jamflow_version`, which carries the git commit: two
/// builds that give the same trial the same results give it the same hash) or name the study
/// (`case`, the run name `<study>:<key>`, and `case_hash`, the hash of a case text that holds
/// that name: the same trial run by two studies gives the same results under two names); left
/// out of `result_hash`.
pub const VOLATILE_SUMMARY_KEYS: [&str; 9] = [
    "wall_clock_s",
    "jamflow_version",
    "dem_s",
    "cfd_s",
    "coupling_s",
    "particle_steps_per_s",
    "case_file",
    "case",
    "case_hash",
];

/// Hash of a trial's summary less the volatile keys.
pub fn result_hash(summary: &Value) -> String {
    let mut s = summary.clone();
    if let Some(m) = s.as_object_mut() {
        for k in VOLATILE_SUMMARY_KEYS {
            m.remove(k);
        }
    }
    crate::run::case_hash(&s.to_string())
}

/// The summary columns of a trial's `summary.json`.
pub fn summary_values(summary: &Value) -> Vec<String> {
    SUMMARY_COLUMNS
        .iter()
        .map(|(_, ptr)| match *ptr {
            "#result_hash" => result_hash(summary),
            p => cell(summary.pointer(p)),
        })
        .collect()
}

/// Path of a trial's record.
pub fn record_path(dir: &Path, stem: &str) -> PathBuf {
    dir.join("trials").join(format!("{stem}.json"))
}

/// All records in `dir/trials` (files `*.json`; temp files of interrupted writes are skipped).
/// A record that cannot be read is reported in the second list (it will be run again).
pub fn read_records(dir: &Path) -> Result<(BTreeMap<String, TrialRecord>, Vec<String>)> {
    let td = dir.join("trials");
    let mut out = BTreeMap::new();
    let mut bad = Vec::new();
    if !td.exists() {
        return Ok((out, bad));
    }
    for e in std::fs::read_dir(&td).with_context(|| format!("cannot list {}", td.display()))? {
        let e = e?;
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with('.') || !name.ends_with(".json") || !e.file_type()?.is_file() {
            continue;
        }
        let parsed = std::fs::read_to_string(e.path())
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<TrialRecord>(&t).map_err(|e| e.to_string()));
        match parsed {
            Ok(r) if r.format == FORMAT && format!("{}.json", r.stem) == name => {
                out.insert(r.key.clone(), r);
            }
            Ok(_) => bad.push(format!("{name}: format or name mismatch")),
            Err(err) => bad.push(format!("{name}: {err}")),
        }
    }
    Ok((out, bad))
}

/// Check records against a manifest: every record is one of its trials with the same case.
pub fn check_records(
    dir: &Path,
    m: &Manifest,
    records: &BTreeMap<String, TrialRecord>,
) -> Result<()> {
    let by_key: BTreeMap<&str, &ManifestTrial> =
        m.trials.iter().map(|t| (t.key.as_str(), t)).collect();
    for r in records.values() {
        if r.study != m.study {
            bail!(
                "{}: trial {} belongs to study '{}', not '{}'; use another --out folder",
                dir.display(),
                r.key,
                r.study,
                m.study
            );
        }
        match by_key.get(r.key.as_str()) {
            None => bail!(
                "{}: holds trial {} that study '{}' does not have (a different study in the same \
                 folder?); use another --out folder",
                dir.display(),
                r.key,
                m.study
            ),
            Some(t) if t.case_hash != r.case_hash => bail!(
                "{}: trial {} was run with another case (hash {} ≠ {}): the study's base case or \
                 overrides changed; use another --out folder",
                dir.display(),
                r.key,
                r.case_hash,
                t.case_hash
            ),
            _ => {}
        }
    }
    Ok(())
}

/// A record's values in the order of the current [`SUMMARY_COLUMNS`], looked up by column
/// name: a record written by a jamflow with fewer summary columns (e.g. before the silo columns
/// were added) gets empty cells for the new ones instead of a short row.
fn aligned_values(r: &TrialRecord) -> Vec<String> {
    let current = SUMMARY_COLUMNS.iter().map(|c| c.0);
    if r.columns.len() == SUMMARY_COLUMNS.len() && r.columns.iter().map(String::as_str).eq(current)
    {
        return r.values.clone();
    }
    SUMMARY_COLUMNS
        .iter()
        .map(|(name, _)| {
            r.columns
                .iter()
                .position(|c| c == name)
                .and_then(|i| r.values.get(i).cloned())
                .unwrap_or_default()
        })
        .collect()
}

/// `results.csv` of the records, in manifest order.
pub fn results_csv(m: &Manifest, records: &BTreeMap<String, TrialRecord>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(m.header())?;
    for t in &m.trials {
        if let Some(r) = records.get(&t.key) {
            let mut row: Vec<String> = Vec::with_capacity(4 + r.point.len() + r.values.len());
            row.push(r.key.clone());
            row.extend(r.point.iter().cloned());
            row.push(r.seed.to_string());
            row.extend(aligned_values(r));
            row.push(format!("{}", r.wall_clock_s));
            w.write_record(&row)?;
        }
    }
    w.into_inner().map_err(|e| anyhow!("csv: {e}"))
}

/// Regenerate `dir/results.csv` atomically.
pub fn write_results(
    dir: &Path,
    m: &Manifest,
    records: &BTreeMap<String, TrialRecord>,
) -> Result<()> {
    let p = dir.join("results.csv");
    atomic_write(&p, &results_csv(m, records)?)
        .with_context(|| format!("cannot write {}", p.display()))
}

/// Rows of a results table keyed by trial key.
pub type Rows = BTreeMap<String, Vec<String>>;

/// Parse a `results.csv` into (header without the wall clock, rows keyed by `key` without the
/// wall clock). Errors on a malformed table or a key that appears twice.
pub fn read_results(text: &str) -> Result<(Vec<String>, Rows)> {
    let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header: Vec<String> = r.headers()?.iter().map(String::from).collect();
    if header.first().map(String::as_str) != Some("key") {
        bail!("results table: the first column is not `key`");
    }
    let wc = header.iter().position(|h| h == WALL_CLOCK_COLUMN);
    let keep = |row: Vec<String>| -> Vec<String> {
        row.into_iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != wc)
            .map(|(_, v)| v)
            .collect()
    };
    let mut rows = BTreeMap::new();
    for rec in r.records() {
        let rec = rec?;
        let row: Vec<String> = rec.iter().map(String::from).collect();
        if row.len() != header.len() {
            bail!(
                "results table: a row has {} cells, the header {}",
                row.len(),
                header.len()
            );
        }
        let key = row[0].clone();
        if rows.insert(key.clone(), keep(row)).is_some() {
            bail!("results table: trial {key} appears twice");
        }
    }
    Ok((keep(header), rows))
}

/// Compare two `results.csv` texts on every column but the wall clock: `Ok(n rows)` when they
/// hold the same trials with identical cells (each trial once), else a description of the
/// first differences.
pub fn compare_results(a: &str, b: &str) -> std::result::Result<usize, String> {
    let (ha, ra) = read_results(a).map_err(|e| format!("first table: {e}"))?;
    let (hb, rb) = read_results(b).map_err(|e| format!("second table: {e}"))?;
    if ha != hb {
        return Err(format!("headers differ: {ha:?} vs {hb:?}"));
    }
    let mut diffs = Vec::new();
    for (k, row) in &ra {
        match rb.get(k) {
            None => diffs.push(format!("{k} only in the first")),
            Some(o) if o != row => {
                let cols: Vec<&str> = ha
                    .iter()
                    .zip(row.iter().zip(o))
                    .filter(|(_, (x, y))| x != y)
                    .map(|(h, _)| h.as_str())
                    .collect();
                diffs.push(format!("{k} differs in {cols:?}"));
            }
            _ => {}
        }
    }
    for k in rb.keys() {
        if !ra.contains_key(k) {
            diffs.push(format!("{k} only in the second"));
        }
    }
    if diffs.is_empty() {
        Ok(ra.len())
    } else {
        let n = diffs.len();
        diffs.truncate(5);
        Err(format!("{n} differences: {}", diffs.join("; ")))
    }
}

/// What `merge` did.
#[derive(Debug, Clone, Serialize)]
pub struct MergeReport {
    pub study: String,
    pub inputs: usize,
    /// Distinct trials in the merged folder.
    pub trials: usize,
    /// Trials found in more than one input (identical).
    pub duplicates: usize,
    /// Trials of the study still missing.
    pub missing: usize,
}

fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let dst = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            copy_dir(&e.path(), &dst)?;
        } else {
            std::fs::copy(e.path(), &dst)?;
        }
    }
    Ok(())
}

/// `jamflow sweep merge DIR… --out OUT`: the union of shard folders of one study. Refuses
/// folders of different studies and a trial whose results differ between inputs; copies each
/// trial's record and output folder and regenerates `OUT/results.csv`. `OUT` may already hold
/// results of the same study (they take part in the duplicate check).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    if dirs.is_empty() {
        bail!("sweep merge: name the folders to merge");
    }
    let mut inputs: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in dirs {
        let m = Manifest::read(d)?
            .ok_or_else(|| anyhow!("{}: not a sweep folder (no sweep.json)", d.display()))?;
        inputs.push((d.clone(), m));
    }
    let m0 = inputs[0].1.clone();
    for (d, m) in &inputs[1..] {
        if m.study_id != m0.study_id || m.study != m0.study {
            bail!(
                "{} holds study '{}' (id {}), {} holds '{}' (id {}): only shards of one study merge",
                dirs[0].display(),
                m0.study,
                m0.study_id,
                d.display(),
                m.study,
                m.study_id
            );
        }
    }
    std::fs::create_dir_all(out.join("trials"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    let out_canon = out.canonicalize()?;
    if let Some(mo) = Manifest::read(out)? {
        if mo.study_id != m0.study_id {
            bail!(
                "{} already holds study '{}' (id {}), not '{}' (id {})",
                out.display(),
                mo.study,
                mo.study_id,
                m0.study,
                m0.study_id
            );
        }
    }
    let (mut merged, bad) = read_records(out)?;
    if !bad.is_empty() {
        bail!("{}: unreadable records: {}", out.display(), bad.join("; "));
    }
    check_records(out, &m0, &merged)?;
    let mut duplicates = 0;
    // check everything before writing anything
    let mut plan: BTreeMap<String, (PathBuf, TrialRecord)> = BTreeMap::new();
    for (d, m) in &inputs {
        if d.canonicalize().ok().as_ref() == Some(&out_canon) {
            continue; // OUT is one of the inputs: its records are in `merged` already
        }
        let (recs, bad) = read_records(d)?;
        if !bad.is_empty() {
            bail!("{}: unreadable records: {}", d.display(), bad.join("; "));
        }
        check_records(d, m, &recs)?;
        for (k, r) in recs {
            let prev = merged.get(&k).or_else(|| plan.get(&k).map(|(_, p)| p));
            match prev {
                Some(p) if !p.same_result(&r) => bail!(
                    "trial {k} has different results in {} and another input: refusing to merge",
                    d.display()
                ),
                Some(_) => duplicates += 1,
                None => {
                    plan.insert(k, (d.clone(), r));
                }
            }
        }
    }
    for (_, (d, r)) in plan {
        let src = d.join("trials").join(&r.stem);
        let dst = out.join("trials").join(&r.stem);
        if dst.exists() {
            std::fs::remove_dir_all(&dst)?;
        }
        if src.is_dir() {
            copy_dir(&src, &dst)
                .with_context(|| format!("cannot copy {} to {}", src.display(), dst.display()))?;
        }
        atomic_write(&record_path(out, &r.stem), &serde_json::to_vec_pretty(&r)?)?;
        merged.insert(r.key.clone(), r);
    }
    m0.write(out)?;
    let (d0, _) = &inputs[0];
    for f in ["study.toml", "base_case.toml"] {
        let src = d0.join(f);
        if src.exists() && d0.canonicalize().ok() != Some(out_canon.clone()) {
            atomic_write(&out.join(f), &std::fs::read(&src)?)?;
        }
    }
    write_results(out, &m0, &merged)?;
    Ok(MergeReport {
        study: m0.study.clone(),
        inputs: inputs.len(),
        trials: merged.len(),
        duplicates,
        missing: m0.trials.len() - merged.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_compare_ignores_wall_clock_only() {
        let a = "key,phi0,seed,status,wall_clock_s\nk1,0.1,1,completed,3.5\nk2,0.2,1,completed,4\n";
        let b = "key,phi0,seed,status,wall_clock_s\nk2,0.2,1,completed,9\nk1,0.1,1,completed,1\n";
        assert_eq!(compare_results(a, b), Ok(2));
        let c = "key,phi0,seed,status,wall_clock_s\nk1,0.1,1,failed,3.5\nk2,0.2,1,completed,4\n";
        assert!(compare_results(a, c)
            .unwrap_err()
            .contains("k1 differs in [\"status\"]"));
        let d = "key,phi0,seed,status,wall_clock_s\nk1,0.1,1,completed,3.5\n";
        assert!(compare_results(a, d)
            .unwrap_err()
            .contains("k2 only in the first"));
        let e =
            "key,phi0,seed,status,wall_clock_s\nk1,0.1,1,completed,3.5\nk1,0.1,1,completed,3.5\n";
        assert!(compare_results(a, e).unwrap_err().contains("appears twice"));
    }

    /// The record of trial `phi0=0.1;seed=1` of study `s` with these columns and values.
    fn record(columns: Vec<String>, values: Vec<String>, version: &str) -> TrialRecord {
        TrialRecord {
            format: FORMAT,
            study: "s".into(),
            key: "phi0=0.1;seed=1".into(),
            stem: "phi0=0.1,seed=1".into(),
            seed: 1,
            point: vec!["0.1".into()],
            case_hash: "h".into(),
            jamflow_version: version.into(),
            columns,
            values,
            wall_clock_s: 1.0,
        }
    }

    #[test]
    fn sweep_results_of_records_with_older_columns_stay_rectangular() {
        let m = Manifest {
            format: FORMAT,
            study: "s".into(),
            study_id: "id".into(),
            description: None,
            study_file: "f".into(),
            base_case: "b".into(),
            keep: Keep::Tables,
            jamflow_version: "0".into(),
            axes: vec!["phi0".into()],
            seeds: vec![1],
            trials: vec![ManifestTrial {
                key: "phi0=0.1;seed=1".into(),
                stem: "phi0=0.1,seed=1".into(),
                seed: 1,
                point: vec!["0.1".into()],
                case_hash: "h".into(),
            }],
        };
        // a record from before the two silo columns: 26 columns, status and jamflow_version set
        let old: Vec<String> = SUMMARY_COLUMNS[..26]
            .iter()
            .map(|c| c.0.to_string())
            .collect();
        let mut vals = vec![String::new(); 26];
        vals[0] = "completed".into();
        vals[25] = "0.1.0".into();
        let r = record(old, vals, "0");
        let recs: BTreeMap<String, TrialRecord> = [(r.key.clone(), r)].into_iter().collect();
        let text = String::from_utf8(results_csv(&m, &recs).unwrap()).unwrap();
        let (h, rows) = read_results(&text).unwrap();
        let row = &rows["phi0=0.1;seed=1"];
        assert_eq!(row.len(), h.len());
        let col = |n: &str| row[h.iter().position(|c| c == n).unwrap()].clone();
        assert_eq!(col("status"), "completed");
        assert_eq!(col("jamflow_version"), "0.1.0");
        assert_eq!(col("silo_diameter_m"), "");
    }

    #[test]
    fn records_of_two_builds_with_the_same_results_are_the_same_result() {
        let cols: Vec<String> = SUMMARY_COLUMNS.iter().map(|c| c.0.to_string()).collect();
        let iv = cols.iter().position(|c| c == "jamflow_version").unwrap();
        let inp = cols.iter().position(|c| c == "n_p").unwrap();
        let mut vals = vec![String::new(); cols.len()];
        vals[inp] = "12".into();
        vals[iv] = "0.1.0+0123456789ab".into();
        let v = vals[iv].clone();
        let a = record(cols, vals, &v);
        let mut b = a.clone();
        b.values[iv] = "0.1.0+ba9876543210.modified".into();
        b.jamflow_version = b.values[iv].clone();
        b.wall_clock_s = 7.0;
        assert!(a.same_result(&b));
        b.values[inp] = "13".into();
        assert!(!a.same_result(&b));
    }

    #[test]
    fn sweep_cells_are_exact() {
        let s: Value = serde_json::from_str(
            r#"{"status":"completed","jammed":true,"t_jam_s":0.045855466948830505,"n_p":9,
                "column":null,"arch":{"fit":{"a":-199.38081217782732}},"trial":{"seed":3}}"#,
        )
        .unwrap();
        let v = summary_values(&s);
        assert_eq!(v[0], "completed");
        assert_eq!(v[2], "true");
        assert_eq!(v[4], "0.045855466948830505");
        assert_eq!(v[6], "9");
        assert_eq!(v[11], "");
        assert_eq!(v[14], "-199.38081217782732");
        assert_eq!(v[22], "3");
        assert_eq!(v.len(), SUMMARY_COLUMNS.len());
        // the silo columns are last and empty for an orifice trial
        assert_eq!(SUMMARY_COLUMNS[26].0, "silo_diameter_m");
        assert_eq!(SUMMARY_COLUMNS[27].0, "silo_inventory");
        assert_eq!((v[26].as_str(), v[27].as_str()), ("", ""));
        let mut silo = s.clone();
        silo["silo"] = serde_json::json!({"diameter_m": 0.05, "inventory": 12000});
        let sv = summary_values(&silo);
        assert_eq!((sv[26].as_str(), sv[27].as_str()), ("0.05", "12000"));
        let mut t = s.clone();
        t["wall_clock_s"] = serde_json::json!(12.5);
        t["case_file"] = serde_json::json!("elsewhere/case.toml");
        t["jamflow_version"] = serde_json::json!("0.1.0+0123456789ab");
        // the same trial run by another study: another run name, so another case hash
        t["case"] = serde_json::json!("another_study:phi0=0.1;seed=3");
        t["case_hash"] = serde_json::json!("0123456789abcdef");
        assert_eq!(result_hash(&t), result_hash(&s));
        t["n_p"] = serde_json::json!(10);
        assert_ne!(result_hash(&t), result_hash(&s));
    }
}
