//! The constraints a verified gain set is held to, one row each with its
//! value, its limit and whether it is met: the table `fj tune` prints and
//! the `constraints` of its JSON (docs/json.md), from one computation.

use super::Verification;
use super::evaluate::{
    CORNER_MARGIN_FRACTION, DELAY_SLACK, MAX_EULER_FACTOR, MAX_SATURATED, TRACKING_BOUND,
};
use crate::check::Verdict;

/// How the text prints a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `{}`.
    Plain,
    /// `{:.N}`.
    Fixed(usize),
    /// `{:.Ne}`.
    Sci(usize),
}

impl Format {
    /// `x` in this format.
    pub fn show(self, x: f64) -> String {
        match self {
            Format::Plain => format!("{x}"),
            Format::Fixed(d) => format!("{x:.d$}"),
            Format::Sci(d) => format!("{x:.d$e}"),
        }
    }
}

/// One constraint of [`Verification::constraints`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Constraint {
    /// A stable name: `euler_factor`, `sampled_radius`,
    /// `continuous_max_re` (1/s), `delay_slack_radius` (a delayed drive
    /// only), `corner_radius`, `clipped_fraction`,
    /// `peak_torque_ratio`, `late_e1` (rad), `corner_late_e1` (rad).
    pub key: &'static str,
    /// The row as the text says it.
    pub what: String,
    /// Its value (∞ for a corner run that stopped).
    pub value: f64,
    /// Its limit.
    pub limit: f64,
    /// True for `value < limit`, false for `value ≤ limit`.
    pub strict: bool,
    /// Met (the stability rows also need a stable verdict).
    pub met: bool,
    /// How the text prints the value.
    #[serde(skip)]
    pub value_format: Format,
    /// How the text prints the limit.
    #[serde(skip)]
    pub limit_format: Format,
}

impl Verification {
    /// Every constraint in the order `fj tune` prints them; `mismatch` is
    /// the half-width S of the corners (for the corner row's words).
    pub fn constraints(&self, mismatch: f64) -> Vec<Constraint> {
        let rho_max = (-self.margin / self.rate_hz).exp();
        let rho_corner = (-CORNER_MARGIN_FRACTION * self.margin / self.rate_hz).exp();
        let w = self.sampled.worst();
        let c = self.continuous.worst();
        let row =
            |key, what: String, value, limit, strict, met, value_format, limit_format| Constraint {
                key,
                what,
                value,
                limit,
                strict,
                met,
                value_format,
                limit_format,
            };
        let mut rows = vec![
            row(
                "euler_factor",
                "observer Euler factor max(l1, l2 + B/J) · dt".into(),
                self.euler,
                MAX_EULER_FACTOR,
                false,
                self.euler <= MAX_EULER_FACTOR,
                Format::Fixed(4),
                Format::Plain,
            ),
            row(
                "sampled_radius",
                format!(
                    "sampled radius, worst of {} times (t = {:.2} s)",
                    self.sampled.times.len(),
                    w.t
                ),
                w.radius,
                rho_max,
                false,
                w.radius <= rho_max && self.sampled.verdict() == Verdict::Stable,
                Format::Fixed(6),
                Format::Fixed(6),
            ),
            row(
                "continuous_max_re",
                format!("continuous slowest mode max Re λ (t = {:.2} s), 1/s", c.t),
                c.max_re,
                -self.margin,
                false,
                c.max_re <= -self.margin && self.continuous.verdict() == Verdict::Stable,
                Format::Fixed(4),
                Format::Fixed(4),
            ),
        ];
        if let Some((rho, t)) = self.delay_slack {
            rows.push(row(
                "delay_slack_radius",
                format!(
                    "sampled radius with the plant's delay {DELAY_SLACK} periods past the told (t = {t:.2} s)"
                ),
                rho,
                1.0,
                true,
                rho < 1.0,
                Format::Fixed(6),
                Format::Plain,
            ));
        }
        if let Some((rho, _)) = self.corner {
            rows.push(row(
                "corner_radius",
                format!(
                    "sampled radius at ±{:.0} % mismatch, worst of 32 corners × 5 times",
                    100.0 * mismatch
                ),
                rho,
                rho_corner,
                false,
                rho <= rho_corner,
                Format::Fixed(6),
                Format::Fixed(6),
            ));
        }
        let clipped = self.run.saturated_fraction();
        rows.push(row(
            "clipped_fraction",
            "scenario at the rate: torque clipped, fraction of samples".into(),
            clipped,
            MAX_SATURATED,
            false,
            self.run.error.is_none() && clipped <= MAX_SATURATED,
            Format::Fixed(4),
            Format::Plain,
        ));
        if let Some(cap) = &self.torque_cap {
            let worst = self
                .run
                .max_u_joint
                .iter()
                .zip(cap)
                .map(|(u, c)| u / c)
                .fold(0.0, f64::max);
            rows.push(row(
                "peak_torque_ratio",
                "no torque limits: peak |u_i| / the starting gains' peak, worst".into(),
                worst,
                1.0,
                false,
                worst <= 1.0,
                Format::Fixed(4),
                Format::Plain,
            ));
        }
        let late = self.run.late_e1();
        rows.push(row(
            "late_e1",
            "scenario at the rate: max |e1_i| over the last quarter, rad".into(),
            late,
            TRACKING_BOUND,
            true,
            self.run.error.is_none() && late < TRACKING_BOUND,
            Format::Sci(4),
            Format::Plain,
        ));
        if !self.corner_runs.is_empty() {
            let worst = self
                .corner_runs
                .iter()
                .map(|(_, run)| {
                    if run.error.is_some() {
                        f64::INFINITY
                    } else {
                        run.late_e1()
                    }
                })
                .fold(0.0, f64::max);
            let failing = self.failing_corner_runs();
            rows.push(row(
                "corner_late_e1",
                format!(
                    "scenario at every corner: worst last-quarter max |e1_i| ({} of {} hold)",
                    self.corner_runs.len() - failing.len(),
                    self.corner_runs.len()
                ),
                worst,
                TRACKING_BOUND,
                true,
                failing.is_empty(),
                Format::Sci(4),
                Format::Plain,
            ));
        }
        rows
    }
}
