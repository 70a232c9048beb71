//! jamflow-report: PNG and SVG figures drawn by the program itself, and the study report page.
//!
//! Plain data in, file out: build a [`Figure`] (a few [`Series`] of `(x, y)` points with
//! optional y and x error bars, shaded bands, dashed fit lines, colour overrides; axis labels,
//! optional fixed ranges, log x and/or log y; shaded [`XSpan`]s; optionally a filled
//! [`CellMap`] with a colour bar) and call [`write_png`] or [`write_svg`]: both run the same
//! layout and drawing code, so the two files show the same figure.
//!
//! * [`figures`]: the trial figures of the orifice experiment (discharge curve, pressure drop,
//!   pressure profile, arch with its fitted parabola).
//! * [`study_figures`](mod@study_figures) (module; [`study_figures()`] runs them all): one
//!   builder per paper figure of the study (Sun et al. 2019, Figs 5–10, 13–15, 17, 19, the
//!   zones per U_b, the silo of Appendix B) from the plain-data [`StudyFigureData`]
//!   ([`study_data`]); each returns a [`StudyFigure`] (id, caption, figure) or [`NotDrawn`]
//!   with the reason.
//! * [`write_report`] ([`report_page`]): every drawable study figure as `figures/<id>.png` and
//!   `.svg`, a self-contained `report.html` (inline SVG, captions, CSV tables, notes, the figures
//!   not drawn and why) and a `report.md`, all written atomically.
//!
//! Cell maps use viridis (lightness rises with the value, readable in grey and by colour-blind
//! readers); series use the Okabe–Ito palette ([`palette_color`]).
//!
//! # Rendering and text: why an embedded font, drawn by this crate
//!
//! Grid, axes, tick marks, lines, markers, error bars, bands, map cells, the legend box and the
//! colour bar are drawn by [`plotters`] (`default-features = false`, features `bitmap_backend`
//! and `svg_backend`, both pure Rust) into an in-memory RGB buffer or SVG string; the PNG is
//! encoded with the pure-Rust [`png`] crate; files are written with
//! [`jamflow_core::atomic_write`] (temporary file in the same folder, fsync, rename), so a
//! killed run never leaves a half-written file.
//!
//! plotters' ways to draw text, and why none is used as is:
//!
//! * `ttf` (its default) goes through `font-kit`, which links the fontconfig and freetype C
//!   libraries (`libfontconfig1-dev`, `libfreetype6-dev`, `pkg-config` at build time) **and**
//!   needs an installed font at run time. A fresh Debian image has neither (`debian:bookworm`
//!   has no `/usr/share/fonts`); it would add system packages and a C build step to CI.
//! * `ab_glyph` is pure Rust but only draws fonts registered from `&'static [u8]`, and its
//!   renderer drops every glyph's left side bearing (so "particles" reads "partides"); loading
//!   a system font at run time would again make CI install `fonts-dejavu-core`.
//! * with no font feature, plotters measures text roughly and panics if asked to draw it.
//!
//! Chosen: a font **embedded in the binary** (`include_bytes!`), a 40 KB glyph subset of
//! DejaVu Sans 2.37 committed as `crates/report/assets/DejaVuSans-subset.ttf` (licence:
//! Bitstream Vera + Arev, `assets/LICENSE-DejaVu.txt`; redistribution and modification allowed
//! for fonts not named "Bitstream"/"Vera"/"Arev"), rasterised with [`ab_glyph`] (pure Rust,
//! kerning from the font's `kern` table) by this crate's small text module: title, axis labels
//! (the y label rotated), tick numbers and legend entries are laid out here and blended into
//! the buffer after plotters is done. plotters' own tick labels are switched off (transparent).
//! In the SVG the same labels become `<text>` elements at the same anchors, in DejaVu Sans or the
//! viewer's sans-serif, each stretched to the width measured with the embedded font
//! (`textLength`), so the legend and colour bar fit whatever font the viewer has.
//! The subset covers ASCII, Latin-1, Greek and a few math signs (Δ, µ, ², ⁻, −, ≈, …); other
//! characters show as the font's `.notdef` box. See `src/font.rs` for the exact subset command.
//!
//! Consequence: **CI needs no Debian package at all** (no fontconfig, freetype or fonts, no C
//! compiler beyond what Rust needs), and the figures look the same on every machine.
//!
//! # Example
//!
//! ```no_run
//! use jamflow_report::{figures, write_png};
//! let fig = figures::discharge_figure(&[(0.0, 0.0), (1.0, 120.0), (2.0, 230.0)]);
//! write_png(std::path::Path::new("out/discharge.png"), &fig, 900, 600).unwrap();
//! ```
//!
//! The study report, from statistics filled into [`StudyFigureData`]:
//!
//! ```no_run
//! use jamflow_report::{write_report, ReportMeta, StudyFigureData};
//! let data = StudyFigureData::example(); // synthetic; fill from the sweep statistics instead
//! let meta = ReportMeta { title: "Case 1".into(), ..ReportMeta::default() };
//! let summary = write_report(std::path::Path::new("out/report"), &data, &meta).unwrap();
//! for n in &summary.not_drawn {
//!     eprintln!("{} not drawn: {}", n.id, n.reason);
//! }
//! ```

