//! The benchmark's alternatives compute the same law as the generated fast
//! path: for every model, at the benchmark's 1024 seeded points, the
//! explicit-Jacobian path and the by-hand num-dual path
//! (`benches/common/mod.rs`) give `m::control`'s u, ṗ1, ṗ2 to 1e-9
//! relative. `cargo bench --bench control` asserts the same before it
//! measures; this runs it in CI.

#[path = "../benches/common/mod.rs"]
mod common;

use common::{check_agreement, points};
use fjctrl::ArmModel;

fn agreement<M: ArmModel<N>, H: common::HandDynamics<N>, const N: usize>(hand: &H) {
    let pts = points::<N>(0xBE7C);
    let (e, h) = check_agreement::<M, H, N>(hand, &pts, &M::DEFAULT_GAINS);
    eprintln!(
        "{}: worst relative difference vs m::control: explicit {e:?}, by hand {h:e}",
        M::NAME
    );
}

macro_rules! explicit_model {
    ($m:ident) => {
        #[test]
        fn $m() {
            use fjctrl::models::$m as m;
            agreement::<m::Model, _, { m::N }>(&common::Matrices::<m::Model>::new());
        }
    };
}

macro_rules! chain_model {
    ($m:ident) => {
        #[test]
        fn $m() {
            use fjctrl::models::$m as m;
            agreement::<m::Model, _, { m::N }>(&common::hand_chain(m::NAME));
        }
    };
}

mod agreement {
    use super::*;
    fjctrl::for_each_explicit_model!(explicit_model);
    fjctrl::for_each_chain_model!(chain_model);
}
