//! End-to-end checks of the written PNG files: decodable, requested size, not blank, text drawn,
//! atomic (no temporary file left), errors name the file.

use std::fs;
use std::path::{Path, PathBuf};

use jamflow_report::{
    arch_figure, discharge_figure, pressure_drop_figure, pressure_profile_figure, write_png,
    Figure, ReportError, Series, Style,
};

const W: u32 = 900;
const H: u32 = 600;

// Layout at 900 x 600 (scale 1, see src/render.rs `Layout`): title strip 42 px high, then an
// 18 px margin (6 px on top) around the chart, 58 px x-label area under the plot and 88 px
// y-label area left of it. The strips below stay inside those areas with some slack.
const TITLE_ROWS: std::ops::Range<u32> = 0..40;
const X_DESC_ROWS: std::ops::Range<u32> = 555..582; // under the tick numbers
const Y_DESC_COLS: std::ops::Range<u32> = 18..45; // left of the tick numbers
const Y_TICK_COLS: std::ops::Range<u32> = 50..98; // tick numbers (tick marks start at ~101)
const PLOT_ROWS: std::ops::Range<u32> = 60..500;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-report-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

struct Image {
    w: u32,
    h: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn px(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.w + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
    /// Pixels in the region darker than light grey (text, axes, data).
    fn dark(&self, cols: std::ops::Range<u32>, rows: std::ops::Range<u32>) -> usize {
        rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| self.px(x, y).iter().map(|&c| u32::from(c)).sum::<u32>() < 3 * 160)
            .count()
    }
    /// Pixels in the region that differ from `other`.
    fn diff(&self, other: &Image, cols: std::ops::Range<u32>, rows: std::ops::Range<u32>) -> usize {
        rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| self.px(x, y) != other.px(x, y))
            .count()
    }
    /// Pixels close to colour `c` (lines may be anti-aliased against the background).
    fn count_color(&self, c: [u8; 3]) -> usize {
        self.count_color_in(c, 0..self.w, 0..self.h)
    }
    fn count_color_in(
        &self,
        c: [u8; 3],
        cols: std::ops::Range<u32>,
        rows: std::ops::Range<u32>,
    ) -> usize {
        rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| {
                self.px(x, y)
                    .iter()
                    .zip(c)
                    .all(|(&a, b)| a.abs_diff(b) <= 40)
            })
            .count()
    }
}

fn decode(path: &Path) -> Image {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut rgb = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut rgb).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    rgb.truncate(info.buffer_size());
    Image {
        w: info.width,
        h: info.height,
        rgb,
    }
}

fn render(dir: &Path, name: &str, fig: &Figure, w: u32, h: u32) -> Image {
    let p = dir.join(name);
    write_png(&p, fig, w, h).unwrap();
    decode(&p)
}

fn ramp() -> Vec<(f64, f64)> {
    (0..=50)
        .map(|i| (i as f64 * 0.1, (i * i) as f64 * 0.4))
        .collect()
}

const BLUE: [u8; 3] = [0, 114, 178]; // first palette colour
const VERMILLION: [u8; 3] = [213, 94, 0]; // second

