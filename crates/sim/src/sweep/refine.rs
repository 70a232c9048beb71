//! Adaptive refinement: after a study's own trials, rounds that add trials where the jamming
//! probability is least certain, so that the transition is located with fewer trials than a
//! uniformly finer grid would need (issue 6, "adaptive refinement beyond the paper").
//!
//! ```toml
//! [refine]
//! rounds = 2          # refinement rounds after the study's own trials
//! add_seeds = 4       # seeds added to each chosen point per round (default 4)
//! points = 2          # points that get more seeds per round: the widest 95 % Wilson intervals (default 2)
//! axis = "phi0"       # optional: also insert the midpoint of the biggest P_jam step along this axis
//! min_step = 0.02     # smallest spacing a midpoint may create (default 0.01, in the axis' unit)
//! max_width = 0.3     # points whose Wilson interval is already this narrow get no more seeds (default 0)
//! ```
//!
//! A round r is decided from the records of every trial before it (the study's own and rounds
//! 1 … r − 1) and only once all of them are finished, so the trials it adds are a deterministic
//! function of deterministic results: an interrupted or resumed sweep adds exactly the same
//! trials (same keys, same seeds) as an uninterrupted one. Per round:
//!
//! 1. **More seeds where P_jam is least certain.** Per point (the axes' values), k jammed of
//!    n completed trials ("failed" trials do not count) and the width of the 95 % Wilson interval
//!    ([`jamflow_study::stats::wilson_interval`]); the `points` widest (ties: the earlier point
//!    in study order), skipping those no wider than `max_width`, get `add_seeds` new seeds each:
//!    the next integers after the largest seed used at that point.
//! 2. **A new point inside the transition** (with `axis`). Within each group of points that
//!    differ only in `axis`, sorted along it, the adjacent pair with the largest |ΔP_jam|
//!    (ties: the lower pair) gets the midpoint — if the step is non-zero and each half is at least
//!    `min_step` wide — run with the study's own seeds.
//!
//! Shards (`--shard K/N`) run the study's own trials only; refinement runs in an unsharded sweep
//! of the folder (for example after `jamflow sweep merge`). The manifest (`sweep.json`) and
//! `results.csv` list the refined trials after the study's own, in the order they were added.

use std::collections::BTreeMap;

use anyhow::{anyhow, Result};
use jamflow_study::stats::{wilson_interval, Z95};
use serde::Deserialize;
use toml::Value;

use super::study::{as_f64, build_trial, format_value, round12, Axis, Study, Trial};
use super::table::TrialRecord;

/// Most refinement rounds a study may ask for.
pub const MAX_ROUNDS: u32 = 50;

/// The `[refine]` table as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineSection {
    rounds: u32,
    #[serde(default = "default_add_seeds")]
    add_seeds: u32,
    #[serde(default = "default_points")]
    points: u32,
    #[serde(default)]
    axis: Option<String>,
    #[serde(default)]
    min_step: Option<f64>,
    #[serde(default)]
    max_width: Option<f64>,
}

fn default_add_seeds() -> u32 {
    4
}
fn default_points() -> u32 {
    2
}

/// Checked refinement settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Refine {
    pub rounds: u32,
    pub add_seeds: u32,
    pub points: u32,
    /// Index into the study's (sorted) axes of the midpoint axis.
    pub axis: Option<usize>,
    pub min_step: f64,
    pub max_width: f64,
}

