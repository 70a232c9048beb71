//! Study files: a base trial case, axes (any case key as a list or a range), seeds, fixed
//! overrides and a stop rule → the ordered list of trials, each with a stable key and the exact
//! case text it runs.
//!
//! ```toml
//! [study]
//! name = "case1_reduced"
//! base = "../cases/paper_case1_u0.1.toml"   # relative to the study file
//! seeds = 6                                  # 1..=6, or a list [1, 2, 5]
//! stop = "at_jam"                            # optional: trial.stop of every trial
//! observation = 4.0                          # optional: trial.observation (T_journey)
//! keep = "tables"                            # optional: "all" | "tables" | "summary"
//!
//! [axes]                                     # Cartesian product, names in sorted order
//! r_ratio = [2.0, 2.4, 3.2]                  # bare names are [trial] keys
//! phi0 = { from = 0.1, to = 0.6, step = 0.1 }
//! "coupling.bandwidth" = [0.0, 2.0e-3]       # other sections by dotted name
//!
//! [set]                                      # optional fixed overrides, same key syntax
//! develop_time = 0.01
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use jamflow_io::trial::StopRule;
use jamflow_io::{parse_silo, parse_trial, SiloCase, TrialCase};
use serde::{Deserialize, Serialize};
use toml::Value;

use super::refine::{Refine, RefineSection};
use crate::run::case_hash;

/// The top-level sections of a trial case; an axis or `[set]` name that does not start with one
/// of them is a `[trial]` key.
pub const SECTIONS: [&str; 5] = ["run", "trial", "contact", "coupling", "output"];

/// The top-level sections of a silo case; bare names are `[silo]` keys.
pub const SILO_SECTIONS: [&str; 4] = ["run", "silo", "contact", "output"];

/// What a study's base case (and so every trial) is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// An orifice trial (`[trial]`, SPEC §4).
    Orifice,
    /// A gravity-silo trial (`[silo]`, SPEC §5).
    Silo,
}

impl CaseKind {
    /// The kind of a case text, if it is a trial of either kind.
    pub fn of(text: &str) -> Option<CaseKind> {
        if jamflow_io::is_silo(text) {
            Some(CaseKind::Silo)
        } else if jamflow_io::is_trial(text) {
            Some(CaseKind::Orifice)
        } else {
            None
        }
    }
    /// The section of bare key names and of the seed.
    pub fn section(self) -> &'static str {
        match self {
            CaseKind::Orifice => "trial",
            CaseKind::Silo => "silo",
        }
    }
    fn sections(self) -> &'static [&'static str] {
        match self {
            CaseKind::Orifice => &SECTIONS,
            CaseKind::Silo => &SILO_SECTIONS,
        }
    }
    /// Parse and check a case text of this kind.
    pub fn check(self, text: &str, file: &str) -> Result<(), jamflow_io::CaseError> {
        match self {
            CaseKind::Orifice => parse_trial(text, file).map(|_| ()),
            CaseKind::Silo => parse_silo(text, file).map(|_| ()),
        }
    }
}

/// Most trials one study may declare.
pub const MAX_TRIALS: usize = 1_000_000;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    study: StudySection,
    #[serde(default)]
    axes: toml::Table,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    refine: Option<RefineSection>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudySection {
    name: String,
    base: PathBuf,
    seeds: Value,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    stop: Option<StopRule>,
    #[serde(default)]
    observation: Option<f64>,
    #[serde(default)]
    keep: Keep,
}

/// Which of a trial's output files stay in `DIR/trials/<key>/` after it finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Keep {
    /// Everything the trial wrote (frames, force network, figures; ≈ 4 MB a trial).
    All,
    /// The tables and the summary: `summary.json`, `case.toml`, the CSV files (≈ 0.4 MB).
    #[default]
    Tables,
    /// Only `summary.json` and `case.toml`.
    Summary,
}

/// One axis: a case key and its values.
#[derive(Debug, Clone, Serialize)]
pub struct Axis {
    /// The name shown in keys and column headers: the key without `trial.`, other sections with
    /// theirs (`phi0`, `jam.quiet_window`, `coupling.bandwidth`).
    pub name: String,
    /// The full path in the case's value tree (`["trial", "phi0"]`).
    pub path: Vec<String>,
    pub values: Vec<Value>,
}

