//! The legend box: one row per labelled series (line, dashed line, marker or band sample) and
//! per labelled x span, placed in the corner or edge position that covers the fewest data.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::plot::{label, series_color, PlotBox};
use crate::render::Prepared;
use crate::text::{line_height, text_width, Align, Label};
use crate::Style;

/// What a legend row shows.
enum Sample {
    /// A series: its colour, style and whether it has a band.
    Series(RGBColor, Style, bool),
    /// An x span: a translucent patch, or a vertical line when `lo == hi`.
    Span(RGBColor, bool),
}

/// Draw the legend if the figure has more than one series (or a labelled span) and at least one
/// labelled entry.
pub(crate) fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Prepared<'_>,
    bx: PlotBox,
    ink: &[(i32, i32)],
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (fig, lay, font) = (p.fig, &p.lay, p.font);
    let mut entries: Vec<(&str, Sample)> = fig
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
        .map(|(i, s)| {
            (
                s.label.as_str(),
                Sample::Series(series_color(i, s), s.style, s.band.is_some()),
            )
        })
        .collect();
    let spans = fig.x_spans.iter().filter(|s| !s.label.is_empty());
    let n_spans = spans.clone().count();
    entries.extend(spans.map(|s| {
        let [r, g, b] = s.color;
        (
            s.label.as_str(),
            Sample::Span(RGBColor(r, g, b), s.lo == s.hi),
        )
    }));
    if entries.is_empty() || (fig.series.len() <= 1 && n_spans == 0) {
        return Ok(());
    }
    let size = lay.tick_font;
    let row_h = (line_height(font, size) * 1.2).ceil() as i32;
    let pad = lay.px(8.0);
    let sample_w = lay.px(26.0);
    let text_w = entries
        .iter()
        .map(|(text, _)| text_width(font, text, size).ceil() as i32)
        .max()
        .unwrap_or(0);
    let (bw, bh) = (
        pad + sample_w + pad + text_w + pad,
        2 * pad + row_h * entries.len() as i32,
    );
    let inset = lay.px(10.0);
    let (left, right, top, bottom) = (bx.left, bx.right, bx.top, bx.bottom);
    let (x_l, x_r, x_c) = (left + inset, right - inset - bw, (left + right - bw) / 2);
    let (y_t, y_b, y_c) = (top + inset, bottom - inset - bh, (top + bottom - bh) / 2);
    let candidates = [
        (x_r, y_t),
        (x_l, y_t),
        (x_c, y_t),
        (x_r, y_b),
        (x_l, y_b),
        (x_c, y_b),
        (x_r, y_c),
        (x_l, y_c),
    ];
    let covered = |&(x0, y0): &(i32, i32)| {
        ink.iter()
            .filter(|&&(x, y)| x >= x0 - 2 && x <= x0 + bw + 2 && y >= y0 - 2 && y <= y0 + bh + 2)
            .count()
    };
    // fewest data under the box; ties keep the order above
    let (x0, y0) = candidates
        .iter()
        .enumerate()
        .min_by_key(|(k, c)| (covered(c), *k))
        .map(|(_, c)| *c)
        .unwrap_or((x_r, y_t));
    root.draw(&Rectangle::new(
        [(x0, y0), (x0 + bw, y0 + bh)],
        WHITE.mix(0.9).filled(),
    ))
    .map_err(err)?;
    root.draw(&Rectangle::new(
        [(x0, y0), (x0 + bw, y0 + bh)],
        BLACK.mix(0.45).stroke_width(1),
    ))
    .map_err(err)?;
    for (row, (text, sample)) in entries.iter().enumerate() {
        let cy = y0 + pad + row as i32 * row_h + row_h / 2;
        let sx = x0 + pad;
        let patch = [(sx, cy - row_h / 3), (sx + sample_w, cy + row_h / 3)];
        match *sample {
            Sample::Series(color, style, band) => {
                if band {
                    root.draw(&Rectangle::new(patch, color.mix(0.2).filled()))
                        .map_err(err)?;
                }
                let line = color.stroke_width(lay.line_w);
                let ends = vec![(sx, cy), (sx + sample_w, cy)];
                if style == Style::Dashed {
                    let dash = lay.px(9.0);
                    root.draw(&DashedPathElement::new(ends, dash, lay.px(6.0), line))
                        .map_err(err)?;
                } else if style.has_line() {
                    root.draw(&PathElement::new(ends, line)).map_err(err)?;
                }
                if style.has_markers() {
                    root.draw(&Circle::new(
                        (sx + sample_w / 2, cy),
                        lay.marker_r,
                        color.filled(),
                    ))
                    .map_err(err)?;
                }
            }
            Sample::Span(color, true) => {
                root.draw(&PathElement::new(
                    vec![
                        (sx + sample_w / 2, cy - row_h / 2),
                        (sx + sample_w / 2, cy + row_h / 2),
                    ],
                    color.stroke_width(lay.line_w),
                ))
                .map_err(err)?;
            }
            Sample::Span(color, false) => {
                root.draw(&Rectangle::new(patch, color.mix(0.22).filled()))
                    .map_err(err)?;
            }
        }
        labels.push(label(
            text.to_string(),
            sx + sample_w + pad,
            cy,
            size,
            Align::Start,
            Align::Center,
        ));
    }
    Ok(())
}
