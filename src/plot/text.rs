//! Text for the PNG backend: the embedded DejaVu Sans, our own glyph
//! layout (kerning, side bearings, combining marks centred over their base)
//! and [`TextFix`], a pixel backend wrapper that draws text with it.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, Glyph, GlyphId, PxScale, Rect, ScaleFont, point};
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

use super::FAMILY;

pub(super) struct Fonts {
    regular: FontRef<'static>,
    bold: FontRef<'static>,
}

impl Fonts {
    fn pick(&self, style: FontStyle) -> &FontRef<'static> {
        match style {
            FontStyle::Bold => &self.bold,
            _ => &self.regular,
        }
    }
}

/// Why the embedded font cannot be used (a broken build of fj, not bad
/// input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FontError {
    /// ab_glyph cannot parse the embedded DejaVu Sans.
    #[error("embedded DejaVu Sans font is invalid")]
    Invalid,
    /// plotters refused to register the font (`" Bold"` for the bold face).
    #[error("cannot register DejaVu Sans{0} with plotters")]
    Register(&'static str),
}

/// Parses the embedded fonts once and registers them with plotters.
pub(super) fn fonts() -> Result<&'static Fonts, FontError> {
    static FONTS: OnceLock<Result<Fonts, FontError>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let regular_bytes = dejavu::sans::regular();
            let bold_bytes = dejavu::sans::bold();
            let bad = |_| FontError::Invalid;
            let regular = FontRef::try_from_slice(regular_bytes).map_err(bad)?;
            let bold = FontRef::try_from_slice(bold_bytes).map_err(bad)?;
            plotters::style::register_font(FAMILY, FontStyle::Normal, regular_bytes)
                .map_err(|_| FontError::Register(""))?;
            plotters::style::register_font(FAMILY, FontStyle::Bold, bold_bytes)
                .map_err(|_| FontError::Register(" Bold"))?;
            Ok(Fonts { regular, bold })
        })
        .as_ref()
        .map_err(|e| *e)
}

/// Combining diacritical marks (drawn over the preceding glyph).
fn is_combining(c: char) -> bool {
    matches!(c as u32,
        0x0300..=0x036F | 0x1AB0..=0x1AFF | 0x1DC0..=0x1DFF | 0x20D0..=0x20FF | 0xFE20..=0xFE2F)
}

/// Glyphs of one line of text, positioned in a box whose top-left corner is
/// (0, 0); the baseline is at `y = ascent`.
struct Laid {
    glyphs: Vec<Glyph>,
    width: f32,
    height: f32,
}

fn union(a: Rect, b: Rect) -> Rect {
    Rect {
        min: point(a.min.x.min(b.min.x), a.min.y.min(b.min.y)),
        max: point(a.max.x.max(b.max.x), a.max.y.max(b.max.y)),
    }
}

fn layout(font: &FontRef<'static>, px: f32, text: &str) -> Laid {
    let scale = PxScale::from(px.max(1.0));
    let sf = font.as_scaled(scale);
    let ascent = sf.ascent();
    let mut pen = 0.0f32;
    let mut prev: Option<GlyphId> = None;
    // Ink bounds of the current base glyph together with its marks so far.
    let mut cluster: Option<Rect> = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        if c == '\n' || c == '\r' {
            continue;
        }
        let id = sf.glyph_id(c);
        if is_combining(c) {
            let mut g = id.with_scale_and_position(scale, point(pen, ascent));
            if let (Some(base), Some(mark)) = (cluster, font.outline_glyph(g.clone())) {
                let mb = mark.px_bounds();
                // Centre the mark horizontally over the base's ink ...
                let dx = (base.min.x + base.max.x - mb.min.x - mb.max.x) / 2.0;
                // ... and keep it clear of tall bases (capitals, digits, marks).
                let gap = 0.06 * px;
                let centre_y = (mb.min.y + mb.max.y) / 2.0;
                let dy = if centre_y < ascent - 0.3 * px {
                    (base.min.y - gap - mb.max.y).min(0.0)
                } else if centre_y > ascent {
                    (base.max.y + gap - mb.min.y).max(0.0)
                } else {
                    0.0
                };
                g.position = point(pen + dx, ascent + dy);
                let moved = Rect {
                    min: point(mb.min.x + dx, mb.min.y + dy),
                    max: point(mb.max.x + dx, mb.max.y + dy),
                };
                cluster = Some(union(base, moved));
            }
            glyphs.push(g);
            continue;
        }
        if let Some(p) = prev {
            pen += sf.kern(p, id);
        }
        let g = id.with_scale_and_position(scale, point(pen, ascent));
        cluster = font.outline_glyph(g.clone()).map(|o| o.px_bounds());
        pen += sf.h_advance(id);
        prev = Some(id);
        glyphs.push(g);
    }
    Laid {
        glyphs,
        width: pen.max(0.0),
        height: ascent - sf.descent(),
    }
}

