//! The one-pass Newton–Euler `D(q) a + C(q, v) w + g(q)`
//! (`fjgen::dynamics::recursive::inverse_dynamics`, both velocity sets
//! carried through the bodies, every velocity product symmetrised) against
//! the Christoffel C of the expanded Lagrangian, against polarisation
//! (two passes), and with `v = w` against the numerical RNEA, at seeded
//! random (q, a, v, w) on a planar, a modified-DH (Panda) and a
//! standard-DH six-joint arm.

mod support;

use std::path::Path;

use fjgen::dynamics::lower_model;
use fjgen::dynamics::recursive::{inverse_dynamics, inverse_dynamics_polarised};
use fjgen::model;
use fjgen::sym::{Graph, Id, Substitution, Tape};
use support::numeric;
use support::rng::Rng;

const POINTS: usize = 64;
const TOL: f64 = 1e-12;

/// max |x − y| / max |y| over the entries.
fn rel_err(x: &[f64], y: &[f64]) -> f64 {
    let scale = y.iter().fold(1e-300_f64, |m, v| m.max(v.abs()));
    x.iter()
        .zip(y)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
        / scale
}

/// Worst relative differences of the one-pass form against the
/// Lagrangian, against polarisation, of its symmetry in (v, w), and at
/// v = w against the numerical RNEA.
fn compare(path: &str) -> [f64; 4] {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    let model = model::load(&file).unwrap_or_else(|e| panic!("{path}: {e}"));
    let chain = model.chain.clone().expect("a chain model");
    let mut g = Graph::new();
    let arm = lower_model(&mut g, &model).unwrap_or_else(|e| panic!("{path}: {e}"));
    let n = arm.n;
    let numeric_arm = arm.numeric(&mut g);
    let syms = |g: &mut Graph, name: &str| -> Vec<Id> {
        (0..n).map(|i| g.symbol(&format!("{name}_{i}"))).collect()
    };
    let (a, v, w) = (syms(&mut g, "a"), syms(&mut g, "v"), syms(&mut g, "w"));
    let q = arm.q.clone();

    let one = inverse_dynamics(&mut g, &chain, &q, &a, &v, &w);
    let swapped = inverse_dynamics(&mut g, &chain, &q, &a, &w, &v);
    let same = inverse_dynamics(&mut g, &chain, &q, &a, &v, &v);
    let half = |g: &mut Graph, x: Id| g.scale(0.5, x);
    let half_sum: Vec<Id> = (0..n)
        .map(|i| {
            let s = g.add(v[i], w[i]);
            half(&mut g, s)
        })
        .collect();
    let half_diff: Vec<Id> = (0..n)
        .map(|i| {
            let s = g.sub(v[i], w[i]);
            half(&mut g, s)
        })
        .collect();
    let polarised = inverse_dynamics_polarised(&mut g, &chain, &q, &a, &half_sum, &half_diff);
    // D a + C(q, v) w + g with the Christoffel C of the expanded Lagrangian.
    let c_flat: Vec<Id> = numeric_arm.coriolis.iter().flatten().copied().collect();
    let map: Substitution = arm.dq.iter().copied().zip(v.iter().copied()).collect();
    let c_v: Vec<Vec<Id>> = g
        .substitute(&c_flat, &map)
        .chunks(n)
        .map(<[Id]>::to_vec)
        .collect();
    let d_a = g.matvec(&numeric_arm.inertia, &a);
    let c_w = g.matvec(&c_v, &w);
    let lagrangian = g.vsum(&[&d_a, &c_w, &numeric_arm.gravity]);

    let outs: Vec<Id> = [&one, &swapped, &same, &polarised, &lagrangian]
        .into_iter()
        .flatten()
        .copied()
        .collect();
    let tape = Tape::new(&g, &outs);
    let mut rng = Rng::new(0x0AE5);
    let bounds = arm.limits.clone().unwrap_or_else(|| vec![(-3.2, 3.2); n]);
    let mut worst = [0.0_f64; 4];
    for _ in 0..POINTS {
        let qv: Vec<f64> = bounds
            .iter()
            .map(|(lo, hi)| rng.uniform(*lo, *hi))
            .collect();
        let mut draw = || -> Vec<f64> { (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect() };
        let (av, vv, wv) = (draw(), draw(), draw());
        let mut values = vec![0.0; g.symbol_count()];
        let mut set = |ids: &[Id], xs: &[f64]| {
            for (id, x) in ids.iter().zip(xs) {
                values[g.symbol_of(*id).expect("a symbol") as usize] = *x;
            }
        };
        set(&q, &qv);
        set(&a, &av);
        set(&v, &vv);
        set(&w, &wv);
        for (_, s, x) in &arm.params {
            set(&[*s], &[*x]);
        }
        let out = tape.eval(&values);
        let part = |k: usize| &out[k * n..(k + 1) * n];
        let rnea = numeric::rnea(&chain, &qv, &vv, &av);
        worst[0] = worst[0].max(rel_err(part(0), part(4)));
        worst[1] = worst[1].max(rel_err(part(0), part(3)));
        worst[2] = worst[2].max(rel_err(part(1), part(0)));
        worst[3] = worst[3].max(rel_err(part(2), rnea.as_slice()));
    }
    eprintln!(
        "{path}: one pass vs Lagrangian C(q, v) w {:.1e}, vs polarisation {:.1e}, \
         (v, w) vs (w, v) {:.1e}, at v = w vs numerical RNEA {:.1e} (relative, {POINTS} points)",
        worst[0], worst[1], worst[2], worst[3]
    );
    worst
}

fn check(path: &str) {
    let worst = compare(path);
    for (what, e) in [
        "against the Lagrangian D a + C(q, v) w + g",
        "against polarisation",
        "under swapping v and w",
        "at v = w against the numerical RNEA",
    ]
    .iter()
    .zip(worst)
    {
        assert!(
            e <= TOL,
            "{path}: one-pass RNEA {what}: relative error {e:e}"
        );
    }
}

#[test]
fn planar3_one_pass_equals_christoffel() {
    check("models/planar3.toml");
}

#[test]
fn panda_one_pass_equals_christoffel() {
    check("models/panda.toml");
}

#[test]
fn six_r_one_pass_equals_christoffel() {
    check("fjgen/tests/models/six_r.toml");
}
