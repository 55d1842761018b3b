//! Adaptive Dormand–Prince 5(4) with first-same-as-last stages.

#![allow(clippy::needless_range_loop)] // stage updates read best as indexed sums

use super::{IntegrateError, Stats, state_ok};

/// Settings of [`Dp5`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DpOptions {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step size.
    pub h_max: f64,
    /// First step size; `None` picks one (Hairer–Nørsett–Wanner's
    /// starting-step heuristic, two extra evaluations).
    pub h_init: Option<f64>,
    /// Most steps (accepted plus rejected) in one [`Dp5::integrate`] call.
    pub max_steps: usize,
    /// A state beyond this magnitude counts as divergence.
    pub max_abs: f64,
}

impl Default for DpOptions {
    /// rtol 1e-8, atol 1e-10, no step limit, automatic first step,
    /// 1 000 000 steps per call, no magnitude limit.
    fn default() -> Self {
        DpOptions {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: f64::INFINITY,
            h_init: None,
            max_steps: 1_000_000,
            max_abs: f64::INFINITY,
        }
    }
}

// Dormand–Prince 5(4) tableau (Dormand & Prince 1980; Hairer–Nørsett–Wanner
// I, table 5.2). The 5th-order weights B equal the last row of A, which makes
// the method "first same as last" (FSAL).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;

/// Adaptive Dormand–Prince 5(4) with FSAL.
///
/// Error norm of a step: `sqrt(mean_i (err_i / (atol + rtol·max(|x_i|, |x_new,i|)))²)`;
/// the step is accepted when it is ≤ 1. The next step is
/// `h·clamp(0.9·norm^(−1/5), 0.2, 5)`, not larger than `h` right after a
/// rejection, and never above `h_max`; a rejected step is retried with the
/// smaller size. A trial step whose stages are not finite counts as rejected
/// (factor 0.2); if that drives the step size to underflow the error is
/// [`IntegrateError::Diverged`].
///
/// The derivative at the end of an accepted step is kept as the first stage
/// of the next step, also across [`Dp5::integrate`] calls; call
/// [`Dp5::restart`] when the right-hand side changes discontinuously between
/// calls (the sampled-data simulator does at every controller sample).
#[derive(Clone, Debug)]
pub struct Dp5 {
    /// Settings.
    pub opts: DpOptions,
    /// Work done so far.
    pub stats: Stats,
    k: [Vec<f64>; 7],
    y: Vec<f64>,
    x_new: Vec<f64>,
    /// k[0] holds f(t_fsal, x) from the last accepted step.
    fsal: Option<f64>,
    /// Step-size proposal carried to the next step (unclipped).
    h: Option<f64>,
}

impl Dp5 {
    /// A solver for states of length `n`.
    pub fn new(n: usize, opts: DpOptions) -> Self {
        Dp5 {
            opts,
            stats: Stats::default(),
            k: core::array::from_fn(|_| vec![0.0; n]),
            y: vec![0.0; n],
            x_new: vec![0.0; n],
            fsal: None,
            h: None,
        }
    }

    /// Forgets the stored derivative (FSAL) so that the next step
    /// evaluates `f` afresh; the step-size proposal is kept.
    pub fn restart(&mut self) {
        self.fsal = None;
    }

