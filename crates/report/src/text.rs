//! Text drawn straight into the RGB buffer with `ab_glyph` and the embedded font.
//!
//! plotters' own `ab_glyph` text path drops each glyph's left side bearing (so "cl" reads as
//! "d") and its built-in fallback draws nothing, so every piece of text in a figure (title, axis
//! labels, tick numbers, legend) is laid out by the figure code and rasterised here, after
//! plotters has drawn the lines.

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};

use crate::font;

/// Alignment of a label relative to its anchor, along one direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Align {
    Start,
    Center,
    End,
}

/// One piece of text to draw.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Label {
    pub text: String,
    /// Anchor in pixels.
    pub x: i32,
    pub y: i32,
    /// Font size in pixels (the em height).
    pub size: f32,
    /// Alignment along the text run (for vertical text: Start = text begins at the anchor and
    /// runs upwards).
    pub along: Align,
    /// Alignment across the run (Start = the top of the line box is at the anchor; for vertical
    /// text the top of the line faces left).
    pub across: Align,
    /// Rotated 90° counter-clockwise (reads bottom to top), for the y-axis label.
    pub vertical: bool,
    pub color: [u8; 3],
}

/// Horizontal advance of `text` at `size` px, kerning included.
pub(crate) fn text_width(font: &FontRef<'static>, text: &str, size: f32) -> f32 {
    let sf = font.as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Height of the line box (ascent − descent) at `size` px.
pub(crate) fn line_height(font: &FontRef<'static>, size: f32) -> f32 {
    let sf = font.as_scaled(PxScale::from(size));
    sf.ascent() - sf.descent()
}

/// Coverage of `text` in a `w x h` canvas whose origin is the top-left of the line box,
/// shifted by `PAD` pixels on every side.
struct Coverage {
    w: usize,
    h: usize,
    a: Vec<f32>,
}

const PAD: usize = 2;

fn rasterise(font: &FontRef<'static>, text: &str, size: f32) -> Coverage {
    let sf = font.as_scaled(PxScale::from(size));
    let run_w = text_width(font, text, size);
    let w = run_w.ceil() as usize + 2 * PAD;
    let h = (sf.ascent() - sf.descent()).ceil() as usize + 2 * PAD;
    let mut a = vec![0f32; w * h];
    let mut caret = PAD as f32;
    let baseline = PAD as f32 + sf.ascent();
    let mut prev = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            caret += sf.kern(p, id);
        }
        prev = Some(id);
        let glyph = id.with_scale_and_position(sf.scale(), point(caret, baseline));
        caret += sf.h_advance(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue; // space
        };
        let b = outline.px_bounds();
        let (ox, oy) = (b.min.x as i64, b.min.y as i64);
        outline.draw(|gx, gy, cov| {
            let (x, y) = (ox + i64::from(gx), oy + i64::from(gy));
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                let v = &mut a[y as usize * w + x as usize];
                *v = (*v + cov).min(1.0);
            }
        });
    }
    Coverage { w, h, a }
}

fn offset(align: Align, extent: usize) -> i64 {
    match align {
        Align::Start => 0,
        Align::Center => -(extent as i64) / 2,
        Align::End => -(extent as i64),
    }
}

