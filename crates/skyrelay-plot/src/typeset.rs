//! Text for the raster figures, set with the embedded font's metrics.
//!
//! plotters' own raster text path places every glyph's ink at the pen
//! position, dropping the glyph's left side bearing ("work sp ace",
//! "tim e"). [`Typeset`] wraps a raster backend and sets text itself: each
//! glyph at its pen position plus side bearing, the pen advanced by the
//! glyph's advance width and the pair's kerning, at sub-pixel positions,
//! the baseline at the font's ascent below the top of the line box. All
//! other drawing goes to the wrapped backend unchanged. (SVG keeps text as
//! text; the viewer sets it.)
//!
//! Sizes follow plotters' convention: a text of size `s` px has a line box
//! `s` px high (the font's ascent minus descent), so the figures' layouts
//! are unchanged.

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};
use plotters::prelude::DrawingBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind};
use std::sync::OnceLock;

/// The embedded font, parsed once.
fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(crate::style::FONT)
            .unwrap_or_else(|_| unreachable!("the embedded font is a valid TrueType file"))
    })
}

/// One line of text, laid out at a pixel size.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Line {
    /// Each glyph and its pen position (px from the line's start).
    pub glyphs: Vec<(GlyphId, f32)>,
    /// The advance of the whole line (px).
    pub width: f32,
    /// The baseline's depth below the top of the line box (px).
    pub ascent: f32,
    /// The line box's height (px): ascent minus descent.
    pub height: f32,
    /// The size (px).
    pub scale: PxScale,
}

/// Lays out `text` at `size` px: advances and kerning from the font.
pub(crate) fn layout(text: &str, size: f32) -> Line {
    let scale = PxScale::from(size);
    let f = font().as_scaled(scale);
    let mut glyphs = Vec::with_capacity(text.len());
    let mut pen = 0.0;
    let mut prev: Option<GlyphId> = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        glyphs.push((id, pen));
        pen += f.h_advance(id);
        prev = Some(id);
    }
    Line { glyphs, width: pen, ascent: f.ascent(), height: f.height(), scale }
}

/// Whether the embedded font has a glyph for every character of `text`.
#[cfg(test)]
fn covers(text: &str) -> bool {
    text.chars().all(|c| c.is_whitespace() || font().glyph_id(c).0 != 0)
}

/// The pixels of `line` with the top-left of its line box at `(x0, y0)`
/// (px, may be fractional): `(x, y, coverage)`.
pub(crate) fn rasterize(line: &Line, (x0, y0): (f32, f32), mut pixel: impl FnMut(i32, i32, f32)) {
    for &(id, pen) in &line.glyphs {
        let glyph = id.with_scale_and_position(line.scale, point(x0 + pen, y0 + line.ascent));
        if let Some(outline) = font().outline_glyph(glyph) {
            let min = outline.px_bounds().min;
            outline.draw(|x, y, c| pixel(min.x as i32 + x as i32, min.y as i32 + y as i32, c));
        }
    }
}

/// A raster backend whose text is set by `layout` and `rasterize` (the
/// module documentation says how).
pub struct Typeset<B> {
    inner: B,
}

impl<B: DrawingBackend> Typeset<B> {
    /// Wraps `inner`.
    pub fn new(inner: B) -> Self {
        Typeset { inner }
    }
}

