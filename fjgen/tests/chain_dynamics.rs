//! The symbolic D(q), g(q) and Christoffel C(q, q̇) of the chain models
//! against independent numerical rigid-body algorithms (composite rigid
//! body for D, recursive Newton–Euler for g and C q̇) at seeded random
//! configurations, and a URDF against the same arm's DH table.

mod support;

use std::path::Path;

use fjgen::dynamics::{Arm, lower_model};
use fjgen::model::{self, Model};
use fjgen::sym::{Graph, Id, Tape};
use nalgebra::DMatrix;
use support::numeric;
use support::rng::Rng;

const POINTS: usize = 64;
const TOL: f64 = 1e-10;

struct Lowered {
    model: Model,
    graph: Graph,
    arm: Arm,
}

fn lowered(path: &str) -> Lowered {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    let model = model::load(&p).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut graph = Graph::new();
    let arm = lower_model(&mut graph, &model).unwrap_or_else(|e| panic!("{path}: {e}"));
    Lowered { model, graph, arm }
}

/// Evaluates D (flat), g and C q̇ at (q, q̇).
fn symbolic(l: &Lowered, q: &[f64], dq: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = l.arm.n;
    let mut g = l.graph.clone();
    let mut outs: Vec<Id> = l.arm.inertia.iter().flatten().copied().collect();
    outs.extend(&l.arm.gravity);
    // C(q, q̇) q̇
    for k in 0..n {
        let t: Vec<Id> = (0..n)
            .map(|j| g.mul(l.arm.coriolis[k][j], l.arm.dq[j]))
            .collect();
        let s = g.sum(t);
        outs.push(s);
    }
    let tape = Tape::new(&g, &outs);
    let mut values = vec![0.0; g.symbol_count()];
    for (_, s, v) in &l.arm.params {
        values[g.symbol_of(*s).expect("symbol") as usize] = *v;
    }
    for i in 0..n {
        values[g.symbol_of(l.arm.q[i]).expect("symbol") as usize] = q[i];
        values[g.symbol_of(l.arm.dq[i]).expect("symbol") as usize] = dq[i];
    }
    let v = tape.eval(&values);
    (
        v[..n * n].to_vec(),
        v[n * n..n * n + n].to_vec(),
        v[n * n + n..].to_vec(),
    )
}

