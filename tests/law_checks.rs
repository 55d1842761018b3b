//! Checks of every generated model module (`fjctrl::models::*`), through
//! its `Model: fjctrl::ArmModel`:
//!
//! 1. each emitted explicit partial of α1 and α2 equals the num-dual
//!    derivative of the emitted (generic) α1 or α2 — two independent
//!    derivative paths — at 128 seeded random points, to 1e-9 relative
//!    (models that emit them; see `[options] explicit_partials`);
//! 2. the fast control path equals u, ṗ1, ṗ2 computed from the partials by
//!    the formulas of `docs/control-law.md`, and so do the emitted ρ1,
//!    α2, v, ρ2 — with the emitted partials, or, for a model that does not
//!    emit them, num-dual's derivatives of the emitted α1, α2;
//! 3. α1 equals eq (9) evaluated from the emitted D, C, g (for a chain
//!    model with the recursive formulation this compares the Newton–Euler
//!    α1 with the Lagrangian D, C, g);
//! 4. the error equations of the paper's proof ((12), (22), (25), ż2)
//!    hold along the true closed-loop motion at random states.
//!
//! Half of the points use the model's gains, half each gain of each joint
//! scaled at random: the gains are per-joint (diagonal) run-time inputs.

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use fjctrl::{ALPHA1_PARTIAL_ARGS, ALPHA2_PARTIAL_ARGS, ArmModel, Gains, LawInputs};
use num_dual::Dual64;

const POINTS: usize = 128;
const REL: f64 = 1e-9;

/// The tests' seeded generator (SplitMix64), shared with fjgen's tests.
#[path = "../fjgen/tests/support/rng.rs"]
mod rng;
use rng::Rng;

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= REL * a.abs().max(b.abs()).max(scale)
}

type Vf<T, const N: usize> = fn(&LawInputs<T, N>, &Gains<T, N>) -> [T; N];

/// ∂f/∂arg by num-dual: one forward pass per column.
fn dual_jacobian<const N: usize>(
    f: Vf<Dual64, N>,
    x: &LawInputs<f64, N>,
    gains: &Gains<f64, N>,
    arg: &str,
) -> [[f64; N]; N] {
    let gd = gains.map(|v| v.map(Dual64::from));
    let mut out = [[0.0; N]; N];
    for j in 0..N {
        let mut xd = to_dual(x);
        arg_mut(&mut xd, arg)[j] = Dual64::new(arg_mut(&mut x.clone(), arg)[j], 1.0);
        let col = f(&xd, &gd);
        for i in 0..N {
            out[i][j] = col[i].eps;
        }
    }
    out
}

/// (argument, ∂α1/∂argument): emitted if the model has them, else num-dual.
fn partials1<M: ArmModel<N>, const N: usize>(
    x: &LawInputs<f64, N>,
    g: &Gains<f64, N>,
) -> Vec<(&'static str, [[f64; N]; N])> {
    match M::alpha1_partials(x, g) {
        Some(p) => ALPHA1_PARTIAL_ARGS.into_iter().zip(p).collect(),
        None => ALPHA1_PARTIAL_ARGS
            .into_iter()
            .map(|a| (a, dual_jacobian(M::alpha1::<Dual64>, x, g, a)))
            .collect(),
    }
}

/// (argument, ∂α2/∂argument): emitted if the model has them, else num-dual.
fn partials2<M: ArmModel<N>, const N: usize>(
    x: &LawInputs<f64, N>,
    g: &Gains<f64, N>,
) -> Vec<(&'static str, [[f64; N]; N])> {
    match M::alpha2_partials(x, g) {
        Some(p) => ALPHA2_PARTIAL_ARGS.into_iter().zip(p).collect(),
        None => ALPHA2_PARTIAL_ARGS
            .into_iter()
            .map(|a| (a, dual_jacobian(M::alpha2::<Dual64>, x, g, a)))
            .collect(),
    }
}

