//! `cargo bench --bench control`: for every generated model, the cost of
//! one evaluation of the law (u, ṗ1, ṗ2) three ways, and of generating the
//! model's module:
//!
//! - `fast/<model>`: the emitted `control` (directional derivatives), as
//!   `ArmModel::control` runs it: with fused multiply–adds where the CPU
//!   has FMA;
//! - `unfused/<model>`: the same on plain `f64` (`ArmModel::control_unfused`);
//! - `dynamic/<model>`: `fast` through the run-time layer
//!   (`fjctrl::dynamic::Arm::control`: slices in, lengths checked, arrays
//!   made, outputs copied out), what the C ABI, Python and the simulator
//!   pay;
//! - `explicit/<model>`: the emitted α1, α2 and explicit Jacobians of α2
//!   combined by the contract's formulas;
//! - `numdual/<model>`: α1, α2 written by hand on the emitted D, C, g (for a
//!   chain model: on a Newton–Euler recursion written by hand), with
//!   the derivatives taken by num-dual at run time (nested duals for u);
//! - `generate/<model>`: `fjgen::generate::generate_file` (parse → law →
//!   emitted text).
//!
//! The three law paths are first checked to agree to 1e-9 relative at
//! every input point (also a test: `tests/by_hand.rs`). Each law
//! measurement cycles through 1024 seeded points, one per call. After the
//! run a table of medians and ratios is printed, read back from criterion's
//! `estimates.json` files of this run.

mod common;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use common::{check_agreement, control_by_hand, explicit, points};
use criterion::Criterion;
use fjctrl::{ArmModel, LawInputs};

const VARIANTS: [&str; 6] = [
    "fast", "unfused", "dynamic", "explicit", "numdual", "generate",
];

/// Times `f` on the points, one point per call, cycling.
fn law_bench<const N: usize>(
    c: &mut Criterion,
    group: &str,
    name: &str,
    pts: &[LawInputs<f64, N>],
    f: impl Fn(&LawInputs<f64, N>) -> fjctrl::ControlOutput<f64, N>,
) {
    let mask = pts.len() - 1;
    assert!(pts.len().is_power_of_two());
    let mut g = c.benchmark_group(group);
    g.bench_function(name, |b| {
        let mut i = 0usize;
        b.iter(|| {
            i = (i + 1) & mask;
            f(black_box(&pts[i]))
        })
    });
    g.finish();
}

/// `M::control` through `fjctrl::dynamic`, on the same points, after
/// checking that it returns `M::control`'s numbers exactly.
fn dynamic_bench<M: ArmModel<N>, const N: usize>(
    c: &mut Criterion,
    pts: &[LawInputs<f64, N>],
    gains: &fjctrl::Gains<f64, N>,
) {
    let arm = fjctrl::dynamic::arm(M::NAME).expect("every model is in fjctrl::dynamic");
    let g = gains.as_ref::<[f64]>();
    let mut out = fjcore::ControlOutput::from_array([[0.0; N]; 4]);
    for x in pts {
        arm.control(&x.as_ref(), &g, &mut out.as_mut())
            .expect("N entries everywhere");
        assert_eq!(out, M::control(x, gains), "{}: dynamic differs", M::NAME);
    }
    let mask = pts.len() - 1;
    let mut group = c.benchmark_group("dynamic");
    group.bench_function(M::NAME, |b| {
        let mut i = 0usize;
        b.iter(|| {
            i = (i + 1) & mask;
            arm.control(&black_box(&pts[i]).as_ref(), &g, &mut out.as_mut())
                .expect("N entries everywhere");
            out.u[0]
        })
    });
    group.finish();
}

/// `Controller::step` at 1 kHz on the same points (observer states set
/// from each point, so every iteration does the same work): with the ideal
/// drive (`step_ideal`) and told one period of actuation delay, predicting
/// over it (`step_delay1`, `fjctrl::drive`).
fn step_bench<M: ArmModel<N>, const N: usize>(c: &mut Criterion, pts: &[LawInputs<f64, N>]) {
    let mask = pts.len() - 1;
    for (group, delay) in [("step_ideal", 0.0), ("step_delay1", 1.0)] {
        let mut ctrl = fjctrl::Controller::<M, N>::with_default_gains();
        ctrl.torque_limits = None;
        ctrl.drive.delay = delay;
        let mut g = c.benchmark_group(group);
        g.bench_function(M::NAME, |b| {
            let mut i = 0usize;
            b.iter(|| {
                i = (i + 1) & mask;
                let x = black_box(&pts[i]);
                (ctrl.p1, ctrl.p2) = (x.p1, x.p2);
                let r = fjctrl::ReferenceSample::from_array([
                    x.q1d, x.q1d_dot, x.q1d_ddot, x.q1d_d3, x.q1d_d4,
                ]);
                ctrl.step(1e-3, &x.q1, &x.x1, &r).map_or(f64::NAN, |u| u[0])
            })
        });
        g.finish();
    }
}

