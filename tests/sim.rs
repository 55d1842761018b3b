//! The simulator on the paper's two cases: convergence in continuous time,
//! integrator agreement, sampled-data stability, the CSV format, and the
//! error paths.
//!
//! Every bound asserted is a measurement (stated next to it, this machine,
//! test profile) with a margin of about ×10 unless said otherwise.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

use fjctrl::reference::JointReference;
use fjsim::Gains;
use fjsim::compiled::model;
use fjsim::{
    Inputs, Integrator, Law, Mode, ObserverKind, Output, Plant, Scenario, SimConfig, SimError,
    SimModel, Summary, Trajectory, lowest_stable_rate, simulate, stable_at,
};

fn paper(name: &str) -> SimModel {
    model(name).unwrap_or_else(|| panic!("no model {name}"))
}

fn run(m: &SimModel, f: impl FnOnce(&mut SimConfig)) -> Trajectory {
    let mut cfg = SimConfig::new(m);
    f(&mut cfg);
    let t0 = Instant::now();
    let tr = simulate(m, &mut cfg).unwrap_or_else(|e| panic!("{}: {e}", m.name));
    eprintln!(
        "{} {:?} {:?} {:?}: {:?} in {:.2?}",
        m.name,
        cfg.mode,
        cfg.integrator,
        cfg.observer,
        tr.stats,
        t0.elapsed()
    );
    tr
}