    fn check_opts(&self) -> Result<(), &'static str> {
        let o = &self.opts;
        if !(o.rtol.is_finite() && o.rtol >= 0.0 && o.atol.is_finite() && o.atol >= 0.0) {
            return Err("tolerances must be finite and ≥ 0");
        }
        if o.rtol == 0.0 && o.atol == 0.0 {
            return Err("rtol and atol cannot both be 0");
        }
        if o.h_max.is_nan() || o.h_max <= 0.0 {
            return Err("h_max must be > 0");
        }
        if let Some(h) = o.h_init
            && !(h.is_finite() && h > 0.0)
        {
            return Err("h_init must be finite and > 0");
        }
        Ok(())
    }

    fn weight(&self, a: f64, b: f64) -> f64 {
        self.opts.atol + self.opts.rtol * a.abs().max(b.abs())
    }

    /// RMS of `v / (atol + rtol·|x|)`.
    fn norm(&self, v: &[f64], x: &[f64]) -> f64 {
        if v.is_empty() {
            return 0.0;
        }
        let s: f64 = v
            .iter()
            .zip(x)
            .map(|(v, x)| {
                let w = v / self.weight(*x, *x);
                w * w
            })
            .sum();
        (s / v.len() as f64).sqrt()
    }

    /// Starting step (Hairer–Nørsett–Wanner I, II.4), with k[0] = f(t, x).
    fn initial_step<F, E>(
        &mut self,
        f: &mut F,
        t: f64,
        x: &[f64],
        span: f64,
    ) -> Result<f64, IntegrateError<E>>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        let d0 = self.norm(x, x);
        let d1 = self.norm(&self.k[0], x);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 || !d1.is_finite() {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(span).min(self.opts.h_max);
        for i in 0..x.len() {
            self.y[i] = x[i] + h0 * self.k[0][i];
        }
        f(t + h0, &self.y, &mut self.k[1]).map_err(IntegrateError::Rhs)?;
        self.stats.evaluations += 1;
        let mut diff = vec![0.0; x.len()];
        for (i, d) in diff.iter_mut().enumerate() {
            *d = (self.k[1][i] - self.k[0][i]) / h0;
        }
        let d2 = self.norm(&diff, x);
        let dm = d1.max(d2);
        let h1 = if !dm.is_finite() {
            h0 * 1e-3
        } else if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(1.0 / 5.0)
        };
        Ok((100.0 * h0).min(h1).min(self.opts.h_max))
    }

    /// Advances `x` from `*t` to `t_end` (≥ `*t`); on success `*t == t_end`
    /// exactly. On error `x` and `*t` hold the last accepted state.
    pub fn integrate<F, E>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError<E>>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        self.check_opts().map_err(IntegrateError::BadArgument)?;
        if !(t_end.is_finite() && t.is_finite() && t_end >= *t) {
            return Err(IntegrateError::BadArgument("t_end must be finite and ≥ t"));
        }
        let n = x.len();
        if self.y.len() != n {
            *self = Dp5::new(n, self.opts);
        }
        if t_end == *t {
            return Ok(());
        }
        if !state_ok(x, self.opts.max_abs) {
            return Err(IntegrateError::Diverged { t: *t });
        }
        if self.fsal != Some(*t) {
            f(*t, x, &mut self.k[0]).map_err(IntegrateError::Rhs)?;
            self.stats.evaluations += 1;
            self.fsal = Some(*t);
        }
        let mut h = match (self.h, self.opts.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => self.initial_step(f, *t, x, t_end - *t)?,
        }
        .min(self.opts.h_max);
        let mut steps = 0usize;
        let mut last_rejected = false;
        let mut last_nonfinite = false;
        loop {
            let remaining = t_end - *t;
            if remaining <= 0.0 {
                break;
            }
            if steps >= self.opts.max_steps {
                self.h = Some(h);
                return Err(IntegrateError::TooManySteps { t: *t });
            }
            steps += 1;
            // Clip the step to land on t_end; a step within 1 % of the
            // remainder takes all of it (no sliver step after it).
            let last = h * 1.01 >= remaining;
            let hs = if last { remaining } else { h };
            let min_h = 16.0 * f64::EPSILON * t.abs().max(t_end.abs()).max(1e-300);
            if hs < min_h {
                self.h = Some(h);
                return Err(if last_nonfinite {
                    IntegrateError::Diverged { t: *t }
                } else {
                    IntegrateError::StepSizeUnderflow { t: *t, h: hs }
                });
            }
            self.stage_step(f, *t, x, hs)?;
            self.stats.evaluations += 6;
            // Error norm of the step.
            let mut s = 0.0;
            for i in 0..n {
                let e = hs
                    * (E1 * self.k[0][i]
                        + E3 * self.k[2][i]
                        + E4 * self.k[3][i]
                        + E5 * self.k[4][i]
                        + E6 * self.k[5][i]
                        + E7 * self.k[6][i]);
                let w = e / self.weight(x[i], self.x_new[i]);
                s += w * w;
            }
            let err = if n == 0 { 0.0 } else { (s / n as f64).sqrt() };
            let finite = err.is_finite() && self.x_new.iter().all(|v| v.is_finite());
            if finite && err <= 1.0 {
                self.stats.accepted += 1;
                let t_new = if last { t_end } else { *t + hs };
                x.copy_from_slice(&self.x_new);
                self.k.swap(0, 6);
                self.fsal = Some(t_new);
                *t = t_new;
                if !state_ok(x, self.opts.max_abs) {
                    self.h = Some(h);
                    return Err(IntegrateError::Diverged { t: t_new });
                }
                let mut fac = if err == 0.0 {
                    FAC_MAX
                } else {
                    (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, FAC_MAX)
                };
                if last_rejected {
                    fac = fac.min(1.0);
                }
                // A final step clipped short says little about h: keep the
                // earlier proposal unless this step asks for less.
                let mut proposal = hs * fac;
                if last && fac >= 1.0 {
                    proposal = proposal.max(h);
                }
                h = proposal.min(self.opts.h_max);
                last_rejected = false;
                last_nonfinite = false;
            } else {
                self.stats.rejected += 1;
                let fac = if finite {
                    (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, 1.0)
                } else {
                    FAC_MIN
                };
                h = hs * fac;
                last_rejected = true;
                last_nonfinite = !finite;
            }
        }
        self.h = Some(h);
        *t = t_end;
        Ok(())
    }

    /// Stages 2..7 of one step of size h from (t, x) with k[0] = f(t, x);
    /// writes the 5th-order result into x_new and k[6] = f(t + h, x_new).
    fn stage_step<F, E>(
        &mut self,
        f: &mut F,
        t: f64,
        x: &[f64],
        h: f64,
    ) -> Result<(), IntegrateError<E>>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
    {
        let n = x.len();
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let y = &mut self.y;
        for i in 0..n {
            y[i] = x[i] + h * A21 * k1[i];
        }
        f(t + C2 * h, y, k2).map_err(IntegrateError::Rhs)?;
        for i in 0..n {
            y[i] = x[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(t + C3 * h, y, k3).map_err(IntegrateError::Rhs)?;
        for i in 0..n {
            y[i] = x[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(t + C4 * h, y, k4).map_err(IntegrateError::Rhs)?;
        for i in 0..n {
            y[i] = x[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(t + C5 * h, y, k5).map_err(IntegrateError::Rhs)?;
        for i in 0..n {
            y[i] = x[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        f(t + h, y, k6).map_err(IntegrateError::Rhs)?;
        let xn = &mut self.x_new;
        for i in 0..n {
            xn[i] = x[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        }
        f(t + h, xn, k7).map_err(IntegrateError::Rhs)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::problems::{decay, oscillator};
    use super::*;

    fn dp(rtol: f64, atol: f64) -> Dp5 {
        Dp5::new(
            2,
            DpOptions {
                rtol,
                atol,
                ..DpOptions::default()
            },
        )
    }

    /// Max error of the oscillator x(0) = (1, 0) against cos 3t, −3 sin 3t,
    /// sampled at every 0.1 s up to t = 10.
    fn oscillator_error(s: &mut Dp5) -> f64 {
        let mut x = [1.0, 0.0];
        let mut t = 0.0;
        let mut worst = 0.0f64;
        for k in 1..=100 {
            let te = k as f64 * 0.1;
            s.integrate(&mut oscillator, &mut t, &mut x, te).unwrap();
            assert_eq!(t, te);
            worst = worst
                .max((x[0] - (3.0 * te).cos()).abs())
                .max((x[1] + 3.0 * (3.0 * te).sin()).abs() / 3.0);
        }
        worst
    }

    #[test]
    fn dp5_exponential_decay() {
        let mut s = Dp5::new(1, DpOptions::default());
        let mut x = [1.0];
        let mut t = 0.0;
        for k in 1..=50 {
            let te = k as f64 * 0.1;
            s.integrate(&mut decay, &mut t, &mut x, te).unwrap();
            assert_eq!(t, te, "lands on output times exactly");
            let exact = (-2.0 * te).exp();
            assert!(
                (x[0] - exact).abs() < 1e-8 * exact + 1e-10,
                "t={te}: {} vs {exact}",
                x[0]
            );
        }
        assert!(s.stats.accepted > 0);
        assert!(s.stats.evaluations >= 6 * (s.stats.accepted + s.stats.rejected));
    }

    #[test]
    fn dp5_harmonic_oscillator_to_tolerance() {
        let mut s = dp(1e-9, 1e-12);
        let e = oscillator_error(&mut s);
        // Global error over 30 radians with local tolerance 1e-9.
        assert!(e < 1e-7, "error {e}");
    }

    #[test]
    fn dp5_error_scales_with_tolerance() {
        let mut errs = vec![];
        for tol in [1e-5, 1e-7, 1e-9, 1e-11] {
            let mut s = dp(tol, tol);
            let e = oscillator_error(&mut s);
            eprintln!(
                "tol {tol:e}: error {e:e}, {} accepted, {} rejected, {} evaluations",
                s.stats.accepted, s.stats.rejected, s.stats.evaluations
            );
            // Measured error / tol: 2.0, 7.1, 8.2, 8.7 for tol 1e-5 … 1e-11.
            assert!(e < 100.0 * tol && e > 0.1 * tol, "tol {tol}: error {e}");
            errs.push(e);
        }
        // Each 100× tighter tolerance gives an error at least 20× smaller
        // (measured 28×, 87×, 95×).
        for w in errs.windows(2) {
            assert!(w[1] < w[0] / 20.0, "{:?}", errs);
        }
    }

    #[test]
    fn dp5_rejects_and_retries() {
        // A too-large first step must be rejected and retried.
        let mut s = Dp5::new(
            2,
            DpOptions {
                h_init: Some(5.0),
                rtol: 1e-10,
                atol: 1e-12,
                ..DpOptions::default()
            },
        );
        let mut x = [1.0, 0.0];
        let mut t = 0.0;
        s.integrate(&mut oscillator, &mut t, &mut x, 1.0).unwrap();
        assert!(s.stats.rejected > 0);
        assert!((x[0] - 3.0f64.cos()).abs() < 1e-8);
    }

    #[test]
    fn h_max_is_respected_and_fsal_saves_evaluations() {
        let mut s = Dp5::new(
            1,
            DpOptions {
                h_max: 0.01,
                ..DpOptions::default()
            },
        );
        let (mut t, mut x) = (0.0, [1.0]);
        s.integrate(&mut decay, &mut t, &mut x, 1.0).unwrap();
        assert!(s.stats.accepted >= 100);
        // FSAL: 6 evaluations per step plus the first one and the two of
        // the starting-step heuristic.
        let steps = s.stats.accepted + s.stats.rejected;
        assert_eq!(s.stats.evaluations, 6 * steps + 2);
    }
}
