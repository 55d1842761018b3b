//! Model files: the TOML format of `models/*.toml` (see `docs/model-format.md`),
//! its expressions, and every check that needs only the file itself.
//!
//! [`load`] / [`parse_str`] read a file into a validated [`Model`], or report
//! every problem found ([`ModelErrors`]), each pointing at `file:line:col`.
//! Physical checks (D symmetric and positive definite, C of Christoffel
//! form) live with the dynamics; they report through [`Model::error`] so
//! their errors point into the same file.

pub mod chain;
pub mod diag;
pub mod expr;
pub mod file;
mod kinematic;
pub mod placeholder;
mod validate;

use std::path::Path;
use std::sync::Arc;

pub use diag::{FileSpan, ModelError, ModelErrors, SecondaryLabel};
use expr::{Expr, ExprKind};
pub use expr::{EvalError, eval_f64};
pub use kinematic::{toml_key, toml_string};
pub use validate::{RECURSIVE_FROM_JOINTS, name_problem};

/// Most joints a model may have.
pub const MAX_JOINTS: usize = 7;

/// An expression of the file together with where it came from, so that an
/// error about any part of it can point at the right bytes of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct SrcExpr {
    /// The parsed expression; its spans are byte ranges within [`Self::text`].
    pub expr: Expr,
    /// The expression text (the string's value, or the number as written).
    pub text: String,
    /// The whole value in the file, quotes included.
    pub span: FileSpan,
    /// File offset of `text[0]`, when the file holds `text` verbatim (no
    /// escapes); `None` maps every sub-span to [`Self::span`].
    pub content_start: Option<usize>,
}

impl SrcExpr {
    /// Maps a span within [`Self::text`] (e.g. `expr.span` of a sub-expression)
    /// to a span in the file.
    pub fn file_span(&self, expr_span: &expr::Span) -> FileSpan {
        match self.content_start {
            Some(c) => {
                let end = self.span.end;
                let s = (c + expr_span.start).min(end);
                let e = (c + expr_span.end).clamp(s, end);
                s..e
            }
            None => self.span.clone(),
        }
    }

    /// True if the file gave a plain number rather than an expression string.
    pub fn is_number(&self) -> bool {
        self.content_start == Some(self.span.start) && matches!(self.expr.kind, ExprKind::Num(_))
    }
}

/// A constant entry (stiffness, actuator inertia or damping): its expression
/// and its value with the file's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstExpr {
    pub src: SrcExpr,
    pub value: f64,
}

/// How the file wrote the inertia matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertiaForm {
    /// All n×n entries (symmetry still to be checked).
    Full,
    /// Rows `D[i][i..n]`; the lower triangle mirrors the upper one.
    UpperTriangle,
}

/// The paper's design constants; `Gains<FileSpan>` holds where each was written.
pub use fjcore::Gains;

/// Joint position limits (rad), `lower[i] < upper[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

/// Where a kind of limit came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitSource {
    /// The model has none.
    None,
    /// `[limits]` in the model file.
    ModelFile,
    /// The URDF's `<limit>` of each chain joint (`lower`/`upper`, `effort`).
    Urdf,
}

/// Where the model's position and torque limits came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LimitsOrigin {
    pub position: LimitSource,
    pub torque: LimitSource,
}

/// A joint's reference trajectory `q1d(t)`.
pub use fjcore::JointReference as Reference;

/// The default simulation: initial state and one reference per joint
/// (`dq1`, `x2` zero if the file does not give them).
pub type Scenario = fjcore::Scenario<Vec<f64>, Vec<Reference>>;

/// How α1's `D(q) a + C(q, q̂̇1) v1 + g(q)` is built for a chain model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// From the D, C, g matrices (the expanded Lagrangian; the only choice
    /// for models that give D and g as expressions).
    Lagrangian,
    /// By the recursive Newton–Euler algorithm with polarisation of the
    /// Coriolis term ([`crate::dynamics::recursive`]).
    Recursive,
}

/// `[options]` of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelOptions {
    /// Emit the explicit n×n partials: `Some(choice)` as the file says, or
    /// `None` (the default) for "when they are small": see
    /// [`crate::generate::AUTO_PARTIALS_MAX_OPS`].
    pub explicit_partials: Option<bool>,
    pub formulation: Formulation,
}

