//! Figures of merit of a [`Trajectory`].
//!
//! Two kinds of figure:
//!
//! * `|e1|`, `|u|`, `|r̃1|`, `|x̃2|` are Euclidean norms over the joints at
//!   one sample (`|e1| = sqrt(Σᵢ e1ᵢ²)`), then the max (or rms) of that over
//!   the output samples;
//! * the per-joint peaks `max |e1_i|` and `max |u_i|` are the largest
//!   magnitudes of one joint's own value over the output samples (what
//!   sizing an actuator needs). Index i is 0-based here; the table prints
//!   joint i + 1, the model file's `q{i+1}`.
//!
//! Maxima are over the output samples only (every `output_step`, t = 0
//! included), not between them. "Second half" is the samples with
//! t ≥ t_end / 2.
//!
//! The decay rate of |e1| is fitted to its envelope:
//!
//! 1. cut the run into consecutive windows of [`ENVELOPE_WINDOW`] s (a
//!    short last remainder joins the window before it) and take, per window,
//!    the largest |e1| and the time where it occurs;
//! 2. start at the window with the largest envelope value (the transient
//!    peak; the first such window on ties);
//! 3. keep the windows on the upper envelope (whose max no later window
//!    exceeds: the decaying peaks, not the troughs of an oscillation
//!    slower than the window);
//! 4. stop before the first window whose envelope is below 1e-9 of the peak
//!    or zero, or has reached the floor: not above twice the last window's
//!    value, so a steady-state plateau, a noise floor or a tail the run is
//!    too short to resolve is left out;
//! 5. fit ln(envelope) against time by least squares; the rate is −slope
//!    (1/s), `None` when fewer than 3 windows remain.

use std::fmt::Write as _;

use super::trajectory::Trajectory;

/// Window length of the |e1| envelope, s.
pub const ENVELOPE_WINDOW: f64 = 0.25;

/// Figures of merit of one run (see the module docs: norms over joints
/// and per-joint peaks, maxima over the output samples).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// max |e1|, rad.
    pub max_e1: f64,
    /// max |e1| over t ≥ t_end / 2, rad.
    pub max_e1_second_half: f64,
    /// RMS of |e1| over t ≥ t_end / 2, rad.
    pub rms_e1_second_half: f64,
    /// max |u|, N·m.
    pub max_u: f64,
    /// |r̃1| at the last sample, rad/s.
    pub final_r1_tilde: f64,
    /// |x̃2| at the last sample, rad/s.
    pub final_x2_tilde: f64,
    /// Fitted exponential decay rate of |e1|, 1/s (see the module docs);
    /// `None` when too few windows decay. JSON key `decay_rate`.
    #[serde(rename = "decay_rate")]
    pub rate: Option<f64>,
    /// Times of the first and last envelope points of the fit, s
    /// (`(NaN, NaN)` without a fit). JSON key `decay_fit_window`.
    #[serde(rename = "decay_fit_window")]
    pub rate_window: (f64, f64),
    /// Per joint (index 0 = joint 1): max |e1_i| over all samples, rad.
    pub max_e1_joint: Vec<f64>,
    /// Per joint: max |e1_i| over t ≥ t_end / 2, rad.
    pub max_e1_second_half_joint: Vec<f64>,
    /// Per joint: max |u_i| over all samples, N·m.
    pub max_u_joint: Vec<f64>,
    /// Time between the first two output samples, s (NaN with fewer).
    pub output_step: f64,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Per-window (time of max, max) of `y` sampled at `t`.
fn envelope(t: &[f64], y: &[f64], window: f64) -> Vec<(f64, f64)> {
    if t.is_empty() {
        return vec![];
    }
    let t0 = t[0];
    let span = t[t.len() - 1] - t0;
    let nw = ((span / window + 1e-9).floor() as usize).max(1);
    let mut env: Vec<(f64, f64)> = vec![(f64::NAN, f64::NEG_INFINITY); nw];
    for (&tk, &yk) in t.iter().zip(y) {
        let w = (((tk - t0) / window + 1e-9).floor() as usize).min(nw - 1);
        if yk > env[w].1 {
            env[w] = (tk, yk);
        }
    }
    env.retain(|p| p.1.is_finite());
    env
}

