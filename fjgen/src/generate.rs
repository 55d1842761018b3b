//! The whole pipeline for one model: file → arm → checks → law → Rust module.

use std::path::Path;

use crate::dynamics::{Arm, check_arm, lower_model};
use crate::emit::EmitDag;
use crate::emit::module::EmitOptions;
use crate::law::{Law, Partial};
use crate::model::{self, Model, ModelErrors};
use crate::sym::{Graph, Id};

/// With `[options] explicit_partials` left out, the twelve explicit n×n
/// partials are emitted when together they take at most this many
/// operations. They are for diagnostics and checks (the control path never
/// forms a Jacobian), and they grow much faster with the joint count than
/// the control path: 900 operations for two_link, 5 000 for planar3,
/// 113 000 for a six-joint arm (42 000 emitted lines, minutes of rustc time
/// in every test binary that reads them). Without them, the checks use
/// num-dual derivatives of the emitted α1 and α2 instead.
pub const AUTO_PARTIALS_MAX_OPS: usize = 20_000;

/// Options of the generator.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Allow the explicit n×n partials of α1 and α2 (for diagnostics and
    /// checks; the control path never uses them). They are emitted when
    /// this is on and the model file asks for them, or leaves the choice
    /// out and they are small ([`AUTO_PARTIALS_MAX_OPS`]).
    pub explicit_partials: bool,
    /// Run the emission passes on every function ([`crate::emit::passes`]):
    /// shared partial sums and products, factored coefficients, common pairs.
    pub share_partial_sums: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            explicit_partials: true,
            share_partial_sums: true,
        }
    }
}

pub use crate::emit::module::Generated;

/// Everything built from one model file.
pub struct Pipeline {
    /// The validated file.
    pub model: Model,
    /// The graph everything lives on.
    pub graph: Graph,
    /// The arm.
    pub arm: Arm,
    /// The law.
    pub law: Law,
}

/// Any error of the pipeline: the model file's (with file:line:col), or an
/// internal one.
#[derive(Debug)]
pub enum Error {
    /// The model file is wrong.
    Model(ModelErrors),
    /// The emitted code did not parse (a bug in fj).
    Emit(String),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Model(e) => write!(f, "{e}"),
            Error::Emit(e) => write!(f, "internal error: emitted code does not parse: {e}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<ModelErrors> for Error {
    fn from(e: ModelErrors) -> Self {
        Error::Model(e)
    }
}

impl Pipeline {
    /// Loads, checks and builds the law of a model file. The file is read
    /// as bytes ([`Pipeline::from_bytes`]), at most
    /// [`model::diag::MAX_FILE_LEN`] + 1 of them, so a huge file is refused
    /// without reading all of it.
    pub fn from_file(path: &Path) -> Result<Pipeline, Error> {
        use std::io::Read;
        let file = path.display().to_string();
        let cannot_read = |e: std::io::Error| {
            Error::Model(
                model::ModelError::new(
                    file.clone(),
                    std::sync::Arc::from(""),
                    0..0,
                    format!("cannot read model file `{file}`: {e}"),
                    "",
                )
                .into(),
            )
        };
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| {
                f.take(model::diag::MAX_FILE_LEN as u64 + 1)
                    .read_to_end(&mut bytes)
            })
            .map_err(cannot_read)?;
        if bytes.len() > model::diag::MAX_FILE_LEN {
            let len = std::fs::metadata(path).map_or(bytes.len() as u64, |m| m.len());
            let e = model::diag::too_large(&file, &bytes, len);
            return Err(Error::Model(e.into()));
        }
        Self::from_bytes(&file, bytes)
    }

    /// Same, from the bytes of a file: invalid UTF-8 is reported at the
    /// first invalid byte (`file:line:col`).
    pub fn from_bytes(file_name: &str, bytes: impl Into<Vec<u8>>) -> Result<Pipeline, Error> {
        let text = model::diag::decode_utf8(file_name, bytes.into(), "model file")?;
        Self::from_str(file_name, &text)
    }

    /// Same, from text.
    pub fn from_str(file_name: &str, text: &str) -> Result<Pipeline, Error> {
        Self::from_model(model::parse_str(file_name, text)?)
    }

    /// Checks and builds the law of a loaded model.
    pub fn from_model(model: Model) -> Result<Pipeline, Error> {
        let mut graph = Graph::new();
        let arm = lower_model(&mut graph, &model)?;
        check_arm(&mut graph, &model, &arm)?;
        let law = Law::build(&mut graph, &arm);
        Ok(Pipeline {
            model,
            graph,
            arm,
            law,
        })
    }

    /// The outputs of the fast control path: u, ṗ1, ṗ2 and v (v is on the
    /// way to u; `fjctrl::Controller::step` needs it under a torque limit).
    pub fn control_outputs(&self) -> Vec<Id> {
        let l = &self.law;
        l.u.iter()
            .chain(&l.p1_dot)
            .chain(&l.p2_dot)
            .chain(&l.v)
            .copied()
            .collect()
    }

    /// The control path as emitted: [`Pipeline::control_outputs`] rewritten
    /// by the emission passes in an [`EmitDag`] copy of the graph; the DAG
    /// and its outputs.
    pub fn emitted_control_path(&self) -> (EmitDag, Vec<Id>) {
        let mut dag = EmitDag::from_graph(&self.graph);
        let passed = crate::emit::passes::run(&mut dag, &self.control_outputs());
        (dag, passed.outputs)
    }

    /// Emits the Rust module.
    pub fn emit(&mut self, options: &Options) -> Result<Generated, Error> {
        let partials = if options.explicit_partials {
            self.explicit_partials()
        } else {
            None
        };
        crate::emit::module::emit_module(
            &self.model,
            &self.law,
            &self.graph,
            partials.as_deref(),
            EmitOptions {
                passes: options.share_partial_sums,
            },
        )
        .map_err(|e| Error::Emit(e.to_string()))
    }

    /// The explicit partials to emit, if the model file asks for them or
    /// leaves the choice out and they are small ([`AUTO_PARTIALS_MAX_OPS`]).
    fn explicit_partials(&mut self) -> Option<Vec<Partial>> {
        match self.model.options.explicit_partials {
            Some(false) => None,
            Some(true) => Some(self.law.partials(&mut self.graph)),
            None => {
                let partials = self.law.partials(&mut self.graph);
                // The partials share much of their cones; each is emitted as
                // a function of its own, so count them one by one.
                let ops: usize = partials
                    .iter()
                    .map(|p| {
                        let flat: Vec<Id> = p.matrix.iter().flatten().copied().collect();
                        self.graph.op_counts(&flat).total()
                    })
                    .sum();
                (ops <= AUTO_PARTIALS_MAX_OPS).then_some(partials)
            }
        }
    }
}

/// Generates the module of one model file (for `fj generate` and build scripts).
pub fn generate_file(path: &Path, options: &Options) -> Result<Generated, Error> {
    Pipeline::from_file(path)?.emit(options)
}
