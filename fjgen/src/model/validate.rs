//! File-level validation: from the serde view of the file ([`file::RawModel`])
//! to a [`Model`], collecting every error found on the way.

use std::collections::HashMap;
use std::sync::Arc;

use toml::Spanned;

use super::chain::Chain;
use super::diag::{self, FileSpan, ModelError, SecondaryLabel};
use super::expr::{self, Expr, ExprKind, Func};
use super::file::{self, RawEntry, RawMatrix, RawModel, RawReference, RawVector};
use super::{
    ConstExpr, EvalError, Formulation, Gains, InertiaForm, LimitSource, Limits, MAX_JOINTS, Model,
    ModelOptions, ModelSpans, Reference, Scenario, SrcExpr, eval_f64,
};

/// Checks everything the file alone can tell; `Ok` only if nothing is wrong.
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

/// Names that cannot be parameters.
fn reserved_reason(name: &str) -> Option<&'static str> {
    let indexed = |prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    if name == "pi" {
        Some("`pi` is the built-in constant π")
    } else if Func::from_name(name).is_some() {
        Some("it is a function name")
    } else if indexed("q") {
        Some("`q<i>` names the link positions")
    } else if indexed("dq") {
        Some("`dq<i>` names the link velocities")
    } else if RUST_KEYWORDS.contains(&name) {
        Some("it is a Rust keyword")
    } else {
        None
    }
}

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

fn is_identifier(s: &str, upper_ok: bool) -> bool {
    let mut bytes = s.bytes();
    let Some(first) = bytes.next() else {
        return false;
    };
    let ok_first =
        first == b'_' || first.is_ascii_lowercase() || (upper_ok && first.is_ascii_uppercase());
    ok_first
        && s != "_"
        && bytes.all(|b| {
            b == b'_'
                || b.is_ascii_lowercase()
                || b.is_ascii_digit()
                || (upper_ok && b.is_ascii_uppercase())
        })
}

/// Why `name` cannot be a model's name, if it cannot (the rule of the
/// file's `name`: an identifier `[a-z_][a-z0-9_]*`, not a Rust keyword).
pub fn name_problem(name: &str) -> Option<String> {
    if RUST_KEYWORDS.contains(&name) {
        Some(format!("`{name}` is a Rust keyword"))
    } else if !is_identifier(name, false) {
        Some(format!(
            "`{name}` is not an identifier [a-z_][a-z0-9_]* (try `{}`)",
            to_identifier(name)
        ))
    } else {
        None
    }
}

/// A snake_case identifier close to `s`.
fn to_identifier(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) || out == "_" {
        out.insert(0, 'm');
        if out.len() > 1 && !out[1..].starts_with('_') {
            out.insert(1, '_');
        }
    }
    if RUST_KEYWORDS.contains(&out.as_str()) {
        out.push_str("_arm");
    }
    out
}

/// Chain models with at least this many joints build α1's dynamics by the
/// recursive Newton–Euler algorithm unless `[options] formulation` says
/// otherwise; smaller ones from the Lagrangian D, C, g (fewer operations
/// there).
pub const RECURSIVE_FROM_JOINTS: usize = 4;

/// Which symbols an expression may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Scope {
    /// Parameters, `pi`, `q1..qn`.
    Positions,
    /// Also `dq1..dqn` (only `coriolis`).
    Velocities,
    /// Parameters and `pi` only (K, J, B, limits, scenario values).
    Constants,
    /// The value of a parameter: `pi` and the parameters above it.
    Parameter,
}

pub(super) struct Validator<'a> {
    pub(super) file: &'a str,
    pub(super) source: &'a Arc<str>,
    pub(super) errors: Vec<ModelError>,
}

/// What the validator knows about the parameters.
#[derive(Default)]
pub(super) struct Params {
    /// Every declared name (also those with a bad value, to avoid cascades).
    pub(super) names: Vec<String>,
    /// Finite values.
    pub(super) values: HashMap<String, f64>,
    /// The finite values in file order (the model's parameter list).
    pub(super) ordered: Vec<(String, f64)>,
    /// While `[parameters]` is read: the names not read yet (the current
    /// one included) and where each is defined, so that a value using one
    /// is reported as such rather than as an unknown symbol. Empty after.
    pub(super) later: HashMap<String, FileSpan>,
}

