//! The module template: everything one generated module holds — its
//! constants, the functions of [`LAW_FUNCTIONS`] (and the explicit
//! partials), and the `ArmModel` impl, which `fjctrl`'s
//! `impl_arm_model!` macro writes next to the trait.

use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::path::{Path, PathBuf};

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::constants::{NamedConstants, f64_tokens, is_near_named};
use super::function::{FnSpec, Shape, emit_fn, fn_stats, pretty};
use super::table::{LAW_FUNCTIONS, LawFn, Reads, Returns, argument_symbol};
use super::{EmitDag, Rewrite, passes};
use crate::law::{GAIN_NAMES, Law, OUTPUT_NAMES, Partial, SymbolRef};
use crate::model::{Model, Reference};
use crate::sym::{Graph, Id, OpCounts};

/// One generated module and what it is made of.
pub struct Generated {
    /// The model name (the module's name).
    pub name: String,
    /// The module's source text (prettyplease-formatted Rust, no inner
    /// attributes, so it can be `include!`d inside a `mod`).
    pub code: String,
    /// Per emitted function: (name, lets, operation count).
    pub functions: Vec<(String, usize, OpCounts)>,
    /// Nodes of the graph after building everything (the explicit
    /// partials included); emission itself adds none.
    pub graph_nodes: usize,
    /// Whether the explicit partials were emitted.
    pub explicit_partials: bool,
    /// Whether D and g came from a kinematic chain (DH table or URDF).
    pub from_chain: bool,
    /// Files besides the model file that the module was generated from
    /// (a URDF), for build scripts' `rerun-if-changed`.
    pub inputs: Vec<PathBuf>,
}

/// How the module is emitted.
#[derive(Clone, Copy, Debug)]
pub struct EmitOptions {
    /// Run the emission passes ([`passes::run`]) on every function.
    pub passes: bool,
}

/// One function of the module before emission: its spec and cone.
struct Function {
    spec: FnSpec,
    dag: EmitDag,
    reads: Reads,
}