fn arg_mut<'a, T, const N: usize>(x: &'a mut LawInputs<T, N>, name: &str) -> &'a mut [T; N] {
    match name {
        "q1" => &mut x.q1,
        "x1" => &mut x.x1,
        "p1" => &mut x.p1,
        "p2" => &mut x.p2,
        "q1d" => &mut x.q1d,
        "q1d_dot" => &mut x.q1d_dot,
        "q1d_ddot" => &mut x.q1d_ddot,
        "q1d_d3" => &mut x.q1d_d3,
        "q1d_d4" => &mut x.q1d_d4,
        _ => panic!("no argument {name}"),
    }
}

fn to_dual<const N: usize>(x: &LawInputs<f64, N>) -> LawInputs<Dual64, N> {
    let d = |v: &[f64; N]| v.map(Dual64::from_re);
    LawInputs {
        q1: d(&x.q1),
        x1: d(&x.x1),
        p1: d(&x.p1),
        p2: d(&x.p2),
        q1d: d(&x.q1d),
        q1d_dot: d(&x.q1d_dot),
        q1d_ddot: d(&x.q1d_ddot),
        q1d_d3: d(&x.q1d_d3),
        q1d_d4: d(&x.q1d_d4),
    }
}

fn mat_vec<const N: usize>(m: &[[f64; N]; N], v: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| (0..N).map(|j| m[i][j] * v[j]).sum())
}

fn points<M: ArmModel<N>, const N: usize>(seed: u64) -> Vec<(LawInputs<f64, N>, Gains<f64, N>)> {
    let mut rng = Rng::new(seed);
    let (lo, hi): (Vec<f64>, Vec<f64>) = match M::LIMITS {
        Some(l) => l.iter().copied().unzip(),
        None => (vec![-3.0; N], vec![3.0; N]),
    };
    (0..POINTS)
        .map(|k| {
            let q1: [f64; N] = std::array::from_fn(|i| rng.uniform(lo[i], hi[i]));
            let x = LawInputs {
                q1,
                x1: std::array::from_fn(|i| q1[i] + rng.uniform(-0.5, 0.5)),
                p1: rng.array(-2.0, 2.0),
                p2: rng.array(-2.0, 2.0),
                q1d: std::array::from_fn(|i| q1[i] + rng.uniform(-0.5, 0.5)),
                q1d_dot: rng.array(-1.0, 1.0),
                q1d_ddot: rng.array(-1.0, 1.0),
                q1d_d3: rng.array(-1.0, 1.0),
                q1d_d4: rng.array(-1.0, 1.0),
            };
            // Every other point with each gain of each joint scaled at
            // random: gains are run-time inputs, one per joint.
            let g = M::DEFAULT_GAINS;
            let gains = if k % 2 == 0 {
                g
            } else {
                g.map(|v| v.map(|x| x * rng.uniform(0.5, 2.0)))
            };
            (x, gains)
        })
        .collect()
}

fn check_partials<M: ArmModel<N>, const N: usize>() {
    assert!(M::EXPLICIT_PARTIALS);
    let mut worst = 0.0f64;
    for (x, gains) in points::<M, N>(0xA1FA) {
        let e1 = M::alpha1_partials(&x, &gains).expect("emitted");
        let e2 = M::alpha2_partials(&x, &gains).expect("emitted");
        let emitted1 = ALPHA1_PARTIAL_ARGS
            .iter()
            .zip(e1)
            .map(|(a, m)| (1, M::alpha1::<Dual64> as Vf<Dual64, N>, *a, m));
        let emitted2 = ALPHA2_PARTIAL_ARGS
            .iter()
            .zip(e2)
            .map(|(a, m)| (2, M::alpha2::<Dual64> as Vf<Dual64, N>, *a, m));
        for (alpha, f, arg, emitted) in emitted1.chain(emitted2) {
            let dual = dual_jacobian(f, &x, &gains, arg);
            for i in 0..N {
                for j in 0..N {
                    let (a, b) = (emitted[i][j], dual[i][j]);
                    let scale = 1.0;
                    worst = worst.max((a - b).abs() / a.abs().max(b.abs()).max(scale));
                    assert!(
                        close(a, b, scale),
                        "{}: dalpha{alpha}_d{arg}[{i}][{j}] = {a:e}, num-dual gives {b:e} at {x:?}, {gains:?}",
                        M::NAME
                    );
                }
            }
        }
    }
    eprintln!(
        "{}: worst relative difference of partials vs num-dual: {worst:e}",
        M::NAME
    );
}

