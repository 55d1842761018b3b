//! Time-series figures (PNG and SVG) that render with crates alone.
//!
//! No system font library is touched: the DejaVu Sans font is embedded from
//! the `dejavu` crate, registered with plotters' `ab_glyph` font backend (for
//! text layout) and, for PNG output, rasterised by our own glyph placement
//! (module `text`) so that side bearings and combining marks (q̇, r̃) come out
//! right. Each [`Figure`] becomes one panel (module `draw`); panels are stacked
//! vertically in one file.

mod draw;
mod text;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use plotters::prelude::{IntoDrawingArea, RGBColor};

pub use text::FontError;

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
/// the curves. The x axis is always "t \[s\]".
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

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A picture needs at least one panel.
    #[error("no panels to plot")]
    NoPanels,
    /// Width or panel height under 50 px.
    #[error("image too small: {width}×{height_per_panel} px per panel (need at least 50×50)")]
    TooSmall { width: u32, height_per_panel: u32 },
    /// More than 300 million pixels.
    #[error("image too large: {panels} panels of {width}×{height_per_panel}")]
    TooLarge {
        panels: usize,
        width: u32,
        height_per_panel: u32,
    },
    /// The embedded font could not be used.
    #[error(transparent)]
    Font(#[from] FontError),
    /// plotters refused to draw (its message).
    #[error("plot drawing failed: {0}")]
    Draw(String),
    /// The output file could not be created or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    /// The PNG encoder failed at `stage` (header, data, finish).
    #[error("png {stage} for {}: {source}", path.display())]
    Png {
        stage: &'static str,
        path: PathBuf,
        source: png::EncodingError,
    },
}

/// Writes a PNG (`width` × `height_per_panel * panels.len()` px) with one
/// panel per figure stacked vertically, x axis "t \[s\]".
pub fn write_png(
    path: &Path,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), PlotError> {
    let (w, h) = image_size(panels, width, height_per_panel)?;
    let rgb = render_rgb(panels, width, height_per_panel)?;
    let file = File::create(path).map_err(|source| PlotError::Io {
        action: "create",
        path: path.to_path_buf(),
        source,
    })?;
    let png = |stage| {
        move |source| PlotError::Png {
            stage,
            path: path.to_path_buf(),
            source,
        }
    };
    let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(png("header"))?;
    writer.write_image_data(&rgb).map_err(png("data"))?;
    writer.finish().map_err(png("finish"))
}

/// The same picture as [`write_png`], as SVG. Text is stored as `<text>`
/// (font-family "sans-serif"), laid out with DejaVu Sans metrics.
pub fn write_svg(
    path: &Path,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), PlotError> {
    let svg = render_svg(panels, width, height_per_panel)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Io {
        action: "write",
        path: path.to_path_buf(),
        source,
    })
}

/// Renders the SVG document into a string.
pub fn render_svg(
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<String, PlotError> {
    let size = image_size(panels, width, height_per_panel)?;
    text::fonts()?;
    let mut out = String::new();
    {
        let root = plotters::backend::SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw::draw_all(&root, panels, width, height_per_panel)?;
        root.present().map_err(draw::err)?;
    }
    Ok(out)
}

/// Renders the picture into an RGB buffer (3 bytes a pixel, rows top to
/// bottom, `width` × `height_per_panel * panels.len()` pixels): what
/// [`write_png`] encodes.
pub fn render_rgb(
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<Vec<u8>, PlotError> {
    let (w, h) = image_size(panels, width, height_per_panel)?;
    text::fonts()?;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let backend = plotters::backend::BitMapBackend::with_buffer(&mut buf, (w, h));
        let root = text::TextFix(backend).into_drawing_area();
        draw::draw_all(&root, panels, width, height_per_panel)?;
        root.present().map_err(draw::err)?;
    }
    Ok(buf)
}

fn image_size(
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(u32, u32), PlotError> {
    if panels.is_empty() {
        return Err(PlotError::NoPanels);
    }
    if width < 50 || height_per_panel < 50 {
        return Err(PlotError::TooSmall {
            width,
            height_per_panel,
        });
    }
    let h = u32::try_from(panels.len())
        .ok()
        .and_then(|n| n.checked_mul(height_per_panel))
        .filter(|&h| u64::from(h) * u64::from(width) <= MAX_PIXELS)
        .ok_or(PlotError::TooLarge {
            panels: panels.len(),
            width,
            height_per_panel,
        })?;
    Ok((width, h))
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
}
