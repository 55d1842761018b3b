//! What a generated model module provides: the [`ArmModel`] trait, and
//! [`impl_arm_model!`](crate::impl_arm_model), the macro every generated
//! module invokes to implement it for its `Model` by forwarding to the
//! module's own functions and constants.

use crate::Real;
use crate::controller::{ControlOutput, Gains, LawInputs, Scenario};

/// What a generated model module provides (implemented by the `Model`
/// type of every `fjctrl::models::<name>`).
pub trait ArmModel<const N: usize> {
    /// The model's name.
    const NAME: &'static str;
    /// The model file's default gains.
    const DEFAULT_GAINS: Gains<f64, N>;
    /// K, the joint stiffness diagonal.
    const STIFFNESS: [f64; N];
    /// J, the actuator inertia diagonal.
    const ACTUATOR_INERTIA: [f64; N];
    /// B, the actuator damping diagonal.
    const ACTUATOR_DAMPING: [f64; N];
    /// Joint position limits (lower, upper), if the model gives them.
    const LIMITS: Option<[(f64, f64); N]>;
    /// Actuator torque limits (|u_i| ≤ limit_i), if the model file's
    /// `[limits] torque` gives them; the default of [`crate::Controller::torque_limits`].
    const TORQUE_LIMITS: Option<[f64; N]>;
    /// What the real drive adds to the plant of eqs 1–2 (actuation and
    /// measurement delays in control periods, motor and link friction on
    /// the link side of the gearbox), if the model file's `[drive]` table
    /// gives it; `None` for the ideal drive ([`fjcore::Drive::IDEAL`]).
    const DRIVE: Option<fjcore::Drive<[f64; N]>>;
    /// The model file's default scenario.
    const SCENARIO: Scenario<N>;
    /// The model file's `[scenario] waypoints`, when the scenario's
    /// reference is a planner's trajectory (flat: waypoint k's value of
    /// joint j at `k·N + j`; checked by the generator): then the scenario's
    /// reference is the waypoint reference through them
    /// ([`crate::waypoints::WaypointSlices`]), and `SCENARIO.reference` only
    /// holds each joint at the first waypoint.
    const WAYPOINTS: Option<fjcore::WaypointData<&'static [f64]>>;
    /// Whether [`ArmModel::alpha1_partials`] and [`ArmModel::alpha2_partials`]
    /// return the emitted Jacobians (the model file's `[options]
    /// explicit_partials`; by default on when they are small).
    const EXPLICIT_PARTIALS: bool;
    /// u, ṗ1, ṗ2 by the fast path (directional derivatives), with fused
    /// multiply–adds where the CPU has them ([`crate::real::fma_available`];
    /// the emitted `control` on [`crate::real::Fused`], compiled for FMA),
    /// else as [`ArmModel::control_unfused`]. The two agree to rounding
    /// (`tests/fused.rs`).
    fn control(x: &LawInputs<f64, N>, gains: &Gains<f64, N>) -> ControlOutput<f64, N>;
    /// u, ṗ1, ṗ2 by the fast path on plain `f64`: every product and sum
    /// rounded on its own, so the same bits on every CPU.
    fn control_unfused(x: &LawInputs<f64, N>, gains: &Gains<f64, N>) -> ControlOutput<f64, N>;
    /// D(q1), the link inertia matrix (eq 1).
    fn inertia<T: Real>(q1: &[T; N]) -> [[T; N]; N];
    /// C(q1, q̇1), Christoffel form (eq 1, Property P3).
    fn coriolis<T: Real>(q1: &[T; N], dq1: &[T; N]) -> [[T; N]; N];
    /// g(q1), the gravity torques (eq 1).
    fn gravity<T: Real>(q1: &[T; N]) -> [T; N];
    /// α1 (eq 9).
    fn alpha1<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T, N>) -> [T; N];
    /// ρ1 (after eq 19).
    fn rho1<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T, N>) -> [T; N];
    /// α2 (eq 21).
    fn alpha2<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T, N>) -> [T; N];
    /// v (after eq 29).
    fn v<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T, N>) -> [T; N];
    /// ρ2 (after eq 27).
    fn rho2<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T, N>) -> [T; N];
    /// The explicit Jacobians of α1 with respect to the arguments in
    /// [`ALPHA1_PARTIAL_ARGS`] order, if the model emits them.
    fn alpha1_partials(x: &LawInputs<f64, N>, gains: &Gains<f64, N>) -> Option<[[[f64; N]; N]; 5]>;
    /// The explicit Jacobians of α2 with respect to the arguments in
    /// [`ALPHA2_PARTIAL_ARGS`] order, if the model emits them.
    fn alpha2_partials(x: &LawInputs<f64, N>, gains: &Gains<f64, N>) -> Option<[[[f64; N]; N]; 7]>;

    /// The scenario's reference and its four derivatives at `t`: the
    /// waypoint reference through [`ArmModel::WAYPOINTS`] when the model
    /// file gives them, else the per-joint shapes of `SCENARIO.reference`.
    fn scenario_reference(t: f64) -> crate::reference::ReferenceSample<[f64; N]> {
        let Some(w) = Self::WAYPOINTS else {
            return Self::SCENARIO.reference.sample(t);
        };
        // Checked by the generator with the check `WaypointSlices::new`
        // runs (`fjcore::check_waypoints`): not again at every sample.
        let slices = crate::waypoints::WaypointSlices::new_unchecked(
            N,
            w.times,
            w.positions,
            w.velocities,
            w.accelerations,
        );
        let mut out = crate::reference::ReferenceSample::from_array([[0.0; N]; 5]);
        for j in 0..N {
            out.set_joint(
                j,
                crate::reference::ReferenceSample::from_array(slices.sample_joint(t, j)),
            );
        }
        out
    }
}

