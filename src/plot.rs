//! Time-series figures (PNG and SVG) that render with crates alone.
//!
//! No system font library is touched: the DejaVu Sans font is embedded from
//! the `dejavu` crate, registered with plotters' `ab_glyph` font backend (for
//! text layout) and, for PNG output, rasterised by our own glyph placement
//! ([`TextFix`]) so that side bearings and combining marks (q̇, r̃) come out
//! right.  Each [`Figure`] becomes one panel; panels are stacked vertically
//! in one file.

use std::error::Error;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, Glyph, GlyphId, PxScale, Rect, ScaleFont, point};
use plotters::coord::Shift;
use plotters::element::{Circle, DashedPathElement, Text};
use plotters::prelude::{
    ChartBuilder, Color, DrawingArea, DrawingAreaErrorKind, IntoDrawingArea, RGBColor,
    SeriesLabelPosition, ShapeStyle, TextStyle, WHITE,
};
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// How a series' line is drawn (as in the paper's captions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    #[default]
    Solid,
    Dotted,
    Dashed,
}

/// One curve `y(t)`. Points where `t` or `y` is not finite (or beyond
/// ±1e300, which the axis code cannot span) are skipped and the line is
/// broken there; if the slices differ in length the extra tail of
/// the longer one is ignored.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    pub label: String,
    pub t: &'a [f64],
    pub y: &'a [f64],
    pub style: LineStyle,
}

/// One panel: a title, an optional small note under it, a y-axis label and
/// the curves. The x axis is always "t [s]".
#[derive(Debug, Clone)]
pub struct Figure<'a> {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
    pub note: Option<String>,
}

/// Line colours, in series order (cycled).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Family name under which the embedded font is registered with plotters.
const FAMILY: &str = "sans-serif";
/// Refuse images bigger than this many pixels (about 1 GB of RGB).
const MAX_PIXELS: u64 = 300_000_000;

type BoxError = Box<dyn Error + Send + Sync>;

/// Writes a PNG (`width` × `height_per_panel * panels.len()` px) with one
/// panel per figure stacked vertically, x axis "t [s]".
pub fn write_png(
    path: &Path,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), String> {
    let (w, h) = image_size(panels, width, height_per_panel)?;
    let rgb = render_rgb(panels, width, height_per_panel)?;
    let file = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc
        .write_header()
        .map_err(|e| format!("png header for {}: {e}", path.display()))?;
    writer
        .write_image_data(&rgb)
        .map_err(|e| format!("png data for {}: {e}", path.display()))?;
    writer
        .finish()
        .map_err(|e| format!("png finish for {}: {e}", path.display()))
}

