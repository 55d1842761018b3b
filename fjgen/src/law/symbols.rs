//! What each symbol of the law's graph stands for, so that emitted code
//! reads it from the right place (`x.q1[0]`, `gains.kd[1]`, `dq1[0]`)
//! without taking its name apart.

use fjcore::Gains;

use super::{GAIN_NAMES, INPUT_NAMES, Inputs};
use crate::sym::{Graph, Id};

/// One symbol of the law's graph, by the vector and joint it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SymbolRef {
    /// Joint `joint` of the law input `INPUT_NAMES[input]` (`q1_0`,
    /// `q1d_dot_1`, …): a field of [`fjcore::LawInputs`].
    Input {
        /// Index into [`INPUT_NAMES`].
        input: usize,
        /// The joint, from 0.
        joint: usize,
    },
    /// Joint `joint` of the gain `GAIN_NAMES[gain]` (`kd_1`, …): a field
    /// of [`fjcore::Gains`].
    Gain {
        /// Index into [`GAIN_NAMES`].
        gain: usize,
        /// The joint, from 0.
        joint: usize,
    },
    /// Joint `joint` of the link velocity q̇1 that C(q1, q̇1) reads
    /// (`dq1_0`, …); not an input of the law, which reads C at q̂̇1.
    LinkVelocity {
        /// The joint, from 0.
        joint: usize,
    },
}

impl SymbolRef {
    /// The name of the vector the symbol is an entry of: the input's
    /// ([`INPUT_NAMES`]), the gain's ([`GAIN_NAMES`]) or `dq1`.
    pub fn vector(self) -> &'static str {
        match self {
            SymbolRef::Input { input, .. } => INPUT_NAMES[input],
            SymbolRef::Gain { gain, .. } => GAIN_NAMES[gain],
            SymbolRef::LinkVelocity { .. } => "dq1",
        }
    }

    /// The joint, from 0.
    pub fn joint(self) -> usize {
        match self {
            SymbolRef::Input { joint, .. }
            | SymbolRef::Gain { joint, .. }
            | SymbolRef::LinkVelocity { joint } => joint,
        }
    }
}

/// The law's symbols by symbol index ([`crate::sym::Node::Sym`]): entry
/// `s` says what symbol `s` of `g` stands for, `None` for a symbol that is
/// none of the law's inputs, gains or link velocities.
pub(super) fn symbol_refs(
    g: &Graph,
    inputs: &Inputs,
    gains: &Gains<Vec<Id>>,
    dq1: &[Id],
) -> Vec<Option<SymbolRef>> {
    let mut refs = vec![None; g.symbol_count()];
    let mut mark = |ids: &[Id], at: &dyn Fn(usize) -> SymbolRef| {
        for (joint, &id) in ids.iter().enumerate() {
            if let Some(s) = g.symbol_of(id) {
                refs[s as usize] = Some(at(joint));
            }
        }
    };
    // `fields()` is in INPUT_NAMES order, `to_array()` in GAIN_NAMES order.
    for (input, (_, ids)) in inputs.fields().into_iter().enumerate() {
        mark(ids, &|joint| SymbolRef::Input { input, joint });
    }
    for (gain, ids) in gains.as_ref::<[Id]>().to_array().into_iter().enumerate() {
        mark(ids, &|joint| SymbolRef::Gain { gain, joint });
    }
    mark(dq1, &|joint| SymbolRef::LinkVelocity { joint });
    refs
}
