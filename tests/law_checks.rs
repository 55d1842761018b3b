//! Checks of every generated model module (`fjctrl::models::*`):
//!
//! 1. each emitted explicit partial of α1 and α2 equals the num-dual
//!    derivative of the emitted (generic) α1 or α2 — two independent
//!    derivative paths — at 128 seeded random points, to 1e-9 relative;
//! 2. the fast control path equals u, ṗ1, ṗ2 computed from the explicit
//!    partials by the contract's formulas (control-law.md), and so do the
//!    emitted ρ1, α2, v, ρ2;
//! 3. α1 equals eq (9) evaluated from the emitted D, C, g.

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use fjctrl::{ControlOutput, Gains, LawInputs};
use num_dual::Dual64;

const POINTS: usize = 128;
const REL: f64 = 1e-9;

/// SplitMix64: seeded, reproducible points.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn vec<const N: usize>(&mut self, lo: f64, hi: f64) -> [f64; N] {
        std::array::from_fn(|_| self.uniform(lo, hi))
    }
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= REL * a.abs().max(b.abs()).max(scale)
}

type Vf<T, const N: usize> = fn(&LawInputs<T, N>, &Gains<T>) -> [T; N];
type Mf<const N: usize> = fn(&LawInputs<f64, N>, &Gains<f64>) -> [[f64; N]; N];