/// The contract's formulas from the explicit partials.
fn check_fast_path<M: ArmModel<N>, const N: usize>() {
    let mut worst = 0.0f64;
    for (x, g) in points::<M, N>(0xFA57) {
        let list1 = partials1::<M, N>(&x, &g);
        let list2 = partials2::<M, N>(&x, &g);
        let p = |name: &str, list: &[(&str, [[f64; N]; N])]| -> [[f64; N]; N] {
            list.iter()
                .find(|(a, _)| *a == name)
                .map(|(_, m)| *m)
                .expect("partial")
        };
        let a1 = M::alpha1(&x, &g);
        let a2 = M::alpha2(&x, &g);
        let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
        let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1[i] * e1[i]);
        let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1[i] * e1[i]);
        let p1_dot: [f64; N] =
            std::array::from_fn(|i| -g.l1[i] * r1_hat[i] + g.l1[i] * g.lambda1[i] * e1[i]);
        let z1: [f64; N] = std::array::from_fn(|i| x.x1[i] - a1[i]);
        // ρ1 (after eq 19)
        let terms1 = [
            mat_vec(&p("q1", &list1), &v1),
            mat_vec(&p("q1d", &list1), &x.q1d_dot),
            mat_vec(&p("q1d_dot", &list1), &x.q1d_ddot),
            mat_vec(&p("q1d_ddot", &list1), &x.q1d_d3),
            mat_vec(&p("p1", &list1), &p1_dot),
        ];
        let rho1: [f64; N] = std::array::from_fn(|i| terms1.iter().map(|t| t[i]).sum());
        let da1_r1 = mat_vec(&p("q1", &list1), &r1_hat);
        // α2 (eq 21)
        let alpha2: [f64; N] =
            std::array::from_fn(|i| -r1_hat[i] - g.k1[i] * z1[i] + da1_r1[i] + rho1[i]);
        let x2_hat: [f64; N] = std::array::from_fn(|i| x.p2[i] + g.l2[i] * x.x1[i]);
        let z2: [f64; N] = std::array::from_fn(|i| x2_hat[i] - a2[i]);
        let da2_dx1 = p("x1", &list2);
        let da2_z2 = mat_vec(&da2_dx1, &z2);
        let v: [f64; N] = std::array::from_fn(|i| z1[i] - da2_z2[i] + g.l2[i] * z2[i]);
        let terms2 = [
            mat_vec(&p("q1", &list2), &v1),
            mat_vec(&p("q1d", &list2), &x.q1d_dot),
            mat_vec(&p("q1d_dot", &list2), &x.q1d_ddot),
            mat_vec(&p("q1d_ddot", &list2), &x.q1d_d3),
            mat_vec(&p("q1d_d3", &list2), &x.q1d_d4),
            mat_vec(&p("p1", &list2), &p1_dot),
        ];
        let rho2: [f64; N] = std::array::from_fn(|i| {
            (M::STIFFNESS[i] * (x.x1[i] - x.q1[i]) + M::ACTUATOR_DAMPING[i] * x2_hat[i])
                / M::ACTUATOR_INERTIA[i]
                - v[i]
                + terms2.iter().map(|t| t[i]).sum::<f64>()
        });
        let da2_r1 = mat_vec(&p("q1", &list2), &r1_hat);
        let da2_x2 = mat_vec(&da2_dx1, &x2_hat);
        // u (eq 28), ṗ2 (eq 24)
        let u: [f64; N] = std::array::from_fn(|i| {
            M::ACTUATOR_INERTIA[i] * (-z1[i] - g.k2[i] * z2[i] + da2_r1[i] + da2_x2[i] + rho2[i])
        });
        let p2_dot: [f64; N] = std::array::from_fn(|i| {
            M::STIFFNESS[i] / M::ACTUATOR_INERTIA[i] * (x.q1[i] - x.x1[i])
                - (M::ACTUATOR_DAMPING[i] / M::ACTUATOR_INERTIA[i] + g.l2[i]) * x2_hat[i]
                + u[i] / M::ACTUATOR_INERTIA[i]
                + v[i]
        });
        let fast = M::control(&x, &g);
        // Scale for the comparison: the sizes of the terms that are summed,
        // so that cancellation between large terms is not mistaken for error.
        let size = |vs: &[[f64; N]]| -> [f64; N] {
            std::array::from_fn(|i| vs.iter().map(|t| t[i].abs()).sum::<f64>().max(1.0))
        };
        let u_scale = size(&[
            da2_r1,
            da2_x2,
            rho2,
            std::array::from_fn(|i| g.k2[i] * z2[i]),
            terms2[0],
            terms2[5],
        ]);
        for (what, got, want, scale) in [
            ("rho1", M::rho1(&x, &g), rho1, size(&terms1)),
            (
                "alpha2",
                a2,
                alpha2,
                size(&[rho1, da1_r1, std::array::from_fn(|i| g.k1[i] * z1[i])]),
            ),
            ("v", M::v(&x, &g), v, size(&[z1, da2_z2])),
            ("v of control", fast.v, v, size(&[z1, da2_z2])),
            ("rho2", M::rho2(&x, &g), rho2, size(&terms2)),
            (
                "u",
                fast.u,
                u,
                u_scale.map(|s| s * M::ACTUATOR_INERTIA.iter().cloned().fold(1.0, f64::max)),
            ),
            ("p1_dot", fast.p1_dot, p1_dot, size(&[p1_dot])),
            ("p2_dot", fast.p2_dot, p2_dot, size(&[u_scale, x2_hat, v])),
        ] {
            for i in 0..N {
                worst = worst.max((got[i] - want[i]).abs() / scale[i]);
                assert!(
                    (got[i] - want[i]).abs() <= REL * scale[i],
                    "{}: {what}[{i}]: emitted {:e}, contract formula {:e} (scale {:e}) at {x:?}, {g:?}",
                    M::NAME,
                    got[i],
                    want[i],
                    scale[i]
                );
            }
        }
    }
    eprintln!(
        "{}: worst relative difference fast path vs contract formulas: {worst:e}",
        M::NAME
    );
}