/// Where the main items of the model were written, for later reports.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpans {
    pub name: FileSpan,
    pub joints: FileSpan,
    pub parameters: Vec<FileSpan>,
    pub inertia: FileSpan,
    pub gravity: FileSpan,
    pub coriolis: Option<FileSpan>,
    pub stiffness: FileSpan,
    pub actuator_inertia: FileSpan,
    pub actuator_damping: FileSpan,
    pub gains: Gains<FileSpan>,
}

/// A model file after every file-level check.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Identifier `[a-z_][a-z0-9_]*`, the generated module's name.
    pub name: String,
    pub description: Option<String>,
    /// Number of joints, `1..=MAX_JOINTS`.
    pub n: usize,
    /// Named constants in file order.
    pub parameters: Vec<(String, f64)>,
    /// `D(q)`, n×n; with [`InertiaForm::UpperTriangle`] `inertia[j][i]` is a
    /// copy of `inertia[i][j]` (i < j), pointing at the upper entry.
    pub inertia: Vec<Vec<SrcExpr>>,
    pub inertia_form: InertiaForm,
    /// `g(q)`, n entries.
    pub gravity: Vec<SrcExpr>,
    /// The kinematic chain D and g are derived from, if the file gives a
    /// `[dynamics.chain]` or `[dynamics.urdf]` (then `inertia` and
    /// `gravity` are empty).
    pub chain: Option<chain::Chain>,
    /// `C(q, dq)`, n×n, if the file gives it.
    pub coriolis: Option<Vec<Vec<SrcExpr>>>,
    /// K diagonal, all > 0.
    pub stiffness: Vec<ConstExpr>,
    /// J diagonal, all > 0.
    pub actuator_inertia: Vec<ConstExpr>,
    /// B diagonal, all > 0.
    pub actuator_damping: Vec<ConstExpr>,
    /// All > 0.
    pub gains: Gains,
    pub limits: Option<Limits>,
    /// Actuator torque limits `[limits] torque` (N·m, > 0): the controller
    /// applies `u_i` clamped to `[−torque_i, torque_i]`.
    pub torque_limits: Option<Vec<f64>>,
    /// Where `limits` and `torque_limits` came from.
    pub limits_origin: LimitsOrigin,
    pub scenario: Scenario,
    /// Generator choices (`[options]`).
    pub options: ModelOptions,
    pub spans: ModelSpans,
    file: String,
    source: Arc<str>,
}

impl Model {
    /// The same arm carrying a payload: a point mass `mass` (kg) at `com`
    /// (m, in the tip body's frame) merged into the last body (parallel-axis
    /// theorem). Only for arms given as a kinematic chain (DH or URDF): an
    /// arm written as D(q), g(q) expressions has no body to attach it to.
    pub fn with_payload(&self, mass: f64, com: [f64; 3]) -> Result<Model, String> {
        if !(mass.is_finite() && mass >= 0.0 && com.iter().all(|c| c.is_finite())) {
            return Err(format!(
                "payload {mass} kg at {com:?}: need a finite mass ≥ 0 and a finite position"
            ));
        }
        let Some(chain) = &self.chain else {
            return Err(format!(
                "model `{}` gives D(q) and g(q) as expressions: a payload needs an arm given as a kinematic chain ([dynamics.chain] or [dynamics.urdf])",
                self.name
            ));
        };
        let mut chain = chain.clone();
        let Some(tip) = chain.joints.last_mut() else {
            return Err(format!("model `{}` has no joints", self.name));
        };
        if mass > 0.0 {
            tip.body = tip.body.merged(&chain::Inertial {
                mass,
                com: nalgebra::Vector3::new(com[0], com[1], com[2]),
                inertia: nalgebra::Matrix3::zeros(),
            });
        }
        Ok(Model {
            chain: Some(chain),
            ..self.clone()
        })
    }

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

