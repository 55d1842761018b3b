//! One figure panel drawn with plotters: title and note, axes and ticks,
//! the series (broken at non-finite points, dashed or dotted) and a legend.

use plotters::coord::Shift;
use plotters::element::{Circle, DashedPathElement, Text};
use plotters::prelude::{
    ChartBuilder, Color, DrawingArea, DrawingAreaErrorKind, RGBColor, SeriesLabelPosition,
    ShapeStyle, TextStyle, WHITE,
};
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::DrawingBackend;

use super::text::text_width;
use super::{FAMILY, Figure, LineStyle, PALETTE, PlotError, Series};

/// plotters' error as a [`PlotError`] (its message: the backend's error
/// type differs between backends).
pub(super) fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(e.to_string())
}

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

pub(super) fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Figure],
    width: u32,
    height_per_panel: u32,
) -> Result<(), PlotError> {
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
) -> Result<(), PlotError> {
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
}
