//! Placeholders: the string `"TODO"` where a model file must give a value
//! it does not have yet (`fj new` writes them for K, J, B and, in a DH
//! template, for each link's geometry and inertia). The loader reports one
//! clear error per field instead of "unknown symbol `TODO`", with the
//! field's unit, convention and typical values.

use toml::Spanned;

use super::SrcExpr;
use super::diag::FileSpan;
use super::file::{RawEntry, RawLink, RawVector};
use super::validate::Validator;

/// What `fj new` writes where the user must supply a value.
pub const PLACEHOLDER: &str = "TODO";

/// True for the placeholder (any case, surrounding blanks allowed).
pub fn is_placeholder(e: &RawEntry) -> bool {
    matches!(e, RawEntry::Text(t) if t.trim().eq_ignore_ascii_case(PLACEHOLDER))
}

/// How K, J and B are referred to the gearbox, said once per error.
const LINK_SIDE: &str = "fj's plant is D(q) q̈ + C q̇ + g + K (q − x1) = 0, J ẍ1 + B ẋ1 + K (x1 − q) = u, everything on the LINK side of the gearbox: x1 is the motor angle divided by the gear ratio N, u the motor torque times N, so J = J_rotor·N² and B = B_motor·N², and K is the joint's torsional stiffness at the output";

impl Validator<'_> {
    /// `read(self)` unless one of the field's entries is a placeholder; then
    /// one error for the field and no entries (so no cascade).
    pub(super) fn unless_placeholder(
        &mut self,
        raw: &RawVector,
        field: &str,
        read: impl FnOnce(&mut Self) -> Vec<Option<SrcExpr>>,
    ) -> Vec<Option<SrcExpr>> {
        let entries = raw.get_ref();
        let todo: Vec<&Spanned<RawEntry>> = entries
            .iter()
            .filter(|e| is_placeholder(e.get_ref()))
            .collect();
        let Some(first) = todo.first() else {
            return read(self);
        };
        let (what, unit, typical) = match field {
            "stiffness" => (
                "K (`stiffness`, the joint springs)",
                "each joint's torsional stiffness in N·m/rad",
                "typical: 1e3–1e4 N·m/rad for the harmonic-drive joints of a 5–20 kg arm (the shipped panda assumes 1e4 on axes 1–4 and 5e3 on 5–7), 1e4–1e5 for large industrial joints, 10–100 for small hobby servos",
            ),
            "actuator_inertia" => (
                "J (`actuator_inertia`, the motors' inertia)",
                "each joint's rotor inertia referred to the link side in kg·m²",
                "J = J_rotor·N² (add the gearbox's input inertia): 3e-5 kg·m² through 100:1 is 0.3 kg·m²; typical 0.1–1 kg·m² for 100:1–160:1 harmonic drives (Franka gives 0.21–0.61 for its arm), 1e-3–1e-2 for small arms",
            ),
            _ => (
                "B (`actuator_damping`, the motors' viscous friction)",
                "each joint's viscous damping referred to the link side in N·m·s/rad",
                "B = B_motor·N²; typical 0.1–10 N·m·s/rad (the shipped panda assumes 5 on axes 1–4 and 2 on 5–7); it must be > 0",
            ),
        };
        let count = format!(
            "{} of {} entr{} still \"{PLACEHOLDER}\"",
            todo.len(),
            entries.len(),
            if entries.len() == 1 { "y" } else { "ies" }
        );
        let e = self.err(
            first.span(),
            format!("{what} is not given yet"),
            format!("{count}: give {unit}"),
        );
        e.help = Some(typical.to_owned());
        e.notes.push(LINK_SIDE.to_owned());
        vec![None; entries.len()]
    }

    /// For a DH link written with placeholders: one error naming them all.
    /// True if there were any.
    pub(super) fn link_placeholders(&mut self, l: &RawLink, i: usize) -> bool {
        let mut todo: Vec<(&str, FileSpan)> = Vec::new();
        let mut check = |name: &'static str, e: &Spanned<RawEntry>| {
            if is_placeholder(e.get_ref()) {
                todo.push((name, e.span()));
            }
        };
        check("a", &l.a);
        check("alpha", &l.alpha);
        check("d", &l.d);
        if let Some(t) = &l.theta {
            check("theta", t);
        }
        check("mass", &l.mass);
        for c in l.com.get_ref() {
            check("com", c);
        }
        let t = l.inertia.get_ref();
        for (name, e) in [("xx", &t.xx), ("yy", &t.yy)] {
            if let Some(e) = e {
                check(name, e);
            }
        }
        check("zz", &t.zz);
        for (name, e) in [("xy", &t.xy), ("xz", &t.xz), ("yz", &t.yz)] {
            if let Some(e) = e {
                check(name, e);
            }
        }
        let Some((_, first)) = todo.first().cloned() else {
            return false;
        };
        let mut fields: Vec<&str> = todo.iter().map(|(n, _)| *n).collect();
        fields.dedup();
        let e = self.err(
            first,
            format!("link {} of the DH table is not given yet", i + 1),
            format!("still \"{PLACEHOLDER}\": {}", fields.join(", ")),
        );
        e.help = Some(
            "a and d in m, alpha and theta in rad (the table's convention), mass in kg, com in m in the link frame, inertia in kg·m² about the centre of mass, axes of the link frame"
                .to_owned(),
        );
        true
    }
}
