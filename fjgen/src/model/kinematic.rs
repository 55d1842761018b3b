//! Validation of `[dynamics.chain]` (a DH table) and `[dynamics.urdf]` (a
//! URDF file): from the file's tables to a [`Chain`], every problem
//! reported where it was written (the model file's `file:line:col`, or the
//! URDF file's, naming the element and attribute).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use toml::Spanned;

use super::MAX_JOINTS;
use super::chain::{
    Chain, ChainJoint, ChainSource, Convention, DhRow, Frame, Inertial, JointKind, LockSource,
    LockedJoint, UrdfDetails, UrdfJoint, inertia_problem,
};
use super::diag::{self, FileSpan, ModelError, ModelErrors};
use super::file::{RawChain, RawEntry, RawInertiaTensor, RawLimits, RawLink, RawUrdf, RawVector};
use super::validate::{Params, Scope, Validator};
use super::{LimitSource, Limits, LimitsOrigin};

impl Validator<'_> {
    /// A constant entry's value (numbers or expressions of parameters).
    fn constant(&mut self, raw: &Spanned<RawEntry>, field: &str, params: &Params) -> Option<f64> {
        let src = self.entry(raw, field, Scope::Constants, params, MAX_JOINTS)?;
        let lookup = |name: &str| params.values.get(name).copied();
        let value = self.eval_const(&src, &lookup)?;
        if value.is_finite() {
            Some(value)
        } else {
            self.err(
                src.span.clone(),
                format!("`{field}` is not finite"),
                format!("evaluates to {value}"),
            );
            None
        }
    }

    /// A vector in 3-D space (a centre of mass, a gravity vector): three
    /// constant entries.
    fn vec3(&mut self, raw: &RawVector, field: &str, params: &Params) -> Option<Vector3<f64>> {
        let values: Vec<Option<f64>> = raw
            .get_ref()
            .iter()
            .map(|e| self.constant(e, field, params))
            .collect();
        let len = values.len();
        if len != 3 {
            self.err(
                raw.span(),
                format!(
                    "`{field}` has {len} entr{}, expected 3",
                    if len == 1 { "y" } else { "ies" }
                ),
                "expected 3 (x, y, z)",
            );
            return None;
        }
        let values: Vec<f64> = values.into_iter().collect::<Option<_>>()?;
        Some(Vector3::new(values[0], values[1], values[2]))
    }

    /// The gravity vector of a chain: 3 finite entries.
    fn chain_gravity(&mut self, raw: &RawVector, params: &Params) -> Option<Vector3<f64>> {
        let len = raw.get_ref().len();
        if len != 3 {
            self.err(
                raw.span(),
                format!("`gravity` of a chain has {len} entries, expected 3"),
                "expected [gx, gy, gz] in the base frame (m/s²)",
            )
            .notes
            .push("e.g. gravity = [0, 0, -9.81] for a base whose z axis points up".to_owned());
            return None;
        }
        self.vec3(raw, "gravity", params)
    }

    /// `[dynamics.chain]`: a DH table with inertial data per link.
    pub(super) fn chain(
        &mut self,
        raw: &Spanned<RawChain>,
        params: &Params,
        n: Option<usize>,
    ) -> Option<Chain> {
        let c = raw.get_ref();
        let convention = match c.convention.get_ref().as_str() {
            "standard" | "dh" => Some(Convention::Standard),
            "modified" | "modified_dh" | "craig" => Some(Convention::Modified),
            other => {
                self.err(
                    c.convention.span(),
                    format!("unknown DH convention `{other}`"),
                    "expected \"standard\" or \"modified\"",
                )
                .notes
                .push("standard: frame i at the distal end of link i, Rz(θ) Tz(d) Tx(a) Rx(α); modified (Craig): frame i at joint i, Rx(α) Tx(a) Rz(θ) Tz(d)".to_owned());
                None
            }
        };
        let gravity = self.chain_gravity(&c.gravity, params);
        // Every alpha first: whether all joint axes are parallel decides
        // whether a link may give its inertia about z alone.
        let alphas: Vec<Option<f64>> = c
            .links
            .get_ref()
            .iter()
            .map(|l| {
                let alpha = &l.get_ref().alpha;
                // A placeholder is reported with its link (`link_placeholders`).
                if super::placeholder::is_placeholder(alpha.get_ref()) {
                    None
                } else {
                    self.constant(alpha, "alpha", params)
                }
            })
            .collect();
        let tilted = alphas.iter().enumerate().find_map(|(i, a)| match a {
            Some(a) if !is_multiple_of_pi(*a) => Some((i, *a)),
            _ => None,
        });
        let mut joints = Vec::new();
        let mut ok = true;
        for (i, link) in c.links.get_ref().iter().enumerate() {
            match self.dh_link(link, i, convention, alphas[i], tilted, params) {
                Some(j) => joints.push(j),
                None => ok = false,
            }
        }
        let len = c.links.get_ref().len();
        if let Some(n) = n
            && len != n
        {
            self.err(
                c.links.span(),
                format!(
                    "the chain has {len} link{}, but `joints = {n}`",
                    if len == 1 { "" } else { "s" }
                ),
                format!("expected {n} links (one per joint)"),
            );
            return None;
        }
        if !ok {
            return None;
        }
        Some(Chain {
            joints,
            gravity: gravity?,
            source: ChainSource::Dh(convention?),
            span: raw.span(),
            urdf: None,
        })
    }

    /// Link `i` of a DH table; `alpha` is its evaluated `alpha` (`None`
    /// if reported), `tilted` the first link whose alpha is not a multiple
    /// of π, if any (then the chain is not planar).
    fn dh_link(
        &mut self,
        link: &Spanned<RawLink>,
        i: usize,
        convention: Option<Convention>,
        alpha: Option<f64>,
        tilted: Option<(usize, f64)>,
        params: &Params,
    ) -> Option<ChainJoint> {
        let l = link.get_ref();
        if self.link_placeholders(l, i) {
            return None;
        }
        let a = self.constant(&l.a, "a", params);
        let d = self.constant(&l.d, "d", params);
        let theta = match &l.theta {
            Some(t) => self.constant(t, "theta", params),
            None => Some(0.0),
        };
        let body = self.inertial(l, i, tilted, params);
        let row = DhRow {
            a: a?,
            alpha: alpha?,
            d: d?,
            theta: theta?,
        };
        let (pre, post) = row.frames(convention?);
        Some(ChainJoint {
            name: format!("link {}", i + 1),
            pre,
            axis: Vector3::z(),
            post,
            body: body?,
            span: link.span(),
        })
    }

    fn inertial(
        &mut self,
        l: &RawLink,
        i: usize,
        tilted: Option<(usize, f64)>,
        params: &Params,
    ) -> Option<Inertial> {
        let mass = self.constant(&l.mass, "mass", params);
        if let Some(m) = mass
            && m <= 0.0
        {
            self.err(
                l.mass.span(),
                format!("mass of link {} must be positive", i + 1),
                format!("found {m}"),
            );
            return None;
        }
        let com = self.vec3(&l.com, "com", params);
        let inertia = self.tensor(&l.inertia, i, tilted, params);
        if let Some(t) = &inertia
            && let Some(why) = inertia_problem(t)
        {
            self.err(
                l.inertia.span(),
                format!("inertia tensor of link {} is not physical", i + 1),
                why,
            )
            .help = Some(
                "give the tensor about the centre of mass in the link frame (kg m²)".to_owned(),
            );
            return None;
        }
        Some(Inertial {
            mass: mass?,
            com: com?,
            inertia: inertia?,
        })
    }

    /// The inertia tensor of link `i`. `xx` and `yy` may be left out
    /// together when the chain is planar (`tilted` is `None`): every
    /// angular velocity is then along the links' z axes, so only `zz`
    /// enters D(q) (and g(q) never depends on the tensor); they are set to
    /// `zz`, which keeps the tensor physical (equal principal moments).
    fn tensor(
        &mut self,
        raw: &Spanned<RawInertiaTensor>,
        i: usize,
        tilted: Option<(usize, f64)>,
        params: &Params,
    ) -> Option<Matrix3<f64>> {
        let t = raw.get_ref();
        let mut get = |e: &Option<Spanned<RawEntry>>, name: &str| match e {
            Some(e) => self.constant(e, name, params),
            None => Some(0.0),
        };
        let xy = get(&t.xy, "xy");
        let xz = get(&t.xz, "xz");
        let yz = get(&t.yz, "yz");
        let zz = self.constant(&t.zz, "zz", params);
        let (xx, yy) = match (&t.xx, &t.yy) {
            (Some(xx), Some(yy)) => (
                self.constant(xx, "xx", params),
                self.constant(yy, "yy", params),
            ),
            (None, None) => {
                if let Some((j, alpha)) = tilted {
                    let e = self.err(
                        raw.span(),
                        format!(
                            "inertia tensor of link {} gives no `xx` and `yy`, but the chain is not planar",
                            i + 1
                        ),
                        "`xx`, `yy` and `zz` are needed here",
                    );
                    e.help = Some(
                        "give `xx`, `yy` and `zz` (and `xy`, `xz`, `yz` if not 0): the tensor about the centre of mass in the link frame, kg m²".to_owned(),
                    );
                    e.notes.push(format!(
                        "`zz` alone is enough only when every joint axis is parallel (every `alpha` a multiple of π); link {} has alpha = {alpha:.6} rad",
                        j + 1
                    ));
                    let k = (alpha / core::f64::consts::PI).round();
                    if k != 0.0 && (alpha - k * core::f64::consts::PI).abs() < 1e-6 {
                        e.notes.push(format!(
                            "{alpha} is close to but not exactly {k}π: write `alpha = \"{}\"` if the axes are parallel",
                            match k as i64 {
                                1 => "pi".to_owned(),
                                -1 => "-pi".to_owned(),
                                k => format!("{k}*pi"),
                            }
                        ));
                    }
                    return None;
                }
                (zz, zz)
            }
            (Some(_), None) | (None, Some(_)) => {
                let (given, missing) = if t.xx.is_some() {
                    ("xx", "yy")
                } else {
                    ("yy", "xx")
                };
                self.err(
                    raw.span(),
                    format!(
                        "inertia tensor of link {} gives `{given}` but not `{missing}`",
                        i + 1
                    ),
                    format!("add `{missing}`"),
                )
                .help = Some(if tilted.is_none() {
                    "give `xx`, `yy` and `zz`, or (the chain is planar) `zz` alone".to_owned()
                } else {
                    "give `xx`, `yy` and `zz` (kg m², about the centre of mass, in the link frame)"
                        .to_owned()
                });
                return None;
            }
        };
        let (xx, yy, zz, xy, xz, yz) = (xx?, yy?, zz?, xy?, xz?, yz?);
        Some(Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz))
    }

    /// `[dynamics.urdf]`: reads the URDF file and extracts the chain from
    /// `base` to `tip`, merging what hangs off it (fixed joints, and
    /// movable joints locked at 0 or at `locked`'s values).
    pub(super) fn urdf(
        &mut self,
        raw: &Spanned<RawUrdf>,
        params: &Params,
        n: Option<usize>,
    ) -> Option<Chain> {
        let u = raw.get_ref();
        let gravity = self.chain_gravity(&u.gravity, params);
        let mut locked = Vec::new();
        for (key, value) in u.locked.as_ref().map_or(&[][..], |l| &l.get_ref().0[..]) {
            if let Some(v) = self.constant(value, "locked", params) {
                locked.push(LockRequest {
                    name: key.get_ref().clone(),
                    key: key.span(),
                    value: v,
                    value_span: value.span(),
                });
            }
        }
        let written = u.file.get_ref().clone();
        let path = resolve(self.file, &written);
        let text = match read_urdf_text(&path) {
            Ok(t) => t,
            Err(UrdfReadError::TooLarge) => {
                self.err(
                    u.file.span(),
                    format!(
                        "the URDF file `{}` is too large (more than {} bytes)",
                        path.display(),
                        super::diag::MAX_FILE_LEN
                    ),
                    "named here",
                );
                return None;
            }
            Err(UrdfReadError::Io(e)) => {
                self.err(
                    u.file.span(),
                    format!("cannot read the URDF file `{}`: {e}", path.display()),
                    "named here",
                )
                .notes
                .push("the path is relative to the model file's folder".to_owned());
                return None;
            }
            Err(UrdfReadError::Utf8(e)) => {
                let (line, col) = line_col(self.source, raw.span().start);
                let here = format!(
                    "read for the [dynamics.urdf] table at {}:{line}:{col}",
                    self.file
                );
                self.errors
                    .extend(e.0.into_iter().map(|e| e.with_note(here.clone())));
                return None;
            }
        };
        let (line, col) = line_col(self.source, raw.span().start);
        let here = format!(
            "read for the [dynamics.urdf] table at {}:{line}:{col}",
            self.file
        );
        let mut ux = UrdfErrors::new(path.display().to_string(), &text, here);
        let request = UrdfRequest {
            base: u.base.as_ref().map(|b| (b.get_ref().clone(), b.span())),
            tip: u.tip.as_ref().map(|t| (t.get_ref().clone(), t.span())),
            locked,
        };
        let result = read_chain(&mut ux, &text, &request, n);
        let model_span = raw.span();
        let failed = !ux.errors.is_empty() || !ux.in_model.is_empty();
        for m in std::mem::take(&mut ux.in_model) {
            let e = self.err(m.span, m.message, m.label);
            e.help = m.help;
            e.notes = m.notes;
        }
        if failed {
            self.errors.extend(ux.errors);
            return None;
        }
        let (mut joints, details) = result?;
        for j in &mut joints {
            j.span = model_span.clone();
        }
        Some(Chain {
            joints,
            gravity: gravity?,
            source: ChainSource::Urdf { path: written },
            span: model_span,
            urdf: Some(details),
        })
    }

    /// The model's limits with the URDF's where the file gives none: the
    /// file's `[limits] lower`/`upper` and `torque` override the URDF's
    /// `<limit lower upper>` and `<limit effort>` key by key (a key the file
    /// gives but got wrong, already reported, is not replaced).
    pub(super) fn limits_with_urdf(
        chain: Option<&Chain>,
        raw: Option<&Spanned<RawLimits>>,
        limits: Option<Limits>,
        torque: Option<Vec<f64>>,
    ) -> (Option<Limits>, Option<Vec<f64>>, LimitsOrigin) {
        let raw = raw.map(Spanned::get_ref);
        let file_position = raw.is_some_and(|l| l.lower.is_some() || l.upper.is_some());
        let file_torque = raw.is_some_and(|l| l.torque.is_some());
        let urdf = chain.and_then(|c| c.urdf.as_ref());
        let mut origin = LimitsOrigin {
            position: if file_position {
                LimitSource::ModelFile
            } else {
                LimitSource::None
            },
            torque: if file_torque {
                LimitSource::ModelFile
            } else {
                LimitSource::None
            },
        };
        let mut limits = limits;
        let mut torque = torque;
        if let Some(u) = urdf {
            if !file_position && let Some((lower, upper)) = &u.position_limits {
                limits = Some(Limits {
                    lower: lower.clone(),
                    upper: upper.clone(),
                });
                origin.position = LimitSource::Urdf;
            }
            if !file_torque && let Some(t) = &u.torque_limits {
                torque = Some(t.clone());
                origin.torque = LimitSource::Urdf;
            }
        }
        (limits, torque, origin)
    }
}