use std::path::{Path, PathBuf};

mod axes;
mod clip;
mod colorbar;
mod colormap;
mod csv_table;
pub mod figures;
mod font;
mod format;
mod grouping;
mod html;
mod legend;
mod markdown;
mod plot;
mod render;
pub mod report_page;
mod sample_data;
pub mod study_data;
pub mod study_figures;
mod svg;
mod text;
mod validate;

pub use figures::{arch_figure, discharge_figure, pressure_drop_figure, pressure_profile_figure};
pub use report_page::{
    write_report, DrawnFigure, ReportMeta, ReportSummary, FIGURES_DIR, REPORT_FIGURE_SIZE,
};
pub use study_data::{
    ArchRow, Estimate, MeanSd, NpFitRow, NpPoint, PointRow, RateMaxFit, RateMaxRow, SiloRow,
    StressRow, StudyFigureData, ZoneAxis, ZoneRow,
};
pub use study_figures::{study_figures, Built, NotDrawn, StudyFigure};

/// Largest accepted image side in pixels.
pub const MAX_SIDE: u32 = 16_384;

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// A polyline through the points in the given order (broken at non-finite points).
    #[default]
    Line,
    /// A filled circle at each point.
    Points,
    /// Both.
    LineAndPoints,
    /// A dashed polyline (for fitted curves and reference lines), no markers.
    Dashed,
}

impl Style {
    /// Whether the style draws a line (solid or dashed).
    pub fn has_line(self) -> bool {
        self != Style::Points
    }

    /// Whether the style draws a marker at each point.
    pub fn has_markers(self) -> bool {
        matches!(self, Style::Points | Style::LineAndPoints)
    }
}

/// One data set of a figure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend text (the legend is drawn when the figure has more than one series).
    pub label: String,
    /// `(x, y)` points; non-finite points are skipped (and break a line).
    pub points: Vec<(f64, f64)>,
    /// Line, points or both.
    pub style: Style,
    /// Optional vertical error bars: one `(y_low, y_high)` per point, **absolute** y values
    /// (not offsets), so asymmetric intervals need no special case. Must have the same length
    /// as `points`; a pair with a non-finite end draws no bar.
    pub y_err: Option<Vec<(f64, f64)>>,
    /// Optional horizontal error bars: one `(x_low, x_high)` per point, absolute x values, the
    /// same rules as `y_err`.
    pub x_err: Option<Vec<(f64, f64)>>,
    /// Optional shaded band: one `(y_low, y_high)` per point (absolute), drawn as a translucent
    /// area in the series' colour under the line, e.g. mean ± sd along a profile. Points with a
    /// non-finite end break the band.
    pub band: Option<Vec<(f64, f64)>>,
    /// Colour override (RGB); `None`: the palette colour of the series' index (see
    /// [`palette_color`]). Give a fitted line the colour of its data this way.
    pub color: Option<[u8; 3]>,
}

