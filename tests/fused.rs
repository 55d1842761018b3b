//! `ArmModel::control` (fused multiply–adds where the CPU has FMA) and
//! `ArmModel::control_unfused` (plain `f64`) compute the same law: for
//! every model, at the benchmark's 1024 seeded points, u, ṗ1, ṗ2 and v
//! agree to 1e-12 relative to the output's size. On a CPU with FMA the
//! fused path must also be the one taken: some output differs in its last
//! bits (a single rounding per multiply–add instead of two).

#[path = "../benches/common/mod.rs"]
mod common;

use common::points;
use fjctrl::ArmModel;

fn fused_agrees<M: ArmModel<N>, const N: usize>() {
    let pts = points::<N>(0xBE7C);
    let gains = M::DEFAULT_GAINS;
    let (mut worst, mut differing) = (0.0f64, 0usize);
    for x in &pts {
        let (f, p) = (M::control(x, &gains), M::control_unfused(x, &gains));
        let mut any = false;
        for ((name, a), (_, b)) in f.fields().into_iter().zip(p.fields()) {
            let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, b) in a.iter().zip(b) {
                assert!(a.is_finite(), "{}: {name} is {a}", M::NAME);
                worst = worst.max((a - b).abs() / scale);
                any |= a.to_bits() != b.to_bits();
            }
        }
        differing += usize::from(any);
    }
    eprintln!(
        "{}: fused vs unfused: worst relative difference {worst:.1e}, \
         {differing} of {} points differ in some bit (FMA: {})",
        M::NAME,
        pts.len(),
        fjctrl::real::fma_available()
    );
    assert!(worst <= 1e-12, "{}: {worst:e}", M::NAME);
    if fjctrl::real::fma_available() {
        assert!(differing > 0, "{}: the fused path was not taken", M::NAME);
    } else {
        assert_eq!(differing, 0, "{}", M::NAME);
    }
}

macro_rules! model {
    ($m:ident) => {
        #[test]
        fn $m() {
            use fjctrl::models::$m as m;
            fused_agrees::<m::Model, { m::N }>();
        }
    };
}

mod fused {
    use super::*;
    fjctrl::for_each_explicit_model!(model);
    fjctrl::for_each_chain_model!(model);
}