/// One trial: a point of the axes' product and a seed.
#[derive(Debug, Clone)]
pub struct Trial {
    /// Position in the study's deterministic order (0-based).
    pub index: usize,
    /// `phi0=0.28;r_ratio=2.4;seed=3`: the axis values in axis order, then the seed.
    pub key: String,
    /// The key as a file name (`phi0=0.28,r_ratio=2.4,seed=3`).
    pub stem: String,
    /// The axis values, formatted as in the key, in axis order.
    pub point: Vec<String>,
    /// The axis values themselves, in axis order.
    pub values: Vec<Value>,
    pub seed: u64,
    /// 0 for the study's own trials, r for those added by refinement round r.
    pub round: u32,
    /// The complete trial case this trial runs (base + overrides), as TOML.
    pub case_text: String,
    /// [`case_hash`] of `case_text`.
    pub case_hash: String,
    /// Orifice or silo trial.
    pub kind: CaseKind,
}

impl Trial {
    /// The trial case (parses `case_text`, which was checked when the study was loaded).
    pub fn case(&self) -> Result<TrialCase> {
        parse_trial(&self.case_text, &format!("trial {}", self.key)).map_err(|e| anyhow!("{e}"))
    }

    /// The silo case of a silo study's trial.
    pub fn silo_case(&self) -> Result<SiloCase> {
        parse_silo(&self.case_text, &format!("trial {}", self.key)).map_err(|e| anyhow!("{e}"))
    }
}

/// A loaded study.
#[derive(Debug, Clone)]
pub struct Study {
    pub name: String,
    pub description: Option<String>,
    /// The study file as given.
    pub file: PathBuf,
    /// The study file's text.
    pub text: String,
    /// The base case (resolved against the study file's folder) and its text.
    pub base: PathBuf,
    pub base_text: String,
    /// Orifice or silo trials (from the base case's table).
    pub kind: CaseKind,
    pub keep: Keep,
    /// Axes in sorted order of their names; the first varies slowest.
    pub axes: Vec<Axis>,
    pub seeds: Vec<u64>,
    /// Every trial in the deterministic order: points in the product order of the axes, the
    /// seeds innermost.
    pub trials: Vec<Trial>,
    /// Hash of the name, the refinement settings and every trial's key and case hash: equal iff
    /// two studies run the same trials.
    pub id: String,
    /// The base case with the `[set]` overrides applied (each trial adds its axis values).
    pub(crate) tree: toml::Table,
    /// Adaptive refinement (`[refine]`), if any: rounds of trials added after the study's own
    /// (see [`super::refine`]).
    pub refine: Option<Refine>,
}

/// `--shard K/N` (1-based K).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// Does trial `index` belong to this shard (index mod N = K − 1)?
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// Parse `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> Result<Shard> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| anyhow!("--shard {s}: expected K/N, e.g. 2/8"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| anyhow!("--shard {s}: K is not a whole number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| anyhow!("--shard {s}: N is not a whole number"))?;
    if n == 0 || k == 0 || k > n {
        bail!("--shard {s}: need 1 <= K <= N");
    }
    Ok(Shard { k, n })
}

fn invalid(file: &str, key: &str, reason: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("{file}: key `{key}`: {reason}")
}

/// The path in the case tree of an axis or `[set]` name.
fn resolve(kind: CaseKind, name: &str) -> Vec<String> {
    let parts: Vec<String> = name.split('.').map(|s| s.trim().to_string()).collect();
    if kind.sections().contains(&parts[0].as_str()) {
        parts
    } else {
        std::iter::once(kind.section().to_string())
            .chain(parts)
            .collect()
    }
}

fn display_name(kind: CaseKind, path: &[String]) -> String {
    if path[0] == kind.section() {
        path[1..].join(".")
    } else {
        path.join(".")
    }
}

/// A value as written in keys and tables: numbers in their shortest exact form (`0.28`, `2`,
/// `0.0024`), strings without quotes, arrays as `[a,b]`.
pub fn format_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => format!("{f}"),
        Value::Boolean(b) => b.to_string(),
        Value::Datetime(d) => d.to_string(),
        Value::Array(a) => format!(
            "[{}]",
            a.iter().map(format_value).collect::<Vec<_>>().join(",")
        ),
        Value::Table(t) => toml::to_string(t)
            .unwrap_or_default()
            .trim()
            .replace('\n', ","),
    }
}

/// A key as a file name: `;` → `,`, anything outside `[A-Za-z0-9._=,+-]` → `_`.
pub fn stem_of(key: &str) -> String {
    key.chars()
        .map(|c| match c {
            ';' => ',',
            c if c.is_ascii_alphanumeric() || "._=,+-".contains(c) => c,
            _ => '_',
        })
        .collect()
}

