//! The whole pipeline for one model: file → arm → checks → law → Rust module.

use std::path::Path;

use crate::dynamics::{Arm, check_arm, lower_model};
use crate::emit::EmitDag;
use crate::emit::module::EmitOptions;
use crate::law::{Law, Partial};
use crate::model::{self, Formulation, Model, ModelErrors};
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

/// When a chain model's file leaves `[options] formulation` out, the law
/// is built both ways and the emission passes are run on both control
/// paths to keep the smaller, unless one control path *as built* is more
/// than this many times the other: then the smaller as built is kept
/// without emitting either. The passes shrink a control path to between
/// 0.52 and 0.72 of its built size on every chain measured (planar3,
/// the Panda, a six-joint arm, both formulations), so a factor of 2 as
/// built has never been reversed by them; and running them is what costs:
/// 3.7 s for the Panda's Lagrangian module against 0.17 s for building
/// its law.
pub const FORMULATION_BUILT_RATIO: usize = 2;

/// How the pipeline's formulation was decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FormulationChoice {
    /// By `[options] formulation` in the model file.
    Given,
    /// D and g are expressions of the model file: Lagrangian is the only
    /// formulation.
    Expressions,
    /// Both built and both control paths emitted; the smaller kept
    /// (operations as emitted; a tie goes to the Lagrangian).
    ByEmittedOps {
        /// The Lagrangian control path's operations as emitted.
        lagrangian: usize,
        /// The recursive one's.
        recursive: usize,
    },
    /// Both built; one control path as built over
    /// [`FORMULATION_BUILT_RATIO`] times the other, so the smaller as built
    /// kept without emitting.
    ByBuiltOps {
        /// The Lagrangian control path's operations as built.
        lagrangian: usize,
        /// The recursive one's.
        recursive: usize,
    },
}

impl std::fmt::Display for FormulationChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FormulationChoice::Given => write!(f, "as the model file says"),
            FormulationChoice::Expressions => {
                write!(f, "the only one for D and g written as expressions")
            }
            FormulationChoice::ByEmittedOps {
                lagrangian,
                recursive,
            } => write!(
                f,
                "the smaller control path: lagrangian {lagrangian}, recursive {recursive} ops as emitted"
            ),
            FormulationChoice::ByBuiltOps {
                lagrangian,
                recursive,
            } => write!(
                f,
                "the smaller control path: lagrangian {lagrangian}, recursive {recursive} ops as built \
                 (over {FORMULATION_BUILT_RATIO}x apart, so not emitted to compare)"
            ),
        }
    }
}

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
    /// How the law's formulation (`arm.formulation`) was decided.
    pub formulation: FormulationChoice,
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

    /// Checks and builds the law of a loaded model. A chain model whose
    /// file leaves `[options] formulation` out gets the formulation with
    /// the smaller control path ([`FormulationChoice`]): the law is built
    /// both ways, each on its own copy of the checked arm's graph, and the
    /// other copy is dropped.
    pub fn from_model(model: Model) -> Result<Pipeline, Error> {
        let mut graph = Graph::new();
        let mut arm = lower_model(&mut graph, &model)?;
        check_arm(&mut graph, &model, &arm)?;
        if arm.chain.is_none() || model.options.formulation.is_some() {
            let law = Law::build(&mut graph, &arm);
            let formulation = if arm.chain.is_none() {
                FormulationChoice::Expressions
            } else {
                FormulationChoice::Given
            };
            return Ok(Pipeline {
                model,
                graph,
                arm,
                law,
                formulation,
            });
        }
        let build = |formulation| {
            let mut g = graph.clone();
            let mut a = arm.clone();
            a.formulation = formulation;
            let law = Law::build(&mut g, &a);
            let built = g.op_counts(&law.control_outputs()).total();
            (g, law, built)
        };
        let lagrangian = build(Formulation::Lagrangian);
        let recursive = build(Formulation::Recursive);
        let (bl, br) = (lagrangian.2, recursive.2);
        let (choice, keep_lagrangian) =
            if bl.max(br) > FORMULATION_BUILT_RATIO.saturating_mul(bl.min(br)) {
                (
                    FormulationChoice::ByBuiltOps {
                        lagrangian: bl,
                        recursive: br,
                    },
                    bl <= br,
                )
            } else {
                let emitted = |(g, law, _): &(Graph, Law, usize)| {
                    let (dag, outs) = emitted_control_path(g, law);
                    dag.op_counts(&outs).total()
                };
                let (el, er) = (emitted(&lagrangian), emitted(&recursive));
                (
                    FormulationChoice::ByEmittedOps {
                        lagrangian: el,
                        recursive: er,
                    },
                    el <= er,
                )
            };
        let (graph, law, _) = if keep_lagrangian {
            arm.formulation = Formulation::Lagrangian;
            lagrangian
        } else {
            arm.formulation = Formulation::Recursive;
            recursive
        };
        Ok(Pipeline {
            model,
            graph,
            arm,
            law,
            formulation: choice,
        })
    }

    /// The outputs of the fast control path: u, ṗ1, ṗ2 and v (v is on the
    /// way to u; `fjctrl::Controller::step` needs it under a torque limit),
    /// in [`fjcore::OUTPUT_NAMES`] order.
    pub fn control_outputs(&self) -> Vec<Id> {
        self.law.control_outputs()
    }

    /// The control path as emitted: [`Pipeline::control_outputs`] rewritten
    /// by the emission passes in an [`EmitDag`] copy of the graph; the DAG
    /// and its outputs.
    pub fn emitted_control_path(&self) -> (EmitDag, Vec<Id>) {
        emitted_control_path(&self.graph, &self.law)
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

/// [`Pipeline::emitted_control_path`] of a law on its graph.
fn emitted_control_path(graph: &Graph, law: &Law) -> (EmitDag, Vec<Id>) {
    let mut dag = EmitDag::from_graph(graph);
    let passed = crate::emit::passes::run(&mut dag, &law.control_outputs());
    (dag, passed.outputs)
}

/// Generates the module of one model file (for `fj generate` and build scripts).
pub fn generate_file(path: &Path, options: &Options) -> Result<Generated, Error> {
    Pipeline::from_file(path)?.emit(options)
}
