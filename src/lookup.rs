//! Finding a model from what a user typed: a model name (`two_link`) or a
//! path to a model file, and the model to simulate (compiled into `fjctrl`
//! when it is there, interpreted from its file otherwise).

use std::path::{Path, PathBuf};

use fjsim::{SimModel, compiled, interpreted};

/// Why no model could be had.
#[derive(Debug, thiserror::Error)]
pub enum LookupError {
    /// Neither compiled in nor a file.
    #[error(
        "no model `{name}`: not compiled in (compiled: {}) and no such file",
        compiled::names().join(", ")
    )]
    NotFound { name: String },
    /// The model file is wrong (rendered like rustc's diagnostics).
    #[error(transparent)]
    Model(#[from] fjgen::generate::Error),
}

/// A model name or path → the file: an existing path as given, else
/// `models/<name>.toml` in the current folder, else in this workspace;
/// failing all three, the argument as a path (which then fails to open,
/// with the loader's message).
pub fn model_path(model: &str) -> PathBuf {
    let p = Path::new(model);
    if p.exists() {
        return p.to_path_buf();
    }
    let local = Path::new("models").join(format!("{model}.toml"));
    if local.exists() {
        return local;
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{model}.toml"));
    if shipped.exists() {
        return shipped;
    }
    p.to_path_buf()
}

/// The model to simulate: compiled if `model` names a compiled model (and
/// `interpret` is off), otherwise interpreted from its file through the
/// generator's graph.
///
/// A compiled model whose file has changed since the build (`fj identify
/// --write` and `fj tune --write` change K, J, B, `[drive]` and `[gains]`)
/// is not used: the file is interpreted instead, and a note on standard
/// error says so and that `cargo build` compiles the new values in.
pub fn sim_model(model: &str, interpret: bool) -> Result<SimModel, LookupError> {
    if !interpret && let Some(m) = compiled_model(model) {
        match changed_since_build(&m, &model_path(model)) {
            None => return Ok(m),
            Some(what) => eprintln!(
                "note: {} differs from the {model} compiled in ({what}): using the file, \
                 interpreted (`cargo build` compiles it in)",
                model_path(model).display()
            ),
        }
    }
    let path = model_path(model);
    if !path.exists() {
        return Err(LookupError::NotFound {
            name: model.to_owned(),
        });
    }
    Ok(interpreted::from_file(&path)?)
}

/// The compiled model `model` names, if it names one (a name, not a path
/// to a file).
pub fn compiled_model(model: &str) -> Option<SimModel> {
    if model.ends_with(".toml") || Path::new(model).exists() {
        return None;
    }
    compiled::model(model)
}

/// What of `file` differs from the compiled model `m`: its K, J, B,
/// gains, torque limits or drive (what `--write` changes); `None` when
/// they agree or the file cannot be read (then the compiled model is all
/// there is). The generated constants are written round-trip exact, so
/// equal values compare equal.
fn changed_since_build(m: &SimModel, file: &Path) -> Option<&'static str> {
    if !file.exists() {
        return None;
    }
    let f = fjgen::model::load(file).ok()?;
    let values = |v: &[fjgen::model::ConstExpr]| v.iter().map(|c| c.value).collect::<Vec<f64>>();
    let p = &m.plant;
    if values(&f.stiffness) != p.stiffness() {
        Some("stiffness")
    } else if values(&f.actuator_inertia) != p.actuator_inertia() {
        Some("actuator_inertia")
    } else if values(&f.actuator_damping) != p.actuator_damping() {
        Some("actuator_damping")
    } else if f.gains != m.gains {
        Some("[gains]")
    } else if f.torque_limits != m.torque_limits {
        Some("[limits] torque")
    } else if f.drive != m.drive {
        Some("[drive]")
    } else {
        None
    }
}
