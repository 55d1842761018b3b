//! How the emitted code writes constants: by the module's names where a
//! literal is one of them ([`NamedConstants`]), by `core::f64::consts`
//! names where it equals one, else as the shortest round-trip literal.

use std::collections::BTreeMap;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{ToTokens, quote};

/// Constants of the emitted module that literals are written as: a
/// literal whose magnitude equals one entry bit for bit is written by that
/// entry's name (`x * K_INV[0]` for `x * 0.1`). Entries whose values
/// collide with each other are left out (the literal could mean either),
/// and so are plain numbers (integers and multiples of 1/16), which too
/// often are a coefficient of the algebra rather than the quantity.
#[derive(Clone, Debug, Default)]
pub struct NamedConstants {
    by_bits: BTreeMap<u64, Option<TokenStream>>,
}

impl NamedConstants {
    /// Adds `name` for `value` (its magnitude); see the type's documentation.
    pub fn add(&mut self, value: f64, name: TokenStream) {
        let v = value.abs();
        if !v.is_finite() || v == 0.0 || (v * 16.0).fract() == 0.0 {
            return;
        }
        self.by_bits
            .entry(v.to_bits())
            .and_modify(|e| {
                if e.as_ref().map(ToString::to_string) != Some(name.to_string()) {
                    *e = None;
                }
            })
            .or_insert(Some(name));
    }

    /// The name of a non-negative constant, if it has one.
    pub(super) fn name_of(&self, v: f64) -> Option<&TokenStream> {
        self.by_bits.get(&v.to_bits()).and_then(Option::as_ref)
    }
}

/// True when `v` is within 1e-3 (relative) of a `core::f64::consts` value
/// without being it: what `clippy::approx_constant` may flag.
pub fn is_near_named(v: f64) -> bool {
    NAMED
        .iter()
        .any(|(c, _)| v != *c && ((v - c) / c).abs() < 1e-3)
}

/// Named constants of `core::f64::consts`, written by name when a constant equals one exactly.
const NAMED: [(f64, &str); 19] = {
    use std::f64::consts::*;
    [
        (PI, "PI"),
        (TAU, "TAU"),
        (FRAC_PI_2, "FRAC_PI_2"),
        (FRAC_PI_3, "FRAC_PI_3"),
        (FRAC_PI_4, "FRAC_PI_4"),
        (FRAC_PI_6, "FRAC_PI_6"),
        (FRAC_PI_8, "FRAC_PI_8"),
        (FRAC_1_PI, "FRAC_1_PI"),
        (FRAC_2_PI, "FRAC_2_PI"),
        (FRAC_2_SQRT_PI, "FRAC_2_SQRT_PI"),
        (SQRT_2, "SQRT_2"),
        (FRAC_1_SQRT_2, "FRAC_1_SQRT_2"),
        (E, "E"),
        (LN_2, "LN_2"),
        (LN_10, "LN_10"),
        (LOG2_E, "LOG2_E"),
        (LOG10_E, "LOG10_E"),
        (LOG2_10, "LOG2_10"),
        (LOG10_2, "LOG10_2"),
    ]
};

/// Tokens of a non-negative (or NaN) `f64`: shortest round-trip literal
/// (`{:?}`), `_f64`-suffixed when asked; named and non-finite constants by path.
pub(super) fn f64_tokens(v: f64, suffixed: bool) -> TokenStream {
    if v.is_nan() {
        return quote!(f64::NAN);
    }
    if v == f64::INFINITY {
        return quote!(f64::INFINITY);
    }
    if v == f64::NEG_INFINITY {
        return quote!(f64::NEG_INFINITY);
    }
    if let Some((_, name)) = NAMED.iter().find(|(c, _)| c.to_bits() == v.to_bits()) {
        let name = Ident::new(name, Span::call_site());
        return quote!(core::f64::consts::#name);
    }
    let text = if suffixed {
        format!("{v:?}_f64")
    } else {
        format!("{v:?}")
    };
    text.parse::<Literal>()
        .expect("Debug of a finite f64 is a float literal")
        .to_token_stream()
}
