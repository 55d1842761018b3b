//! What fj did with a URDF, as lines for `fj check` and `fj new`.

use super::chain;
use super::{LimitSource, Model};

impl Model {
    /// For a chain read from a URDF, what fj did with it, one line each:
    /// the chain's ends, every joint off the chain it locked and merged
    /// (value, why that value, what it carried where), where the limits
    /// came from, and the URDF's notes. Empty for other models.
    pub fn urdf_report(&self) -> Vec<String> {
        let Some(chain::Chain {
            urdf: Some(u),
            source: chain::ChainSource::Urdf { path },
            joints,
            ..
        }) = &self.chain
        else {
            return Vec::new();
        };
        let mut out = vec![format!(
            "URDF `{path}` (robot `{}`): chain `{}` → `{}`, {} joints",
            u.robot,
            u.base,
            u.tip,
            joints.len()
        )];
        for l in &u.locked {
            out.push(locked_line(l, joints));
        }
        let source = |s: LimitSource, urdf: &str| match s {
            LimitSource::None => "none".to_owned(),
            LimitSource::ModelFile => "from the model file's [limits]".to_owned(),
            LimitSource::Urdf => format!("from the URDF ({urdf})"),
        };
        out.push(format!(
            "position limits {}; torque limits {}",
            source(self.limits_origin.position, "<limit lower upper>"),
            source(self.limits_origin.torque, "<limit effort>")
        ));
        out.extend(u.notes.iter().map(|n| format!("note: {n}")));
        out
    }
}

/// One line about a locked joint: `merged: …`.
pub fn locked_line(l: &chain::LockedJoint, joints: &[chain::ChainJoint]) -> String {
    let unit = l.kind.unit();
    let why = match &l.source {
        chain::LockSource::Zero => "the default".to_owned(),
        chain::LockSource::NearestLimit => "the nearest limit: 0 is outside them".to_owned(),
        chain::LockSource::ModelFile => "[dynamics.urdf] locked".to_owned(),
        chain::LockSource::Mimic {
            master,
            multiplier,
            offset,
        } => format!(
            "mimics `{master}` with multiplier {} and offset {}",
            short(*multiplier),
            short(*offset)
        ),
    };
    let into = joints.get(l.into).map_or(String::new(), |j| {
        format!(" into the body of joint {} `{}`", l.into + 1, j.name)
    });
    format!(
        "merged: `{}` ({}) locked at {} {unit} ({why}): link `{}` and below, {} kg,{into}",
        l.name,
        l.kind.as_str(),
        short(l.value),
        l.child_link,
        short(l.mass)
    )
}

/// A number with at most 6 significant digits, for reports (`0.04`,
/// `0.745`, `1.5708`, `2.5e-7`).
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let s = format!("{x:.5e}");
    let back: f64 = s.parse().unwrap_or(x);
    let plain = format!("{back}");
    if plain.len() <= 10 { plain } else { s }
}
