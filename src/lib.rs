//! The `fj` tool as a library: the simulator ([`sim`]), the plotting
//! primitives ([`plot`]), the paper's figures ([`figures`]), the gain
//! analysis of `fj check` ([`check`]), the experiments `fj simulate`
//! runs ([`experiments`]), the reports of `fj stats` and `fj check`
//! ([`report`]), finding a model by name or path ([`lookup`]) and the
//! model files `fj new` writes ([`scaffold`]); `src/main.rs` is the
//! command line on top.

pub mod check;
pub mod experiments;
pub mod figures;
pub mod lookup;
pub mod plot;
pub mod report;
pub mod scaffold;
pub mod sim;
pub mod tune;