/// Round to 12 significant digits (ranges: `2.0 + 2 × 0.4` is 2.8, not 2.8000000000000003).
pub(crate) fn round12(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

pub(crate) fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Values of a range table `{ from, to, step }` or `{ from, to, n }`.
fn range_values(file: &str, key: &str, t: &toml::Table) -> Result<Vec<Value>> {
    for k in t.keys() {
        if !["from", "to", "step", "n"].contains(&k.as_str()) {
            return Err(invalid(
                file,
                &format!("{key}.{k}"),
                "unknown range key (a range has from, to and step or n)",
            ));
        }
    }
    let get = |k: &str| -> Result<&Value> {
        t.get(k).ok_or_else(|| {
            invalid(
                file,
                key,
                format!("a range needs `{k}` ({{ from, to, step }} or {{ from, to, n }})"),
            )
        })
    };
    let from = get("from")?;
    let to = get("to")?;
    let num = |k: &str, v: &Value| -> Result<f64> {
        as_f64(v)
            .filter(|x| x.is_finite())
            .ok_or_else(|| invalid(file, &format!("{key}.{k}"), "must be a number"))
    };
    let (a, b) = (num("from", from)?, num("to", to)?);
    let out: Vec<Value> = match (t.get("step"), t.get("n")) {
        (Some(_), Some(_)) => return Err(invalid(file, key, "give `step` or `n`, not both")),
        (None, None) => {
            return Err(invalid(
                file,
                key,
                "a range needs `step` or `n` ({ from, to, step } or { from, to, n })",
            ))
        }
        (Some(step), None) => {
            let h = num("step", step)?;
            if h == 0.0 || (b - a) * h < 0.0 {
                return Err(invalid(
                    file,
                    &format!("{key}.step"),
                    format!("a step of {h} does not lead from {a} to {b}"),
                ));
            }
            let count = ((b - a) / h + 1e-9).floor() as usize + 1;
            if count > MAX_TRIALS {
                return Err(invalid(file, key, format!("{count} values is too many")));
            }
            let ints = [from, to, step]
                .iter()
                .all(|v| matches!(v, Value::Integer(_)));
            (0..count)
                .map(|i| {
                    if ints {
                        Value::Integer(a as i64 + i as i64 * h as i64)
                    } else {
                        Value::Float(round12(a + i as f64 * h))
                    }
                })
                .collect()
        }
        (None, Some(n)) => {
            let n = match n {
                Value::Integer(n) if *n >= 1 && (*n as usize) <= MAX_TRIALS => *n as usize,
                _ => {
                    return Err(invalid(
                        file,
                        &format!("{key}.n"),
                        "must be a whole number ≥ 1",
                    ))
                }
            };
            if n == 1 {
                if a != b {
                    return Err(invalid(file, key, "n = 1 needs from = to"));
                }
                vec![Value::Float(a)]
            } else {
                (0..n)
                    .map(|i| Value::Float(round12(a + (b - a) * i as f64 / (n - 1) as f64)))
                    .collect()
            }
        }
    };
    Ok(out)
}

fn is_range(t: &toml::Table) -> bool {
    t.contains_key("from") || t.contains_key("to")
}

/// Flatten `[axes]`: leaves are lists or range tables; other tables are dotted names.
fn flatten_axes(
    file: &str,
    prefix: &str,
    t: &toml::Table,
    out: &mut Vec<(String, Vec<Value>)>,
) -> Result<()> {
    for (k, v) in t {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(tt) if is_range(tt) => out.push((
                name.clone(),
                range_values(file, &format!("axes.{name}"), tt)?,
            )),
            Value::Table(tt) => flatten_axes(file, &name, tt, out)?,
            Value::Array(a) if a.is_empty() => {
                return Err(invalid(
                    file,
                    &format!("axes.{name}"),
                    "an axis needs at least one value",
                ))
            }
            Value::Array(a) => out.push((name, a.clone())),
            _ => {
                return Err(invalid(
                    file,
                    &format!("axes.{name}"),
                    "an axis is a list of values [a, b, …] or a range { from, to, step } / \
                     { from, to, n }; put one fixed value in [set]",
                ))
            }
        }
    }
    Ok(())
}

/// Flatten `[set]`: every table is a dotted name, every other value a leaf.
fn flatten_set(prefix: &str, t: &toml::Table, out: &mut Vec<(String, Value)>) {
    for (k, v) in t {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(tt) => flatten_set(&name, tt, out),
            _ => out.push((name, v.clone())),
        }
    }
}

