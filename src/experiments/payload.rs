//! A plant carrying a payload the controller does not know about: a point
//! mass merged into the tip body of an arm given as a kinematic chain, the
//! controller left as generated from the model file.

use std::fmt;
use std::path::Path;

use fjgen::generate::Pipeline;

use fjsim::{SimModel, interpreted};

/// A point mass at a position in the tip body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Payload {
    /// kg.
    pub mass: f64,
    /// m, in the tip body's frame.
    pub com: [f64; 3],
}

/// "a 3 kg payload at [0.0, 0.0, 0.107] m in the tip frame".
impl fmt::Display for Payload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a {} kg payload at {:?} m in the tip frame",
            self.mass, self.com
        )
    }
}

/// Why the payload could not be attached.
#[derive(Debug, thiserror::Error)]
pub enum PayloadError {
    /// The model file is wrong (rendered like rustc's diagnostics).
    #[error(transparent)]
    Model(#[from] fjgen::generate::Error),
    /// The arm has no tip body to carry it (D and g written as
    /// expressions), or the mass or position is not usable.
    #[error(transparent)]
    Placement(#[from] fjgen::model::PayloadError),
}

/// `model` with its plant replaced by the arm of the model file at `file`
/// carrying `payload` (D, C, g by graph evaluation); its controller is
/// unchanged.
pub fn with_payload(
    mut model: SimModel,
    file: &Path,
    payload: Payload,
) -> Result<SimModel, PayloadError> {
    let p = Pipeline::from_file(file)?;
    let heavy = p.model.with_payload(payload.mass, payload.com)?;
    let heavy = Pipeline::from_model(heavy)?;
    model.plant = interpreted::plant_from_pipeline(&heavy);
    Ok(model)
}