fn points(l: &Lowered, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = l.arm.n;
    let bounds = l.arm.limits.clone().unwrap_or_else(|| vec![(-3.2, 3.2); n]);
    let mut rng = Rng::new(seed);
    (0..POINTS)
        .map(|_| {
            let q = bounds
                .iter()
                .map(|(lo, hi)| rng.uniform(*lo, *hi))
                .collect();
            let dq = (0..n).map(|_| 4.0 * rng.unit() - 2.0).collect();
            (q, dq)
        })
        .collect()
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1e-300_f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn check_against_numeric(path: &str) -> (f64, f64, f64) {
    let l = lowered(path);
    let chain = l.model.chain.as_ref().expect("a chain model");
    let n = l.arm.n;
    let (mut wd, mut wg, mut wc) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (q, dq) in points(&l, 0xD1CE) {
        let (d, g, cdq) = symbolic(&l, &q, &dq);
        let d_num = numeric::crba(chain, &q);
        let g_num = numeric::gravity(chain, &q);
        // RNEA at q̈ = 0 is C q̇ + g
        let h_num = numeric::rnea(chain, &q, &dq, &vec![0.0; n]) - &g_num;
        wd = wd.max(rel_err(&d, d_num.transpose().as_slice()));
        wg = wg.max(rel_err(&g, g_num.as_slice()));
        wc = wc.max(rel_err(&cdq, h_num.as_slice()));
        // symmetric positive definite there
        let dm = DMatrix::from_row_slice(n, n, &d);
        assert!(
            (&dm - dm.transpose()).abs().max() == 0.0,
            "{path}: D not symmetric at {q:?}"
        );
        assert!(
            dm.cholesky().is_some(),
            "{path}: D not positive definite at {q:?}"
        );
    }
    assert!(wd <= TOL, "{path}: D vs CRBA, worst relative error {wd:e}");
    assert!(wg <= TOL, "{path}: g vs RNEA, worst relative error {wg:e}");
    assert!(
        wc <= TOL,
        "{path}: C q̇ vs RNEA, worst relative error {wc:e}"
    );
    eprintln!("{path}: worst relative errors D {wd:.1e}, g {wg:.1e}, C q̇ {wc:.1e}");
    (wd, wg, wc)
}

#[test]
fn planar3_matches_crba_and_rnea() {
    check_against_numeric("models/planar3.toml");
}

#[test]
fn panda_matches_crba_and_rnea() {
    check_against_numeric("models/panda.toml");
}

#[test]
fn panda_urdf_matches_crba_and_rnea() {
    check_against_numeric("tests/urdf/panda_urdf.toml");
}

#[test]
fn urdf_and_dh_give_the_same_arm() {
    let dh = lowered("models/panda.toml");
    let urdf = lowered("tests/urdf/panda_urdf.toml");
    let mut worst = 0.0_f64;
    for (q, dq) in points(&dh, 0xBEEF) {
        let a = symbolic(&dh, &q, &dq);
        let b = symbolic(&urdf, &q, &dq);
        worst = worst
            .max(rel_err(&b.0, &a.0))
            .max(rel_err(&b.1, &a.1))
            .max(rel_err(&b.2, &a.2));
    }
    assert!(worst <= 1e-12, "URDF vs DH: worst relative error {worst:e}");
}

#[test]
fn standard_and_modified_dh_of_one_planar_arm_agree() {
    // A planar 3R arm, link lengths 0.5, 0.4, 0.3, as standard DH (frame i at
    // the end of link i) and as modified DH (frame i at joint i): the centres
    // of mass move with the frames, the dynamics must not.
    let std = r#"
name = "p3s"
joints = 3
[dynamics]
stiffness = [1, 1, 1]
actuator_inertia = [1, 1, 1]
actuator_damping = [1, 1, 1]
[dynamics.chain]
convention = "standard"
gravity = [0, -9.81, 0]
links = [
  { a = 0.5, alpha = 0, d = 0, mass = 4, com = [-0.25, 0, 0], inertia = { xx = 0.01, yy = 0.09, zz = 0.09 } },
  { a = 0.4, alpha = 0, d = 0, mass = 3, com = [-0.2, 0, 0], inertia = { xx = 0.01, yy = 0.05, zz = 0.05 } },
  { a = 0.3, alpha = 0, d = 0, mass = 2, com = [-0.15, 0, 0], inertia = { xx = 0.01, yy = 0.02, zz = 0.02 } },
]
[gains]
lambda1 = 1
kd = 1
l1 = 1
k1 = 1
k2 = 1
l2 = 1
[scenario]
duration = 1
q1 = [0, 0, 0]
x1 = [0, 0, 0]
reference = [{ kind = "constant", value = 0 }, { kind = "constant", value = 0 }, { kind = "constant", value = 0 }]
"#;
    let modified = std
        .replace("\"standard\"", "\"modified\"")
        .replace(
            "{ a = 0.5, alpha = 0, d = 0, mass = 4, com = [-0.25, 0, 0]",
            "{ a = 0, alpha = 0, d = 0, mass = 4, com = [0.25, 0, 0]",
        )
        .replace(
            "{ a = 0.4, alpha = 0, d = 0, mass = 3, com = [-0.2, 0, 0]",
            "{ a = 0.5, alpha = 0, d = 0, mass = 3, com = [0.2, 0, 0]",
        )
        .replace(
            "{ a = 0.3, alpha = 0, d = 0, mass = 2, com = [-0.15, 0, 0]",
            "{ a = 0.4, alpha = 0, d = 0, mass = 2, com = [0.15, 0, 0]",
        );
    let mk = |text: &str| {
        let model = model::parse_str("p3.toml", text).unwrap_or_else(|e| panic!("{e}"));
        let mut graph = Graph::new();
        let arm = lower_model(&mut graph, &model).unwrap_or_else(|e| panic!("{e}"));
        Lowered { model, graph, arm }
    };
    let (a, b) = (mk(std), mk(&modified));
    for (q, dq) in points(&a, 7) {
        let (x, y) = (symbolic(&a, &q, &dq), symbolic(&b, &q, &dq));
        assert!(rel_err(&x.0, &y.0) < 1e-13, "D differs at {q:?}");
        assert!(rel_err(&x.1, &y.1) < 1e-13, "g differs at {q:?}");
    }
}

// ------------------------------------------------ the Panda with its hand

/// The Panda's last body (link 7 with the flange, the hand and both
/// fingers opened by `open` m each, or without them for `None`), built here by summing
/// spatial inertias at link 7's origin with transforms composed from the
/// URDF's numbers by hand: shares no code with fj's merging of locked
/// joints or `Inertial::merged`.
fn hand_body(
    link7: &fjgen::model::chain::Inertial,
    open: Option<f64>,
) -> fjgen::model::chain::Inertial {
    use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3};
    let skew =
        |v: &Vector3<f64>| Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0);
    // Spatial inertia at the origin of the frame `at` is placed in, for a
    // body of mass m, centre c and tensor ic (about c) in frame `at`.
    let spatial = |at: &Isometry3<f64>, m: f64, c: Vector3<f64>, ic: Matrix3<f64>| {
        let r = at.rotation.to_rotation_matrix().into_inner();
        let c0 = at * nalgebra::Point3::from(c);
        let c0 = c0.coords;
        let mut s = Matrix6::zeros();
        let cx = skew(&c0);
        s.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(r * ic * r.transpose() + cx * cx.transpose() * m));
        s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(cx * m));
        s.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(cx.transpose() * m));
        s.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * m));
        s
    };
    let id = Isometry3::identity();
    let mut total = spatial(&id, link7.mass, link7.com, link7.inertia);
    let link8 = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.107),
        UnitQuaternion::identity(),
    );
    let hand = link8
        * Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4),
        );
    total += spatial(
        &hand,
        0.73,
        Vector3::new(-0.01, 0.0, 0.03),
        Matrix3::from_diagonal(&Vector3::new(0.001, 0.0025, 0.0017)),
    );
    let finger_i = Matrix3::from_diagonal(&Vector3::new(
        2.3749999999999997e-06,
        2.3749999999999997e-06,
        7.5e-07,
    ));
    for side in open.map_or(&[][..], |_| &[1.0, -1.0][..]) {
        let open = open.unwrap_or(0.0);
        let f = hand
            * Isometry3::from_parts(
                Translation3::new(0.0, side * open, 0.0584),
                UnitQuaternion::identity(),
            );
        total += spatial(&f, 0.015, Vector3::zeros(), finger_i);
    }
    let m = total[(3, 3)];
    let h = Vector3::new(total[(2, 4)], total[(0, 5)], total[(1, 3)]);
    let c = h / m;
    let cx = skew(&c);
    let io = total.fixed_view::<3, 3>(0, 0).into_owned();
    fjgen::model::chain::Inertial {
        mass: m,
        com: c,
        inertia: io - cx * cx.transpose() * m,
    }
}