impl Series {
    /// A series without error bars.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            ..Self::default()
        }
    }

    /// Add vertical error bars (absolute `(y_low, y_high)` per point).
    pub fn with_y_err(mut self, y_err: Vec<(f64, f64)>) -> Self {
        self.y_err = Some(y_err);
        self
    }

    /// Add horizontal error bars (absolute `(x_low, x_high)` per point).
    pub fn with_x_err(mut self, x_err: Vec<(f64, f64)>) -> Self {
        self.x_err = Some(x_err);
        self
    }

    /// Add a shaded band (absolute `(y_low, y_high)` per point).
    pub fn with_band(mut self, band: Vec<(f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }

    /// Draw the series in `rgb` instead of its palette colour.
    pub fn with_color(mut self, rgb: [u8; 3]) -> Self {
        self.color = Some(rgb);
        self
    }
}

/// The colour the `index`-th series gets when it has no [`Series::color`] (Okabe–Ito
/// colour-blind-safe palette, cycling after seven).
pub fn palette_color(index: usize) -> [u8; 3] {
    render::palette_rgb(index)
}

/// A shaded vertical strip `lo <= x <= hi` over the whole plot height (an interval on the x
/// axis, e.g. a published bracket), or a vertical line where `lo == hi`; listed in the legend
/// when `label` is not empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct XSpan {
    /// Legend text (may be empty).
    pub label: String,
    /// Left end, data units.
    pub lo: f64,
    /// Right end, data units (`>= lo`).
    pub hi: f64,
    /// RGB colour of the strip (drawn translucent) or line.
    pub color: [u8; 3],
}

/// A scalar on a rectangular grid of cells, drawn as filled cells coloured by value (viridis:
/// dark = low, yellow = high) with a colour bar right of the plot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CellMap {
    /// Cell edges along x, increasing, `nx + 1` values (data units).
    pub x_edges: Vec<f64>,
    /// Cell edges along y, increasing, `ny + 1` values.
    pub y_edges: Vec<f64>,
    /// `ny * nx` values, row by row from the lowest y (`values[j * nx + i]` is the cell
    /// `x_edges[i]..x_edges[i+1]`, `y_edges[j]..y_edges[j+1]`); a non-finite value is a cell
    /// without data, drawn light grey.
    pub values: Vec<f64>,
    /// Colour bar title (e.g. `"P_jam"`).
    pub label: String,
    /// Value range of the colour scale `(lo, hi)`, `lo < hi`; `None`: the finite values' extent.
    pub range: Option<(f64, f64)>,
}

impl CellMap {
    /// A map from cell **centres**: sorted distinct `xs` (nx) and `ys` (ny) and `ny * nx` values
    /// (row by row from the lowest y). Edges are the midpoints between neighbouring centres; the
    /// outer cells are as wide as their inner half (a single centre gets a cell of width 1, or
    /// 10 % of its magnitude when that is larger).
    pub fn from_centres(
        xs: &[f64],
        ys: &[f64],
        values: Vec<f64>,
        label: impl Into<String>,
    ) -> Self {
        Self {
            x_edges: edges_from_centres(xs),
            y_edges: edges_from_centres(ys),
            values,
            label: label.into(),
            range: None,
        }
    }

    /// Number of cells along x and y.
    pub fn dims(&self) -> (usize, usize) {
        (
            self.x_edges.len().saturating_sub(1),
            self.y_edges.len().saturating_sub(1),
        )
    }
}

/// Cell edges around sorted centres (see [`CellMap::from_centres`]).
fn edges_from_centres(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => Vec::new(),
        1 => {
            let half = 0.5 * (0.1 * c[0].abs()).max(1.0);
            vec![c[0] - half, c[0] + half]
        }
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

/// A 2-D figure: title, axis labels, series, optional fixed ranges, optional log-y axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figure {
    /// Drawn centred above the plot (may be empty).
    pub title: String,
    /// Horizontal axis label (may be empty).
    pub x_label: String,
    /// Vertical axis label, drawn rotated (may be empty).
    pub y_label: String,
    /// Data sets, drawn in order, coloured from a colour-blind-safe palette.
    pub series: Vec<Series>,
    /// Fixed x range `(lo, hi)`, `lo < hi`; `None`: data extent plus 5 % padding.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(lo, hi)`, `lo < hi` (and `lo > 0` with `log_y`); `None`: data extent
    /// (error bars included) plus 5 % padding.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis; points and bar ends with `y <= 0` are then left out.
    pub log_y: bool,
    /// Logarithmic x axis; points with `x <= 0` are then left out.
    pub log_x: bool,
    /// Shaded x intervals (or vertical lines) drawn behind the data.
    pub x_spans: Vec<XSpan>,
    /// A filled cell map drawn behind the series, with a colour bar.
    pub map: Option<CellMap>,
}

