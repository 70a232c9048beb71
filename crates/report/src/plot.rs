//! The plot itself: grid and axes, tick labels, cell map, x spans, bands, error bars, lines and
//! markers, then the legend and the colour bar (drawing order = stacking order).

use plotters::coord::ranged1d::{AsRangedCoord, BoldPoints, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::axes::{inv, log_ticks, ok, t};
use crate::clip::{clipped_runs, Rect};
use crate::colormap;
use crate::format::{linear_tick_formatter, log_tick, typographic_minus};
use crate::render::{palette_rgb, Prepared, TEXT};
use crate::text::{Align, Label};
use crate::{Series, Style};

/// Pixel box of the plotting area.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlotBox {
    pub left: i32,
    pub right: i32,
    pub top: i32,
    pub bottom: i32,
}

/// RGB of series `i`.
pub(crate) fn series_color(i: usize, s: &Series) -> RGBColor {
    let [r, g, b] = s.color.unwrap_or_else(|| palette_rgb(i));
    RGBColor(r, g, b)
}

/// A horizontal label anchored at `(x, y)`.
pub(crate) fn label(text: String, x: i32, y: i32, size: f32, along: Align, across: Align) -> Label {
    Label {
        text,
        x,
        y,
        size,
        along,
        across,
        vertical: false,
        color: TEXT,
    }
}

