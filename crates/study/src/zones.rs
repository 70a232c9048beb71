//! Zone boundaries of P_jam read from the data (SPEC §4 "φ_threshold and φ_critical per R";
//! V26), and the silo's bracket of the critical ratio (V36).
//!
//! # Definitions (on the tested points only, sorted by x)
//! * **φ_threshold** = the largest tested x such that every tested point at or below it has
//!   P_jam = 0 (no jam). None when the first point already jams (the threshold lies below the
//!   tested range). Bracket: [φ_threshold, the next tested x above it] — the true threshold (the
//!   x where jams start) lies in between; the upper end is None when every point has P = 0.
//! * **φ_critical** = the smallest tested x such that every tested point at or above it has
//!   P_jam = 1 (every seed jams). None when the last point has P < 1. Bracket: [the tested x
//!   below it, φ_critical]; the lower end is None when every point has P = 1.
//! * A boundary is **decided** when its value and both bracket ends exist, i.e. the data show
//!   both sides of it.
//!
//! The same two searches with the roles of 0 and 1 exchanged give the silo bracket: the largest
//! tested R where every seed jams (every point at or below it has P = 1) and the smallest where
//! none jams (every point at or above it has P = 0).
//!
//! Points with n = 0 are ignored. The resolution is the spacing of the tested x; with 10 seeds
//! a point with P = 0 still allows a true P_jam up to 0.31 (Wilson 95 % upper bound).

use serde::{Deserialize, Serialize};

/// One tested point: k of n trials "succeeded" (jammed) at x.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinomialPoint {
    pub x: f64,
    pub k: u64,
    pub n: u64,
}

/// A boundary read from the data, with its bracket (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// The tested x named by the definition; None when the definition has no tested x.
    pub value: Option<f64>,
    /// The bracket that contains the true boundary; an end is None when it lies outside the
    /// tested range.
    pub bracket_lo: Option<f64>,
    pub bracket_hi: Option<f64>,
    /// Value and both bracket ends exist.
    pub decided: bool,
    /// Why it is not decided (empty when decided).
    pub reason: String,
}

impl Boundary {
    /// No tested point with trials: nothing to bracket.
    fn untested() -> Self {
        Boundary {
            value: None,
            bracket_lo: None,
            bracket_hi: None,
            decided: false,
            reason: "no tested point with trials".into(),
        }
    }
}

fn sorted(points: &[BinomialPoint]) -> Vec<BinomialPoint> {
    let mut v: Vec<BinomialPoint> = points.iter().copied().filter(|p| p.n > 0).collect();
    v.sort_by(|a, b| a.x.total_cmp(&b.x));
    v
}

/// Largest tested x such that every point at or below it satisfies `pred`; bracket
/// [x, next x]. `what` names the property for the reasons ("P_jam = 0").
pub fn lower_run(
    points: &[BinomialPoint],
    pred: impl Fn(&BinomialPoint) -> bool,
    what: &str,
) -> Boundary {
    let v = sorted(points);
    if v.is_empty() {
        return Boundary::untested();
    }
    let run = v.iter().take_while(|p| pred(p)).count();
    if run == 0 {
        return Boundary {
            value: None,
            bracket_lo: None,
            bracket_hi: Some(v[0].x),
            decided: false,
            reason: format!(
                "the first tested point x = {} does not have {what}: the boundary is below the tested range",
                v[0].x
            ),
        };
    }
    let value = v[run - 1].x;
    let hi = v.get(run).map(|p| p.x);
    Boundary {
        value: Some(value),
        bracket_lo: Some(value),
        bracket_hi: hi,
        decided: hi.is_some(),
        reason: if hi.is_some() {
            String::new()
        } else {
            format!("every tested point has {what}: the boundary is at or above the largest tested x = {value}")
        },
    }
}

/// Smallest tested x such that every point at or above it satisfies `pred`; bracket
/// [previous x, x].
pub fn upper_run(
    points: &[BinomialPoint],
    pred: impl Fn(&BinomialPoint) -> bool,
    what: &str,
) -> Boundary {
    let v = sorted(points);
    if v.is_empty() {
        return Boundary::untested();
    }
    let run = v.iter().rev().take_while(|p| pred(p)).count();
    let n = v.len();
    if run == 0 {
        return Boundary {
            value: None,
            bracket_lo: Some(v[n - 1].x),
            bracket_hi: None,
            decided: false,
            reason: format!(
                "the last tested point x = {} does not have {what}: the boundary is above the tested range",
                v[n - 1].x
            ),
        };
    }
    let value = v[n - run].x;
    let lo = (run < n).then(|| v[n - run - 1].x);
    Boundary {
        value: Some(value),
        bracket_lo: lo,
        bracket_hi: Some(value),
        decided: lo.is_some(),
        reason: if lo.is_some() {
            String::new()
        } else {
            format!("every tested point has {what}: the boundary is at or below the smallest tested x = {value}")
        },
    }
}