/// α1 from eq (9) with the emitted D, C, g.
fn check_alpha1<M: ArmModel<N>, const N: usize>() {
    for (x, g) in points::<M, N>(0xA1) {
        let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
        let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1[i] * e1[i]);
        let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1[i] * e1[i]);
        let q1_dot_hat: [f64; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
        let a: [f64; N] = std::array::from_fn(|i| {
            x.q1d_ddot[i] - g.lambda1[i] * r1_hat[i] + g.lambda1[i] * g.lambda1[i] * e1[i]
        });
        let da = mat_vec(&M::inertia(&x.q1), &a);
        let cv = mat_vec(&M::coriolis(&x.q1, &q1_dot_hat), &v1);
        let gr = M::gravity(&x.q1);
        let emitted = M::alpha1(&x, &g);
        for i in 0..N {
            let want = x.q1[i] + (da[i] + cv[i] + gr[i] - g.kd[i] * r1_hat[i]) / M::STIFFNESS[i];
            let scale = (da[i].abs() + cv[i].abs() + gr[i].abs() + (g.kd[i] * r1_hat[i]).abs())
                / M::STIFFNESS[i]
                + x.q1[i].abs();
            assert!(
                close(emitted[i], want, scale),
                "{}: alpha1[{i}] = {}, eq 9 gives {want}",
                M::NAME,
                emitted[i]
            );
        }
    }
}

