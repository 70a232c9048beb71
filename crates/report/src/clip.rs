//! Line clipping in axis space (Liang–Barsky).
//!
//! plotters does not clip elements to the plotting area, it clamps each point onto its edge (a
//! line leaving through the top would run along the top edge), so lines are clipped here first,
//! in the axis' own space (`log10` of the value on a log axis).

/// Axis-space rectangle `(x0, x1, t0, t1)`.
pub(crate) type Rect = (f64, f64, f64, f64);

/// Liang–Barsky clipping of segment `a`-`b` to `r`.
pub(crate) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    r: Rect,
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.0),
        (dx, r.1 - a.0),
        (-dy, a.1 - r.2),
        (dy, r.3 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// The polyline through `pts` (axis space, `None` = break), clipped to `r`, as connected runs.
pub(crate) fn clipped_runs(pts: &[Option<(f64, f64)>], r: Rect) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in pts.windows(2) {
        let (Some(a), Some(b)) = (w[0], w[1]) else {
            open = false;
            continue;
        };
        match clip_segment(a, b, r) {
            Some((ca, cb)) => {
                let joined = open && runs.last().and_then(|run| run.last()) == Some(&ca);
                if joined {
                    runs.last_mut().expect("open run").push(cb);
                } else {
                    runs.push(vec![ca, cb]);
                }
                // the run continues only if the segment was not cut at its end
                open = cb == b;
            }
            None => open = false,
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: Rect = (0.0, 1.0, 0.0, 1.0);

    #[test]
    fn clip_inside_outside_crossing() {
        assert_eq!(
            clip_segment((0.2, 0.2), (0.8, 0.8), R),
            Some(((0.2, 0.2), (0.8, 0.8)))
        );
        assert_eq!(clip_segment((2.0, 2.0), (3.0, 3.0), R), None);
        let (a, b) = clip_segment((-1.0, 0.5), (2.0, 0.5), R).unwrap();
        assert_eq!((a, b), ((0.0, 0.5), (1.0, 0.5)));
        let (a, b) = clip_segment((0.5, 0.5), (0.5, 3.0), R).unwrap();
        assert_eq!((a, b), ((0.5, 0.5), (0.5, 1.0)));
    }

    #[test]
    fn runs_break_at_gaps_and_exits() {
        let p = |x, y| Some((x, y));
        let pts = [
            p(0.1, 0.1),
            p(0.2, 0.2),
            None,
            p(0.3, 0.3),
            p(0.4, 0.4),
            p(0.5, 5.0),
            p(0.6, 0.6),
        ];
        let runs = clipped_runs(&pts, R);
        assert_eq!(runs.len(), 3, "{runs:?}");
        assert_eq!(runs[0], vec![(0.1, 0.1), (0.2, 0.2)]);
        assert_eq!(runs[1].len(), 3); // 0.3 -> 0.4 -> exit at the top
        assert_eq!(runs[2].len(), 2); // re-entry -> 0.6
    }
}
