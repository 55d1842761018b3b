//! Model files: the TOML format of `models/*.toml` (see `docs/model-format.md`),
//! its expressions, and every check that needs only the file itself.
//!
//! [`load`] / [`parse_str`] read a file into a validated [`Model`], or report
//! every problem found ([`ModelErrors`]), each pointing at `file:line:col`.
//! Physical checks (D symmetric and positive definite, C of Christoffel
//! form) live with the dynamics; they report through [`Model::error`] so
//! their errors point into the same file.

pub mod chain;
mod dh;
pub mod diag;
pub mod expr;
pub mod file;
pub mod placeholder;
mod report;
#[cfg(test)]
mod tests;
mod types;
mod urdf;
mod validate;

use std::path::Path;
use std::sync::Arc;

pub use diag::{FileSpan, ModelError, ModelErrors, SecondaryLabel};
pub use expr::{EvalError, eval_f64};
pub use report::{locked_line, short};
pub use types::{
    ConstExpr, Formulation, Gains, InertiaForm, LimitSource, Limits, LimitsOrigin, Model,
    ModelOptions, ModelSpans, MotionLimits, PayloadError, Reference, Scenario, ScenarioWaypoints,
    SrcExpr,
};
pub use urdf::{toml_key, toml_string};
pub use validate::{PARTIALS_OFF_FROM_JOINTS, name_problem};

/// Most joints a model may have.
pub const MAX_JOINTS: usize = 7;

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
    urdf::inspect(path, base, tip)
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
