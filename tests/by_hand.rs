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

macro_rules! agreement_test {
    ($m:ident) => {
        #[test]
        fn $m() {
            use fjctrl::models::$m as m;
            type M = m::Model;
            let pts = points::<{ m::N }>(0xBE7C);
            let (e, h) =
                check_agreement::<M, { m::N }>(&pts, &<M as ArmModel<{ m::N }>>::DEFAULT_GAINS);
            eprintln!(
                "{}: worst relative difference vs m::control: explicit {e:?}, by hand {h:e}",
                m::NAME
            );
        }
    };
}

mod agreement {
    use super::*;
    fjctrl::for_each_model!(agreement_test);
}