/// Why a URDF file could not be read.
enum UrdfReadError {
    TooLarge,
    Io(std::io::Error),
    Utf8(ModelErrors),
}

/// The URDF's text: read as bytes (at most one past the size limit), so a
/// huge file is refused and invalid UTF-8 is reported in the URDF.
fn read_urdf_text(path: &Path) -> Result<String, UrdfReadError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| {
            f.take(super::diag::MAX_FILE_LEN as u64 + 1)
                .read_to_end(&mut bytes)
        })
        .map_err(UrdfReadError::Io)?;
    if bytes.len() > super::diag::MAX_FILE_LEN {
        return Err(UrdfReadError::TooLarge);
    }
    super::diag::decode_utf8(&path.display().to_string(), bytes, "URDF file")
        .map_err(UrdfReadError::Utf8)
}

/// A URDF's chain from `base` to `tip` without a model file (for `fj new`):
/// the chain joints with their merged bodies and the URDF's details. The
/// command line's `--base` and `--tip` are reported as a one-line "file"
/// named `command line`.
pub(super) fn inspect(
    path: &Path,
    base: Option<&str>,
    tip: Option<&str>,
) -> Result<(Vec<ChainJoint>, UrdfDetails), ModelErrors> {
    let file = path.display().to_string();
    let fail = |message: String| {
        ModelErrors::from(ModelError::new(
            file.clone(),
            Arc::from(""),
            0..0,
            message,
            "",
        ))
    };
    let text = match read_urdf_text(path) {
        Ok(t) => t,
        Err(UrdfReadError::TooLarge) => {
            return Err(fail(format!(
                "the URDF file `{file}` is too large (more than {} bytes)",
                super::diag::MAX_FILE_LEN
            )));
        }
        Err(UrdfReadError::Io(e)) => {
            return Err(fail(format!("cannot read the URDF file `{file}`: {e}")));
        }
        Err(UrdfReadError::Utf8(e)) => return Err(e),
    };
    // The command line as a one-line source, so that a bad --base or --tip
    // is shown with a caret under it.
    let mut line = format!("fj new --urdf {file}");
    let mut arg = |flag: &str, value: Option<&str>| {
        value.map(|v| {
            line.push_str(&format!(" --{flag} "));
            let start = line.len();
            line.push_str(v);
            (v.to_owned(), start..line.len())
        })
    };
    let base = arg("base", base);
    let tip = arg("tip", tip);
    let mut ux = UrdfErrors::new(file.clone(), &text, "read for `fj new`".to_owned());
    let request = UrdfRequest {
        base,
        tip,
        locked: Vec::new(),
    };
    let result = read_chain(&mut ux, &text, &request, None);
    let command: Arc<str> = Arc::from(line.as_str());
    let mut errors = std::mem::take(&mut ux.errors);
    for m in std::mem::take(&mut ux.in_model) {
        let mut e = ModelError::new("command line", command.clone(), m.span, m.message, m.label);
        e.help = m.help;
        e.notes = m.notes;
        errors.push(e);
    }
    match result {
        Some(r) if errors.is_empty() => Ok(r),
        _ if errors.is_empty() => Err(fail("cannot read the chain from the URDF".to_owned())),
        _ => Err(ModelErrors::new(errors)),
    }
}