/// The module of `model`'s law: `partials` are the explicit partials to
/// emit, if any. An error means the emitted tokens did not parse (a bug in
/// fj).
pub fn emit_module(
    model: &Model,
    law: &Law,
    graph: &Graph,
    partials: Option<&[Partial]>,
    options: EmitOptions,
) -> Result<Generated, syn::Error> {
    let n = law.n;
    let constants = named_constants(model, law);
    let base = EmitDag::from_graph(graph);
    // The functions in module order: the table's (but the control path),
    // the explicit partials, the control path last.
    let (control, table): (Vec<&LawFn>, Vec<&LawFn>) = LAW_FUNCTIONS
        .iter()
        .partition(|f| f.returns == Returns::Control);
    let mut outputs: Vec<Vec<Id>> = table.iter().map(|f| (f.outputs)(law)).collect();
    for p in partials.unwrap_or(&[]) {
        outputs.push(p.matrix.iter().flatten().copied().collect());
    }
    outputs.extend(control.iter().map(|f| (f.outputs)(law)));
    // Each function's passes run on a copy of the graph of its own, so they
    // run in parallel and the result does not depend on their order.
    let mut cones = outputs
        .par_iter()
        .map(|outs| rewritten(&base, outs, options))
        .collect::<Vec<(EmitDag, Rewrite)>>()
        .into_iter();
    let mut next = || cones.next().expect("one cone per function");
    let mut functions: Vec<Function> = table
        .iter()
        .map(|f| function(f, law, next(), &constants))
        .collect();
    for p in partials.unwrap_or(&[]) {
        let wrt = argument_symbol(p.wrt);
        let eq = if p.alpha == 1 { "eq 9" } else { "eq 21" };
        let doc = format!(
            "∂α{a}/∂{wrt}, the explicit n×n Jacobian of α{a} ({eq}): entry `[i][j]` is \
             ∂α{a}_i/∂{wrt}_j, all other arguments held fixed (docs/control-law.md, section 4).",
            a = p.alpha
        );
        let row = LawFn {
            name: "",
            equation: eq,
            formula: "",
            reads: Reads::Law,
            returns: Returns::Matrix,
            outputs: |_| Vec::new(),
            inline: false,
        };
        let mut f = build(&row, &p.name, &doc, law, next(), &constants);
        // A Jacobian's entries are not the law's quantities.
        f.spec.names.clear();
        f.spec.factor_names.clear();
        functions.push(f);
    }
    for f in control {
        functions.push(function(f, law, next(), &constants));
    }

    let mut items = Vec::new();
    let mut stats = Vec::new();
    for f in &functions {
        let symbol = |s: u32| symbol_tokens(law.symbol_ref(s), graph.symbol_name(s), f.reads);
        items.push(emit_fn(&f.dag, &f.spec, &symbol));
        let st = fn_stats(&f.dag, &f.spec);
        stats.push((f.spec.name.clone(), st.lets, st.ops));
    }
    let explicit = partials.is_some();
    let names = |alpha: u8| -> Vec<proc_macro2::Ident> {
        partials
            .unwrap_or(&[])
            .iter()
            .filter(|p| p.alpha == alpha)
            .map(|p| format_ident!("{}", p.name))
            .collect()
    };
    let (a1, a2) = (names(1), names(2));
    let n_lit = Literal::usize_unsuffixed(n);
    let items_consts = module_constants(model, law);
    let tokens = quote! {
        use crate::{ControlOutput, Gains, LawInputs, Real, Scenario};
        use crate::reference::{JointReference, Reference};

        /// Number of joints.
        pub const N: usize = #n_lit;
        /// Whether this module has the explicit partials (`dalpha1_dq1` …):
        /// the model file's `[options] explicit_partials`, by default on
        /// when they are small.
        pub const EXPLICIT_PARTIALS: bool = #explicit;
        #items_consts
        #(#items)*

        crate::impl_arm_model! {
            alpha1_partials: [#(#a1),*],
            alpha2_partials: [#(#a2),*],
        }
    };
    let code = pretty(tokens)?;
    let file = Path::new(model.file());
    let header = format!(
        "// Generated by fj from `{}` ({} joints). Do not edit: edit the model file and rebuild.\n\n",
        file.file_name().map_or_else(
            || model.file().to_string(),
            |f| f.to_string_lossy().into_owned()
        ),
        n
    );
    Ok(Generated {
        name: model.name.clone(),
        code: header + &code,
        functions: stats,
        graph_nodes: graph.len(),
        explicit_partials: explicit,
        from_chain: model.chain.is_some(),
        inputs: model.extra_inputs(),
    })
}

/// The cone of `outputs` in a copy of `base`, rewritten by the passes
/// (if `options` says so).
fn rewritten(base: &EmitDag, outputs: &[Id], options: EmitOptions) -> (EmitDag, Rewrite) {
    let mut dag = base.clone();
    let rewrite = if options.passes {
        passes::run(&mut dag, outputs)
    } else {
        Rewrite::identity(&dag, outputs)
    };
    (dag, rewrite)
}

/// A function of the table, built from its rewritten cone.
fn function(
    f: &LawFn,
    law: &Law,
    cone: (EmitDag, Rewrite),
    constants: &NamedConstants,
) -> Function {
    let doc = format!("{}\n\nThe paper's {}.", f.formula, f.equation);
    build(f, f.name, &doc, law, cone, constants)
}

/// The spec of one function from its cone as [`rewritten`] made it (in a
/// copy of the graph of its own, so no function's rewrite depends on
/// another's), the law's named quantities followed into it.
fn build(
    f: &LawFn,
    name: &str,
    doc: &str,
    law: &Law,
    (dag, rewrite): (EmitDag, Rewrite),
    constants: &NamedConstants,
) -> Function {
    let n = law.n;
    // The law's named quantities in this cone, by the paper's names; the
    // first name of a node wins.
    let mut names: HashMap<Id, String> = HashMap::default();
    if f.reads == Reads::Law {
        for (quantity, ids) in law.named() {
            for (i, id) in ids.iter().enumerate() {
                if let Some(&image) = rewrite.image.get(id) {
                    names
                        .entry(image)
                        .or_insert_with(|| format!("{quantity}_{i}"));
                }
            }
        }
    }
    let (ret, shape) = match f.returns {
        Returns::Vector => (quote!([T; N]), Shape::Vector(n)),
        Returns::Matrix => (quote!([[T; N]; N]), Shape::Matrix(n, n)),
        Returns::Control => (
            quote!(ControlOutput<T, N>),
            Shape::Struct {
                path: quote!(ControlOutput),
                fields: OUTPUT_NAMES
                    .iter()
                    .map(|f| (f.to_string(), Shape::Vector(n)))
                    .collect(),
            },
        ),
    };
    let params = match f.reads {
        Reads::Arm { velocity } => {
            let mut p = vec![("q1".to_string(), quote!(&[T; N]))];
            if velocity {
                p.push(("dq1".to_string(), quote!(&[T; N])));
            }
            p
        }
        Reads::Law => vec![
            ("x".to_string(), quote!(&LawInputs<T, N>)),
            ("gains".to_string(), quote!(&Gains<T, N>)),
        ],
    };
    // u = J[…] (eq 28): the factor J of each u_i, by name.
    let mut factor_names: HashMap<Id, (f64, TokenStream)> = HashMap::default();
    if f.reads == Reads::Law {
        for (i, u) in law.u.iter().enumerate() {
            if let Some(&image) = rewrite.image.get(u) {
                let i_ = Literal::usize_unsuffixed(i);
                factor_names.insert(
                    image,
                    (law.actuator_inertia[i], quote!(ACTUATOR_INERTIA[#i_])),
                );
            }
        }
    }
    Function {
        spec: FnSpec {
            name: name.to_string(),
            doc: doc.to_string(),
            generics: quote!(<T: Real>),
            params,
            ret,
            scalar: quote!(T),
            outputs: rewrite.outputs,
            shape,
            inline: f.inline,
            names,
            factor_names,
            constants: constants.clone(),
        },
        dag,
        reads: f.reads,
    }
}

/// The constants the emitted functions write by name: K⁻¹, J⁻¹K and J⁻¹B
/// per joint (as the law multiplies by them), and the model file's
/// parameters (upper-case, as Rust constants are), where a literal is
/// exactly one of them ([`NamedConstants`]).
fn named_constants(model: &Model, law: &Law) -> NamedConstants {
    let mut c = NamedConstants::default();
    for (name, values) in [
        ("K_INV", &law.k_inv),
        ("J_INV_K", &law.j_inv_k),
        ("J_INV_B", &law.j_inv_b),
    ] {
        let ident = format_ident!("{}", name);
        for (i, &v) in values.iter().enumerate() {
            let i = Literal::usize_unsuffixed(i);
            c.add(v, quote!(#ident[#i]));
        }
    }
    for (name, v) in parameter_constants(model) {
        let ident = format_ident!("{}", name);
        c.add(v, quote!(#ident));
    }
    c
}

/// Names of the module's own items, which a parameter constant must not take.
const MODULE_ITEMS: [&str; 17] = [
    "N",
    "EXPLICIT_PARTIALS",
    "NAME",
    "STIFFNESS",
    "ACTUATOR_INERTIA",
    "ACTUATOR_DAMPING",
    "K_INV",
    "J_INV_K",
    "J_INV_B",
    "DEFAULT_GAINS",
    "LIMITS",
    "TORQUE_LIMITS",
    "DRIVE",
    "SCENARIO",
    "WAYPOINTS",
    "T",
    "Model",
];

/// The model file's parameters as module constants: (upper-case name,
/// value), leaving out names that would clash with the module's items or
/// with each other once upper-cased.
fn parameter_constants(model: &Model) -> Vec<(String, f64)> {
    let upper: Vec<(String, f64)> = model
        .parameters
        .iter()
        .map(|(p, v)| (p.to_uppercase(), *v))
        .collect();
    upper
        .iter()
        .filter(|(u, _)| {
            u.chars().any(|c| c.is_ascii_alphabetic())
                && !MODULE_ITEMS.contains(&u.as_str())
                && upper.iter().filter(|(o, _)| o == u).count() == 1
        })
        .cloned()
        .collect()
}

/// A constant item's value: `core::f64::consts` names where exact, and
/// whether a literal near π & co. is written (`clippy::approx_constant`).
fn value(v: f64, near: &mut bool) -> TokenStream {
    let t = f64_tokens(v.abs(), false);
    *near |= is_near_named(v.abs());
    if v.is_sign_negative() && v != 0.0 {
        quote!(-#t)
    } else {
        t
    }
}

/// `#[allow(clippy::approx_constant)]` if `near`.
fn allow_near(near: bool) -> Option<TokenStream> {
    near.then(|| quote!(#[allow(clippy::approx_constant)]))
}

/// The module's constants: name, K, J, B and the named constants the
/// functions use, gains, limits, scenario, parameters.
fn module_constants(model: &Model, law: &Law) -> TokenStream {
    let name = &model.name;
    let item = |doc: &str, ident: &str, ty: TokenStream, v: &[f64]| -> TokenStream {
        let mut near = false;
        let lits: Vec<TokenStream> = v.iter().map(|x| value(*x, &mut near)).collect();
        let allow = allow_near(near);
        let ident = format_ident!("{}", ident);
        quote! {
            #[doc = #doc]
            #allow
            pub const #ident: #ty = [#(#lits),*];
        }
    };
    let k = item(
        " K, joint stiffness (diagonal), N·m/rad.",
        "STIFFNESS",
        quote!([f64; N]),
        &law.stiffness,
    );
    let j = item(
        " J, actuator inertia (diagonal), kg·m².",
        "ACTUATOR_INERTIA",
        quote!([f64; N]),
        &law.actuator_inertia,
    );
    let b = item(
        " B, actuator damping (diagonal), N·m·s/rad.",
        "ACTUATOR_DAMPING",
        quote!([f64; N]),
        &law.actuator_damping,
    );
    let k_inv = item(
        " K⁻¹, as α1 (eq 9) multiplies by it.",
        "K_INV",
        quote!([f64; N]),
        &law.k_inv,
    );
    let j_inv_k = item(
        " J⁻¹K, as ρ2 multiplies by it.",
        "J_INV_K",
        quote!([f64; N]),
        &law.j_inv_k,
    );
    let j_inv_b = item(
        " J⁻¹B, as ρ2 multiplies by it.",
        "J_INV_B",
        quote!([f64; N]),
        &law.j_inv_b,
    );
    let mut near = false;
    let gains = {
        let gl = &model.gains;
        let vals: Vec<TokenStream> = gl
            .as_ref::<[f64]>()
            .to_array()
            .iter()
            .map(|g| {
                let per_joint = g.iter().map(|v| value(*v, &mut near));
                quote!([#(#per_joint),*])
            })
            .collect();
        let names = GAIN_NAMES.map(|n| format_ident!("{}", n));
        quote!(Gains { #(#names: #vals),* })
    };
    let gains_allow = allow_near(std::mem::take(&mut near));
    let limits = match &model.limits {
        Some(l) => {
            let pairs: Vec<TokenStream> = l
                .lower
                .iter()
                .zip(&l.upper)
                .map(|(lo, up)| {
                    let (lo, up) = (value(*lo, &mut near), value(*up, &mut near));
                    quote!((#lo, #up))
                })
                .collect();
            quote!(Some([#(#pairs),*]))
        }
        None => quote!(None),
    };
    let limits_allow = allow_near(std::mem::take(&mut near));
    let torque_limits = match &model.torque_limits {
        Some(t) => {
            let lits: Vec<TokenStream> = t.iter().map(|x| value(*x, &mut near)).collect();
            quote!(Some([#(#lits),*]))
        }
        None => quote!(None),
    };
    let torque_allow = allow_near(std::mem::take(&mut near));
    let drive = match &model.drive {
        Some(d) => {
            let [delay, measurement_delay, friction_velocity] =
                [d.delay, d.measurement_delay, d.friction_velocity].map(|x| value(x, &mut near));
            let friction: Vec<TokenStream> = d
                .friction_fields()
                .iter()
                .map(|(name, v)| {
                    let name = format_ident!("{}", name);
                    let lits = v.iter().map(|x| value(*x, &mut near));
                    quote!(#name: [#(#lits),*])
                })
                .collect();
            quote!(Some(fjcore::Drive {
                delay: #delay,
                measurement_delay: #measurement_delay,
                #(#friction,)*
                friction_velocity: #friction_velocity,
            }))
        }
        None => quote!(None),
    };
    let drive_allow = allow_near(std::mem::take(&mut near));
    let s = &model.scenario;
    let refs: Vec<TokenStream> = s
        .reference
        .iter()
        .map(|r| match *r {
            Reference::Constant { value: v } => {
                let v = value(v, &mut near);
                quote!(JointReference::Constant { value: #v })
            }
            Reference::Sinusoid {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                let [a, w, p, o] = [amplitude, omega, phase, offset].map(|x| value(x, &mut near));
                quote!(JointReference::Sinusoid { amplitude: #a, omega: #w, phase: #p, offset: #o })
            }
            Reference::PointToPoint {
                from,
                to,
                start,
                duration,
            } => {
                let [a, b, c, d] = [from, to, start, duration].map(|x| value(x, &mut near));
                quote!(JointReference::PointToPoint { from: #a, to: #b, start: #c, duration: #d })
            }
        })
        .collect();
    let vector = |v: &[f64], near: &mut bool| -> TokenStream {
        let lits: Vec<TokenStream> = v.iter().map(|x| value(*x, near)).collect();
        quote!([#(#lits),*])
    };
    let dur = value(s.duration, &mut near);
    let (q1, dq1, x1, x2) = (
        vector(&s.q1, &mut near),
        vector(&s.dq1, &mut near),
        vector(&s.x1, &mut near),
        vector(&s.x2, &mut near),
    );
    let scenario_allow = allow_near(std::mem::take(&mut near));
    let waypoints = match &model.waypoints {
        Some(w) => {
            let list = |v: &[f64], near: &mut bool| -> TokenStream {
                let lits: Vec<TokenStream> = v.iter().map(|x| value(*x, near)).collect();
                quote!(&[#(#lits),*])
            };
            let times = list(&w.data.times, &mut near);
            let positions = list(&w.data.positions, &mut near);
            let mut optional = |v: &Option<Vec<f64>>| match v {
                Some(v) => {
                    let l = list(v, &mut near);
                    quote!(Some(#l))
                }
                None => quote!(None),
            };
            let (velocities, accelerations) = (
                optional(&w.data.velocities),
                optional(&w.data.accelerations),
            );
            quote!(Some(fjcore::WaypointData {
                times: #times,
                positions: #positions,
                velocities: #velocities,
                accelerations: #accelerations,
            }))
        }
        None => quote!(None),
    };
    let waypoints_allow = allow_near(std::mem::take(&mut near));
    let parameters = parameter_constants(model).into_iter().map(|(upper, v)| {
        let original = model
            .parameters
            .iter()
            .find(|(p, _)| p.to_uppercase() == upper)
            .map_or(upper.as_str(), |(p, _)| p.as_str());
        let doc = format!(" The model file's parameter `{original}`.");
        let mut near = false;
        let lit = value(v, &mut near);
        let allow = allow_near(near);
        let ident = format_ident!("{}", upper);
        quote! {
            #[doc = #doc]
            #allow
            pub const #ident: f64 = #lit;
        }
    });
    quote! {
        /// The model's name.
        pub const NAME: &str = #name;
        #k
        #j
        #b
        #k_inv
        #j_inv_k
        #j_inv_b
        #(#parameters)*
        /// The model file's gains.
        #gains_allow
        pub const DEFAULT_GAINS: Gains<f64, N> = #gains;
        /// Joint position limits (lower, upper), rad, if the model gives them.
        #limits_allow
        pub const LIMITS: Option<[(f64, f64); N]> = #limits;
        /// Actuator torque limits (|u_i| ≤ limit_i, N·m), if the model gives them.
        #torque_allow
        pub const TORQUE_LIMITS: Option<[f64; N]> = #torque_limits;
        /// The real drive's delays (control periods) and friction (N·m,
        /// N·m·s/rad, link side), if the model file has a `[drive]` table.
        #drive_allow
        pub const DRIVE: Option<fjcore::Drive<[f64; N]>> = #drive;
        /// The model file's default scenario.
        #scenario_allow
        pub const SCENARIO: Scenario<N> = Scenario {
            duration: #dur,
            q1: #q1,
            dq1: #dq1,
            x1: #x1,
            x2: #x2,
            reference: Reference { joints: [#(#refs),*] },
        };
        /// The model file's `[scenario] waypoints`, when the scenario's
        /// reference is a planner's trajectory (waypoint k's value of joint
        /// j at `k·N + j`, checked by the generator); `SCENARIO.reference`
        /// then holds each joint at the first waypoint.
        #waypoints_allow
        pub const WAYPOINTS: Option<fjcore::WaypointData<&'static [f64]>> = #waypoints;
    }
}

/// The Rust expression that reads a graph symbol inside an emitted
/// function, from what the law says the symbol is (`what`): `x.q1[0]`,
/// `gains.kd[0]` for the law's functions, `q1[0]`, `dq1[0]` for the arm's.
/// A symbol that is none of the law's (`what` is `None`) is written by its
/// `name`, so that the emitted module fails to compile naming it rather
/// than reading the wrong value.
fn symbol_tokens(what: Option<SymbolRef>, name: &str, reads: Reads) -> TokenStream {
    let Some(what) = what else {
        let raw = format_ident!("{}", name.replace('.', "_"));
        return quote!(#raw);
    };
    let v = format_ident!("{}", what.vector());
    let i = Literal::usize_unsuffixed(what.joint());
    match what {
        SymbolRef::Gain { .. } => quote!(gains.#v[#i]),
        SymbolRef::Input { .. } if reads == Reads::Law => quote!(x.#v[#i]),
        SymbolRef::Input { .. } | SymbolRef::LinkVelocity { .. } => quote!(#v[#i]),
    }
}
