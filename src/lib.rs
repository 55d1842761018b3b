//! The `fj` tool as a library over the simulator crate `fjsim`: the
//! plotting primitives ([`plot`]), the paper's figures ([`figures`]), the
//! experiments `fj simulate` runs ([`experiments`]), the reports of
//! `fj stats` and `fj check` ([`report`]), finding a model by name or path
//! ([`lookup`]) and the model files `fj new` writes ([`scaffold`]);
//! `src/main.rs` is the command line on top.

pub mod experiments;
pub mod figures;
pub mod lookup;
pub mod plot;
pub mod report;
pub mod scaffold;
pub mod trajectory_file;