/// True when `alpha` is exactly k·π (as f64) for an integer k: the DH
/// joint axes before and after it are parallel.
fn is_multiple_of_pi(alpha: f64) -> bool {
    let k = (alpha / core::f64::consts::PI).round();
    alpha.is_finite() && alpha == k * core::f64::consts::PI
}

/// A path written in a model file, relative to that file's folder.
pub(super) fn resolve(model_file: &str, written: &str) -> PathBuf {
    let p = Path::new(written);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    match Path::new(model_file).parent() {
        Some(dir) => dir.join(p),
        None => p.to_path_buf(),
    }
}

/// What is asked of a URDF: the chain's ends and the locked positions, each
/// with where it was written (the model file, or `fj new`'s command line).
struct UrdfRequest {
    base: Option<(String, FileSpan)>,
    tip: Option<(String, FileSpan)>,
    locked: Vec<LockRequest>,
}

/// One entry of `[dynamics.urdf] locked`.
struct LockRequest {
    name: String,
    key: FileSpan,
    value: f64,
    value_span: FileSpan,
}

/// An error about what the model file (or command line) wrote.
struct InModel {
    span: FileSpan,
    message: String,
    label: String,
    help: Option<String>,
    notes: Vec<String>,
}

/// Errors pointing into the URDF file.
struct UrdfErrors {
    file: String,
    source: Arc<str>,
    note: String,
    errors: Vec<ModelError>,
    /// Errors about what the model file wrote.
    in_model: Vec<InModel>,
}

