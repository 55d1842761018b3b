use super::*;
use num_dual::{Dual3, Dual64, DualNum, third_derivative};

const PI: f64 = core::f64::consts::PI;

/// Value and derivatives 1..4 of `f` at `t`, by a third-order dual number
/// nested over a first-order one (the inner epsilon of the third
/// derivative carries the fourth).
fn dual_derivs<F>(f: F, t: f64) -> [f64; 5]
where
    F: Fn(Dual3<Dual64>) -> Dual3<Dual64>,
{
    let (d0, d1, d2, d3) = third_derivative(f, Dual64::from_re(t).derivative());
    // Consistency of the nesting: inner epsilon of d_k equals d_{k+1}.
    assert!((d0.eps - d1.re).abs() <= 1e-9 * (1.0 + d1.re.abs()));
    assert!((d1.eps - d2.re).abs() <= 1e-9 * (1.0 + d2.re.abs()));
    assert!((d2.eps - d3.re).abs() <= 1e-9 * (1.0 + d3.re.abs()));
    [d0.re, d1.re, d2.re, d3.re, d3.eps]
}

fn as_array(s: ReferenceSample<f64>) -> [f64; 5] {
    [s.q1d, s.q1d_dot, s.q1d_ddot, s.q1d_d3, s.q1d_d4]
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ---------------------------------------------------------------- sinusoid

/// Independent generic sinusoid for automatic differentiation.
fn sinusoid_generic<T: DualNum<Primitive = f64> + Copy>(
    t: T,
    amplitude: f64,
    omega: f64,
    phase: f64,
    offset: f64,
) -> T {
    (t * omega + phase).sin() * amplitude + offset
}

const SINS: [(f64, f64, f64, f64); 4] = [
    (1.0, 1.0, 0.0, 0.0),
    (0.5, 2.0, 0.3, 0.1),
    (-0.25, 7.5, -1.2, 2.0),
    (0.8, 0.4, PI / 2.0, -0.5),
];
const TIMES: [f64; 7] = [0.0, 0.1, 0.77, 1.5, 3.0, 10.25, -2.0];

#[test]
fn sinusoid_matches_closed_forms() {
    for &(a, w, p, o) in &SINS {
        let r = JointReference::Sinusoid {
            amplitude: a,
            omega: w,
            phase: p,
            offset: o,
        };
        assert_eq!(r.validate(), Ok(()));
        for &t in &TIMES {
            let got = as_array(r.sample(t));
            // d^k/dt^k sin(wt + p) = w^k sin(wt + p + kπ/2)
            let mut wk = 1.0;
            for (k, &g) in got.iter().enumerate() {
                let base = a * wk * libm::sin(w * t + p + k as f64 * PI / 2.0);
                let want = if k == 0 { o + base } else { base };
                let tol = 1e-12 * (1.0 + (a * wk).abs() + o.abs());
                assert!(close(g, want, tol), "k={k} t={t}: {g} vs {want}");
                wk *= w;
            }
        }
    }
    // A concrete hand-checked point: a = 2, w = 3, p = 0, o = 1 at t = π/6 (θ = π/2).
    let r = JointReference::Sinusoid {
        amplitude: 2.0,
        omega: 3.0,
        phase: 0.0,
        offset: 1.0,
    };
    let s = r.sample(PI / 6.0);
    assert!(close(s.q1d, 3.0, 1e-12));
    assert!(close(s.q1d_dot, 0.0, 1e-12));
    assert!(close(s.q1d_ddot, -18.0, 1e-12));
    assert!(close(s.q1d_d3, 0.0, 1e-11));
    assert!(close(s.q1d_d4, 162.0, 1e-11));
}

#[test]
fn sinusoid_matches_num_dual() {
    for &(a, w, p, o) in &SINS {
        let r = JointReference::Sinusoid {
            amplitude: a,
            omega: w,
            phase: p,
            offset: o,
        };
        for &t in &TIMES {
            let got = as_array(r.sample(t));
            let want = dual_derivs(|x| sinusoid_generic(x, a, w, p, o), t);
            for k in 0..5 {
                let tol = 1e-12 * (1.0 + want[k].abs() + (a * w.powi(k as i32)).abs());
                assert!(
                    close(got[k], want[k], tol),
                    "k={k} t={t}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}

// ---------------------------------------------------------- point-to-point

/// Independent generic version of the rest-to-rest polynomial, written in
/// monomial form (no Horner, no precomputed derivative coefficients).
fn p2p_generic<T: DualNum<Primitive = f64> + Copy>(
    t: T,
    from: f64,
    to: f64,
    start: f64,
    duration: f64,
) -> T {
    let tau = (t - start) / duration;
    let s = tau.powi(5) * 126.0 - tau.powi(6) * 420.0 + tau.powi(7) * 540.0 - tau.powi(8) * 315.0
        + tau.powi(9) * 70.0;
    s * (to - from) + from
}

const P2PS: [(f64, f64, f64, f64); 4] = [
    (0.0, 1.0, 0.0, 1.0),
    (-0.3, 1.2, 0.5, 2.0),
    (2.0, -1.0, -1.0, 0.25),
    (0.1, 0.1 + 1e-3, 3.0, 5.0),
];

/// `|to - from| / duration^k`, the natural scale of the k-th derivative.
fn scale(from: f64, to: f64, duration: f64, k: usize) -> f64 {
    (to - from).abs() / duration.powi(k as i32)
}

#[test]
fn derivative_coefficients_are_consistent() {
    fn check(hi: &[f64], lo: &[f64]) {
        assert_eq!(hi.len(), lo.len() + 1);
        for (j, &c) in lo.iter().enumerate() {
            assert_eq!(c, (j + 1) as f64 * hi[j + 1]);
        }
    }
    check(&S0, &S1);
    check(&S1, &S2);
    check(&S2, &S3);
    check(&S3, &S4);
    // s(0) = 0, s(1) = 1, and all derivatives vanish at both ends.
    assert_eq!(horner(&S0, 0.0), 0.0);
    assert_eq!(horner(&S0, 1.0), 1.0);
    for c in [&S1[..], &S2[..], &S3[..], &S4[..]] {
        assert_eq!(horner(c, 0.0), 0.0);
        assert_eq!(horner(c, 1.0), 0.0);
    }
    // The overflow bound really bounds |s''''| on [0, 1].
    let mut max4: f64 = 0.0;
    for i in 0..=10_000 {
        max4 = max4.max(horner(&S4, i as f64 / 10_000.0).abs());
    }
    assert!(
        max4 > 600.0 && max4 < fjcore::S4_ABS_BOUND,
        "max |s''''| = {max4}"
    );
}

#[test]
fn p2p_endpoints_and_holds() {
    for &(from, to, start, duration) in &P2PS {
        let r = JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        };
        assert_eq!(r.validate(), Ok(()));
        let end = start + duration;
        let s0 = r.sample(start);
        let s1 = r.sample(end);
        assert!(close(s0.q1d, from, 1e-12 * (1.0 + from.abs())));
        assert!(close(s1.q1d, to, 1e-12 * (1.0 + to.abs())));

        // At both ends: derivatives 1..4 ~0 relative to their scale.
        for t in [start, end] {
            let s = as_array(r.sample(t));
            for (k, &v) in s.iter().enumerate().skip(1) {
                let rel = v.abs() / scale(from, to, duration, k);
                assert!(rel <= 1e-9, "k={k} t={t}: derivative {v} (rel {rel})");
            }
        }
        // Just inside both ends (ε = 1e-9·duration): s^(k) vanishes like
        // ε^(5−k), so derivatives 1..3 are ≤ 1e-9 scaled and the fourth is
        // ≈ 15120·ε (linear, still tiny).
        for t in [start + 1e-9 * duration, end - 1e-9 * duration] {
            let s = as_array(r.sample(t));
            for (k, &v) in s.iter().enumerate().skip(1) {
                let rel = v.abs() / scale(from, to, duration, k);
                let bound = if k == 4 { 15120.0 * 1.01e-9 } else { 1e-9 };
                assert!(rel <= bound, "k={k} t={t}: derivative {v} (rel {rel})");
                if k == 4 {
                    assert!(rel > 0.9 * 15120.0e-9, "k=4 t={t}: rel {rel}");
                }
            }
        }

        // Outside: exact holds, exactly zero derivatives.
        for t in [start - 1.0, start - 1e-12, start - 1e3, f64::NEG_INFINITY] {
            let s = r.sample(t);
            assert_eq!(
                s,
                ReferenceSample {
                    q1d: from,
                    ..Default::default()
                }
            );
        }
        for t in [end + 1e-9, end + 1.0, end + 1e3, f64::INFINITY] {
            let s = r.sample(t);
            assert_eq!(
                s,
                ReferenceSample {
                    q1d: to,
                    ..Default::default()
                }
            );
        }
    }
}

#[test]
fn p2p_fourth_derivative_continuous_at_both_ends() {
    for &(from, to, start, duration) in &P2PS {
        let r = JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        };
        let end = start + duration;
        let s4 = scale(from, to, duration, 4);
        // Peak |d4q| over the motion, for reference: ~622 · s4.
        let mut peak: f64 = 0.0;
        for i in 1..1000 {
            peak = peak.max(r.sample(start + duration * i as f64 / 1000.0).q1d_d4.abs());
        }
        assert!(peak > 600.0 * s4);
        for eps_rel in [1e-4, 1e-6, 1e-8] {
            let eps = eps_rel * duration;
            for edge in [start, end] {
                let before = r.sample(edge - eps).q1d_d4;
                let after = r.sample(edge + eps).q1d_d4;
                let jump = (after - before).abs();
                // Near an end s''''(τ) ≈ ±15120 (τ − τ_end), so the jump
                // shrinks linearly with ε; allow a little slack.
                let bound = 15120.0 * 1.01 * eps_rel * s4 + 1e-9 * peak;
                assert!(
                    jump <= bound,
                    "edge={edge} eps={eps}: jump {jump} > {bound} (peak {peak})"
                );
            }
        }
    }
}

#[test]
fn p2p_midpoint_symmetry() {
    for &(from, to, start, duration) in &P2PS {
        let r = JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        };
        let s = r.sample(start + 0.5 * duration);
        assert!(close(
            s.q1d,
            0.5 * (from + to),
            1e-12 * (1.0 + from.abs() + to.abs())
        ));
        // s(1 − τ) = 1 − s(τ): even derivatives vanish at the midpoint.
        assert!(s.q1d_ddot.abs() <= 1e-10 * scale(from, to, duration, 2));
        assert!(s.q1d_d4.abs() <= 1e-10 * scale(from, to, duration, 4));
        // Peak velocity of this profile is s'(1/2) = 315/128.
        let want_dq = (to - from) / duration * 315.0 / 128.0;
        assert!(close(s.q1d_dot, want_dq, 1e-12 * want_dq.abs()));
        // Mirror symmetry of odd derivatives around the midpoint.
        let a = r.sample(start + 0.2 * duration);
        let b = r.sample(start + 0.8 * duration);
        assert!(close(
            a.q1d - from,
            to - b.q1d,
            1e-12 * (1.0 + (to - from).abs())
        ));
        assert!(close(
            a.q1d_dot,
            b.q1d_dot,
            1e-10 * scale(from, to, duration, 1)
        ));
        assert!(close(
            a.q1d_d3,
            b.q1d_d3,
            1e-9 * scale(from, to, duration, 3)
        ));
        assert!(close(
            a.q1d_ddot,
            -b.q1d_ddot,
            1e-9 * scale(from, to, duration, 2)
        ));
        assert!(close(
            a.q1d_d4,
            -b.q1d_d4,
            1e-8 * scale(from, to, duration, 4)
        ));
    }
}

#[test]
fn p2p_matches_num_dual() {
    for &(from, to, start, duration) in &P2PS {
        let r = JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        };
        for i in 1..20 {
            let t = start + duration * (i as f64 / 20.0 - 0.013);
            let got = as_array(r.sample(t));
            let want = dual_derivs(|x| p2p_generic(x, from, to, start, duration), t);
            for k in 0..5 {
                let tol = if k == 0 {
                    1e-12 * (1.0 + from.abs() + to.abs())
                } else {
                    // Coefficients reach ~5e5, so rounding in the two
                    // evaluation orders differs by ~1e-10 scaled.
                    1e-9 * scale(from, to, duration, k)
                };
                assert!(
                    close(got[k], want[k], tol),
                    "k={k} t={t}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}

#[test]
fn p2p_finite_differences_agree() {
    for &(from, to, start, duration) in &P2PS {
        let r = JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        };
        // Peak magnitude of each derivative over the motion.
        let mut peak = [0.0f64; 5];
        for i in 0..=2000 {
            let s = as_array(r.sample(start + duration * i as f64 / 2000.0));
            for k in 0..5 {
                peak[k] = peak[k].max(s[k].abs());
            }
        }
        let h = 1e-5 * duration;
        for i in 1..40 {
            let t = start + duration * (i as f64 / 40.0 + 0.004);
            let plus = as_array(r.sample(t + h));
            let minus = as_array(r.sample(t - h));
            let mid = as_array(r.sample(t));
            for k in 0..4 {
                let fd = (plus[k] - minus[k]) / (2.0 * h);
                // ~1e-5 relative to the derivative's peak magnitude.
                let tol = 1e-5 * peak[k + 1];
                assert!(
                    close(fd, mid[k + 1], tol),
                    "k={k} t={t}: fd {fd} vs {}",
                    mid[k + 1]
                );
            }
        }
    }
}

#[test]
fn constant_has_zero_derivatives() {
    let r = JointReference::Constant { value: -0.75 };
    assert_eq!(r.validate(), Ok(()));
    for t in [-1.0, 0.0, 3.5, 1e9] {
        assert_eq!(
            r.sample(t),
            ReferenceSample {
                q1d: -0.75,
                q1d_dot: 0.0,
                q1d_ddot: 0.0,
                q1d_d3: 0.0,
                q1d_d4: 0.0
            }
        );
    }
}

// ------------------------------------------------------------- validation

#[test]
fn validate_rejects_bad_parameters() {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let sin = |amplitude, omega, phase, offset| JointReference::Sinusoid {
        amplitude,
        omega,
        phase,
        offset,
    };
    let p2p = |from, to, start, duration| JointReference::PointToPoint {
        from,
        to,
        start,
        duration,
    };
    assert!(sin(1.0, 1.0, 0.0, 0.0).validate().is_ok());
    assert!(sin(0.0, 0.0, 0.0, 0.0).validate().is_ok());
    assert!(sin(nan, 1.0, 0.0, 0.0).validate().is_err());
    assert!(sin(1.0, inf, 0.0, 0.0).validate().is_err());
    assert!(sin(1.0, 1.0, -inf, 0.0).validate().is_err());
    assert!(sin(1.0, 1.0, 0.0, nan).validate().is_err());
    assert!(sin(1e300, 1e10, 0.0, 0.0).validate().is_err());

    assert!(p2p(0.0, 1.0, 0.0, 1.0).validate().is_ok());
    assert!(p2p(0.0, 1.0, -5.0, 1e-3).validate().is_ok());
    assert!(p2p(nan, 1.0, 0.0, 1.0).validate().is_err());
    assert!(p2p(0.0, inf, 0.0, 1.0).validate().is_err());
    assert!(p2p(0.0, 1.0, nan, 1.0).validate().is_err());
    assert!(p2p(0.0, 1.0, 0.0, inf).validate().is_err());
    assert!(p2p(0.0, 1.0, 0.0, nan).validate().is_err());
    assert_eq!(
        p2p(0.0, 1.0, 0.0, 0.0).validate(),
        Err(ReferenceError::DurationNotPositive)
    );
    assert!(p2p(0.0, 1.0, 0.0, -0.0).validate().is_err());
    assert!(p2p(0.0, 1.0, 0.0, -1.0).validate().is_err());
    assert!(p2p(0.0, 1.0, 0.0, 1e-100).validate().is_err());
    assert!(p2p(-1e308, 1e308, 0.0, 1.0).validate().is_err());

    assert!(JointReference::Constant { value: 0.0 }.validate().is_ok());
    assert!(JointReference::Constant { value: nan }.validate().is_err());
    assert!(JointReference::Constant { value: -inf }.validate().is_err());
}

// ---------------------------------------------------------------- arm level

#[test]
fn reference_samples_each_joint() {
    let joints = [
        JointReference::Sinusoid {
            amplitude: 0.5,
            omega: 2.0,
            phase: 0.3,
            offset: 0.1,
        },
        JointReference::PointToPoint {
            from: -1.0,
            to: 1.0,
            start: 0.5,
            duration: 2.0,
        },
        JointReference::Constant { value: 0.25 },
    ];
    let r = Reference::new(joints);
    assert_eq!(r.validate(), Ok(()));
    for t in [0.0, 0.7, 1.5, 4.0] {
        let s = r.sample(t);
        for (i, j) in joints.iter().enumerate() {
            let js = j.sample(t);
            assert_eq!(s.q1d[i], js.q1d);
            assert_eq!(s.q1d_dot[i], js.q1d_dot);
            assert_eq!(s.q1d_ddot[i], js.q1d_ddot);
            assert_eq!(s.q1d_d3[i], js.q1d_d3);
            assert_eq!(s.q1d_d4[i], js.q1d_d4);
        }
    }
    // Midpoint of the point-to-point joint at t = 1.5.
    let s = r.sample(1.5);
    assert!(close(s.q1d[1], 0.0, 1e-12));
    assert!(close(s.q1d_dot[1], 315.0 / 128.0, 1e-12));

    let bad = Reference::new([
        JointReference::Constant { value: 0.0 },
        JointReference::Constant { value: 0.0 },
        JointReference::PointToPoint {
            from: 0.0,
            to: 1.0,
            start: 0.0,
            duration: 0.0,
        },
    ]);
    assert_eq!(
        bad.validate(),
        Err((2, ReferenceError::DurationNotPositive))
    );
}

#[test]
fn sinusoid_all_and_default() {
    const R: Reference<4> = Reference::sinusoid_all(0.3, 1.5, 0.2, -0.1);
    assert_eq!(R.validate(), Ok(()));
    let s = R.sample(0.9);
    let one = JointReference::Sinusoid {
        amplitude: 0.3,
        omega: 1.5,
        phase: 0.2,
        offset: -0.1,
    }
    .sample(0.9);
    for i in 0..4 {
        assert_eq!(s.q1d[i], one.q1d);
        assert_eq!(s.q1d_d4[i], one.q1d_d4);
    }
    assert!(close(one.q1d, -0.1 + 0.3 * libm::sin(1.55), 1e-15));

    let z = ReferenceSample::<f64>::default().per_joint::<40>();
    assert!(z.q1d.iter().chain(&z.q1d_d4).all(|&v| v == 0.0));
    assert_eq!(z.q1d_dot, [0.0; 40]);
    let e = Reference::<0>::new([]);
    assert_eq!(e.validate(), Ok(()));
    assert_eq!(
        e.sample(1.0),
        ReferenceSample::<f64>::default().per_joint::<0>()
    );
}