/// Width in pixels of `text` at `px` (regular or bold).
pub(super) fn text_width(text: &str, px: f64, bold: bool) -> f64 {
    match fonts() {
        Ok(f) => {
            let font = if bold { &f.bold } else { &f.regular };
            f64::from(layout(font, px as f32, text).width)
        }
        Err(_) => 0.6 * px * text.chars().count() as f64,
    }
}

/// Wraps a pixel backend and draws text with our own glyph placement
/// (plotters' ab_glyph path drops side bearings and misplaces combining
/// marks). Everything else is passed through.
pub(super) struct TextFix<B>(pub(super) B);

impl<B: DrawingBackend> DrawingBackend for TextFix<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha <= 0.0 || text.is_empty() {
            return Ok(());
        }
        let font = fonts()
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?
            .pick(style.style());
        let laid = layout(font, style.size() as f32, text);
        let (w, h) = (laid.width.round() as i32, laid.height.round() as i32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Center => -w / 2,
            HPos::Right => -w,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -h / 2,
            VPos::Bottom => -h,
        };
        let trans = style.transform();
        let mut pixels: Vec<(i32, i32, f32)> = Vec::new();
        for g in laid.glyphs {
            if let Some(o) = font.outline_glyph(g) {
                let b = o.px_bounds();
                let (x0, y0) = (b.min.x as i32, b.min.y as i32);
                o.draw(|x, y, c| {
                    if c > 0.0 {
                        pixels.push((x0 + x as i32, y0 + y as i32, c.min(1.0)));
                    }
                });
            }
        }
        let (iw, ih) = self.get_size();
        for (x, y, c) in pixels {
            let (x, y) = trans.transform(x + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && y >= 0 && (x as u32) < iw && (y as u32) < ih {
                let alpha = color.alpha * f64::from(c);
                self.0.draw_pixel(
                    (x, y),
                    BackendColor {
                        alpha,
                        rgb: color.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let font = fonts()
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?
            .pick(style.style());
        let laid = layout(font, style.size() as f32, text);
        Ok((laid.width.ceil() as u32, laid.height.ceil() as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combining_mark_sits_over_its_base() {
        let f = fonts().unwrap();
        let plain = layout(&f.regular, 40.0, "q");
        let dotted = layout(&f.regular, 40.0, "q\u{307}");
        assert_eq!(plain.width, dotted.width, "a mark adds no advance");
        let base = f
            .regular
            .outline_glyph(dotted.glyphs[0].clone())
            .unwrap()
            .px_bounds();
        let mark = f
            .regular
            .outline_glyph(dotted.glyphs[1].clone())
            .unwrap()
            .px_bounds();
        assert!(mark.min.x >= base.min.x - 1.0 && mark.max.x <= base.max.x + 1.0);
        assert!(mark.max.y <= base.min.y + 1.0, "dot above the q");
    }
}
