//! `[dynamics.urdf]`: a URDF file read into a [`Chain`], every problem
//! reported where it was written (the model file's `file:line:col`, or the
//! URDF file's, naming the element and attribute). The same reading serves
//! `fj new` ([`inspect`]). Children: the XML positions ([`xml`]), the tree
//! and the chain's path through it ([`tree`]), and the joints off the chain,
//! locked and merged ([`lock`]).

mod lock;
mod tree;
mod xml;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use toml::Spanned;

use super::MAX_JOINTS;
use super::chain::{Chain, ChainJoint, ChainSource, JointKind, UrdfDetails, inertia_problem};
use super::diag::{FileSpan, ModelError, ModelErrors};
use super::file::RawUrdf;
use super::validate::{Params, Validator};

impl Validator<'_> {
    /// `[dynamics.urdf]`: reads the URDF file and extracts the chain from
    /// `base` to `tip`, merging what hangs off it (fixed joints, and
    /// movable joints locked at 0 or at `locked`'s values).
    pub(in crate::model) fn urdf(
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

/// The chain's joints and the URDF's details.
fn read_chain(
    ux: &mut UrdfErrors,
    text: &str,
    request: &UrdfRequest,
    n: Option<usize>,
) -> Option<(Vec<ChainJoint>, UrdfDetails)> {
    let doc = xml::parse_document(ux, text)?;
    let pos = xml::Positions::new(&doc);
    let robot = tree::parse_robot(ux, &doc, text)?;
    let tree = tree::Tree::new(ux, &pos, &robot)?;
    let base = tree.base(ux, request)?;
    let path = tree.path(ux, &pos, request, &base)?;
    let tip = path.last().map_or(base.clone(), |j| j.child.link.clone());
    let on_path: HashSet<&str> = path.iter().map(|j| j.name.as_str()).collect();
    let tree::Walked {
        mut joints,
        urdf_joints,
        roots,
    } = tree::walk(ux, &pos, &tree, &path)?;
    let entries = lock::off_chain(ux, &pos, &tree, &base, &path, &on_path, &roots)?;
    let lockable = lock::Lockable::new(&entries);
    let value = lock::lock_positions(ux, &pos, &tree, &on_path, &lockable, &request.locked)?;
    let locked = lock::merge(ux, &pos, &lockable, &value, &mut joints)?;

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