/// The derivative of α1 or α2 along `motion` (the eps parts of the inputs):
/// one num-dual pass through the emitted generic function.
fn along<const N: usize>(
    f: Vf<Dual64, N>,
    x: &LawInputs<f64, N>,
    motion: &LawInputs<f64, N>,
    g: &Gains<f64, N>,
) -> [f64; N] {
    let d = |re: &[f64; N], eps: &[f64; N]| -> [Dual64; N] {
        std::array::from_fn(|i| Dual64::new(re[i], eps[i]))
    };
    let xd = LawInputs {
        q1: d(&x.q1, &motion.q1),
        x1: d(&x.x1, &motion.x1),
        p1: d(&x.p1, &motion.p1),
        p2: d(&x.p2, &motion.p2),
        q1d: d(&x.q1d, &motion.q1d),
        q1d_dot: d(&x.q1d_dot, &motion.q1d_dot),
        q1d_ddot: d(&x.q1d_ddot, &motion.q1d_ddot),
        q1d_d3: d(&x.q1d_d3, &motion.q1d_d3),
        q1d_d4: d(&x.q1d_d4, &motion.q1d_d4),
    };
    f(&xd, &g.map(|v| v.map(Dual64::from))).map(|y| y.eps)
}

/// One error equation at one point: its name, its two sides, and the sizes
/// of the terms summed (the comparison's scale).
type Equation<const N: usize> = (&'static str, [f64; N], [f64; N], [f64; N]);

/// The error equations of the paper's proof hold at random closed-loop
/// states with per-joint (diagonal) gains: the law's derivation goes
/// through with Λ1, Kd, L1, K1, K2, L2 diagonal. At each point the true link
/// and actuator velocities q̇1, x2 are drawn too, and every time derivative
/// is taken along the true closed-loop motion (the plant (1)–(2) under the
/// emitted u, the observers by the emitted ṗ1, ṗ2) by num-dual through the
/// emitted α1, α2:
///
/// - (12): `D ṙ1 + C(q1, q̇1) r1 + Kd r1 = D Λ1 r̃1 + Kd r̃1 − C(q1, q̇1) v1
///   + C(q1, q̂̇1) v1 + K z1`;
/// - (10)–(11): `r̂̇1 = L1 r̃1`;
/// - (22): `ż1 = −r̂1 − K1 z1 + z2 + x̃2 − ∂α1/∂q1 r̃1`;
/// - (25), correction 3: `x̃̇2 = −(L2 + J⁻¹B) x̃2 − v`;
/// - ż2 after (27) with u of (28): `ż2 = −z1 − K2 z2 + (K1 + L2) x̃2
///   − ∂α2/∂q1 r̃1` (∂α2/∂x1 = −K1).
fn check_error_equations<M: ArmModel<N>, const N: usize>() {
    let mut rng = Rng::new(0xE44);
    let mut worst = 0.0f64;
    let (k, j, b) = (M::STIFFNESS, M::ACTUATOR_INERTIA, M::ACTUATOR_DAMPING);
    for (x, g) in points::<M, N>(0xE22) {
        let dq1: [f64; N] = rng.array(-1.0, 1.0);
        let x2: [f64; N] = rng.array(-1.0, 1.0);
        let out = M::control(&x, &g);
        let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
        let de1: [f64; N] = std::array::from_fn(|i| dq1[i] - x.q1d_dot[i]);
        let r1: [f64; N] = std::array::from_fn(|i| de1[i] + g.lambda1[i] * e1[i]);
        let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1[i] * e1[i]);
        let r1_tilde: [f64; N] = std::array::from_fn(|i| r1[i] - r1_hat[i]);
        let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1[i] * e1[i]);
        let q1_dot_hat: [f64; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
        let x2_hat: [f64; N] = std::array::from_fn(|i| x.p2[i] + g.l2[i] * x.x1[i]);
        let x2_tilde: [f64; N] = std::array::from_fn(|i| x2[i] - x2_hat[i]);
        let (a1, a2) = (M::alpha1(&x, &g), M::alpha2(&x, &g));
        let z1: [f64; N] = std::array::from_fn(|i| x.x1[i] - a1[i]);
        let z2: [f64; N] = std::array::from_fn(|i| x2_hat[i] - a2[i]);
        // The true motion: the plant's ẋ1 = x2, ẋ2 from (2), the
        // observers' ṗ1, ṗ2, the reference one derivative up.
        let dx2: [f64; N] =
            std::array::from_fn(|i| (out.u[i] - b[i] * x2[i] - k[i] * (x.x1[i] - x.q1[i])) / j[i]);
        let zero = [0.0; N];
        let motion = LawInputs {
            q1: dq1,
            x1: x2,
            p1: out.p1_dot,
            p2: out.p2_dot,
            q1d: x.q1d_dot,
            q1d_dot: x.q1d_ddot,
            q1d_ddot: x.q1d_d3,
            q1d_d3: x.q1d_d4,
            q1d_d4: zero,
        };
        let da1 = along(M::alpha1::<Dual64>, &x, &motion, &g);
        let da2 = along(M::alpha2::<Dual64>, &x, &motion, &g);
        let only_q1 = LawInputs {
            q1: r1_tilde,
            x1: zero,
            p1: zero,
            p2: zero,
            q1d: zero,
            q1d_dot: zero,
            q1d_ddot: zero,
            q1d_d3: zero,
            q1d_d4: zero,
        };
        let da1_r1t = along(M::alpha1::<Dual64>, &x, &only_q1, &g);
        let da2_r1t = along(M::alpha2::<Dual64>, &x, &only_q1, &g);
        // D ṙ1 with D q̈1 = K (x1 − q1) − C(q1, q̇1) q̇1 − g (1).
        let d = M::inertia(&x.q1);
        let c = M::coriolis(&x.q1, &dq1);
        let c_hat = M::coriolis(&x.q1, &q1_dot_hat);
        let gr = M::gravity(&x.q1);
        let d_q1dd = mat_vec(&d, &x.q1d_ddot);
        let c_dq1 = mat_vec(&c, &dq1);
        let lambda_de1: [f64; N] = std::array::from_fn(|i| g.lambda1[i] * de1[i]);
        let d_lambda_de1 = mat_vec(&d, &lambda_de1);
        let d_r1_dot: [f64; N] = std::array::from_fn(|i| {
            k[i] * (x.x1[i] - x.q1[i]) - c_dq1[i] - gr[i] - d_q1dd[i] + d_lambda_de1[i]
        });
        let c_r1 = mat_vec(&c, &r1);
        let lambda_r1t: [f64; N] = std::array::from_fn(|i| g.lambda1[i] * r1_tilde[i]);
        let d_lambda_r1t = mat_vec(&d, &lambda_r1t);
        let c_v1 = mat_vec(&c, &v1);
        let c_hat_v1 = mat_vec(&c_hat, &v1);
        let r1_hat_dot: [f64; N] = std::array::from_fn(|i| out.p1_dot[i] + g.l1[i] * de1[i]);
        let mut equations: Vec<Equation<N>> = Vec::new();
        let mut eq = |name, terms_l: &[[f64; N]], terms_r: &[[f64; N]]| {
            let sum = |t: &[[f64; N]]| -> [f64; N] {
                std::array::from_fn(|i| t.iter().map(|v| v[i]).sum())
            };
            let size = std::array::from_fn(|i| {
                terms_l
                    .iter()
                    .chain(terms_r)
                    .map(|v| v[i].abs())
                    .sum::<f64>()
                    .max(1.0)
            });
            equations.push((name, sum(terms_l), sum(terms_r), size));
        };
        let per = |f: &dyn Fn(usize) -> f64| -> [f64; N] { std::array::from_fn(f) };
        eq(
            "(12)",
            &[d_r1_dot, c_r1, per(&|i| g.kd[i] * r1[i])],
            &[
                d_lambda_r1t,
                per(&|i| g.kd[i] * r1_tilde[i]),
                per(&|i| -c_v1[i]),
                c_hat_v1,
                per(&|i| k[i] * z1[i]),
            ],
        );
        eq(
            "(10)-(11)",
            &[r1_hat_dot],
            &[per(&|i| g.l1[i] * r1_tilde[i])],
        );
        eq(
            "(22)",
            &[per(&|i| x2[i] - da1[i])],
            &[
                per(&|i| -r1_hat[i]),
                per(&|i| -g.k1[i] * z1[i]),
                z2,
                x2_tilde,
                per(&|i| -da1_r1t[i]),
            ],
        );
        eq(
            "(25)",
            &[per(&|i| dx2[i] - out.p2_dot[i] - g.l2[i] * x2[i])],
            &[
                per(&|i| -(g.l2[i] + b[i] / j[i]) * x2_tilde[i]),
                per(&|i| -out.v[i]),
            ],
        );
        eq(
            "z2 dot (27)-(28)",
            &[per(&|i| out.p2_dot[i] + g.l2[i] * x2[i] - da2[i])],
            &[
                per(&|i| -z1[i]),
                per(&|i| -g.k2[i] * z2[i]),
                per(&|i| (g.k1[i] + g.l2[i]) * x2_tilde[i]),
                per(&|i| -da2_r1t[i]),
            ],
        );
        for (name, left, right, size) in equations {
            for i in 0..N {
                let rel = (left[i] - right[i]).abs() / size[i];
                worst = worst.max(rel);
                assert!(
                    rel <= REL,
                    "{}: {name}[{i}]: {:e} vs {:e} (terms {:e}) at {x:?}, {g:?}",
                    M::NAME,
                    left[i],
                    right[i],
                    size[i]
                );
            }
        }
    }
    eprintln!(
        "{}: worst relative residual of the error equations: {worst:e}",
        M::NAME
    );
}