/// Set `path` in a case tree, creating tables on the way. Setting `trial.d` removes
/// `trial.r_ratio` and the other way round (a case gives one of them).
fn apply(tree: &mut toml::Table, path: &[String], value: Value) -> std::result::Result<(), String> {
    if path == ["trial", "r_ratio"] || path == ["trial", "d"] {
        if let Some(Value::Table(t)) = tree.get_mut("trial") {
            t.remove(if path[1] == "d" { "r_ratio" } else { "d" });
        }
    }
    let mut cur = tree;
    for (i, p) in path[..path.len() - 1].iter().enumerate() {
        let entry = cur
            .entry(p.clone())
            .or_insert_with(|| Value::Table(toml::Table::new()));
        cur = match entry {
            Value::Table(t) => t,
            _ => return Err(format!("`{}` is not a table", path[..=i].join("."))),
        };
    }
    cur.insert(path[path.len() - 1].clone(), value);
    Ok(())
}

fn parse_error_text(e: &toml::de::Error) -> String {
    e.to_string()
        .trim_end()
        .replace("TOML parse error", "parse error")
}

/// One trial of the study: the base tree with the axis values `vals` (in axis order) and the
/// seed applied, named by its key; its case text is checked to parse.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_trial(
    kind: CaseKind,
    f: &str,
    name: &str,
    axes: &[Axis],
    tree: &toml::Table,
    vals: &[Value],
    seed: u64,
    index: usize,
    round: u32,
) -> Result<Trial> {
    let mut t = tree.clone();
    let mut point = Vec::with_capacity(axes.len());
    for (a, v) in axes.iter().zip(vals) {
        point.push(format_value(v));
        apply(&mut t, &a.path, v.clone())
            .map_err(|e| invalid(f, &format!("axes.{}", a.name), e))?;
    }
    let key = axes
        .iter()
        .zip(&point)
        .map(|(a, v)| format!("{}={v}", a.name))
        .chain(std::iter::once(format!("seed={seed}")))
        .collect::<Vec<_>>()
        .join(";");
    let stem = stem_of(&key);
    apply(
        &mut t,
        &[kind.section().into(), "seed".into()],
        Value::Integer(seed as i64),
    )
    .map_err(|e| anyhow!("{f}: {e}"))?;
    apply(
        &mut t,
        &["run".into(), "name".into()],
        Value::String(format!("{name}:{key}")),
    )
    .map_err(|e| anyhow!("{f}: {e}"))?;
    // `jamflow run trials/<key>/case.toml` reproduces the trial: 1 DEM thread
    apply(&mut t, &["run".into(), "threads".into()], Value::Integer(1))
        .map_err(|e| anyhow!("{f}: {e}"))?;
    let case_text = toml::to_string(&t).map_err(|e| anyhow!("{f}: {e}"))?;
    kind.check(&case_text, &format!("{f} (trial {key})"))
        .map_err(|e| anyhow!("{e}"))?;
    let case_hash = case_hash(&case_text);
    Ok(Trial {
        index,
        key,
        stem,
        point,
        values: vals.to_vec(),
        seed,
        round,
        case_text,
        case_hash,
        kind,
    })
}

impl Study {
    /// Load a study file.
    pub fn load(path: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        Study::parse(&text, path)
    }

