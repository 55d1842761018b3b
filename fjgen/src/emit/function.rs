//! One emitted function: the cone of some outputs of a [`Dag`] as a Rust
//! `pub fn` of straight-line `let`s ([`emit_fn`]); see the module
//! documentation of [`crate::emit`] for what the code looks like.

use rustc_hash::FxHashMap as HashMap;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{ToTokens, format_ident, quote};

use super::constants::{NamedConstants, f64_tokens, is_near_named};
use super::expr::{Expr, Op};
use crate::sym::{Dag, Id, Node, OpCounts};
use plan::{Let, Plan};

mod plan;

/// Inlined expressions deeper than this (in graph nodes) are `let`-bound.
pub const MAX_INLINE_DEPTH: usize = 12;

/// A function with more `let`s than this emits them in blocks of
/// [`LET_BLOCK`] (see [`emit_fn`]).
pub const MAX_FLAT_LETS: usize = 1024;

/// `let`s per block in a function longer than [`MAX_FLAT_LETS`].
pub const LET_BLOCK: usize = 256;

/// How the outputs of a function are returned. The outputs of
/// [`FnSpec::outputs`] are consumed in order, depth first.
#[derive(Clone, Debug)]
pub enum Shape {
    /// One output, returned as is.
    Scalar,
    /// `n` outputs as an array `[e0, e1, …]`.
    Vector(usize),
    /// `r · c` outputs, row-major, as an array of rows `[[…], …]`.
    Matrix(usize, usize),
    /// A struct literal `path { field: <shape>, … }`.
    Struct {
        /// The struct's path, e.g. `quote!(ControlOutput)` or `quote!(Out::<T>)`.
        path: TokenStream,
        /// Field names and their shapes, in output order.
        fields: Vec<(String, Shape)>,
    },
}

impl Shape {
    /// Number of outputs the shape consumes.
    pub fn len(&self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vector(n) => *n,
            Shape::Matrix(r, c) => r * c,
            Shape::Struct { fields, .. } => fields.iter().map(|(_, s)| s.len()).sum(),
        }
    }

    /// True when the shape consumes no output.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Everything about one emitted function except its body.
#[derive(Clone, Debug)]
pub struct FnSpec {
    /// The function's name.
    pub name: String,
    /// The full doc comment (may span lines), emitted as `#[doc = …]` lines.
    pub doc: String,
    /// Generic parameters including the angle brackets, e.g. `quote!(<T: Real>)`, or empty.
    pub generics: TokenStream,
    /// The parameters: name and type, e.g. `("x", quote!(&LawInputs<T, N>))`.
    /// A parameter that no symbol read starts with (see [`emit_fn`]) is
    /// written `_name`.
    pub params: Vec<(String, TokenStream)>,
    /// The return type, e.g. `quote!([T; N])`.
    pub ret: TokenStream,
    /// The scalar type, for constants that stand alone: `quote!(T)` or `quote!(f64)`.
    pub scalar: TokenStream,
    /// The returned nodes, flat, in [`Shape`] order.
    pub outputs: Vec<Id>,
    /// How the outputs are returned.
    pub shape: Shape,
    /// Adds `#[inline(always)]`: `control` is inlined into each model's
    /// FMA-compiled wrapper (`fjctrl::impl_arm_model!`), where it must be
    /// compiled with the wrapper's target features.
    pub inline: bool,
    /// Names for nodes that are named quantities (`e1_0`, `z1_1`): such a
    /// node is always `let`-bound, under that name. Other bound nodes are `tK`.
    pub names: HashMap<Id, String>,
    /// Products whose constant factor is a named quantity of the law (the
    /// J of `u = J[…]`): node → (the factor's value, its name). Written by
    /// name where the node's factor still has that value.
    pub factor_names: HashMap<Id, (f64, TokenStream)>,
    /// Constants written by name (see [`NamedConstants`]).
    pub constants: NamedConstants,
}

/// Statistics of one emitted function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FnStats {
    /// Number of `let` statements (a `sin_cos` pair counts once).
    pub lets: usize,
    /// Operation counts of the outputs' cone ([`crate::sym::op_counts`]).
    pub ops: OpCounts,
}

