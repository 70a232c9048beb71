//! Axis space and automatic axis ranges.
//!
//! A value's *axis-space* coordinate is the value itself on a linear axis and its `log10` on a
//! log axis; padding, clipping and extents are computed there.

use crate::render::Span;
use crate::Figure;

/// Whether `v` can be shown on an axis (finite, and positive on a log axis).
pub(crate) fn ok(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Axis-space coordinate of `v`.
pub(crate) fn t(v: f64, log: bool) -> f64 {
    if log {
        v.log10()
    } else {
        v
    }
}

/// Data value of axis-space coordinate `c`.
pub(crate) fn inv(c: f64, log: bool) -> f64 {
    if log {
        10f64.powf(c)
    } else {
        c
    }
}

/// Tick values for a log axis over `lo..=hi` (`0 < lo < hi`): powers of ten, or where fewer
/// than `min` of those fall inside, 1-2-5 multiples, or else every 1..9 multiple.
pub(crate) fn log_ticks(lo: f64, hi: f64, min: usize) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let (k0, k1) = (lo.log10().floor() as i32 - 1, hi.log10().ceil() as i32 + 1);
    let with = |mults: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mults.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo * (1.0 - 1e-12) && *v <= hi * (1.0 + 1e-12))
            .collect()
    };
    let sets: [&[f64]; 3] = [
        &[1.0],
        &[1.0, 2.0, 5.0],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ];
    let mut last = Vec::new();
    for mults in sets {
        last = with(mults);
        if last.len() >= min {
            break;
        }
    }
    last
}