macro_rules! model_checks {
    ($m:ident) => {
        mod $m {
            use super::*;
            use fjctrl::models::$m as m;

            type M = m::Model;
            const N: usize = m::N;

            #[test]
            fn partials_equal_num_dual_derivatives() {
                if m::EXPLICIT_PARTIALS {
                    check_partials::<M, N>();
                } else {
                    let (x, g) = points::<M, N>(1).swap_remove(0);
                    assert!(<M as ArmModel<N>>::alpha1_partials(&x, &g).is_none());
                    assert!(<M as ArmModel<N>>::alpha2_partials(&x, &g).is_none());
                }
            }

            #[test]
            fn fast_path_equals_contract_formulas() {
                check_fast_path::<M, N>();
            }

            #[test]
            fn error_equations_hold_with_per_joint_gains() {
                check_error_equations::<M, N>();
            }

            #[test]
            fn alpha1_is_eq_9() {
                check_alpha1::<M, N>();
            }

            #[test]
            fn dalpha2_dx1_is_minus_k1_identity() {
                for (x, g) in points::<M, N>(7) {
                    let d = partials2::<M, N>(&x, &g)[1].1;
                    for i in 0..N {
                        for j in 0..N {
                            assert!(
                                (d[i][j] - if i == j { -g.k1[i] } else { 0.0 }).abs()
                                    <= 1e-12 * g.k1[i],
                                "{}: dalpha2_dx1[{i}][{j}] = {}",
                                m::NAME,
                                d[i][j]
                            );
                        }
                    }
                }
            }
        }
    };
}

