//! The one table of emitted law functions: every generated module has the
//! functions of [`LAW_FUNCTIONS`] and, when its explicit partials are on,
//! one `dalpha{1,2}_d{arg}` per argument of [`ALPHA1_PARTIAL_ARGS`] and
//! [`ALPHA2_PARTIAL_ARGS`], in that order (the order of
//! `ArmModel::alpha1_partials` and `alpha2_partials`).

use crate::law::Law;
pub use crate::law::{ALPHA1_PARTIAL_ARGS, ALPHA2_PARTIAL_ARGS};
use crate::sym::Id;

/// What an emitted function reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reads {
    /// The arm's link positions `q1: &[T; N]`, and velocities `dq1` too.
    Arm {
        /// Whether it reads `dq1` (C does).
        velocity: bool,
    },
    /// The law's inputs and gains: `x: &LawInputs<T, N>, gains: &Gains<T, N>`.
    Law,
}

/// What an emitted function returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Returns {
    /// `[T; N]`.
    Vector,
    /// `[[T; N]; N]`, row-major.
    Matrix,
    /// `ControlOutput<T, N>` with u, ṗ1, ṗ2 and v.
    Control,
}

/// One emitted function of the law.
#[derive(Clone, Copy, Debug)]
pub struct LawFn {
    /// The function's name (the paper's).
    pub name: &'static str,
    /// Where the paper defines it.
    pub equation: &'static str,
    /// What it computes, for its doc comment.
    pub formula: &'static str,
    /// Its parameters.
    pub reads: Reads,
    /// Its result.
    pub returns: Returns,
    /// Its outputs, flat, in the order of [`LawFn::returns`].
    pub outputs: fn(&Law) -> Vec<Id>,
    /// Marked `#[inline]` (the real-time path).
    pub inline: bool,
}

fn flat(m: &[Vec<Id>]) -> Vec<Id> {
    m.iter().flatten().copied().collect()
}

/// The functions of every generated module, in emission order.
pub const LAW_FUNCTIONS: [LawFn; 9] = [
    LawFn {
        name: "inertia",
        equation: "eq 1",
        formula: "D(q1), the link inertia matrix.",
        reads: Reads::Arm { velocity: false },
        returns: Returns::Matrix,
        outputs: |l| flat(&l.arm.inertia),
        inline: false,
    },
    LawFn {
        name: "coriolis",
        equation: "eq 1, Property P3",
        formula: "C(q1, q̇1), the Coriolis matrix in Christoffel form.",
        reads: Reads::Arm { velocity: true },
        returns: Returns::Matrix,
        outputs: |l| flat(&l.arm.coriolis),
        inline: false,
    },
    LawFn {
        name: "gravity",
        equation: "eq 1",
        formula: "g(q1), the gravity vector.",
        reads: Reads::Arm { velocity: false },
        returns: Returns::Vector,
        outputs: |l| l.arm.gravity.clone(),
        inline: false,
    },
    LawFn {
        name: "alpha1",
        equation: "eq 9",
        formula: "α1, the virtual control for x1:\n\
                  α1 = q1 + K⁻¹ [D(q1)(q̈1d − λ1 r̂1 + λ1² e1) + C(q1, q̂̇1) v1 + g(q1) − kd r̂1]\n\
                  (the paper prints q̂̇1 for q̈1d: docs/control-law.md, section 5, correction 1).",
        reads: Reads::Law,
        returns: Returns::Vector,
        outputs: |l| l.alpha1.clone(),
        inline: false,
    },
    LawFn {
        name: "rho1",
        equation: "after eq 19",
        formula: "ρ1, the known part of α1's derivative:\n\
                  ρ1 = ∂α1/∂q1 (q̇1d − λ1 e1) + ∂α1/∂q1d q̇1d + ∂α1/∂q̇1d q̈1d + ∂α1/∂q̈1d q1d⁽³⁾ + ∂α1/∂p1 ṗ1.",
        reads: Reads::Law,
        returns: Returns::Vector,
        outputs: |l| l.rho1.clone(),
        inline: false,
    },
    LawFn {
        name: "alpha2",
        equation: "eq 21",
        formula: "α2, the virtual control for x̂2: α2 = −r̂1 − k1 z1 + ∂α1/∂q1 r̂1 + ρ1.",
        reads: Reads::Law,
        returns: Returns::Vector,
        outputs: |l| l.alpha2.clone(),
        inline: false,
    },
    LawFn {
        name: "v",
        equation: "after eq 29",
        formula: "v, the auxiliary signal u cancels inside ṗ2: v = z1 − ∂α2/∂x1 z2 + l2 z2.",
        reads: Reads::Law,
        returns: Returns::Vector,
        outputs: |l| l.v.clone(),
        inline: false,
    },
    LawFn {
        name: "rho2",
        equation: "after eq 27",
        formula: "ρ2, the known part of α2's derivative:\n\
                  ρ2 = J⁻¹K(x1 − q1) + J⁻¹B x̂2 − v + ∂α2/∂q1 (q̇1d − λ1 e1) + ∂α2/∂q1d q̇1d\n\
                  + ∂α2/∂q̇1d q̈1d + ∂α2/∂q̈1d q1d⁽³⁾ + ∂α2/∂q1d⁽³⁾ q1d⁽⁴⁾ + ∂α2/∂p1 ṗ1.",
        reads: Reads::Law,
        returns: Returns::Vector,
        outputs: |l| l.rho2.clone(),
        inline: false,
    },
    LawFn {
        name: "control",
        equation: "eqs 11, 24, 28",
        formula: "The fast control path: the torque u (eq 28), the observer derivatives ṗ1 (eq 11) and\n\
                  ṗ2 (eq 24), and v, computed with directional derivatives of α1 and α2 along the\n\
                  estimated motion; no n×n Jacobian is formed.",
        reads: Reads::Law,
        returns: Returns::Control,
        outputs: Law::control_outputs,
        inline: true,
    },
];

/// The name of the explicit partial of α`alpha` with respect to `arg`:
/// `dalpha1_dq1`, `dalpha2_dq1d_dot`, …
pub fn partial_name(alpha: u8, arg: &str) -> String {
    format!("dalpha{alpha}_d{arg}")
}

/// How an argument of the partials reads in a formula (`q̇1d` for `q1d_dot`).
pub fn argument_symbol(arg: &str) -> &'static str {
    match arg {
        "q1" => "q1",
        "x1" => "x1",
        "p1" => "p1",
        "q1d" => "q1d",
        "q1d_dot" => "q̇1d",
        "q1d_ddot" => "q̈1d",
        "q1d_d3" => "q1d⁽³⁾",
        _ => "?",
    }
}
