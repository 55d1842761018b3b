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
    Chain, ChainJoint, ChainSource, Convention, DhRow, Frame, Inertial, inertia_problem,
};
use super::diag::{FileSpan, ModelError};
use super::file::{RawChain, RawEntry, RawInertiaTensor, RawLink, RawUrdf, RawVector};
use super::validate::{Params, Scope, Validator};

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
            .map(|l| self.constant(&l.get_ref().alpha, "alpha", params))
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
    /// `base` to `tip`.
    pub(super) fn urdf(
        &mut self,
        raw: &Spanned<RawUrdf>,
        params: &Params,
        n: Option<usize>,
    ) -> Option<Chain> {
        let u = raw.get_ref();
        let gravity = self.chain_gravity(&u.gravity, params);
        let written = u.file.get_ref().clone();
        let path = resolve(self.file, &written);
        // Read as bytes (at most one past the size limit), so a huge file
        // is refused and invalid UTF-8 is reported in the URDF.
        let bytes = std::fs::File::open(&path).and_then(|f| {
            use std::io::Read;
            let mut bytes = Vec::new();
            f.take(super::diag::MAX_FILE_LEN as u64 + 1)
                .read_to_end(&mut bytes)
                .map(|_| bytes)
        });
        let bytes = match bytes {
            Ok(b) if b.len() > super::diag::MAX_FILE_LEN => {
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
            Ok(b) => b,
            Err(e) => {
                self.err(
                    u.file.span(),
                    format!("cannot read the URDF file `{}`: {e}", path.display()),
                    "named here",
                )
                .notes
                .push("the path is relative to the model file's folder".to_owned());
                return None;
            }
        };
        let urdf_name = path.display().to_string();
        let text = match super::diag::decode_utf8(&urdf_name, bytes, "URDF file") {
            Ok(t) => t,
            Err(e) => {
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
        let source: Arc<str> = Arc::from(text.as_str());
        let (line, col) = line_col(self.source, raw.span().start);
        let here = format!(
            "read for the [dynamics.urdf] table at {}:{line}:{col}",
            self.file
        );
        let mut ux = UrdfErrors {
            file: urdf_name,
            source: source.clone(),
            note: here,
            errors: Vec::new(),
            in_model: Vec::new(),
        };
        let result = read_chain(&mut ux, &text, u, n);
        let model_span = raw.span();
        for (span, message, label) in std::mem::take(&mut ux.in_model) {
            self.err(span, message, label);
        }
        if !ux.errors.is_empty() || !ux.in_model.is_empty() {
            self.errors.extend(ux.errors);
            return None;
        }
        let (mut joints, _) = result?;
        for j in &mut joints {
            j.span = model_span.clone();
        }
        Some(Chain {
            joints,
            gravity: gravity?,
            source: ChainSource::Urdf { path: written },
            span: model_span,
        })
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

/// Errors pointing into the URDF file.
struct UrdfErrors {
    file: String,
    source: Arc<str>,
    note: String,
    errors: Vec<ModelError>,
    /// Errors about what the model file wrote (span in the model file,
    /// message, label).
    in_model: Vec<(FileSpan, String, String)>,
}

impl UrdfErrors {
    fn push(&mut self, span: FileSpan, message: impl Into<String>, label: impl Into<String>) {
        self.errors.push(
            ModelError::new(self.file.clone(), self.source.clone(), span, message, label)
                .with_note(self.note.clone()),
        );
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

/// Where things are in the URDF text.
struct Positions<'a> {
    doc: &'a roxmltree::Document<'a>,
}

impl Positions<'_> {
    fn element(&self, tag: &str, name: &str) -> Option<roxmltree::Node<'_, '_>> {
        self.doc
            .root_element()
            .children()
            .find(|c| c.has_tag_name(tag) && c.attribute("name") == Some(name))
    }

    /// The span of `<tag name=…>` (its start tag), or of `name`'s value.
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

/// The chain's joints and the tip link's name.
fn read_chain(
    ux: &mut UrdfErrors,
    text: &str,
    u: &RawUrdf,
    n: Option<usize>,
) -> Option<(Vec<ChainJoint>, String)> {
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
    let pos = Positions { doc: &doc };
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
    // child link → joint
    let parent_joint: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let children: HashMap<&str, Vec<&urdf_rs::Joint>> =
        robot.joints.iter().fold(HashMap::new(), |mut m, j| {
            m.entry(j.parent.link.as_str()).or_default().push(j);
            m
        });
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
    if !ux.errors.is_empty() {
        return None;
    }
    let base = match &u.base {
        Some(b) => b.get_ref().clone(),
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
        let span = u.base.as_ref().map_or(0..0, Spanned::span);
        ux.in_model
            .push((span, format!("the URDF has no link `{base}`"), link_list()));
        return None;
    }
    // The path of joints from base to tip.
    let path: Vec<&urdf_rs::Joint> = match &u.tip {
        Some(tip) => {
            let tip = tip.get_ref();
            if !links.contains_key(tip.as_str()) {
                let span = u.tip.as_ref().map_or(0..0, Spanned::span);
                ux.in_model
                    .push((span, format!("the URDF has no link `{tip}`"), link_list()));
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
                let movable: Vec<&&urdf_rs::Joint> = kids
                    .iter()
                    .filter(|j| j.joint_type != urdf_rs::JointType::Fixed)
                    .collect();
                let next = match (kids.len(), movable.len()) {
                    (0, _) => break,
                    (1, _) => kids[0],
                    (_, 1) => movable[0],
                    (_, 0) => break,
                    _ => {
                        ux.push(
                            pos.of("link", at),
                            format!(
                                "link `{at}` has several movable child joints ({}): the chain is ambiguous",
                                names(movable.iter().map(|j| j.name.as_str()))
                            ),
                            "branches here",
                        );
                        ux.errors.last_mut().expect("pushed").help =
                            Some("set `tip = \"<link name>\"` in [dynamics.urdf]".to_owned());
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
                let body = subtree_inertial(ux, &pos, link, &children, &links, &on_path, 0);
                joints.push(ChainJoint {
                    name: j.name.clone(),
                    pre,
                    axis: axis / norm,
                    post: Frame::identity(),
                    body: body.unwrap_or(Inertial {
                        mass: 0.0,
                        com: Vector3::zeros(),
                        inertia: Matrix3::zeros(),
                    }),
                    span: 0..0,
                });
            }
            urdf_rs::JointType::Fixed => {
                if joints.is_empty() {
                    pending = pending.then(&origin);
                } else {
                    // A fixed link on the path: part of the current body.
                    let body_frame = pending.then(&origin);
                    pending = body_frame;
                    if let Some(extra) =
                        subtree_inertial(ux, &pos, link, &children, &links, &on_path, 0)
                    {
                        let last = joints.last_mut().expect("nonempty");
                        let moved = extra.transformed(&body_frame);
                        last.body = if last.body.mass > 0.0 {
                            last.body.merged(&moved)
                        } else {
                            moved
                        };
                    }
                }
            }
            ref other => {
                ux.push(
                    pos.attr("joint", &j.name, &[], "type"),
                    format!(
                        "joint `{}` is {}: fj models serial chains of revolute joints only",
                        j.name,
                        format!("{other:?}").to_lowercase()
                    ),
                    "expected type=\"revolute\", \"continuous\" or \"fixed\"",
                );
                return None;
            }
        }
    }
    if !ux.errors.is_empty() {
        return None;
    }
    for j in &joints {
        let problem = if j.body.mass <= 0.0 {
            Some(format!("it has mass {} (must be > 0)", j.body.mass))
        } else {
            inertia_problem(&j.body.inertia).map(|w| format!("its inertia tensor: {w}"))
        };
        if let Some(why) = problem {
            let child = path
                .iter()
                .find(|p| p.name == j.name)
                .map_or("", |p| p.child.link.as_str());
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
        ux.push(
            r.start..(r.start + 1).min(text.len()),
            format!("the chain from `{base}` to `{tip}` has {count} revolute joint(s), {what}"),
            "this robot",
        );
        return None;
    }
    if !ux.errors.is_empty() {
        return None;
    }
    Some((joints, tip))
}

/// Inertial data of `link` and of everything fixed to it off the path,
/// in `link`'s frame.
fn subtree_inertial(
    ux: &mut UrdfErrors,
    pos: &Positions<'_>,
    link: &urdf_rs::Link,
    children: &HashMap<&str, Vec<&urdf_rs::Joint>>,
    links: &HashMap<&str, &urdf_rs::Link>,
    on_path: &std::collections::HashSet<&str>,
    depth: usize,
) -> Option<Inertial> {
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    if !m.is_finite() || m < 0.0 {
        ux.push(
            pos.attr("link", &link.name, &["inertial", "mass"], "value"),
            format!("link `{}` has a negative or non-finite mass", link.name),
            format!("found {m}"),
        );
        return None;
    }
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let frame = Frame::from_xyz_rpy(i.origin.xyz.0, i.origin.rpy.0);
    let mut body = Inertial {
        mass: m,
        com: Vector3::zeros(),
        inertia: tensor,
    }
    .transformed(&frame);
    if depth > 64 {
        return Some(body);
    }
    for j in children
        .get(link.name.as_str())
        .map(Vec::as_slice)
        .unwrap_or(&[])
    {
        if on_path.contains(j.name.as_str()) || j.joint_type != urdf_rs::JointType::Fixed {
            continue;
        }
        let Some(child) = links.get(j.child.link.as_str()) else {
            continue;
        };
        let origin = Frame::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
        if let Some(extra) = subtree_inertial(ux, pos, child, children, links, on_path, depth + 1) {
            let moved = extra.transformed(&origin);
            body = if body.mass > 0.0 {
                body.merged(&moved)
            } else {
                moved
            };
        }
    }
    Some(body)
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = it.take(12).map(|s| format!("`{s}`")).collect();
    v.join(", ")
}
