//! Issue check 2: for the two-link model, C derived from D by Christoffel
//! symbols equals the paper's printed C symbolically (not just numerically).

#![allow(clippy::needless_range_loop)] // matrix indices read best as indices

use std::path::Path;

use fjgen::dynamics::{CoriolisSource, christoffel, lower_model};
use fjgen::sym::Graph;

#[test]
fn two_link_christoffel_equals_papers_c_symbolically() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/two_link.toml");
    let model = fjgen::model::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut g = Graph::new();
    let arm = lower_model(&mut g, &model).unwrap_or_else(|e| panic!("{e}"));
    // two_link.toml gives the paper's C; the arm keeps it as given.
    assert_eq!(arm.coriolis_source, CoriolisSource::Given);
    let derived = christoffel(&mut g, &arm.inertia, &arm.q, &arm.dq);
    for k in 0..2 {
        for j in 0..2 {
            let (paper, ours) = (arm.coriolis[k][j], derived[k][j]);
            assert!(
                g.provably_equal(paper, ours),
                "C[{k}][{j}]: paper {} vs Christoffel {}",
                g.display(paper),
                g.display(ours)
            );
        }
    }
    // C22 = 0 needs no expansion: the simplifier alone finds it.
    assert!(
        g.is_zero(derived[1][1]),
        "C22 = {}",
        g.display(derived[1][1])
    );
    // A wrong C is not "proven equal": flip the sign of C12.
    let wrong = g.neg(arm.coriolis[0][1]);
    assert!(!g.provably_equal(wrong, derived[0][1]));
}

/// Property P3: Ḋ − 2C is skew-symmetric for the derived C, symbolically.
#[test]
fn two_link_d_dot_minus_2c_is_skew() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/two_link.toml");
    let model = fjgen::model::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut g = Graph::new();
    let arm = lower_model(&mut g, &model).unwrap_or_else(|e| panic!("{e}"));
    let c = christoffel(&mut g, &arm.inertia, &arm.q, &arm.dq);
    let seeds: Vec<_> = arm.q.iter().copied().zip(arm.dq.iter().copied()).collect();
    let flat: Vec<_> = arm.inertia.iter().flatten().copied().collect();
    let d_dot = g.jvp(&flat, &seeds);
    let n = 2;
    let mut nmat = vec![vec![g.num(0.0); n]; n];
    for i in 0..n {
        for j in 0..n {
            let two_c = g.scale(2.0, c[i][j]);
            nmat[i][j] = g.sub(d_dot[i * n + j], two_c);
        }
    }
    for i in 0..n {
        for j in 0..n {
            let sum = g.add(nmat[i][j], nmat[j][i]);
            let zero = g.num(0.0);
            assert!(
                g.provably_equal(sum, zero),
                "N[{i}][{j}] + N[{j}][{i}] = {}",
                g.display(sum)
            );
        }
    }
}
