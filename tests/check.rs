//! `fj check`'s gain analysis (fjsim/src/check/): the sampled bounds against
//! hand computations, the paper's conditions, the linearisation's verdicts
//! and the command line.

use std::path::{Path, PathBuf};

use fjctrl::Sample;
use fjgen::generate::Pipeline;
use fjgen::sym::Tape;
use fjsim::Gains;
use fjsim::check::{self, CheckOptions, Report, Verdict};
use fjsim::interpreted;
use nalgebra::DMatrix;
use num_dual::Dual64;

mod support;
use support::fj;

fn model_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.toml"))
}

fn pipeline(name: &str) -> Pipeline {
    Pipeline::from_file(&model_path(name)).expect("model loads")
}

/// Modest sample counts: the test suite runs in debug on a shared machine.
fn options() -> CheckOptions {
    CheckOptions {
        samples: 300,
        seed: 7,
        times: 5,
        refine: 2,
        rate_hz: None,
        delay_margin: false,
    }
}

fn report(name: &str, gains: Option<Gains>) -> Report {
    let p = pipeline(name);
    let g = gains.unwrap_or_else(|| check::model_gains(&p));
    check::check(&p, &g, &options()).expect("check runs")
}

/// The two-link case's gains (paper, section 4.2) with the given kd on an
/// n-joint arm: planar3's before `fj tune` was kd = 5, the Panda's kd = 15;
/// the figures below are pinned for these sets.
fn paper_gains(n: usize, kd: f64) -> Gains {
    Gains::from_array([9.0, kd, 120.0, 360.0, 180.0, 120.0].map(|g| vec![g; n]))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn one_link_bounds_and_start_by_hand() {
    let r = report("one_link", None);
    let b = &r.bounds;
    // D = 10 constant, C = 0 (derived from a constant D), no [limits].
    assert!((b.d_max.value - 10.0).abs() < 1e-12, "{}", b.d_max.value);
    assert!(
        (b.d_min_inv.value - 0.1).abs() < 1e-12,
        "{}",
        b.d_min_inv.value
    );
    assert!(b.c_max.value.abs() < 1e-12, "{}", b.c_max.value);
    assert!(!b.limits_from_model);
    assert_eq!(b.lower, vec![-std::f64::consts::PI]);
    assert!((b.p_max - std::f64::consts::PI).abs() < 1e-15);
    // q1d = sin t over [0, 10]: every derivative peaks at 1 (grid accuracy:
    // spacing 5e-4 s, error ≤ (2.5e-4)²/2).
    for (i, d) in b.d.iter().enumerate() {
        assert!(*d <= 1.0 + 1e-15 && *d > 1.0 - 1e-7, "d{i} = {d}");
    }
    // β1 by hand: ∂α1/∂q1 = 1 + (D(λ1² − λ1 l1) − kd l1 + Mgl cos q1)/K
    // = −49 + 0.05 cos q1, so β1 = 49.05 (at q1 = ±π).
    assert!(b.beta1.value <= 49.05 + 1e-9, "{}", b.beta1.value);
    assert!(b.beta1.value > 49.05 - 1e-6, "{}", b.beta1.value);
    // μ1 by hand: with A1(q) = −49 + 0.05 cos q, (l1 − λ1) = 40 and
    // (D λ1 + kd) l1 / K = 60,
    // ∂α2/∂q1 = −l1 + k1 A1 + (l1 − λ1)(A1 + 60) − 0.05 sin q · q̂̇1,
    // q̂̇1 = r̂1 + cos t − 10 (q − sin t), |r̂1| ≤ V_M = 10, t ∈ [0, 10]
    // (cos t + 10 sin t spans ±√101 there): extreme at the ends of q̂̇1's range.
    let mut mu1 = 0.0f64;
    let m = 200_000;
    for k in 0..=m {
        let q = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / m as f64;
        let a1 = -49.0 + 0.05 * q.cos();
        let c = -50.0 + 40.0 * a1 + 40.0 * (a1 + 60.0);
        for x in [10.0 + 101f64.sqrt(), -10.0 - 101f64.sqrt()] {
            mu1 = mu1.max((c - 0.05 * q.sin() * (x - 10.0 * q)).abs());
        }
    }
    eprintln!("one_link: mu1 {} (by hand {mu1})", b.mu1.value);
    assert!(b.mu1.value <= mu1 * (1.0 + 1e-9), "{} > {mu1}", b.mu1.value);
    assert!(close(b.mu1.value, mu1, 1e-6), "{} vs {mu1}", b.mu1.value);
    // (16), (30): e1(0) = 0.5, r1(0) = 0 − 1 + 10·0.5 = 4, V_M = 1 + 4 + 10·0.5.
    let c = r
        .certificate
        .as_ref()
        .expect("scalar gains are certified or not");
    assert!((c.e1_0 - 0.5).abs() < 1e-15);
    assert!((c.r1_0 - 4.0).abs() < 1e-14);
    assert!((c.v_m - 10.0).abs() < 1e-7, "{}", c.v_m);
    assert!(c.start_in_region);
    // σ = 1 − ½ C_M V_M = 1; kd ≥ 1 + λ1 D_M = 101 at η = 0 (C_M = 0).
    assert!((c.sigma - 1.0).abs() < 1e-12);
    let kd = &c.conditions[1];
    assert_eq!(kd.gain, "kd");
    assert!((kd.required - 101.0).abs() < 1e-9, "{}", kd.required);
    assert!((kd.slope - 10.0).abs() < 1e-12);
    assert!((kd.eta_max() - (20.0 - 101.0) / 10.0).abs() < 1e-9);
    // Not certified: kd, l1 and k2 fail.
    assert_eq!(c.eta, None);
    let failing: Vec<&str> = c.failing().iter().map(|k| k.gain).collect();
    assert_eq!(failing, ["kd", "l1", "k2"]);
    // The simple comparison: l1 = 50 ≥ kd·D_m = 2.
    assert!((c.kd_dm - 2.0).abs() < 1e-12);
}

/// D of the paper's two-link arm (section 4.2), depends on q12 only.
fn two_link_d(q12: f64) -> [[f64; 2]; 2] {
    let (p1, p2, p3) = (3.31, 0.116, 0.16);
    let c2 = q12.cos();
    [[p1 + 2.0 * p3 * c2, p2 + p3 * c2], [p2 + p3 * c2, p2]]
}

fn sym2_eigs(d: [[f64; 2]; 2]) -> (f64, f64) {
    let m = 0.5 * (d[0][0] + d[1][1]);
    let r = (0.25 * (d[0][0] - d[1][1]).powi(2) + d[0][1] * d[0][1]).sqrt();
    (m - r, m + r)
}

/// ‖A‖₂ of an n×n matrix.
fn norm2(a: &DMatrix<f64>) -> f64 {
    a.clone().singular_values().max()
}

#[test]
fn two_link_bounds_against_a_dense_grid_and_hand_points() {
    let p = pipeline("two_link");
    let gains = check::model_gains(&p);
    let r = check::check(&p, &gains, &options()).expect("check runs");
    let b = &r.bounds;
    assert!(b.limits_from_model);
    let (mut d_max, mut dm_inv) = (0.0f64, 0.0f64);
    let m = 200_000;
    for k in 0..=m {
        let q12 = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / m as f64;
        let (lo, hi) = sym2_eigs(two_link_d(q12));
        d_max = d_max.max(hi);
        dm_inv = dm_inv.max(1.0 / lo);
    }
    eprintln!(
        "two_link: D_M {} (grid {d_max}), D_m {} (grid {dm_inv})",
        b.d_max.value, b.d_min_inv.value
    );
    // Sampled maxima are lower estimates: never above the grid's (which is
    // exact to ~1e-10 here), and refinement brings them close.
    assert!(b.d_max.value <= d_max * (1.0 + 1e-12));
    assert!(b.d_min_inv.value <= dm_inv * (1.0 + 1e-12));
    assert!(close(b.d_max.value, d_max, 1e-6));
    assert!(close(b.d_min_inv.value, dm_inv, 1e-6));
    // The growth indicator and refinement fields are consistent.
    assert!(b.d_max.half <= b.d_max.sampled && b.d_max.sampled <= b.d_max.value);

    // β1 ≥ ‖∂α1/∂q1‖ at hand points of the domain (q1 in the box, t in
    // the scenario, ‖r̂1‖ ≤ V_M); the Jacobian by num-dual Dual64 on α1's
    // own tape (independent of check's graph jvp, which must agree).
    let v_m = r.certificate.as_ref().unwrap().v_m;
    let tape = Tape::new(&p.graph, &p.law.alpha1);
    let model = interpreted::from_pipeline(&p);
    let x = &p.law.inputs;
    let slot = |id| p.graph.symbol_of(id).unwrap() as usize;
    let points: [([f64; 2], f64, [f64; 2]); 4] = [
        ([0.0, 0.0], 0.0, [0.0, 0.0]),
        ([0.5, -1.0], 1.3, [0.5 * v_m, 0.0]),
        ([-3.0, 3.1], 4.0, [0.0, -v_m]),
        ([2.0, 0.0], 7.7, [0.6 * v_m, 0.8 * v_m]),
    ];
    for (q, t, rh) in points {
        let refs: Vec<_> = model
            .scenario
            .reference
            .iter()
            .map(|j| j.sample(t))
            .collect();
        let mut a = DMatrix::zeros(2, 2);
        for j in 0..2 {
            let mut v = vec![Dual64::from(0.0); p.graph.symbol_count()];
            for i in 0..2 {
                let e1 = q[i] - refs[i].q1d;
                v[slot(x.q1[i])] = Dual64::new(q[i], if i == j { 1.0 } else { 0.0 });
                v[slot(x.x1[i])] = Dual64::from(q[i]);
                v[slot(x.p1[i])] = Dual64::from(rh[i] - gains.l1[i] * e1);
                v[slot(x.q1d[i])] = Dual64::from(refs[i].q1d);
                v[slot(x.q1d_dot[i])] = Dual64::from(refs[i].q1d_dot);
                v[slot(x.q1d_ddot[i])] = Dual64::from(refs[i].q1d_ddot);
                v[slot(x.q1d_d3[i])] = Dual64::from(refs[i].q1d_d3);
                v[slot(x.q1d_d4[i])] = Dual64::from(refs[i].q1d_d4);
            }
            let gv = gains.clone().to_array();
            for (syms, values) in p.law.gains.clone().to_array().iter().zip(gv) {
                for (s, g) in syms.iter().zip(values) {
                    v[slot(*s)] = Dual64::from(g);
                }
            }
            let out = tape.eval(&v);
            for i in 0..2 {
                a[(i, j)] = out[i].eps;
            }
        }
        let (mine, _) = check::alpha_jacobians(&p, &gains, &q, t, &rh).unwrap();
        assert!(
            (&mine - &a).norm() <= 1e-10 * a.norm(),
            "graph jvp {mine} vs Dual64 {a}"
        );
        let na = norm2(&a);
        eprintln!(
            "two_link: ||d alpha1/d q1|| at {q:?}, t {t}: {na} (beta1 {})",
            b.beta1.value
        );
        assert!(b.beta1.value >= na, "beta1 {} < {na}", b.beta1.value);
    }
}

#[test]
fn certificates_as_measured() {
    // two_link (paper gains): C_M ≈ 0.263, V_M = √2 + 2·4.5/√2·… = 14.14,
    // so σ = 1 − ½ C_M V_M ≈ −0.86: no λ1 can satisfy its condition, and
    // kd, l1 (needs ~1e6), k2 (μ1 ≈ 2e5) fail too; k1 and l2 hold.
    let r = report("two_link", None);
    let c = r
        .certificate
        .as_ref()
        .expect("scalar gains are certified or not");
    eprintln!("{r}");
    assert!((c.v_m - 10.0 * 2f64.sqrt()).abs() < 1e-6, "{}", c.v_m);
    assert!(c.sigma < -0.8 && c.sigma > -0.9, "{}", c.sigma);
    assert_eq!(c.eta, None);
    let failing: Vec<&str> = c.failing().iter().map(|k| k.gain).collect();
    assert_eq!(failing, ["lambda1", "kd", "l1", "k2"]);
    assert!(
        c.conditions[2].required > 5e5,
        "{}",
        c.conditions[2].required
    );
    assert!(r.bounds.mu1.value > 1e5, "{}", r.bounds.mu1.value);
    // The simple comparison already fails: 120 < kd·D_m ≈ 159.
    assert!(c.kd_dm > 150.0 && c.kd_dm < 160.0, "{}", c.kd_dm);

    // planar3 (kd = 5): D_m ≈ 77, so l1 = 120 < kd·D_m ≈ 383; not certified.
    let r = report("planar3", Some(paper_gains(3, 5.0)));
    let c = r
        .certificate
        .as_ref()
        .expect("scalar gains are certified or not");
    assert!(
        r.bounds.d_min_inv.value > 70.0,
        "{}",
        r.bounds.d_min_inv.value
    );
    assert!(c.kd_dm > 350.0, "{}", c.kd_dm);
    assert_eq!(c.eta, None);
    let failing: Vec<&str> = c.failing().iter().map(|k| k.gain).collect();
    for g in ["kd", "l1", "k2"] {
        assert!(failing.contains(&g), "{failing:?}");
    }
    assert!(!failing.contains(&"k1") && !failing.contains(&"l2"));
}

/// One joint, D = 0.01, g = 0, K tuned so that ∂α1/∂q1 ≈ 0: here the
/// paper's conditions can hold (computed by hand: λ1 binds, η = λ1 − ½ = 0.1;
/// l1 ≥ 963.6; μ1 ≈ λ1 − (l1 − λ1) D λ1²/K ≈ 0.5965).
const TINY: &str = r#"
name = "tiny"
joints = 1

[dynamics]
inertia = [["0.01"]]
gravity = ["0"]
stiffness = [1016.0]
actuator_inertia = [1.0]
actuator_damping = [1.0]

[gains]
lambda1 = 0.6
kd = 1.01
l1 = 1000.0
k1 = 1.0
k2 = 1.0
l2 = 2.0

[scenario]
duration = 10.0
q1 = [0.0]
x1 = [0.0]
reference = [{ kind = "sinusoid", amplitude = 0.1, omega = 1.0 }]
"#;

#[test]
fn a_synthetic_case_is_certified() {
    let p = Pipeline::from_str("tiny.toml", TINY).expect("tiny model loads");
    let g = check::model_gains(&p);
    let r = check::check(&p, &g, &options()).expect("check runs");
    eprintln!("{r}");
    let c = r
        .certificate
        .as_ref()
        .expect("scalar gains are certified or not");
    let eta = c.eta.expect("certified");
    assert!((eta - 0.1).abs() < 1e-12, "{eta}");
    assert!(c.failing().is_empty());
    // By hand (constant D = d, g = 0): ∂α1/∂q1 = A1 = 1 + (d(λ1² − λ1 l1) − kd l1)/K,
    // ∂α2/∂q1 = −l1 + k1 A1 + (l1 − λ1)(A1 + (dλ1 + kd) l1/K)
    //         = k1 A1 − λ1 + (l1 − λ1) d λ1²/K.
    let (d, l, kd, l1, k1, k) = (0.01, 0.6, 1.01, 1000.0, 1.0, 1016.0);
    let a1: f64 = 1.0 + (d * (l * l - l * l1) - kd * l1) / k;
    let mu1 = (k1 * a1 - l + (l1 - l) * d * l * l / k).abs();
    assert!(
        close(r.bounds.beta1.value, a1.abs(), 1e-9),
        "{}",
        r.bounds.beta1.value
    );
    assert!(
        close(r.bounds.mu1.value, mu1, 1e-12),
        "{} vs {mu1}",
        r.bounds.mu1.value
    );
    // Consistent with the practical answer: the slowest mode decays faster
    // than the certified rate (max Re ≈ −0.18 < −η).
    assert_eq!(r.linearisation.verdict(), Verdict::Stable);
    assert!(r.linearisation.worst().max_re < -eta);
    // The same model with kd = 1 fails kd's condition (1 < 1.006).
    let mut g2 = g.clone();
    g2.kd.fill(1.0);
    let r2 = check::check(&p, &g2, &options()).unwrap();
    let c2 = r2.certificate.as_ref().unwrap();
    assert_eq!(c2.eta, None);
    let failing: Vec<&str> = c2.failing().iter().map(|k| k.gain).collect();
    assert!(failing.contains(&"kd"), "{failing:?}");
    assert!(format!("{r2}").contains("do not certify these gains"));
}

#[test]
fn linearisation_verdicts() {
    let cases = [
        ("two_link", None, Verdict::Stable),
        ("planar3", None, Verdict::Stable),
        ("planar3", Some(15.0), Verdict::Unstable),
        ("planar3", Some(7.0), Verdict::Unstable),
    ];
    for (name, kd, want) in cases {
        let p = pipeline(name);
        let mut g = match name {
            "planar3" => paper_gains(3, 5.0),
            _ => check::model_gains(&p),
        };
        if let Some(kd) = kd {
            g.kd.fill(kd);
        }
        let model = interpreted::from_pipeline(&p);
        let l = check::linearise(&model, &g, 11).expect("linearises");
        let w = l.worst();
        eprintln!(
            "{name} kd {}: max Re {} at t {} (residual {:e}, step change {:e})",
            g.kd[0],
            w.max_re,
            w.t,
            l.max_residual(),
            l.max_step_change()
        );
        assert_eq!(l.states, 6 * p.model.n);
        assert_eq!(l.times.len(), 11);
        assert_eq!(l.verdict(), want, "{name} kd {}", g.kd[0]);
        // The operating point solves the closed loop (finite differences in t only).
        assert!(l.max_residual() < 1e-6, "{}", l.max_residual());
        assert!(l.max_step_change() < 1e-5, "{}", l.max_step_change());
        // Measured (21 times): two_link −4.73 (t = 9.5), planar3 −1.28,
        // planar3 kd = 15 +87.7 at t = 18 (an oscillation near 347 rad/s),
        // positive at every time; kd = 7 +5.3, positive only in windows
        // (at t = 0, 4, 6, 10, 12, 16, 18 of these 11 times): the simulation
        // then shows bursts of the error in those windows (1e-13 → 1e-7 rad
        // over 16…19 s) that the negative windows damp again.
        match (name, kd) {
            ("two_link", None) => assert!(w.max_re < -4.5 && w.max_re > -5.0, "{}", w.max_re),
            ("planar3", None) => assert!(w.max_re < -1.2 && w.max_re > -1.6, "{}", w.max_re),
            ("planar3", Some(15.0)) => {
                assert!(w.max_re > 50.0, "{}", w.max_re);
                assert!(w.im_at_max > 300.0, "{}", w.im_at_max);
                assert_eq!(l.unstable_times(), 11);
            }
            _ => {
                assert!(w.max_re > 4.0 && w.max_re < 7.0, "{}", w.max_re);
                assert_eq!(l.unstable_times(), 7);
            }
        }
    }
}

#[test]
fn bad_requests_are_errors_not_panics() {
    let p = pipeline("one_link");
    let g = check::model_gains(&p);
    let few = CheckOptions {
        samples: 2,
        ..options()
    };
    assert!(
        check::check(&p, &g, &few)
            .unwrap_err()
            .to_string()
            .contains("at least 4")
    );
    let mut bad = g.clone();
    bad.kd[0] = f64::NAN;
    assert!(check::check(&p, &bad, &options()).is_err());
    let mut short = g.clone();
    short.k2.pop();
    let e = check::check(&p, &short, &options())
        .unwrap_err()
        .to_string();
    assert_eq!(e, "gain k2 has 0 values; the arm has 1 joints");
    assert!(check::alpha_jacobians(&p, &g, &[0.0, 0.0], 0.0, &[0.0]).is_err());
    let model = interpreted::from_pipeline(&p);
    assert!(check::linearise(&model, &g, 0).is_err());
    let no_times = CheckOptions {
        times: 0,
        ..options()
    };
    assert!(check::check(&p, &g, &no_times).is_err());
}

#[test]
fn cli_check_prints_the_verdicts() {
    // planar3 with the two-link case's gains and kd = 5 (its gains before
    // `fj tune`: one value for every joint, so the paper's conditions apply).
    let paper = [
        "--gain",
        "lambda1=9",
        "--gain",
        "l1=120",
        "--gain",
        "k1=360",
        "--gain",
        "k2=180",
        "--gain",
        "l2=120",
    ];
    let args = |kd: &'static str| {
        let mut a = vec!["check", "planar3", "--samples", "100", "--times", "3"];
        a.extend(paper);
        a.extend(["--gain", kd]);
        a
    };
    let (ok, out, err) = fj(&args("kd=5"));
    assert!(ok, "{err}");
    let first = out.lines().next().unwrap_or("");
    assert!(
        first.starts_with("planar3: 3 joints, all checks passed"),
        "{out}"
    );
    for needle in [
        "LOWER estimates",
        "D_m",
        "beta1",
        "mu1",
        "V_M = d1 + ||r1(0)|| + lambda1 ||e1(0)||",
        "the paper's sufficient conditions do not certify these gains",
        "18 states",
        "verdict: locally stable at all sampled times",
    ] {
        assert!(out.contains(needle), "missing `{needle}` in\n{out}");
    }
    let (ok, out, err) = fj(&args("kd=15"));
    assert!(ok, "{err}");
    assert!(out.contains("kd = 15"), "{out}");
    assert!(
        out.contains("verdict: locally unstable along the reference (max Re lambda = "),
        "{out}"
    );
    assert!(out.contains("these gains cannot work"), "{out}");
    let (ok, _, err) = fj(&["check", "planar3", "--gain", "kd=-1"]);
    assert!(!ok);
    assert!(err.contains("finite and positive"), "{err}");
}

