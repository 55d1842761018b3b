//! The whole pipeline for one model: file → arm → checks → law → Rust module.

use std::path::Path;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::dynamics::{Arm, check_arm, lower_model};
use crate::emit::{FnSpec, Shape, emit_fn, fn_stats, pretty};
use crate::law::{GAIN_NAMES, Law};
use crate::model::{self, Model, ModelErrors, Reference};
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
    /// Let sums and products reuse the partial sums and products their
    /// function already computes ([`crate::sym::Graph::share_partial_sums`]).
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

/// One generated module and what it is made of.
pub struct Generated {
    /// The model name (the module's name).
    pub name: String,
    /// The module's source text (prettyplease-formatted Rust, no inner
    /// attributes, so it can be `include!`d inside a `mod`).
    pub code: String,
    /// Per emitted function: (name, lets, operation count).
    pub functions: Vec<(String, usize, crate::sym::OpCounts)>,
    /// Nodes of the graph after building everything.
    pub graph_nodes: usize,
    /// Whether the explicit partials were emitted.
    pub explicit_partials: bool,
    /// Whether D and g came from a kinematic chain (DH table or URDF).
    pub from_chain: bool,
    /// Files besides the model file that the module was generated from
    /// (a URDF), for build scripts' `rerun-if-changed`.
    pub inputs: Vec<std::path::PathBuf>,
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

    /// The control path as emitted: [`Pipeline::control_outputs`] after
    /// [`crate::sym::Graph::share_partial_sums`].
    pub fn emitted_control_outputs(&mut self) -> Vec<Id> {
        let outs = self.control_outputs();
        emission_passes(&mut self.graph, &outs)
    }

