//! End-to-end checks of the written SVG files: well-formed XML (balanced tags), the requested
//! size, every text as a `<text>` element (title, rotated y label, legend, colour bar), the new
//! figure kinds drawn, atomic writes, errors naming the file.

use std::fs;
use std::path::PathBuf;

use jamflow_report::{write_png, write_svg, CellMap, Figure, ReportError, Series, Style, XSpan};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-svg-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// Tag names in document order with their kind; panics on a malformed tag.
fn check_well_formed(svg: &str) -> Vec<String> {
    let mut stack: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if rest.starts_with("<?") {
            let e = rest.find("?>").expect("unterminated declaration");
            rest = &rest[e + 2..];
            continue;
        }
        if rest.starts_with("<!--") {
            let e = rest.find("-->").expect("unterminated comment");
            rest = &rest[e + 3..];
            continue;
        }
        let e = rest.find('>').expect("unterminated tag");
        let tag = &rest[1..e];
        assert!(!tag.contains('<'), "'<' inside a tag: {tag}");
        // attribute values are quoted in pairs
        assert_eq!(tag.matches('"').count() % 2, 0, "unbalanced quotes: {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().expect("closing tag without an opening one");
            assert_eq!(open, name.trim(), "mismatched closing tag");
        } else {
            let name: String = tag
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '/')
                .collect();
            assert!(!name.is_empty(), "empty tag name");
            seen.push(name.clone());
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        rest = &rest[e + 1..];
    }
    // text between tags has no stray '&' that is not an entity
    for (i, _) in svg.match_indices('&') {
        let ent = &svg[i..(i + 8).min(svg.len())];
        assert!(
            ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;", "&#"]
                .iter()
                .any(|p| ent.starts_with(p)),
            "bare ampersand: {ent}"
        );
    }
    assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    assert_eq!(
        seen.first().map(String::as_str),
        Some("svg"),
        "root element"
    );
    seen
}

fn texts(svg: &str) -> Vec<(String, String)> {
    // (attributes, content) of every <text>
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let (attrs, rest) = t.split_once('>').unwrap();
            let content = rest.split_once("</text>").unwrap().0;
            (attrs.to_string(), content.to_string())
        })
        .collect()
}

fn rich_figure() -> Figure {
    let pts = vec![(1.0, 2.0), (2.0, 4.5), (3.0, 5.5)];
    let fig = Figure::new("Discharge & <jam>", "φ0", "dn/dt (1/s)")
        .with_series(
            Series::new("mean ± sd", pts.clone(), Style::Points)
                .with_y_err(vec![(1.5, 2.5), (4.0, 5.0), (5.0, 6.0)])
                .with_x_err(vec![(0.9, 1.1), (1.8, 2.2), (2.9, 3.1)]),
        )
        .with_series(Series::new(
            "fit",
            vec![(0.0, 0.0), (3.0, 6.0)],
            Style::Dashed,
        ))
        .with_series(Series::new("band", pts, Style::Line).with_band(vec![
            (1.0, 3.0),
            (4.0, 5.0),
            (5.0, 6.0),
        ]));
    Figure {
        x_spans: vec![XSpan {
            label: "bracket".into(),
            lo: 1.5,
            hi: 1.7,
            color: [200, 0, 0],
        }],
        ..fig
    }
}

#[test]
fn svg_is_well_formed_sized_and_carries_every_text() {
    let dir = scratch("rich");
    let path = dir.join("f.svg");
    write_svg(&path, &rich_figure(), 900, 600).unwrap();
    let svg = fs::read_to_string(&path).unwrap();
    let tags = check_well_formed(&svg);
    assert!(svg.contains("width=\"900\"") && svg.contains("height=\"600\""));
    let t = texts(&svg);
    let has = |s: &str| t.iter().any(|(_, c)| c == s);
    assert!(has("Discharge &amp; &lt;jam&gt;"), "escaped title");
    assert!(has("φ0"), "x label");
    let y = t.iter().find(|(_, c)| c == "dn/dt (1/s)").expect("y label");
    assert!(y.0.contains("rotate(-90)"), "y label rotated: {}", y.0);
    for legend in ["mean ± sd", "fit", "band", "bracket"] {
        assert!(has(legend), "legend entry {legend}");
    }
    assert!(
        t.iter().all(|(a, _)| a.contains("textLength=")),
        "widths fixed"
    );
    assert!(
        tags.iter()
            .filter(|n| *n == "polyline" || *n == "path" || *n == "line")
            .count()
            > 10
    );
    assert!(
        tags.iter().any(|n| n == "polygon"),
        "band drawn as a polygon"
    );
    assert!(tags.iter().any(|n| n == "circle"), "markers");
    let names: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary file left: {names:?}");
}

#[test]
fn svg_map_log_axes_and_colour_bar() {
    let dir = scratch("map");
    let mut map = CellMap::from_centres(
        &[0.1, 0.2, 0.3],
        &[1.5, 2.4],
        vec![0.0, 0.5, 1.0, 0.2, f64::NAN, 0.9],
        "P_jam",
    );
    map.range = Some((0.0, 1.0));
    let fig = Figure {
        map: Some(map),
        log_y: true,
        ..Figure::new("map", "φ0", "R").with_series(Series::new(
            "φ_threshold",
            vec![(0.12, 1.5), (0.22, 2.4)],
            Style::Dashed,
        ))
    };
    write_svg(&dir.join("m.svg"), &fig, 900, 600).unwrap();
    write_png(&dir.join("m.png"), &fig, 900, 600).unwrap();
    let svg = fs::read_to_string(dir.join("m.svg")).unwrap();
    check_well_formed(&svg);
    let t = texts(&svg);
    let bar = t
        .iter()
        .find(|(_, c)| c == "P_jam")
        .expect("colour bar title");
    assert!(bar.0.contains("rotate(-90)"));
    for tick in ["0", "0.2", "1"] {
        assert!(t.iter().any(|(_, c)| c == tick), "colour bar tick {tick}");
    }
    // viridis ends and the no-data grey are used as fills
    for fill in ["#440154", "#FDE725", "#E1E1E1"] {
        assert!(svg.to_uppercase().contains(fill), "fill {fill}");
    }
}

#[test]
fn svg_errors_name_the_file_and_write_nothing() {
    let dir = scratch("bad");
    let path = dir.join("bad.svg");
    let bad = Figure {
        log_x: true,
        x_range: Some((0.0, 1.0)),
        ..Figure::default()
    };
    let err = write_svg(&path, &bad, 900, 600).unwrap_err();
    assert!(matches!(err, ReportError::InvalidFigure { .. }), "{err}");
    assert!(
        err.to_string().contains("bad.svg") && err.to_string().contains("log x"),
        "{err}"
    );
    let err = write_svg(&path, &Figure::default(), 0, 600).unwrap_err();
    assert!(matches!(err, ReportError::InvalidSize { .. }));
    let mismatch = Figure::default()
        .with_series(Series::new("a", vec![(1.0, 1.0)], Style::Points).with_x_err(vec![]));
    let err = write_svg(&path, &mismatch, 900, 600).unwrap_err();
    assert!(err.to_string().contains("x error bars"), "{err}");
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
}