/// φ_threshold and φ_critical of P_jam(x) (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Zones {
    pub threshold: Boundary,
    pub critical: Boundary,
}

/// φ_threshold (largest x with P = 0 at and below) and φ_critical (smallest x with P = 1 at and
/// above) of the points.
pub fn zone_boundaries(points: &[BinomialPoint]) -> Zones {
    Zones {
        threshold: lower_run(points, |p| p.k == 0, "P_jam = 0"),
        critical: upper_run(points, |p| p.k == p.n, "P_jam = 1"),
    }
}

/// The silo bracket of the critical ratio: (largest R with every seed jamming at and below it,
/// smallest R with no seed jamming at and above it).
pub fn jam_bracket_decreasing(points: &[BinomialPoint]) -> (Boundary, Boundary) {
    (
        lower_run(points, |p| p.k == p.n, "P_jam = 1"),
        upper_run(points, |p| p.k == 0, "P_jam = 0"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[(f64, u64, u64)]) -> Vec<BinomialPoint> {
        v.iter()
            .map(|&(x, k, n)| BinomialPoint { x, k, n })
            .collect()
    }

    #[test]
    fn zones_are_read_from_the_data_with_brackets() {
        // P = 0, 0, 0.3, 1, 1 at x = 0.1 … 0.5 (given unsorted): threshold 0.2 in [0.2, 0.3],
        // critical 0.4 in [0.3, 0.4].
        let z = zone_boundaries(&pts(&[
            (0.3, 3, 10),
            (0.1, 0, 10),
            (0.5, 10, 10),
            (0.2, 0, 10),
            (0.4, 10, 10),
        ]));
        assert_eq!(z.threshold.value, Some(0.2));
        assert_eq!(
            (z.threshold.bracket_lo, z.threshold.bracket_hi),
            (Some(0.2), Some(0.3))
        );
        assert!(z.threshold.decided);
        assert_eq!(z.critical.value, Some(0.4));
        assert_eq!(
            (z.critical.bracket_lo, z.critical.bracket_hi),
            (Some(0.3), Some(0.4))
        );
        assert!(z.critical.decided);
    }

    #[test]
    fn zones_say_when_the_boundary_is_outside_the_tested_range() {
        // never jams: threshold at the top, open above; critical does not exist
        let z = zone_boundaries(&pts(&[(0.1, 0, 6), (0.6, 0, 6)]));
        assert_eq!(z.threshold.value, Some(0.6));
        assert!(!z.threshold.decided && z.threshold.bracket_hi.is_none());
        assert!(z.critical.value.is_none() && !z.critical.decided);
        assert!(z.critical.reason.contains("above the tested range"));
        // the first point already jams, the last point always jams
        let z = zone_boundaries(&pts(&[(0.1, 1, 6), (0.6, 6, 6)]));
        assert!(z.threshold.value.is_none());
        assert!(z.threshold.reason.contains("below the tested range"));
        assert_eq!(z.critical.value, Some(0.6));
        assert!(z.critical.decided);
        // points without trials are ignored
        let z = zone_boundaries(&pts(&[(0.05, 3, 0), (0.1, 0, 6), (0.2, 6, 6)]));
        assert_eq!(z.threshold.value, Some(0.1));
    }

    #[test]
    fn silo_bracket_of_the_critical_ratio() {
        // every seed jams at R = 3, 4.5; some at 4.8; none at 5.2, 6
        let (all, none) = jam_bracket_decreasing(&pts(&[
            (3.0, 5, 5),
            (4.5, 5, 5),
            (4.8, 2, 5),
            (5.2, 0, 5),
            (6.0, 0, 5),
        ]));
        assert_eq!(all.value, Some(4.5));
        assert_eq!(none.value, Some(5.2));
        assert!(all.decided && none.decided);
    }
}
