//! `report.html`: one self-contained page. Figures are inlined as SVG elements (vector, about
//! 30 KB each, where a base64 PNG would be ten times that), so the page needs no other file and
//! no network; links to the SVG/PNG files and the CSV tables are relative `href`s for those who
//! have the folder.

use crate::csv_table::CsvTable;
use crate::report_page::{DrawnFigure, ReportMeta};
use crate::study_figures::NotDrawn;
use crate::svg::xml_escape;

/// Inline style sheet (no external resources).
const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,Arial,sans-serif;max-width:960px;\
margin:2em auto;padding:0 1em;color:#141414;line-height:1.45}\
figure{margin:2em 0;border-top:1px solid #ddd;padding-top:1em}\
.fig svg{max-width:100%;height:auto}figcaption{font-size:0.95em}\
pre{background:#f4f4f4;padding:0.6em;overflow-x:auto}\
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0 1.5em}\
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#f0f0f0}\
.missing{color:#a33}";

/// A table read from CSV, or why not.
pub(crate) type TableEntry = (String, String, Result<CsvTable, String>);

fn h(s: &str) -> String {
    xml_escape(s)
}

/// The HTML page.
pub(crate) fn report_html(
    meta: &ReportMeta,
    drawn: &[DrawnFigure],
    not_drawn: &[NotDrawn],
    tables: &[TableEntry],
) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = h(&meta.title)
    );
    if !meta.study.is_empty() {
        s.push_str(&format!("<p>{}</p>\n", h(&meta.study)));
    }
    if !meta.commands.is_empty() {
        s.push_str("<h2>Commands</h2>\n<pre>");
        for c in &meta.commands {
            s.push_str(&h(c));
            s.push('\n');
        }
        s.push_str("</pre>\n");
    }
    if !meta.notes.is_empty() {
        s.push_str("<h2>Notes</h2>\n<ul>\n");
        for n in &meta.notes {
            s.push_str(&format!("<li>{}</li>\n", h(n)));
        }
        s.push_str("</ul>\n");
    }
    s.push_str("<h2>Figures</h2>\n");
    if drawn.is_empty() {
        s.push_str("<p class=\"missing\">No figure could be drawn.</p>\n");
    } else {
        s.push_str("<ul class=\"toc\">\n");
        for d in drawn {
            let f = &d.figure;
            s.push_str(&format!(
                "<li><a href=\"#{id}\">{id}</a>: {}</li>\n",
                h(&f.figure.title),
                id = f.id
            ));
        }
        s.push_str("</ul>\n");
    }
    for d in drawn {
        let f = &d.figure;
        s.push_str(&format!(
            "<figure id=\"{id}\">\n<div class=\"fig\" role=\"img\" aria-label=\"{alt}\">\n{svg_doc}</div>\n\
             <figcaption><b>{id}</b>: {cap} \
             (<a href=\"{svg}\">SVG</a>, <a href=\"{png}\">PNG</a>)</figcaption>\n</figure>\n",
            id = f.id,
            alt = h(&f.figure.title),
            svg_doc = inline_svg(&d.svg_text),
            cap = h(&f.caption),
            svg = h(&d.svg),
            png = h(&d.png)
        ));
    }
    if !not_drawn.is_empty() {
        s.push_str("<h2>Not drawn</h2>\n<ul>\n");
        for n in not_drawn {
            s.push_str(&format!(
                "<li id=\"{id}\"><b>{id}</b>: {}</li>\n",
                h(&n.reason),
                id = h(&n.id)
            ));
        }
        s.push_str("</ul>\n");
    }
    if !tables.is_empty() {
        s.push_str("<h2>Tables</h2>\n");
    }
    for (name, path, table) in tables {
        s.push_str(&format!(
            "<h3>{}</h3>\n<p><a href=\"{p}\">{p}</a></p>\n",
            h(name),
            p = h(path)
        ));
        match table {
            Ok(t) => s.push_str(&table_html(t)),
            Err(e) => s.push_str(&format!("<p class=\"missing\">{}</p>\n", h(e))),
        }
    }
    s.push_str("</body>\n</html>\n");
    s
}

fn table_html(t: &CsvTable) -> String {
    let mut s = String::from("<table>\n<thead><tr>");
    for c in &t.header {
        s.push_str(&format!("<th>{}</th>", h(c)));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for row in &t.rows {
        s.push_str("<tr>");
        for c in row {
            s.push_str(&format!("<td>{}</td>", h(c)));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
    if t.total_rows > t.rows.len() {
        s.push_str(&format!(
            "<p>First {} of {} rows; the file has them all.</p>\n",
            t.rows.len(),
            t.total_rows
        ));
    }
    s
}

/// An SVG document ready to sit inside HTML: any XML declaration dropped.
fn inline_svg(svg: &str) -> &str {
    match svg.strip_prefix("<?xml") {
        Some(rest) => rest
            .split_once("?>")
            .map_or(svg, |(_, body)| body.trim_start()),
        None => svg,
    }
}