/// Least-squares decay rate of the envelope of `y(t)` and the times it spans.
fn fit_rate(t: &[f64], y: &[f64]) -> Option<(f64, (f64, f64))> {
    let env = envelope(t, y, ENVELOPE_WINDOW);
    if env.len() < 3 {
        return None;
    }
    let (p, peak) = env
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |acc, (i, e)| {
            if e.1 > acc.1 { (i, e.1) } else { acc }
        });
    if peak.is_nan() || peak <= 0.0 {
        return None;
    }
    // Upper envelope: windows whose max no later window exceeds.
    let mut smax = vec![f64::NEG_INFINITY; env.len() + 1];
    for w in (0..env.len()).rev() {
        smax[w] = smax[w + 1].max(env[w].1);
    }
    let floor = env[env.len() - 1].1;
    let mut pts = vec![];
    for w in p..env.len() {
        let v = env[w].1;
        if v <= 0.0 || v < 1e-9 * peak || v <= 2.0 * floor {
            break;
        }
        if v >= smax[w + 1] {
            pts.push((env[w].0, v.ln()));
        }
    }
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let tm = pts.iter().map(|p| p.0).sum::<f64>() / m;
    let lm = pts.iter().map(|p| p.1).sum::<f64>() / m;
    let sxx: f64 = pts.iter().map(|p| (p.0 - tm).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - tm) * (p.1 - lm)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    Some((-sxy / sxx, (pts[0].0, pts[pts.len() - 1].0)))
}

impl Summary {
    /// The figures of `tr` (all NaN for an empty trajectory).
    pub fn of(tr: &Trajectory) -> Summary {
        let e: Vec<f64> = tr.e1.iter().map(|v| norm(v)).collect();
        let t_end = tr.t.last().copied().unwrap_or(f64::NAN);
        let half: Vec<f64> =
            tr.t.iter()
                .zip(&e)
                .filter(|(t, _)| **t >= 0.5 * t_end)
                .map(|(_, e)| *e)
                .collect();
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::NAN, f64::max);
        let rms = if half.is_empty() {
            f64::NAN
        } else {
            (half.iter().map(|x| x * x).sum::<f64>() / half.len() as f64).sqrt()
        };
        let fit = fit_rate(&tr.t, &e);
        let peak = |rows: &mut dyn Iterator<Item = &Vec<f64>>| -> Vec<f64> {
            let mut out = vec![f64::NAN; tr.n];
            for row in rows {
                for (o, v) in out.iter_mut().zip(row) {
                    *o = o.max(v.abs());
                }
            }
            out
        };
        Summary {
            max_e1: max(&mut e.iter().copied()),
            max_e1_second_half: max(&mut half.iter().copied()),
            rms_e1_second_half: rms,
            max_u: max(&mut tr.u.iter().map(|v| norm(v))),
            final_r1_tilde: tr.r1_tilde.last().map_or(f64::NAN, |v| norm(v)),
            final_x2_tilde: tr.x2_tilde.last().map_or(f64::NAN, |v| norm(v)),
            rate: fit.map(|f| f.0),
            rate_window: fit.map_or((f64::NAN, f64::NAN), |f| f.1),
            max_e1_joint: peak(&mut tr.e1.iter()),
            max_e1_second_half_joint: peak(
                &mut tr
                    .t
                    .iter()
                    .zip(&tr.e1)
                    .filter(|(t, _)| **t >= 0.5 * t_end)
                    .map(|(_, e)| e),
            ),
            max_u_joint: peak(&mut tr.u.iter()),
            output_step: match tr.t.as_slice() {
                [a, b, ..] => b - a,
                _ => f64::NAN,
            },
        }
    }

    /// An aligned table: quantity, value, unit; the last line says how the
    /// rate was fitted.
    pub fn table(&self) -> String {
        let rows: [(&str, f64, &str); 6] = [
            ("max |e1|", self.max_e1, "rad"),
            ("max |e1|, second half", self.max_e1_second_half, "rad"),
            ("rms |e1|, second half", self.rms_e1_second_half, "rad"),
            ("max |u|", self.max_u, "N·m"),
            ("final |r̃1| (r1 − r̂1)", self.final_r1_tilde, "rad/s"),
            ("final |x̃2| (x2 − x̂2)", self.final_x2_tilde, "rad/s"),
        ];
        let mut s = String::new();
        for (name, v, unit) in rows {
            let _ = writeln!(s, "{:<26}{:>12.4e} {unit}", pad(name, 26), v);
        }
        match self.rate {
            Some(r) => {
                let _ = writeln!(s, "{:<26}{:>12.4} 1/s", pad("decay rate of |e1|", 26), r);
                let _ = writeln!(
                    s,
                    "  (−slope of a least-squares fit of ln max|e1| over {ENVELOPE_WINDOW} s windows, upper envelope, t = {:.2}…{:.2} s)",
                    self.rate_window.0, self.rate_window.1
                );
            }
            None => {
                let _ = writeln!(s, "{:<26}{:>12} 1/s", pad("decay rate of |e1|", 26), "n/a");
                let _ = writeln!(
                    s,
                    "  (fewer than 3 decaying {ENVELOPE_WINDOW} s windows of max|e1|)"
                );
            }
        }
        let every = if self.output_step.is_finite() {
            format!(", every {} s", self.output_step)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  (|·|: Euclidean norm over the joints; max and rms over the output samples{every})"
        );
        let _ = writeln!(
            s,
            "{:<26}{:>12}{:>14}{:>14}",
            "per joint (peaks)", "max |e1_i|", "2nd half", "max |u_i|"
        );
        let get = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let joints = self
            .max_e1_joint
            .len()
            .max(self.max_e1_second_half_joint.len())
            .max(self.max_u_joint.len());
        for i in 0..joints {
            let _ = writeln!(
                s,
                "{:<26}{:>12.4e}{:>14.4e}{:>14.4e}",
                format!("  joint {} (q{})", i + 1, i + 1),
                get(&self.max_e1_joint, i),
                get(&self.max_e1_second_half_joint, i),
                get(&self.max_u_joint, i),
            );
        }
        let _ = writeln!(s, "{:<26}{:>12}{:>14}{:>14}", "", "rad", "rad", "N·m");
        s
    }
}

