//! Every figure kind (x and y error bars, dashed fit, band, x spans, log axes, cell map with
//! colour bar and overlaid lines) as PNG and SVG, for a look by eye:
//! `cargo run --release -p jamflow-report --example figure_kinds -- OUT_DIR`.

use std::path::PathBuf;

use jamflow_report::{palette_color, write_png, write_svg, CellMap, Figure, Series, Style, XSpan};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/kinds".into()),
    );
    let xs: Vec<f64> = (0..8).map(|i| 1.2 + 0.3 * f64::from(i)).collect();
    let pts: Vec<(f64, f64)> = xs.iter().map(|&x| (x, 2.0 * x + 0.3 * x.sin())).collect();
    let bars = |w: f64| pts.iter().map(|&(_, y)| (y - w, y + w)).collect::<Vec<_>>();
    let xbars: Vec<(f64, f64)> = pts.iter().map(|&(x, _)| (x - 0.08, x + 0.1)).collect();
    let fit: Vec<(f64, f64)> = vec![(1.0, 2.0), (4.0, 8.0)];
    let errors = Figure::new("Error bars, fit and spans", "R = D_o/d", "dn/dt (1/s)")
        .with_series(
            Series::new("data", pts.clone(), Style::Points)
                .with_y_err(bars(0.4))
                .with_x_err(xbars),
        )
        .with_series(Series::new("fit y = 2x", fit, Style::Dashed).with_color(palette_color(0)));
    let errors = Figure {
        x_spans: vec![
            XSpan {
                label: "bracket [2.0, 2.3]".into(),
                lo: 2.0,
                hi: 2.3,
                color: palette_color(1),
            },
            XSpan {
                label: "R = 3".into(),
                lo: 3.0,
                hi: 3.0,
                color: palette_color(2),
            },
        ],
        ..errors
    };
    let band = Figure::new("Band and log x", "x (mm)", "σ_con (Pa)").with_series(
        Series::new(
            "mean ± sd",
            (1..40)
                .map(|i| (f64::from(i), 100.0 + 50.0 * (f64::from(i) / 6.0).sin()))
                .collect(),
            Style::Line,
        )
        .with_band(
            (1..40)
                .map(|i| {
                    let m = 100.0 + 50.0 * (f64::from(i) / 6.0).sin();
                    (m - 20.0, m + 20.0)
                })
                .collect(),
        ),
    );
    let band = Figure {
        log_x: true,
        ..band
    };
    let phis: Vec<f64> = (0..12).map(|i| 0.05 + 0.05 * f64::from(i)).collect();
    let rs = [1.2, 1.5, 2.0, 2.4, 2.8, 3.2];
    let mut values = Vec::new();
    for &r in &rs {
        for &p in &phis {
            let v: f64 = ((p - 0.1 * r) * 6.0).clamp(0.0, 1.0);
            values.push(if r == 2.0 && p > 0.5 { f64::NAN } else { v });
        }
    }
    let mut map = CellMap::from_centres(&phis, &rs, values, "P_jam");
    map.range = Some((0.0, 1.0));
    let thr: Vec<(f64, f64)> = rs.iter().map(|&r| (0.1 * r, r)).collect();
    let crit: Vec<(f64, f64)> = rs.iter().map(|&r| (0.1 * r + 1.0 / 6.0, r)).collect();
    let map_fig = Figure {
        map: Some(map),
        ..Figure::new("P_jam on the φ0–R plane", "φ0", "R = D_o/d")
            .with_series(
                Series::new("φ_threshold", thr, Style::Dashed)
                    .with_color([255, 255, 255])
                    .with_x_err(
                        rs.iter()
                            .map(|&r| (0.1 * r - 0.02, 0.1 * r + 0.02))
                            .collect(),
                    ),
            )
            .with_series(Series::new("φ_critical", crit, Style::Dashed).with_color([230, 40, 40]))
    };
    for (name, fig) in [("errors", errors), ("band", band), ("map", map_fig)] {
        write_png(&out.join(format!("{name}.png")), &fig, 900, 600)?;
        write_svg(&out.join(format!("{name}.svg")), &fig, 900, 600)?;
    }
    println!("wrote {}", out.display());
    Ok(())
}
