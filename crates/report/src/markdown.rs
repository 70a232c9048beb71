//! `report.md`: the report as Markdown, linking the PNG (and SVG) files.

use crate::report_page::{DrawnFigure, ReportMeta};
use crate::study_figures::NotDrawn;

/// `s` with the characters that would end a link text escaped.
fn md_text(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('[', "\\[")
        .replace(']', "\\]")
}

/// The Markdown page.
pub(crate) fn report_markdown(
    meta: &ReportMeta,
    drawn: &[DrawnFigure],
    not_drawn: &[NotDrawn],
) -> String {
    let mut s = format!("# {}\n\n", meta.title);
    if !meta.study.is_empty() {
        s.push_str(&format!("{}\n\n", meta.study));
    }
    if !meta.commands.is_empty() {
        s.push_str("## Commands\n\n```sh\n");
        for c in &meta.commands {
            s.push_str(c);
            s.push('\n');
        }
        s.push_str("```\n\n");
    }
    if !meta.notes.is_empty() {
        s.push_str("## Notes\n\n");
        for n in &meta.notes {
            s.push_str(&format!("- {n}\n"));
        }
        s.push('\n');
    }
    s.push_str("## Figures\n\n");
    if drawn.is_empty() {
        s.push_str("No figure could be drawn.\n\n");
    }
    for d in drawn {
        let f = &d.figure;
        s.push_str(&format!(
            "### {id}: {title}\n\n![{alt}]({png})\n\n{caption} ([SVG]({svg}))\n\n",
            id = f.id,
            title = f.figure.title,
            alt = md_text(&f.figure.title),
            png = d.png,
            caption = f.caption,
            svg = d.svg
        ));
    }
    if !not_drawn.is_empty() {
        s.push_str("## Not drawn\n\n");
        for n in not_drawn {
            s.push_str(&format!("- {}: {}\n", n.id, n.reason));
        }
        s.push('\n');
    }
    if !meta.tables.is_empty() {
        s.push_str("## Tables\n\n");
        for (name, path) in &meta.tables {
            s.push_str(&format!("- [{}]({path})\n", md_text(name)));
        }
    }
    s
}