/// The same picture as [`write_png`], as SVG. Text is stored as `<text>`
/// (font-family "sans-serif"), laid out with DejaVu Sans metrics.
pub fn write_svg(
    path: &Path,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), String> {
    let svg = render_svg(panels, width, height_per_panel)?;
    std::fs::write(path, svg).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Renders the SVG document into a string.
pub fn render_svg(panels: &[Figure], width: u32, height_per_panel: u32) -> Result<String, String> {
    let size = image_size(panels, width, height_per_panel)?;
    fonts()?;
    let mut out = String::new();
    {
        let root = plotters::backend::SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw_all(&root, panels, width, height_per_panel)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// Renders the picture into an RGB buffer (3 bytes a pixel, rows top to
/// bottom, `width` × `height_per_panel * panels.len()` pixels): what
/// [`write_png`] encodes.
pub fn render_rgb(panels: &[Figure], width: u32, height_per_panel: u32) -> Result<Vec<u8>, String> {
    let (w, h) = image_size(panels, width, height_per_panel)?;
    fonts()?;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let backend = plotters::backend::BitMapBackend::with_buffer(&mut buf, (w, h));
        let root = TextFix(backend).into_drawing_area();
        draw_all(&root, panels, width, height_per_panel)?;
        root.present().map_err(err)?;
    }
    Ok(buf)
}

fn image_size(panels: &[Figure], width: u32, height_per_panel: u32) -> Result<(u32, u32), String> {
    if panels.is_empty() {
        return Err("no panels to plot".into());
    }
    if width < 50 || height_per_panel < 50 {
        return Err(format!(
            "image too small: {width}×{height_per_panel} px per panel (need at least 50×50)"
        ));
    }
    let h = u32::try_from(panels.len())
        .ok()
        .and_then(|n| n.checked_mul(height_per_panel))
        .filter(|&h| u64::from(h) * u64::from(width) <= MAX_PIXELS)
        .ok_or_else(|| {
            format!(
                "image too large: {} panels of {width}×{height_per_panel}",
                panels.len()
            )
        })?;
    Ok((width, h))
}

fn err<E: Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    format!("plot drawing failed: {e}")
}

// ---------------------------------------------------------------- fonts ----

struct Fonts {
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

/// Parses the embedded fonts once and registers them with plotters.
fn fonts() -> Result<&'static Fonts, String> {
    static FONTS: OnceLock<Result<Fonts, String>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let regular_bytes = dejavu::sans::regular();
            let bold_bytes = dejavu::sans::bold();
            let bad = |_| "embedded DejaVu Sans font is invalid".to_string();
            let regular = FontRef::try_from_slice(regular_bytes).map_err(bad)?;
            let bold = FontRef::try_from_slice(bold_bytes).map_err(bad)?;
            plotters::style::register_font(FAMILY, FontStyle::Normal, regular_bytes)
                .map_err(|_| "cannot register DejaVu Sans with plotters".to_string())?;
            plotters::style::register_font(FAMILY, FontStyle::Bold, bold_bytes)
                .map_err(|_| "cannot register DejaVu Sans Bold with plotters".to_string())?;
            Ok(Fonts { regular, bold })
        })
        .as_ref()
        .map_err(Clone::clone)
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
fn text_width(text: &str, px: f64, bold: bool) -> f64 {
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
struct TextFix<B>(B);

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
            .map_err(|e| DrawingErrorKind::FontError(BoxError::from(e)))?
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
            .map_err(|e| DrawingErrorKind::FontError(BoxError::from(e)))?
            .pick(style.style());
        let laid = layout(font, style.size() as f32, text);
        Ok((laid.width.ceil() as u32, laid.height.ceil() as u32))
    }
}

// -------------------------------------------------------------- drawing ----

/// Largest magnitude that is plotted: a range spanning ±f64::MAX overflows
/// to an infinite width, on which plotters' tick search never ends.
const MAX_ABS: f64 = 1e300;

fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_ABS
}

