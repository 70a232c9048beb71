//! The colour bar of a cell map: a vertical viridis strip right of the plot with round tick
//! values and the map's label written upwards beside them.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::colormap::{nice_ticks, scale_color};
use crate::format::{linear_tick_formatter, typographic_minus};
use crate::plot::{label, PlotBox};
use crate::render::Prepared;
use crate::text::{text_width, Align, Label};

/// Strips the bar is drawn with (one colour each).
const STEPS: i32 = 128;

/// Draw the bar for values `range` right of `bx`, titled `title`.
pub(crate) fn draw_colorbar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Prepared<'_>,
    bx: PlotBox,
    range: (f64, f64),
    title: &str,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let lay = &p.lay;
    let (x0, x1) = (bx.right + lay.px(18.0), bx.right + lay.px(36.0));
    let (top, bottom) = (bx.top, bx.bottom);
    let h = f64::from(bottom - top);
    let (lo, hi) = range;
    let strips = (0..STEPS).map(|k| {
        // strip k covers the k-th slice from the bottom
        let ya = bottom - (h * f64::from(k) / f64::from(STEPS)).round() as i32;
        let yb = bottom - (h * f64::from(k + 1) / f64::from(STEPS)).round() as i32;
        let v = lo + (hi - lo) * (f64::from(k) + 0.5) / f64::from(STEPS);
        let [r, g, b] = scale_color(v, range);
        Rectangle::new([(x0, yb), (x1, ya)], RGBColor(r, g, b).filled())
    });
    for strip in strips {
        root.draw(&strip).map_err(err)?;
    }
    root.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.mix(0.8).stroke_width(1),
    ))
    .map_err(err)?;
    let fmt = linear_tick_formatter(lo, hi);
    let gap = lay.px(4.0);
    let mut widest = 0.0f32;
    for v in nice_ticks(lo, hi, 5) {
        let y = bottom - ((v - lo) / (hi - lo) * h).round() as i32;
        root.draw(&PathElement::new(
            vec![(x1, y), (x1 + lay.tick_len as i32, y)],
            BLACK.mix(0.8).stroke_width(1),
        ))
        .map_err(err)?;
        let text = typographic_minus(&fmt(&v));
        widest = widest.max(text_width(p.font, &text, lay.tick_font));
        labels.push(label(
            text,
            x1 + lay.tick_len as i32 + gap,
            y,
            lay.tick_font,
            Align::Start,
            Align::Center,
        ));
    }
    labels.push(Label {
        vertical: true,
        ..label(
            title.to_string(),
            x1 + lay.tick_len as i32 + 2 * gap + widest.ceil() as i32,
            (top + bottom) / 2,
            lay.desc_font,
            Align::Center,
            Align::Start,
        )
    });
    Ok(())
}
