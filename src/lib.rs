//! The `fj` tool as a library: the simulator ([`sim`]), the plotting
//! primitives ([`plot`]), the paper's figures ([`figures`]), the gain
//! analysis of `fj check` ([`check`]) and the model files `fj new`
//! writes ([`scaffold`]);
//! `src/main.rs` is the command line on top.

pub mod check;
pub mod figures;
pub mod plot;
pub mod scaffold;
pub mod sim;