impl RefineSection {
    /// Check against the study's axes; errors name the file and key.
    pub fn check(self, f: &str, axes: &[Axis]) -> Result<Refine> {
        let bad = |k: &str, why: String| anyhow!("{f}: key `refine.{k}`: {why}");
        if self.rounds == 0 || self.rounds > MAX_ROUNDS {
            return Err(bad(
                "rounds",
                format!("must be 1 … {MAX_ROUNDS} (got {})", self.rounds),
            ));
        }
        if self.add_seeds == 0 {
            return Err(bad("add_seeds", "must be ≥ 1".into()));
        }
        if self.points == 0 && self.axis.is_none() {
            return Err(bad(
                "points",
                "0 points and no midpoint axis: the rounds would add nothing".into(),
            ));
        }
        let min_step = self.min_step.unwrap_or(0.01);
        if !(min_step.is_finite() && min_step > 0.0) {
            return Err(bad(
                "min_step",
                format!("must be positive (got {min_step})"),
            ));
        }
        let max_width = self.max_width.unwrap_or(0.0);
        if !(0.0..1.0).contains(&max_width) {
            return Err(bad(
                "max_width",
                format!("must be in [0, 1) (got {max_width})"),
            ));
        }
        let axis = match &self.axis {
            None => None,
            Some(name) => {
                let i = axes.iter().position(|a| &a.name == name).ok_or_else(|| {
                    bad(
                        "axis",
                        format!(
                            "`{name}` is not an axis of the study (axes: {})",
                            axes.iter()
                                .map(|a| a.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
                if axes[i].values.iter().any(|v| as_f64(v).is_none()) {
                    return Err(bad("axis", format!("axis `{name}` is not numeric")));
                }
                Some(i)
            }
        };
        Ok(Refine {
            rounds: self.rounds,
            add_seeds: self.add_seeds,
            points: self.points,
            axis,
            min_step,
            max_width,
        })
    }
}

/// The study with every refinement round that `records` can decide appended to its trials
/// (a round is decided once every trial before it has a record). Without `[refine]`, the study
/// itself.
pub fn expand(study: &Study, records: &BTreeMap<String, TrialRecord>) -> Result<Study> {
    let mut s = study.clone();
    let Some(r) = study.refine.clone() else {
        return Ok(s);
    };
    for round in 1..=r.rounds {
        if s.trials.iter().any(|t| !records.contains_key(&t.key)) {
            break;
        }
        let new = plan_round(&s, &r, records, round)?;
        if new.is_empty() {
            break;
        }
        s.trials.extend(new);
    }
    Ok(s)
}

/// Per point (in order of first appearance): its axis values, the trials' largest seed, and
/// (jammed, completed) counts.
struct PointTally {
    values: Vec<Value>,
    max_seed: u64,
    jammed: u64,
    completed: u64,
}

fn tally(s: &Study, records: &BTreeMap<String, TrialRecord>) -> Vec<PointTally> {
    let mut order: Vec<Vec<String>> = Vec::new();
    let mut by: BTreeMap<Vec<String>, PointTally> = BTreeMap::new();
    for t in &s.trials {
        let e = by.entry(t.point.clone()).or_insert_with(|| {
            order.push(t.point.clone());
            PointTally {
                values: t.values.clone(),
                max_seed: 0,
                jammed: 0,
                completed: 0,
            }
        });
        e.max_seed = e.max_seed.max(t.seed);
        if let Some(rec) = records.get(&t.key) {
            if rec.value("status") == Some("completed") {
                e.completed += 1;
                if rec.jammed() {
                    e.jammed += 1;
                }
            }
        }
    }
    order
        .into_iter()
        .map(|p| by.remove(&p).expect("tallied"))
        .collect()
}

/// The trials round `round` adds (empty: nothing to refine).
fn plan_round(
    s: &Study,
    r: &Refine,
    records: &BTreeMap<String, TrialRecord>,
    round: u32,
) -> Result<Vec<Trial>> {
    let f = s.file.display().to_string();
    let points = tally(s, records);
    let mut new: Vec<Trial> = Vec::new();
    let add = |vals: &[Value], seed: u64, new: &mut Vec<Trial>| -> Result<()> {
        let index = s.trials.len() + new.len();
        new.push(build_trial(
            s.kind, &f, &s.name, &s.axes, &s.tree, vals, seed, index, round,
        )?);
        Ok(())
    };
    // 1. more seeds at the widest intervals
    let mut widths: Vec<(f64, usize)> = points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let w = wilson_interval(p.jammed, p.completed, Z95).map_or(1.0, |q| q.hi - q.lo);
            (w > r.max_width).then_some((w, i))
        })
        .collect();
    widths.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(_, i) in widths.iter().take(r.points as usize) {
        let p = &points[i];
        for k in 1..=r.add_seeds as u64 {
            add(&p.values, p.max_seed + k, &mut new)?;
        }
    }
    // 2. midpoints of the biggest P_jam step along the axis, per group
    if let Some(ax) = r.axis {
        let mut groups: BTreeMap<Vec<String>, Vec<usize>> = BTreeMap::new();
        let mut group_order: Vec<Vec<String>> = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let g: Vec<String> = p
                .values
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != ax)
                .map(|(_, v)| format_value(v))
                .collect();
            if !groups.contains_key(&g) {
                group_order.push(g.clone());
            }
            groups.entry(g).or_default().push(i);
        }
        for g in group_order {
            let mut members: Vec<(f64, usize)> = groups[&g]
                .iter()
                .filter(|&&i| points[i].completed > 0)
                .filter_map(|&i| as_f64(&points[i].values[ax]).map(|x| (x, i)))
                .collect();
            members.sort_by(|a, b| a.0.total_cmp(&b.0));
            let p_of = |i: usize| points[i].jammed as f64 / points[i].completed as f64;
            let mut best: Option<(f64, usize)> = None;
            for w in 0..members.len().saturating_sub(1) {
                let (xa, ia) = members[w];
                let (xb, ib) = members[w + 1];
                let jump = (p_of(ib) - p_of(ia)).abs();
                if jump > 0.0
                    && (xb - xa) / 2.0 >= r.min_step * (1.0 - 1e-9)
                    && best.is_none_or(|(bj, _)| jump > bj)
                {
                    best = Some((jump, w));
                }
            }
            if let Some((_, w)) = best {
                let (xa, ia) = members[w];
                let (xb, _) = members[w + 1];
                let mid = round12((xa + xb) / 2.0);
                let mut vals = points[ia].values.clone();
                vals[ax] = Value::Float(mid);
                for &seed in &s.seeds {
                    add(&vals, seed, &mut new)?;
                }
            }
        }
    }
    Ok(new)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::study::Shard;

    fn study(refine: &str) -> Result<Study> {
        let tag = format!("{:?}", std::thread::current().id())
            .replace(|c: char| !c.is_ascii_alphanumeric(), "");
        let d =
            std::env::temp_dir().join(format!("jamflow-refine-test-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("base.toml"), crate::sweep::SMOKE_BASE).unwrap();
        let text = format!(
            "[study]\nname = \"r\"\nbase = \"base.toml\"\nseeds = 2\n[axes]\nphi0 = [0.1, 0.3, 0.5]\nr_ratio = [2.0, 2.4]\n{refine}"
        );
        Study::parse(&text, &d.join("study.toml"))
    }

    /// A finished record of `t` with the given outcome.
    fn record(t: &Trial, jammed: bool) -> TrialRecord {
        TrialRecord {
            format: 1,
            study: "r".into(),
            key: t.key.clone(),
            stem: t.stem.clone(),
            seed: t.seed,
            point: t.point.clone(),
            case_hash: t.case_hash.clone(),
            jamflow_version: "test".into(),
            columns: vec!["status".into(), "stop_reason".into(), "jammed".into()],
            values: vec!["completed".into(), "x".into(), jammed.to_string()],
            wall_clock_s: 0.0,
        }
    }

    /// Jammed outcomes by φ0: 0.1 → none, 0.3 → seed 1 only, 0.5 → all (both R alike).
    fn outcome(t: &Trial) -> bool {
        match t.point[0].as_str() {
            "0.1" => false,
            "0.3" => t.seed == 1,
            _ => true,
        }
    }

    fn records_of<'a>(ts: impl Iterator<Item = &'a Trial>) -> BTreeMap<String, TrialRecord> {
        ts.map(|t| (t.key.clone(), record(t, outcome(t)))).collect()
    }

    #[test]
    fn refine_round_adds_seeds_at_the_widest_wilson_intervals_and_the_midpoint_of_the_biggest_step()
    {
        let s =
            study("[refine]\nrounds = 2\nadd_seeds = 2\npoints = 1\naxis = \"phi0\"\n").unwrap();
        assert_eq!(s.trials.len(), 12);
        // nothing finished: no round can be decided
        assert_eq!(expand(&s, &BTreeMap::new()).unwrap().trials.len(), 12);
        // one trial missing: still undecided
        let mut part = records_of(s.trials.iter());
        part.remove(&s.trials[5].key);
        assert_eq!(expand(&s, &part).unwrap().trials.len(), 12);
        // all finished: round 1 = 2 seeds at the widest interval + one midpoint per R group
        let x = expand(&s, &records_of(s.trials.iter())).unwrap();
        let added: Vec<&str> = x.trials[12..].iter().map(|t| t.key.as_str()).collect();
        // widest 95 % Wilson interval: 1/2 at phi0 = 0.3 (width 0.906 vs 0.658 for 0/2, 2/2);
        // of the two R with that width the earlier point in study order (R = 2) wins; its seeds
        // continue after 2. Midpoints: |ΔP| = 0.5 on both sides of 0.3 → the lower pair, 0.2.
        assert_eq!(
            added,
            [
                "phi0=0.3;r_ratio=2;seed=3",
                "phi0=0.3;r_ratio=2;seed=4",
                "phi0=0.2;r_ratio=2;seed=1",
                "phi0=0.2;r_ratio=2;seed=2",
                "phi0=0.2;r_ratio=2.4;seed=1",
                "phi0=0.2;r_ratio=2.4;seed=2",
            ]
        );
        assert!(x.trials[12..].iter().all(|t| t.round == 1));
        assert!(x.trials.iter().enumerate().all(|(i, t)| t.index == i));
        // the added trials are real cases of the study: phi0 0.2, seed 3
        let tc = x.trials[12].case().unwrap();
        assert_eq!(tc.trial.seed, Some(3));
        assert_eq!(x.trials[14].case().unwrap().trial.phi0, 0.2);
        // round 2 only once round 1 is finished, deterministically
        let again = expand(&s, &records_of(s.trials.iter())).unwrap();
        assert_eq!(
            again.trials.iter().map(|t| &t.key).collect::<Vec<_>>(),
            x.trials.iter().map(|t| &t.key).collect::<Vec<_>>()
        );
        let y = expand(&s, &records_of(x.trials.iter())).unwrap();
        assert!(y.trials.len() > x.trials.len());
        assert!(y.trials[x.trials.len()..].iter().all(|t| t.round == 2));
        let keys: std::collections::BTreeSet<&String> = y.trials.iter().map(|t| &t.key).collect();
        assert_eq!(keys.len(), y.trials.len(), "no trial added twice");
    }

    #[test]
    fn refine_shards_hold_only_the_studys_own_trials() {
        let s = study("[refine]\nrounds = 1\n").unwrap();
        let x = expand(&s, &records_of(s.trials.iter())).unwrap();
        assert!(x.trials.len() > s.trials.len());
        let all: usize = (1..=3)
            .map(|k| x.selected(Some(Shard { k, n: 3 })).len())
            .sum();
        assert_eq!(all, s.trials.len());
        assert_eq!(x.selected(None).len(), x.trials.len());
    }

    #[test]
    fn refine_narrow_intervals_get_no_more_seeds_and_without_a_step_no_midpoint() {
        // every point 0/2 or 2/2: widths 0.658; max_width 0.7 → no seeds; midpoints still
        let s = study("[refine]\nrounds = 1\nmax_width = 0.7\naxis = \"phi0\"\nmin_step = 0.15\n")
            .unwrap();
        let recs: BTreeMap<String, TrialRecord> = s
            .trials
            .iter()
            .map(|t| (t.key.clone(), record(t, t.point[0] != "0.1")))
            .collect();
        let x = expand(&s, &recs).unwrap();
        // the step 0.1 → 0.3 has halves of 0.1 < min_step 0.15: no midpoint, nothing added
        assert_eq!(x.trials.len(), s.trials.len());
        let s2 = study("[refine]\nrounds = 1\nmax_width = 0.7\naxis = \"phi0\"\n").unwrap();
        let x2 = expand(&s2, &recs).unwrap();
        let added: Vec<&str> = x2.trials[12..].iter().map(|t| t.key.as_str()).collect();
        assert_eq!(
            added,
            [
                "phi0=0.2;r_ratio=2;seed=1",
                "phi0=0.2;r_ratio=2;seed=2",
                "phi0=0.2;r_ratio=2.4;seed=1",
                "phi0=0.2;r_ratio=2.4;seed=2",
            ]
        );
    }

    #[test]
    fn refine_bad_keys_name_the_file_and_key() {
        for (t, key) in [
            ("[refine]\nrounds = 0\n", "refine.rounds"),
            ("[refine]\nrounds = 1\nadd_seeds = 0\n", "refine.add_seeds"),
            ("[refine]\nrounds = 1\naxis = \"d\"\n", "refine.axis"),
            ("[refine]\nrounds = 1\nmin_step = -1.0\n", "refine.min_step"),
            (
                "[refine]\nrounds = 1\nmax_width = 1.5\n",
                "refine.max_width",
            ),
            ("[refine]\nrounds = 1\npoints = 0\n", "refine.points"),
            ("[refine]\nrounds = 1\npionts = 2\n", "pionts"),
        ] {
            let e = format!("{:#}", study(t).unwrap_err());
            assert!(e.contains(key), "{t:?}: {e}");
            assert!(e.contains("study.toml"), "{t:?}: {e}");
        }
    }
}
