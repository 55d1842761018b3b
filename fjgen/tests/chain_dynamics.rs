//! The symbolic D(q), g(q) and Christoffel C(q, q̇) of the chain models
//! against independent numerical rigid-body algorithms (composite rigid
//! body for D, recursive Newton–Euler for g and C q̇) at seeded random
//! configurations, and a URDF against the same arm's DH table.

use std::path::Path;

use fjgen::dynamics::{Arm, lower_model, numeric};
use fjgen::model::{self, Model};
use fjgen::sym::{Graph, Id, Tape};
use nalgebra::DMatrix;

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

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn points(l: &Lowered, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = l.arm.n;
    let bounds = l.arm.limits.clone().unwrap_or_else(|| vec![(-3.2, 3.2); n]);
    let mut rng = Rng(seed);
    (0..POINTS)
        .map(|_| {
            let q = bounds
                .iter()
                .map(|(lo, hi)| lo + (hi - lo) * rng.next())
                .collect();
            let dq = (0..n).map(|_| 4.0 * rng.next() - 2.0).collect();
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