/// Blend `label` into the `width x height` RGB buffer (pixels outside are dropped).
pub(crate) fn draw_label(
    buf: &mut [u8],
    width: u32,
    height: u32,
    label: &Label,
) -> Result<(), String> {
    if label.text.is_empty() || label.size <= 0.0 {
        return Ok(());
    }
    let font = font::font()?;
    let cov = rasterise(font, &label.text, label.size);
    let (inner_w, inner_h) = (cov.w - 2 * PAD, cov.h - 2 * PAD);
    let (ax, ay) = (i64::from(label.x), i64::from(label.y));
    let (w, h) = (i64::from(width), i64::from(height));
    let mut put = |x: i64, y: i64, a: f32| {
        if a <= 0.0 || x < 0 || y < 0 || x >= w || y >= h {
            return;
        }
        let i = ((y * w + x) * 3) as usize;
        for (k, &c) in label.color.iter().enumerate() {
            let d = f32::from(buf[i + k]);
            buf[i + k] = (d + (f32::from(c) - d) * a).round() as u8;
        }
    };
    let pad = PAD as i64;
    if label.vertical {
        // canvas (u along, v across) -> (left + v, bottom - u)
        let left = ax + offset(label.across, inner_h) - pad;
        let bottom = ay - offset(label.along, inner_w) + pad;
        for v in 0..cov.h {
            for u in 0..cov.w {
                put(left + v as i64, bottom - u as i64, cov.a[v * cov.w + u]);
            }
        }
    } else {
        let left = ax + offset(label.along, inner_w) - pad;
        let top = ay + offset(label.across, inner_h) - pad;
        for v in 0..cov.h {
            for u in 0..cov.w {
                put(left + u as i64, top + v as i64, cov.a[v * cov.w + u]);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ink(buf: &[u8]) -> usize {
        buf.chunks(3).filter(|p| p[0] < 128).count()
    }

    fn bbox(buf: &[u8], w: usize) -> (usize, usize, usize, usize) {
        let mut b = (usize::MAX, usize::MAX, 0, 0);
        for (i, p) in buf.chunks(3).enumerate() {
            if p[0] < 128 {
                let (x, y) = (i % w, i / w);
                b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            }
        }
        b
    }

    fn label(text: &str, vertical: bool) -> Label {
        Label {
            text: text.into(),
            x: 100,
            y: 100,
            size: 20.0,
            along: Align::Center,
            across: Align::Center,
            vertical,
            color: [0, 0, 0],
        }
    }

    #[test]
    fn draws_centred_text_and_rotates_it() {
        let mut h = vec![255u8; 200 * 200 * 3];
        draw_label(&mut h, 200, 200, &label("particles", false)).unwrap();
        let (x0, y0, x1, y1) = bbox(&h, 200);
        assert!(
            x1 - x0 > 60 && y1 - y0 < 25,
            "wide and short: {:?}",
            (x0, y0, x1, y1)
        );
        assert!((x0 + x1) / 2 >= 95 && (x0 + x1) / 2 <= 105);
        let mut v = vec![255u8; 200 * 200 * 3];
        draw_label(&mut v, 200, 200, &label("particles", true)).unwrap();
        let (x0, y0, x1, y1) = bbox(&v, 200);
        assert!(
            y1 - y0 > 60 && x1 - x0 < 25,
            "tall and narrow: {:?}",
            (x0, y0, x1, y1)
        );
        assert_eq!(ink(&h), ink(&v), "rotation keeps every pixel");
    }

    #[test]
    fn glyphs_keep_their_side_bearings() {
        // "cl" must not touch: with bearings dropped the 'l' lands on the 'c'
        let mut buf = vec![255u8; 200 * 200 * 3];
        draw_label(
            &mut buf,
            200,
            200,
            &Label {
                size: 40.0,
                ..label("cl", false)
            },
        )
        .unwrap();
        let (x0, y0, x1, y1) = bbox(&buf, 200);
        let gap_col = (x0..=x1).any(|x| (y0..=y1).all(|y| buf[(y * 200 + x) * 3] >= 128));
        assert!(gap_col, "a blank column separates c and l");
    }

    #[test]
    fn empty_and_offscreen_text_are_harmless() {
        let mut buf = vec![255u8; 10 * 10 * 3];
        draw_label(&mut buf, 10, 10, &label("", false)).unwrap();
        draw_label(
            &mut buf,
            10,
            10,
            &Label {
                x: -500,
                ..label("far away", false)
            },
        )
        .unwrap();
        assert_eq!(ink(&buf), 0);
    }
}