/// The sampled-data linearisation (one period of `Controller::step`'s loop)
/// against the simulator's lowest stable rates: two_link measured stable at
/// 331 Hz and diverging at 327 Hz (tests/sim.rs), and here stable at 331
/// (spectral radius 0.9960) and unstable at 320 (1.138); at 1 kHz its
/// radius 0.99524 is e^(−4.77 · 1 ms), the continuous loop's slowest
/// mode. The Panda with the two-link case's gains, which does not track at
/// 1 kHz in simulation (4.2 rad) and does at 1.25 kHz: radius 1.0064 at
/// 1 kHz, 0.9987 at 1.25 kHz; with its shipped (tuned) gains stable at 1 kHz.
#[test]
fn sampled_data_verdicts_match_the_simulated_rates() {
    let two = interpreted::from_pipeline(&pipeline("two_link"));
    let g = two.gains.clone();
    let at = |m: &fjsim::SimModel, g: &Gains, r: f64| {
        check::linearise_sampled(m, g, r, 3).expect("linearises")
    };
    let fast = at(&two, &g, 1000.0);
    assert_eq!(fast.verdict(), Verdict::Stable);
    let cont = check::linearise(&two, &g, 3).unwrap();
    for (d, c) in fast.times.iter().zip(&cont.times) {
        let predicted = (c.max_re * 1e-3).exp();
        assert!(
            (d.radius - predicted).abs() < 1e-4,
            "{} vs {predicted}",
            d.radius
        );
    }
    assert_eq!(at(&two, &g, 331.0).verdict(), Verdict::Stable);
    let slow = at(&two, &g, 320.0);
    assert_eq!(slow.verdict(), Verdict::Unstable);
    assert!(slow.worst().radius > 1.05, "{}", slow.worst().radius);

    // The Panda: the two-link case's gains need more than 1 kHz; its
    // shipped (tuned) gains do not.
    let panda = interpreted::from_pipeline(&pipeline("panda"));
    let g = paper_gains(7, 15.0);
    let one = check::linearise_sampled(&panda, &g, 1000.0, 1).unwrap();
    assert_eq!(one.verdict(), Verdict::Unstable, "{:?}", one.times);
    let ok = check::linearise_sampled(&panda, &g, 1250.0, 1).unwrap();
    assert_eq!(ok.verdict(), Verdict::Stable, "{:?}", ok.times);
    let tuned = check::linearise_sampled(&panda, &panda.gains, 1000.0, 1).unwrap();
    assert_eq!(tuned.verdict(), Verdict::Stable, "{:?}", tuned.times);
    assert!(check::linearise_sampled(&panda, &g, f64::NAN, 1).is_err());
}

