//! The generated controllers on their own plant (continuous time, RK4):
//! a quick end-to-end sanity check that the law stabilises both paper
//! cases. The full simulator and its figures are `fj simulate`.

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use fjctrl::reference::Reference;
use fjctrl::{ArmModel, Controller, Gains, StepError};

/// Solves `a x = b` by Gaussian elimination with partial pivoting.
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for c in 0..N {
        let p = (c..N)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..N {
            let f = a[r][c] / a[c][c];
            for k in c..N {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        x[r] = (b[r] - (r + 1..N).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    x
}

struct Plant<const N: usize> {
    inertia: fn(&[f64; N]) -> [[f64; N]; N],
    coriolis: fn(&[f64; N], &[f64; N]) -> [[f64; N]; N],
    gravity: fn(&[f64; N]) -> [f64; N],
}

/// State: q1, dq1, x1, x2, p1, p2 (6N numbers).
fn deriv<M: ArmModel<N>, const N: usize>(
    plant: &Plant<N>,
    ctrl: &Controller<M, N>,
    r: &Reference<N>,
    t: f64,
    s: &[[f64; N]; 6],
) -> [[f64; N]; 6] {
    let [q1, dq1, x1, x2, p1, p2] = *s;
    let mut c = *ctrl;
    c.p1 = p1;
    c.p2 = p2;
    let out = c.derivative(&q1, &x1, &r.sample(t));
    let cm = (plant.coriolis)(&q1, &dq1);
    let g = (plant.gravity)(&q1);
    let rhs: [f64; N] = std::array::from_fn(|i| {
        -(0..N).map(|j| cm[i][j] * dq1[j]).sum::<f64>() - g[i] - M::STIFFNESS[i] * (q1[i] - x1[i])
    });
    let ddq1 = solve((plant.inertia)(&q1), rhs);
    let dx2: [f64; N] = std::array::from_fn(|i| {
        (out.u[i] - M::ACTUATOR_DAMPING[i] * x2[i] - M::STIFFNESS[i] * (x1[i] - q1[i]))
            / M::ACTUATOR_INERTIA[i]
    });
    [dq1, ddq1, x2, dx2, out.p1_dot, out.p2_dot]
}

/// Runs the scenario with RK4 at `dt`; returns (max |e1| over the last
/// second, max |e1| overall).
fn run<M: ArmModel<N>, const N: usize>(
    plant: &Plant<N>,
    gains: Gains<f64, N>,
    sc: &fjctrl::Scenario<N>,
    dt: f64,
) -> (f64, f64) {
    let r = sc.reference;
    let mut ctrl = Controller::<M, N>::new(gains);
    ctrl.reset(&sc.q1, &sc.x1, &r.sample(0.0))
        .expect("finite start");
    let mut s = [sc.q1, sc.dq1, sc.x1, sc.x2, ctrl.p1, ctrl.p2];
    let steps = (sc.duration / dt).round() as usize;
    let (mut tail, mut all) = (0.0f64, 0.0f64);
    let add = |a: &[[f64; N]; 6], b: &[[f64; N]; 6], h: f64| -> [[f64; N]; 6] {
        std::array::from_fn(|k| std::array::from_fn(|i| a[k][i] + h * b[k][i]))
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let k1 = deriv(plant, &ctrl, &r, t, &s);
        let k2 = deriv(plant, &ctrl, &r, t + dt / 2.0, &add(&s, &k1, dt / 2.0));
        let k3 = deriv(plant, &ctrl, &r, t + dt / 2.0, &add(&s, &k2, dt / 2.0));
        let k4 = deriv(plant, &ctrl, &r, t + dt, &add(&s, &k3, dt));
        s = std::array::from_fn(|m| {
            std::array::from_fn(|i| {
                s[m][i] + dt / 6.0 * (k1[m][i] + 2.0 * k2[m][i] + 2.0 * k3[m][i] + k4[m][i])
            })
        });
        let t1 = t + dt;
        let q1d = r.sample(t1).q1d;
        let e = (0..N).map(|i| (s[0][i] - q1d[i]).abs()).fold(0.0, f64::max);
        assert!(e.is_finite(), "diverged at t = {t1}");
        all = all.max(e);
        if t1 > sc.duration - 1.0 {
            tail = tail.max(e);
        }
    }
    (tail, all)
}

#[test]
fn one_link_tracks() {
    use fjctrl::models::one_link as m;
    let plant = Plant {
        inertia: m::inertia::<f64>,
        coriolis: m::coriolis::<f64>,
        gravity: m::gravity::<f64>,
    };
    let (tail, all) = run::<m::Model, 1>(&plant, m::DEFAULT_GAINS, &m::SCENARIO, 1e-4);
    eprintln!("one_link: max |e1| last second {tail:e}, overall {all:e}");
    assert!(tail < 1e-3, "one_link steady-state |e1| = {tail}");
    assert!(tail < 0.1 * all, "error decays: {tail} vs {all}");
}

#[test]
fn two_link_tracks() {
    use fjctrl::models::two_link as m;
    let plant = Plant {
        inertia: m::inertia::<f64>,
        coriolis: m::coriolis::<f64>,
        gravity: m::gravity::<f64>,
    };
    let (tail, all) = run::<m::Model, 2>(&plant, m::DEFAULT_GAINS, &m::SCENARIO, 1e-4);
    eprintln!("two_link: max |e1| last second {tail:e}, overall {all:e}");
    assert!(tail < 1e-3, "two_link steady-state |e1| = {tail}");
    assert!(tail < 0.1 * all, "error decays: {tail} vs {all}");
}

#[test]
fn reset_starts_observers_as_the_contract_pins() {
    use fjctrl::models::two_link as m;
    let g = m::DEFAULT_GAINS;
    let mut c = Controller::<m::Model, 2>::new(g);
    let r = m::SCENARIO.reference.sample(0.0);
    let (q1, x1) = ([0.5, 0.5], [0.5, 0.5]);
    c.reset(&q1, &x1, &r).unwrap();
    for i in 0..2 {
        let e1 = q1[i] - r.q1d[i];
        // r̂1(0) = λ1 e1(0) − q̇1d(0), so that q̂̇1(0) = r̂1 + q̇1d − λ1 e1 = 0 (at rest)
        let r1_hat = c.p1[i] + g.l1[i] * e1;
        assert!((r1_hat - (g.lambda1[i] * e1 - r.q1d_dot[i])).abs() < 1e-15);
        assert!((r1_hat + r.q1d_dot[i] - g.lambda1[i] * e1).abs() < 1e-15);
        // x̂2(0) = p2 + l2 x1 = 0
        assert!((c.p2[i] + g.l2[i] * x1[i]).abs() < 1e-15);
    }
}

#[test]
fn step_rejects_bad_input_and_keeps_state() {
    use fjctrl::models::two_link as m;
    let mut c = Controller::<m::Model, 2>::with_default_gains();
    let r = m::SCENARIO.reference.sample(0.0);
    c.reset(&[0.5, 0.5], &[0.5, 0.5], &r).unwrap();
    let before = c;
    assert_eq!(
        c.step(f64::NAN, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTimeStep)
    );
    assert_eq!(
        c.step(0.0, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTimeStep)
    );
    assert_eq!(
        c.step(f64::INFINITY, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTimeStep)
    );
    assert_eq!(
        c.step(-1e-3, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTimeStep)
    );
    // Absurdly large: a 1 s stall, and just above the observers' bound.
    assert_eq!(
        c.step(1.0, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::TimeStepTooLarge)
    );
    assert_eq!(
        c.step(c.max_dt() * 1.001, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::TimeStepTooLarge)
    );
    assert_eq!(
        c.step(1e-3, &[f64::NAN, 0.5], &[0.5, 0.5], &r),
        Err(StepError::NonFiniteMeasurement)
    );
    assert_eq!(
        c.step(1e-3, &[0.5, 0.5], &[0.5, f64::NEG_INFINITY], &r),
        Err(StepError::NonFiniteMeasurement)
    );
    let mut limited = c;
    limited.torque_limits = Some([10.0, f64::NAN]);
    assert_eq!(
        limited.step(1e-3, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTorqueLimit)
    );
    limited.torque_limits = Some([10.0, 0.0]);
    assert_eq!(
        limited.step(1e-3, &[0.5, 0.5], &[0.5, 0.5], &r),
        Err(StepError::BadTorqueLimit)
    );
    let mut nan_gains = c;
    nan_gains.gains.l1[1] = f64::NAN;
    assert!(nan_gains.step(1e-3, &[0.5, 0.5], &[0.5, 0.5], &r).is_err());
    assert_eq!((nan_gains.p1, nan_gains.p2), (before.p1, before.p2));
    let mut bad = r;
    bad.q1d_d4[1] = f64::INFINITY;
    assert_eq!(
        c.step(1e-3, &[0.5, 0.5], &[0.5, 0.5], &bad),
        Err(StepError::NonFiniteReference)
    );
    assert_eq!(c, before);
    let u = c.step(1e-3, &[0.5, 0.5], &[0.5, 0.5], &r).unwrap();
    assert!(u.iter().all(|x| x.is_finite()));
    assert_ne!(c, before, "a good step advances p1, p2");
    // The step is forward Euler on the law's derivative.
    let d = before.derivative(&[0.5, 0.5], &[0.5, 0.5], &r);
    for i in 0..2 {
        assert_eq!(c.p1[i], before.p1[i] + 1e-3 * d.p1_dot[i]);
        assert_eq!(c.p2[i], before.p2[i] + 1e-3 * d.p2_dot[i]);
        assert_eq!(u[i], d.u[i]);
    }
}

#[test]
fn max_dt_is_the_observers_euler_bound() {
    use fjctrl::models::two_link as m;
    let c = Controller::<m::Model, 2>::with_default_gains();
    let g = m::DEFAULT_GAINS;
    // two_link: l1 = l2 = 120, B/J = 4/0.5 = 8 and 0.5/0.2 = 2.5.
    let fastest = g.l1[0].max(g.l2[0] + 8.0).max(g.l1[1]).max(g.l2[1] + 2.5);
    assert_eq!(c.max_dt(), 1.0 / fastest);
    assert!((c.max_dt() - 1.0 / 128.0).abs() < 1e-15);
}

/// Under a torque limit the applied torque is the commanded one clamped,
/// and on the clipped joint ṗ2 is eq 24 with the applied torque and
/// without v.
#[test]
fn saturated_step_feeds_the_actuator_observer_the_applied_torque() {
    use fjctrl::models::two_link as m;
    let r = m::SCENARIO.reference.sample(0.0);
    let (q1, x1) = ([0.5, 0.5], [0.9, 0.2]);
    let mut free = Controller::<m::Model, 2>::with_default_gains();
    assert_eq!(free.torque_limits, m::TORQUE_LIMITS);
    free.reset(&q1, &x1, &r).unwrap();
    let d = free.derivative(&q1, &x1, &r);
    let lim = [d.u[0].abs() / 4.0, d.u[1].abs() * 2.0];
    let mut c = free;
    c.torque_limits = Some(lim);
    let u = c.step(1e-3, &q1, &x1, &r).unwrap();
    assert_eq!(u[0], lim[0] * d.u[0].signum(), "joint 1 clipped");
    assert_eq!(u[1], d.u[1], "joint 2 within its limit");
    // Joint 1 (clipped): eq 24 with the applied torque and without v;
    // joint 2: eq 24 unchanged.
    // v as the control path computes it (the emitted `v` function agrees
    // to rounding, not bit for bit), the correction added as one term.
    let p2_dot_1 = d.p2_dot[0] + ((u[0] - d.u[0]) / m::ACTUATOR_INERTIA[0] - d.v[0]);
    assert_eq!(c.p2[0], free.p2[0] + 1e-3 * p2_dot_1);
    assert_eq!(c.p2[1], free.p2[1] + 1e-3 * d.p2_dot[1]);
    for i in 0..2 {
        assert_eq!(c.p1[i], free.p1[i] + 1e-3 * d.p1_dot[i]);
    }
    // That is the plain observer: J⁻¹K(q1 − x1) − (J⁻¹B + l2) x̂2 + J⁻¹u_applied.
    let (j, k, b, l2) = (
        m::ACTUATOR_INERTIA[0],
        m::STIFFNESS[0],
        m::ACTUATOR_DAMPING[0],
        m::DEFAULT_GAINS.l2[0],
    );
    let x2_hat = free.p2[0] + l2 * x1[0];
    let plain = k / j * (q1[0] - x1[0]) - (b / j + l2) * x2_hat + u[0] / j;
    assert!((p2_dot_1 - plain).abs() < 1e-9 * plain.abs().max(1.0));
}