/// The hand model with the fingers locked at `open` m (0: the file as is).
fn panda_hand(open: f64) -> Lowered {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/urdf/panda_hand.toml");
    let text = std::fs::read_to_string(&path).expect("panda_hand.toml");
    let text = if open == 0.0 {
        text
    } else {
        text.replacen(
            "gravity = [0.0, 0.0, -9.81]",
            &format!("gravity = [0.0, 0.0, -9.81]\nlocked = {{ panda_finger_joint1 = {open} }}"),
            1,
        )
    };
    let model =
        model::parse_str(&path.display().to_string(), &text).unwrap_or_else(|e| panic!("{e}"));
    let mut graph = Graph::new();
    let arm = lower_model(&mut graph, &model).unwrap_or_else(|e| panic!("{e}"));
    Lowered { model, graph, arm }
}

#[test]
fn panda_hand_matches_crba_and_rnea() {
    check_against_numeric("tests/urdf/panda_hand.toml");
}

/// The issue's check: the Panda with its two prismatic fingers (the second
/// mimicking the first) gives the D and g of the arm with the fingers
/// fixed at the lock value, here built independently ([`hand_body`]) and
/// fed to the numerical CRBA and RNEA; closed and opened.
#[test]
fn locked_fingers_give_the_locked_finger_arm() {
    let bare = lowered("tests/urdf/panda_urdf.toml");
    let bare_chain = bare.model.chain.clone().expect("chain");
    let mut d_by_open = Vec::new();
    for open in [0.0, 0.04] {
        let l = panda_hand(open);
        let locked = &l
            .model
            .chain
            .as_ref()
            .expect("chain")
            .urdf
            .as_ref()
            .expect("urdf")
            .locked;
        assert_eq!(locked.len(), 2);
        assert!(
            locked.iter().all(|j| j.value == open && j.into == 6),
            "{locked:?}"
        );
        let mut reference = bare_chain.clone();
        reference.joints[6].body = hand_body(&bare_chain.joints[6].body, Some(open));
        let (mut wd, mut wg) = (0.0_f64, 0.0_f64);
        let mut ds = Vec::new();
        for (q, dq) in points(&l, 0x4A4D) {
            let (d, g, _) = symbolic(&l, &q, &dq);
            let d_num = numeric::crba(&reference, &q);
            let g_num = numeric::gravity(&reference, &q);
            wd = wd.max(rel_err(&d, d_num.transpose().as_slice()));
            wg = wg.max(rel_err(&g, g_num.as_slice()));
            ds.push(d);
        }
        eprintln!(
            "fingers locked at {open} m: D vs the fixed-finger arm's CRBA {wd:.1e}, g vs RNEA {wg:.1e}"
        );
        assert!(wd <= 1e-12, "open {open}: D differs by {wd:e}");
        assert!(wg <= 1e-12, "open {open}: g differs by {wg:e}");
        d_by_open.push(ds);
    }
    // The lock value matters, and so do the fingers: neither check above
    // could pass with the fingers left closed or dropped (as fj did before
    // it locked movable joints off the chain).
    let mut dropped_chain = bare_chain.clone();
    dropped_chain.joints[6].body = hand_body(&bare_chain.joints[6].body, None);
    let (mut opened, mut dropped) = (0.0_f64, 0.0_f64);
    for (k, (q, _)) in points(&bare, 0x4A4D).into_iter().enumerate() {
        let d = numeric::crba(&dropped_chain, &q);
        opened = opened.max(rel_err(&d_by_open[1][k], &d_by_open[0][k]));
        dropped = dropped.max(rel_err(d.transpose().as_slice(), &d_by_open[0][k]));
    }
    eprintln!(
        "D with the fingers dropped vs locked: {dropped:.2e} relative; fingers open vs closed: {opened:.2e}"
    );
    assert!(
        opened > 1e-6,
        "opening the fingers changed D by only {opened:e}"
    );
    assert!(
        dropped > 1e-4,
        "dropping the fingers changed D by only {dropped:e}"
    );
}