    /// An error pointing at `span` of this model's file (for checks done
    /// after loading). Add help, notes and secondary labels with the
    /// `ModelError::with_*` builders.
    pub fn error(
        &self,
        span: FileSpan,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> ModelError {
        ModelError::new(self.file.clone(), self.source.clone(), span, message, label)
    }

    /// Files besides this one that the model reads (a URDF), as paths
    /// resolved against this file's folder.
    pub fn extra_inputs(&self) -> Vec<std::path::PathBuf> {
        match &self.chain {
            Some(chain::Chain {
                source: chain::ChainSource::Urdf { path },
                ..
            }) => vec![kinematic::resolve(&self.file, path)],
            _ => Vec::new(),
        }
    }

    /// The file name as given to [`load`] or [`parse_str`].
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The full text of the file.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The value of a parameter.
    pub fn parameter(&self, name: &str) -> Option<f64> {
        self.parameters
            .iter()
            .find(|(p, _)| p == name)
            .map(|&(_, v)| v)
    }
}

/// A URDF's chain as fj would read it for `[dynamics.urdf]` with this
/// `base` and `tip` (defaults as there), without a model file: the chain
/// joints with their merged bodies, and what the URDF says about them
/// (limits, the joints off the chain that are locked, notes). Errors point
/// into the URDF, or at `--base`/`--tip` on a one-line "command line".
pub fn inspect_urdf(
    path: &Path,
    base: Option<&str>,
    tip: Option<&str>,
) -> Result<(Vec<chain::ChainJoint>, chain::UrdfDetails), ModelErrors> {
    kinematic::inspect(path, base, tip)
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

/// Reads and validates a model file.
pub fn load(path: &Path) -> Result<Model, ModelErrors> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => parse_str(&file, &text),
        Err(e) => Err(ModelError::new(
            file.clone(),
            Arc::from(""),
            0..0,
            format!("cannot read model file `{file}`: {e}"),
            "",
        )
        .into()),
    }
}

