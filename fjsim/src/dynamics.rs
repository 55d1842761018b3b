//! The plant's equations of motion (`docs/control-law.md`, eqs 1–2):
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! q̈1 is found with a Cholesky factorisation of D(q1); a D that is not
//! positive definite at a reached state stops the run with
//! [`SimError::NotPositiveDefinite`].

use nalgebra::{DMatrix, DVector};

use super::Plant;
use super::error::SimError;

/// A plant with its work buffers.
pub(crate) struct Arm<'a> {
    plant: &'a dyn Plant,
    n: usize,
    d: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
}

impl<'a> Arm<'a> {
    pub(crate) fn new(plant: &'a dyn Plant) -> Self {
        let n = plant.n();
        Arm {
            plant,
            n,
            d: vec![0.0; n * n],
            c: vec![0.0; n * n],
            g: vec![0.0; n],
        }
    }

    /// C(q1, w), row-major n×n.
    pub(crate) fn coriolis(&mut self, q1: &[f64], w: &[f64]) -> &[f64] {
        self.plant.coriolis(q1, w, &mut self.c);
        &self.c
    }

    /// D(q1)⁻¹ b by Cholesky. Non-finite q1 gives NaN (the integrator then
    /// rejects the step); a D that is not positive definite is an error.
    pub(crate) fn solve_d(
        &mut self,
        t: f64,
        q1: &[f64],
        b: Vec<f64>,
    ) -> Result<Vec<f64>, SimError> {
        let n = self.n;
        if !q1.iter().chain(&b).all(|v| v.is_finite()) {
            return Ok(vec![f64::NAN; n]);
        }
        self.plant.inertia(q1, &mut self.d);
        if !self.d.iter().all(|v| v.is_finite()) {
            return Ok(vec![f64::NAN; n]);
        }
        let dm = DMatrix::from_row_slice(n, n, &self.d);
        let Some(ch) = dm.cholesky() else {
            return Err(SimError::NotPositiveDefinite { t, q1: q1.to_vec() });
        };
        Ok(ch.solve(&DVector::from_vec(b)).data.into())
    }

    /// q̈1 of eq 1 into `ddq`.
    fn link_accel(
        &mut self,
        t: f64,
        q1: &[f64],
        dq1: &[f64],
        x1: &[f64],
        ddq: &mut [f64],
    ) -> Result<(), SimError> {
        let n = self.n;
        let plant = self.plant;
        plant.coriolis(q1, dq1, &mut self.c);
        plant.gravity(q1, &mut self.g);
        let k = plant.stiffness();
        let rhs: Vec<f64> = (0..n)
            .map(|i| {
                -(0..n).map(|j| self.c[i * n + j] * dq1[j]).sum::<f64>()
                    - self.g[i]
                    - k[i] * (q1[i] - x1[i])
            })
            .collect();
        let a = self.solve_d(t, q1, rhs)?;
        ddq.copy_from_slice(&a);
        Ok(())
    }

    /// ẍ1 of eq 2 for joint i.
    fn actuator_accel(&self, i: usize, q1: f64, x1: f64, x2: f64, u: f64) -> f64 {
        let p = self.plant;
        (u - p.actuator_damping()[i] * x2 - p.stiffness()[i] * (x1 - q1)) / p.actuator_inertia()[i]
    }

    /// Derivative of the plant state `[q1, q̇1, x1, x2]` (4n) under the
    /// torque u into `ds`.
    pub(crate) fn rhs(
        &mut self,
        t: f64,
        s: &[f64],
        u: &[f64],
        ds: &mut [f64],
    ) -> Result<(), SimError> {
        let n = self.n;
        let (q1, rest) = s.split_at(n);
        let (dq1, rest) = rest.split_at(n);
        let (x1, rest) = rest.split_at(n);
        let x2 = &rest[..n];
        ds[..n].copy_from_slice(dq1);
        let (_, drest) = ds.split_at_mut(n);
        let (ddq1, drest) = drest.split_at_mut(n);
        self.link_accel(t, q1, dq1, x1, ddq1)?;
        let (dx1, dx2) = drest.split_at_mut(n);
        dx1.copy_from_slice(x2);
        for i in 0..n {
            dx2[i] = self.actuator_accel(i, q1[i], x1[i], x2[i], u[i]);
        }
        Ok(())
    }
}