fjctrl::for_each_model!(model_checks);

/// The two-link model's D, C, g are the paper's (section 4.2).
#[test]
fn two_link_dynamics_are_the_papers() {
    use fjctrl::models::two_link as m;
    let (a1, a2, a3, a4, a5) = (3.31, 0.116, 0.16, 2.274, 45.366);
    let mut rng = Rng::new(42);
    for _ in 0..POINTS {
        let q: [f64; 2] = rng.array(-3.0, 3.0);
        let dq: [f64; 2] = rng.array(-2.0, 2.0);
        let (c1, c2, s2, c12) = (q[0].cos(), q[1].cos(), q[1].sin(), (q[0] + q[1]).cos());
        let d = [[a1 + 2.0 * a3 * c2, a2 + a3 * c2], [a2 + a3 * c2, a2]];
        let c = [
            [-a3 * dq[1] * s2, -a3 * (dq[0] + dq[1]) * s2],
            [a3 * dq[0] * s2, 0.0],
        ];
        let g = [a4 * c12 + a5 * c1, a4 * c12];
        let (ed, ec, eg) = (m::inertia(&q), m::coriolis(&q, &dq), m::gravity(&q));
        for i in 0..2 {
            assert!(close(eg[i], g[i], 1.0));
            for j in 0..2 {
                assert!(close(ed[i][j], d[i][j], 1.0), "D[{i}][{j}]");
                assert!(close(ec[i][j], c[i][j], 1.0), "C[{i}][{j}]");
            }
        }
    }
}
