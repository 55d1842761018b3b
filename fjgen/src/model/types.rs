//! What a validated model file holds: [`Model`] and the types of its
//! fields, with the expressions and spans that later checks report
//! against.

use std::sync::Arc;

use super::chain;
use super::diag::{FileSpan, ModelError};
use super::expr::{self, Expr, ExprKind};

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

/// Per-joint motion limits that time scaling keeps a trajectory within
/// (`[limits] velocity`, `acceleration`, `jerk`; each entry > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionLimits {
    /// |q̇_i| bound, rad/s.
    pub velocity: Vec<f64>,
    /// |q̈_i| bound, rad/s².
    pub acceleration: Vec<f64>,
    /// |q_i⁽³⁾| bound, rad/s³.
    pub jerk: Vec<f64>,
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

/// `[scenario] waypoints`: a planner's trajectory that is the scenario's
/// reference, checked ([`fjcore::check_waypoints`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioWaypoints {
    /// Times, positions and the velocities and accelerations if given.
    pub data: fjcore::WaypointData<Vec<f64>>,
    /// The file they were read from, as written in the model file
    /// (relative to its folder); `None` when written inline.
    pub file: Option<String>,
}

/// How α1's `D(q) a + C(q, q̂̇1) v1 + g(q)` is built for a chain model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// From the D, C, g matrices (the expanded Lagrangian; the only choice
    /// for models that give D and g as expressions).
    Lagrangian,
    /// By the recursive Newton–Euler algorithm, one pass carrying both
    /// velocity sets ([`crate::dynamics::recursive`]).
    Recursive,
}

impl Formulation {
    /// The word of `[options] formulation`.
    pub fn as_str(self) -> &'static str {
        match self {
            Formulation::Lagrangian => "lagrangian",
            Formulation::Recursive => "recursive",
        }
    }
}

/// `[options]` of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelOptions {
    /// Emit the explicit n×n partials: `Some(choice)` as the file says, or
    /// `None` (the default) for "when they are small": see
    /// [`crate::generate::AUTO_PARTIALS_MAX_OPS`].
    pub explicit_partials: Option<bool>,
    /// `[options] formulation` if the file gives it; `None` for a chain
    /// model means "whichever gives the smaller control path"
    /// ([`crate::generate::Pipeline::from_model`] builds both), and a model
    /// with D and g as expressions is always Lagrangian.
    pub formulation: Option<Formulation>,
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
    /// One value per joint for each gain, all > 0.
    pub gains: Gains<Vec<f64>>,
    /// Other gain sets of the file (`[presets.NAME]`), by name in sorted
    /// order, each checked as `[gains]` is.
    pub presets: Vec<(String, Gains<Vec<f64>>)>,
    pub limits: Option<Limits>,
    /// Actuator torque limits `[limits] torque` (N·m, > 0): the controller
    /// applies `u_i` clamped to `[−torque_i, torque_i]`.
    pub torque_limits: Option<Vec<f64>>,
    /// Where `limits` and `torque_limits` came from.
    pub limits_origin: LimitsOrigin,
    /// `[limits] velocity`, `acceleration` and `jerk`, when the file gives
    /// them (all three together).
    pub motion_limits: Option<MotionLimits>,
    /// `[drive]`: the real drive's delays and friction, every value
    /// checked (one friction value per joint); `None` when the file has no
    /// `[drive]` table (the plant of eqs 1–2, as `Drive::IDEAL`).
    pub drive: Option<fjcore::Drive<Vec<f64>>>,
    pub scenario: Scenario,
    /// `[scenario] waypoints`, when the scenario's reference is a
    /// planner's trajectory; `scenario.reference` then holds each joint at
    /// the first waypoint.
    pub waypoints: Option<ScenarioWaypoints>,
    /// Generator choices (`[options]`).
    pub options: ModelOptions,
    pub spans: ModelSpans,
    pub(super) file: String,
    pub(super) source: Arc<str>,
}

impl Model {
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

    /// Files besides this one that the model reads (a URDF, a waypoint
    /// file), as paths
    /// resolved against this file's folder.
    pub fn extra_inputs(&self) -> Vec<std::path::PathBuf> {
        let mut files = Vec::new();
        if let Some(chain::Chain {
            source: chain::ChainSource::Urdf { path },
            ..
        }) = &self.chain
        {
            files.push(super::urdf::resolve(&self.file, path));
        }
        if let Some(file) = self.waypoints.as_ref().and_then(|w| w.file.as_ref()) {
            files.push(super::urdf::resolve(&self.file, file));
        }
        files
    }

    /// The file name as given to [`load`](super::load) or
    /// [`parse_str`](super::parse_str).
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

    /// The same arm carrying a payload: a point mass `mass` (kg) at `com`
    /// (m, in the tip body's frame) merged into the last body (parallel-axis
    /// theorem). Only for arms given as a kinematic chain (DH or URDF): an
    /// arm written as D(q), g(q) expressions has no body to attach it to.
    pub fn with_payload(&self, mass: f64, com: [f64; 3]) -> Result<Model, PayloadError> {
        if !(mass.is_finite() && mass >= 0.0 && com.iter().all(|c| c.is_finite())) {
            return Err(PayloadError::Invalid { mass, com });
        }
        let Some(chain) = &self.chain else {
            return Err(PayloadError::NotAChain {
                model: self.name.clone(),
            });
        };
        let mut chain = chain.clone();
        let Some(tip) = chain.joints.last_mut() else {
            return Err(PayloadError::NoJoints {
                model: self.name.clone(),
            });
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
}

/// Why [`Model::with_payload`] cannot add the payload.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PayloadError {
    /// The mass is negative or not finite, or the position not finite.
    #[error("payload {mass} kg at {com:?}: need a finite mass ≥ 0 and a finite position")]
    Invalid { mass: f64, com: [f64; 3] },
    /// The model gives D(q), g(q) as expressions: there is no body.
    #[error(
        "model `{model}` gives D(q) and g(q) as expressions: a payload needs an arm given as a kinematic chain ([dynamics.chain] or [dynamics.urdf])"
    )]
    NotAChain { model: String },
    /// The chain has no joint to carry it.
    #[error("model `{model}` has no joints")]
    NoJoints { model: String },
}