#[test]
fn writes_decodable_png_of_requested_size_not_blank() {
    let dir = scratch("size");
    for (w, h) in [(W, H), (640, 480), (300, 1000)] {
        let img = render(&dir, "fig.png", &discharge_figure(&ramp()), w, h);
        assert_eq!((img.w, img.h), (w, h));
        let background = img.rgb.chunks(3).filter(|p| *p == [255, 255, 255]).count();
        let total = (w * h) as usize;
        assert!(background < total, "image is blank");
        assert!(background > total / 2, "image is mostly background");
        assert!(
            img.count_color(BLUE) > 100,
            "data line drawn in the first colour"
        );
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn text_rendering_produces_pixels_in_label_areas() {
    let dir = scratch("text");
    let labelled = Figure::new(
        "Discharge of a jammed orifice",
        "t* (dimensionless)",
        "N (ΔP ≈ µ²)",
    )
    .with_series(Series::new("N", ramp(), Style::Line));
    let blank = Figure {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        ..labelled.clone()
    };
    let a = render(&dir, "labelled.png", &labelled, W, H);
    let b = render(&dir, "blank.png", &blank, W, H);
    // title, x label and y label each add ink in their own strip
    assert!(
        a.dark(0..W, TITLE_ROWS) > 150 && b.dark(0..W, TITLE_ROWS) == 0,
        "title"
    );
    assert!(
        a.dark(0..W, X_DESC_ROWS) > 100 && b.dark(0..W, X_DESC_ROWS) == 0,
        "x label"
    );
    assert!(
        a.dark(Y_DESC_COLS, 0..H) > 100 && b.dark(Y_DESC_COLS, 0..H) == 0,
        "y label"
    );
    // the plot itself is identical: labels do not move the layout
    assert_eq!(a.diff(&b, 110..880, PLOT_ROWS), 0);
    // tick numbers are drawn even without labels (left of the y axis, nothing else there)
    assert!(b.dark(Y_TICK_COLS, PLOT_ROWS) > 100, "y tick numbers");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unwritable_path_gives_error_naming_it() {
    let dir = scratch("unwritable");
    let blocker = dir.join("not-a-dir");
    fs::write(&blocker, b"x").unwrap();
    let target = blocker.join("sub").join("fig.png");
    let err = write_png(&target, &discharge_figure(&ramp()), 200, 150).unwrap_err();
    assert!(matches!(err, ReportError::Io { .. }), "{err:?}");
    assert_eq!(err.path(), target);
    assert!(
        err.to_string().contains(&target.display().to_string()),
        "message names the file: {err}"
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn no_temporary_file_left_after_success() {
    let dir = scratch("atomic");
    let p = dir.join("fig.png");
    write_png(&p, &discharge_figure(&ramp()), 320, 240).unwrap();
    write_png(&p, &pressure_drop_figure(&ramp()), 320, 240).unwrap(); // replace
    let names: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, vec!["fig.png".to_string()]);
    assert_eq!(decode(&p).w, 320);
    // a missing folder is created
    let nested = dir.join("a").join("b").join("fig.png");
    write_png(&nested, &discharge_figure(&ramp()), 100, 80).unwrap();
    assert_eq!(fs::read_dir(nested.parent().unwrap()).unwrap().count(), 1);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_figures_give_errors_naming_the_file_and_write_nothing() {
    let dir = scratch("invalid");
    let p = dir.join("bad.png");
    let mut fig = discharge_figure(&ramp());
    let err = write_png(&p, &fig, 0, 100).unwrap_err();
    assert!(matches!(err, ReportError::InvalidSize { .. }), "{err}");
    fig.series[0].y_err = Some(vec![(0.0, 1.0)]);
    let err = write_png(&p, &fig, 200, 100).unwrap_err();
    assert!(matches!(err, ReportError::InvalidFigure { .. }), "{err}");
    assert!(err.to_string().contains("bad.png"), "{err}");
    let log_bad = Figure {
        log_y: true,
        y_range: Some((0.0, 10.0)),
        ..discharge_figure(&ramp())
    };
    assert!(write_png(&p, &log_bad, 200, 100).is_err());
    let reversed = Figure {
        x_range: Some((1.0, 1.0)),
        ..discharge_figure(&ramp())
    };
    assert!(write_png(&p, &reversed, 200, 100).is_err());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn legend_error_bars_and_log_axis() {
    let dir = scratch("legend");
    let sweep: Vec<(f64, f64)> = (1..=6).map(|i| (i as f64, 10f64.powi(i - 3))).collect();
    let bars: Vec<(f64, f64)> = sweep.iter().map(|&(_, y)| (y * 0.5, y * 2.0)).collect();
    let mut zero_low = bars.clone();
    zero_low[0].0 = 0.0; // runs off the bottom of a log axis: drawn clipped, no error
    let fig = Figure {
        title: "sweep".into(),
        x_label: "D/d".into(),
        y_label: "mean avalanche size".into(),
        series: vec![
            Series::new("measured", sweep.clone(), Style::Points).with_y_err(zero_low),
            Series::new(
                "model",
                sweep.iter().map(|&(x, y)| (x, 1.3 * y)).collect(),
                Style::Line,
            ),
        ],
        log_y: true,
        ..Figure::default()
    };
    let with_legend = render(&dir, "a.png", &fig, W, H);
    assert!(
        with_legend.count_color(BLUE) > 50,
        "markers and bars of series 1"
    );
    assert!(with_legend.count_color(VERMILLION) > 50, "line of series 2");
    let unlabelled = Figure {
        series: fig
            .series
            .iter()
            .cloned()
            .map(|s| Series {
                label: String::new(),
                ..s
            })
            .collect(),
        ..fig.clone()
    };
    let without = render(&dir, "b.png", &unlabelled, W, H);
    assert!(with_legend.diff(&without, 0..W, 0..H) > 200, "legend drawn");
    // a single series gets no legend: its label changes nothing
    let one = |label: &str| Figure {
        series: vec![Series::new(label, sweep.clone(), Style::LineAndPoints)],
        ..fig.clone()
    };
    let x = render(&dir, "c.png", &one("some label"), W, H);
    let y = render(&dir, "d.png", &one(""), W, H);
    assert_eq!(x.diff(&y, 0..W, 0..H), 0);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn data_outside_fixed_ranges_is_clipped_to_the_plot() {
    let dir = scratch("clip");
    // y = 40 x^2 leaves the y range through the top edge at x = 2.24 and the x range at x = 3
    let fig = Figure {
        x_range: Some((1.0, 3.0)),
        y_range: Some((0.0, 200.0)),
        title: String::new(),
        ..pressure_profile_figure(&ramp())
    };
    let img = render(&dir, "clip.png", &fig, W, H);
    assert!(
        img.count_color(BLUE) > 100,
        "the part inside the ranges is drawn"
    );
    // plotters itself only clamps points to the plot edges, which would draw the part above the
    // range as a line along the top edge (and pile markers in the corner)
    let top_edge = img.count_color_in(BLUE, 0..W, 48..53);
    assert!(top_edge < 60, "{top_edge} data pixels along the top edge");
    let right_edge = img.count_color_in(BLUE, 870..W, 0..H);
    assert!(
        right_edge < 10,
        "{right_edge} data pixels along the right edge"
    );
    // margins stay background
    assert_eq!(img.dark(W - 15..W, 0..H), 0);
    for y in 0..40 {
        for x in 0..W {
            assert_eq!(img.px(x, y), [255, 255, 255], "pixel ({x},{y})");
        }
    }
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trial_figures_render() {
    let dir = scratch("trial");
    let arch: Vec<(f64, f64)> = (-10..=10)
        .map(|i| {
            let y = i as f64 * 0.3;
            (y, 0.2 * y * y - 1.0 + 0.05 * (i % 3) as f64)
        })
        .collect();
    let figs = [
        ("discharge.png", discharge_figure(&ramp())),
        ("dp.png", pressure_drop_figure(&ramp())),
        ("profile.png", pressure_profile_figure(&ramp())),
        ("arch.png", arch_figure(&arch, Some((0.2, 0.0, -1.0)))),
        ("empty.png", discharge_figure(&[])),
        (
            "odd-text.png",
            Figure::new("漢字 ☃ 𝛼", "", "").with_series(Series::new("a", ramp(), Style::Line)),
        ),
    ];
    for (name, fig) in &figs {
        let img = render(&dir, name, fig, 800, 500);
        assert_eq!((img.w, img.h), (800, 500), "{name}");
    }
    let arch_img = decode(&dir.join("arch.png"));
    assert!(
        arch_img.count_color(VERMILLION) > 50,
        "fitted parabola drawn"
    );
    fs::remove_dir_all(&dir).unwrap();
}

/// Relative luminance of an sRGB pixel.
fn luminance(c: [u8; 3]) -> f64 {
    let lin = |u: u8| {
        let v = f64::from(u) / 255.0;
        if v <= 0.040_45 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
}

#[test]
fn map_cells_brighten_monotonically_with_their_value() {
    let dir = scratch("map");
    let xs: Vec<f64> = (0..10).map(f64::from).collect();
    let values: Vec<f64> = xs.iter().map(|x| x / 9.0).collect();
    let mut map = jamflow_report::CellMap::from_centres(&xs, &[1.0], values, "v");
    map.range = Some((0.0, 1.0));
    let fig = Figure {
        map: Some(map),
        ..Figure::new("map", "x", "y")
    };
    let img = render(&dir, "map.png", &fig, W, H);
    // runs of one colour (cells are ~66 px wide) along the middle row of the plot
    let mut runs: Vec<([u8; 3], u32)> = Vec::new();
    for x in 0..W {
        let c = img.px(x, H / 2);
        match runs.last_mut() {
            Some((rc, n)) if *rc == c => *n += 1,
            _ => runs.push((c, 1)),
        }
    }
    let cells: Vec<[u8; 3]> = runs
        .into_iter()
        .filter(|&(c, n)| n > 30 && c != [255, 255, 255])
        .map(|(c, _)| c)
        .collect();
    assert_eq!(cells.len(), 10, "ten cells: {cells:?}");
    assert!(
        cells.windows(2).all(|w| luminance(w[1]) > luminance(w[0])),
        "brighter with the value: {cells:?}"
    );
}
