//! fjgen — the fj generator.
pub mod sym;
