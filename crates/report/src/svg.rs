//! SVG text: the [`Label`]s of a figure written as `<text>` elements into the document that
//! plotters' SVG backend drew.
//!
//! Each label is placed exactly where the PNG path rasterises it (same anchor, alignment and
//! baseline from the embedded font's metrics) and carries `textLength` = its width measured with
//! the embedded font, with `lengthAdjust="spacingAndGlyphs"`, so whatever sans-serif font the
//! viewer substitutes, every label spans the same width as in the PNG and the legend box and
//! colour bar fit. The family asked for is DejaVu Sans (the embedded font) with generic
//! fallbacks.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

use crate::text::{line_height, text_width, Align, Label};

/// CSS font family of all SVG text.
pub(crate) const FONT_FAMILY: &str =
    "'DejaVu Sans', 'Bitstream Vera Sans', Verdana, Arial, sans-serif";

/// `s` escaped for XML text and attribute values.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Offset of a box of `extent` px from its anchor (as in the PNG text path).
fn offset(align: Align, extent: f32) -> f32 {
    match align {
        Align::Start => 0.0,
        Align::Center => -(extent / 2.0).floor(),
        Align::End => -extent,
    }
}

fn anchor(align: Align) -> &'static str {
    match align {
        Align::Start => "start",
        Align::Center => "middle",
        Align::End => "end",
    }
}

/// One label as an SVG `<text>` element (empty for empty text).
fn text_element(font: &FontRef<'static>, l: &Label) -> String {
    if l.text.is_empty() || l.size <= 0.0 {
        return String::new();
    }
    let sf = font.as_scaled(PxScale::from(l.size));
    let ascent = sf.ascent();
    let line_h = line_height(font, l.size).ceil();
    // ab_glyph's PxScale is the line height; CSS font-size is the em size
    let em = l.size * font.units_per_em().unwrap_or(2048.0) / font.height_unscaled();
    let width = text_width(font, &l.text, l.size);
    let [r, g, b] = l.color;
    let (x, y) = (l.x as f32, l.y as f32);
    let (tx, ty, rotate) = if l.vertical {
        // the top of the line box faces left; the text runs upwards from the anchor
        (x + offset(l.across, line_h) + ascent, y, " rotate(-90)")
    } else {
        (x, y + offset(l.across, line_h) + ascent, "")
    };
    format!(
        "<text transform=\"translate({tx:.2},{ty:.2}){rotate}\" text-anchor=\"{}\" \
         font-family=\"{FONT_FAMILY}\" font-size=\"{em:.2}\" fill=\"#{r:02x}{g:02x}{b:02x}\" \
         textLength=\"{width:.2}\" lengthAdjust=\"spacingAndGlyphs\">{}</text>\n",
        anchor(l.along),
        xml_escape(&l.text)
    )
}

/// The SVG document `svg` (as plotters wrote it) with `labels` added as `<text>` elements just
/// before its closing `</svg>`.
pub(crate) fn append_labels(
    svg: &str,
    labels: &[Label],
    font: &FontRef<'static>,
) -> Result<String, String> {
    let end = svg
        .rfind("</svg>")
        .ok_or_else(|| "the SVG backend wrote no closing </svg> tag".to_string())?;
    let mut out = String::with_capacity(svg.len() + labels.len() * 240);
    out.push_str(&svg[..end]);
    for l in labels {
        out.push_str(&text_element(font, l));
    }
    out.push_str(&svg[end..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_characters() {
        assert_eq!(xml_escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        assert_eq!(xml_escape("φ₀ ≤ 0.5"), "φ₀ ≤ 0.5");
    }

    #[test]
    fn vertical_labels_are_rotated_and_measured() {
        let font = crate::font::font().unwrap();
        let l = Label {
            text: "p (Pa)".into(),
            x: 20,
            y: 300,
            size: 16.0,
            along: Align::Center,
            across: Align::Start,
            vertical: true,
            color: [0, 0, 0],
        };
        let e = text_element(font, &l);
        assert!(
            e.contains("rotate(-90)") && e.contains("text-anchor=\"middle\""),
            "{e}"
        );
        assert!(
            e.contains("textLength=") && e.contains(">p (Pa)</text>"),
            "{e}"
        );
        let h = text_element(
            font,
            &Label {
                vertical: false,
                ..l
            },
        );
        assert!(!h.contains("rotate"));
    }
}