/// Plottable points of a series, split into runs at the other values.
fn finite_runs(s: &Series) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&t, &y) in s.t.iter().zip(s.y.iter()) {
        if plottable(t) && plottable(y) {
            cur.push((t, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Data range of the plottable values, widened by `margin` (fraction of the
/// span) and never empty.
fn axis_range(values: impl Iterator<Item = f64>, margin: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|&v| plottable(v)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let mag = lo.abs().max(hi.abs());
    if span <= mag * 1e-12 || span == 0.0 {
        let pad = if mag > 0.0 { mag * 0.05 } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = span * margin;
    (lo - pad, hi + pad)
}

/// Tick label text for an axis spanning `lo..hi`: enough decimals for
/// ~8 ticks, scientific notation for very large or small magnitudes, a true
/// minus sign and no "-0".
fn tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let mag = lo.abs().max(hi.abs());
    let step = ((hi - lo) / 8.0).max(f64::MIN_POSITIVE);
    let sci = !(1e-3..1e6).contains(&mag);
    let step_exp = step.log10().floor();
    let decimals = (-step.log10()).ceil().clamp(0.0, 12.0) as usize;
    move |v: &f64| {
        // Tick values come out of float arithmetic: snap "-1e-20" to 0.
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        let text = if sci && v != 0.0 {
            // Significant digits down to the tick step's decade.
            let digits = (v.abs().log10().floor() - step_exp).clamp(0.0, 15.0) as usize;
            format!("{:.*e}", digits, v)
        } else {
            format!("{:.*}", decimals, v)
        };
        match text.strip_prefix('-') {
            Some(rest) if rest.chars().any(|c| c.is_ascii_digit() && c != '0') => {
                format!("\u{2212}{rest}")
            }
            Some(rest) => rest.to_string(),
            None => text,
        }
    }
}

/// (dash length, gap) in pixels for a line style.
fn dash_pattern(style: LineStyle, s: f64) -> (f64, f64) {
    match style {
        LineStyle::Solid => (1e9, 1.0),
        LineStyle::Dashed => (10.0 * s, 6.0 * s),
        LineStyle::Dotted => ((2.0 * s).max(1.0), (4.0 * s).max(2.0)),
    }
}

fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let s = (f64::from(width) / 900.0)
        .min(f64::from(height_per_panel) / 420.0)
        .clamp(0.5, 4.0);
    let areas = root.split_evenly((panels.len(), 1));
    for (area, fig) in areas.iter().zip(panels) {
        draw_panel(area, fig, s)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    s: f64,
) -> Result<(), String> {
    let (w, _h) = area.dim_in_pixel();
    let max_text_w = f64::from(w) - 20.0 * s;
    // Shrink a long title or note to fit the panel width.
    let fit = |text: &str, px: f64, bold: bool| {
        let tw = text_width(text, px, bold);
        if tw > max_text_w && tw > 0.0 {
            (px * max_text_w / tw).max(6.0)
        } else {
            px
        }
    };

    let pad = 6.0 * s;
    let title_px = fit(&fig.title, 19.0 * s, true);
    let note = fig.note.as_deref().filter(|n| !n.trim().is_empty());
    let note_px = note.map_or(0.0, |n| fit(n, 14.0 * s, false));
    let mut header_h = pad;
    if !fig.title.is_empty() {
        header_h += title_px * 1.25;
    }
    if note.is_some() {
        header_h += note_px * 1.3;
    }
    let (header, body) = area.split_vertically(header_h.round() as u32);
    let cx = (w / 2) as i32;
    let mut y = pad;
    if !fig.title.is_empty() {
        let style = TextStyle::from((FAMILY, title_px, FontStyle::Bold))
            .color(&RGBColor(20, 20, 20))
            .pos(Pos::new(HPos::Center, VPos::Top));
        header
            .draw(&Text::new(fig.title.clone(), (cx, y as i32), style))
            .map_err(err)?;
        y += title_px * 1.25;
    }
    if let Some(n) = note {
        let style = TextStyle::from((FAMILY, note_px))
            .color(&RGBColor(90, 90, 90))
            .pos(Pos::new(HPos::Center, VPos::Top));
        header
            .draw(&Text::new(n.to_string(), (cx, y as i32), style))
            .map_err(err)?;
    }

    let runs: Vec<Vec<Vec<(f64, f64)>>> = fig.series.iter().map(finite_runs).collect();
    let pts = || runs.iter().flatten().flatten();
    let (x0, x1) = axis_range(pts().map(|p| p.0), 0.0);
    let (y0, y1) = axis_range(pts().map(|p| p.1), 0.05);

    let x_fmt = tick_formatter(x0, x1);
    let y_fmt = tick_formatter(y0, y1);
    let tick_px = 13.0 * s;
    let desc_px = 15.0 * s;
    let mut chart = ChartBuilder::on(&body)
        .margin_top((4.0 * s) as u32)
        .margin_bottom((4.0 * s) as u32)
        .margin_left((6.0 * s) as u32)
        .margin_right((18.0 * s) as u32)
        .x_label_area_size((42.0 * s) as u32)
        .y_label_area_size((78.0 * s) as u32)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(fig.y_label.as_str())
        .label_style((FAMILY, tick_px))
        .axis_desc_style((FAMILY, desc_px))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .axis_style(RGBColor(60, 60, 60))
        .x_labels(10)
        .y_labels(8)
        .max_light_lines(1)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .draw()
        .map_err(err)?;

    let stroke = ((2.0 * s).round() as u32).max(1);
    let legend_len = (28.0 * s) as i32;
    let mut any_label = false;
    for (i, (series, runs)) in fig.series.iter().zip(&runs).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line: ShapeStyle = Color::stroke_width(&color, stroke);
        let (dash, gap) = dash_pattern(series.style, s);
        for run in runs {
            if run.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        run[0],
                        stroke + 1,
                        color.filled(),
                    )))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(
                        run.iter().copied(),
                        dash,
                        gap,
                        line,
                    )))
                    .map_err(err)?;
            }
        }
        if !series.label.is_empty() {
            any_label = true;
            // An empty series that only carries the legend entry.
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())
                .map_err(err)?
                .label(series.label.clone())
                .legend(move |(lx, ly)| {
                    DashedPathElement::new(vec![(lx, ly), (lx + legend_len, ly)], dash, gap, line)
                });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin((8.0 * s) as u32)
            .legend_area_size(legend_len + (8.0 * s) as i32)
            .label_font((FAMILY, 14.0 * s))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fj-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    struct Data {
        t: Vec<f64>,
        sin: Vec<f64>,
        cos: Vec<f64>,
        diff: Vec<f64>,
    }

    fn data() -> Data {
        let t: Vec<f64> = (0..=2000).map(|i| f64::from(i) * 0.005).collect();
        let sin: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let cos: Vec<f64> = t.iter().map(|t| (t * 1.3).cos()).collect();
        let diff = sin.iter().zip(&cos).map(|(a, b)| 0.3 * (a - b)).collect();
        Data { t, sin, cos, diff }
    }

    fn two_panels(d: &Data) -> Vec<Figure<'_>> {
        vec![
            Figure {
                title:
                    "Figure 1: Tracking of link position (dotted: q₁d; solid: q₁; dashed: q₁ − q₁d)"
                        .into(),
                y_label: "q₁ [rad]".into(),
                note: Some("r̃₁ needs the true velocity q̇₁: simulation only".into()),
                series: vec![
                    Series {
                        label: "q₁d".into(),
                        t: &d.t,
                        y: &d.sin,
                        style: LineStyle::Dotted,
                    },
                    Series {
                        label: "q₁".into(),
                        t: &d.t,
                        y: &d.cos,
                        style: LineStyle::Solid,
                    },
                    Series {
                        label: "q₁ − q₁d".into(),
                        t: &d.t,
                        y: &d.diff,
                        style: LineStyle::Dashed,
                    },
                ],
            },
            Figure {
                title: "Figure 9 (below): u₂".into(),
                y_label: "u₂ [N·m]".into(),
                note: None,
                series: vec![Series {
                    label: "u₂".into(),
                    t: &d.t,
                    y: &d.diff,
                    style: LineStyle::Solid,
                }],
            },
        ]
    }

    fn count_colour(rgb: &[u8], c: RGBColor) -> usize {
        rgb.chunks_exact(3)
            .filter(|p| p[0] == c.0 && p[1] == c.1 && p[2] == c.2)
            .count()
    }

    #[test]
    fn png_two_panels_is_valid_and_not_blank() {
        let d = data();
        let panels = two_panels(&d);
        let (w, hp) = (900u32, 420u32);
        let path = tmp("two_panels.png");
        write_png(&path, &panels, w, hp).unwrap();

        let bytes = std::fs::read(&path).unwrap();
        assert!(
            bytes.len() > 8 * 1024,
            "PNG suspiciously small: {} bytes",
            bytes.len()
        );
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
        assert_eq!((be(16), be(20)), (w, 2 * hp));

        // The file decodes to exactly the in-memory rendering.
        let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes))
            .read_info()
            .unwrap();
        let mut decoded = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut decoded).unwrap();
        assert_eq!((info.width, info.height), (w, 2 * hp));
        let rgb = render_rgb(&panels, w, hp).unwrap();
        assert_eq!(&decoded[..info.buffer_size()], &rgb[..]);

        let px = rgb.len() / 3;
        let non_white = rgb
            .chunks_exact(3)
            .filter(|p| p.iter().any(|&v| v < 250))
            .count();
        let frac = non_white as f64 / px as f64;
        assert!((0.02..0.6).contains(&frac), "non-white fraction {frac}");
        for (i, c) in PALETTE.iter().take(3).enumerate() {
            let n = count_colour(&rgb, *c);
            assert!(n > 300, "series {i} colour {c:?}: only {n} pixels");
        }
        // The lower panel has one series: its colour appears in the lower half.
        let lower = &rgb[rgb.len() / 2..];
        assert!(count_colour(lower, PALETTE[0]) > 300);
        assert_eq!(count_colour(lower, PALETTE[1]), 0);
    }

    #[test]
    fn svg_has_text_and_lines() {
        let d = data();
        let panels = two_panels(&d);
        let path = tmp("two_panels.svg");
        write_svg(&path, &panels, 900, 420).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("q₁ − q₁d"));
        assert!(svg.contains("t [s]"));
        assert!(svg.contains("r̃₁ needs the true velocity"));
        assert!(svg.matches("<polyline").count() > 50, "dashes expected");
    }

    #[test]
    fn nan_empty_and_constant_series_do_not_panic() {
        let t: Vec<f64> = (0..100).map(f64::from).collect();
        let mut y: Vec<f64> = t.iter().map(|t| t * t).collect();
        y[10] = f64::NAN;
        y[11] = f64::INFINITY;
        y[50] = f64::NEG_INFINITY;
        y[52] = f64::NAN; // leaves the single point y[51]
        let constant = vec![3.0; 100];
        let nan = vec![f64::NAN; 100];
        let short = [1.0, 2.0];
        let cases = vec![
            Figure {
                title: "with gaps".into(),
                y_label: "y".into(),
                note: Some(String::new()),
                series: vec![
                    Series {
                        label: "gaps".into(),
                        t: &t,
                        y: &y,
                        style: LineStyle::Dashed,
                    },
                    Series {
                        label: "const".into(),
                        t: &t,
                        y: &constant,
                        style: LineStyle::Dotted,
                    },
                    Series {
                        label: "all NaN".into(),
                        t: &t,
                        y: &nan,
                        style: LineStyle::Solid,
                    },
                    Series {
                        label: "short".into(),
                        t: &t,
                        y: &short,
                        style: LineStyle::Solid,
                    },
                ],
            },
            Figure {
                title: String::new(),
                y_label: String::new(),
                note: None,
                series: vec![],
            },
            Figure {
                title: "only empty / NaN".into(),
                y_label: "y".into(),
                note: None,
                series: vec![
                    Series {
                        label: String::new(),
                        t: &[],
                        y: &[],
                        style: LineStyle::Solid,
                    },
                    Series {
                        label: "nan".into(),
                        t: &t,
                        y: &nan,
                        style: LineStyle::Dotted,
                    },
                ],
            },
            Figure {
                title: "constant zero".into(),
                y_label: "y".into(),
                note: None,
                series: vec![Series {
                    label: "0".into(),
                    t: &t[..1],
                    y: &[0.0],
                    style: LineStyle::Solid,
                }],
            },
            Figure {
                title: "huge".into(),
                y_label: "y".into(),
                note: None,
                series: vec![Series {
                    label: "±max".into(),
                    t: &t[..4],
                    y: &[f64::MAX, -f64::MAX, 1e300, -1e300],
                    style: LineStyle::Solid,
                }],
            },
        ];
        let rgb = render_rgb(&cases, 600, 300).unwrap();
        assert_eq!(rgb.len(), 600 * 300 * 5 * 3);
        write_png(&tmp("robust.png"), &cases, 600, 300).unwrap();
        write_svg(&tmp("robust.svg"), &cases, 600, 300).unwrap();

        assert!(render_rgb(&[], 600, 300).is_err());
        assert!(render_rgb(&cases, 0, 300).is_err());
        assert!(render_rgb(&cases, 600, u32::MAX).is_err());
        assert!(write_png(Path::new("/nonexistent-dir/x.png"), &cases, 600, 300).is_err());
    }

    #[test]
    fn ranges_and_runs() {
        assert_eq!(axis_range([].into_iter(), 0.05), (0.0, 1.0));
        assert_eq!(axis_range([f64::NAN].into_iter(), 0.05), (0.0, 1.0));
        assert_eq!(axis_range([0.0, 0.0].into_iter(), 0.05), (-1.0, 1.0));
        let (a, b) = axis_range([2.0, 2.0].into_iter(), 0.05);
        assert!(a < 2.0 && b > 2.0);
        let (a, b) = axis_range([0.0, 10.0, f64::NAN].into_iter(), 0.05);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        let s = Series {
            label: String::new(),
            t: &[0.0, 1.0, 2.0, 3.0, 4.0],
            y: &y,
            style: LineStyle::Solid,
        };
        assert_eq!(
            finite_runs(&s),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
        let f = tick_formatter(-0.6, 0.6);
        assert_eq!(
            (f(&-0.0), f(&-0.2), f(&0.4)),
            ("0.0".into(), "\u{2212}0.2".into(), "0.4".into())
        );
        let f = tick_formatter(0.0, 10.0);
        assert_eq!(f(&2.0), "2");
        let f = tick_formatter(-1e300, 1e300);
        assert_eq!(f(&5e299), "5e299");
        let f = tick_formatter(-1.2e-4, 1.2e-4);
        assert_eq!(
            (f(&1.5e-4), f(&1e-4), f(&-5e-5)),
            ("1.5e-4".into(), "1.0e-4".into(), "\u{2212}5e-5".into())
        );
    }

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