impl Validator<'_> {
    pub(super) fn err(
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

        let (gains, gain_spans) = self.gains(raw.gains.get_ref());
        let (limits, torque_limits) = match raw.limits.as_ref() {
            Some(l) => self.limits(l, &params, n_sym, n),
            None => (None, None),
        };
        // Limits the file does not give come from a URDF's <limit>s.
        let (limits, torque_limits, limits_origin) = Validator::limits_with_urdf(
            chain.as_ref().and_then(Option::as_ref),
            raw.limits.as_ref(),
            limits,
            torque_limits,
        );
        let scenario = self.scenario(
            raw.scenario.get_ref(),
            n,
            limits.as_ref(),
            limits_origin.position == LimitSource::Urdf,
            &params,
        );

        let options = self.options(raw.options.as_ref(), is_chain, n.unwrap_or(0));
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
            gains,
            limits,
            torque_limits,
            limits_origin,
            scenario: scenario?,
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
        n: usize,
    ) -> Option<ModelOptions> {
        // Measured (`fj stats`, control-path ops as emitted): planar3 1 191
        // Lagrangian vs 1 509 recursive; panda (7 joints) 45 496 vs 12 242.
        let default = ModelOptions {
            explicit_partials: None,
            formulation: if is_chain && n >= RECURSIVE_FROM_JOINTS {
                Formulation::Recursive
            } else {
                Formulation::Lagrangian
            },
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
            out.formulation = match f.get_ref().as_str() {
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
            };
        }
        Some(out)
    }

    /// `[parameters]` in file order. A value is a number or a constant
    /// expression of `pi` and the parameters above it.
    fn parameters(&mut self, raw: Option<&Spanned<file::RawParameters>>) -> Params {
        let mut params = Params::default();
        let Some(raw) = raw else { return params };
        for (key, _) in &raw.get_ref().0 {
            let name = key.get_ref();
            if is_identifier(name, true) && reserved_reason(name).is_none() {
                params
                    .later
                    .entry(name.clone())
                    .or_insert_with(|| key.span());
            }
        }
        let mut seen: HashMap<&str, FileSpan> = HashMap::new();
        for (key, value) in &raw.get_ref().0 {
            let name = key.get_ref().as_str();
            if !is_identifier(name, true) {
                self.err(
                    key.span(),
                    format!("parameter name `{name}` is not an identifier"),
                    "expected [A-Za-z_][A-Za-z0-9_]*",
                )
                .with_help_mut(format!("try `{}`", to_identifier(name)));
                continue;
            }
            if let Some(why) = reserved_reason(name) {
                self.err(
                    key.span(),
                    format!("parameter name `{name}` is reserved"),
                    "reserved name",
                )
                .notes
                .push(format!("`{name}` cannot be a parameter: {why}"));
                continue;
            }
            if let Some(first) = seen.get(name) {
                let first = first.clone();
                self.err(
                    key.span(),
                    format!("parameter `{name}` is defined twice"),
                    "second definition",
                )
                .secondary
                .push(SecondaryLabel {
                    span: first,
                    message: "first defined here".to_owned(),
                });
                continue;
            }
            seen.insert(name, key.span());
            let v = self.parameter_value(name, value, &params);
            params.later.remove(name);
            params.names.push(name.to_owned());
            if let Some(v) = v {
                params.values.insert(name.to_owned(), v);
                params.ordered.push((name.to_owned(), v));
            }
        }
        params.later.clear();
        params
    }

    /// The value of parameter `name` (reported if it is not finite, or
    /// uses itself, a parameter below it or anything not constant).
    fn parameter_value(
        &mut self,
        name: &str,
        value: &Spanned<RawEntry>,
        params: &Params,
    ) -> Option<f64> {
        if let RawEntry::Number(x) = value.get_ref() {
            let x = *x;
            return self
                .finite(
                    &Spanned::new(value.span(), x),
                    &format!("parameter `{name}`"),
                )
                .then_some(x);
        }
        let src = self.parse_entry(value, name)?;
        let before = self.errors.len();
        for (used, span) in identifiers(&src.expr) {
            let Some(defined) = params.later.get(used) else {
                continue;
            };
            let at = src.file_span(span);
            if used == name {
                self.err(
                    at,
                    format!("parameter `{name}` uses itself"),
                    "a parameter cannot be defined by itself",
                )
                .with_help_mut(
                    "give a number or an expression of `pi` and the parameters above it".to_owned(),
                );
            } else {
                let line = line_of(self.source, defined.start);
                let defined = defined.clone();
                self.err(
                    at,
                    format!("parameter `{name}` uses `{used}`, which is defined below it"),
                    format!("`{used}` is defined on line {line}"),
                )
                .with_help_mut(format!(
                    "move `{used} = …` above `{name}`: a parameter may use only `pi` and the parameters above it (file order)"
                ))
                .secondary
                .push(SecondaryLabel {
                    span: defined,
                    message: format!("`{used}` is defined here"),
                });
            }
        }
        self.check_symbols(&src, name, Scope::Parameter, params, MAX_JOINTS);
        if self.errors.len() != before {
            return None;
        }
        let lookup = |n: &str| params.values.get(n).copied();
        let v = self.eval_const(&src, &lookup)?;
        if v.is_finite() {
            Some(v)
        } else {
            self.err(
                src.span.clone(),
                format!("parameter `{name}` is not finite"),
                format!("evaluates to {v}"),
            )
            .with_help_mut("a parameter it uses makes it divide by zero or overflow".to_owned());
            None
        }
    }

    /// A constant number of the file (a scenario or reference value): a
    /// TOML number or a constant expression of `pi` and the parameters.
    /// Returns the value and whether the file gave a plain number; a value
    /// that is not finite is reported as `what`.
    pub(super) fn const_value(
        &mut self,
        raw: &Spanned<RawEntry>,
        what: &str,
        field: &str,
        params: &Params,
    ) -> Option<(f64, bool)> {
        if let RawEntry::Number(x) = raw.get_ref() {
            let x = *x;
            return self
                .finite(&Spanned::new(raw.span(), x), what)
                .then_some((x, true));
        }
        let src = self.entry(raw, field, Scope::Constants, params, MAX_JOINTS)?;
        let lookup = |n: &str| params.values.get(n).copied();
        let v = self.eval_const(&src, &lookup)?;
        if v.is_finite() {
            Some((v, false))
        } else {
            self.err(
                src.span.clone(),
                format!("{what} is not finite"),
                format!("evaluates to {v}"),
            );
            None
        }
    }

    /// Reports a non-finite number; true if finite.
    fn finite(&mut self, value: &Spanned<f64>, what: &str) -> bool {
        let x = *value.get_ref();
        if x.is_finite() {
            return true;
        }
        self.err(
            value.span(),
            format!("{what} is not a finite number"),
            format!("found {x}"),
        )
        .with_help_mut("use a finite number".to_owned());
        false
    }

    /// Parses and checks one entry; `None` if it has errors (reported).
    pub(super) fn entry(
        &mut self,
        raw: &Spanned<RawEntry>,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Option<SrcExpr> {
        let src = self.parse_entry(raw, field)?;
        let before = self.errors.len();
        self.check_symbols(&src, field, scope, params, n);
        (self.errors.len() == before).then_some(src)
    }

    /// Parses one entry (a number, or an expression string) without
    /// checking its symbols; `None` if it has errors (reported).
    fn parse_entry(&mut self, raw: &Spanned<RawEntry>, field: &str) -> Option<SrcExpr> {
        let span = raw.span();
        let src = match raw.get_ref() {
            RawEntry::Number(x) => {
                let text = self.source.get(span.clone()).unwrap_or("").to_owned();
                if !x.is_finite() {
                    self.err(
                        span,
                        format!("entry of `{field}` is not a finite number"),
                        format!("found {x}"),
                    );
                    return None;
                }
                SrcExpr {
                    expr: Expr {
                        kind: ExprKind::Num(*x),
                        span: 0..text.len(),
                    },
                    text,
                    span: span.clone(),
                    content_start: Some(span.start),
                }
            }
            RawEntry::Text(text) => {
                let content_start = string_content_start(self.source, &span, text);
                match expr::parse(text) {
                    Ok(expr) => SrcExpr {
                        expr,
                        text: text.clone(),
                        span,
                        content_start,
                    },
                    Err(pe) => {
                        let tmp = SrcExpr {
                            expr: Expr {
                                kind: ExprKind::Num(0.0),
                                span: 0..0,
                            },
                            text: text.clone(),
                            span,
                            content_start,
                        };
                        let at = tmp.file_span(&pe.span);
                        let at = if at.is_empty() && content_start.is_some() {
                            // Point at one character (or the closing quote).
                            at.start..(at.start + 1).min(tmp.span.end)
                        } else {
                            at
                        };
                        let e = self.err(
                            at,
                            format!("invalid expression in `{field}`: {}", pe.message),
                            if pe.expected.is_empty() {
                                pe.message.clone()
                            } else {
                                format!("expected {}", pe.expected)
                            },
                        );
                        e.help = pe.help.clone();
                        if content_start.is_none() {
                            e.notes.push(format!("in the expression \"{text}\""));
                        }
                        return None;
                    }
                }
            }
        };
        Some(src)
    }

    fn check_symbols(
        &mut self,
        src: &SrcExpr,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) {
        let mut stack = vec![&src.expr];
        let mut found: Vec<(&str, &expr::Span)> = Vec::new();
        while let Some(e) = stack.pop() {
            match &e.kind {
                ExprKind::Num(x) => {
                    if !x.is_finite() {
                        self.err(
                            src.file_span(&e.span),
                            format!("number in `{field}` is not finite"),
                            "too large for f64",
                        );
                    }
                }
                ExprKind::Ident(name) => found.push((name, &e.span)),
                ExprKind::Neg(a) => stack.push(a),
                ExprKind::Binary(_, a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
                ExprKind::Call { arg, .. } => stack.push(arg),
            }
        }
        for (name, span) in found {
            let at = src.file_span(span);
            if name == "pi"
                || params.names.iter().any(|p| p == name)
                || params.later.contains_key(name)
            {
                continue;
            }
            let joint = joint_index(name, "q");
            let vel = joint_index(name, "dq");
            match (joint, vel, scope) {
                (Some(i), _, Scope::Positions | Scope::Velocities)
                | (_, Some(i), Scope::Velocities)
                    if (1..=n).contains(&i) => {}
                (Some(i), _, Scope::Constants | Scope::Parameter)
                | (_, Some(i), Scope::Constants | Scope::Parameter)
                    if (1..=n).contains(&i) =>
                {
                    let help = match (scope, field) {
                        (Scope::Parameter, _) => "a parameter is a constant: use numbers, `pi` and the parameters above it".to_owned(),
                        (_, "stiffness" | "actuator_inertia" | "actuator_damping") => format!(
                            "`{field}` is a constant diagonal: use numbers, parameters and `pi` only"
                        ),
                        _ => format!(
                            "`{field}` is a constant: use numbers, parameters and `pi` only"
                        ),
                    };
                    let message = match scope {
                        Scope::Parameter => {
                            format!("parameter `{field}` must be constant, but uses `{name}`")
                        }
                        _ => format!("`{field}` must be constant, but uses `{name}`"),
                    };
                    self.err(at, message, "joint variable").with_help_mut(help);
                }
                (_, Some(i), _) if (1..=n).contains(&i) => {
                    self.err(
                        at,
                        format!("link velocity `{name}` is not allowed in `{field}`"),
                        "velocity",
                    )
                    .with_help_mut(format!(
                        "only `coriolis` may use the link velocities dq1..dq{n}"
                    ));
                }
                (Some(i), _, _) | (_, Some(i), _) => {
                    let prefix = if vel.is_some() { "dq" } else { "q" };
                    let e = self.err(
                        at,
                        format!("unknown symbol `{name}`"),
                        format!(
                            "this model has {n} joint{}: {prefix}1..{prefix}{n}",
                            if n == 1 { "" } else { "s" }
                        ),
                    );
                    if prefix == "q" && (11..=10 + n).contains(&i) {
                        e.help = Some(format!(
                            "the paper's q1{} is written `q{}` here",
                            i - 10,
                            i - 10
                        ));
                    } else {
                        e.notes
                            .push(format!("`{name}` exceeds the joint count `joints = {n}`"));
                    }
                }
                _ => {
                    let mut candidates: Vec<String> = params.names.clone();
                    candidates.push("pi".to_owned());
                    if !matches!(scope, Scope::Constants | Scope::Parameter) {
                        candidates.extend((1..=n).map(|i| format!("q{i}")));
                    }
                    if scope == Scope::Velocities {
                        candidates.extend((1..=n).map(|i| format!("dq{i}")));
                    }
                    let help = diag::closest(name, candidates.iter().map(String::as_str))
                        .map(|c| format!("did you mean `{c}`?"));
                    let label = match scope {
                        Scope::Constants => "not a parameter",
                        Scope::Parameter => "not a parameter defined above",
                        _ => "not a parameter or joint variable",
                    };
                    let e = self.err(at, format!("unknown symbol `{name}`"), label);
                    e.help = help;
                    if e.help.is_none() {
                        e.help = Some(if params.names.is_empty() {
                            "declare it in a `[parameters]` table".to_owned()
                        } else {
                            format!(
                                "declare it in `[parameters]` (known: {})",
                                params.names.join(", ")
                            )
                        });
                    }
                }
            }
        }
    }

    fn vector_entries(
        &mut self,
        raw: &RawVector,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Vec<Option<SrcExpr>> {
        raw.get_ref()
            .iter()
            .map(|e| self.entry(e, field, scope, params, n))
            .collect()
    }

    fn matrix_entries(
        &mut self,
        raw: &RawMatrix,
        field: &str,
        scope: Scope,
        params: &Params,
        n: usize,
    ) -> Vec<Vec<Option<SrcExpr>>> {
        raw.get_ref()
            .iter()
            .map(|row| {
                row.get_ref()
                    .iter()
                    .map(|e| self.entry(e, field, scope, params, n))
                    .collect()
            })
            .collect()
    }

    /// The value of a constant expression. An unknown name (or a parameter
    /// with a bad value) has been reported already; anything else is
    /// reported here.
    pub(super) fn eval_const(
        &mut self,
        src: &SrcExpr,
        lookup: &impl Fn(&str) -> Option<f64>,
    ) -> Option<f64> {
        match eval_f64(&src.expr, lookup) {
            Ok(v) => Some(v),
            Err(EvalError::UnknownSymbol { .. }) => None,
            Err(e @ EvalError::TooDeep { .. }) => {
                self.err(src.span.clone(), e.to_string(), "simplify this expression");
                None
            }
        }
    }

    /// Evaluates constant entries and reports any that are not > 0.
    fn positive_constants(
        &mut self,
        entries: Vec<Option<SrcExpr>>,
        field: &str,
        symbol: &str,
        params: &Params,
    ) -> Vec<Option<ConstExpr>> {
        let lookup = |name: &str| params.values.get(name).copied();
        let mut out = Vec::with_capacity(entries.len());
        for (i, src) in entries.into_iter().enumerate() {
            let Some(src) = src else {
                out.push(None);
                continue;
            };
            let Some(value) = self.eval_const(&src, &lookup) else {
                out.push(None);
                continue;
            };
            let what = format!("`{field}` entry {} ({symbol}{})", i + 1, i + 1);
            if !value.is_finite() {
                self.err(
                    src.span.clone(),
                    format!("{what} is not finite"),
                    format!("evaluates to {value}"),
                );
                out.push(None);
            } else if value <= 0.0 {
                let label = if src.is_number() {
                    format!("found {value}")
                } else {
                    format!("evaluates to {value}")
                };
                self.err(src.span.clone(), format!("{what} must be positive"), label)
                    .with_help_mut(format!(
                        "{symbol} is a diagonal of physical constants, each > 0"
                    ));
                out.push(None);
            } else {
                out.push(Some(ConstExpr { src, value }));
            }
        }
        out
    }

    pub(super) fn vector_len<T>(
        &mut self,
        raw: &Spanned<Vec<impl Sized>>,
        entries: Vec<Option<T>>,
        n: usize,
        field: &str,
    ) -> Option<Vec<T>> {
        let len = raw.get_ref().len();
        if len != n {
            self.err(
                raw.span(),
                format!(
                    "`{field}` has {len} entr{}, expected {n}",
                    if len == 1 { "y" } else { "ies" }
                ),
                format!("expected {n} (one per joint)"),
            );
            return None;
        }
        entries.into_iter().collect()
    }

    fn inertia_shape(
        &mut self,
        raw: &RawMatrix,
        rows: Vec<Vec<Option<SrcExpr>>>,
        n: usize,
    ) -> Option<(Vec<Vec<SrcExpr>>, InertiaForm)> {
        let lens: Vec<usize> = raw.get_ref().iter().map(|r| r.get_ref().len()).collect();
        if lens.len() != n {
            self.err(
                raw.span(),
                format!(
                    "`inertia` has {} row{}, expected {n}",
                    lens.len(),
                    if lens.len() == 1 { "" } else { "s" }
                ),
                format!("expected {n} rows (one per joint)"),
            )
            .notes
            .push(shape_note(n));
            return None;
        }
        let full = lens.iter().all(|&l| l == n);
        let upper = lens.iter().enumerate().all(|(i, &l)| l == n - i);
        if !full && !upper {
            // Guess the intended form: a second row of n − 1 or a last row
            // of one entry means an upper triangle.
            let guess_upper =
                lens.get(1).is_some_and(|&l| l == n - 1) || (n > 1 && lens.last() == Some(&1));
            let (i, want) = lens
                .iter()
                .enumerate()
                .find_map(|(i, &l)| {
                    let want = if guess_upper { n - i } else { n };
                    (l != want).then_some((i, want))
                })
                .unwrap_or((0, n));
            let form = if guess_upper {
                "upper triangle"
            } else {
                "full matrix"
            };
            let found = lens
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ");
            self.err(
                raw.get_ref()[i].span(),
                format!("`inertia` is neither a full {n}×{n} matrix nor its upper triangle"),
                format!(
                    "row {} has {} entr{}, expected {want} ({form})",
                    i + 1,
                    lens[i],
                    if lens[i] == 1 { "y" } else { "ies" }
                ),
            )
            .notes
            .extend([format!("found rows of lengths {found}"), shape_note(n)]);
            return None;
        }
        let rows: Vec<Vec<SrcExpr>> = rows
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        if full {
            return Some((rows, InertiaForm::Full));
        }
        // Upper triangle: row i holds D[i][i..n].
        let mut d: Vec<Vec<Option<SrcExpr>>> = vec![vec![None; n]; n];
        for (i, row) in rows.into_iter().enumerate() {
            for (k, e) in row.into_iter().enumerate() {
                let j = i + k;
                if j != i {
                    d[j][i] = Some(e.clone());
                }
                d[i][j] = Some(e);
            }
        }
        let d = d
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        Some((d, InertiaForm::UpperTriangle))
    }

    fn full_shape(
        &mut self,
        raw: &RawMatrix,
        rows: Vec<Vec<Option<SrcExpr>>>,
        n: usize,
        field: &str,
    ) -> Option<Vec<Vec<SrcExpr>>> {
        let lens: Vec<usize> = raw.get_ref().iter().map(|r| r.get_ref().len()).collect();
        if lens.len() != n {
            self.err(
                raw.span(),
                format!(
                    "`{field}` has {} row{}, expected {n}",
                    lens.len(),
                    if lens.len() == 1 { "" } else { "s" }
                ),
                format!("expected a full {n}×{n} matrix: {n} rows of {n}"),
            );
            return None;
        }
        let mut ok = true;
        for (i, &l) in lens.iter().enumerate() {
            if l != n {
                ok = false;
                self.err(
                    raw.get_ref()[i].span(),
                    format!(
                        "row {} of `{field}` has {l} entr{}, expected {n}",
                        i + 1,
                        if l == 1 { "y" } else { "ies" }
                    ),
                    format!("expected {n} entries (a full {n}×{n} matrix)"),
                );
            }
        }
        if !ok {
            return None;
        }
        rows.into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect()
    }

    fn gains(&mut self, g: &file::RawGains) -> (Gains, Gains<FileSpan>) {
        let mut check = |v: &Spanned<f64>, name: &str| {
            let x = *v.get_ref();
            if self.finite(v, &format!("gain `{name}`")) && x <= 0.0 {
                self.err(
                    v.span(),
                    format!("gain `{name}` must be positive"),
                    format!("found {x}"),
                )
                .with_help_mut("every design constant of the law is > 0".to_owned());
            }
            x
        };
        let gains = Gains {
            lambda1: check(&g.lambda1, "lambda1"),
            kd: check(&g.kd, "kd"),
            l1: check(&g.l1, "l1"),
            k1: check(&g.k1, "k1"),
            k2: check(&g.k2, "k2"),
            l2: check(&g.l2, "l2"),
        };
        let spans = Gains {
            lambda1: g.lambda1.span(),
            kd: g.kd.span(),
            l1: g.l1.span(),
            k1: g.k1.span(),
            k2: g.k2.span(),
            l2: g.l2.span(),
        };
        (gains, spans)
    }

    /// A vector of constant numbers (numbers or constant expressions), all
    /// finite, n entries (if n is known).
    fn numbers(
        &mut self,
        raw: &RawVector,
        n: Option<usize>,
        what: &str,
        params: &Params,
    ) -> Option<Vec<f64>> {
        let mut values = Vec::with_capacity(raw.get_ref().len());
        for (i, v) in raw.get_ref().iter().enumerate() {
            let value = self.const_value(v, &format!("`{what}` entry {}", i + 1), what, params);
            values.push(value.map(|(x, _)| x));
        }
        let n = n?;
        self.vector_len(raw, values, n, what)
    }

    /// Constant entries (numbers or expressions of parameters) with their
    /// values; n entries.
    fn constant_vector(
        &mut self,
        raw: &RawVector,
        field: &str,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<Vec<f64>> {
        let entries = self.vector_entries(raw, field, Scope::Constants, params, n_sym);
        let lookup = |name: &str| params.values.get(name).copied();
        let mut values = Vec::with_capacity(entries.len());
        for src in entries {
            let value = src.and_then(|src| {
                let value = self.eval_const(&src, &lookup)?;
                if value.is_finite() {
                    Some(value)
                } else {
                    self.err(
                        src.span.clone(),
                        format!("entry of `{field}` is not finite"),
                        format!("evaluates to {value}"),
                    );
                    None
                }
            });
            values.push(value);
        }
        let n = n?;
        self.vector_len(raw, values, n, field)
    }

    /// `[limits]`: position limits (lower and upper together, lower <
    /// upper) and torque limits (finite, > 0).
    fn limits(
        &mut self,
        table: &Spanned<file::RawLimits>,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> (Option<Limits>, Option<Vec<f64>>) {
        let l = table.get_ref();
        if l.lower.is_none() && l.upper.is_none() && l.torque.is_none() {
            self.err(
                table.span(),
                "`[limits]` gives neither position limits nor torque limits",
                "expected `lower` and `upper`, or `torque`, or all three",
            );
            return (None, None);
        }
        let position = match (&l.lower, &l.upper) {
            (Some(lower_raw), Some(upper_raw)) => {
                let lower = self.constant_vector(lower_raw, "limits.lower", params, n_sym, n);
                let upper = self.constant_vector(upper_raw, "limits.upper", params, n_sym, n);
                match (lower, upper) {
                    (Some(lower), Some(upper)) => {
                        let mut ok = true;
                        for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
                            if lo >= hi {
                                ok = false;
                                self.err(
                                    lower_raw.get_ref()[i].span(),
                                    format!(
                                        "joint {}: lower limit {lo} is not below the upper limit {hi}",
                                        i + 1
                                    ),
                                    "expected lower < upper",
                                )
                                .secondary
                                .push(SecondaryLabel {
                                    span: upper_raw.get_ref()[i].span(),
                                    message: "upper limit".to_owned(),
                                });
                            }
                        }
                        ok.then_some(Limits { lower, upper })
                    }
                    _ => None,
                }
            }
            (Some(one), None) | (None, Some(one)) => {
                let (given, missing) = if l.lower.is_some() {
                    ("lower", "upper")
                } else {
                    ("upper", "lower")
                };
                self.err(
                    one.span(),
                    format!("`limits.{given}` is given without `limits.{missing}`"),
                    format!("add `{missing}` (position limits come in pairs)"),
                );
                None
            }
            (None, None) => None,
        };
        let torque = l.torque.as_ref().and_then(|raw| {
            let values = self.constant_vector(raw, "limits.torque", params, n_sym, n)?;
            let mut ok = true;
            for (i, t) in values.iter().enumerate() {
                if *t <= 0.0 {
                    ok = false;
                    self.err(
                        raw.get_ref()[i].span(),
                        format!("joint {}: torque limit {t} is not positive", i + 1),
                        "expected a limit > 0 (N·m; the torque is clamped to ±limit)",
                    );
                }
            }
            ok.then_some(values)
        });
        (position, torque)
    }

    fn scenario(
        &mut self,
        s: &file::RawScenario,
        n: Option<usize>,
        limits: Option<&Limits>,
        limits_from_urdf: bool,
        params: &Params,
    ) -> Option<Scenario> {
        let mut ok = true;
        let duration = self.const_value(
            &s.duration,
            "`scenario.duration`",
            "scenario.duration",
            params,
        );
        if let Some((d, number)) = duration
            && d <= 0.0
        {
            ok = false;
            self.err(
                s.duration.span(),
                "`scenario.duration` must be positive",
                found(d, number),
            )
            .with_help_mut("the simulated time in seconds, e.g. `duration = 10.0`".to_owned());
        }
        let q1 = self.numbers(&s.q1, n, "scenario.q1", params);
        let x1 = self.numbers(&s.x1, n, "scenario.x1", params);
        let zeros = || n.map(|n| vec![0.0; n]);
        let dq1 = match &s.dq1 {
            Some(v) => self.numbers(v, n, "scenario.dq1", params),
            None => zeros(),
        };
        let x2 = match &s.x2 {
            Some(v) => self.numbers(v, n, "scenario.x2", params),
            None => zeros(),
        };
        if let (Some(q1), Some(lim)) = (&q1, limits) {
            for (i, q) in q1.iter().enumerate() {
                let (lo, hi) = (lim.lower[i], lim.upper[i]);
                if !(lo..=hi).contains(q) {
                    ok = false;
                    let e = self.err(
                        s.q1.get_ref()[i].span(),
                        format!("initial position of joint {} is outside its limits", i + 1),
                        format!("{q} is not in [{lo}, {hi}]"),
                    );
                    if limits_from_urdf {
                        e.notes.push("the limits are the URDF's <limit lower upper>; `[limits] lower` and `upper` in the model file override them".to_owned());
                    }
                }
            }
        }
        let refs = s.reference.get_ref();
        let mut reference = Vec::with_capacity(refs.len());
        for r in refs {
            match self.reference(r, params) {
                Some(r) => reference.push(r),
                None => ok = false,
            }
        }
        if let Some(n) = n
            && refs.len() != n
        {
            ok = false;
            self.err(
                s.reference.span(),
                format!(
                    "`scenario.reference` has {} entr{}, expected {n}",
                    refs.len(),
                    if refs.len() == 1 { "y" } else { "ies" }
                ),
                format!("expected {n} references (one per joint)"),
            );
        }
        let scenario = Scenario {
            duration: duration?.0,
            q1: q1?,
            dq1: dq1?,
            x1: x1?,
            x2: x2?,
            reference,
        };
        ok.then_some(scenario)
    }

    fn reference(&mut self, r: &Spanned<RawReference>, params: &Params) -> Option<Reference> {
        const KINDS: &[(&str, &[&str], &[&str])] = &[
            ("constant", &["value"], &[]),
            ("sinusoid", &["amplitude", "omega"], &["phase", "offset"]),
            ("point_to_point", &["from", "to", "duration"], &["start"]),
        ];
        let raw = r.get_ref();
        let kind = raw.kind.get_ref().as_str();
        let Some(&(_, required, optional)) = KINDS.iter().find(|(k, ..)| *k == kind) else {
            let e = self.err(
                raw.kind.span(),
                format!("unknown reference kind `{kind}`"),
                "unknown kind",
            );
            e.help = diag::closest(kind, KINDS.iter().map(|k| k.0))
                .map(|c| format!("did you mean `{c}`?"));
            e.notes
                .push("expected one of `constant`, `sinusoid`, `point_to_point`".to_owned());
            return None;
        };
        let mut ok = true;
        let present = raw.present_fields();
        // Evaluated fields: (name, value, whether the file gave a plain number).
        let mut values: Vec<(&str, f64, bool)> = Vec::with_capacity(present.len());
        for (name, v) in &present {
            if !required.contains(name) && !optional.contains(name) {
                ok = false;
                let fields: Vec<String> = required
                    .iter()
                    .chain(optional)
                    .map(|f| format!("`{f}`"))
                    .collect();
                self.err(
                    v.span(),
                    format!("field `{name}` does not belong to a `{kind}` reference"),
                    format!("not used by `{kind}`"),
                )
                .notes
                .push(format!("a `{kind}` reference has {}", fields.join(", ")));
            } else {
                match self.const_value(v, &format!("reference field `{name}`"), name, params) {
                    Some((x, number)) => values.push((name, x, number)),
                    None => ok = false,
                }
            }
        }
        for name in required {
            if !present.iter().any(|(p, _)| p == name) {
                ok = false;
                let example = match *name {
                    "omega" => "omega = 1.0",
                    "amplitude" => "amplitude = 1.0",
                    "duration" => "duration = 2.0",
                    "from" => "from = 0.0",
                    "to" => "to = 1.0",
                    _ => "value = 0.0",
                };
                self.err(
                    r.span(),
                    format!("`{kind}` reference is missing `{name}`"),
                    format!("`{name}` is required"),
                )
                .with_help_mut(format!("add `{example}`"));
            }
        }
        let get = |f: &str| {
            values
                .iter()
                .find(|(name, ..)| *name == f)
                .map_or(0.0, |v| v.1)
        };
        if kind == "point_to_point"
            && let Some(d) = &raw.duration
            && let Some(&(_, x, number)) = values.iter().find(|(name, ..)| *name == "duration")
            && x <= 0.0
        {
            ok = false;
            self.err(
                d.span(),
                "point-to-point `duration` must be positive",
                found(x, number),
            )
            .with_help_mut("the time (s) the move takes".to_owned());
        }
        if !ok {
            return None;
        }
        let reference = match kind {
            "constant" => Reference::Constant {
                value: get("value"),
            },
            "sinusoid" => Reference::Sinusoid {
                amplitude: get("amplitude"),
                omega: get("omega"),
                phase: get("phase"),
                offset: get("offset"),
            },
            _ => Reference::PointToPoint {
                from: get("from"),
                to: get("to"),
                start: get("start"),
                duration: get("duration"),
            },
        };
        // The one validation of a reference (the controller and the
        // simulator run the same): what the checks above leave is a
        // derivative that would overflow.
        if let Err(e) = reference.validate() {
            let span = present
                .iter()
                .find(|(name, _)| *name == e.field())
                .map_or_else(|| r.span(), |(_, v)| v.span());
            self.err(
                span,
                format!("this reference cannot be tracked: {e}"),
                "the law needs q1d and its first four derivatives finite",
            );
            return None;
        }
        Some(reference)
    }
}

/// The label of a value check: `found 0` for a number as written,
/// `evaluates to 0` for an expression.
fn found(x: f64, number: bool) -> String {
    if number {
        format!("found {x}")
    } else {
        format!("evaluates to {x}")
    }
}

trait HelpMut {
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

fn shape_note(n: usize) -> String {
    let full = vec![n.to_string(); n].join(", ");
    let tri = (1..=n)
        .rev()
        .map(|l| l.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "give {n} rows of lengths {full} (full matrix), or {tri} (upper triangle: row i lists D[i][i..{n}])"
    )
}

/// Every name an expression uses, with its span in the expression text
/// (iterative: expressions may nest up to the parser's limit).
fn identifiers(e: &Expr) -> Vec<(&str, &expr::Span)> {
    let mut out = Vec::new();
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match &e.kind {
            ExprKind::Num(_) => {}
            ExprKind::Ident(name) => out.push((name.as_str(), &e.span)),
            ExprKind::Neg(a) => stack.push(a),
            ExprKind::Binary(_, a, b) => {
                stack.push(b);
                stack.push(a);
            }
            ExprKind::Call { arg, .. } => stack.push(arg),
        }
    }
    out
}

/// 1-based line of a byte offset.
fn line_of(source: &str, offset: usize) -> usize {
    source
        .get(..offset.min(source.len()))
        .map_or(1, |b| b.matches('\n').count() + 1)
}

/// `q7` → 7 for prefix "q"; `None` if not of that form.
fn joint_index(name: &str, prefix: &str) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 6 {
        return None;
    }
    digits.parse().ok()
}

/// Where the content of a TOML string starts in the file, if the file holds
/// the value verbatim (no escapes, no trimmed newline).
fn string_content_start(source: &str, span: &FileSpan, value: &str) -> Option<usize> {
    let raw = source.get(span.clone())?;
    let delim = if raw.starts_with("\"\"\"") || raw.starts_with("'''") {
        3
    } else if raw.starts_with('"') || raw.starts_with('\'') {
        1
    } else {
        return None;
    };
    if raw.len() < 2 * delim {
        return None;
    }
    let inner = raw.get(delim..raw.len() - delim)?;
    let mut offset = delim;
    let mut inner = inner;
    if delim == 3 {
        // TOML trims a newline right after the opening delimiter.
        if let Some(rest) = inner.strip_prefix("\r\n") {
            inner = rest;
            offset += 2;
        } else if let Some(rest) = inner.strip_prefix('\n') {
            inner = rest;
            offset += 1;
        }
    }
    (inner == value).then_some(span.start + offset)
}