impl UrdfErrors {
    fn new(file: String, text: &str, note: String) -> Self {
        UrdfErrors {
            file,
            source: Arc::from(text),
            note,
            errors: Vec::new(),
            in_model: Vec::new(),
        }
    }

    fn push(
        &mut self,
        span: FileSpan,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> &mut ModelError {
        self.errors.push(
            ModelError::new(self.file.clone(), self.source.clone(), span, message, label)
                .with_note(self.note.clone()),
        );
        self.errors.last_mut().expect("just pushed")
    }

    fn model(
        &mut self,
        span: FileSpan,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> &mut InModel {
        self.in_model.push(InModel {
            span,
            message: message.into(),
            label: label.into(),
            help: None,
            notes: Vec::new(),
        });
        self.in_model.last_mut().expect("just pushed")
    }

    fn failed(&self) -> bool {
        !self.errors.is_empty() || !self.in_model.is_empty()
    }
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset.min(text.len())).unwrap_or("");
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte offset of a 1-based row/column (columns in characters).
fn offset_of(text: &str, row: u32, col: u32) -> usize {
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        if i + 1 == row as usize {
            let col = (col as usize).saturating_sub(1);
            return offset + line.char_indices().nth(col).map_or(line.len(), |(b, _)| b);
        }
        offset += line.len();
    }
    text.len()
}

/// Where things are in the URDF text: the top-level `<link>` and `<joint>`
/// elements by name (the first of each name, as urdf-rs reads them).
struct Positions<'a, 'input> {
    links: HashMap<&'a str, roxmltree::Node<'a, 'input>>,
    joints: HashMap<&'a str, roxmltree::Node<'a, 'input>>,
}

impl<'a, 'input> Positions<'a, 'input> {
    fn new(doc: &'a roxmltree::Document<'input>) -> Self {
        let mut links = HashMap::new();
        let mut joints = HashMap::new();
        for c in doc.root_element().children().filter(|c| c.is_element()) {
            let Some(name) = c.attribute("name") else {
                continue;
            };
            if c.has_tag_name("link") {
                links.entry(name).or_insert(c);
            } else if c.has_tag_name("joint") {
                joints.entry(name).or_insert(c);
            }
        }
        Positions { links, joints }
    }

    fn element(&self, tag: &str, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
        match tag {
            "link" => self.links.get(name).copied(),
            _ => self.joints.get(name).copied(),
        }
    }

    /// The span of `<tag name=…>`'s name value (or of its start tag).
    fn of(&self, tag: &str, name: &str) -> FileSpan {
        match self.element(tag, name) {
            Some(e) => match e.attribute_node("name") {
                Some(a) => a.range_value(),
                None => e.range().start..e.range().start + 1,
            },
            None => 0..0,
        }
    }

    /// The span of attribute `attr` of the first `path` descendant of the
    /// element (e.g. `inertial/mass` `value`), else of the element.
    fn attr(&self, tag: &str, name: &str, path: &[&str], attr: &str) -> FileSpan {
        let Some(mut e) = self.element(tag, name) else {
            return 0..0;
        };
        for p in path {
            match e.children().find(|c| c.has_tag_name(*p)) {
                Some(c) => e = c,
                None => return self.of(tag, name),
            }
        }
        match e.attribute_node(attr) {
            Some(a) => a.range_value(),
            None => e.range().start..e.range().start + 1,
        }
    }