    /// Parse a study (`file` names it in messages and anchors the relative base path).
    pub fn parse(text: &str, file: &Path) -> Result<Study> {
        let f = file.display().to_string();
        let sf: StudyFile =
            toml::from_str(text).map_err(|e| anyhow!("{f}: {}", parse_error_text(&e)))?;
        let s = sf.study;
        let name = s.name.trim().to_string();
        if name.is_empty() {
            return Err(invalid(&f, "study.name", "must not be empty"));
        }
        // seeds
        let seeds: Vec<u64> = match &s.seeds {
            Value::Integer(n) if *n >= 1 => (1..=*n as u64).collect(),
            Value::Integer(n) => {
                return Err(invalid(&f, "study.seeds", format!("must be ≥ 1 (got {n})")))
            }
            Value::Array(a) if !a.is_empty() => {
                let mut v = Vec::new();
                for x in a {
                    match x {
                        Value::Integer(i) if *i >= 0 => v.push(*i as u64),
                        _ => {
                            return Err(invalid(
                                &f,
                                "study.seeds",
                                format!("seeds are whole numbers ≥ 0 (got {x})"),
                            ))
                        }
                    }
                }
                v
            }
            Value::Table(t) if is_range(t) => {
                let vals = range_values(&f, "study.seeds", t)?;
                let mut v = Vec::new();
                for x in vals {
                    match x {
                        Value::Integer(i) if i >= 0 => v.push(i as u64),
                        _ => {
                            return Err(invalid(
                                &f,
                                "study.seeds",
                                "a seed range needs whole numbers (from, to, step)",
                            ))
                        }
                    }
                }
                v
            }
            _ => {
                return Err(invalid(
                    &f,
                    "study.seeds",
                    "give a count N (seeds 1..=N) or a list of seeds",
                ))
            }
        };
        {
            let mut seen = BTreeSet::new();
            for s in &seeds {
                if !seen.insert(*s) {
                    return Err(invalid(
                        &f,
                        "study.seeds",
                        format!("seed {s} is listed twice"),
                    ));
                }
            }
        }
        if let Some(o) = s.observation {
            if !(o > 0.0 && o.is_finite()) {
                return Err(invalid(
                    &f,
                    "study.observation",
                    format!("must be positive (got {o})"),
                ));
            }
        }
        // base case
        let dir = file.parent().unwrap_or(Path::new(""));
        let base = if s.base.is_absolute() {
            s.base.clone()
        } else {
            dir.join(&s.base)
        };
        let base_text = std::fs::read_to_string(&base).map_err(|e| {
            invalid(
                &f,
                "study.base",
                format!("cannot read {}: {e}", base.display()),
            )
        })?;
        let bf = base.display().to_string();
        let Some(kind) = CaseKind::of(&base_text) else {
            return Err(invalid(
                &f,
                "study.base",
                format!("{bf} is not a trial case (it has no [trial] or [silo] table)"),
            ));
        };
        kind.check(&base_text, &bf).map_err(|e| anyhow!("{e}"))?;
        if kind == CaseKind::Silo {
            for (k, given) in [
                ("study.stop", s.stop.is_some()),
                ("study.observation", s.observation.is_some()),
            ] {
                if given {
                    return Err(invalid(
                        &f,
                        k,
                        "orifice trials only; a silo trial stops by its own jam rule (set \
                         silo.max_discharge_time or silo.quiet_window instead)",
                    ));
                }
            }
        }
        let mut tree: toml::Table =
            toml::from_str(&base_text).map_err(|e| anyhow!("{bf}: {}", parse_error_text(&e)))?;

        // overrides: [set], then study.stop / study.observation
        let mut fixed: Vec<(String, Value)> = Vec::new();
        flatten_set("", &sf.set, &mut fixed);
        let mut fixed: Vec<(String, Vec<String>, Value)> = fixed
            .into_iter()
            .map(|(n, v)| (format!("set.{n}"), resolve(kind, &n), v))
            .collect();
        if let Some(stop) = s.stop {
            let v = Value::try_from(stop).map_err(|e| anyhow!("{e}"))?;
            fixed.push(("study.stop".into(), resolve(kind, "stop"), v));
        }
        if let Some(o) = s.observation {
            fixed.push((
                "study.observation".into(),
                resolve(kind, "observation"),
                Value::Float(o),
            ));
        }
        let mut raw_axes = Vec::new();
        flatten_axes(&f, "", &sf.axes, &mut raw_axes)?;
        let mut axes: Vec<Axis> = raw_axes
            .into_iter()
            .map(|(n, values)| {
                let path = resolve(kind, &n);
                Axis {
                    name: display_name(kind, &path),
                    path,
                    values,
                }
            })
            .collect();
        axes.sort_by(|a, b| a.name.cmp(&b.name));
        // no key set twice, no seed axis
        let mut owner: BTreeMap<Vec<String>, String> = BTreeMap::new();
        let reserved = |p: &[String]| p == [kind.section(), "seed"] || p == ["run", "seed"];
        for (label, path) in fixed.iter().map(|(l, p, _)| (l.clone(), p.clone())).chain(
            axes.iter()
                .map(|a| (format!("axes.{}", a.name), a.path.clone())),
        ) {
            if reserved(&path) {
                return Err(invalid(
                    &f,
                    &label,
                    format!(
                        "the seed is set by [study] seeds (each trial's {}.seed)",
                        kind.section()
                    ),
                ));
            }
            if path == ["run", "name"] || path == ["run", "threads"] {
                return Err(invalid(
                    &f,
                    &label,
                    "set by the sweep (run.name = the trial key, 1 DEM thread per trial)",
                ));
            }
            if let Some(prev) = owner.insert(path.clone(), label.clone()) {
                return Err(invalid(&f, &label, format!("already set by `{prev}`")));
            }
        }
        for a in &axes {
            if ["key", "seed"].contains(&a.name.as_str()) {
                return Err(invalid(
                    &f,
                    &format!("axes.{}", a.name),
                    "reserved column name",
                ));
            }
            let mut seen = BTreeSet::new();
            for v in &a.values {
                if matches!(v, Value::Table(_)) {
                    return Err(invalid(
                        &f,
                        &format!("axes.{}", a.name),
                        "values must not be tables",
                    ));
                }
                if !seen.insert(format_value(v)) {
                    return Err(invalid(
                        &f,
                        &format!("axes.{}", a.name),
                        format!("value {} is listed twice", format_value(v)),
                    ));
                }
            }
        }
        for (label, path, v) in &fixed {
            apply(&mut tree, path, v.clone()).map_err(|e| invalid(&f, label, e))?;
        }
        // every override alone must give a valid case (names an unknown key or a wrong type here)
        let check_one = |label: &str, path: &[String], v: &Value| -> Result<()> {
            let mut t = tree.clone();
            apply(&mut t, path, v.clone()).map_err(|e| invalid(&f, label, e))?;
            let txt = toml::to_string(&t).map_err(|e| anyhow!("{e}"))?;
            match kind.check(&txt, &f) {
                Err(jamflow_io::CaseError::Parse { reason, .. }) => Err(invalid(
                    &f,
                    label,
                    format!(
                        "not a valid {}-case key or value ({}): {}",
                        kind.section(),
                        path.join("."),
                        reason.lines().last().unwrap_or("").trim()
                    ),
                )),
                _ => Ok(()),
            }
        };
        for (label, path, v) in &fixed {
            check_one(label, path, v)?;
        }
        for a in &axes {
            check_one(&format!("axes.{}", a.name), &a.path, &a.values[0])?;
        }

        // the product
        let n_points: usize = axes.iter().map(|a| a.values.len()).product();
        let n_trials = n_points
            .checked_mul(seeds.len())
            .filter(|&n| n <= MAX_TRIALS)
            .ok_or_else(|| invalid(&f, "axes", "too many trials"))?;
        let mut trials = Vec::with_capacity(n_trials);
        let mut stems = BTreeSet::new();
        for p in 0..n_points {
            // mixed radix, first axis slowest
            let mut idx = vec![0usize; axes.len()];
            let mut r = p;
            for (k, a) in axes.iter().enumerate().rev() {
                idx[k] = r % a.values.len();
                r /= a.values.len();
            }
            let vals: Vec<Value> = axes
                .iter()
                .enumerate()
                .map(|(k, a)| a.values[idx[k]].clone())
                .collect();
            for &seed in &seeds {
                let t = build_trial(kind, &f, &name, &axes, &tree, &vals, seed, trials.len(), 0)?;
                if !stems.insert(t.stem.clone()) {
                    bail!("{f}: two trials have the file name {} (axis values that differ only in characters outside [A-Za-z0-9._=,+-])", t.stem);
                }
                trials.push(t);
            }
        }
        let refine = sf.refine.map(|r| r.check(&f, &axes)).transpose()?;
        let mut id_text = format!("{name}\n");
        if let Some(r) = &refine {
            id_text.push_str(&format!("refine {r:?}\n"));
        }
        for t in &trials {
            id_text.push_str(&format!("{} {}\n", t.key, t.case_hash));
        }
        Ok(Study {
            id: case_hash(&id_text),
            name,
            description: s.description,
            file: file.to_path_buf(),
            text: text.to_string(),
            base,
            base_text,
            keep: s.keep,
            kind,
            axes,
            seeds,
            trials,
            tree,
            refine,
        })
    }