impl<B: DrawingBackend> DrawingBackend for Typeset<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, p: BackendCoord, color: BackendColor) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_pixel(p, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_rect(a, b, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        let line = layout(text, style.size() as f32);
        Ok((line.width.ceil() as u32, line.height.ceil() as u32))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let line = layout(text, style.size() as f32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * line.width,
            HPos::Right => -line.width,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -0.5 * line.height,
            VPos::Bottom => -line.height,
        };
        // Set unrotated about the anchor, then turned about it.
        let mut ink = Vec::new();
        rasterize(&line, (dx, dy), |x, y, c| ink.push((x, y, c)));
        let rotate = style.transform();
        let (w, h) = self.get_size();
        for (x, y, c) in ink {
            let (x, y) = rotate.transform(x, y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if c > 0.0 && x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                let alpha = color.alpha * f64::from(c.min(1.0));
                self.inner.draw_pixel((x, y), BackendColor { alpha, rgb: color.rgb })?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    /// Renders `text` at `size` px black on white, top-left at (10, 10),
    /// and returns the greyscale image (0 white, 255 black) and its width.
    fn render(text: &str, size: u32) -> (Vec<u8>, usize) {
        let (w, h) = (40 + (text.len() as u32) * size, 2 * size + 20);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            crate::style::register_font();
            let root = Typeset::new(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            root.draw(&Text::new(text.to_string(), (10, 10), crate::style::text(size, BLACK))).unwrap();
            root.present().unwrap();
        }
        (buf.chunks(3).map(|p| 255 - p[0]).collect(), w as usize)
    }

    /// The columns holding ink (any pixel darker than a quarter).
    fn ink_columns(img: &[u8], w: usize) -> Vec<bool> {
        let mut cols = vec![false; w];
        for (k, &v) in img.iter().enumerate() {
            if v > 64 {
                cols[k % w] = true;
            }
        }
        cols
    }

    /// The expected ink of each glyph of `text` at `size` from the font's
    /// unscaled metrics alone (advance widths, kerning, side bearings,
    /// outline bounds), not through [`layout`]: `(left, right)` px from
    /// the start of the line.
    fn expected_glyph_spans(text: &str, size: f32) -> Vec<(f32, f32)> {
        let f = font();
        let k = size / f.height_unscaled();
        let mut pen = 0.0;
        let mut prev = None;
        let mut spans = Vec::new();
        for c in text.chars() {
            let id = f.glyph_id(c);
            if let Some(p) = prev {
                pen += k * f.kern_unscaled(p, id);
            }
            if let Some(b) = f.outline(id).map(|o| o.bounds) {
                spans.push((pen + k * b.min.x, pen + k * b.max.x));
            }
            pen += k * f.h_advance_unscaled(id);
            prev = Some(id);
        }
        spans
    }

    /// The coverage (0-1) of each pixel of `text` at `size` px drawn from
    /// (10, 10), from [`expected_glyph_spans`]' placement.
    fn reference_image(text: &str, size: f32, w: usize, h: usize) -> Vec<f32> {
        let f = font();
        let k = size / f.height_unscaled();
        let scale = PxScale::from(size);
        let mut img = vec![0.0f32; w * h];
        let (mut pen, mut prev) = (0.0, None);
        for c in text.chars() {
            let id = f.glyph_id(c);
            if let Some(p) = prev {
                pen += k * f.kern_unscaled(p, id);
            }
            let at = point(10.0 + pen, 10.0 + k * f.ascent_unscaled());
            if let Some(o) = f.outline_glyph(id.with_scale_and_position(scale, at)) {
                let min = o.px_bounds().min;
                o.draw(|x, y, c| {
                    let (x, y) = (min.x as i32 + x as i32, min.y as i32 + y as i32);
                    let v = &mut img[y as usize * w + x as usize];
                    *v = 1.0 - (1.0 - *v) * (1.0 - c.min(1.0));
                });
            }
            pen += k * f.h_advance_unscaled(id);
            prev = Some(id);
        }
        img
    }

    #[test]
    fn glyphs_sit_where_the_fonts_metrics_put_them() {
        // The strings that were mis-set in the figures, and some pairs
        // that kern.
        for text in ["workspace bounds", "obstacle", "pose, FOV", "time t (s)", "target pending", "AVATAR Wo To"] {
            for size in [14u32, 15, 24] {
                let (img, w) = render(text, size);
                let cols = ink_columns(&img, w);
                let spans = expected_glyph_spans(text, size as f32);
                let left = cols.iter().position(|&c| c).unwrap() as f32 - 10.0;
                let right = cols.iter().rposition(|&c| c).unwrap() as f32 + 1.0 - 10.0;
                let (lo, hi) = (spans[0].0, spans.last().unwrap().1);
                assert!((left - lo).abs() <= 1.0, "{text:?} at {size}: ink starts at {left}, font says {lo}");
                assert!((right - hi).abs() <= 1.0, "{text:?} at {size}: ink ends at {right}, font says {hi}");
                // Every pixel as the font's outlines, placed by the
                // metrics alone, cover it (blended as the backend does).
                let reference = reference_image(text, size as f32, w, img.len() / w);
                let worst =
                    img.iter().zip(&reference).map(|(&a, &b)| (f32::from(a) / 255.0 - b).abs()).fold(0.0, f32::max);
                assert!(worst < 0.02, "{text:?} at {size}: a pixel differs from the font's outlines by {worst}");
            }
        }
    }

    #[test]
    fn the_text_size_estimate_is_the_laid_out_advance() {
        let line = layout("workspace bounds", 15.0);
        let mut pixel = [0u8; 3];
        let backend = Typeset::new(BitMapBackend::with_buffer(&mut pixel, (1, 1)));
        crate::style::register_font();
        let size = backend.estimate_text_size("workspace bounds", &crate::style::text(15, BLACK)).unwrap();
        assert_eq!(size, (line.width.ceil() as u32, line.height.ceil() as u32));
        assert!(line.width > 100.0 && line.width < 130.0, "{}", line.width);
    }

    #[test]
    fn rotated_text_turns_about_its_anchor() {
        // An upright label (as the y axis's) covers a column, not a row.
        let (w, h) = (100u32, 200u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            crate::style::register_font();
            let root = Typeset::new(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            let style = crate::style::text(16, BLACK).transform(FontTransform::Rotate270);
            root.draw(&Text::new("reward", (50, 150), style)).unwrap();
            root.present().unwrap();
        }
        let ink: Vec<(usize, usize)> = buf
            .chunks(3)
            .enumerate()
            .filter(|(_, p)| p[0] < 128)
            .map(|(k, _)| (k % w as usize, k / w as usize))
            .collect();
        let (x0, x1) = (ink.iter().map(|p| p.0).min().unwrap(), ink.iter().map(|p| p.0).max().unwrap());
        let (y0, y1) = (ink.iter().map(|p| p.1).min().unwrap(), ink.iter().map(|p| p.1).max().unwrap());
        assert!(y1 - y0 > 2 * (x1 - x0), "columns {x0}..{x1}, rows {y0}..{y1}");
        assert!(y1 <= 150 && x0 >= 50, "drawn up and to the right of the anchor");
    }

    #[test]
    fn the_font_has_the_symbols_the_figures_use() {
        for s in [
            "\u{3c1}\u{1d63}",
            "\u{3d2}(q\u{1d63}, u\u{1d63})",
            "\u{3b4}\u{1d63}",
            "\u{3b7}",
            "\u{3bb}\u{2082}",
            "max\u{1d62}",
            "\u{b7}\u{2014}",
        ] {
            assert!(covers(s), "{s:?}");
        }
    }
}