/// Draw the plot of `p` in `area` with axis specs `x_spec` and `y_spec`; text goes to `labels`.
pub(crate) fn draw_plot<DB, XS, YS>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    p: &Prepared<'_>,
    x_spec: XS,
    y_spec: YS,
    labels: &mut Vec<Label>,
) -> Result<(), String>
where
    DB: DrawingBackend,
    XS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: ValueFormatter<f64>,
    YS: AsRangedCoord<Value = f64>,
    YS::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (fig, lay, xr, yr) = (p.fig, &p.lay, p.xr, p.yr);
    let (log_x, log_y) = (fig.log_x, fig.log_y);
    let right_margin = lay.margin + if fig.map.is_some() { lay.bar_area } else { 0 };
    let mut chart = ChartBuilder::on(area)
        .margin(lay.margin)
        .margin_top(lay.margin / 3)
        .margin_right(right_margin)
        .x_label_area_size(lay.x_area)
        .y_label_area_size(lay.y_area)
        .build_cartesian_2d::<XS, YS>(x_spec, y_spec)
        .map_err(err)?;

    // Grid, axes and tick marks only. plotters is built without a font feature, and its
    // fallback font panics when asked to draw, so its tick labels are made empty and fully
    // transparent (the backends skip transparent text before touching the font); the numbers
    // are drawn as labels below.
    let no_text = |_: &f64| String::new();
    let invisible = TextStyle::from(("sans-serif", 1).into_font()).color(&TRANSPARENT);
    chart
        .configure_mesh()
        .x_labels(lay.x_ticks)
        .y_labels(lay.y_ticks)
        .x_label_formatter(&no_text)
        .y_label_formatter(&no_text)
        .label_style(invisible)
        .set_all_tick_mark_size(lay.tick_len)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .axis_style(BLACK.mix(0.8))
        .draw()
        .map_err(err)?;

    let (px, py) = chart.plotting_area().get_pixel_range();
    let bx = PlotBox {
        left: px.start,
        right: px.end,
        top: py.start,
        bottom: py.end,
    };
    let gap = lay.px(4.0);
    let tick_font = lay.tick_font;
    // plotters puts log-axis ticks at powers of ten only: on a range shorter than a few
    // decades that leaves one tick or none, so denser round values are added (with grid line
    // and tick mark drawn here)
    let x_keys = chart
        .as_coord_spec()
        .x_spec()
        .key_points(BoldPoints(lay.x_ticks));
    let y_keys = chart
        .as_coord_spec()
        .y_spec()
        .key_points(BoldPoints(lay.y_ticks));
    let extra = |keys: &[f64], log: bool, (lo, hi): (f64, f64)| -> Vec<f64> {
        if !log || keys.len() >= 3 {
            return Vec::new();
        }
        log_ticks(lo, hi, 3)
            .into_iter()
            .filter(|v| !keys.iter().any(|k| (k - v).abs() <= 1e-9 * v.abs()))
            .collect()
    };
    let (x_extra, y_extra) = (extra(&x_keys, log_x, xr), extra(&y_keys, log_y, yr));
    let grid = BLACK.mix(0.12);
    let mark = BLACK.mix(0.8);
    let tl = lay.tick_len as i32;
    for &v in &x_extra {
        let (x, _) = chart.backend_coord(&(v, yr.0));
        root.draw(&PathElement::new(vec![(x, py.start), (x, py.end)], grid))
            .map_err(err)?;
        root.draw(&PathElement::new(vec![(x, py.end), (x, py.end + tl)], mark))
            .map_err(err)?;
    }
    for &v in &y_extra {
        let (_, y) = chart.backend_coord(&(xr.0, v));
        root.draw(&PathElement::new(vec![(px.start, y), (px.end, y)], grid))
            .map_err(err)?;
        root.draw(&PathElement::new(
            vec![(px.start - tl, y), (px.start, y)],
            mark,
        ))
        .map_err(err)?;
    }
    let x_fmt = linear_tick_formatter(xr.0, xr.1);
    for v in x_keys.into_iter().chain(x_extra) {
        let (x, _) = chart.backend_coord(&(v, yr.0));
        let s = if log_x { log_tick(&v) } else { x_fmt(&v) };
        let y = bx.bottom + lay.tick_len as i32 + gap;
        labels.push(label(
            typographic_minus(&s),
            x,
            y,
            tick_font,
            Align::Center,
            Align::Start,
        ));
    }
    let y_fmt = linear_tick_formatter(yr.0, yr.1);
    for v in y_keys.into_iter().chain(y_extra) {
        let (_, y) = chart.backend_coord(&(xr.0, v));
        let s = if log_y { log_tick(&v) } else { y_fmt(&v) };
        let x = bx.left - lay.tick_len as i32 - gap;
        labels.push(label(
            typographic_minus(&s),
            x,
            y,
            tick_font,
            Align::End,
            Align::Center,
        ));
    }
    labels.push(label(
        fig.x_label.clone(),
        (bx.left + bx.right) / 2,
        bx.bottom + lay.x_area as i32 - gap,
        lay.desc_font,
        Align::Center,
        Align::End,
    ));
    labels.push(Label {
        vertical: true,
        ..label(
            fig.y_label.clone(),
            bx.left - lay.y_area as i32 + gap / 2,
            (bx.top + bx.bottom) / 2,
            lay.desc_font,
            Align::Center,
            Align::Start,
        )
    });

    let rect: Rect = (
        t(xr.0, log_x),
        t(xr.1, log_x),
        t(yr.0, log_y),
        t(yr.1, log_y),
    );
    let in_rect = |q: (f64, f64)| q.0 >= rect.0 && q.0 <= rect.1 && q.1 >= rect.2 && q.1 <= rect.3;
    // axis space -> data units
    let back = |q: (f64, f64)| (inv(q.0, log_x), inv(q.1, log_y));
    // pixel positions of everything drawn, for placing the legend
    let mut ink: Vec<(i32, i32)> = Vec::new();

    if let Some(map) = &fig.map {
        let range = map_range(map);
        let (nx, ny) = map.dims();
        let cells = (0..ny).flat_map(|j| (0..nx).map(move |i| (i, j)));
        let mut rects = Vec::with_capacity(nx * ny);
        for (i, j) in cells {
            let (x0, x1) = (map.x_edges[i].max(xr.0), map.x_edges[i + 1].min(xr.1));
            let (y0, y1) = (map.y_edges[j].max(yr.0), map.y_edges[j + 1].min(yr.1));
            if x0 >= x1 || y0 >= y1 || !ok(x0, log_x) || !ok(y0, log_y) {
                continue;
            }
            let [r, g, b] = colormap::scale_color(map.values[j * nx + i], range);
            rects.push(Rectangle::new(
                [(x0, y0), (x1, y1)],
                RGBColor(r, g, b).filled(),
            ));
        }
        chart.draw_series(rects).map_err(err)?;
        root.draw(&Rectangle::new(
            [(bx.left, bx.top), (bx.right, bx.bottom)],
            BLACK.mix(0.8).stroke_width(1),
        ))
        .map_err(err)?;
    }

    for span in &fig.x_spans {
        let [r, g, b] = span.color;
        let color = RGBColor(r, g, b);
        let (lo, hi) = (span.lo.max(xr.0), span.hi.min(xr.1));
        if lo > hi || !ok(lo, log_x) {
            continue;
        }
        if span.lo == span.hi {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(lo, yr.0), (lo, yr.1)],
                    color.stroke_width(lay.line_w),
                )))
                .map_err(err)?;
        } else {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, yr.0), (hi, yr.1)],
                    color.mix(0.22).filled(),
                )))
                .map_err(err)?;
        }
    }

    for (i, s) in fig.series.iter().enumerate() {
        let Some(band) = &s.band else { continue };
        let color = series_color(i, s);
        for run in band_runs(s, band, rect, log_x, log_y) {
            let poly: Vec<(f64, f64)> = run.into_iter().map(back).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
                .map_err(err)?;
        }
    }

    for (i, s) in fig.series.iter().enumerate() {
        let color = series_color(i, s);
        let line = color.stroke_width(lay.line_w);
        let bar_style = color.mix(0.8).stroke_width(lay.line_w.div_ceil(2).max(1));
        let c = lay.cap_half;
        let pts: Vec<Option<(f64, f64)>> = s
            .points
            .iter()
            .map(|&(x, y)| (ok(x, log_x) && ok(y, log_y)).then(|| (t(x, log_x), t(y, log_y))))
            .collect();

        for (vertical, bars) in [(true, &s.y_err), (false, &s.x_err)] {
            let Some(bars) = bars else { continue };
            for (&(x, y), &(lo, hi)) in s.points.iter().zip(bars) {
                // the bar's fixed coordinate and its axis
                let (fixed, f_log, f_lo, f_hi, v_log, v_lo, v_hi) = if vertical {
                    (x, log_x, rect.0, rect.1, log_y, rect.2, rect.3)
                } else {
                    (y, log_y, rect.2, rect.3, log_x, rect.0, rect.1)
                };
                if !ok(fixed, f_log) {
                    continue;
                }
                let tf = t(fixed, f_log);
                if tf < f_lo || tf > f_hi {
                    continue;
                }
                let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
                if !lo.is_finite() || !ok(hi, v_log) {
                    continue;
                }
                let t_hi = t(hi, v_log);
                // on a log axis a non-positive low end runs off the plot
                let t_lo = if ok(lo, v_log) {
                    t(lo, v_log)
                } else {
                    f64::NEG_INFINITY
                };
                if t_hi < v_lo || t_lo > v_hi {
                    continue;
                }
                let (c_lo, c_hi) = (t_lo.max(v_lo), t_hi.min(v_hi));
                let at = |v: f64| {
                    if vertical {
                        back((tf, v))
                    } else {
                        back((v, tf))
                    }
                };
                let (a, b) = (at(c_lo), at(c_hi));
                sample_segment(&mut ink, chart.backend_coord(&a), chart.backend_coord(&b));
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![a, b], bar_style)))
                    .map_err(err)?;
                let cap: [(i32, i32); 2] = if vertical {
                    [(-c, 0), (c, 0)]
                } else {
                    [(0, -c), (0, c)]
                };
                let caps = [(t_lo, c_lo), (t_hi, c_hi)]
                    .into_iter()
                    .filter(|(raw, clipped)| raw == clipped)
                    .map(|(_, v)| {
                        EmptyElement::at(at(v)) + PathElement::new(cap.to_vec(), bar_style)
                    });
                chart.draw_series(caps).map_err(err)?;
            }
        }
        if s.style.has_line() {
            let runs: Vec<Vec<(f64, f64)>> = clipped_runs(&pts, rect)
                .into_iter()
                .map(|run| run.into_iter().map(back).collect())
                .collect();
            for run in &runs {
                for w in run.windows(2) {
                    sample_segment(
                        &mut ink,
                        chart.backend_coord(&w[0]),
                        chart.backend_coord(&w[1]),
                    );
                }
            }
            if s.style == Style::Dashed {
                let (dash, space) = (lay.px(9.0), lay.px(6.0));
                chart
                    .draw_series(
                        runs.into_iter()
                            .map(|run| DashedPathElement::new(run, dash, space, line)),
                    )
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(runs.into_iter().map(|run| PathElement::new(run, line)))
                    .map_err(err)?;
            }
        }
        if s.style.has_markers() {
            let inside: Vec<(f64, f64)> = pts
                .iter()
                .flatten()
                .copied()
                .filter(|&q| in_rect(q))
                .map(back)
                .collect();
            ink.extend(inside.iter().map(|q| chart.backend_coord(q)));
            chart
                .draw_series(
                    inside
                        .into_iter()
                        .map(|q| Circle::new(q, lay.marker_r, color.filled())),
                )
                .map_err(err)?;
        }
    }

    crate::legend::draw_legend(root, p, bx, &ink, labels)?;
    if let Some(map) = &fig.map {
        crate::colorbar::draw_colorbar(root, p, bx, map_range(map), &map.label, labels)?;
    }
    Ok(())
}

