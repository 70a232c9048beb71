//! Drawing a [`Figure`] on any plotters backend: the bitmap one for PNG ([`render_rgb`]) and the
//! SVG one ([`render_svg`]) run the **same** layout and drawing code ([`draw_all`]), so the two
//! files show the same figure. plotters draws grid, axes, tick marks, data, legend box and colour
//! bar; all text is collected as [`Label`]s and drawn afterwards, rasterised by [`crate::text`]
//! into the PNG or written as SVG `<text>` by [`crate::svg`].
//!
//! plotters does not clip elements to the plotting area, it clamps each point onto its edge
//! (a line leaving through the top would run along the top edge, markers would pile up in the
//! corners). So lines are clipped here (Liang–Barsky, in the axis' own space: `log10` on a log
//! axis, see [`crate::clip`]) and points / error bars outside the ranges are left out.

use ab_glyph::FontRef;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::font;
use crate::plot::draw_plot;
use crate::text::{self, Align, Label};
use crate::Figure;

/// Why rendering failed (the caller adds the file name).
#[derive(Debug)]
pub(crate) enum RenderError {
    /// The figure's data or ranges are unusable.
    Invalid(String),
    /// plotters reported an error.
    Draw(String),
}

/// Okabe–Ito colour-blind-safe palette (yellow left out: unreadable on white).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Palette colour `index` (cycling).
pub(crate) fn palette_rgb(index: usize) -> [u8; 3] {
    let c = PALETTE[index % PALETTE.len()];
    [c.0, c.1, c.2]
}

/// Background colour of every figure.
pub(crate) const BACKGROUND: RGBColor = WHITE;

/// Colour of all text.
pub(crate) const TEXT: [u8; 3] = [20, 20, 20];

/// Pixel sizes derived from the image size (900 x 600 px gives scale 1).
pub(crate) struct Layout {
    pub scale: f64,
    pub title_h: u32,
    pub margin: u32,
    pub x_area: u32,
    pub y_area: u32,
    /// Extra room right of the plot for the colour bar of a cell map.
    pub bar_area: u32,
    pub title_font: f32,
    pub desc_font: f32,
    pub tick_font: f32,
    pub tick_len: u32,
    pub line_w: u32,
    pub marker_r: u32,
    pub cap_half: i32,
    pub x_ticks: usize,
    pub y_ticks: usize,
}

impl Layout {
    pub(crate) fn new(w: u32, h: u32) -> Self {
        let scale = (f64::from(h) / 600.0)
            .min(f64::from(w) / 900.0)
            .clamp(0.4, 6.0);
        let px = |v: f64| (v * scale).round().max(1.0) as u32;
        Self {
            scale,
            title_h: px(42.0),
            margin: px(18.0),
            x_area: px(58.0),
            y_area: px(88.0),
            bar_area: px(110.0),
            // fonts never below ~8 px, or small images become unreadable
            title_font: (20.0 * scale).max(10.0) as f32,
            desc_font: (16.0 * scale).max(9.0) as f32,
            tick_font: (13.0 * scale).max(8.0) as f32,
            tick_len: px(5.0),
            line_w: px(2.0),
            marker_r: px(3.5).max(2),
            cap_half: px(5.0) as i32,
            x_ticks: ((f64::from(w) / (100.0 * scale)) as usize).clamp(3, 12),
            y_ticks: ((f64::from(h) / (70.0 * scale)) as usize).clamp(3, 10),
        }
    }

    /// `v` design pixels (at 900 x 600) in image pixels, at least 1.
    pub(crate) fn px(&self, v: f64) -> i32 {
        (v * self.scale).round().max(1.0) as i32
    }
}

/// Everything a backend needs to draw `fig`: checked data, axis ranges, layout and the font.
pub(crate) struct Prepared<'a> {
    pub fig: &'a Figure,
    pub xr: Span,
    pub yr: Span,
    pub lay: Layout,
    pub font: &'static FontRef<'static>,
}

/// Check `fig` and work out its ranges and layout for a `w` x `h` image.
pub(crate) fn prepare(fig: &Figure, w: u32, h: u32) -> Result<Prepared<'_>, RenderError> {
    let font = font::font().map_err(RenderError::Draw)?;
    crate::validate::validate(fig).map_err(RenderError::Invalid)?;
    let (xr, yr) = crate::axes::ranges(fig).map_err(RenderError::Invalid)?;
    Ok(Prepared {
        fig,
        xr,
        yr,
        lay: Layout::new(w, h),
        font,
    })
}