    /// Whether joint `name`'s `<limit>` writes attribute `attr` (urdf-rs
    /// reads a missing `lower`, `upper` or `effort` as 0).
    fn has_limit(&self, name: &str, attr: &str) -> bool {
        self.element("joint", name).is_some_and(|e| {
            e.children()
                .find(|c| c.has_tag_name("limit"))
                .is_some_and(|l| l.attribute(attr).is_some())
        })
    }
}

/// Deepest element nesting a URDF may have (real ones nest about 5 deep).
const MAX_XML_DEPTH: usize = 256;

/// The first element nested deeper than [`MAX_XML_DEPTH`], if any (an
/// explicit stack, no recursion).
fn too_deep<'a, 'input>(
    doc: &'a roxmltree::Document<'input>,
) -> Option<roxmltree::Node<'a, 'input>> {
    let mut stack = vec![(doc.root(), 0usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_XML_DEPTH {
            return Some(node);
        }
        stack.extend(
            node.children()
                .filter(|c| c.is_element())
                .map(|c| (c, depth + 1)),
        );
    }
    None
}

/// The kind of a movable URDF joint, `None` for fixed, floating, planar and
/// spherical ones.
fn movable_kind(t: &urdf_rs::JointType) -> Option<JointKind> {
    match t {
        urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
        urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
        urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
        _ => None,
    }
}

fn type_name(t: &urdf_rs::JointType) -> String {
    format!("{t:?}").to_lowercase()
}

/// A link's own inertial data in its frame.
fn link_inertial(link: &urdf_rs::Link) -> Inertial {
    let i = &link.inertial;
    let t = &i.inertia;
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let frame = Frame::from_xyz_rpy(i.origin.xyz.0, i.origin.rpy.0);
    Inertial {
        mass: i.mass.value,
        com: Vector3::zeros(),
        inertia: tensor,
    }
    .transformed(&frame)
}

/// A link off the chain, in depth-first order below the chain body it
/// belongs to.
struct OffChain<'r> {
    /// Index of the chain joint whose body it joins.
    body: usize,
    link: &'r urdf_rs::Link,
    /// The entry above it and the joint between them; `None` for a link of
    /// the chain itself (placed at `root_frame` in the body frame).
    parent: Option<(usize, &'r urdf_rs::Joint)>,
    root_frame: Frame,
}

/// The chain's joints and the URDF's details.
fn read_chain(
    ux: &mut UrdfErrors,
    text: &str,
    request: &UrdfRequest,
    n: Option<usize>,
) -> Option<(Vec<ChainJoint>, UrdfDetails)> {
    let doc = match roxmltree::Document::parse(text) {
        Ok(d) => d,
        Err(e) => {
            let pos = e.pos();
            let at = offset_of(text, pos.row, pos.col);
            let end = (at + 1).min(text.len());
            ux.push(
                at..end,
                format!("the URDF file is not well-formed XML: {e}"),
                "here",
            );
            return None;
        }
    };
    // urdf-rs recurses over the elements (a stack overflow at 10⁵ levels).
    if let Some(deep) = too_deep(&doc) {
        let r = deep.range();
        ux.push(
            r.start..(r.start + 1).min(text.len()),
            format!("the URDF file nests elements more than {MAX_XML_DEPTH} levels deep"),
            "this element is too deep",
        );
        return None;
    }
    let pos = Positions::new(&doc);
    // urdf-rs does the URDF parsing; guard against a panic in it.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
    let robot = match parsed {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            let r = doc.root_element().range();
            ux.push(
                r.start..(r.start + 1).min(text.len()),
                format!("not a valid URDF robot: {e}"),
                "in this document",
            );
            return None;
        }
        Err(_) => {
            ux.push(0..0, "the URDF parser failed on this file", "here");
            return None;
        }
    };
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let joint_by_name: HashMap<&str, &urdf_rs::Joint> =
        robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
    for j in &robot.joints {
        for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !links.contains_key(l.as_str()) {
                ux.push(
                    pos.attr("joint", &j.name, &[role], "link"),
                    format!(
                        "joint `{}` names a {role} link `{l}` that the URDF does not define",
                        j.name
                    ),
                    "no <link> of this name",
                );
            }
        }
    }
    if ux.failed() {
        return None;
    }
    // child link → joint; a URDF is a tree, so each link has one parent.
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        if let Some(first) = parent_joint.insert(j.child.link.as_str(), j) {
            ux.push(
                pos.attr("joint", &j.name, &["child"], "link"),
                format!(
                    "link `{}` is the child of two joints, `{}` and `{}`: a URDF must be a tree",
                    j.child.link, first.name, j.name
                ),
                "second parent joint",
            );
            return None;
        }
    }
    let children: HashMap<&str, Vec<&urdf_rs::Joint>> =
        robot.joints.iter().fold(HashMap::new(), |mut m, j| {
            m.entry(j.parent.link.as_str()).or_default().push(j);
            m
        });
    let base = match &request.base {
        Some((b, _)) => b.clone(),
        None => match robot
            .links
            .iter()
            .find(|l| !parent_joint.contains_key(l.name.as_str()))
        {
            Some(l) => l.name.clone(),
            None => {
                ux.push(
                    0..0,
                    "the URDF has no root link (every link is a joint's child)",
                    "here",
                );
                return None;
            }
        },
    };
    let link_list = || {
        format!(
            "the URDF's links: {}",
            names(robot.links.iter().map(|l| l.name.as_str()))
        )
    };
    if !links.contains_key(base.as_str()) {
        let span = request.base.as_ref().map_or(0..0, |b| b.1.clone());
        ux.model(span, format!("the URDF has no link `{base}`"), link_list());
        return None;
    }
    // Links that have a revolute or continuous joint somewhere below them:
    // the default chain follows them (a gripper's prismatic fingers or a
    // fixed tool do not make a branch).
    let mut leads_to_revolute: std::collections::HashSet<&str> = std::collections::HashSet::new();
    for j in &robot.joints {
        if matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
        ) {
            let mut at = j.parent.link.as_str();
            // Each link is marked once, so this stops on a loop too.
            while leads_to_revolute.insert(at) {
                match parent_joint.get(at) {
                    Some(p) => at = p.parent.link.as_str(),
                    None => break,
                }
            }
        }
    }
    // The path of joints from base to tip.
    let path: Vec<&urdf_rs::Joint> = match &request.tip {
        Some((tip, tip_span)) => {
            if !links.contains_key(tip.as_str()) {
                ux.model(
                    tip_span.clone(),
                    format!("the URDF has no link `{tip}`"),
                    link_list(),
                );
                return None;
            }
            let mut path = Vec::new();
            let mut at = tip.as_str();
            while at != base {
                match parent_joint.get(at) {
                    Some(j) if path.len() <= robot.joints.len() => {
                        path.push(*j);
                        at = j.parent.link.as_str();
                    }
                    _ => {
                        ux.push(
                            pos.of("link", tip),
                            format!("link `{tip}` is not below the base link `{base}`"),
                            "the chain's tip",
                        );
                        return None;
                    }
                }
            }
            path.reverse();
            path
        }
        None => {
            let mut path = Vec::new();
            let mut at = base.as_str();
            loop {
                let kids = children.get(at).map(Vec::as_slice).unwrap_or(&[]);
                let leading: Vec<&&urdf_rs::Joint> = kids
                    .iter()
                    .filter(|j| {
                        matches!(
                            j.joint_type,
                            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
                        ) || leads_to_revolute.contains(j.child.link.as_str())
                    })
                    .collect();
                let next = match (kids.len(), leading.len()) {
                    (_, 1) => leading[0],
                    // A lone fixed link (a flange) still belongs to the chain.
                    (1, 0) if kids[0].joint_type == urdf_rs::JointType::Fixed => kids[0],
                    (_, 0) => break,
                    _ => {
                        ux.push(
                            pos.of("link", at),
                            format!(
                                "link `{at}` has several movable child joints ({}): the chain is ambiguous",
                                names(leading.iter().map(|j| j.name.as_str()))
                            ),
                            "branches here",
                        )
                        .help = Some("set `tip = \"<link name>\"` in [dynamics.urdf]".to_owned());
                        return None;
                    }
                };
                if path.len() > robot.joints.len() {
                    break;
                }
                path.push(next);
                at = next.child.link.as_str();
            }
            path
        }
    };
    let tip = path.last().map_or(base.clone(), |j| j.child.link.clone());

    // Walk the path: fixed joints fold into the next joint's `pre` (before
    // the first revolute joint) or into the current body (after it).
    let on_path: std::collections::HashSet<&str> = path.iter().map(|j| j.name.as_str()).collect();
    let mut joints: Vec<ChainJoint> = Vec::new();
    let mut urdf_joints: Vec<UrdfJoint> = Vec::new();
    // Each chain body's own links, where they sit in the body frame.
    let mut roots: Vec<(usize, &urdf_rs::Link, Frame)> = Vec::new();
    let mut pending = Frame::identity(); // from the last body frame to here
    for j in &path {
        let origin = Frame::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
        let link = links[j.child.link.as_str()];
        match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                let axis = Vector3::from(j.axis.xyz.0);
                let norm = axis.norm();
                if !(norm.is_finite() && norm > 1e-9) {
                    ux.push(
                        pos.attr("joint", &j.name, &["axis"], "xyz"),
                        format!("joint `{}` has a zero rotation axis", j.name),
                        "axis xyz must be a nonzero vector",
                    );
                    return None;
                }
                let pre = pending.then(&origin);
                pending = Frame::identity();
                joints.push(ChainJoint {
                    name: j.name.clone(),
                    pre,
                    axis: axis / norm,
                    post: Frame::identity(),
                    body: Inertial::zero(),
                    span: 0..0,
                });
                let kind = if j.joint_type == urdf_rs::JointType::Revolute {
                    JointKind::Revolute
                } else {
                    JointKind::Continuous
                };
                urdf_joints.push(UrdfJoint {
                    name: j.name.clone(),
                    child_link: j.child.link.clone(),
                    kind,
                    position_limits: position_limits(&pos, j, kind),
                    effort: (pos.has_limit(&j.name, "effort")
                        && j.limit.effort.is_finite()
                        && j.limit.effort > 0.0)
                        .then_some(j.limit.effort),
                });
                roots.push((joints.len() - 1, link, Frame::identity()));
            }
            urdf_rs::JointType::Fixed => {
                if joints.is_empty() {
                    // Before the first joint: fixed to the base.
                    pending = pending.then(&origin);
                } else {
                    // A fixed link on the path: part of the current body.
                    pending = pending.then(&origin);
                    roots.push((joints.len() - 1, link, pending));
                }
            }
            ref other => {
                let e = ux.push(
                    pos.attr("joint", &j.name, &[], "type"),
                    format!(
                        "joint `{}` is {}: fj models serial chains of revolute joints only",
                        j.name,
                        type_name(other)
                    ),
                    "expected type=\"revolute\", \"continuous\" or \"fixed\"",
                );
                if *other == urdf_rs::JointType::Prismatic {
                    e.help = Some(format!(
                        "if it moves a gripper or a tool, end the chain above it (`tip = \"{}\"` in [dynamics.urdf]): fj then locks it and merges what it carries",
                        j.parent.link
                    ));
                }
                return None;
            }
        }
    }
    if ux.failed() {
        return None;
    }

    // Everything hanging off each chain body, depth first in the URDF's order.
    let mut visited: std::collections::HashSet<&str> = std::collections::HashSet::new();
    visited.insert(base.as_str());
    for j in &path {
        visited.insert(j.child.link.as_str());
    }
    let mut entries: Vec<OffChain<'_>> = Vec::new();
    for (body, link, frame) in &roots {
        let mut stack: Vec<OffChain<'_>> = vec![OffChain {
            body: *body,
            link,
            parent: None,
            root_frame: *frame,
        }];
        while let Some(e) = stack.pop() {
            let here = entries.len();
            let at = e.link.name.as_str();
            entries.push(e);
            let kids = children.get(at).map(Vec::as_slice).unwrap_or(&[]);
            for j in kids.iter().rev() {
                if on_path.contains(j.name.as_str()) {
                    continue;
                }
                let child = j.child.link.as_str();
                if !visited.insert(child) {
                    ux.push(
                        pos.attr("joint", &j.name, &["child"], "link"),
                        format!("the URDF's joints form a loop through link `{child}`"),
                        "this link is reached twice",
                    );
                    return None;
                }
                let fixed = j.joint_type == urdf_rs::JointType::Fixed;
                if !fixed && movable_kind(&j.joint_type).is_none() {
                    let e = ux.push(
                        pos.attr("joint", &j.name, &[], "type"),
                        format!(
                            "joint `{}` is {} and hangs off the chain below link `{at}`: fj cannot lock it",
                            j.name,
                            type_name(&j.joint_type)
                        ),
                        "expected a fixed, revolute, continuous or prismatic joint off the chain",
                    );
                    e.notes.push(
                        "fj merges what hangs off the chain into the chain's bodies, locking movable joints at one position; a floating, planar or spherical joint has no single position to lock, and the arm may not carry what it moves"
                            .to_owned(),
                    );
                    e.help = Some(
                        "if the arm carries that body rigidly, make the joint fixed in the URDF; if it does not carry it, remove it from the URDF".to_owned(),
                    );
                    continue;
                }
                stack.push(OffChain {
                    body: *body,
                    link: links[child],
                    parent: Some((here, j)),
                    root_frame: Frame::identity(),
                });
            }
        }
    }
    if ux.failed() {
        return None;
    }

    // Lock positions: `locked` first, then mimics, then 0 (or the nearest
    // limit when 0 is outside the joint's limits).
    let lockable: Vec<usize> = (0..entries.len())
        .filter(|&e| {
            entries[e]
                .parent
                .is_some_and(|(_, j)| movable_kind(&j.joint_type).is_some())
        })
        .collect();
    let lock_index: HashMap<&str, usize> = lockable
        .iter()
        .enumerate()
        .map(|(k, &e)| (entries[e].parent.expect("lockable").1.name.as_str(), k))
        .collect();
    let joint_of = |k: usize| entries[lockable[k]].parent.expect("lockable").1;
    let kind_of = |k: usize| movable_kind(&joint_of(k).joint_type).expect("movable");
    let limits_of = |k: usize| position_limits(&pos, joint_of(k), kind_of(k));
    let lockable_names = || {
        if lockable.is_empty() {
            "this URDF has no movable joints off the chain".to_owned()
        } else {
            format!(
                "the joints that can be locked: {}",
                names((0..lockable.len()).map(|k| joint_of(k).name.as_str()))
            )
        }
    };
    let mut value: Vec<Option<(f64, LockSource)>> = vec![None; lockable.len()];
    for r in &request.locked {
        let Some(&k) = lock_index.get(r.name.as_str()) else {
            let why = match joint_by_name.get(r.name.as_str()) {
                None => format!("the URDF has no joint `{}`", r.name),
                Some(_) if on_path.contains(r.name.as_str()) => format!(
                    "joint `{}` is on the chain: it is one of the model's joints",
                    r.name
                ),
                Some(j) if movable_kind(&j.joint_type).is_none() => format!(
                    "joint `{}` is {}: only a revolute, continuous or prismatic joint off the chain can be locked",
                    r.name,
                    type_name(&j.joint_type)
                ),
                Some(_) => format!(
                    "joint `{}` does not hang off the chain (it is not below a chain body)",
                    r.name
                ),
            };
            let help = diag::closest(
                &r.name,
                (0..lockable.len()).map(|k| joint_of(k).name.as_str()),
            )
            .map(|c| format!("did you mean `{c}`?"));
            let m = ux.model(r.key.clone(), why, "not a joint fj can lock");
            m.notes.push(lockable_names());
            m.help = help;
            continue;
        };
        let unit = kind_of(k).unit();
        if let Some((lo, hi)) = limits_of(k)
            && !(lo..=hi).contains(&r.value)
        {
            ux.model(
                r.value_span.clone(),
                format!(
                    "joint `{}` cannot be locked at {} {unit}: outside its limits",
                    r.name, r.value
                ),
                format!("expected a value in [{lo}, {hi}] {unit} (the URDF's <limit lower upper>)"),
            );
            continue;
        }
        value[k] = Some((r.value, LockSource::ModelFile));
    }
    let default_of = |k: usize| match limits_of(k) {
        Some((lo, hi)) if !(lo..=hi).contains(&0.0) => {
            (if lo > 0.0 { lo } else { hi }, LockSource::NearestLimit)
        }
        _ => (0.0, LockSource::Zero),
    };
    for k in 0..lockable.len() {
        if value[k].is_some() {
            continue;
        }
        // Follow the mimic masters to a joint with a position, then come back.
        let mut seq = vec![k];
        let mut in_seq: std::collections::HashSet<usize> = [k].into_iter().collect();
        let resolved = loop {
            let cur = *seq.last().expect("nonempty");
            if value[cur].is_some() {
                break true;
            }
            let j = joint_of(cur);
            let Some(m) = &j.mimic else {
                value[cur] = Some(default_of(cur));
                break true;
            };
            match lock_index.get(m.joint.as_str()) {
                Some(&mk) if in_seq.contains(&mk) => {
                    ux.push(
                        pos.attr("joint", &j.name, &["mimic"], "joint"),
                        format!(
                            "joint `{}` mimics `{}`, which mimics it back: a loop",
                            j.name, m.joint
                        ),
                        "mimic loop",
                    );
                    break false;
                }
                Some(&mk) => {
                    seq.push(mk);
                    in_seq.insert(mk);
                }
                None => {
                    let why = match joint_by_name.get(m.joint.as_str()) {
                        None => "the URDF has no joint of this name".to_owned(),
                        Some(_) if on_path.contains(m.joint.as_str()) => "a joint of the chain: the body would move with the arm's joint, which a locked body cannot".to_owned(),
                        Some(mj) => format!("a {} joint, which has no position", type_name(&mj.joint_type)),
                    };
                    let e = ux.push(
                        pos.attr("joint", &j.name, &["mimic"], "joint"),
                        format!(
                            "joint `{}` hangs off the chain and mimics `{}`: {why}",
                            j.name, m.joint
                        ),
                        "mimicked joint",
                    );
                    e.help = Some(format!(
                        "lock it at a position of your choice: `locked = {{ {} = <value> }}` in [dynamics.urdf]",
                        toml_key(&j.name)
                    ));
                    break false;
                }
            }
        };
        if !resolved {
            continue;
        }
        for i in (0..seq.len() - 1).rev() {
            let (e, master) = (seq[i], seq[i + 1]);
            let (mv, _) = value[master].clone().expect("resolved");
            let j = joint_of(e);
            let m = j.mimic.as_ref().expect("a mimic");
            let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            let v = multiplier * mv + offset;
            if !v.is_finite() || limits_of(e).is_some_and(|(lo, hi)| !(lo..=hi).contains(&v)) {
                let unit = kind_of(e).unit();
                let range = limits_of(e).map_or(String::new(), |(lo, hi)| {
                    format!(", outside its limits [{lo}, {hi}] {unit}")
                });
                ux.push(
                    pos.attr("joint", &j.name, &["mimic"], "joint"),
                    format!(
                        "joint `{}` mimics `{}` locked at {mv}: {multiplier}·{mv} + {offset} = {v} {unit}{range}",
                        j.name, m.joint
                    ),
                    "mimic",
                )
                .help = Some(format!(
                    "lock it explicitly: `locked = {{ {} = <value> }}` in [dynamics.urdf]",
                    toml_key(&j.name)
                ));
                break;
            }
            value[e] = Some((
                v,
                LockSource::Mimic {
                    master: m.joint.clone(),
                    multiplier,
                    offset,
                },
            ));
        }
    }
    if ux.failed() {
        return None;
    }

    // Place every link in its chain body's frame and add it up.
    let mut frames: Vec<Frame> = Vec::with_capacity(entries.len());
    let mut subtree_mass: Vec<f64> = vec![0.0; entries.len()];
    let mut lock_of_entry: HashMap<usize, usize> = HashMap::new();
    for (k, &e) in lockable.iter().enumerate() {
        lock_of_entry.insert(e, k);
    }
    for (e, entry) in entries.iter().enumerate() {
        let m = entry.link.inertial.mass.value;
        if !m.is_finite() || m < 0.0 {
            ux.push(
                pos.attr("link", &entry.link.name, &["inertial", "mass"], "value"),
                format!(
                    "link `{}` has a negative or non-finite mass",
                    entry.link.name
                ),
                format!("found {m}"),
            );
        }
        let frame = match entry.parent {
            None => entry.root_frame,
            Some((p, j)) => {
                let origin = Frame::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
                let motion = match lock_of_entry.get(&e) {
                    None => Frame::identity(),
                    Some(&k) => {
                        let v = value[k].as_ref().map_or(0.0, |(v, _)| *v);
                        let axis = Vector3::from(j.axis.xyz.0);
                        let norm = axis.norm();
                        if v == 0.0 {
                            // Any axis, even a bad one, moves nothing at 0.
                            Frame::identity()
                        } else if !(norm.is_finite() && norm > 1e-9) {
                            ux.push(
                                pos.attr("joint", &j.name, &["axis"], "xyz"),
                                format!("joint `{}` is locked at {v} but has a zero axis", j.name),
                                "axis xyz must be a nonzero vector",
                            );
                            Frame::identity()
                        } else if kind_of(k) == JointKind::Prismatic {
                            let t = axis / norm * v;
                            Frame::translate(t[0], t[1], t[2])
                        } else {
                            Frame::rot_axis(&axis, v)
                        }
                    }
                };
                frames[p].then(&origin).then(&motion)
            }
        };
        frames.push(frame);
    }
    if ux.failed() {
        return None;
    }
    for (e, entry) in entries.iter().enumerate().rev() {
        subtree_mass[e] += entry.link.inertial.mass.value;
        if let Some((p, _)) = entry.parent {
            subtree_mass[p] += subtree_mass[e];
        }
    }
    for (e, entry) in entries.iter().enumerate() {
        let body = &mut joints[entry.body].body;
        *body = body.combined(&link_inertial(entry.link).transformed(&frames[e]));
    }
    let locked: Vec<LockedJoint> = lockable
        .iter()
        .enumerate()
        .map(|(k, &e)| {
            let j = joint_of(k);
            let (v, source) = value[k].clone().unwrap_or((0.0, LockSource::Zero));
            LockedJoint {
                name: j.name.clone(),
                kind: kind_of(k),
                value: v,
                source,
                limits: limits_of(k),
                parent_link: j.parent.link.clone(),
                child_link: j.child.link.clone(),
                into: entries[e].body,
                mass: subtree_mass[e],
            }
        })
        .collect();

    for (j, uj) in joints.iter().zip(&urdf_joints) {
        let problem = if j.body.mass <= 0.0 {
            Some(format!("it has mass {} (must be > 0)", j.body.mass))
        } else {
            inertia_problem(&j.body.inertia).map(|w| format!("its inertia tensor: {w}"))
        };
        if let Some(why) = problem {
            let child = uj.child_link.as_str();
            ux.push(
                pos.attr("link", child, &["inertial", "mass"], "value"),
                format!("the body moved by joint `{}` (link `{child}` and what is fixed to it) is not physical", j.name),
                why,
            );
        }
    }
    let count = joints.len();
    if count == 0 || count > MAX_JOINTS || n.is_some_and(|n| n != count) {
        let what = match n {
            Some(n) if n != count => format!("but the model file says `joints = {n}`"),
            _ => format!("fj handles 1 to {MAX_JOINTS}"),
        };
        let r = doc.root_element().range();
        let e = ux.push(
            r.start..(r.start + 1).min(text.len()),
            format!("the chain from `{base}` to `{tip}` has {count} revolute joint(s), {what}"),
            "this robot",
        );
        if !locked.is_empty() {
            e.notes.push(format!(
                "movable joints off the chain are locked, not counted: {}",
                names(locked.iter().map(|l| l.name.as_str()))
            ));
        }
        if request.tip.is_none() {
            e.help = Some(
                "set `tip = \"<link name>\"` in [dynamics.urdf] to choose where the chain ends"
                    .to_owned(),
            );
        }
        return None;
    }
    if ux.failed() {
        return None;
    }

    let mut notes = Vec::new();
    let position_limits = match urdf_joints
        .iter()
        .map(|j| j.position_limits)
        .collect::<Option<Vec<(f64, f64)>>>()
    {
        Some(l) => Some(l.into_iter().unzip()),
        None => {
            let missing: Vec<String> = urdf_joints
                .iter()
                .filter(|j| j.position_limits.is_none())
                .map(|j| match j.kind {
                    JointKind::Continuous => format!("`{}` is continuous", j.name),
                    _ => format!("`{}` has no <limit lower upper> with lower < upper", j.name),
                })
                .collect();
            notes.push(format!(
                "no joint position limits from the URDF ({}); [limits] lower and upper in the model file give them",
                missing.join(", ")
            ));
            None
        }
    };
    let torque_limits = match urdf_joints
        .iter()
        .map(|j| j.effort)
        .collect::<Option<Vec<f64>>>()
    {
        Some(t) => Some(t),
        None => {
            let missing: Vec<String> = urdf_joints
                .iter()
                .filter(|j| j.effort.is_none())
                .map(|j| format!("`{}`", j.name))
                .collect();
            notes.push(format!(
                "no torque limits from the URDF ({} without <limit effort> > 0); [limits] torque in the model file gives them",
                missing.join(", ")
            ));
            None
        }
    };
    let details = UrdfDetails {
        robot: robot.name.clone(),
        base,
        tip,
        joints: urdf_joints,
        locked,
        position_limits,
        torque_limits,
        notes,
    };
    Some((joints, details))
}

/// A joint's `<limit lower upper>`, when both are written, finite and
/// `lower < upper`; continuous joints have none.
fn position_limits(
    pos: &Positions<'_, '_>,
    j: &urdf_rs::Joint,
    kind: JointKind,
) -> Option<(f64, f64)> {
    let (lo, hi) = (j.limit.lower, j.limit.upper);
    (kind != JointKind::Continuous
        && pos.has_limit(&j.name, "lower")
        && pos.has_limit(&j.name, "upper")
        && lo.is_finite()
        && hi.is_finite()
        && lo < hi)
        .then_some((lo, hi))
}

/// `name` as a TOML key: bare if it can be, else a quoted string.
pub fn toml_key(name: &str) -> String {
    if !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        name.to_owned()
    } else {
        toml_string(name)
    }
}

/// `s` as a TOML basic string, quotes and escapes included.
pub fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = it.take(12).map(|s| format!("`{s}`")).collect();
    v.join(", ")
}
