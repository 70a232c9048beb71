//! Ready-made figures for the orifice experiment (Sun et al. 2019 trials).
//!
//! Each builder only arranges data and labels; adjust the returned [`Figure`] (title, ranges,
//! extra series) before [`write_png`](crate::write_png) if needed. Units are those named in the
//! axis labels: lengths in mm, pressures in Pa, time as the dimensionless t*.

use crate::format::fmt_sig;
use crate::{Figure, Series, Style};

/// Discharged particle count against dimensionless time: `(t*, N)` pairs, drawn as a line.
pub fn discharge_figure(t_star_and_n: &[(f64, f64)]) -> Figure {
    Figure::new(
        "Discharge through the orifice",
        "t*",
        "discharged particles N",
    )
    .with_series(Series::new("N(t*)", t_star_and_n.to_vec(), Style::Line))
}

/// Pressure drop across the orifice against dimensionless time: `(t*, ΔP [Pa])`, a line.
pub fn pressure_drop_figure(t_star_and_dp: &[(f64, f64)]) -> Figure {
    Figure::new("Pressure drop across the orifice", "t*", "ΔP (Pa)").with_series(Series::new(
        "ΔP(t*)",
        t_star_and_dp.to_vec(),
        Style::Line,
    ))
}

/// Pressure profile along the flow direction: `(x [mm], p [Pa])`, line and points.
pub fn pressure_profile_figure(x_mm_and_p: &[(f64, f64)]) -> Figure {
    Figure::new("Pressure profile p(x)", "x (mm)", "p (Pa)").with_series(Series::new(
        "p(x)",
        x_mm_and_p.to_vec(),
        Style::LineAndPoints,
    ))
}

/// Samples used to draw the fitted parabola.
const FIT_SAMPLES: usize = 101;

/// Arch particles in the mid slab, `(y, x)` pairs in mm (y across the orifice on the horizontal
/// axis, x along the flow on the vertical axis), with the fitted parabola `x = A y² + B y + C`
/// (`fit = Some((A, B, C))`, same units as the points) drawn as a line over the y extent of the
/// points. With a fit the figure has two series and therefore a legend.
pub fn arch_figure(points: &[(f64, f64)], fit: Option<(f64, f64, f64)>) -> Figure {
    let mut fig = Figure::new("Arch in the mid slab", "y (mm)", "x (mm)").with_series(Series::new(
        "arch particles",
        points.to_vec(),
        Style::Points,
    ));
    if let Some((a, b, c)) = fit {
        let ys = points.iter().map(|p| p.0).filter(|y| y.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        let curve = if lo <= hi {
            (0..FIT_SAMPLES)
                .map(|i| {
                    let y = lo + (hi - lo) * i as f64 / (FIT_SAMPLES - 1) as f64;
                    (y, a * y * y + b * y + c)
                })
                .collect()
        } else {
            Vec::new()
        };
        let label = format!("fit x = {} y² {} y {}", fmt_sig(a, 3), signed(b), signed(c));
        fig.series.push(Series::new(label, curve, Style::Line));
    }
    fig
}

/// `+ 1.23` / `− 1.23` for a term in the legend formula.
fn signed(v: f64) -> String {
    if v < 0.0 {
        format!("− {}", fmt_sig(-v, 3))
    } else {
        format!("+ {}", fmt_sig(v, 3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arch_fit_follows_parabola_over_point_extent() {
        let pts = [(-2.0, 4.0), (0.0, 0.5), (2.0, 4.2)];
        let fig = arch_figure(&pts, Some((1.0, 0.0, 0.5)));
        assert_eq!(fig.series.len(), 2);
        let fit = &fig.series[1];
        assert_eq!(fit.points.len(), FIT_SAMPLES);
        assert_eq!(fit.points[0], (-2.0, 4.5));
        assert_eq!(fit.points[FIT_SAMPLES - 1], (2.0, 4.5));
        assert_eq!(fit.label, "fit x = 1 y² + 0 y + 0.5");
        assert_eq!(arch_figure(&pts, None).series.len(), 1);
        assert!(arch_figure(&[], Some((1.0, -2.0, 3.0))).series[1]
            .points
            .is_empty());
    }

    #[test]
    fn builders_label_axes() {
        let d = discharge_figure(&[(0.0, 0.0), (1.0, 5.0)]);
        assert_eq!((d.x_label.as_str(), d.series.len()), ("t*", 1));
        assert!(pressure_drop_figure(&[]).y_label.contains("ΔP"));
        assert_eq!(pressure_profile_figure(&[]).x_label, "x (mm)");
    }
}