pub use fjcore::{ALPHA1_PARTIAL_ARGS, ALPHA2_PARTIAL_ARGS};

/// `x` read as [`Fused`](crate::real::Fused) numbers, without a copy.
#[cfg(feature = "std")]
#[inline(always)]
pub fn fused_inputs<const N: usize>(x: &LawInputs<f64, N>) -> &LawInputs<crate::real::Fused, N> {
    // SAFETY: `Fused` is a `repr(transparent)` `f64`, so `[Fused; N]` is
    // laid out as `[f64; N]`, and `LawInputs` is `repr(C)`: the two types
    // have one layout, and every bit pattern is valid for both.
    unsafe { &*(x as *const LawInputs<f64, N>).cast::<LawInputs<crate::real::Fused, N>>() }
}

/// `gains` read as [`Fused`](crate::real::Fused) numbers, without a copy.
#[cfg(feature = "std")]
#[inline(always)]
pub fn fused_gains<const N: usize>(gains: &Gains<f64, N>) -> &Gains<crate::real::Fused, N> {
    // SAFETY: as in `fused_inputs`; `Gains` is `repr(C)`.
    unsafe { &*(gains as *const Gains<f64, N>).cast::<Gains<crate::real::Fused, N>>() }
}

/// `out` as plain `f64`s.
#[cfg(feature = "std")]
#[inline(always)]
pub fn unfused_output<const N: usize>(
    out: ControlOutput<crate::real::Fused, N>,
) -> ControlOutput<f64, N> {
    // SAFETY: as in `fused_inputs`; `ControlOutput` is `repr(C)`, and both
    // types are `Copy`.
    unsafe {
        *(&out as *const ControlOutput<crate::real::Fused, N>).cast::<ControlOutput<f64, N>>()
    }
}