/// The same arm with the finger joints written as fixed joints at the lock
/// value gives the same bodies (fj's fixed-joint merge, the path the five
/// public URDFs were checked on against Pinocchio).
#[test]
fn locked_fingers_equal_fixed_fingers() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fixed_fingers");
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/urdf");
    let urdf = std::fs::read_to_string(src.join("panda_hand.urdf")).expect("urdf");
    let model_text = std::fs::read_to_string(src.join("panda_hand.toml")).expect("toml");
    let open = 0.025;
    let fixed = urdf
        .replace("type=\"prismatic\"", "type=\"fixed\"")
        .replace("<mimic joint=\"panda_finger_joint1\"/>", "")
        .replacen(
            "<origin xyz=\"0 0 0.0584\"",
            &format!("<origin xyz=\"0 {open} 0.0584\""),
            1,
        )
        .replacen(
            "<origin xyz=\"0 0 0.0584\"",
            &format!("<origin xyz=\"0 -{open} 0.0584\""),
            1,
        );
    std::fs::write(dir.join("panda_hand.urdf"), fixed).expect("write urdf");
    let file = dir.join("panda_hand.toml");
    std::fs::write(&file, &model_text).expect("write toml");
    let fixed = model::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let locked = panda_hand(open);
    let (a, b) = (
        fixed.chain.as_ref().expect("chain"),
        locked.model.chain.as_ref().expect("chain"),
    );
    assert!(a.urdf.as_ref().expect("urdf").locked.is_empty());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert!(
            (x.body.mass - y.body.mass).abs() <= 1e-15 * x.body.mass,
            "{}",
            x.name
        );
        assert!((x.body.com - y.body.com).norm() <= 1e-15, "{}", x.name);
        assert!(
            (x.body.inertia - y.body.inertia).norm() <= 1e-15,
            "{}",
            x.name
        );
    }
    assert!((b.joints[6].body.mass - (0.735522 + 0.73 + 0.03)).abs() < 1e-12);
}