/// When gains fail, `fj check` says which way to move each: on planar3
/// with the two-link case's gains (kd = 15) at 1 kHz (radius 1.11) every
/// suggested move, taken alone with a factor 2, lowers the sampled radius,
/// raising k1 among them, and it points at `fj tune`; the shipped (tuned)
/// gains are stable and get no advice.
#[test]
fn failing_gains_get_a_way_forward() {
    let p = pipeline("planar3");
    let options = CheckOptions {
        rate_hz: Some(1000.0),
        ..options()
    };
    let radius = |g: &Gains| {
        check::check(&p, g, &options)
            .unwrap()
            .sampled
            .unwrap()
            .worst()
            .radius
    };
    let shipped = check::check(&p, &check::model_gains(&p), &options).unwrap();
    assert!(shipped.sensitivities.is_none());
    let g = Gains::from_array([9.0, 15.0, 120.0, 360.0, 180.0, 120.0].map(|v| vec![v; 3]));
    let r = check::check(&p, &g, &options).unwrap();
    let base = r.sampled.as_ref().unwrap().worst().radius;
    assert!(base > 1.05, "{base}");
    let sens = r.sensitivities.as_ref().expect("advice for failing gains");
    let ranked = sens.ranked(true);
    assert!(
        ranked.contains(&("k1", true, sens.gains[3].radius.unwrap())),
        "{ranked:?}"
    );
    for (gain, raise, _) in &ranked {
        let mut moved = g.clone();
        for v in moved.get_mut(gain).unwrap() {
            *v *= if *raise { 2.0 } else { 0.5 };
        }
        let after = radius(&moved);
        eprintln!(
            "planar3 kd=15 at 1 kHz: {} {gain}: radius {base:.6} -> {after:.6}",
            if *raise { "raise" } else { "lower" }
        );
        assert!(after < base, "{gain}: {after} >= {base}");
    }
    let text = r.to_string();
    assert!(text.contains("way forward (for the sampled loop"), "{text}");
    assert!(text.contains("raise k1 (e.g. --gain k1=720)"), "{text}");
    assert!(text.contains("`fj tune planar3 --rate 1000`"), "{text}");
}