/// Data extent plus 5 % padding (in axis space); degenerate extents are widened.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let mag = lo.abs().max(hi.abs());
    if span <= 1e-12 * mag.max(f64::MIN_POSITIVE) || span == 0.0 {
        let half = if mag > 0.0 { 0.1 * mag } else { 1.0 };
        (lo - half, hi + half)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The range of one axis from data values (data units, non-drawable ones are skipped).
fn auto_range(values: impl Iterator<Item = f64>, log: bool) -> Span {
    let axis_values = values.filter(|&v| ok(v, log)).map(|v| t(v, log));
    match extent(axis_values) {
        Some((lo, hi)) => {
            // a degenerate log extent is widened by a decade, not by 10 % of log10
            let (a, b) = if log && hi - lo <= 1e-12 {
                (lo - 0.5, hi + 0.5)
            } else {
                padded(lo, hi)
            };
            (inv(a, log), inv(b, log))
        }
        None if log => (1.0, 10.0),
        None => (0.0, 1.0),
    }
}

/// The x and y ranges (in data units) the axes will show: the fixed ranges where given; with a
/// cell map, its edges exactly (the map fills the plot); otherwise the extent of points, error
/// bars, bands and x spans plus 5 % padding.
pub(crate) fn ranges(fig: &Figure) -> Result<(Span, Span), String> {
    let (log_x, log_y) = (fig.log_x, fig.log_y);
    let map_extent = |e: &[f64]| (e[0], e[e.len() - 1]);
    let xr = match (fig.x_range, &fig.map) {
        (Some(r), _) => r,
        (None, Some(m)) if ok(m.x_edges[0], log_x) => map_extent(&m.x_edges),
        _ => {
            let mut xs: Vec<f64> = Vec::new();
            for s in &fig.series {
                for (i, &(x, y)) in s.points.iter().enumerate() {
                    if !ok(y, log_y) {
                        continue;
                    }
                    xs.push(x);
                    if let Some(e) = &s.x_err {
                        xs.extend([e[i].0, e[i].1]);
                    }
                }
            }
            xs.extend(fig.x_spans.iter().flat_map(|s| [s.lo, s.hi]));
            auto_range(xs.into_iter(), log_x)
        }
    };
    let yr = match (fig.y_range, &fig.map) {
        (Some(r), _) => r,
        (None, Some(m)) if ok(m.y_edges[0], log_y) => map_extent(&m.y_edges),
        _ => {
            let in_x = |x: f64| ok(x, log_x) && x >= xr.0 && x <= xr.1;
            let mut ys: Vec<f64> = Vec::new();
            for s in &fig.series {
                for (i, &(x, y)) in s.points.iter().enumerate() {
                    if !in_x(x) {
                        continue;
                    }
                    ys.push(y);
                    for e in [&s.y_err, &s.band].into_iter().flatten() {
                        ys.extend([e[i].0, e[i].1]);
                    }
                }
            }
            auto_range(ys.into_iter(), log_y)
        }
    };
    if !(xr.0.is_finite() && xr.1.is_finite() && yr.0.is_finite() && yr.1.is_finite()) {
        return Err(format!(
            "data give a non-finite axis range x {xr:?}, y {yr:?}"
        ));
    }
    Ok((xr, yr))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CellMap, Series, Style, XSpan};

    #[test]
    fn auto_ranges_pad_and_widen() {
        let fig = Figure {
            series: vec![Series::new(
                "a",
                vec![(0.0, 10.0), (10.0, 20.0)],
                Style::Line,
            )],
            ..Figure::default()
        };
        let (xr, yr) = ranges(&fig).unwrap();
        assert!((xr.0 + 0.5).abs() < 1e-12 && (xr.1 - 10.5).abs() < 1e-12);
        assert!((yr.0 - 9.5).abs() < 1e-12 && (yr.1 - 20.5).abs() < 1e-12);
        let one = Figure {
            series: vec![Series::new("a", vec![(3.0, 0.0)], Style::Points)],
            ..Figure::default()
        };
        let (xr, yr) = ranges(&one).unwrap();
        assert!(xr.0 < 3.0 && xr.1 > 3.0 && yr.0 < 0.0 && yr.1 > 0.0);
        let log = Figure {
            log_y: true,
            series: vec![Series::new(
                "a",
                vec![(0.0, -1.0), (1.0, 1e-3), (2.0, 1e2)],
                Style::Line,
            )],
            ..Figure::default()
        };
        let (_, yr) = ranges(&log).unwrap();
        assert!(yr.0 > 0.0 && yr.0 < 1e-3 && yr.1 > 1e2);
    }

    #[test]
    fn log_ticks_densify_on_short_ranges() {
        assert_eq!(log_ticks(0.5, 2000.0, 3), vec![1.0, 10.0, 100.0, 1000.0]);
        let t = log_ticks(150.0, 3000.0, 3);
        assert_eq!(t.len(), 4, "{t:?}"); // 200, 500, 1000, 2000
        assert!((t[0] - 200.0).abs() < 1e-9 && (t[3] - 2000.0).abs() < 1e-9);
        assert!(
            log_ticks(1.2, 1.9, 3).is_empty(),
            "no multiple of 1..9 inside"
        );
        assert!(log_ticks(0.0, 1.0, 3).is_empty());
    }

    #[test]
    fn log_x_ranges_skip_non_positive_and_maps_fill_the_plot() {
        let fig = Figure {
            log_x: true,
            series: vec![Series::new(
                "a",
                vec![(-1.0, 1.0), (0.1, 2.0), (100.0, 3.0)],
                Style::Points,
            )],
            ..Figure::default()
        };
        let (xr, _) = ranges(&fig).unwrap();
        assert!(xr.0 > 0.0 && xr.0 < 0.1 && xr.1 > 100.0, "{xr:?}");
        let with_x_err = Figure {
            series: vec![
                Series::new("a", vec![(1.0, 1.0)], Style::Points).with_x_err(vec![(0.0, 4.0)])
            ],
            x_spans: vec![XSpan {
                lo: 6.0,
                hi: 7.0,
                ..XSpan::default()
            }],
            ..Figure::default()
        };
        let (xr, _) = ranges(&with_x_err).unwrap();
        assert!(xr.0 < 0.0 && xr.1 > 7.0, "{xr:?}");
        let map = Figure {
            map: Some(CellMap::from_centres(
                &[0.1, 0.2],
                &[2.0, 3.0],
                vec![0.0; 4],
                "P",
            )),
            ..Figure::default()
        };
        let (xr, yr) = ranges(&map).unwrap();
        assert!((xr.0 - 0.05).abs() < 1e-12 && (xr.1 - 0.25).abs() < 1e-12);
        assert_eq!(yr, (1.5, 3.5));
    }
}