#[test]
fn a_planar_chain_needs_only_zz() {
    // planar3 with each link's full tensor, with only `zz`, and with other
    // (physical) xx, yy: every joint axis is parallel, so only zz may enter
    // D, g and C. A second variant turns link 2's frame over (alpha = pi),
    // still planar.
    let full = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/planar3.toml"),
    )
    .expect("planar3.toml");
    let tensors = [
        (
            r#"{ xx = 0.0018, yy = "4.0*0.5^2/12", zz = "4.0*0.5^2/12" }"#,
            r#"{ zz = "4.0*0.5^2/12" }"#,
            r#"{ xx = 0.2, yy = 0.15, zz = "4.0*0.5^2/12", xz = 0.01 }"#,
        ),
        (
            r#"{ xx = 0.00135, yy = "3.0*0.4^2/12", zz = "3.0*0.4^2/12" }"#,
            r#"{ zz = "3.0*0.4^2/12" }"#,
            r#"{ xx = 0.03, yy = 0.06, zz = "3.0*0.4^2/12", yz = -0.005 }"#,
        ),
        (
            r#"{ xx = 0.0009, yy = "2.0*0.3^2/12", zz = "2.0*0.3^2/12" }"#,
            r#"{ zz = "2.0*0.3^2/12" }"#,
            r#"{ xx = 0.01, yy = 0.012, zz = "2.0*0.3^2/12", xy = 0.002 }"#,
        ),
    ];
    let variant = |text: &str, pick: usize| {
        let mut t = text.to_owned();
        for row in &tensors {
            let to = [row.0, row.1, row.2][pick];
            assert!(t.contains(row.0), "{} not in planar3.toml", row.0);
            t = t.replacen(row.0, to, 1);
        }
        t
    };
    let flipped = full.replacen(
        "{ a = 0.4, alpha = 0, d = 0,",
        "{ a = 0.4, alpha = \"pi\", d = 0,",
        1,
    );
    assert_ne!(flipped, full);
    let mk = |text: &str| {
        let model = model::parse_str("planar.toml", text).unwrap_or_else(|e| panic!("{e}"));
        let mut graph = Graph::new();
        let arm = lower_model(&mut graph, &model).unwrap_or_else(|e| panic!("{e}"));
        Lowered { model, graph, arm }
    };
    for base in [&full, &flipped] {
        let [a, b, c] = [0, 1, 2].map(|pick| mk(&variant(base, pick)));
        // zz alone: xx = yy = zz (equal principal moments, a physical tensor).
        let body = &b.model.chain.as_ref().expect("chain").joints[0].body;
        let zz = 4.0 * 0.5f64.powi(2) / 12.0;
        assert_eq!(body.inertia, nalgebra::Matrix3::from_diagonal_element(zz));
        let mut worst = 0.0_f64;
        for (q, dq) in points(&a, 11) {
            let x = symbolic(&a, &q, &dq);
            for other in [&b, &c] {
                let y = symbolic(other, &q, &dq);
                worst = worst
                    .max(rel_err(&y.0, &x.0))
                    .max(rel_err(&y.1, &x.1))
                    .max(rel_err(&y.2, &x.2));
            }
        }
        eprintln!(
            "planar chain, zz only and other xx, yy vs planar3's tensors: worst relative difference of D, g, C q̇ {worst:.1e}"
        );
        assert!(worst < 1e-13, "{worst:e}");
    }
    // The comparison is sensitive: tilt link 2's axis and the other xx, yy
    // change D.
    let tilted = full.replacen(
        "{ a = 0.4, alpha = 0, d = 0,",
        "{ a = 0.4, alpha = \"pi/2\", d = 0,",
        1,
    );
    let (a, c) = (mk(&variant(&tilted, 0)), mk(&variant(&tilted, 2)));
    let differs = points(&a, 11)
        .iter()
        .map(|(q, dq)| rel_err(&symbolic(&c, q, dq).0, &symbolic(&a, q, dq).0))
        .fold(0.0_f64, f64::max);
    assert!(differs > 1e-3, "{differs:e}");
}

#[test]
fn six_r_matches_crba_and_rnea() {
    check_against_numeric("fjgen/tests/models/six_r.toml");
}