fn max_q1_diff(a: &Trajectory, b: &Trajectory) -> f64 {
    assert_eq!(a.t, b.t);
    a.q1.iter()
        .zip(&b.q1)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// max |e1| over samples with a ≤ t ≤ b.
fn envelope(tr: &Trajectory, a: f64, b: f64) -> f64 {
    tr.t.iter()
        .zip(&tr.e1)
        .filter(|(t, _)| **t >= a && **t <= b)
        .map(|(_, e)| norm(e))
        .fold(0.0, f64::max)
}

#[test]
fn paper_cases_converge_in_continuous_time() {
    // Measured with the default integrator (DP5, rtol 1e-8, atol 1e-10):
    //   one_link: max|e1| over [0,1] s 0.5, over [9,10] s 4.3e-14;
    //             second-half max 1.8e-11, rate 4.88 /s (fit over 0…4.25 s),
    //             final |r̃1| 1.3e-11, |x̃2| 1.0e-9; max|u| 961.
    //   two_link: max|e1| over [0,1] s 0.71, over [9,10] s 1.4e-14;
    //             second-half max 3.5e-11, rate 4.80 /s (fit over 0…4.25 s),
    //             final |r̃1| 2.2e-12, |x̃2| 1.1e-8; max|u| 5.3e5 (at the
    //             start, where the observers begin with the contract's
    //             at-rest guess against a true velocity of 1 rad/s).
    let cases = [
        ("one_link", 2e-10, 1e-10, 1e-8),
        ("two_link", 4e-10, 2e-11, 1e-7),
    ];
    for (name, half_bound, r1_bound, x2_bound) in cases {
        let m = paper(name);
        let tr = run(&m, |_| {});
        let s = Summary::of(&tr);
        eprintln!("{name}:\n{}", s.table());
        assert_eq!(tr.len(), 1001);
        let (first, last) = (envelope(&tr, 0.0, 1.0), envelope(&tr, 9.0, 10.0));
        eprintln!("{name}: envelope first second {first:e}, last second {last:e}");
        assert!(last < 1e-12 * first, "{name}: {last} vs {first}");
        assert!(
            s.max_e1_second_half < half_bound,
            "{name}: {}",
            s.max_e1_second_half
        );
        let rate = s.rate.expect("a fitted rate");
        assert!(rate > 4.0 && rate < 6.0, "{name}: rate {rate}");
        assert!(s.final_r1_tilde < r1_bound, "{name}: {}", s.final_r1_tilde);
        assert!(s.final_x2_tilde < x2_bound, "{name}: {}", s.final_x2_tilde);
        assert!(!tr.interpreted);
    }
}

#[test]
fn chain_models_converge_with_their_gains() {
    // Measured with the default integrator and the shipped (`fj tune`)
    // gains: panda (10 s) second-half max |e1| 3.8e-13 rad (too fast for a
    // fitted rate: fewer than 3 decaying 0.25 s windows), max |u| 175 N·m
    // (Franka's limits); planar3 (20 s) 2.3e-14 rad, rate 10.8 /s, max |u|
    // 1.8e4 N·m (no limits in its file).
    for (name, half_bound, rate_range) in [
        ("panda", 1e-11, None),
        ("planar3", 1e-12, Some((8.0, 14.0))),
    ] {
        let m = paper(name);
        let tr = run(&m, |_| {});
        let s = Summary::of(&tr);
        eprintln!("{name}:\n{}", s.table());
        assert!(
            s.max_e1_second_half < half_bound,
            "{name}: {}",
            s.max_e1_second_half
        );
        if let Some((lo, hi)) = rate_range {
            let rate = s.rate.expect("a fitted rate");
            assert!(rate > lo && rate < hi, "{name}: rate {rate}");
        }
    }
}

/// planar3 with the two-link case's gains (kd = 15) does not converge
/// (measured: a bounded error of ~1 rad in the second half); its shipped
/// (`fj tune`) gains do (`chain_models_converge_with_their_gains`).
#[test]
fn planar3_needs_other_gains_than_the_two_link_case() {
    let m = paper("planar3");
    let tr = run(&m, |c| {
        c.gains =
            fjsim::Gains::from_array([9.0, 15.0, 120.0, 360.0, 180.0, 120.0].map(|g| vec![g; 3]));
        c.duration = 10.0;
    });
    let s = Summary::of(&tr);
    assert!(s.max_e1_second_half > 0.1, "{}", s.max_e1_second_half);
}

#[test]
fn observers_start_as_the_contract_pins() {
    let m = paper("two_link");
    let tr = run(&m, |c| c.duration = 0.05);
    let g = &m.gains;
    for i in 0..2 {
        // q1(0) = x1(0) = 0.5, q1d(0) = 0, q̇1d(0) = 1.
        let e1 = 0.5;
        assert_eq!(tr.p1[0][i], (g.lambda1[i] * e1 - 1.0) - g.l1[i] * e1);
        assert_eq!(tr.p2[0][i], -g.l2[i] * 0.5);
        // The observers assume rest; the arm moves at 1 rad/s: r̃1(0) = x̃2(0) = 1.
        assert!((tr.r1_tilde[0][i] - 1.0).abs() < 1e-12);
        assert!((tr.x2_tilde[0][i] - 1.0).abs() < 1e-12);
    }
}

#[test]
fn integrators_agree() {
    // Measured max |Δq1| over the 1001 samples:
    //   one_link: default vs 10× tighter 5.7e-13, default vs RK4(1e-4) 6.3e-13
    //   two_link: default vs 10× tighter 1.7e-11, default vs RK4(1e-4) 1.2e-10
    // Steps (accepted/rejected/evaluations): one_link default 6245/14/37556,
    // tighter 9442/10/56714; two_link default 48588/18/291638, tighter
    // 76204/26/457382; RK4 100000 steps, 400000 evaluations.
    for (name, dp_bound, rk_bound) in [("one_link", 1e-11, 1e-11), ("two_link", 2e-10, 1e-9)] {
        let m = paper(name);
        let def = run(&m, |_| {});
        let tight = run(&m, |c| {
            c.integrator = Integrator::DormandPrince {
                rtol: 1e-9,
                atol: 1e-11,
            }
        });
        let rk4 = run(&m, |c| c.integrator = Integrator::Rk4 { dt: 1e-4 });
        let d1 = max_q1_diff(&def, &tight);
        let d2 = max_q1_diff(&def, &rk4);
        eprintln!("{name}: default vs tighter {d1:e}, default vs RK4 {d2:e}");
        // The requirement on the default tolerances is 1e-6.
        assert!(d1 < 1e-6 && d1 < dp_bound, "{name}: {d1}");
        assert!(d2 < 1e-6 && d2 < rk_bound, "{name}: {d2}");
        assert!(def.stats.integrator.accepted < tight.stats.integrator.accepted);
        assert_eq!(rk4.stats.integrator.accepted, 100_000);
        assert_eq!(rk4.stats.integrator.evaluations, 400_000);
    }
}

#[test]
fn sampled_two_link_at_1khz_converges() {
    // Measured at 1 kHz (DP5 default): second-half max|e1| 2.5e-7, rms
    // 1.6e-7, final |r̃1| 3.1e-8, |x̃2| 2.6e-4, rate 4.79 /s; 10001 samples,
    // 10005 accepted steps, 70031 evaluations. RK4 (dt 1e-4) agrees to 2.6e-10
    // in q1.
    let m = paper("two_link");
    let sampled = |c: &mut SimConfig| c.mode = Mode::Sampled { rate_hz: 1000.0 };
    let tr = run(&m, sampled);
    let s = Summary::of(&tr);
    eprintln!("two_link at 1 kHz:\n{}", s.table());
    assert_eq!(tr.stats.samples, 10_001);
    assert!(s.max_e1_second_half < 2.5e-6, "{}", s.max_e1_second_half);
    assert!(s.final_r1_tilde < 3e-7, "{}", s.final_r1_tilde);
    assert!(s.rate.unwrap() > 4.0);
    let rk = run(&m, |c| {
        sampled(c);
        c.integrator = Integrator::Rk4 { dt: 1e-4 };
    });
    let d = max_q1_diff(&tr, &rk);
    eprintln!("two_link at 1 kHz: DP5 vs RK4 {d:e}");
    assert!(d < 3e-9, "{d}");
}

#[test]
fn lowest_stable_rate_of_two_link() {
    // Measured: 330.8 Hz (bisection on log rate to 1 %, 0.4 s); at 327 Hz
    // the run diverges at t ≈ 1.1 s. Just above the limit the loop is as
    // good as at 1 kHz: at 331 Hz second-half max|e1| 7.6e-7, final |r̃1|
    // 8.9e-8, |x̃2| 2.6e-4 (at 1 kHz: 2.5e-7, 3.1e-8, 2.6e-4).
    let m = paper("two_link");
    let t0 = Instant::now();
    let r = lowest_stable_rate(&m);
    eprintln!(
        "two_link: lowest stable rate {r:.1} Hz ({:.2?})",
        t0.elapsed()
    );
    assert!(r < 1000.0, "{r}");
    assert!(r > 250.0 && r < 420.0, "{r}");
    // Below the limit the loop is unstable all the way down (the bisection
    // assumes monotonicity): spot checks.
    for rate in [20.0, 100.0, 200.0, 0.97 * r] {
        let t0 = Instant::now();
        assert!(
            !stable_at(&m, rate, 0.05, Integrator::default()),
            "{rate} Hz"
        );
        eprintln!("{rate:.1} Hz: unstable ({:.2?})", t0.elapsed());
    }
    assert!(stable_at(&m, 1.2 * r, 0.05, Integrator::default()));
}

/// The sampled loop is exactly `fjctrl::Controller` (reset, then step)
/// on the plant.
#[test]
fn sampled_mode_is_the_runtime_controller() {
    use fjctrl::Controller;
    use fjctrl::models::two_link as arm;
    let m = paper("two_link");
    let tr = run(&m, |c| {
        c.duration = 0.002;
        c.output_step = 1e-3;
        c.mode = Mode::Sampled { rate_hz: 1000.0 };
    });
    let reference = arm::SCENARIO.reference;
    let mut ctrl = Controller::<arm::Model, 2>::with_default_gains();
    let q1: [f64; 2] = tr.q1[0].clone().try_into().unwrap();
    let x1: [f64; 2] = tr.x1[0].clone().try_into().unwrap();
    ctrl.reset(&q1, &x1, &reference.sample(0.0)).unwrap();
    assert_eq!(ctrl.p1.to_vec(), tr.p1[0]);
    assert_eq!(ctrl.p2.to_vec(), tr.p2[0]);
    for k in 0..2 {
        let q1: [f64; 2] = tr.q1[k].clone().try_into().unwrap();
        let x1: [f64; 2] = tr.x1[k].clone().try_into().unwrap();
        assert_eq!(ctrl.p1.to_vec(), tr.p1[k]);
        assert_eq!(ctrl.p2.to_vec(), tr.p2[k]);
        let u = ctrl
            .step(1e-3, &q1, &x1, &reference.sample(tr.t[k]))
            .unwrap();
        assert_eq!(u.to_vec(), tr.u[k], "sample {k}");
    }
}

#[test]
fn nonlinear_observer_comparison_runs() {
    // Fig. 4 (one_link, kd = 10). Measured: linear second-half max|e1|
    // 5.4e-6, rate 2.30 /s; nonlinear 4.9e-6, rate 2.31 /s; both final
    // |r̃1| ~3e-11. (The paper says the linear observer's steady-state error
    // is much smaller; here they are within 10 % and both still decaying at
    // 10 s.)
    let m = paper("one_link");
    let mut trs = vec![];
    for obs in [ObserverKind::Linear, ObserverKind::Nonlinear] {
        let tr = run(&m, |c| {
            c.gains.kd.fill(10.0);
            c.observer = obs;
        });
        let s = Summary::of(&tr);
        eprintln!("{obs:?}:\n{}", s.table());
        assert!(
            s.max_e1_second_half < 5e-5,
            "{obs:?}: {}",
            s.max_e1_second_half
        );
        assert!(s.rate.unwrap() > 1.5);
        trs.push(tr);
    }
    let dp1 = trs[0]
        .p1
        .iter()
        .zip(&trs[1].p1)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0, f64::max);
    eprintln!("max |Δp1| linear vs nonlinear: {dp1:e}");
    assert!(dp1 > 1e-3, "the extra observer term acts: {dp1}");
    // Two links (C ≠ 0): with the term's sign as the paper prints it (and
    // the contract pins it) the run diverges, at t ≈ 0.12 s continuous and
    // 0.126 s sampled at 1 kHz. (Measured aside: with the opposite sign,
    // which cancels the +kd D⁻¹ r̃1 term of eq 14, it converges like the
    // linear observer.) Not asserted: reported only.
    let m = paper("two_link");
    let mut cfg = SimConfig::new(&m);
    cfg.observer = ObserverKind::Nonlinear;
    match simulate(&m, &mut cfg) {
        Ok(tr) => eprintln!("two_link nonlinear:\n{}", Summary::of(&tr).table()),
        Err(e) => eprintln!("two_link nonlinear: {e}"),
    }
}