/// Validates a model file's text; `file_name` is used in error messages.
pub fn parse_str(file_name: &str, text: &str) -> Result<Model, ModelErrors> {
    let source: Arc<str> = Arc::from(text);
    let raw = file::read(file_name, &source).map_err(ModelErrors::new)?;
    validate::validate(file_name, &source, raw).map_err(ModelErrors::new)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = include_str!("../../../models/two_link.toml");
    const ONE_LINK: &str = include_str!("../../../models/one_link.toml");

    fn errors(text: &str) -> ModelErrors {
        match parse_str("models/bad.toml", text) {
            Ok(_) => panic!("expected errors for:\n{text}"),
            Err(e) => e,
        }
    }

    /// The two-link file with `from` replaced by `to` (which must occur).
    fn two_link_with(from: &str, to: &str) -> String {
        assert!(TWO_LINK.contains(from), "{from:?} not in two_link.toml");
        TWO_LINK.replacen(from, to, 1)
    }

    /// (line, col) of the first occurrence of `needle` in `text`, 1-based.
    fn pos_of(text: &str, needle: &str) -> (usize, usize) {
        let at = text.find(needle).expect("needle present");
        let before = &text[..at];
        let line = before.matches('\n').count() + 1;
        let col = at - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        (line, col)
    }

    fn only(errs: &ModelErrors) -> &ModelError {
        assert_eq!(errs.len(), 1, "{errs}");
        &errs.0[0]
    }

    #[test]
    fn shipped_models_load() {
        let two = parse_str("models/two_link.toml", TWO_LINK).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(two.name, "two_link");
        assert_eq!(two.n, 2);
        assert_eq!(two.inertia_form, InertiaForm::UpperTriangle);
        assert_eq!(two.inertia[1][0].text, "a2 + a3*cos(q2)");
        assert_eq!(two.inertia[1][0], two.inertia[0][1]);
        let names: Vec<&str> = two.parameters.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["a1", "a2", "a3", "a4", "a5"]);
        assert_eq!(two.parameter("a5"), Some(45.366));
        assert_eq!(two.coriolis.as_ref().map(Vec::len), Some(2));
        let k: Vec<f64> = two.stiffness.iter().map(|c| c.value).collect();
        assert_eq!(k, [10.0, 5.0]);
        assert_eq!(two.gains.l2, two.gains.l1);
        let lim = two.limits.as_ref().expect("limits");
        assert_eq!(lim.upper, [core::f64::consts::PI; 2]);
        assert_eq!(two.scenario.dq1, [1.0, 1.0]);
        assert_eq!(
            two.scenario.reference[0],
            Reference::Sinusoid {
                amplitude: 1.0,
                omega: 1.0,
                phase: 0.0,
                offset: 0.0
            }
        );
        // Expression spans map to the file text.
        let d11 = &two.inertia[0][0];
        assert_eq!(
            &TWO_LINK[d11.file_span(&d11.expr.span)],
            "a1 + 2*a3*cos(q2)"
        );

        let one = parse_str("models/one_link.toml", ONE_LINK).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((one.name.as_str(), one.n), ("one_link", 1));
        assert_eq!(one.parameter("mgl"), Some(5.0));
        assert!(one.coriolis.is_none());
        assert_eq!(one.scenario.dq1, [0.0]);
        assert_eq!(
            (one.gains.l1, one.gains.kd, one.gains.lambda1),
            (50.0, 20.0, 10.0)
        );
    }

    #[test]
    fn load_reads_the_file_from_disk() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/two_link.toml");
        let m = load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.n, 2);
        let e = load(Path::new("no/such/model.toml")).unwrap_err();
        assert!(e.to_string().contains("cannot read model file"), "{e}");
    }

    #[test]
    fn unknown_symbol_points_into_the_expression() {
        let text = two_link_with(
            "a4*cos(q1 + q2) + a5*cos(q1)",
            "a4*cos(q1 + q2) + a6*cos(q1)",
        );
        let errs = errors(&text);
        let e = only(&errs);
        assert_eq!(e.message, "unknown symbol `a6`");
        assert_eq!(e.location(), pos_of(&text, "a6"));
        assert_eq!(e.snippet(), "a6");
        assert_eq!(e.help.as_deref(), Some("did you mean `a5`?"));
        let shown = e.to_string();
        assert!(
            shown.contains(&format!(
                "models/bad.toml:{}:{}",
                e.location().0,
                e.location().1
            )),
            "{shown}"
        );
        assert!(
            shown.contains("^^ not a parameter or joint variable"),
            "{shown}"
        );
    }

    #[test]
    fn joint_variable_beyond_n() {
        let text = two_link_with("[\"a2\"],", "[\"a2 + q3\"],");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "unknown symbol `q3`");
        assert_eq!(e.location(), pos_of(&text, "q3"));
        assert!(e.label.contains("2 joints"), "{e}");
        assert!(e.notes.iter().any(|n| n.contains("joints = 2")), "{e}");
    }

    #[test]
    fn velocity_outside_coriolis() {
        let text = two_link_with("\"a4*cos(q1 + q2)\"]", "\"a4*cos(q1 + q2)*dq1\"]");
        let e = only(&errors(&text)).clone();
        assert!(
            e.message.contains("`dq1` is not allowed in `gravity`"),
            "{e}"
        );
        assert_eq!(e.location(), pos_of(&text, "dq1\"]"));
    }

    #[test]
    fn expression_syntax_error_is_mapped_into_the_file() {
        let text = two_link_with("\"a2 + a3*cos(q2)\"", "\"a2 + a3*cos(q2\"");
        let e = only(&errors(&text)).clone();
        assert!(
            e.message.starts_with("invalid expression in `inertia`"),
            "{e}"
        );
        let (line, _) = pos_of(&text, "a2 + a3*cos(q2\"");
        assert_eq!(e.location().0, line);
        assert!(e.span.start > text.find("a2 + a3*cos(q2\"").unwrap(), "{e}");
    }

    #[test]
    fn escaped_strings_map_to_the_string_start() {
        let text = two_link_with("[\"a2\"],", "[\"a\\u0032 + zz\"],");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "unknown symbol `zz`");
        assert_eq!(e.location(), pos_of(&text, "\"a\\u0032"));
    }

    #[test]
    fn unknown_field_suggests_the_closest() {
        let text = two_link_with("stiffness =", "stifness =");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "unknown field `stifness`");
        assert_eq!(e.help.as_deref(), Some("did you mean `stiffness`?"));
        assert_eq!(e.location(), pos_of(&text, "stifness"));
    }

    #[test]
    fn missing_field_and_wrong_type() {
        let text = two_link_with("kd = 15.0\n", "");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "missing field `kd`");
        assert_eq!(e.location(), pos_of(&text, "[gains]"));

        let text = two_link_with("joints = 2", "joints = \"two\"");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "wrong type for `joints`");
        assert_eq!(e.label, "expected an integer, found string \"two\"");
        assert_eq!(e.location(), pos_of(&text, "\"two\""));
    }

    #[test]
    fn toml_syntax_error() {
        let text = two_link_with("a3 = 0.16", "a3 = = 0.16");
        let errs = errors(&text);
        let e = &errs.0[0];
        assert!(e.message.starts_with("TOML syntax"), "{e}");
        assert_eq!(e.location().0, pos_of(&text, "a3 = =").0);
    }

    #[test]
    fn shapes() {
        let text = two_link_with("[\"a2\"],", "[\"a2\", \"a1\", \"a3\"],");
        let e = only(&errors(&text)).clone();
        assert!(
            e.message
                .contains("neither a full 2×2 matrix nor its upper triangle"),
            "{e}"
        );
        assert_eq!(e.location(), pos_of(&text, "[\"a2\", \"a1\""));

        let text = two_link_with("stiffness = [10.0, 5.0]", "stiffness = [10.0]");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "`stiffness` has 1 entry, expected 2");
        assert_eq!(e.location(), pos_of(&text, "[10.0]"));

        let text = two_link_with("joints = 2", "joints = 9");
        let e = only(&errors(&text)).clone();
        assert!(e.message.contains("between 1 and 7"), "{e}");
    }

    #[test]
    fn values_and_many_errors_at_once() {
        let text = two_link_with(
            "actuator_damping = [4.0, 0.5]",
            "actuator_damping = [4.0, \"a2 - 1\"]",
        )
        .replacen("k2 = 180.0", "k2 = -1", 1)
        .replacen("a2 = 0.116", "a2 = 0.116\npi = 3", 1)
        .replacen(
            "kind = \"sinusoid\", amplitude",
            "kind = \"sinusiod\", amplitude",
            1,
        )
        .replacen("lower = [\"-pi\", \"-pi\"]", "lower = [\"-pi\", 4]", 1);
        let errs = errors(&text);
        let msgs: Vec<&str> = errs.iter().map(|e| e.message.as_str()).collect();
        assert_eq!(errs.len(), 5, "{errs}");
        assert!(msgs[0].contains("`pi` is reserved"), "{msgs:?}");
        assert!(msgs[1].contains("(B2) must be positive"), "{msgs:?}");
        assert_eq!(errs.0[1].label, "evaluates to -0.884");
        assert!(msgs[2].contains("gain `k2` must be positive"), "{msgs:?}");
        assert!(msgs[3].contains("lower limit 4"), "{msgs:?}");
        assert!(
            msgs[4].contains("unknown reference kind `sinusiod`"),
            "{msgs:?}"
        );
        assert_eq!(errs.0[4].help.as_deref(), Some("did you mean `sinusoid`?"));
        // Sorted by position.
        assert!(
            errs.iter()
                .zip(errs.iter().skip(1))
                .all(|(a, b)| a.span.start <= b.span.start)
        );
    }

    #[test]
    fn references_and_scenario() {
        let text = two_link_with(
            "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
            "{ kind = \"point_to_point\", from = 0.0, to = 1.0, duration = 0.0, omega = 2.0 },\n]",
        );
        let errs = errors(&text);
        let msgs: Vec<&str> = errs.iter().map(|e| e.message.as_str()).collect();
        assert_eq!(msgs.len(), 2, "{errs}");
        assert!(
            msgs[0].contains("point-to-point `duration` must be positive"),
            "{msgs:?}"
        );
        assert!(
            msgs[1].contains("field `omega` does not belong"),
            "{msgs:?}"
        );

        let text = two_link_with("x1 = [0.5, 0.5]", "x1 = [0.5]").replacen(
            "duration = 10.0",
            "duration = -1.0",
            1,
        );
        let errs = errors(&text);
        assert_eq!(errs.len(), 2, "{errs}");
        assert!(
            errs.0[0]
                .message
                .contains("`scenario.duration` must be positive")
        );
        assert_eq!(errs.0[1].message, "`scenario.x1` has 1 entry, expected 2");
    }

    #[test]
    fn name_and_nonfinite() {
        let text = two_link_with("name = \"two_link\"", "name = \"Two-Link\"");
        let e = only(&errors(&text)).clone();
        assert!(e.message.contains("is not an identifier"), "{e}");
        assert_eq!(e.help.as_deref(), Some("try `name = \"two_link\"`"));

        let text = two_link_with("a1 = 3.31", "a1 = nan");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "parameter `a1` is not a finite number");
    }

    #[test]
    fn string_forms_map_to_exact_columns() {
        for (quoted, needle) in [
            ("'a2 + zz'", "zz'"),
            ("\"\"\"a2 + zz\"\"\"", "zz\"\"\""),
            ("\"\"\"\na2 + zz\"\"\"", "zz\"\"\""),
            ("'''a2 + zz'''", "zz'''"),
        ] {
            let text = two_link_with("[\"a2\"],", &format!("[{quoted}],"));
            let e = only(&errors(&text)).clone();
            assert_eq!(e.message, "unknown symbol `zz`", "{quoted}");
            assert_eq!(e.location(), pos_of(&text, needle), "{quoted}");
        }
    }

    #[test]
    fn full_inertia_and_later_errors() {
        let text = two_link_with("[\"a2\"],", "[\"a2 + a3*cos(q2)\", \"a2\"],").replacen(
            "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
            "{ kind = \"point_to_point\", from = 0.0, to = 1.0, duration = 2.0 },\n]",
            1,
        );
        let m = parse_str("models/x.toml", &text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.inertia_form, InertiaForm::Full);
        assert_eq!(
            m.scenario.reference[1],
            Reference::PointToPoint {
                from: 0.0,
                to: 1.0,
                start: 0.0,
                duration: 2.0
            }
        );
        // A later stage reports against the file through the model.
        let d21 = &m.inertia[1][0];
        let e = m
            .error(
                d21.span.clone(),
                "inertia matrix is not symmetric",
                "D21 differs from D12",
            )
            .with_secondary(m.inertia[0][1].span.clone(), "D12")
            .with_help("give the upper triangle only");
        assert_eq!(e.location(), pos_of(&text, "\"a2 + a3*cos(q2)\", \"a2\"]"));
        let shown = e.to_string();
        assert!(shown.contains("models/x.toml:"), "{shown}");
        assert!(shown.contains("D21 differs from D12"), "{shown}");
        assert!(
            shown.contains("= help: give the upper triangle only"),
            "{shown}"
        );
    }

    #[test]
    fn parameters_are_expressions_of_earlier_parameters() {
        let text = two_link_with(
            "a5 = 45.366\n",
            "a5 = 45.366\nm1 = 2\nL1 = \"a1/2\"\nI1 = \"m1*L1^2/12\"\nhalf_turn = 'pi'\n",
        )
        .replacen(
            "{ kind = \"sinusoid\", amplitude = 1.0, omega = 1.0 },\n]",
            "{ kind = \"sinusoid\", amplitude = \"L1/L1\", omega = 1.0, phase = \"pi/2\", offset = \"-half_turn/4\" },\n]",
            1,
        )
        .replacen("q1 = [0.5, 0.5]", "q1 = [\"pi/6\", 0.5]", 1)
        .replacen("duration = 10.0", "duration = \"2*5\"", 1);
        let m = parse_str("models/x.toml", &text).unwrap_or_else(|e| panic!("{e}"));
        let names: Vec<&str> = m.parameters.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["a1", "a2", "a3", "a4", "a5", "m1", "L1", "I1", "half_turn"]
        );
        assert_eq!(m.parameter("L1"), Some(3.31 / 2.0));
        assert_eq!(
            m.parameter("I1"),
            Some(2.0 * (3.31f64 / 2.0).powf(2.0) / 12.0)
        );
        assert_eq!(m.parameter("half_turn"), Some(core::f64::consts::PI));
        assert_eq!(
            m.scenario.reference[1],
            Reference::Sinusoid {
                amplitude: 1.0,
                omega: 1.0,
                phase: core::f64::consts::FRAC_PI_2,
                offset: -core::f64::consts::PI / 4.0,
            }
        );
        assert_eq!(m.scenario.q1, [core::f64::consts::PI / 6.0, 0.5]);
        assert_eq!(m.scenario.duration, 10.0);
    }

    #[test]
    fn parameter_expression_errors_point_at_the_use() {
        // A parameter below the one that uses it.
        let text = two_link_with("a1 = 3.31\n", "a1 = \"20*a3 + 0.11\"\n");
        let e = only(&errors(&text)).clone();
        assert_eq!(
            e.message,
            "parameter `a1` uses `a3`, which is defined below it"
        );
        assert_eq!(e.location(), pos_of(&text, "a3 + 0.11"));
        let (line, _) = pos_of(&text, "a3 = 0.16");
        assert_eq!(e.label, format!("`a3` is defined on line {line}"));
        assert_eq!(e.secondary[0].span.start, text.find("a3 = 0.16").unwrap());
        // A non-finite value: at the expression.
        let text = two_link_with("a4 = 2.274\n", "a4 = \"1/(a1 - 3.31)\"\n");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "parameter `a4` is not finite");
        assert_eq!(e.label, "evaluates to inf");
        assert_eq!(e.location(), pos_of(&text, "\"1/(a1"));
        // A parameter that failed does not cascade into the ones using it.
        let text = two_link_with("a2 = 0.116\n", "a2 = \"0.116 + zz\"\nb = \"2*a2\"\n");
        let e = only(&errors(&text)).clone();
        assert_eq!(e.message, "unknown symbol `zz`");
        // Not a joint variable, and a reference field is checked likewise.
        let text = two_link_with("a3 = 0.16\n", "a3 = \"q2\"\n");
        assert!(
            only(&errors(&text))
                .message
                .contains("parameter `a3` must be constant, but uses `q2`")
        );
        let text = two_link_with(
            "amplitude = 1.0, omega = 1.0 },\n]",
            "amplitude = 1.0, omega = \"ln(a1 - 3.31)\" },\n]",
        );
        let e = only(&errors(&text)).clone();
        assert!(e.message.contains("not finite"), "{e}");
        assert_eq!(e.message, "reference field `omega` is not finite");
        assert_eq!(e.location(), pos_of(&text, "\"ln(a1"));
    }

    mod never_panics {
        use super::*;
        use proptest::prelude::*;

        #[derive(Debug, Clone)]
        enum Edit {
            DeleteByte(usize),
            InsertByte(usize, u8),
            DeleteLine(usize),
            DuplicateLine(usize),
            SwapLines(usize, usize),
            InsertText(usize, &'static str),
        }

        const SNIPPETS: &[&str] = &[
            "\"",
            "'",
            "[",
            "]",
            "{",
            "}",
            "=",
            ",",
            "\n",
            "q3",
            "dq1",
            "(",
            ")",
            "*",
            "-",
            "1e999",
            "nan",
            "\"\"\"",
            "[x]",
            "é",
            "\\u00e9",
            "0",
            "-0.0",
            "inf",
            "joints = 0\n",
            "#",
        ];

        fn edit() -> impl Strategy<Value = Edit> {
            prop_oneof![
                any::<usize>().prop_map(Edit::DeleteByte),
                (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::InsertByte(i, b)),
                any::<usize>().prop_map(Edit::DeleteLine),
                any::<usize>().prop_map(Edit::DuplicateLine),
                (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
                (any::<usize>(), proptest::sample::select(SNIPPETS))
                    .prop_map(|(i, s)| Edit::InsertText(i, s)),
            ]
        }

        fn apply(text: &mut Vec<u8>, e: &Edit) {
            let len = text.len().max(1);
            let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            let nl = lines.len();
            match *e {
                Edit::DeleteByte(i) if !text.is_empty() => {
                    text.remove(i % text.len());
                }
                Edit::InsertByte(i, b) => text.insert(i % len.min(text.len() + 1), b),
                Edit::DeleteLine(i) => {
                    lines.remove(i % nl);
                    *text = lines.join(&b'\n');
                }
                Edit::DuplicateLine(i) => {
                    let l = lines[i % nl].clone();
                    lines.insert(i % nl, l);
                    *text = lines.join(&b'\n');
                }
                Edit::SwapLines(a, b) => {
                    lines.swap(a % nl, b % nl);
                    *text = lines.join(&b'\n');
                }
                Edit::InsertText(i, s) => {
                    let at = i % (text.len() + 1);
                    text.splice(at..at, s.bytes());
                }
                Edit::DeleteByte(_) => {}
            }
        }

        fn check(text: &str) {
            match parse_str("m.toml", text) {
                Ok(m) => {
                    let _ = m.error(0..1, "x", "y").to_string();
                }
                Err(errs) => {
                    assert!(!errs.is_empty());
                    assert!(errs.len() <= diag::MAX_ERRORS);
                    for e in &errs {
                        let _ = e.location();
                        let shown = e.to_string();
                        assert!(shown.starts_with("error: "), "{shown}");
                    }
                }
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig {
                cases: 512,
                failure_persistence: None,
                rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0003),
                ..ProptestConfig::default()
            })]

            #[test]
            fn arbitrary_strings(s in "\\PC{0,200}") {
                check(&s);
            }

            #[test]
            fn toml_like_strings(s in "[a-z_0-9\\[\\]{}=\", .\\n'+*()-]{0,300}") {
                check(&s);
            }

            #[test]
            fn mutated_two_link(edits in proptest::collection::vec(edit(), 1..8)) {
                let mut bytes = TWO_LINK.as_bytes().to_vec();
                for e in &edits {
                    apply(&mut bytes, e);
                }
                check(&String::from_utf8_lossy(&bytes));
            }
        }
    }
}
