//! The `fj` tool as a library: the simulator ([`sim`]), the plotting
//! primitives ([`plot`]) and the paper's figures ([`figures`]);
//! `src/main.rs` is the command line on top.

pub mod figures;
pub mod plot;
pub mod sim;
