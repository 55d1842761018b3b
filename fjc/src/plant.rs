//! A flexible-joint plant of a compiled-in model, so that a C or C++
//! caller can close the loop without a simulator of its own
//! (`docs/control-law.md`, eqs 1–2, Spong's model):
//!
//! ```text
//! D(q1) q̈1 = −C(q1, q̇1) q̇1 − g(q1) − K (q1 − x1)
//! J ẍ1     = −B ẋ1 − K (x1 − q1) + u
//! ```
//!
//! with the model's own D, C, g (`fjctrl::models::<name>::{inertia,
//! coriolis, gravity}`) and K, J, B: the plant matches the controller's
//! model exactly, as `fj simulate` does without `--mismatch`. It advances
//! by classical RK4 with u held over the step (zero-order hold), q̈1 from a
//! Cholesky factorisation of D(q1) on the stack. Nothing allocates.

use core::marker::PhantomData;

use fjctrl::ArmModel;

use crate::dispatch::DynPlant;
use crate::{Failure, FjStatus};

/// The state (q1, q̇1, x1, ẋ1 = x2) of an N-joint arm.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State<const N: usize> {
    q1: [f64; N],
    dq1: [f64; N],
    x1: [f64; N],
    x2: [f64; N],
}

impl<const N: usize> State<N> {
    /// `self + h·d`, entry by entry.
    fn plus(&self, h: f64, d: &State<N>) -> State<N> {
        let add = |a: &[f64; N], b: &[f64; N]| core::array::from_fn(|i| a[i] + h * b[i]);
        State {
            q1: add(&self.q1, &d.q1),
            dq1: add(&self.dq1, &d.dq1),
            x1: add(&self.x1, &d.x1),
            x2: add(&self.x2, &d.x2),
        }
    }

    fn is_finite(&self) -> bool {
        [&self.q1, &self.dq1, &self.x1, &self.x2]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// The plant of model `M`.
pub(crate) struct Plant<M, const N: usize> {
    state: State<N>,
    model: PhantomData<fn() -> M>,
}

/// `D⁻¹ b` for a symmetric positive definite D by Cholesky (D = L Lᵀ);
/// `None` when D is not positive definite (or not finite). Written with
/// indices, as the factorisation and the two triangular solves are usually
/// printed; every index is below N.
#[allow(clippy::needless_range_loop)]
fn cholesky_solve<const N: usize>(d: &[[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = d[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

impl<M: ArmModel<N>, const N: usize> Plant<M, N> {
    /// At the model's scenario start (`M::SCENARIO`'s q1, q̇1, x1, x2).
    pub(crate) fn at_scenario_start() -> Self {
        let s = &M::SCENARIO;
        Plant {
            state: State {
                q1: s.q1,
                dq1: s.dq1,
                x1: s.x1,
                x2: s.x2,
            },
            model: PhantomData,
        }
    }

    /// The time derivative of the state under the held torque `u` (eqs 1–2).
    fn derivative(s: &State<N>, u: &[f64; N]) -> Option<State<N>> {
        let d = M::inertia(&s.q1);
        let c = M::coriolis(&s.q1, &s.dq1);
        let g = M::gravity(&s.q1);
        let (k, j, b) = (M::STIFFNESS, M::ACTUATOR_INERTIA, M::ACTUATOR_DAMPING);
        let rhs: [f64; N] = core::array::from_fn(|i| {
            let cq: f64 = (0..N).map(|m| c[i][m] * s.dq1[m]).sum();
            -cq - g[i] - k[i] * (s.q1[i] - s.x1[i])
        });
        let ddq1 = cholesky_solve(&d, &rhs)?;
        let ddx1 =
            core::array::from_fn(|i| (-b[i] * s.x2[i] - k[i] * (s.x1[i] - s.q1[i]) + u[i]) / j[i]);
        Some(State {
            q1: s.dq1,
            dq1: ddq1,
            x1: s.x2,
            x2: ddx1,
        })
    }

    /// One classical RK4 step of length h.
    fn rk4(s: &State<N>, h: f64, u: &[f64; N]) -> Option<State<N>> {
        let k1 = Self::derivative(s, u)?;
        let k2 = Self::derivative(&s.plus(h / 2.0, &k1), u)?;
        let k3 = Self::derivative(&s.plus(h / 2.0, &k2), u)?;
        let k4 = Self::derivative(&s.plus(h, &k3), u)?;
        let sum = State {
            q1: core::array::from_fn(|i| k1.q1[i] + 2.0 * (k2.q1[i] + k3.q1[i]) + k4.q1[i]),
            dq1: core::array::from_fn(|i| k1.dq1[i] + 2.0 * (k2.dq1[i] + k3.dq1[i]) + k4.dq1[i]),
            x1: core::array::from_fn(|i| k1.x1[i] + 2.0 * (k2.x1[i] + k3.x1[i]) + k4.x1[i]),
            x2: core::array::from_fn(|i| k1.x2[i] + 2.0 * (k2.x2[i] + k3.x2[i]) + k4.x2[i]),
        };
        Some(s.plus(h / 6.0, &sum))
    }
}

fn array<const N: usize>(s: &[f64]) -> Result<[f64; N], Failure> {
    s.try_into().map_err(|_| {
        Failure::new(
            FjStatus::Length,
            c"an array's length is not the model's joint count",
        )
    })
}

impl<M: ArmModel<N>, const N: usize> DynPlant for Plant<M, N> {
    fn joints(&self) -> usize {
        N
    }

    fn state(&self, q1: &mut [f64], dq1: &mut [f64], x1: &mut [f64], x2: &mut [f64]) {
        let s = &self.state;
        for (out, v) in [(q1, &s.q1), (dq1, &s.dq1), (x1, &s.x1), (x2, &s.x2)] {
            for (o, x) in out.iter_mut().zip(v) {
                *o = *x;
            }
        }
    }

    fn set_state(
        &mut self,
        q1: &[f64],
        dq1: &[f64],
        x1: &[f64],
        x2: &[f64],
    ) -> Result<(), Failure> {
        let s = State {
            q1: array(q1)?,
            dq1: array(dq1)?,
            x1: array(x1)?,
            x2: array(x2)?,
        };
        if !s.is_finite() {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"a plant state entry is NaN or infinite",
            ));
        }
        self.state = s;
        Ok(())
    }

    fn step(&mut self, dt: f64, substeps: u32, u: &[f64]) -> Result<(), Failure> {
        if !(dt.is_finite() && dt > 0.0) || substeps == 0 {
            return Err(Failure::new(
                FjStatus::BadTimeStep,
                c"the plant's dt must be a finite number > 0 and substeps at least 1",
            ));
        }
        let u = array::<N>(u)?;
        if !u.iter().all(|v| v.is_finite()) {
            return Err(Failure::new(
                FjStatus::BadArgument,
                c"a torque u given to the plant is NaN or infinite",
            ));
        }
        let h = dt / f64::from(substeps);
        let mut s = self.state;
        for _ in 0..substeps {
            s = match Self::rk4(&s, h, &u) {
                Some(next) if next.is_finite() => next,
                _ => {
                    return Err(Failure::new(
                        FjStatus::PlantFailed,
                        c"the plant's state left the finite numbers or D(q1) is not positive definite",
                    ));
                }
            };
        }
        self.state = s;
        Ok(())
    }
}
