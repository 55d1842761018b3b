//! File-level validation: from the serde view of the file ([`file::RawModel`])
//! to a [`Model`], collecting every error found on the way. This module
//! assembles the model and checks its top-level tables; its children check
//! names, parameters, expression entries, matrix and vector shapes, limits,
//! the drive and the scenario. The `[dynamics.chain]` and `[dynamics.urdf]` tables
//! are read in [`super::dh`] and [`super::urdf`].

mod drive;
mod entries;
mod limits;
mod names;
mod parameters;
mod scenario;
mod shapes;
mod waypoints;

use std::collections::HashMap;
use std::sync::Arc;

use toml::Spanned;

use super::chain::Chain;
use super::diag::{FileSpan, ModelError, SecondaryLabel};
use super::file::{self, RawMatrix, RawModel, RawVector};
use super::{
    Formulation, Gains, InertiaForm, LimitSource, MAX_JOINTS, Model, ModelOptions, ModelSpans,
};

pub use names::name_problem;
use names::{RUST_KEYWORDS, is_identifier, to_identifier};

pub(super) fn validate(
    file: &str,
    source: &Arc<str>,
    raw: RawModel,
) -> Result<Model, Vec<ModelError>> {
    let mut v = Validator {
        file,
        source,
        errors: Vec::new(),
    };
    let model = v.model(raw);
    match model {
        Some(model) if v.errors.is_empty() => Ok(model),
        // A `None` always comes with an error; keep one just in case.
        _ if v.errors.is_empty() => Err(vec![ModelError::new(
            file,
            source.clone(),
            0..0,
            "invalid model file",
            "",
        )]),
        _ => Err(v.errors),
    }
}

/// `fj new` writes `[options] explicit_partials = false` for arms of at
/// least this many joints: the explicit partials grow much faster than the
/// control path (planar3's take 5 000 operations, a six-joint arm's
/// 113 000), and building them only to find them over
/// [`crate::generate::AUTO_PARTIALS_MAX_OPS`] costs time.
pub const PARTIALS_OFF_FROM_JOINTS: usize = 4;

/// Which symbols an expression may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::model) enum Scope {
    /// Parameters, `pi`, `q1..qn`.
    Positions,
    /// Also `dq1..dqn` (only `coriolis`).
    Velocities,
    /// Parameters and `pi` only (K, J, B, limits, scenario values).
    Constants,
    /// The value of a parameter: `pi` and the parameters above it.
    Parameter,
}

pub(in crate::model) struct Validator<'a> {
    pub(in crate::model) file: &'a str,
    pub(in crate::model) source: &'a Arc<str>,
    pub(in crate::model) errors: Vec<ModelError>,
}

/// What the validator knows about the parameters.
#[derive(Default)]
pub(in crate::model) struct Params {
    /// Every declared name (also those with a bad value, to avoid cascades).
    pub(in crate::model) names: Vec<String>,
    /// Finite values.
    pub(in crate::model) values: HashMap<String, f64>,
    /// The finite values in file order (the model's parameter list).
    pub(in crate::model) ordered: Vec<(String, f64)>,
    /// While `[parameters]` is read: the names not read yet (the current
    /// one included) and where each is defined, so that a value using one
    /// is reported as such rather than as an unknown symbol. Empty after.
    pub(in crate::model) later: HashMap<String, FileSpan>,
}

