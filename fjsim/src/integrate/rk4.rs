//! Fixed-step classical Runge–Kutta (RK4).

#![allow(clippy::needless_range_loop)] // stage updates read best as indexed sums

use super::{IntegrateError, Stats, state_ok};

/// Work vectors of [`rk4_step`] for a state of length n.
#[derive(Clone, Debug)]
pub struct Rk4Scratch {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4Scratch {
    /// Scratch space for states of length `n`.
    pub fn new(n: usize) -> Self {
        Rk4Scratch {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }
}

/// One classical fourth-order Runge–Kutta step of size `h` from `(t, x)`;
/// `x` is overwritten with the state at `t + h`. Four evaluations of `f`.
/// `scratch` must have been made for `x.len()`.
pub fn rk4_step<F, E>(f: &mut F, t: f64, x: &mut [f64], h: f64, s: &mut Rk4Scratch) -> Result<(), E>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    let n = x.len();
    debug_assert_eq!(s.k1.len(), n);
    f(t, x, &mut s.k1)?;
    for i in 0..n {
        s.tmp[i] = x[i] + 0.5 * h * s.k1[i];
    }
    f(t + 0.5 * h, &s.tmp, &mut s.k2)?;
    for i in 0..n {
        s.tmp[i] = x[i] + 0.5 * h * s.k2[i];
    }
    f(t + 0.5 * h, &s.tmp, &mut s.k3)?;
    for i in 0..n {
        s.tmp[i] = x[i] + h * s.k3[i];
    }
    f(t + h, &s.tmp, &mut s.k4)?;
    for i in 0..n {
        x[i] += h / 6.0 * (s.k1[i] + 2.0 * s.k2[i] + 2.0 * s.k3[i] + s.k4[i]);
    }
    Ok(())
}

/// Fixed-step RK4 with a maximum step `dt`.
#[derive(Clone, Debug)]
pub struct Rk4 {
    /// Largest step; an interval is cut into ⌈length/dt⌉ equal substeps.
    pub dt: f64,
    /// A state beyond this magnitude counts as divergence.
    pub max_abs: f64,
    /// Work done so far.
    pub stats: Stats,
    scratch: Rk4Scratch,
}

impl Rk4 {
    /// RK4 for states of length `n` with steps of at most `dt`.
    pub fn new(n: usize, dt: f64) -> Self {
        Rk4 {
            dt,
            max_abs: f64::INFINITY,
            stats: Stats::default(),
            scratch: Rk4Scratch::new(n),
        }
    }

    /// Advances `x` from `*t` to `t_end` (≥ `*t`) in ⌈(t_end − t)/dt⌉ equal
    /// steps (a relative slack of 1e-9 keeps an interval that is a whole
    /// number of `dt` from getting an extra step). Sets `*t = t_end` exactly.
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
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(IntegrateError::BadArgument("RK4 dt must be finite and > 0"));
        }
        if !(t_end.is_finite() && t_end >= *t) {
            return Err(IntegrateError::BadArgument("t_end must be finite and ≥ t"));
        }
        if x.len() != self.scratch.k1.len() {
            self.scratch = Rk4Scratch::new(x.len());
        }
        let span = t_end - *t;
        if span == 0.0 {
            return Ok(());
        }
        let steps = (span / self.dt - 1e-9).ceil().max(1.0);
        if steps > 1e9 {
            return Err(IntegrateError::TooManySteps { t: *t });
        }
        let steps = steps as usize;
        let h = span / steps as f64;
        let t0 = *t;
        for k in 0..steps {
            let tk = t0 + k as f64 * h;
            rk4_step(f, tk, x, h, &mut self.scratch).map_err(IntegrateError::Rhs)?;
            self.stats.accepted += 1;
            self.stats.evaluations += 4;
            let t_next = if k + 1 == steps {
                t_end
            } else {
                t0 + (k + 1) as f64 * h
            };
            *t = t_next;
            if !state_ok(x, self.max_abs) {
                return Err(IntegrateError::Diverged { t: t_next });
            }
        }
        *t = t_end;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::problems::{decay, oscillator};
    use super::*;

    #[test]
    fn rk4_is_fourth_order() {
        let mut errs = vec![];
        for dt in [0.1, 0.05, 0.025, 0.0125] {
            let mut r = Rk4::new(2, dt);
            let mut x = [1.0, 0.0];
            let mut t = 0.0;
            r.integrate(&mut oscillator, &mut t, &mut x, 2.0).unwrap();
            assert_eq!(t, 2.0);
            assert_eq!(r.stats.accepted, (2.0 / dt).round() as usize);
            errs.push(
                (x[0] - 6.0f64.cos())
                    .abs()
                    .max((x[1] + 3.0 * 6.0f64.sin()).abs() / 3.0),
            );
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (order - 4.0).abs() < 0.3,
                "observed order {order}: {errs:?}"
            );
        }
        // Exponential decay, one step: the Taylor polynomial to 4th order.
        let mut s = Rk4Scratch::new(1);
        let mut x = [1.0];
        let h: f64 = 0.1;
        rk4_step(&mut decay, 0.0, &mut x, h, &mut s).unwrap();
        let z = -2.0 * h;
        let taylor = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
        assert!((x[0] - taylor).abs() < 1e-15);
    }
}