/// `name` padded with spaces to `width` characters (not bytes: the labels
/// hold combining marks and non-ASCII letters).
fn pad(name: &str, width: usize) -> String {
    let chars = name.chars().filter(|c| !is_combining(*c)).count();
    let mut s = name.to_string();
    for _ in chars..width {
        s.push(' ');
    }
    s
}

fn is_combining(c: char) -> bool {
    ('\u{0300}'..='\u{036f}').contains(&c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(t: &[f64], e: &[f64]) -> Trajectory {
        let rows = |f: &dyn Fn(usize) -> f64| -> Vec<Vec<f64>> {
            (0..t.len()).map(|k| vec![f(k)]).collect()
        };
        Trajectory {
            n: 1,
            t: t.to_vec(),
            q1: rows(&|k| e[k]),
            dq1: rows(&|_| 0.0),
            x1: rows(&|_| 0.0),
            x2: rows(&|_| 0.0),
            q1d: rows(&|_| 0.0),
            q1d_dot: rows(&|_| 0.0),
            e1: rows(&|k| e[k]),
            u: rows(&|k| 2.0 * e[k]),
            p1: rows(&|_| 0.0),
            p2: rows(&|_| 0.0),
            r1_tilde: rows(&|_| 0.0),
            x2_tilde: rows(&|_| 0.0),
            stats: Default::default(),
            interpreted: false,
        }
    }

    #[test]
    fn fits_a_decaying_oscillation_and_stops_at_the_floor() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
        // 0.3 e^{−1.5 t} cos(7 t) plus a floor of 1e-6.
        let e: Vec<f64> = t
            .iter()
            .map(|t| 0.3 * (-1.5 * t).exp() * (7.0 * t).cos() + 1e-6 * (3.0 * t).sin())
            .collect();
        let s = Summary::of(&traj(&t, &e));
        let r = s.rate.unwrap();
        assert!((r - 1.5).abs() < 0.1, "rate {r}");
        assert!(s.rate_window.0 < 0.3);
        // ln(0.3/1e-6)/1.5 ≈ 8.4 s to the floor.
        assert!(
            s.rate_window.1 > 6.0 && s.rate_window.1 < 9.0,
            "{:?}",
            s.rate_window
        );
        assert!((s.max_e1 - 0.3).abs() < 1e-12);
        assert!((s.max_u - 0.6).abs() < 1e-12);
        let table = s.table();
        assert!(table.contains("decay rate of |e1|"), "{table}");
        eprintln!("{table}");
        // Values end in the same display column.
        for l in table.lines().take(6) {
            let shown: Vec<char> = l.chars().filter(|c| !is_combining(*c)).collect();
            assert!(shown[37].is_ascii_digit(), "{l:?}");
            assert_eq!(shown[38], ' ', "{l:?}");
        }
    }

    #[test]
    fn per_joint_peaks_are_each_joints_own_magnitude() {
        // Two joints: e1 = (−0.3 cos t, 0.4 sin t), u = (5 sin t, −2) over
        // t = 0…10 s: the norms mix the joints, the peaks do not.
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
        let mut tr = traj(&t, &vec![0.0; t.len()]);
        tr.n = 2;
        tr.e1 = t
            .iter()
            .map(|t| vec![-0.3 * t.cos() * (-t).exp(), 0.4 * t.sin() * (-t).exp()])
            .collect();
        tr.u = t.iter().map(|t| vec![5.0 * t.sin(), -2.0]).collect();
        let s = Summary::of(&tr);
        assert_eq!(s.max_e1_joint[0], 0.3);
        let e2 = (0..=1000)
            .map(|k| 0.4 * (k as f64 * 0.01).sin() * (-(k as f64) * 0.01).exp())
            .fold(0.0, f64::max);
        assert_eq!(s.max_e1_joint[1], e2);
        assert!(
            (e2 - 0.4 * (0.25 * std::f64::consts::PI).sin() * (-0.25 * std::f64::consts::PI).exp())
                .abs()
                < 1e-4
        );
        // Second half: t ≥ 5 s.
        let late = (500..=1000)
            .map(|k| (0.3 * (k as f64 * 0.01).cos() * (-(k as f64) * 0.01).exp()).abs())
            .fold(0.0, f64::max);
        assert!(late > 5e-4 && late < 1e-3, "{late}");
        assert_eq!(s.max_e1_second_half_joint[0], late);
        assert_eq!(s.max_u_joint, [5.0 * (1.57f64).sin(), 2.0]);
        // |u| at the sample of the largest 5 sin t is sqrt(25 sin² + 4).
        assert!((s.max_u - (25.0 * (1.57f64).sin().powi(2) + 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.output_step, 0.01);
        let table = s.table();
        assert!(table.contains("joint 1 (q1)"), "{table}");
        assert!(table.contains("joint 2 (q2)"), "{table}");
        assert!(table.contains("output samples, every 0.01 s)"), "{table}");
    }

    #[test]
    fn no_rate_without_decay() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
        let e: Vec<f64> = t.iter().map(|t| 0.1 * (3.0 * t).sin()).collect();
        let s = Summary::of(&traj(&t, &e));
        assert_eq!(s.rate, None);
        assert!(s.table().contains("n/a"));
    }

    #[test]
    fn stops_before_one_part_in_a_billion() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
        let e: Vec<f64> = t.iter().map(|t| (-5.0 * t).exp()).collect();
        let s = Summary::of(&traj(&t, &e));
        assert!((s.rate.unwrap() - 5.0).abs() < 1e-6);
        // e^{−5t} < 1e-9 after t ≈ 4.14 s.
        assert!(s.rate_window.1 <= 4.15, "{:?}", s.rate_window);
        assert_eq!(s.rate_window.0, 0.0);
    }
}
