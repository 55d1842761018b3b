//! The plant's equations of motion (`docs/control-law.md`, eqs 1–2):
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! plus, with a drive ([`fjcore::Drive`]), its friction `F_link(q̇1)` in
//! the first and `F_motor(ẋ1)` in the second.
//!
//! q̈1 is found with a Cholesky factorisation of D(q1); a D that is not
//! positive definite at a reached state stops the run with
//! [`SimError::NotPositiveDefinite`].

use std::sync::Arc;

use nalgebra::{DMatrix, DVectorViewMut, linalg::Cholesky};

use fjctrl::drive::coulomb;

use super::Plant;
use super::error::SimError;

/// A plant with its work buffers: evaluating eqs 1–2 allocates nothing
/// (but an error's report), so the same right-hand side serves the
/// simulator's loops and a caller's 1 kHz loop ([`crate::stepped`]).
pub(crate) struct Arm {
    plant: Arc<dyn Plant>,
    n: usize,
    /// D(q1), row-major n×n, as the plant writes it.
    d: Vec<f64>,
    /// D(q1) as a matrix, factorised in place.
    dm: DMatrix<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    /// The drive's friction, if any ([`fjcore::Drive`]).
    friction: Option<fjcore::Drive<Vec<f64>>>,
}

impl Arm {
    pub(crate) fn new(plant: Arc<dyn Plant>) -> Self {
        let n = plant.n();
        Arm {
            plant,
            n,
            d: vec![0.0; n * n],
            dm: DMatrix::zeros(n, n),
            c: vec![0.0; n * n],
            g: vec![0.0; n],
            friction: None,
        }
    }

    /// The plant with the drive's friction on its motors and links
    /// ([`fjcore::Drive`]; its delays are the loop's, not the plant's).
    pub(crate) fn with_friction(mut self, drive: Option<&fjcore::Drive<Vec<f64>>>) -> Self {
        self.friction = drive.filter(|d| !d.is_frictionless()).cloned();
        self
    }

    /// n, the joints.
    pub(crate) fn n(&self) -> usize {
        self.n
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
        mut b: Vec<f64>,
    ) -> Result<Vec<f64>, SimError> {
        self.solve_d_in_place(t, q1, &mut b)?;
        Ok(b)
    }

    /// [`Arm::solve_d`] in place: `b` becomes D(q1)⁻¹ b, without
    /// allocating. D is factorised in its own matrix, whose storage comes
    /// back for the next call.
    fn solve_d_in_place(&mut self, t: f64, q1: &[f64], b: &mut [f64]) -> Result<(), SimError> {
        let n = self.n;
        if !q1.iter().chain(b.iter()).all(|v| v.is_finite()) {
            b.fill(f64::NAN);
            return Ok(());
        }
        self.plant.inertia(q1, &mut self.d);
        if !self.d.iter().all(|v| v.is_finite()) {
            b.fill(f64::NAN);
            return Ok(());
        }
        for i in 0..n {
            for j in 0..n {
                self.dm[(i, j)] = self.d[i * n + j];
            }
        }
        // The factorisation `cholesky()` computes, without its allocation;
        // a diagonal that is not a positive number is where `cholesky()`
        // would have refused D.
        let chol = Cholesky::new_unchecked(core::mem::replace(&mut self.dm, DMatrix::zeros(0, 0)));
        let l = chol.l_dirty();
        let definite = (0..n).all(|i| {
            let l_ii = l[(i, i)];
            l_ii.is_finite() && l_ii > 0.0
        });
        if definite {
            chol.solve_mut(&mut DVectorViewMut::from_slice(b, n));
        }
        self.dm = chol.unpack_dirty();
        if definite {
            Ok(())
        } else {
            Err(SimError::NotPositiveDefinite { t, q1: q1.to_vec() })
        }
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
        let plant = &*self.plant;
        plant.coriolis(q1, dq1, &mut self.c);
        plant.gravity(q1, &mut self.g);
        let k = plant.stiffness();
        for (i, a) in ddq.iter_mut().enumerate() {
            *a = -(0..n).map(|j| self.c[i * n + j] * dq1[j]).sum::<f64>()
                - self.g[i]
                - k[i] * (q1[i] - x1[i]);
        }
        if let Some(d) = &self.friction {
            for (i, a) in ddq.iter_mut().enumerate() {
                let w = dq1[i];
                *a -= coulomb(d.link_coulomb[i], w, d.friction_velocity) + d.link_viscous[i] * w;
            }
        }
        self.solve_d_in_place(t, q1, ddq)
    }

    /// ẍ1 of eq 2 for joint i.
    fn actuator_accel(&self, i: usize, q1: f64, x1: f64, x2: f64, u: f64) -> f64 {
        let p = &*self.plant;
        let friction = match &self.friction {
            Some(d) => coulomb(d.motor_coulomb[i], x2, d.friction_velocity),
            None => 0.0,
        };
        (u - p.actuator_damping()[i] * x2 - p.stiffness()[i] * (x1 - q1) - friction)
            / p.actuator_inertia()[i]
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