fn bench_arm<M: ArmModel<N>, H: common::HandDynamics<N>, const N: usize>(
    c: &mut Criterion,
    hand: &H,
) {
    let gains = M::DEFAULT_GAINS;
    let pts = points::<N>(0xBE7C);
    let (e, h) = check_agreement::<M, H, N>(hand, &pts, &gains);
    println!(
        "{}: {} points, worst relative difference vs m::control: explicit {}, numdual {h:.1e} (limit 1e-9)",
        M::NAME,
        pts.len(),
        e.map_or("— (no explicit partials)".to_string(), |e| format!(
            "{e:.1e}"
        ))
    );
    law_bench(c, "fast", M::NAME, &pts, |x| {
        M::control(x, black_box(&gains))
    });
    law_bench(c, "unfused", M::NAME, &pts, |x| {
        M::control_unfused(x, black_box(&gains))
    });
    dynamic_bench::<M, N>(c, &pts, &gains);
    step_bench::<M, N>(c, &pts);
    if M::EXPLICIT_PARTIALS {
        law_bench(c, "explicit", M::NAME, &pts, |x| {
            explicit::<M, N>(x, black_box(&gains)).expect("the model emits its partials")
        });
    }
    law_bench(c, "numdual", M::NAME, &pts, |x| {
        control_by_hand::<M, H, N>(hand, x, black_box(&gains))
    });

    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{}.toml", M::NAME));
    let options = fjgen::generate::Options::default();
    let mut g = c.benchmark_group("generate");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    g.bench_function(M::NAME, |b| {
        b.iter(|| {
            fjgen::generate::generate_file(black_box(&file), &options)
                .expect("model generates")
                .code
                .len()
        })
    });
    g.finish();
}

/// Where criterion writes (its own rule, fixed here so the table can read it).
fn output_dir() -> PathBuf {
    if let Some(h) = std::env::var_os("CRITERION_HOME") {
        return h.into();
    }
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(t) => Path::new(&t).join("criterion"),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("target/criterion"),
    }
}

/// The median (ns) of `group/name` if it was measured in this run.
fn median_ns(dir: &Path, group: &str, name: &str, since: SystemTime) -> Option<f64> {
    let path = dir.join(group).join(name).join("new/estimates.json");
    let fresh = std::fs::metadata(&path).ok()?.modified().ok()? >= since;
    if !fresh {
        return None;
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn fmt_ns(ns: Option<f64>) -> String {
    match ns {
        None => "—".into(),
        Some(t) if t >= 1e6 => format!("{:.2} ms", t / 1e6),
        Some(t) if t >= 1e3 => format!("{:.2} µs", t / 1e3),
        Some(t) => format!("{t:.1} ns"),
    }
}

fn ratio(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!("{:.3}", a / b),
        _ => "—".into(),
    }
}

fn print_table(dir: &Path, since: SystemTime) {
    println!(
        "\nmedians (criterion, this run; fused multiply–adds in `fast`: {}):\n",
        fjctrl::real::fma_available()
    );
    println!(
        "| model | fast | unfused | dynamic | explicit | numdual | generate | dynamic/fast | fast/explicit | fast/numdual | unfused/numdual |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for name in fjctrl::models::MODEL_NAMES {
        let [f, u, d, e, n, g] = VARIANTS.map(|v| median_ns(dir, v, name, since));
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            fmt_ns(f),
            fmt_ns(u),
            fmt_ns(d),
            fmt_ns(e),
            fmt_ns(n),
            fmt_ns(g),
            ratio(d, f),
            ratio(f, e),
            ratio(f, n),
            ratio(u, n)
        );
    }
    println!(
        "\nController::step (medians, this run): ideal drive, and told one period of delay (predicting)\n\n| model | ideal | delay 1 | delay 1 / ideal |\n|---|---|---|---|"
    );
    for name in fjctrl::models::MODEL_NAMES {
        let [a, b] = ["step_ideal", "step_delay1"].map(|v| median_ns(dir, v, name, since));
        println!(
            "| {name} | {} | {} | {} |",
            fmt_ns(a),
            fmt_ns(b),
            ratio(b, a)
        );
    }
}

fn main() {
    let dir = output_dir();
    // A second's slack: file times may be coarser than the clock.
    let since = SystemTime::now() - Duration::from_secs(1);
    let mut c = Criterion::default()
        .output_directory(&dir)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
        .configure_from_args();
    macro_rules! explicit_model {
        ($m:ident) => {
            bench_arm::<fjctrl::models::$m::Model, _, { fjctrl::models::$m::N }>(
                &mut c,
                &common::Matrices::<fjctrl::models::$m::Model>::new(),
            );
        };
    }
    macro_rules! chain_model {
        ($m:ident) => {
            bench_arm::<fjctrl::models::$m::Model, _, { fjctrl::models::$m::N }>(
                &mut c,
                &common::hand_chain(fjctrl::models::$m::NAME),
            );
        };
    }
    fjctrl::for_each_explicit_model!(explicit_model);
    fjctrl::for_each_chain_model!(chain_model);
    c.final_summary();
    // `cargo bench` passes --bench; `cargo test --benches` runs each once
    // without it and measures nothing.
    if std::env::args().any(|a| a == "--bench") {
        print_table(&dir, since);
    }
}
