//! The report of a study: every drawable study figure as `figures/<id>.png` and
//! `figures/<id>.svg`, one self-contained `report.html` (figures inlined as SVG, captions,
//! tables, notes, the figures not drawn and why) and a `report.md` linking the PNGs. Every file
//! is written atomically.

use std::path::{Path, PathBuf};

use crate::csv_table::read_csv_table;
use crate::study_data::StudyFigureData;
use crate::study_figures::{study_figures, NotDrawn, StudyFigure};
use crate::{encode_png, svg_string, ReportError};

/// Pixel size of every report figure.
pub const REPORT_FIGURE_SIZE: (u32, u32) = (900, 600);

/// Folder (inside the output folder) of the figure files.
pub const FIGURES_DIR: &str = "figures";

/// What the page says besides the figures.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReportMeta {
    /// Page title.
    pub title: String,
    /// One paragraph on the study (cases, seeds, what was swept).
    pub study: String,
    /// The commands that produced the data, shown verbatim.
    pub commands: Vec<String>,
    /// Remarks (deviations, caveats), one paragraph each.
    pub notes: Vec<String>,
    /// `(name, CSV path relative to the output folder)`: each is linked and shown as an HTML
    /// table (first rows); a missing or unreadable file is reported on the page.
    pub tables: Vec<(String, String)>,
}

/// A figure drawn into the report.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnFigure {
    /// The figure's id, caption and data.
    pub figure: StudyFigure,
    /// Path of the PNG, relative to the output folder (`figures/<id>.png`).
    pub png: String,
    /// Path of the SVG, relative to the output folder.
    pub svg: String,
    /// The SVG document (inlined in the HTML).
    pub svg_text: String,
}

/// What [`write_report`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReportSummary {
    /// Every file written, in writing order (figures, then `report.html`, then `report.md`).
    pub files: Vec<PathBuf>,
    /// Ids of the figures drawn, in paper order.
    pub drawn: Vec<String>,
    /// Figures not drawn (missing data, or a figure that failed to render), with the reason.
    pub not_drawn: Vec<NotDrawn>,
}

/// Write the report of `data` into `out_dir` (created if missing): see the module docs.
/// A figure that cannot be rendered is listed as not drawn (the report goes on); an error is
/// returned only when a file cannot be written.
pub fn write_report(
    out_dir: &Path,
    data: &StudyFigureData,
    meta: &ReportMeta,
) -> Result<ReportSummary, ReportError> {
    let (w, h) = REPORT_FIGURE_SIZE;
    let mut summary = ReportSummary::default();
    let mut drawn: Vec<DrawnFigure> = Vec::new();
    for built in study_figures(data) {
        let fig = match built {
            Ok(f) => f,
            Err(n) => {
                summary.not_drawn.push(n);
                continue;
            }
        };
        let png = format!("{FIGURES_DIR}/{}.png", fig.id);
        let svg = format!("{FIGURES_DIR}/{}.svg", fig.id);
        let (png_path, svg_path) = (out_dir.join(&png), out_dir.join(&svg));
        let rendered = encode_png(&png_path, &fig.figure, w, h)
            .and_then(|bytes| Ok((bytes, svg_string(&svg_path, &fig.figure, w, h)?)));
        let (png_bytes, svg_text) = match rendered {
            Ok(r) => r,
            // rendering happens in memory: any error here is the figure's, not the disk's
            Err(e) => {
                summary.not_drawn.push(NotDrawn {
                    id: fig.id.clone(),
                    reason: e.to_string(),
                });
                continue;
            }
        };
        write_file(&png_path, &png_bytes)?;
        write_file(&svg_path, svg_text.as_bytes())?;
        summary.files.extend([png_path, svg_path]);
        summary.drawn.push(fig.id.clone());
        drawn.push(DrawnFigure {
            figure: fig,
            png,
            svg,
            svg_text,
        });
    }
    let tables: Vec<_> = meta
        .tables
        .iter()
        .map(|(name, rel)| {
            let t = read_csv_table(&out_dir.join(rel));
            (name.clone(), rel.clone(), t)
        })
        .collect();
    let html = crate::html::report_html(meta, &drawn, &summary.not_drawn, &tables);
    let html_path = out_dir.join("report.html");
    write_file(&html_path, html.as_bytes())?;
    summary.files.push(html_path);
    let md = crate::markdown::report_markdown(meta, &drawn, &summary.not_drawn);
    let md_path = out_dir.join("report.md");
    write_file(&md_path, md.as_bytes())?;
    summary.files.push(md_path);
    Ok(summary)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    jamflow_core::atomic_write(path, bytes).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}