/// Implements [`ArmModel`] for the `Model` of a generated module by
/// forwarding to the module's functions (`control`, `inertia`, …, and the
/// explicit partials listed, in [`ALPHA1_PARTIAL_ARGS`] and
/// [`ALPHA2_PARTIAL_ARGS`] order) and constants (`NAME`, `DEFAULT_GAINS`, …).
/// Invoked by every generated module, where those items are in scope:
///
/// ```ignore
/// crate::impl_arm_model! {
///     alpha1_partials: [dalpha1_dq1, dalpha1_dq1d, dalpha1_dq1d_dot, dalpha1_dq1d_ddot, dalpha1_dp1],
///     alpha2_partials: [dalpha2_dq1, dalpha2_dx1, dalpha2_dq1d, dalpha2_dq1d_dot, dalpha2_dq1d_ddot, dalpha2_dq1d_d3, dalpha2_dp1],
/// }
/// ```
///
/// or with empty lists for a module without explicit partials.
#[macro_export]
macro_rules! impl_arm_model {
    (alpha1_partials: [$($a1:ident),*], alpha2_partials: [$($a2:ident),*] $(,)?) => {
        /// This arm, for generic code ([`crate::Controller`]).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct Model;

        /// [`control`] on [`Fused`](crate::real::Fused) numbers, compiled
        /// for CPUs with FMA: `control` is inlined here (it is
        /// `#[inline(always)]`), so its `mul_add`s become fused
        /// multiply–add instructions.
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        #[target_feature(enable = "fma")]
        fn control_fused(
            x: &$crate::LawInputs<f64, N>,
            gains: &$crate::Gains<f64, N>,
        ) -> $crate::ControlOutput<f64, N> {
            use $crate::arm_model::{fused_gains, fused_inputs, unfused_output};
            unfused_output(control(fused_inputs(x), fused_gains(gains)))
        }

        impl $crate::ArmModel<N> for Model {
            const NAME: &'static str = NAME;
            const DEFAULT_GAINS: $crate::Gains<f64, N> = DEFAULT_GAINS;
            const STIFFNESS: [f64; N] = STIFFNESS;
            const ACTUATOR_INERTIA: [f64; N] = ACTUATOR_INERTIA;
            const ACTUATOR_DAMPING: [f64; N] = ACTUATOR_DAMPING;
            const LIMITS: Option<[(f64, f64); N]> = LIMITS;
            const TORQUE_LIMITS: Option<[f64; N]> = TORQUE_LIMITS;
            const DRIVE: Option<fjcore::Drive<[f64; N]>> = DRIVE;
            const SCENARIO: $crate::Scenario<N> = SCENARIO;
            const WAYPOINTS: Option<fjcore::WaypointData<&'static [f64]>> = WAYPOINTS;
            const EXPLICIT_PARTIALS: bool = EXPLICIT_PARTIALS;
            #[inline]
            fn control(
                x: &$crate::LawInputs<f64, N>,
                gains: &$crate::Gains<f64, N>,
            ) -> $crate::ControlOutput<f64, N> {
                #[cfg(all(feature = "std", target_arch = "x86_64"))]
                if $crate::real::fma_available() {
                    // SAFETY: `control_fused` needs FMA, which the CPU has
                    // (checked just above).
                    return unsafe { control_fused(x, gains) };
                }
                control(x, gains)
            }
            #[inline]
            fn control_unfused(
                x: &$crate::LawInputs<f64, N>,
                gains: &$crate::Gains<f64, N>,
            ) -> $crate::ControlOutput<f64, N> {
                control(x, gains)
            }
            #[inline]
            fn inertia<T: $crate::Real>(q1: &[T; N]) -> [[T; N]; N] {
                inertia(q1)
            }
            #[inline]
            fn coriolis<T: $crate::Real>(q1: &[T; N], dq1: &[T; N]) -> [[T; N]; N] {
                coriolis(q1, dq1)
            }
            #[inline]
            fn gravity<T: $crate::Real>(q1: &[T; N]) -> [T; N] {
                gravity(q1)
            }
            #[inline]
            fn alpha1<T: $crate::Real>(x: &$crate::LawInputs<T, N>, gains: &$crate::Gains<T, N>) -> [T; N] {
                alpha1(x, gains)
            }
            #[inline]
            fn rho1<T: $crate::Real>(x: &$crate::LawInputs<T, N>, gains: &$crate::Gains<T, N>) -> [T; N] {
                rho1(x, gains)
            }
            #[inline]
            fn alpha2<T: $crate::Real>(x: &$crate::LawInputs<T, N>, gains: &$crate::Gains<T, N>) -> [T; N] {
                alpha2(x, gains)
            }
            #[inline]
            fn v<T: $crate::Real>(x: &$crate::LawInputs<T, N>, gains: &$crate::Gains<T, N>) -> [T; N] {
                v(x, gains)
            }
            #[inline]
            fn rho2<T: $crate::Real>(x: &$crate::LawInputs<T, N>, gains: &$crate::Gains<T, N>) -> [T; N] {
                rho2(x, gains)
            }
            #[inline]
            fn alpha1_partials(
                x: &$crate::LawInputs<f64, N>,
                gains: &$crate::Gains<f64, N>,
            ) -> Option<[[[f64; N]; N]; 5]> {
                $crate::impl_arm_model!(@partials x, gains, [$($a1),*])
            }
            #[inline]
            fn alpha2_partials(
                x: &$crate::LawInputs<f64, N>,
                gains: &$crate::Gains<f64, N>,
            ) -> Option<[[[f64; N]; N]; 7]> {
                $crate::impl_arm_model!(@partials x, gains, [$($a2),*])
            }
        }
    };
    (@partials $x:ident, $g:ident, []) => {{
        let _ = ($x, $g);
        None
    }};
    (@partials $x:ident, $g:ident, [$($f:ident),+]) => {
        Some([$($f($x, $g)),+])
    };
}