#[test]
fn csv_header_and_shape() {
    let m = paper("two_link");
    let tr = run(&m, |c| c.duration = 1.0);
    let mut buf = vec![];
    tr.write_csv(&mut buf).unwrap();
    let s = String::from_utf8(buf).unwrap();
    let lines: Vec<&str> = s.lines().collect();
    assert_eq!(
        lines[0],
        "t,q1_0,q1_1,dq1_0,dq1_1,x1_0,x1_1,x2_0,x2_1,q1d_0,q1d_1,u_0,u_1,p1_0,p1_1,p2_0,p2_1,\
         q1d_dot_0,q1d_dot_1,r1_tilde_0,r1_tilde_1,x2_tilde_0,x2_tilde_1,e1_0,e1_1"
    );
    // rows = duration / output_step + 1
    assert_eq!(lines.len(), 1 + 101);
    for l in &lines[1..] {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 25);
    }
    // Full precision: the numbers read back exactly.
    let row: Vec<f64> = lines[51].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(row[0], tr.t[50]);
    assert_eq!(row[1], tr.q1[50][0]);
    assert_eq!(row[12], tr.u[50][1]);
    assert_eq!(row[24], tr.e1[50][1]);
    assert_eq!(tr.t[100], 1.0);
    // One link: 1 + 12 columns.
    let tr = run(&paper("one_link"), |c| {
        c.duration = 0.5;
        c.output_step = 0.1;
    });
    let mut buf = vec![];
    tr.write_csv(&mut buf).unwrap();
    let s = String::from_utf8(buf).unwrap();
    assert_eq!(
        s.lines().next().unwrap(),
        "t,q1_0,dq1_0,x1_0,x2_0,q1d_0,u_0,p1_0,p2_0,q1d_dot_0,r1_tilde_0,x2_tilde_0,e1_0"
    );
    assert_eq!(s.lines().count(), 1 + 6);
}