/// The colour-scale range of a map: its own, or the extent of its finite values.
pub(crate) fn map_range(map: &crate::CellMap) -> (f64, f64) {
    if let Some(r) = map.range {
        return r;
    }
    let (lo, hi) = map
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        (0.0, 1.0)
    } else if lo == hi {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

/// Closed polygons (axis space) of a series' band: one per run of points whose x and both band
/// ends are drawable, with y clamped to the plot and x kept inside it.
fn band_runs(
    s: &Series,
    band: &[(f64, f64)],
    rect: Rect,
    log_x: bool,
    log_y: bool,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut upper: Vec<(f64, f64)> = Vec::new();
    let mut lower: Vec<(f64, f64)> = Vec::new();
    let mut flush = |upper: &mut Vec<(f64, f64)>, lower: &mut Vec<(f64, f64)>| {
        if upper.len() >= 2 {
            let mut poly = std::mem::take(upper);
            poly.extend(lower.drain(..).rev());
            out.push(poly);
        }
        upper.clear();
        lower.clear();
    };
    for (&(x, _), &(lo, hi)) in s.points.iter().zip(band) {
        let usable = ok(x, log_x) && ok(lo, log_y) && ok(hi, log_y);
        let tx = if usable { t(x, log_x) } else { f64::NAN };
        if !(usable && tx >= rect.0 && tx <= rect.1) {
            flush(&mut upper, &mut lower);
            continue;
        }
        let clamp = |v: f64| t(v, log_y).clamp(rect.2, rect.3);
        let (a, b) = (clamp(lo.min(hi)), clamp(lo.max(hi)));
        upper.push((tx, b));
        lower.push((tx, a));
    }
    flush(&mut upper, &mut lower);
    out
}

/// Pixel samples along a segment (for the legend placement).
fn sample_segment(ink: &mut Vec<(i32, i32)>, a: (i32, i32), b: (i32, i32)) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 4).clamp(1, 200);
    for k in 0..=n {
        let f = f64::from(k) / f64::from(n);
        ink.push((
            a.0 + (f * f64::from(b.0 - a.0)).round() as i32,
            a.1 + (f * f64::from(b.1 - a.1)).round() as i32,
        ));
    }
}