impl Validator<'_> {
    pub(in crate::model) fn err(
        &mut self,
        span: FileSpan,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> &mut ModelError {
        self.errors.push(ModelError::new(
            self.file,
            self.source.clone(),
            span,
            message,
            label,
        ));
        self.errors.last_mut().expect("just pushed")
    }

    fn model(&mut self, raw: RawModel) -> Option<Model> {
        // Name.
        let name = raw.name.get_ref().clone();
        if !is_identifier(&name, false) || RUST_KEYWORDS.contains(&name.as_str()) {
            let why = if RUST_KEYWORDS.contains(&name.as_str()) {
                "is a Rust keyword"
            } else {
                "is not an identifier"
            };
            let suggestion = to_identifier(&name);
            self.err(
                raw.name.span(),
                format!("model name `{name}` {why}"),
                "expected [a-z_][a-z0-9_]*",
            )
            .with_help_mut(format!("try `name = \"{suggestion}\"`"))
            .notes
            .push("the name becomes a Rust module name".to_owned());
        }

        // Joint count.
        let joints = *raw.joints.get_ref();
        let n = usize::try_from(joints)
            .ok()
            .filter(|n| (1..=MAX_JOINTS).contains(n));
        if n.is_none() {
            self.err(
                raw.joints.span(),
                format!("`joints` must be between 1 and {MAX_JOINTS}"),
                format!("found {joints}"),
            );
        }
        // Symbols are checked against the largest arm if the count is bad.
        let n_sym = n.unwrap_or(MAX_JOINTS);

        let params = self.parameters(raw.parameters.as_ref());

        // Dynamics.
        let dynamics_span = raw.dynamics.span();
        let dy = raw.dynamics.into_inner();
        // Exactly one description of the rigid arm: D and g, a chain, or a URDF.
        let chain = self.rigid_source(&dy, dynamics_span.clone(), &params, n);
        let empty_matrix: RawMatrix = Spanned::new(dynamics_span.clone(), Vec::new());
        let empty_vector: RawVector = Spanned::new(dynamics_span.clone(), Vec::new());
        let raw_inertia = dy.inertia.as_ref().unwrap_or(&empty_matrix);
        let raw_gravity = dy.gravity.as_ref().unwrap_or(&empty_vector);
        let inertia_span = match &chain {
            Some(Some(c)) => c.span.clone(),
            _ => raw_inertia.span(),
        };
        let inertia_rows =
            self.matrix_entries(raw_inertia, "inertia", Scope::Positions, &params, n_sym);
        let gravity = self.vector_entries(raw_gravity, "gravity", Scope::Positions, &params, n_sym);
        let coriolis = dy
            .coriolis
            .as_ref()
            .map(|c| self.matrix_entries(c, "coriolis", Scope::Velocities, &params, n_sym));
        // A "TODO" placeholder (as `fj new` writes) is reported once per
        // field, not parsed as an unknown symbol.
        let stiffness = self.unless_placeholder(&dy.stiffness, "stiffness", |v| {
            v.vector_entries(&dy.stiffness, "stiffness", Scope::Constants, &params, n_sym)
        });
        let act_inertia = self.unless_placeholder(&dy.actuator_inertia, "actuator_inertia", |v| {
            v.vector_entries(
                &dy.actuator_inertia,
                "actuator_inertia",
                Scope::Constants,
                &params,
                n_sym,
            )
        });
        let act_damping = self.unless_placeholder(&dy.actuator_damping, "actuator_damping", |v| {
            v.vector_entries(
                &dy.actuator_damping,
                "actuator_damping",
                Scope::Constants,
                &params,
                n_sym,
            )
        });
        let stiffness = self.positive_constants(stiffness, "stiffness", "K", &params);
        let act_inertia = self.positive_constants(act_inertia, "actuator_inertia", "J", &params);
        let act_damping = self.positive_constants(act_damping, "actuator_damping", "B", &params);

        let mut inertia = None;
        let mut coriolis_full = None;
        let mut gravity_ok = None;
        let (mut k_ok, mut j_ok, mut b_ok) = (None, None, None);
        let is_chain = matches!(chain, Some(Some(_)));
        if let Some(n) = n {
            if is_chain || chain.is_none() {
                // a chain (or a broken one, already reported): no D, g given
                inertia = Some((Vec::new(), InertiaForm::Full));
                gravity_ok = Some(Vec::new());
            } else {
                inertia = self.inertia_shape(raw_inertia, inertia_rows, n);
                gravity_ok = self.vector_len(raw_gravity, gravity, n, "gravity");
            }
            if let Some(c) = dy.coriolis.as_ref().zip(coriolis) {
                coriolis_full = self.full_shape(c.0, c.1, n, "coriolis").map(Some);
            } else {
                coriolis_full = Some(None);
            }
            k_ok = self.vector_len(&dy.stiffness, stiffness, n, "stiffness");
            j_ok = self.vector_len(&dy.actuator_inertia, act_inertia, n, "actuator_inertia");
            b_ok = self.vector_len(&dy.actuator_damping, act_damping, n, "actuator_damping");
        }

        let (gains, gain_spans) = self.gains(raw.gains.get_ref(), n);
        let mut presets = Some(Vec::new());
        for (name, g) in raw.presets.iter().flat_map(|p| p.get_ref()) {
            let (preset, _) = self.gains(g.get_ref(), n);
            match (preset, presets.as_mut()) {
                (Some(preset), Some(list)) => list.push((name.clone(), preset)),
                _ => presets = None,
            }
        }
        let (limits, torque_limits, motion_limits) = match raw.limits.as_ref() {
            Some(l) => self.limits(l, &params, n_sym, n),
            None => (None, None, None),
        };
        // Limits the file does not give come from a URDF's <limit>s.
        let (limits, torque_limits, limits_origin) = Validator::limits_with_urdf(
            chain.as_ref().and_then(Option::as_ref),
            raw.limits.as_ref(),
            limits,
            torque_limits,
        );
        let drive = match raw.drive.as_ref() {
            Some(d) => self.drive(d, &params, n_sym, n).map(Some),
            None => Some(None),
        };
        let scenario = self.scenario(
            &raw.scenario,
            n,
            limits.as_ref(),
            limits_origin.position == LimitSource::Urdf,
            &params,
        );

        let options = self.options(raw.options.as_ref(), is_chain);
        let description = raw.description.map(Spanned::into_inner);
        let spans = ModelSpans {
            name: raw.name.span(),
            joints: raw.joints.span(),
            parameters: raw
                .parameters
                .as_ref()
                .map(|p| p.get_ref().0.iter().map(|(k, _)| k.span()).collect())
                .unwrap_or_default(),
            inertia: inertia_span,
            gravity: match &chain {
                Some(Some(c)) => c.span.clone(),
                _ => raw_gravity.span(),
            },
            coriolis: dy.coriolis.as_ref().map(Spanned::span),
            stiffness: dy.stiffness.span(),
            actuator_inertia: dy.actuator_inertia.span(),
            actuator_damping: dy.actuator_damping.span(),
            gains: gain_spans,
        };
        let (inertia, inertia_form) = inertia?;
        let scenario = scenario?;
        Some(Model {
            name,
            description,
            n: n?,
            parameters: params.ordered,
            inertia,
            inertia_form,
            gravity: gravity_ok?,
            chain: chain?,
            coriolis: coriolis_full?,
            stiffness: k_ok?,
            actuator_inertia: j_ok?,
            actuator_damping: b_ok?,
            gains: gains?,
            presets: presets?,
            limits,
            torque_limits,
            limits_origin,
            motion_limits,
            drive: drive?,
            scenario: scenario.0,
            waypoints: scenario.1,
            options: options?,
            spans,
            file: self.file.to_owned(),
            source: self.source.clone(),
        })
    }

    /// Which description of the rigid arm the file gives. `None`: a problem
    /// (reported); `Some(None)`: explicit `inertia` and `gravity`;
    /// `Some(Some(chain))`: a DH chain or a URDF.
    fn rigid_source(
        &mut self,
        dy: &file::RawDynamics,
        dynamics_span: FileSpan,
        params: &Params,
        n: Option<usize>,
    ) -> Option<Option<Chain>> {
        let explicit: Vec<(&str, FileSpan)> = [
            ("inertia", dy.inertia.as_ref().map(Spanned::span)),
            ("gravity", dy.gravity.as_ref().map(Spanned::span)),
            ("coriolis", dy.coriolis.as_ref().map(Spanned::span)),
        ]
        .into_iter()
        .filter_map(|(k, s)| s.map(|s| (k, s)))
        .collect();
        let derived: Vec<(&str, FileSpan)> = [
            ("chain", dy.chain.as_ref().map(Spanned::span)),
            ("urdf", dy.urdf.as_ref().map(Spanned::span)),
        ]
        .into_iter()
        .filter_map(|(k, s)| s.map(|s| (k, s)))
        .collect();
        const HELP: &str = "give either `inertia` and `gravity` (and optionally `coriolis`), or a [dynamics.chain] table, or a [dynamics.urdf] table";
        if derived.len() > 1 {
            self.err(
                derived[1].1.clone(),
                "[dynamics] has both a `chain` and a `urdf` description of the arm",
                "second description",
            )
            .with_help_mut(HELP.to_owned());
            return None;
        }
        if let Some((which, span)) = derived.first() {
            if let Some((key, at)) = explicit.first() {
                self.err(
                    at.clone(),
                    format!("`{key}` cannot be given together with [dynamics.{which}]"),
                    format!("D, g and C are derived from the {which}"),
                )
                .with_help_mut(HELP.to_owned())
                .secondary
                .push(SecondaryLabel {
                    span: span.clone(),
                    message: format!("the {which} is here"),
                });
                return None;
            }
            let chain = if let Some(c) = &dy.chain {
                self.chain(c, params, n)
            } else if let Some(u) = &dy.urdf {
                self.urdf(u, params, n)
            } else {
                None
            };
            return chain.map(Some);
        }
        for key in ["inertia", "gravity"] {
            if !explicit.iter().any(|(k, _)| *k == key) {
                let at = header_span(self.source, &dynamics_span, "dynamics");
                let e = self.err(
                    at,
                    format!("missing field `{key}`"),
                    format!("`{key}` is required in this table"),
                );
                e.help = Some(HELP.to_owned());
                e.notes
                    .push("see docs/model-format.md for the fields of each table".to_owned());
                return None;
            }
        }
        Some(None)
    }

    fn options(
        &mut self,
        raw: Option<&Spanned<file::RawOptions>>,
        is_chain: bool,
    ) -> Option<ModelOptions> {
        let default = ModelOptions {
            explicit_partials: None,
            formulation: None,
        };
        let Some(raw) = raw else {
            return Some(default);
        };
        let o = raw.get_ref();
        let mut out = default;
        if let Some(e) = &o.explicit_partials {
            out.explicit_partials = Some(*e.get_ref());
        }
        if let Some(f) = &o.formulation {
            out.formulation = Some(match f.get_ref().as_str() {
                "recursive" if is_chain => Formulation::Recursive,
                "recursive" => {
                    self.err(
                        f.span(),
                        "`formulation = \"recursive\"` needs a [dynamics.chain] or [dynamics.urdf]",
                        "this model gives D and g as expressions",
                    );
                    return None;
                }
                "lagrangian" => Formulation::Lagrangian,
                other => {
                    self.err(
                        f.span(),
                        format!("unknown formulation `{other}`"),
                        "expected \"recursive\" or \"lagrangian\"",
                    );
                    return None;
                }
            });
        }
        Some(out)
    }

    /// The gains, one value per joint (a number in the file means the same
    /// on every joint); `None` if one is bad (reported) or the joint count
    /// is. The spans point at each gain's value as written.
    fn gains(
        &mut self,
        g: &file::RawGains,
        n: Option<usize>,
    ) -> (Option<Gains<Vec<f64>>>, Gains<FileSpan>) {
        let ok = std::cell::Cell::new(true);
        let one = |this: &mut Self, v: &Spanned<f64>, name: &str| {
            let x = *v.get_ref();
            if !this.finite(v, &format!("gain `{name}`")) {
                ok.set(false);
            } else if x <= 0.0 {
                ok.set(false);
                this.err(
                    v.span(),
                    format!("gain `{name}` must be positive"),
                    format!("found {x}"),
                )
                .with_help_mut("every design constant of the law is > 0".to_owned());
            }
            x
        };
        let gain = |this: &mut Self, raw: &Spanned<file::RawGain>, name: &str| -> Vec<f64> {
            match raw.get_ref() {
                file::RawGain::One(x) => {
                    let x = one(this, &Spanned::new(raw.span(), *x), name);
                    vec![x; n.unwrap_or(0)]
                }
                file::RawGain::PerJoint(values) => {
                    let out: Vec<f64> = values.iter().map(|v| one(this, v, name)).collect();
                    if let Some(n) = n
                        && out.len() != n
                    {
                        ok.set(false);
                        this.err(
                            raw.span(),
                            format!(
                                "gain `{name}` has {} values, the arm has {n} joints",
                                out.len()
                            ),
                            format!("expected {n} values"),
                        )
                        .with_help_mut(format!(
                            "give one value per joint, or one number for every joint (`{name} = {}`)",
                            out.first().copied().unwrap_or(1.0)
                        ));
                    }
                    out
                }
            }
        };
        let gains = Gains {
            lambda1: gain(self, &g.lambda1, "lambda1"),
            kd: gain(self, &g.kd, "kd"),
            l1: gain(self, &g.l1, "l1"),
            k1: gain(self, &g.k1, "k1"),
            k2: gain(self, &g.k2, "k2"),
            l2: gain(self, &g.l2, "l2"),
        };
        let spans = Gains {
            lambda1: g.lambda1.span(),
            kd: g.kd.span(),
            l1: g.l1.span(),
            k1: g.k1.span(),
            k2: g.k2.span(),
            l2: g.l2.span(),
        };
        ((ok.get() && n.is_some()).then_some(gains), spans)
    }
}

pub(in crate::model) trait HelpMut {
    fn with_help_mut(&mut self, help: String) -> &mut Self;
}

impl HelpMut for ModelError {
    fn with_help_mut(&mut self, help: String) -> &mut Self {
        self.help = Some(help);
        self
    }
}

/// The `[name]` header of a table whose value spans `span` (the span
/// itself if the header is not found before it).
fn header_span(source: &str, span: &FileSpan, name: &str) -> FileSpan {
    let header = format!("[{name}]");
    match source.get(..span.start.min(source.len()) + header.len()) {
        Some(before) => match before.rfind(&header) {
            Some(i) => i..i + header.len(),
            None => span.clone(),
        },
        None => source
            .find(&header)
            .map_or(span.clone(), |i| i..i + header.len()),
    }
}