/// An axis range `(lo, hi)` in data units.
pub(crate) type Span = (f64, f64);

/// Render `fig` into a fresh `w * h * 3` RGB buffer.
pub(crate) fn render_rgb(fig: &Figure, w: u32, h: u32) -> Result<Vec<u8>, RenderError> {
    let p = prepare(fig, w, h)?;
    let len = (w as usize) * (h as usize) * 3;
    let mut buf = vec![255u8; len];
    let labels = {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let labels = draw_all(&root, &p).map_err(RenderError::Draw)?;
        root.present()
            .map_err(|e| RenderError::Draw(e.to_string()))?;
        labels
    };
    for label in &labels {
        text::draw_label(&mut buf, w, h, label).map_err(RenderError::Draw)?;
    }
    Ok(buf)
}

/// Render `fig` as a `w` x `h` SVG document (same layout as [`render_rgb`]).
pub(crate) fn render_svg(fig: &Figure, w: u32, h: u32) -> Result<String, RenderError> {
    let p = prepare(fig, w, h)?;
    let mut svg = String::new();
    let labels = {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        let labels = draw_all(&root, &p).map_err(RenderError::Draw)?;
        root.present()
            .map_err(|e| RenderError::Draw(e.to_string()))?;
        labels
    };
    crate::svg::append_labels(&svg, &labels, p.font).map_err(RenderError::Draw)
}

/// Draw background, title and the plot with plotters; return the text to draw afterwards.
pub(crate) fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &Prepared<'_>,
) -> Result<Vec<Label>, String> {
    root.fill(&BACKGROUND).map_err(|e| e.to_string())?;
    let (w, _) = root.dim_in_pixel();
    let lay = &p.lay;
    let (_, body) = root.split_vertically(lay.title_h);
    let mut labels = vec![Label {
        text: p.fig.title.clone(),
        x: w as i32 / 2,
        y: lay.title_h as i32 / 2 + lay.px(2.0),
        size: lay.title_font,
        along: Align::Center,
        across: Align::Center,
        vertical: false,
        color: TEXT,
    }];
    let (x, y) = (p.xr.0..p.xr.1, p.yr.0..p.yr.1);
    match (p.fig.log_x, p.fig.log_y) {
        (false, false) => draw_plot(root, &body, p, x, y, &mut labels)?,
        (true, false) => draw_plot(root, &body, p, x.log_scale(), y, &mut labels)?,
        (false, true) => draw_plot(root, &body, p, x, y.log_scale(), &mut labels)?,
        (true, true) => draw_plot(root, &body, p, x.log_scale(), y.log_scale(), &mut labels)?,
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CellMap, Series, Style};

    /// The labels `draw_all` places for `fig` on the bitmap and on the SVG backend.
    fn labels_both(fig: &Figure) -> (Vec<Label>, Vec<Label>) {
        let (w, h) = (900, 600);
        let p = prepare(fig, w, h).unwrap();
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let png = draw_all(
            &BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(),
            &p,
        )
        .unwrap();
        let mut s = String::new();
        let svg = draw_all(
            &SVGBackend::with_string(&mut s, (w, h)).into_drawing_area(),
            &p,
        )
        .unwrap();
        (png, svg)
    }

    #[test]
    fn png_and_svg_share_one_layout() {
        let fig = Figure::new("T", "x (mm)", "p (Pa)")
            .with_series(Series::new(
                "a",
                vec![(1.0, 2.0), (3.0, 5.0)],
                Style::LineAndPoints,
            ))
            .with_series(Series::new(
                "b",
                vec![(1.0, 4.0), (3.0, 1.0)],
                Style::Dashed,
            ));
        let (png, svg) = labels_both(&fig);
        assert!(
            png.len() > 8,
            "title, axis labels, ticks, legend: {}",
            png.len()
        );
        assert_eq!(png, svg, "same text at the same places");
        let map = Figure {
            map: Some(CellMap::from_centres(
                &[1.0, 2.0],
                &[1.0, 2.0],
                vec![0.0, 0.3, 0.6, 1.0],
                "P_jam",
            )),
            log_y: true,
            ..fig
        };
        let (png, svg) = labels_both(&map);
        assert_eq!(png, svg);
        assert!(
            png.iter().any(|l| l.text == "P_jam" && l.vertical),
            "colour bar title"
        );
    }
}