#[test]
fn progress_is_reported() {
    let m = paper("one_link");
    let seen = Rc::new(RefCell::new(Vec::new()));
    let sink = seen.clone();
    run(&m, |c| {
        c.duration = 1.0;
        c.progress = Some(Box::new(move |f| sink.borrow_mut().push(f)));
    });
    let seen = seen.borrow();
    assert!(seen.len() > 50 && seen.len() <= 102, "{}", seen.len());
    assert!(seen.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(*seen.last().unwrap(), 1.0);
}

// ------------------------------------------------------------ error paths

/// A one-joint plant with D(q) = 1 − q (positive definite only for q < 1),
/// no gravity, J = B = 1 and stiffness K = `.0`.
struct Shrinking([f64; 1]);

impl Plant for Shrinking {
    fn n(&self) -> usize {
        1
    }
    fn inertia(&self, q: &[f64], out: &mut [f64]) {
        out[0] = 1.0 - q[0];
    }
    fn coriolis(&self, _q: &[f64], _w: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn gravity(&self, _q: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn stiffness(&self) -> &[f64] {
        &self.0
    }
    fn actuator_inertia(&self) -> &[f64] {
        &[1.0]
    }
    fn actuator_damping(&self) -> &[f64] {
        &[1.0]
    }
}

/// u = gain · x1 (positive feedback for gain > 1), observers frozen.
struct Push(f64);

impl Law for Push {
    fn n(&self) -> usize {
        1
    }
    fn control(&self, x: &Inputs, _gains: &Gains) -> Output {
        Output {
            u: vec![self.0 * x.x1[0]],
            p1_dot: vec![0.0],
            p2_dot: vec![0.0],
            v: vec![0.0],
        }
    }
    fn actuator_inertia(&self) -> &[f64] {
        &[1.0]
    }
}

fn toy(stiffness: f64, law: f64, dq1: f64) -> SimModel {
    SimModel {
        name: "toy".into(),
        plant: std::sync::Arc::new(Shrinking([stiffness])),
        law: std::sync::Arc::new(Push(law)),
        gains: Gains::from_array([1.0; 6].map(|g| vec![g])),
        scenario: Scenario {
            duration: 10.0,
            q1: vec![-10.0],
            dq1: vec![dq1],
            x1: vec![-10.0],
            x2: vec![0.0],
            reference: vec![JointReference::Constant { value: 0.0 }],
        },
        torque_limits: None,
        drive: None,
        waypoints: None,
        set_points: None,
        interpreted: false,
    }
}

#[test]
fn inertia_not_positive_definite_is_an_error() {
    // No spring, no torque on the link: q1 starts at −10 moving at
    // +20 rad/s and reaches 1, where D = 0, at t = 0.55.
    let m = toy(0.0, 0.0, 20.0);
    for mode in [Mode::Continuous, Mode::Sampled { rate_hz: 100.0 }] {
        let mut cfg = SimConfig::new(&m);
        cfg.mode = mode;
        match simulate(&m, &mut cfg) {
            Err(SimError::NotPositiveDefinite { t, q1 }) => {
                eprintln!("{mode:?}: D not positive definite at t = {t}, q1 = {q1:?}");
                assert!((t - 0.55).abs() < 0.01, "{t}");
                assert!(q1[0] >= 1.0 - 1e-6, "{q1:?}");
                let msg = SimError::NotPositiveDefinite { t, q1 }.to_string();
                assert!(msg.contains("t = ") && msg.contains("q1 = "), "{msg}");
            }
            other => panic!("{mode:?}: {other:?}"),
        }
    }
}

#[test]
fn divergence_is_reported_quickly() {
    // Positive feedback u = 1000 x1 on a plant starting at rest (D ≈ 11 as
    // q1 runs away to −∞): exponential growth.
    let m = toy(1.0, 1000.0, 0.0);
    for integrator in [Integrator::default(), Integrator::Rk4 { dt: 1e-3 }] {
        for mode in [Mode::Continuous, Mode::Sampled { rate_hz: 100.0 }] {
            let mut cfg = SimConfig::new(&m);
            cfg.integrator = integrator;
            cfg.mode = mode;
            cfg.duration = 1000.0;
            let t0 = Instant::now();
            let r = simulate(&m, &mut cfg);
            let dt = t0.elapsed();
            eprintln!(
                "{integrator:?} {mode:?}: {r:?} in {dt:.2?}",
                r = r.as_ref().err()
            );
            assert!(matches!(r, Err(SimError::Diverged { t }) if t < 100.0));
            assert!(dt.as_secs_f64() < 2.0);
        }
    }
    // The paper's two-link arm sampled far too slowly.
    let m = paper("two_link");
    let mut cfg = SimConfig::new(&m);
    cfg.mode = Mode::Sampled { rate_hz: 50.0 };
    let t0 = Instant::now();
    let r = simulate(&m, &mut cfg);
    eprintln!(
        "two_link at 50 Hz: {:?} in {:.2?}",
        r.as_ref().err(),
        t0.elapsed()
    );
    assert!(matches!(r, Err(SimError::Diverged { .. })));
}

#[test]
fn bad_configurations_are_refused() {
    let m = paper("one_link");
    let bad = |f: &dyn Fn(&mut SimConfig)| {
        let mut cfg = SimConfig::new(&m);
        f(&mut cfg);
        matches!(simulate(&m, &mut cfg), Err(SimError::BadConfig(_)))
    };
    assert!(bad(&|c| c.output_step = 0.0));
    assert!(bad(&|c| c.duration = f64::NAN));
    assert!(bad(&|c| c.mode = Mode::Sampled { rate_hz: 0.0 }));
    assert!(bad(&|c| c.integrator = Integrator::Rk4 { dt: -1.0 }));
    assert!(bad(&|c| c.integrator = Integrator::DormandPrince {
        rtol: 0.0,
        atol: 0.0
    }));
    assert!(bad(&|c| c.gains.kd[0] = -1.0));
    // Zero duration: the single sample at t = 0.
    let mut cfg = SimConfig::new(&m);
    cfg.duration = 0.0;
    assert_eq!(simulate(&m, &mut cfg).unwrap().len(), 1);
}

#[test]
fn a_stopped_run_keeps_its_samples_and_says_what_diverged() {
    use fjsim::DIVERGENCE_LIMIT;
    use fjsim::{Passed, Quantity, simulate_to_stop};
    // two_link sampled at 300 Hz, below its ≈ 331 Hz limit. Measured: the
    // torque of joint 1 passes 1e12 at the sample t = 0.13 s.
    let m = paper("two_link");
    let mut cfg = SimConfig::new(&m);
    cfg.mode = Mode::Sampled { rate_hz: 300.0 };
    let s = simulate_to_stop(&m, &mut cfg).expect_err("300 Hz diverges");
    eprintln!("two_link at 300 Hz: {s}");
    let SimError::Diverged { t } = s.error else {
        panic!("{s}")
    };
    assert!(t > 0.1 && t < 0.2, "{t}");
    let d = s.divergence.expect("what diverged");
    assert_eq!(d.t, t);
    assert_eq!(
        (d.quantity, d.joint, d.passed),
        (Quantity::Torque, 0, Passed::Limit)
    );
    assert!(d.value.abs() > DIVERGENCE_LIMIT, "{}", d.value);
    let text = s.to_string();
    assert!(
        text.contains("diverged at t ≈ 0.130 s") && text.contains("u (torque, N·m) of joint 1"),
        "{text}"
    );
    // The samples before the stop are those of a run that ends there.
    let tr = &s.trajectory;
    let last = *tr.t.last().expect("samples recorded");
    assert!(last < t && t - last <= 0.01 + 1e-12, "{last} vs {t}");
    assert_eq!(tr.len(), (last / 0.01).round() as usize + 1);
    let mut cfg = SimConfig::new(&m);
    cfg.mode = Mode::Sampled { rate_hz: 300.0 };
    cfg.duration = last;
    let short = simulate(&m, &mut cfg).expect("runs up to the last sample");
    assert_eq!(short.t, tr.t);
    assert_eq!(short.q1, tr.q1);
    assert_eq!(short.u, tr.u);
    assert_eq!(short.p2, tr.p2);

    // Continuous time: u = 1000 x1 pushes the toy's actuator away; the
    // stop names a state of the integrated vector.
    let m = toy(1.0, 1000.0, 0.0);
    let mut cfg = SimConfig::new(&m);
    cfg.duration = 1000.0;
    let s = simulate_to_stop(&m, &mut cfg).expect_err("diverges");
    eprintln!("toy, continuous: {s}");
    let d = s.divergence.expect("what diverged");
    assert!(
        matches!(d.passed, Passed::Limit | Passed::NotFinite),
        "{d:?}"
    );
    assert_eq!(d.joint, 0);
    assert!(!s.trajectory.is_empty());
    assert!(*s.trajectory.t.last().unwrap() < d.t);
    // With outputs 500 s apart the integrated state passes the bound
    // first, inside one interval.
    let mut cfg = SimConfig::new(&m);
    cfg.duration = 1000.0;
    cfg.output_step = 500.0;
    let s = simulate_to_stop(&m, &mut cfg).expect_err("diverges");
    eprintln!("toy, outputs 500 s apart: {s}");
    let d = s.divergence.expect("what diverged");
    assert!(
        matches!(
            d.quantity,
            Quantity::LinkAngle
                | Quantity::LinkVelocity
                | Quantity::ActuatorAngle
                | Quantity::ActuatorVelocity
        ),
        "{d:?}"
    );
    assert_eq!(s.trajectory.t, [0.0]);
    // A refused configuration records nothing.
    let mut cfg = SimConfig::new(&m);
    cfg.output_step = 0.0;
    let s = simulate_to_stop(&m, &mut cfg).expect_err("refused");
    assert!(matches!(s.error, SimError::BadConfig(_)) && s.divergence.is_none());
    assert!(s.trajectory.is_empty());
}
