//! fjgen — the fj generator.
pub mod build;
pub mod dynamics;
pub mod emit;
pub mod generate;
pub mod law;
pub mod model;
pub mod sym;
pub mod trajectory_file;
