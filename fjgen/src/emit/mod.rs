//! The emission stage: the law on the graph → the Rust module of one model.
//!
//! - [`table`]: the one table of emitted law functions (name, equation,
//!   formula, outputs), which also yields the partial-argument lists;
//! - [`module`]: the module template — constants, the functions of the
//!   table, the `ArmModel` impl (a macro of `fjctrl`, next to the trait);
//! - [`dag`]: each function's cone copied out of the canonical graph into
//!   an [`EmitDag`] of its own, which [`passes`] rewrite to fewer operations;
//! - [`function`]: one function as straight-line `let`s ([`emit_fn`]),
//!   printed with prettyplease ([`pretty`]); `expr` writes expressions
//!   with exactly the parentheses Rust's precedence needs.
//!
//! # What the emitted code looks like
//! Straight-line, allocation-free code over a scalar type (a generic
//! `T: Real` or plain `f64`):
//!
//! - the law's named quantities keep the paper's names, per joint from 0:
//!   `let e1_0 = …;`, `let r1_hat_1 = …;`, `let z2_0 = …;`;
//! - every other node used more than once in the cone (or an output that
//!   is also used inside it) is computed once, as `let tK = …;`, in
//!   ascending id (topological) order, K counting the `let`s of the
//!   function from 0; a node whose inlined text would nest deeper than
//!   [`MAX_INLINE_DEPTH`] is bound too, so no line grows without bound; the
//!   negation of a name or symbol is never bound (it is free, and mostly
//!   absorbed: `a - x`);
//! - single-use nodes are inlined into their user; symbols are read through
//!   the caller's `symbol` callback at every use (they are field reads);
//! - when both `sin a` and `cos a` occur, they are computed together:
//!   `let (sK, cK) = a.sin_cos();`;
//! - sums with negative coefficients are differences (`a - b * 2.0 + 3.0`,
//!   constant last); every inlined product after a sum's first term is
//!   added by `Real::mul_add`, its coefficient or last factor as the
//!   multiplier: `a + b * c - d * 2.0` is
//!   `d.mul_add(-T::from(2.0), b.mul_add(c, a))` (for `f64` the same
//!   roundings as the sum written out; fused on `fjctrl::real::Fused`);
//!   products keep their constant as a trailing factor
//!   (`x * 2.5`: the scalar on the left, so `Mul<f64>` applies), negative
//!   constant powers go to a denominator (`a * b / (c * d)`), `x^-1` alone
//!   is `x.recip()`; a coefficient −1 is a negation;
//! - powers: `x * x` for a square of a name, `x.powi(n)` for other integer
//!   exponents, `x.sqrt()` for ½, `x.powf(e)` for other constants,
//!   `x.powd(e)` for a symbolic exponent; functions are method calls;
//! - constants: by the module's name where one matches exactly
//!   ([`NamedConstants`]: `K_INV[0]`, a model-file parameter `A5`), else a
//!   literal; standing alone `<scalar>::from(c)` (a suffixed `f64` literal
//!   when the scalar is `f64`); equal to one of `core::f64::consts`, by that
//!   name; non-finite ones are `f64::NAN`, `f64::INFINITY`, `f64::NEG_INFINITY`;
//! - attributes: a parameter the function does not read is `_name`; a
//!   function that writes a literal near π & co. (a model value, not an
//!   approximation) allows `clippy::approx_constant`, and only it.
//!
//! The output is deterministic: the same graph and spec give byte-identical
//! text. Floating-point results agree with [`crate::sym::Tape`] to rounding,
//! not bit for bit: the emitted code divides where the graph multiplies by
//! a reciprocal, and it writes constant factors last.

mod constants;
pub mod dag;
mod expr;
pub mod function;
pub mod module;
pub mod passes;
pub mod table;

#[cfg(test)]
mod tests;

pub use constants::{NamedConstants, is_near_named};
pub use dag::{EmitDag, Rewrite};
pub use function::{
    FnSpec, FnStats, LET_BLOCK, MAX_FLAT_LETS, MAX_INLINE_DEPTH, Shape, emit_fn, fn_stats, pretty,
};
