//! The scalar type the generated controllers are generic over.
//!
//! Every function fj emits is written against [`Real`]: plain `f64` in
//! production, or — with the `dual` feature — any num-dual number, so that
//! automatic derivatives of the emitted code can be compared with the
//! symbolic derivatives the generator emitted.
//!
//! Binary operators with an `f64` take the `Real` value on the left
//! (`x * 2.5`, `x + 1.0`); the emitted code always writes them that way.
//!
//! `f64` implements `Real` with the inherent `f64` methods (feature `std`)
//! or with [`libm`] (no `std`), with or without the `dual` feature; with
//! `std` too `sin_cos` is `libm::sincos`, which reduces the argument once
//! for both, where `f64::sin_cos` calls `sin` and `cos` (about 7.1 against
//! 8.6 ns a pair on a 2-core x86-64 machine). The tests run the production
//! `f64` path. `dual` adds impls for num-dual's
//! `Dual`, `Dual2` and `HyperDual` numbers over `f64` (nested ones
//! included), which the checks differentiate the emitted code with.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real scalar: arithmetic, arithmetic with `f64` constants, and the
/// elementary functions the generator emits.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + From<f64>
{
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Sine and cosine together, `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// Tangent.
    fn tan(self) -> Self;
    /// Exponential `e^x`.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Reciprocal `1/x`.
    fn recip(self) -> Self;
    /// Integer power `x^n`.
    fn powi(self, n: i32) -> Self;
    /// Real power with a constant exponent `x^e`.
    fn powf(self, e: f64) -> Self;
    /// Real power with a variable exponent `x^e`.
    fn powd(self, e: Self) -> Self;
    /// `self · a + b`. The emitted code writes every product it adds to a
    /// sum this way. By default (and for `f64`) it is the product then the
    /// sum, two roundings, bit for bit what `b + self * a` gives; [`Fused`]
    /// rounds once (a fused multiply–add instruction).
    #[inline]
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
}

#[cfg(feature = "std")]
impl Real for f64 {
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        // One argument reduction for both (see the module docs).
        libm::sincos(self)
    }
    #[inline]
    fn tan(self) -> Self {
        f64::tan(self)
    }
    #[inline]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn recip(self) -> Self {
        f64::recip(self)
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[inline]
    fn powf(self, e: f64) -> Self {
        f64::powf(self, e)
    }
    #[inline]
    fn powd(self, e: Self) -> Self {
        f64::powf(self, e)
    }
}

#[cfg(not(feature = "std"))]
impl Real for f64 {
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline]
    fn tan(self) -> Self {
        libm::tan(self)
    }
    #[inline]
    fn exp(self) -> Self {
        libm::exp(self)
    }
    #[inline]
    fn ln(self) -> Self {
        libm::log(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        powi_by_squaring(self, n)
    }
    #[inline]
    fn powf(self, e: f64) -> Self {
        libm::pow(self, e)
    }
    #[inline]
    fn powd(self, e: Self) -> Self {
        libm::pow(self, e)
    }
}

/// `x^n` by repeated squaring; a negative `n` takes the reciprocal of `x^|n|`.
#[cfg(not(feature = "std"))]
fn powi_by_squaring(x: f64, n: i32) -> f64 {
    let mut base = x;
    let mut k = n.unsigned_abs();
    let mut acc = 1.0;
    while k > 0 {
        if k & 1 == 1 {
            acc *= base;
        }
        k >>= 1;
        if k > 0 {
            base *= base;
        }
    }
    if n < 0 { 1.0 / acc } else { acc }
}

/// `Real` for a num-dual number type over an inner `T` (itself `f64` or
/// another dual number): every function through `num_dual::DualNum`.
#[cfg(feature = "dual")]
macro_rules! real_for_dual {
    ($($ty:ident),*) => {$(
        impl<T> Real for num_dual::$ty<T>
        where
            T: num_dual::DualNum<Primitive = f64> + Copy,
            num_dual::$ty<T>: num_dual::DualNum<Primitive = f64> + Copy,
        {
            #[inline]
            fn sin(self) -> Self {
                num_dual::DualNum::sin(&self)
            }
            #[inline]
            fn cos(self) -> Self {
                num_dual::DualNum::cos(&self)
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                num_dual::DualNum::sin_cos(&self)
            }
            #[inline]
            fn tan(self) -> Self {
                num_dual::DualNum::tan(&self)
            }
            #[inline]
            fn exp(self) -> Self {
                num_dual::DualNum::exp(&self)
            }
            #[inline]
            fn ln(self) -> Self {
                num_dual::DualNum::ln(&self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                num_dual::DualNum::sqrt(&self)
            }
            #[inline]
            fn recip(self) -> Self {
                num_dual::DualNum::recip(&self)
            }
            #[inline]
            fn powi(self, n: i32) -> Self {
                num_dual::DualNum::powi(&self, n)
            }
            #[inline]
            fn powf(self, e: f64) -> Self {
                num_dual::DualNum::powf(&self, e)
            }
            #[inline]
            fn powd(self, e: Self) -> Self {
                num_dual::DualNum::powd(&self, e)
            }
        }
    )*};
}

// The dual numbers the checks use (`Dual64`, nested `Dual<Dual64>`,
// second derivatives): each its own impl, so that `f64` keeps the one
// production implementation above whether or not `dual` is on.
#[cfg(feature = "dual")]
real_for_dual!(Dual, Dual2, HyperDual);

#[cfg(test)]
mod tests {
    use super::Real;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-14 * (1.0 + b.abs())
    }

    /// Uses only the trait, as emitted code does.
    fn poly<T: Real>(x: T) -> T {
        let (s, c) = x.sin_cos();
        (x * 2.0 + 1.0 - 0.5) / 4.0 * s - c + T::from(3.0) - x.recip()
    }

    #[test]
    fn elementary_functions() {
        let x = 0.7_f64;
        assert!(close(Real::sin(x), 0.644_217_687_237_691_1));
        assert!(close(Real::cos(x), 0.764_842_187_284_488_4));
        let (s, c) = Real::sin_cos(x);
        assert!(close(s, Real::sin(x)) && close(c, Real::cos(x)));
        assert!(close(Real::tan(x), 0.842_288_380_463_079_4));
        assert!(close(Real::exp(x), 2.013_752_707_470_476_6));
        assert!(close(Real::ln(x), -0.356_674_943_938_732_4));
        assert!(close(Real::sqrt(x), 0.836_660_026_534_075_5));
        assert!(close(Real::recip(x), 1.0 / 0.7));
        assert!(close(Real::powf(x, 1.5), 0.585_662_018_573_852_9));
        assert!(close(Real::powd(x, 1.5), 0.585_662_018_573_852_9));
    }

    #[test]
    fn integer_powers() {
        let x = 1.3_f64;
        let mut p = 1.0;
        for n in 0..12 {
            assert!(close(Real::powi(x, n), p), "n = {n}");
            assert!(close(Real::powi(x, -n), 1.0 / p), "n = -{n}");
            p *= x;
        }
        assert_eq!(Real::powi(0.0_f64, 0), 1.0);
        assert_eq!(Real::powi(2.0_f64, 10), 1024.0);
        assert_eq!(Real::powi(2.0_f64, -2), 0.25);
        assert_eq!(Real::powi(-3.0_f64, 3), -27.0);
    }

    #[test]
    fn generic_use() {
        let x = 0.3_f64;
        let expect = (x * 2.0 + 0.5) / 4.0 * x.sin() - x.cos() + 3.0 - 1.0 / x;
        assert!(close(poly(x), expect));
    }
}

#[cfg(all(test, feature = "dual"))]
mod dual_tests {
    use super::Real;
    use num_dual::Dual64;

    fn f<T: Real>(x: T) -> T {
        let (s, c) = x.sin_cos();
        s * c * 2.0 + x.powi(3) - x.recip() + x.powf(1.5)
    }

    #[test]
    fn derivative_through_the_trait() {
        let x = 0.4_f64;
        let d = f(Dual64::new(x, 1.0));
        let expect = 2.0 * (2.0 * x).cos() + 3.0 * x * x + 1.0 / (x * x) + 1.5 * x.sqrt();
        assert!((d.eps - expect).abs() < 1e-12);
        assert!((d.re - f(x)).abs() < 1e-15);
    }
}

/// An `f64` whose [`Real::mul_add`] is fused (`f64::mul_add`): one
/// rounding, and one instruction where the function is compiled for a CPU
/// with FMA. Everything else is `f64`'s.
///
/// The generated models' [`crate::ArmModel::control`] runs the emitted
/// `control` on `Fused` inside a function compiled with the `fma` target
/// feature when the CPU has it (detected once at run time), and on `f64`
/// otherwise; [`crate::ArmModel::control_unfused`] always takes the `f64`
/// path. Outside such a function `f64::mul_add` is a library call: `Fused`
/// is correct anywhere but fast only there.
#[cfg(feature = "std")]
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
#[repr(transparent)]
pub struct Fused(pub f64);

#[cfg(feature = "std")]
mod fused {
    use super::{Fused, Real};
    use core::ops::{Add, Div, Mul, Neg, Sub};

    macro_rules! binary {
        ($($tr:ident $f:ident $op:tt),*) => {$(
            impl $tr for Fused {
                type Output = Fused;
                #[inline]
                fn $f(self, r: Fused) -> Fused {
                    Fused(self.0 $op r.0)
                }
            }
            impl $tr<f64> for Fused {
                type Output = Fused;
                #[inline]
                fn $f(self, r: f64) -> Fused {
                    Fused(self.0 $op r)
                }
            }
        )*};
    }
    binary!(Add add +, Sub sub -, Mul mul *, Div div /);

    impl Neg for Fused {
        type Output = Fused;
        #[inline]
        fn neg(self) -> Fused {
            Fused(-self.0)
        }
    }

    impl From<f64> for Fused {
        #[inline]
        fn from(v: f64) -> Fused {
            Fused(v)
        }
    }

    macro_rules! unary {
        ($($f:ident),*) => {$(
            #[inline]
            fn $f(self) -> Self {
                Fused(Real::$f(self.0))
            }
        )*};
    }

    impl Real for Fused {
        unary!(sin, cos, tan, exp, ln, sqrt, recip);
        #[inline]
        fn sin_cos(self) -> (Self, Self) {
            let (s, c) = Real::sin_cos(self.0);
            (Fused(s), Fused(c))
        }
        #[inline]
        fn powi(self, n: i32) -> Self {
            Fused(Real::powi(self.0, n))
        }
        #[inline]
        fn powf(self, e: f64) -> Self {
            Fused(Real::powf(self.0, e))
        }
        #[inline]
        fn powd(self, e: Self) -> Self {
            Fused(Real::powd(self.0, e.0))
        }
        #[inline]
        fn mul_add(self, a: Self, b: Self) -> Self {
            Fused(f64::mul_add(self.0, a.0, b.0))
        }
    }
}

/// Whether this CPU runs fused multiply–adds (x86-64 with FMA; detected
/// once, then a load). [`crate::ArmModel::control`] takes the [`Fused`]
/// path where this is true.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[inline]
pub fn fma_available() -> bool {
    std::is_x86_feature_detected!("fma")
}

/// Whether this CPU runs fused multiply–adds: never on this target (the
/// run-time choice is made on x86-64 only).
#[cfg(not(all(feature = "std", target_arch = "x86_64")))]
#[inline]
pub fn fma_available() -> bool {
    false
}