impl Figure {
    /// An empty figure with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// Append a series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
}

/// Why a figure could not be written; every variant names the target file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Width or height is 0 or above [`MAX_SIDE`].
    #[error("figure {}: invalid image size {width}x{height} px (each side must be 1..={MAX_SIDE})", path.display())]
    InvalidSize {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    /// The figure's data cannot be drawn (bad range, error-bar count mismatch, …).
    #[error("figure {}: {message}", path.display())]
    InvalidFigure { path: PathBuf, message: String },
    /// plotters failed while drawing (should not happen with valid data).
    #[error("figure {}: drawing failed: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    /// PNG encoding failed.
    #[error("figure {}: PNG encoding failed: {message}", path.display())]
    Encode { path: PathBuf, message: String },
    /// Creating the folder, writing the temporary file or renaming it failed.
    #[error("cannot write figure {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl ReportError {
    /// The file the failed write was for.
    pub fn path(&self) -> &Path {
        match self {
            Self::InvalidSize { path, .. }
            | Self::InvalidFigure { path, .. }
            | Self::Draw { path, .. }
            | Self::Encode { path, .. }
            | Self::Io { path, .. } => path,
        }
    }
}

/// Render `fig` to a `width` x `height` PNG (8-bit RGB) at `path`, atomically: the image is
/// drawn and encoded in memory, written to a temporary file in the same folder (created if
/// missing) and renamed over `path`; on failure no temporary file is left.
pub fn write_png(path: &Path, fig: &Figure, width: u32, height: u32) -> Result<(), ReportError> {
    let bytes = encode_png(path, fig, width, height)?;
    jamflow_core::atomic_write(path, &bytes).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Render `fig` as a `width` x `height` SVG document at `path`, atomically (as [`write_png`]).
/// The SVG comes from the same layout code as the PNG: the same pixel geometry for grid, data,
/// legend and colour bar, and every text as an SVG `<text>` element at the PNG's position with
/// the PNG's width (`textLength`), in DejaVu Sans or the viewer's sans-serif.
pub fn write_svg(path: &Path, fig: &Figure, width: u32, height: u32) -> Result<(), ReportError> {
    let svg = svg_string(path, fig, width, height)?;
    jamflow_core::atomic_write(path, svg.as_bytes()).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The SVG document of `fig` in memory; `path` is only used in error messages.
pub(crate) fn svg_string(
    path: &Path,
    fig: &Figure,
    width: u32,
    height: u32,
) -> Result<String, ReportError> {
    check_size(path, width, height)?;
    render::render_svg(fig, width, height).map_err(|e| render_error(path, e))
}

fn check_size(path: &Path, width: u32, height: u32) -> Result<(), ReportError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(ReportError::InvalidSize {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    Ok(())
}

fn render_error(path: &Path, e: render::RenderError) -> ReportError {
    match e {
        render::RenderError::Invalid(message) => ReportError::InvalidFigure {
            path: path.to_path_buf(),
            message,
        },
        render::RenderError::Draw(message) => ReportError::Draw {
            path: path.to_path_buf(),
            message,
        },
    }
}

/// Render and encode in memory; `path` is only used in error messages.
pub(crate) fn encode_png(
    path: &Path,
    fig: &Figure,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, ReportError> {
    check_size(path, width, height)?;
    let rgb = render::render_rgb(fig, width, height).map_err(|e| render_error(path, e))?;
    let encode_err = |e: png::EncodingError| ReportError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut out = Vec::with_capacity(rgb.len() / 8 + 1024);
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // per-row filter choice: the grid and anti-aliased lines compress about 3x better
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut writer = enc.write_header().map_err(encode_err)?;
        writer.write_image_data(&rgb).map_err(encode_err)?;
        writer.finish().map_err(encode_err)?;
    }
    Ok(out)
}
