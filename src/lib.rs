//! The `fj` tool as a library: the simulator ([`sim`]), the plotting
//! primitives ([`plot`]), the paper's figures ([`figures`]) and the gain
//! analysis of `fj check` ([`certify`]);
//! `src/main.rs` is the command line on top.

pub mod certify;
pub mod figures;
pub mod plot;
pub mod sim;