    /// The trials of a shard (all trials without one), in order. A shard holds only the
    /// study's own trials (round 0): refinement rounds run unsharded.
    pub fn selected(&self, shard: Option<Shard>) -> Vec<&Trial> {
        self.trials
            .iter()
            .filter(|t| match shard {
                None => true,
                Some(s) => t.round == 0 && s.contains(t.index),
            })
            .collect()
    }

    /// Number of points (trials / seeds).
    pub fn points(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base_dir(tag: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("jamflow-study-test-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("base.toml"), crate::sweep::SMOKE_BASE).unwrap();
        d
    }

    fn parse(text: &str) -> Result<Study> {
        // one folder per thread: the tests run in parallel
        let tag = format!("{:?}", std::thread::current().id())
            .replace(|c: char| !c.is_ascii_alphanumeric(), "");
        Study::parse(text, &base_dir(&tag).join("study.toml"))
    }

    #[test]
    fn sweep_study_product_order_keys_and_overrides() {
        let s = parse(
            r#"
[study]
name = "t"
base = "base.toml"
seeds = 2
stop = "at_jam"
observation = 0.1
[axes]
r_ratio = { from = 2.0, to = 3.2, step = 0.4 }
phi0 = [0.1, 0.2]
"coupling.bandwidth" = [0.0]
[set]
jam.quiet_window = 0.1
"#,
        )
        .unwrap();
        assert_eq!(
            s.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(),
            ["coupling.bandwidth", "phi0", "r_ratio"]
        );
        assert_eq!(s.axes[2].values.len(), 4);
        assert_eq!(s.trials.len(), 2 * 4 * 2);
        assert_eq!(
            s.trials[0].key,
            "coupling.bandwidth=0;phi0=0.1;r_ratio=2;seed=1"
        );
        assert_eq!(
            s.trials[1].key,
            "coupling.bandwidth=0;phi0=0.1;r_ratio=2;seed=2"
        );
        assert_eq!(
            s.trials[5].key,
            "coupling.bandwidth=0;phi0=0.1;r_ratio=2.8;seed=2"
        );
        assert_eq!(
            s.trials[15].key,
            "coupling.bandwidth=0;phi0=0.2;r_ratio=3.2;seed=2"
        );
        assert_eq!(
            s.trials[5].stem,
            "coupling.bandwidth=0,phi0=0.1,r_ratio=2.8,seed=2"
        );
        let tc = s.trials[5].case().unwrap();
        assert_eq!(tc.trial.r_ratio, Some(2.8));
        assert_eq!(tc.trial.d, None, "the base's d is replaced by r_ratio");
        assert_eq!(tc.trial.seed, Some(2));
        assert_eq!(tc.trial.stop, StopRule::AtJam);
        assert_eq!(tc.trial.observation, 0.1);
        assert_eq!(tc.trial.jam.quiet_window, 0.1);
        assert_eq!(tc.coupling.unwrap().bandwidth, Some(0.0));
        // same trials, same id; a different base value, another id
        let again = Study::parse(&s.text, &s.file).unwrap();
        assert_eq!(again.id, s.id);
        assert_eq!(again.trials[7].case_hash, s.trials[7].case_hash);
        let other = parse(
            &s.text
                .replace("quiet_window = 0.1\n", "quiet_window = 0.12\n"),
        )
        .unwrap();
        assert_ne!(other.id, s.id);
        // shards partition the trials
        let mut all: Vec<usize> = (1..=3)
            .flat_map(|k| {
                s.selected(Some(Shard { k, n: 3 }))
                    .into_iter()
                    .map(|t| t.index)
            })
            .collect();
        all.sort();
        assert_eq!(all, (0..16).collect::<Vec<_>>());
    }

    #[test]
    fn sweep_study_rejects_unknown_and_bad_keys_naming_file_and_key() {
        let head = "[study]\nname = \"t\"\nbase = \"base.toml\"\nseeds = 2\n";
        let cases = [
            (
                "[study]\nname = \"t\"\nbase = \"base.toml\"\nseeds = 2\nsede = 1\n",
                "unknown field `sede`",
            ),
            (
                &format!("{head}[axes]\nphi00 = [0.1]\n") as &str,
                "key `axes.phi00`",
            ),
            (
                &format!("{head}[axes]\ncoupling.bandwith = [0.1]\n"),
                "key `axes.coupling.bandwith`",
            ),
            (
                &format!("{head}[axes]\nphi0 = 0.1\n"),
                "key `axes.phi0`: an axis is a list",
            ),
            (
                &format!("{head}[axes]\nphi0 = {{ from = 0.1, to = 0.2 }}\n"),
                "needs `step` or `n`",
            ),
            (
                &format!("{head}[axes]\nphi0 = [0.1, 0.7]\n"),
                "key `trial.phi0`",
            ),
            (&format!("{head}[axes]\nseed = [1, 2]\n"), "key `axes.seed`"),
            (
                &format!("{head}[set]\nphi0 = 0.2\n[axes]\nphi0 = [0.1]\n"),
                "already set by `set.phi0`",
            ),
            (&format!("{head}[bogus]\nx = 1\n"), "unknown field `bogus`"),
            (
                "[study]\nname = \"t\"\nbase = \"nope.toml\"\nseeds = 2\n",
                "key `study.base`: cannot read",
            ),
            (
                "[study]\nname = \"t\"\nbase = \"base.toml\"\nseeds = 0\n",
                "key `study.seeds`",
            ),
            (
                "[study]\nname = \"t\"\nbase = \"base.toml\"\nseeds = 1\nstop = \"never\"\n",
                "unknown variant `never`",
            ),
        ];
        for (text, want) in cases {
            let e = format!("{:#}", parse(text).unwrap_err());
            assert!(
                e.contains("study.toml") && e.contains(want),
                "{want:?} not in: {e}"
            );
        }
    }

    #[test]
    fn sweep_ranges_and_shards() {
        let f = PathBuf::from("x.toml");
        let fs = f.display().to_string();
        let t: toml::Table = toml::from_str("r = { from = 0.05, to = 0.6, step = 0.05 }").unwrap();
        let Value::Table(r) = &t["r"] else { panic!() };
        let v = range_values(&fs, "r", r).unwrap();
        assert_eq!(v.len(), 12);
        assert_eq!(v[2], Value::Float(0.15));
        assert_eq!(v[11], Value::Float(0.6));
        let t: toml::Table = toml::from_str("r = { from = 1, to = 9, step = 4 }").unwrap();
        let Value::Table(r) = &t["r"] else { panic!() };
        assert_eq!(
            range_values(&fs, "r", r).unwrap(),
            vec![Value::Integer(1), Value::Integer(5), Value::Integer(9)]
        );
        let t: toml::Table = toml::from_str("r = { from = 0.0, to = 1.0, n = 5 }").unwrap();
        let Value::Table(r) = &t["r"] else { panic!() };
        assert_eq!(range_values(&fs, "r", r).unwrap()[1], Value::Float(0.25));
        assert_eq!(parse_shard("2/3").unwrap(), Shard { k: 2, n: 3 });
        assert!(
            parse_shard("0/3").is_err() && parse_shard("4/3").is_err() && parse_shard("3").is_err()
        );
    }

    #[test]
    fn sweep_silo_study_axes_name_silo_keys_and_seed_the_fill() {
        let d = base_dir("silo");
        std::fs::write(d.join("silo.toml"), crate::sweep::SILO_BASE).unwrap();
        let head = "[study]\nname = \"s\"\nbase = \"silo.toml\"\nseeds = 2\n";
        let s = Study::parse(
            &format!("{head}[axes]\nr_ratio = [3.0, 6.0]\n[set]\ninventory = 400\n"),
            &d.join("study.toml"),
        )
        .unwrap();
        assert_eq!(s.kind, CaseKind::Silo);
        assert_eq!(s.axes[0].path, ["silo", "r_ratio"]);
        assert_eq!(s.trials.len(), 4);
        assert_eq!(s.trials[3].key, "r_ratio=6;seed=2");
        let sc = s.trials[3].silo_case().unwrap();
        assert_eq!(
            (sc.silo.r_ratio, sc.silo.inventory, sc.silo.seed),
            (6.0, 400, Some(2))
        );
        assert_eq!(sc.run.threads, 1);
        assert!(
            s.trials[3].case().is_err(),
            "a silo trial is not an orifice trial"
        );
        for (extra, want) in [
            ("stop = \"at_jam\"\n", "study.stop"),
            ("observation = 1.0\n", "study.observation"),
            ("[axes]\nphi0 = [0.1]\n", "not a valid silo-case key"),
            ("[axes]\nseed = [1]\n", "silo.seed"),
        ] {
            let e = Study::parse(&format!("{head}{extra}"), &d.join("study.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{want:?} not in: {e}");
        }
    }

    /// Every study file in `studies/` loads (so every trial case of it parses and passes the
    /// load-time checks) with the trial count that docs/sweeps.md gives it.
    #[test]
    fn every_bundled_study_loads_with_its_documented_trial_count() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies");
        let expected: BTreeMap<&str, usize> = [
            ("smoke", 6),
            ("case1_reduced", 90),
            ("case1_r32_queued", 6),
            ("case1_r32_startup", 24),
            ("case1_r32_startup_ends", 6),
            ("case1_reduced_r20_r24", 60),
            ("case2_reduced", 60),
            ("case2_phi040", 9),
            ("case2_transition", 40),
            ("silo", 35),
            ("silo_smoke", 2),
            ("case1", 960),
            ("case1_capacity", 80),
            ("case2", 480),
        ]
        .into_iter()
        .collect();
        let mut seen = Vec::new();
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().and_then(|x| x.to_str()) != Some("toml") {
                continue;
            }
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            let study = Study::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let want = expected.get(stem.as_str()).unwrap_or_else(|| {
                panic!("studies/{stem}.toml is not in this test's (and docs/sweeps.md's) table")
            });
            assert_eq!(study.trials.len(), *want, "studies/{stem}.toml");
            seen.push(stem);
        }
        seen.sort();
        let mut all: Vec<String> = expected.keys().map(|k| k.to_string()).collect();
        all.sort();
        assert_eq!(seen, all, "a study of the table is missing from studies/");
    }
}