    /// Emits the Rust module.
    pub fn emit(&mut self, options: &Options) -> Result<Generated, Error> {
        let n = self.law.n;
        let partials = if options.explicit_partials {
            self.explicit_partials()
        } else {
            None
        };
        let mut specs = self.specs(partials);
        if options.share_partial_sums {
            for (spec, _) in &mut specs {
                spec.outputs = emission_passes(&mut self.graph, &spec.outputs);
            }
        }
        let g = &self.graph;
        // Symbol → Rust expression, by the symbol's name (`q1_0`, `kd`, …).
        let names: Vec<String> = (0..g.symbol_count())
            .map(|s| g.symbol_name(s as u32).to_string())
            .collect();
        let law_symbol = |s: u32| -> TokenStream { symbol_tokens(&names[s as usize], true) };
        let arm_symbol = |s: u32| -> TokenStream { symbol_tokens(&names[s as usize], false) };
        let mut fns = Vec::new();
        let mut functions = Vec::new();
        for (spec, arm_level) in &specs {
            let f: &dyn Fn(u32) -> TokenStream = if *arm_level { &arm_symbol } else { &law_symbol };
            fns.push(emit_fn(g, spec, f));
            let st = fn_stats(g, spec);
            functions.push((spec.name.clone(), st.lets, st.ops));
        }
        let items = self.constants();
        let n_lit = Literal::usize_unsuffixed(n);
        let partials = specs.iter().any(|(s, _)| s.name == "dalpha1_dq1");
        let partials_impl = if partials {
            quote! {
                #[inline]
                fn alpha1_partials(x: &LawInputs<f64, N>, gains: &Gains<f64>) -> Option<[[[f64; N]; N]; 5]> {
                    Some([
                        dalpha1_dq1(x, gains),
                        dalpha1_dq1d(x, gains),
                        dalpha1_dq1d_dot(x, gains),
                        dalpha1_dq1d_ddot(x, gains),
                        dalpha1_dp1(x, gains),
                    ])
                }
                #[inline]
                fn alpha2_partials(x: &LawInputs<f64, N>, gains: &Gains<f64>) -> Option<[[[f64; N]; N]; 7]> {
                    Some([
                        dalpha2_dq1(x, gains),
                        dalpha2_dx1(x, gains),
                        dalpha2_dq1d(x, gains),
                        dalpha2_dq1d_dot(x, gains),
                        dalpha2_dq1d_ddot(x, gains),
                        dalpha2_dq1d_d3(x, gains),
                        dalpha2_dp1(x, gains),
                    ])
                }
            }
        } else {
            quote! {
                #[inline]
                fn alpha1_partials(_: &LawInputs<f64, N>, _: &Gains<f64>) -> Option<[[[f64; N]; N]; 5]> {
                    None
                }
                #[inline]
                fn alpha2_partials(_: &LawInputs<f64, N>, _: &Gains<f64>) -> Option<[[[f64; N]; N]; 7]> {
                    None
                }
            }
        };
        let tokens = quote! {
            use crate::{ArmModel, ControlOutput, Gains, LawInputs, Real, Scenario};
            use crate::reference::{JointReference, Reference};

            /// Number of joints.
            pub const N: usize = #n_lit;
            /// Whether this module has the explicit partials (`dalpha1_dq1` …):
            /// the model file's `[options] explicit_partials`, by default on
            /// when they are small.
            pub const EXPLICIT_PARTIALS: bool = #partials;
            #items
            #(#fns)*

            /// This arm, for generic code ([`crate::Controller`]).
            #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
            pub struct Model;

            impl ArmModel<N> for Model {
                const NAME: &'static str = NAME;
                const DEFAULT_GAINS: Gains<f64> = DEFAULT_GAINS;
                const STIFFNESS: [f64; N] = STIFFNESS;
                const ACTUATOR_INERTIA: [f64; N] = ACTUATOR_INERTIA;
                const ACTUATOR_DAMPING: [f64; N] = ACTUATOR_DAMPING;
                const LIMITS: Option<[(f64, f64); N]> = LIMITS;
                const TORQUE_LIMITS: Option<[f64; N]> = TORQUE_LIMITS;
                const SCENARIO: Scenario<N> = SCENARIO;
                const EXPLICIT_PARTIALS: bool = EXPLICIT_PARTIALS;
                #[inline]
                fn control(x: &LawInputs<f64, N>, gains: &Gains<f64>) -> ControlOutput<f64, N> {
                    control(x, gains)
                }
                #[inline]
                fn inertia<T: Real>(q1: &[T; N]) -> [[T; N]; N] {
                    inertia(q1)
                }
                #[inline]
                fn coriolis<T: Real>(q1: &[T; N], dq1: &[T; N]) -> [[T; N]; N] {
                    coriolis(q1, dq1)
                }
                #[inline]
                fn gravity<T: Real>(q1: &[T; N]) -> [T; N] {
                    gravity(q1)
                }
                #[inline]
                fn alpha1<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T>) -> [T; N] {
                    alpha1(x, gains)
                }
                #[inline]
                fn rho1<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T>) -> [T; N] {
                    rho1(x, gains)
                }
                #[inline]
                fn alpha2<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T>) -> [T; N] {
                    alpha2(x, gains)
                }
                #[inline]
                fn v<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T>) -> [T; N] {
                    v(x, gains)
                }
                #[inline]
                fn rho2<T: Real>(x: &LawInputs<T, N>, gains: &Gains<T>) -> [T; N] {
                    rho2(x, gains)
                }
                #partials_impl
            }
        };
        let code = pretty(tokens).map_err(Error::Emit)?;
        let header = format!(
            "// Generated by fj from `{}` ({} joints). Do not edit: edit the model file and rebuild.\n\n",
            Path::new(self.model.file()).file_name().map_or_else(
                || self.model.file().to_string(),
                |f| f.to_string_lossy().into_owned()
            ),
            n
        );
        Ok(Generated {
            name: self.model.name.clone(),
            code: header + &code,
            functions,
            graph_nodes: self.graph.len(),
            explicit_partials: partials,
            from_chain: self.model.chain.is_some(),
            inputs: self.model.extra_inputs(),
        })
    }

    fn constants(&self) -> TokenStream {
        let m = &self.model;
        let name = &m.name;
        let f = |v: &[f64]| -> TokenStream {
            let lits = v.iter().map(|x| f64_lit(*x));
            quote!([#(#lits),*])
        };
        let k = f(&self.law.stiffness);
        let j = f(&self.law.actuator_inertia);
        let b = f(&self.law.actuator_damping);
        let gains = {
            let gl = &m.gains;
            let vals = [gl.lambda1, gl.kd, gl.l1, gl.k1, gl.k2, gl.l2].map(f64_lit);
            let names = GAIN_NAMES.map(|n| format_ident!("{}", n));
            quote!(Gains { #(#names: #vals),* })
        };
        let limits = match &m.limits {
            Some(l) => {
                let pairs = l.lower.iter().zip(&l.upper).map(|(lo, up)| {
                    let (lo, up) = (f64_lit(*lo), f64_lit(*up));
                    quote!((#lo, #up))
                });
                quote!(Some([#(#pairs),*]))
            }
            None => quote!(None),
        };
        let torque_limits = match &m.torque_limits {
            Some(t) => {
                let t = f(t);
                quote!(Some(#t))
            }
            None => quote!(None),
        };
        let s = &m.scenario;
        let refs = s.reference.iter().map(|r| match *r {
            Reference::Constant { value } => {
                let v = f64_lit(value);
                quote!(JointReference::Constant { value: #v })
            }
            Reference::Sinusoid {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                let [a, w, p, o] = [amplitude, omega, phase, offset].map(f64_lit);
                quote!(JointReference::Sinusoid { amplitude: #a, omega: #w, phase: #p, offset: #o })
            }
            Reference::PointToPoint {
                from,
                to,
                start,
                duration,
            } => {
                let [a, b, c, d] = [from, to, start, duration].map(f64_lit);
                quote!(JointReference::PointToPoint { from: #a, to: #b, start: #c, duration: #d })
            }
        });
        let (dur, q1, dq1, x1, x2) = (f64_lit(s.duration), f(&s.q1), f(&s.dq1), f(&s.x1), f(&s.x2));
        quote! {
            /// The model's name.
            pub const NAME: &str = #name;
            /// K, joint stiffness (diagonal).
            pub const STIFFNESS: [f64; N] = #k;
            /// J, actuator inertia (diagonal).
            pub const ACTUATOR_INERTIA: [f64; N] = #j;
            /// B, actuator damping (diagonal).
            pub const ACTUATOR_DAMPING: [f64; N] = #b;
            /// The model file's gains.
            pub const DEFAULT_GAINS: Gains<f64> = #gains;
            /// Joint position limits (lower, upper), if the model gives them.
            pub const LIMITS: Option<[(f64, f64); N]> = #limits;
            /// Actuator torque limits (|u_i| ≤ limit_i, N·m), if the model gives them.
            pub const TORQUE_LIMITS: Option<[f64; N]> = #torque_limits;
            /// The model file's default scenario.
            pub const SCENARIO: Scenario<N> = Scenario {
                duration: #dur,
                q1: #q1,
                dq1: #dq1,
                x1: #x1,
                x2: #x2,
                reference: Reference { joints: [#(#refs),*] },
            };
        }
    }

    /// The explicit partials to emit, if the model file asks for them or
    /// leaves the choice out and they are small ([`AUTO_PARTIALS_MAX_OPS`]).
    fn explicit_partials(&mut self) -> Option<Vec<crate::law::Partial>> {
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

    /// The functions to emit, with whether each reads arm-level inputs
    /// (`q1`, `dq1` arrays) rather than [`LawInputs`].
    fn specs(&self, partials: Option<Vec<crate::law::Partial>>) -> Vec<(FnSpec, bool)> {
        let n = self.law.n;
        let law = &self.law;
        let generic = quote!(<T: Real>);
        let law_params = quote!(x: &LawInputs<T, N>, gains: &Gains<T>);
        let vec_ret = quote!([T; N]);
        let mat_ret = quote!([[T; N]; N]);
        let flat = |m: &[Vec<Id>]| m.iter().flatten().copied().collect::<Vec<Id>>();
        let spec = |name: &str,
                    doc: &str,
                    params: TokenStream,
                    ret: TokenStream,
                    outputs: Vec<Id>,
                    shape: Shape| FnSpec {
            name: name.to_string(),
            doc: doc.to_string(),
            generics: generic.clone(),
            params,
            ret,
            scalar: quote!(T),
            outputs,
            shape,
            inline: false,
        };
        let mut out = vec![
            (
                spec(
                    "inertia",
                    "D(q1), the link inertia matrix (eq 1).",
                    quote!(q1: &[T; N]),
                    mat_ret.clone(),
                    flat(&law.arm.inertia),
                    Shape::Matrix(n, n),
                ),
                true,
            ),
            (
                spec(
                    "coriolis",
                    "C(q1, q̇1), the Coriolis matrix in Christoffel form (eq 1, Property P3).",
                    quote!(q1: &[T; N], dq1: &[T; N]),
                    mat_ret.clone(),
                    flat(&law.arm.coriolis),
                    Shape::Matrix(n, n),
                ),
                true,
            ),
            (
                spec(
                    "gravity",
                    "g(q1), the gravity vector (eq 1).",
                    quote!(q1: &[T; N]),
                    vec_ret.clone(),
                    law.arm.gravity.clone(),
                    Shape::Vector(n),
                ),
                true,
            ),
            (
                spec(
                    "alpha1",
                    "α1, the virtual control for x1 (eq 9, with the contract's correction of D(q1)'s argument):\n\
                     α1 = q1 + K⁻¹ [D(q1)(q̈1d − λ1 r̂1 + λ1² e1) + C(q1, q̂̇1) v1 + g(q1) − kd r̂1].",
                    law_params.clone(),
                    vec_ret.clone(),
                    law.alpha1.clone(),
                    Shape::Vector(n),
                ),
                false,
            ),
            (
                spec(
                    "rho1",
                    "ρ1 (after eq 19): ∂α1/∂q1 (q̇1d − λ1 e1) + ∂α1/∂q1d q̇1d + ∂α1/∂q̇1d q̈1d + ∂α1/∂q̈1d q1d⁽³⁾ + ∂α1/∂p1 ṗ1.",
                    law_params.clone(),
                    vec_ret.clone(),
                    law.rho1.clone(),
                    Shape::Vector(n),
                ),
                false,
            ),
            (
                spec(
                    "alpha2",
                    "α2, the virtual control for x̂2 (eq 21): α2 = −r̂1 − k1 z1 + ∂α1/∂q1 r̂1 + ρ1.",
                    law_params.clone(),
                    vec_ret.clone(),
                    law.alpha2.clone(),
                    Shape::Vector(n),
                ),
                false,
            ),
            (
                spec(
                    "v",
                    "v (after eq 29): v = z1 − ∂α2/∂x1 z2 + l2 z2.",
                    law_params.clone(),
                    vec_ret.clone(),
                    law.v.clone(),
                    Shape::Vector(n),
                ),
                false,
            ),
            (
                spec(
                    "rho2",
                    "ρ2 (after eq 27): J⁻¹K(x1 − q1) + J⁻¹B x̂2 − v + ∂α2/∂q1 (q̇1d − λ1 e1) + ∂α2/∂q1d q̇1d\n\
                     + ∂α2/∂q̇1d q̈1d + ∂α2/∂q̈1d q1d⁽³⁾ + ∂α2/∂q1d⁽³⁾ q1d⁽⁴⁾ + ∂α2/∂p1 ṗ1.",
                    law_params.clone(),
                    vec_ret.clone(),
                    law.rho2.clone(),
                    Shape::Vector(n),
                ),
                false,
            ),
        ];
        if let Some(partials) = partials {
            for p in partials {
                let wrt_doc = match p.wrt {
                    "q1" => "q1",
                    "x1" => "x1",
                    "q1d" => "q1d",
                    "q1d_dot" => "q̇1d",
                    "q1d_ddot" => "q̈1d",
                    "q1d_d3" => "q1d⁽³⁾",
                    _ => "p1",
                };
                let eq = if p.alpha == 1 { "eq 9" } else { "eq 21" };
                let doc = format!(
                    "∂α{}/∂{} ({eq}), the explicit n×n Jacobian: entry [i][j] is ∂α{}_i/∂{}_j, all other arguments held fixed.",
                    p.alpha, wrt_doc, p.alpha, wrt_doc
                );
                out.push((
                    spec(
                        &p.name,
                        &doc,
                        law_params.clone(),
                        mat_ret.clone(),
                        flat(&p.matrix),
                        Shape::Matrix(n, n),
                    ),
                    false,
                ));
            }
        }
        let mut outputs = law.u.clone();
        outputs.extend(&law.p1_dot);
        outputs.extend(&law.p2_dot);
        outputs.extend(&law.v);
        let mut control = spec(
            "control",
            "The fast control path: the torque u (eq 28) and the observer derivatives ṗ1 (eq 11) and ṗ2 (eq 24),\n\
             computed with directional derivatives of α1 and α2 along the estimated motion; no n×n Jacobian is formed.",
            law_params,
            quote!(ControlOutput<T, N>),
            outputs,
            Shape::Struct {
                path: quote!(ControlOutput),
                fields: vec![
                    ("u".to_string(), Shape::Vector(n)),
                    ("p1_dot".to_string(), Shape::Vector(n)),
                    ("p2_dot".to_string(), Shape::Vector(n)),
                    ("v".to_string(), Shape::Vector(n)),
                ],
            },
        );
        control.inline = true;
        out.push((control, false));
        out
    }
}

/// The graph passes run on each emitted function before emission:
/// constant coefficients factored, partial sums shared, shared factors
/// factored out (kept only where that lowers the function's operation
/// count: greedy factoring can cost common pairs), common pairs extracted.
fn emission_passes(g: &mut Graph, outputs: &[Id]) -> Vec<Id> {
    let factored = g.factor_constant_coefficients(outputs);
    let shared = g.share_partial_sums(&factored);
    let plain = g.extract_common_pairs(&shared);
    let with_factors = g.factor_common_factors(&shared);
    let with_factors = g.extract_common_pairs(&with_factors);
    if g.op_counts(&with_factors).total() < g.op_counts(&plain).total() {
        with_factors
    } else {
        plain
    }
}

/// The Rust expression that reads a graph symbol inside an emitted function.
fn symbol_tokens(name: &str, law_level: bool) -> TokenStream {
    if let Some((vec, idx)) = name.rsplit_once('_')
        && let Ok(i) = idx.parse::<usize>()
    {
        let i = Literal::usize_unsuffixed(i);
        let v = format_ident!("{}", vec);
        return if law_level && vec != "dq1" {
            quote!(x.#v[#i])
        } else {
            quote!(#v[#i])
        };
    }
    let g = format_ident!("{}", name);
    quote!(gains.#g)
}

fn f64_lit(v: f64) -> TokenStream {
    if v.is_finite() {
        let lit = Literal::f64_unsuffixed(v.abs());
        if v.is_sign_negative() && v != 0.0 {
            quote!(-#lit)
        } else {
            quote!(#lit)
        }
    } else if v.is_nan() {
        quote!(f64::NAN)
    } else if v > 0.0 {
        quote!(f64::INFINITY)
    } else {
        quote!(f64::NEG_INFINITY)
    }
}

/// Generates the module of one model file (for `fj generate` and build scripts).
pub fn generate_file(path: &Path, options: &Options) -> Result<Generated, Error> {
    Pipeline::from_file(path)?.emit(options)
}
