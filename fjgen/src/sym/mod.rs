//! The symbolic engine: one hash-consed expression graph (a DAG).
//!
//! # Shape
//! A [`Graph`] is a flat vector of [`Node`]s that refer only to earlier
//! nodes, so ascending [`Id`] order is a topological order. Structurally
//! equal expressions are one node (hash-consing). Nodes are constants,
//! symbols, n-ary sums and products, powers and the elementary functions
//! sin, cos, tan, exp, ln, sqrt. Subtraction is `a + (−1)·b`, division is
//! `a · b^−1`, negation is `(−1)·a`.
//!
//! # Simplification (done by every constructor)
//! Value-preserving for finite inputs wherever the original is defined:
//! - constant folding of every operation and function;
//! - `x + 0 → x`, `x · 1 → x`, `x · 0 → 0`, `x^0 → 1`, `x^1 → x`, `1^y → 1`;
//! - flattening of nested sums and products; canonical operand order (by
//!   id), so `a + b` and `b + a` are one node;
//! - collecting equal terms with their constant coefficients
//!   (`2x + 3x → 5x`, `x − x → 0`, `−(−x) → x`);
//! - collecting equal factors with constant exponents of the same sign
//!   (`x·x → x²`, `x²·x³ → x⁵`); `(x^a)^b → x^(ab)` for integer a, b;
//!   `(x·y)^n → x^n·y^n` for integer n; `ln(exp x) → x`.
//!
//! Not done (on purpose, or not yet): cancelling factors of opposite sign
//! (`x/x` stays: it is undefined at 0), distributing products over sums
//! (that is [`Graph::expand`], used for equality proofs, never for code),
//! trigonometric identities (`sin² + cos²` stays), factoring, and
//! simplifications that are only valid on part of the domain
//! (`sqrt(x²) → x`, `exp(ln x) → x`). Coefficients are collected in
//! floating point, so `0.1x + 0.2x − 0.3x` leaves a ~1e−17 coefficient.
//! Constant factors are not distributed over sums, so `s − s` for a sum `s`
//! stays `s + (−1)·s` (it is zero after [`Graph::expand`]). Sums are
//! flattened whole, so a long chain `x_{k+1} = f(x_k) + x_k` builds sums
//! with k operands: node counts stay linear but operation counts grow
//! quadratically on such chains (see `tests/sym_props.rs`).
//!
//! # Derivatives
//! Forward mode on the graph itself: [`Graph::jvp`] gives directional
//! derivatives along symbolic directions in one sweep, linear in the cone
//! of the outputs; its results are graph nodes, so they nest to any order.
//! [`Graph::partial`], [`Graph::gradient`] and [`Graph::jacobian`] are built
//! on it. [`Graph::substitute`] replaces symbols by expressions.
//!
//! # Evaluation
//! [`Tape`] flattens a cone into a straight-line program that evaluates in
//! `f64` or any num-dual number, so derivatives can be checked against
//! automatic differentiation of the same graph.

mod dag;
mod diff;
mod eval;
mod expand;
mod graph;
mod stats;
mod vector;

pub use dag::Dag;
pub use eval::Tape;
pub use expand::MAX_EXPANDED_TERMS;
pub use graph::{Func, Graph, Id, Node, Substitution};
pub use stats::{OpCounts, op_counts};

#[cfg(test)]
mod tests;