/// Emits `spec` as a `pub fn` item. `symbol(k)` is the Rust expression
/// that reads the graph's symbol `k` (as in [`Node::Sym`]), e.g.
/// `quote!(x.q1[0])` or `quote!(gains.kd[0])`; it is called once per symbol
/// and the result is reused at every read (parenthesised if it is not a
/// path, field, index, call or literal).
///
/// Every `let` opens a scope nested in the previous one, and rustc's debug
/// information recurses over that nesting: a few thousand `let`s in one
/// block overflow rustc's stack (measured: 3 000 do at `-g`, whatever the
/// optimisation level). A function with more than [`MAX_FLAT_LETS`] lets
/// therefore emits them in blocks of [`LET_BLOCK`], each of which hands on
/// the names later blocks read, `let (t7, t9) = { let t0 = …; …; (t7, t9) };`,
/// so nesting stays below `LET_BLOCK + lets / LET_BLOCK` at any size. The
/// values are the same; optimised code is the same straight-line program.
///
/// # Panics
/// If `spec.shape` does not consume exactly `spec.outputs.len()` outputs,
/// or if `spec.name` or a struct field name is not a Rust identifier.
pub fn emit_fn<D: Dag>(
    graph: &D,
    spec: &FnSpec,
    symbol: &dyn Fn(u32) -> TokenStream,
) -> TokenStream {
    assert_eq!(
        spec.shape.len(),
        spec.outputs.len(),
        "the shape of `{}` does not match its {} outputs",
        spec.name,
        spec.outputs.len()
    );
    let plan = Plan::new(graph, &spec.outputs, &spec.names);
    let em = Emitter {
        graph,
        plan: &plan,
        scalar: &spec.scalar,
        scalar_is_f64: spec.scalar.to_string() == "f64",
        symbols: symbols_of(graph, &plan.cone, symbol),
        constants: &spec.constants,
        factor_names: &spec.factor_names,
        near_named: std::cell::Cell::new(false),
    };

    let mut outputs = spec.outputs.iter();
    let body = em.shaped(&spec.shape, &mut outputs);
    let lets = em.statements(&spec.outputs);
    // Parameters no symbol read starts with are unused: `_name`.
    let params = spec.params.iter().map(|(name, ty)| {
        let used = em.symbols.values().any(|e| {
            e.to_token_stream()
                .into_iter()
                .next()
                .is_some_and(|t| t.to_string() == *name)
        });
        let ident = if used {
            format_ident!("{}", name)
        } else {
            format_ident!("_{}", name)
        };
        quote!(#ident: #ty)
    });
    // clippy::approx_constant flags literals near π & co. that are model
    // values, not approximations: allowed where one occurs.
    let approx = em
        .near_named
        .get()
        .then(|| quote!(#[allow(clippy::approx_constant)]));

    let doc = spec.doc.lines().map(|line| {
        let line = if line.is_empty() {
            String::new()
        } else {
            format!(" {line}")
        };
        quote!(#[doc = #line])
    });
    let inline = spec.inline.then(|| quote!(#[inline(always)]));
    let name = Ident::new(&spec.name, Span::call_site());
    let FnSpec { generics, ret, .. } = spec;
    quote! {
        #(#doc)*
        #inline
        #approx
        pub fn #name #generics (#(#params),*) -> #ret {
            #lets
            #body
        }
    }
}

/// Pretty-prints a whole file's tokens (parsed as a [`syn::File`], printed
/// with prettyplease). An error means the tokens are not a Rust file.
pub fn pretty(tokens: TokenStream) -> Result<String, syn::Error> {
    syn::parse2::<syn::File>(tokens).map(|file| prettyplease::unparse(&file))
}

/// The statistics of the function [`emit_fn`] makes of `spec`.
pub fn fn_stats<D: Dag>(graph: &D, spec: &FnSpec) -> FnStats {
    FnStats {
        lets: Plan::new(graph, &spec.outputs, &spec.names).lets.len(),
        ops: crate::sym::op_counts(graph, &spec.outputs),
    }
}

/// The symbol reads of a cone, each asked of the callback once.
fn symbols_of<D: Dag>(
    graph: &D,
    cone: &[Id],
    symbol: &dyn Fn(u32) -> TokenStream,
) -> HashMap<u32, Expr> {
    cone.iter()
        .filter_map(|&id| graph.symbol_of(id))
        .map(|k| {
            let t = symbol(k);
            let postfix = matches!(
                syn::parse2::<syn::Expr>(t.clone()),
                Ok(syn::Expr::Path(_)
                    | syn::Expr::Field(_)
                    | syn::Expr::Index(_)
                    | syn::Expr::Call(_)
                    | syn::Expr::MethodCall(_)
                    | syn::Expr::Paren(_)
                    | syn::Expr::Lit(_))
            );
            (k, Expr::atom(if postfix { t } else { quote!((#t)) }))
        })
        .collect()
}

/// A product as (the rest, one factor), written `rest.mul_add(factor, …)`.
type MulAddSplit = (Expr, Expr);

struct Emitter<'a, D> {
    graph: &'a D,
    plan: &'a Plan,
    scalar: &'a TokenStream,
    scalar_is_f64: bool,
    symbols: HashMap<u32, Expr>,
    constants: &'a NamedConstants,
    factor_names: &'a HashMap<Id, (f64, TokenStream)>,
    /// Set when a literal close to a `core::f64::consts` value is written.
    near_named: std::cell::Cell<bool>,
}

impl<D: Dag> Emitter<'_, D> {
    /// The `let` statements: flat, or in blocks for a long function (see
    /// [`emit_fn`]).
    fn statements(&self, outputs: &[Id]) -> TokenStream {
        let lets = &self.plan.lets;
        if lets.len() <= MAX_FLAT_LETS {
            let stmts = lets.iter().map(|l| self.let_stmt(l));
            return quote!(#(#stmts)*);
        }
        // The last block that reads each bound node (usize::MAX: the
        // returned expression does).
        let mut last_read: HashMap<Id, usize> = HashMap::default();
        for (k, l) in lets.iter().enumerate() {
            let block = k / LET_BLOCK;
            let root = match l {
                Let::Single(id, _) => *id,
                Let::SinCos { arg, .. } => *arg,
            };
            let direct = matches!(l, Let::SinCos { .. });
            self.names_read(root, direct, &mut |id| {
                last_read.insert(id, block);
            });
        }
        for &o in outputs {
            self.names_read(o, true, &mut |id| {
                last_read.insert(id, usize::MAX);
            });
        }
        let mut out = TokenStream::new();
        for (b, chunk) in lets.chunks(LET_BLOCK).enumerate() {
            let mut live: Vec<&Ident> = Vec::new();
            for l in chunk {
                let defined: Vec<(Id, &Ident)> = match l {
                    Let::Single(id, name) => vec![(*id, name)],
                    Let::SinCos { ids, sin, cos, .. } => vec![(ids.0, sin), (ids.1, cos)],
                };
                for (id, name) in defined {
                    if last_read.get(&id).is_some_and(|&r| r > b) {
                        live.push(name);
                    }
                }
            }
            let stmts = chunk.iter().map(|l| self.let_stmt(l));
            out.extend(quote! {
                let (#(#live,)*) = {
                    #(#stmts)*
                    (#(#live,)*)
                };
            });
        }
        out
    }

    /// Calls `f` on every bound node that the expression of `id` reads: `id`
    /// itself if `direct` and it is bound, else through its inlined operands.
    fn names_read(&self, id: Id, direct: bool, f: &mut impl FnMut(Id)) {
        if direct && self.is_named(id) {
            f(id);
            return;
        }
        let mut stack = vec![id];
        let mut first = true;
        while let Some(n) = stack.pop() {
            if !first && self.is_named(n) {
                f(n);
                continue;
            }
            first = false;
            self.graph.for_each_operand(n, |o| stack.push(o));
        }
    }

    fn let_stmt(&self, l: &Let) -> TokenStream {
        match l {
            Let::Single(id, name) => {
                let e = self.node(*id);
                quote!(let #name = #e;)
            }
            Let::SinCos { arg, sin, cos, .. } => {
                let a = self.operand(*arg).call("sin_cos");
                quote!(let (#sin, #cos) = #a;)
            }
        }
    }

    /// The returned expression for `shape`, consuming outputs.
    fn shaped(&self, shape: &Shape, outputs: &mut std::slice::Iter<'_, Id>) -> TokenStream {
        let mut next = || {
            let id = *outputs.next().expect("shape length checked");
            self.operand(id).to_token_stream()
        };
        match shape {
            Shape::Scalar => next(),
            Shape::Vector(n) => {
                let es: Vec<TokenStream> = (0..*n).map(|_| next()).collect();
                quote!([#(#es),*])
            }
            Shape::Matrix(r, c) => {
                let rows: Vec<TokenStream> = (0..*r)
                    .map(|_| {
                        let es: Vec<TokenStream> = (0..*c).map(|_| next()).collect();
                        quote!([#(#es),*])
                    })
                    .collect();
                quote!([#(#rows),*])
            }
            Shape::Struct { path, fields } => {
                let fs: Vec<TokenStream> = fields
                    .iter()
                    .map(|(name, s)| {
                        let f = Ident::new(name, Span::call_site());
                        let v = self.shaped(s, outputs);
                        quote!(#f: #v)
                    })
                    .collect();
                quote!(#path { #(#fs),* })
            }
        }
    }

    fn is_named(&self, id: Id) -> bool {
        self.plan.names.contains_key(&id)
    }

    /// A node as an operand: its name, symbol read, constant, or inlined expression.
    fn operand(&self, id: Id) -> Expr {
        if let Some(n) = self.plan.names.get(&id) {
            return Expr::name(n);
        }
        match self.graph.node(id) {
            Node::Const(b) => self.standalone(f64::from_bits(*b)),
            Node::Sym(k) => self.symbols[k].clone(),
            _ => self.node(id),
        }
    }

    /// The expression computing a (non-leaf) node.
    fn node(&self, id: Id) -> Expr {
        match self.graph.node(id) {
            Node::Const(_) | Node::Sym(_) => self.operand(id),
            Node::Add(ops) => self.sum(ops),
            Node::Mul(ops) => {
                let (c, factors) = self.split_coef(ops);
                if let Some((v, name)) = self.factor_names.get(&id)
                    && c == *v
                    && !factors.is_empty()
                {
                    let m = self.product(factors, 1.0);
                    return m.times_flat(Expr::atom(name.clone()));
                }
                let m = self.product(factors, c.abs());
                if c < 0.0 { m.negated() } else { m }
            }
            Node::Pow(b, e) => match self.graph.as_const(*e) {
                Some(v) => self.power(*b, v),
                None => self.operand(*b).call_with("powd", self.operand(*e)),
            },
            Node::Func(f, a) => self.operand(*a).call(f.name()),
        }
    }

    fn split_coef<'o>(&self, ops: &'o [Id]) -> (f64, &'o [Id]) {
        match self.graph.as_const(ops[0]) {
            Some(c) => (c, &ops[1..]),
            None => (1.0, ops),
        }
    }

    /// A sum: negative terms subtracted, a positive term first when there is
    /// one, the constant last.
    fn sum(&self, ops: &[Id]) -> Expr {
        // The graph folds a sum's constants into one; the emission passes
        // keep that, but every constant is written in any case, so that the
        // code computes the node whatever its shape.
        let mut constants = Vec::new();
        // Each term: whether it is subtracted, its expression, and for an
        // inlined product its split into (the rest, one factor), by which
        // it is added as `rest.mul_add(±factor, sum so far)`.
        let mut terms: Vec<(bool, Expr, Option<MulAddSplit>)> = Vec::with_capacity(ops.len());
        for &o in ops {
            if let Some(c) = self.graph.as_const(o) {
                constants.push(c);
                continue;
            }
            let product = match self.graph.node(o) {
                Node::Mul(m) if !self.is_named(o) => Some(self.split_coef(m)),
                _ => None,
            };
            match product {
                Some((c, factors)) if c < 0.0 => {
                    let whole = self.product(factors, -c);
                    terms.push((true, whole, self.mul_add_split(factors, -c)));
                }
                Some((c, factors)) => {
                    terms.push((false, self.operand(o), self.mul_add_split(factors, c)));
                }
                None => terms.push((false, self.operand(o), None)),
            }
        }
        if let Some(p) = terms.iter().position(|(neg, ..)| !neg) {
            let t = terms.remove(p);
            terms.insert(0, t);
        }
        let mut terms = terms.into_iter();
        let Some((neg, first, _)) = terms.next() else {
            return self.standalone(constants.iter().sum());
        };
        let mut acc = if neg { first.negated() } else { first };
        for (neg, t, split) in terms {
            acc = match split {
                Some((rest, factor)) => {
                    let factor = if neg { factor.negated() } else { factor };
                    rest.mul_add(factor, acc)
                }
                None => acc.bin(if neg { Op::Sub } else { Op::Add }, t),
            };
        }
        for c in constants {
            let op = if c < 0.0 { Op::Sub } else { Op::Add };
            acc = acc.bin(op, self.coefficient(c.abs()));
        }
        acc
    }

    /// A product `c · Π factors` (c > 0) split as (the rest, one factor)
    /// for `rest.mul_add(factor, …)`: the coefficient is the factor if it
    /// is not 1, else the last factor. `None` for a product with a
    /// denominator or of one factor alone.
    fn mul_add_split(&self, factors: &[Id], c: f64) -> Option<MulAddSplit> {
        let divides = factors
            .iter()
            .any(|&f| self.denominator(f, factors).is_some());
        if divides || factors.is_empty() {
            return None;
        }
        if c != 1.0 {
            return Some((self.product(factors, 1.0), self.standalone(c)));
        }
        let (last, rest) = factors.split_last()?;
        if rest.is_empty() {
            return None;
        }
        Some((self.product(rest, 1.0), self.operand(*last)))
    }

    /// `(b, v)` if the factor `f` of a product of `factors` is written in
    /// its denominator as `b^v`: an inlined power `b^-v` with v > 0, unless
    /// `b` is a factor too (`x / x` would trip clippy::eq_op; such a factor
    /// stays `x.recip()`).
    fn denominator(&self, f: Id, factors: &[Id]) -> Option<(Id, f64)> {
        if self.is_named(f) {
            return None;
        }
        let Node::Pow(b, e) = self.graph.node(f) else {
            return None;
        };
        let v = self.graph.as_const(*e)?;
        (v < 0.0 && !factors.contains(b)).then_some((*b, -v))
    }

    /// `|c| · Π factors`, with negative constant powers as a denominator.
    fn product(&self, factors: &[Id], c: f64) -> Expr {
        let mut num: Vec<Expr> = Vec::with_capacity(factors.len() + 1);
        let mut den: Vec<Expr> = Vec::new();
        for &f in factors {
            if let Some((b, v)) = self.denominator(f, factors) {
                den.push(self.power(b, v));
            } else {
                num.push(self.operand(f));
            }
        }
        if c != 1.0 {
            if num.is_empty() {
                num.push(self.standalone(c));
            } else {
                num.push(self.coefficient(c));
            }
        }
        // Squares `x * x` among the factors are spliced in: `a * x * x`, not `a * (x * x)`.
        let fold = |es: Vec<Expr>| es.into_iter().reduce(Expr::times_flat);
        match (fold(num), fold(den)) {
            (Some(n), Some(d)) => n.bin(Op::Div, d),
            (Some(n), None) => n,
            (None, Some(d)) => {
                if factors.len() == 1 {
                    // A lone x^-n: x.recip() or x.powi(-n) rather than 1/x.
                    self.operand(factors[0])
                } else {
                    d.call("recip")
                }
            }
            (None, None) => self.standalone(c),
        }
    }

    /// `base ^ v` for a constant `v`.
    fn power(&self, base: Id, v: f64) -> Expr {
        let b = self.operand(base);
        match int_exponent(v) {
            Some(1) => b,
            Some(2) if self.is_named(base) || self.graph.symbol_of(base).is_some() => {
                b.clone().bin(Op::Mul, b)
            }
            Some(-1) => b.call("recip"),
            Some(n) => b.call_with(
                "powi",
                Expr::atom(Literal::i32_unsuffixed(n).to_token_stream()),
            ),
            None if v == 0.5 => b.call("sqrt"),
            None => {
                let t = f64_tokens(v.abs(), false);
                b.call_with("powf", Expr::atom(if v < 0.0 { quote!(-#t) } else { t }))
            }
        }
    }

    /// The tokens of a non-negative constant: its name if it has one
    /// ([`NamedConstants`]), else its literal.
    fn literal(&self, v: f64, suffixed: bool) -> TokenStream {
        if let Some(name) = self.constants.name_of(v) {
            return name.clone();
        }
        if is_near_named(v) {
            self.near_named.set(true);
        }
        f64_tokens(v, suffixed)
    }

    /// A constant that combines with a scalar on its left: an unsuffixed
    /// `f64` literal, a named constant, a `core::f64::consts` name or a
    /// non-finite constant.
    fn coefficient(&self, v: f64) -> Expr {
        Expr::atom(self.literal(v, false))
    }

    /// An `f64` argument (may be negative).
    fn f64_arg(&self, v: f64) -> Expr {
        let t = self.literal(v.abs(), false);
        Expr::atom(if v < 0.0 { quote!(-#t) } else { t })
    }

    /// A constant that stands alone, as a value of the scalar type.
    fn standalone(&self, v: f64) -> Expr {
        if self.scalar_is_f64 {
            let t = self.literal(v.abs(), true);
            let e = Expr::atom(t);
            if v < 0.0 { e.negated() } else { e }
        } else {
            let scalar = self.scalar;
            let arg = self.f64_arg(v);
            Expr::atom(quote!(#scalar::from(#arg)))
        }
    }
}

/// Integer exponents, exactly as the graph's evaluator (`Tape`) treats them.
fn int_exponent(v: f64) -> Option<i32> {
    if v.fract() == 0.0 && v.abs() <= 1024.0 {
        Some(v as i32)
    } else {
        None
    }
}