/// The emitted functions of one model.
struct Module<const N: usize> {
    name: &'static str,
    alpha1_dual: Vf<Dual64, N>,
    alpha2_dual: Vf<Dual64, N>,
    alpha1: Vf<f64, N>,
    alpha2: Vf<f64, N>,
    rho1: Vf<f64, N>,
    rho2: Vf<f64, N>,
    v: Vf<f64, N>,
    control: fn(&LawInputs<f64, N>, &Gains<f64>) -> ControlOutput<f64, N>,
    inertia: fn(&[f64; N]) -> [[f64; N]; N],
    coriolis: fn(&[f64; N], &[f64; N]) -> [[f64; N]; N],
    gravity: fn(&[f64; N]) -> [f64; N],
    /// (argument, ∂α1/∂argument)
    partials1: [(&'static str, Mf<N>); 5],
    /// (argument, ∂α2/∂argument)
    partials2: [(&'static str, Mf<N>); 7],
    gains: Gains<f64>,
    k: [f64; N],
    j: [f64; N],
    b: [f64; N],
    limits: Option<[(f64, f64); N]>,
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

fn points<const N: usize>(m: &Module<N>, seed: u64) -> Vec<(LawInputs<f64, N>, Gains<f64>)> {
    let mut rng = Rng(seed);
    let (lo, hi): (Vec<f64>, Vec<f64>) = match m.limits {
        Some(l) => l.iter().copied().unzip(),
        None => (vec![-3.0; N], vec![3.0; N]),
    };
    (0..POINTS)
        .map(|k| {
            let q1: [f64; N] = std::array::from_fn(|i| rng.uniform(lo[i], hi[i]));
            let x = LawInputs {
                q1,
                x1: std::array::from_fn(|i| q1[i] + rng.uniform(-0.5, 0.5)),
                p1: rng.vec(-2.0, 2.0),
                p2: rng.vec(-2.0, 2.0),
                q1d: std::array::from_fn(|i| q1[i] + rng.uniform(-0.5, 0.5)),
                q1d_dot: rng.vec(-1.0, 1.0),
                q1d_ddot: rng.vec(-1.0, 1.0),
                q1d_d3: rng.vec(-1.0, 1.0),
                q1d_d4: rng.vec(-1.0, 1.0),
            };
            // Every other point with gains scaled at random: gains are run-time inputs.
            let g = m.gains;
            let gains = if k % 2 == 0 {
                g
            } else {
                let mut s = || rng.uniform(0.5, 2.0);
                Gains {
                    lambda1: g.lambda1 * s(),
                    kd: g.kd * s(),
                    l1: g.l1 * s(),
                    k1: g.k1 * s(),
                    k2: g.k2 * s(),
                    l2: g.l2 * s(),
                }
            };
            (x, gains)
        })
        .collect()
}

fn check_partials<const N: usize>(m: &Module<N>) {
    let mut worst = 0.0f64;
    for (x, gains) in points(m, 0xA1FA) {
        let gd = gains.cast::<Dual64>();
        for (alpha, f, partials) in [
            (1, m.alpha1_dual, &m.partials1[..]),
            (2, m.alpha2_dual, &m.partials2[..]),
        ] {
            for &(arg, partial) in partials {
                let emitted = partial(&x, &gains);
                for j in 0..N {
                    let mut xd = to_dual(&x);
                    arg_mut(&mut xd, arg)[j] = Dual64::new(arg_mut(&mut x.clone(), arg)[j], 1.0);
                    let col = f(&xd, &gd);
                    for i in 0..N {
                        let (a, b) = (emitted[i][j], col[i].eps);
                        let scale = 1.0;
                        worst = worst.max((a - b).abs() / a.abs().max(b.abs()).max(scale));
                        assert!(
                            close(a, b, scale),
                            "{}: dalpha{alpha}_d{arg}[{i}][{j}] = {a:e}, num-dual gives {b:e} at {x:?}, {gains:?}",
                            m.name
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "{}: worst relative difference of partials vs num-dual: {worst:e}",
        m.name
    );
}

/// The contract's formulas from the explicit partials.
fn check_fast_path<const N: usize>(m: &Module<N>) {
    let mut worst = 0.0f64;
    for (x, g) in points(m, 0xFA57) {
        let p = |name: &str, list: &[(&str, Mf<N>)]| -> [[f64; N]; N] {
            let f = list
                .iter()
                .find(|(a, _)| *a == name)
                .map(|(_, f)| *f)
                .expect("partial");
            f(&x, &g)
        };
        let a1 = (m.alpha1)(&x, &g);
        let a2 = (m.alpha2)(&x, &g);
        let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
        let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1 * e1[i]);
        let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1 * e1[i]);
        let p1_dot: [f64; N] =
            std::array::from_fn(|i| -g.l1 * r1_hat[i] + g.l1 * g.lambda1 * e1[i]);
        let z1: [f64; N] = std::array::from_fn(|i| x.x1[i] - a1[i]);
        // ρ1 (after eq 19)
        let terms1 = [
            mat_vec(&p("q1", &m.partials1), &v1),
            mat_vec(&p("q1d", &m.partials1), &x.q1d_dot),
            mat_vec(&p("q1d_dot", &m.partials1), &x.q1d_ddot),
            mat_vec(&p("q1d_ddot", &m.partials1), &x.q1d_d3),
            mat_vec(&p("p1", &m.partials1), &p1_dot),
        ];
        let rho1: [f64; N] = std::array::from_fn(|i| terms1.iter().map(|t| t[i]).sum());
        let da1_r1 = mat_vec(&p("q1", &m.partials1), &r1_hat);
        // α2 (eq 21)
        let alpha2: [f64; N] =
            std::array::from_fn(|i| -r1_hat[i] - g.k1 * z1[i] + da1_r1[i] + rho1[i]);
        let x2_hat: [f64; N] = std::array::from_fn(|i| x.p2[i] + g.l2 * x.x1[i]);
        let z2: [f64; N] = std::array::from_fn(|i| x2_hat[i] - a2[i]);
        let da2_dx1 = p("x1", &m.partials2);
        let da2_z2 = mat_vec(&da2_dx1, &z2);
        let v: [f64; N] = std::array::from_fn(|i| z1[i] - da2_z2[i] + g.l2 * z2[i]);
        let terms2 = [
            mat_vec(&p("q1", &m.partials2), &v1),
            mat_vec(&p("q1d", &m.partials2), &x.q1d_dot),
            mat_vec(&p("q1d_dot", &m.partials2), &x.q1d_ddot),
            mat_vec(&p("q1d_ddot", &m.partials2), &x.q1d_d3),
            mat_vec(&p("q1d_d3", &m.partials2), &x.q1d_d4),
            mat_vec(&p("p1", &m.partials2), &p1_dot),
        ];
        let rho2: [f64; N] = std::array::from_fn(|i| {
            (m.k[i] * (x.x1[i] - x.q1[i]) + m.b[i] * x2_hat[i]) / m.j[i] - v[i]
                + terms2.iter().map(|t| t[i]).sum::<f64>()
        });
        let da2_r1 = mat_vec(&p("q1", &m.partials2), &r1_hat);
        let da2_x2 = mat_vec(&da2_dx1, &x2_hat);
        // u (eq 28), ṗ2 (eq 24)
        let u: [f64; N] = std::array::from_fn(|i| {
            m.j[i] * (-z1[i] - g.k2 * z2[i] + da2_r1[i] + da2_x2[i] + rho2[i])
        });
        let p2_dot: [f64; N] = std::array::from_fn(|i| {
            m.k[i] / m.j[i] * (x.q1[i] - x.x1[i]) - (m.b[i] / m.j[i] + g.l2) * x2_hat[i]
                + u[i] / m.j[i]
                + v[i]
        });
        let fast = (m.control)(&x, &g);
        // Scale for the comparison: the sizes of the terms that are summed,
        // so that cancellation between large terms is not mistaken for error.
        let size = |vs: &[[f64; N]]| -> [f64; N] {
            std::array::from_fn(|i| vs.iter().map(|t| t[i].abs()).sum::<f64>().max(1.0))
        };
        let u_scale = size(&[
            da2_r1,
            da2_x2,
            rho2,
            z2.map(|z| g.k2 * z),
            terms2[0],
            terms2[5],
        ]);
        for (what, got, want, scale) in [
            ("rho1", (m.rho1)(&x, &g), rho1, size(&terms1)),
            (
                "alpha2",
                a2,
                alpha2,
                size(&[rho1, da1_r1, z1.map(|z| g.k1 * z)]),
            ),
            ("v", (m.v)(&x, &g), v, size(&[z1, da2_z2])),
            ("rho2", (m.rho2)(&x, &g), rho2, size(&terms2)),
            (
                "u",
                fast.u,
                u,
                u_scale.map(|s| s * m.j.iter().cloned().fold(1.0, f64::max)),
            ),
            ("p1_dot", fast.p1_dot, p1_dot, size(&[p1_dot])),
            ("p2_dot", fast.p2_dot, p2_dot, size(&[u_scale, x2_hat, v])),
        ] {
            for i in 0..N {
                worst = worst.max((got[i] - want[i]).abs() / scale[i]);
                assert!(
                    (got[i] - want[i]).abs() <= REL * scale[i],
                    "{}: {what}[{i}]: emitted {:e}, contract formula {:e} (scale {:e}) at {x:?}, {g:?}",
                    m.name,
                    got[i],
                    want[i],
                    scale[i]
                );
            }
        }
    }
    eprintln!(
        "{}: worst relative difference fast path vs contract formulas: {worst:e}",
        m.name
    );
}

/// α1 from eq (9) with the emitted D, C, g.
fn check_alpha1<const N: usize>(m: &Module<N>) {
    for (x, g) in points(m, 0xA1) {
        let e1: [f64; N] = std::array::from_fn(|i| x.q1[i] - x.q1d[i]);
        let r1_hat: [f64; N] = std::array::from_fn(|i| x.p1[i] + g.l1 * e1[i]);
        let v1: [f64; N] = std::array::from_fn(|i| x.q1d_dot[i] - g.lambda1 * e1[i]);
        let q1_dot_hat: [f64; N] = std::array::from_fn(|i| r1_hat[i] + v1[i]);
        let a: [f64; N] = std::array::from_fn(|i| {
            x.q1d_ddot[i] - g.lambda1 * r1_hat[i] + g.lambda1 * g.lambda1 * e1[i]
        });
        let da = mat_vec(&(m.inertia)(&x.q1), &a);
        let cv = mat_vec(&(m.coriolis)(&x.q1, &q1_dot_hat), &v1);
        let gr = (m.gravity)(&x.q1);
        let emitted = (m.alpha1)(&x, &g);
        for i in 0..N {
            let want = x.q1[i] + (da[i] + cv[i] + gr[i] - g.kd * r1_hat[i]) / m.k[i];
            let scale = (da[i].abs() + cv[i].abs() + gr[i].abs() + (g.kd * r1_hat[i]).abs())
                / m.k[i]
                + x.q1[i].abs();
            assert!(
                close(emitted[i], want, scale),
                "{}: alpha1[{i}] = {}, eq 9 gives {want}",
                m.name,
                emitted[i]
            );
        }
    }
}

macro_rules! model_checks {
    ($m:ident) => {
        mod $m {
            use super::*;
            use fjctrl::models::$m as m;

            fn module() -> Module<{ m::N }> {
                Module {
                    name: m::NAME,
                    alpha1_dual: m::alpha1::<Dual64>,
                    alpha2_dual: m::alpha2::<Dual64>,
                    alpha1: m::alpha1::<f64>,
                    alpha2: m::alpha2::<f64>,
                    rho1: m::rho1::<f64>,
                    rho2: m::rho2::<f64>,
                    v: m::v::<f64>,
                    control: m::control::<f64>,
                    inertia: m::inertia::<f64>,
                    coriolis: m::coriolis::<f64>,
                    gravity: m::gravity::<f64>,
                    partials1: [
                        ("q1", m::dalpha1_dq1::<f64>),
                        ("q1d", m::dalpha1_dq1d::<f64>),
                        ("q1d_dot", m::dalpha1_dq1d_dot::<f64>),
                        ("q1d_ddot", m::dalpha1_dq1d_ddot::<f64>),
                        ("p1", m::dalpha1_dp1::<f64>),
                    ],
                    partials2: [
                        ("q1", m::dalpha2_dq1::<f64>),
                        ("x1", m::dalpha2_dx1::<f64>),
                        ("q1d", m::dalpha2_dq1d::<f64>),
                        ("q1d_dot", m::dalpha2_dq1d_dot::<f64>),
                        ("q1d_ddot", m::dalpha2_dq1d_ddot::<f64>),
                        ("q1d_d3", m::dalpha2_dq1d_d3::<f64>),
                        ("p1", m::dalpha2_dp1::<f64>),
                    ],
                    gains: m::DEFAULT_GAINS,
                    k: m::STIFFNESS,
                    j: m::ACTUATOR_INERTIA,
                    b: m::ACTUATOR_DAMPING,
                    limits: m::LIMITS,
                }
            }

            #[test]
            fn partials_equal_num_dual_derivatives() {
                check_partials(&module());
            }

            #[test]
            fn fast_path_equals_contract_formulas() {
                check_fast_path(&module());
            }

            #[test]
            fn alpha1_is_eq_9() {
                check_alpha1(&module());
            }

            #[test]
            fn dalpha2_dx1_is_minus_k1_identity() {
                let md = module();
                for (x, g) in points(&md, 7) {
                    let d = m::dalpha2_dx1(&x, &g);
                    for i in 0..m::N {
                        for j in 0..m::N {
                            assert_eq!(d[i][j], if i == j { -g.k1 } else { 0.0 });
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
    let mut rng = Rng(42);
    for _ in 0..POINTS {
        let q: [f64; 2] = rng.vec(-3.0, 3.0);
        let dq: [f64; 2] = rng.vec(-2.0, 2.0);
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
