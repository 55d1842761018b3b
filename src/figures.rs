//! The paper's figures from a simulated run (section 4): link position
//! tracking, link velocity tracking and applied torque for every joint
//! (Figs 1–3 for one link, 5–9 for two links), and Fig. 4, the comparison of
//! the linear and the nonlinear link velocity observer.

use std::path::{Path, PathBuf};

use crate::plot::{Figure, LineStyle, PlotError, Series, write_png};
use fjsim::Trajectory;

/// Width of every figure, px.
pub const WIDTH: u32 = 900;
/// Height of one panel, px.
pub const PANEL_HEIGHT: u32 = 320;
/// The torque figure's second panel starts here, s.
pub const TRANSIENT: f64 = 0.5;

fn column(rows: &[Vec<f64>], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

struct Columns {
    q1: Vec<f64>,
    q1d: Vec<f64>,
    e1: Vec<f64>,
    dq1: Vec<f64>,
    q1d_dot: Vec<f64>,
    de1: Vec<f64>,
    u: Vec<f64>,
}

fn columns(tr: &Trajectory, i: usize) -> Columns {
    let dq1 = column(&tr.dq1, i);
    let q1d_dot = column(&tr.q1d_dot, i);
    let de1 = dq1.iter().zip(&q1d_dot).map(|(a, b)| a - b).collect();
    Columns {
        q1: column(&tr.q1, i),
        q1d: column(&tr.q1d, i),
        e1: column(&tr.e1, i),
        dq1,
        q1d_dot,
        de1,
        u: column(&tr.u, i),
    }
}

fn series<'a>(label: &str, t: &'a [f64], y: &'a [f64], style: LineStyle) -> Series<'a> {
    Series {
        label: label.to_string(),
        t,
        y,
        style,
    }
}

/// Writes `<dir>/<model>_position.png`, `_velocity.png` and `_torque.png`
/// (one panel per joint in each) and returns the paths.
pub fn write_run_figures(
    dir: &Path,
    model: &str,
    tr: &Trajectory,
    note: Option<&str>,
) -> Result<Vec<PathBuf>, PlotError> {
    let cols: Vec<Columns> = (0..tr.n).map(|i| columns(tr, i)).collect();
    let t = &tr.t;
    let joint = |i: usize| {
        if tr.n == 1 {
            String::new()
        } else {
            format!(" of joint {}", i + 1)
        }
    };
    let note = note.map(str::to_string);
    let position: Vec<Figure> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| Figure {
            title: format!("Tracking performance of link position{} (dotted: q1d; solid: q1; dashed: q1 − q1d)", joint(i)),
            y_label: "rad".into(),
            series: vec![
                series("q1d", t, &c.q1d, LineStyle::Dotted),
                series("q1", t, &c.q1, LineStyle::Solid),
                series("q1 − q1d", t, &c.e1, LineStyle::Dashed),
            ],
            note: note.clone(),
        })
        .collect();
    let velocity: Vec<Figure> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| Figure {
            title: format!("Tracking performance of link velocity{} (dotted: q1d_dot; solid: dq1; dashed: dq1 − q1d_dot)", joint(i)),
            y_label: "rad/s".into(),
            series: vec![
                series("q1d_dot", t, &c.q1d_dot, LineStyle::Dotted),
                series("dq1", t, &c.dq1, LineStyle::Solid),
                series("dq1 − q1d_dot", t, &c.de1, LineStyle::Dashed),
            ],
            note: note.clone(),
        })
        .collect();
    let torque: Vec<Figure> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| Figure {
            title: format!(
                "Applied actuator torque u{}",
                if tr.n == 1 {
                    String::new()
                } else {
                    format!("{}", i + 1)
                }
            ),
            y_label: "N·m".into(),
            series: vec![series(&format!("u{}", i + 1), t, &c.u, LineStyle::Solid)],
            note: note.clone(),
        })
        .collect();
    // The start transient can dwarf the rest (two_link: |u| ≈ 5e5 N·m in the
    // first milliseconds): a second panel per joint shows u after it.
    let skip =
        tr.t.iter()
            .position(|&x| x >= TRANSIENT)
            .unwrap_or(tr.t.len());
    let torque_detail: Vec<Figure> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| Figure {
            title: format!(
                "Applied actuator torque u{} for t ≥ {TRANSIENT} s (after the start transient)",
                if tr.n == 1 {
                    String::new()
                } else {
                    format!("{}", i + 1)
                }
            ),
            y_label: "N·m".into(),
            series: vec![series(
                &format!("u{}", i + 1),
                &t[skip..],
                &c.u[skip..],
                LineStyle::Solid,
            )],
            note: note.clone(),
        })
        .collect();
    // A run that ends before the transient is over (one that stopped
    // early) has nothing to show in the second panel: leave it out.
    let detail = skip < tr.t.len();
    let torque: Vec<Figure> = torque
        .into_iter()
        .zip(torque_detail)
        .flat_map(|(a, b)| if detail { vec![a, b] } else { vec![a] })
        .collect();
    let mut out = Vec::new();
    for (suffix, panels) in [
        ("position", position),
        ("velocity", velocity),
        ("torque", torque),
    ] {
        let path = dir.join(format!("{model}_{suffix}.png"));
        write_png(&path, &panels, WIDTH, PANEL_HEIGHT)?;
        out.push(path);
    }
    Ok(out)
}

/// Fig. 4: e1 under several link velocity observers (the paper: linear
/// solid, nonlinear dotted), one panel per joint; writes
/// `<dir>/<model>_observers.png`.
pub fn write_observer_comparison(
    dir: &Path,
    model: &str,
    runs: &[(&str, &Trajectory, LineStyle)],
    kd: f64,
) -> Result<PathBuf, PlotError> {
    let n = runs.first().map_or(0, |r| r.1.n);
    let cols: Vec<Vec<Vec<f64>>> = runs
        .iter()
        .map(|(_, tr, _)| (0..n).map(|i| column(&tr.e1, i)).collect())
        .collect();
    let logs: Vec<Vec<Vec<f64>>> = cols
        .iter()
        .map(|c| {
            c.iter()
                .map(|v| v.iter().map(|x| x.abs().log10()).collect())
                .collect()
        })
        .collect();
    let log_panels: Vec<Figure> = (0..n)
        .map(|i| Figure {
            title: format!(
                "The same on a log scale: log10 |e1|{}",
                if n == 1 {
                    String::new()
                } else {
                    format!(" of joint {}", i + 1)
                }
            ),
            y_label: "log10 |e1|".into(),
            series: runs
                .iter()
                .zip(&logs)
                .map(|((label, tr, style), c)| series(label, &tr.t, &c[i], *style))
                .collect(),
            note: None,
        })
        .collect();
    let panels: Vec<Figure> = (0..n)
        .map(|i| Figure {
            title: format!(
                "Tracking error of link position{}, kd = {kd} (dotted: nonlinear observer; solid: linear observer)",
                if n == 1 { String::new() } else { format!(" of joint {}", i + 1) }
            ),
            y_label: "e1 [rad]".into(),
            series: runs
                .iter()
                .zip(&cols)
                .map(|((label, tr, style), c)| series(label, &tr.t, &c[i], *style))
                .collect(),
            note: Some("the nonlinear observer's extra term uses r̃1 = r1 − r̂1, which needs the true link velocity: it exists only in simulation".into()),
        })
        .collect();
    let panels: Vec<Figure> = panels.into_iter().chain(log_panels).collect();
    let path = dir.join(format!("{model}_observers.png"));
    write_png(&path, &panels, WIDTH, PANEL_HEIGHT)?;
    Ok(path)
}
