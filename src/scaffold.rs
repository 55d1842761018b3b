//! `fj new`: a commented model file to start from, so that nobody writes
//! one from nothing. From a URDF it holds the chain, the URDF's limits and
//! the joints fj will lock off the chain; from `--dh` a blank DH table. K,
//! J, B (and a DH table's geometry and inertia) are the placeholder
//! `"TODO"`, which the loader refuses with an error that says what to put
//! there ([`fjgen::model::placeholder`]), so the file fails loudly until
//! they are given. The text depends only on the arguments and the URDF:
//! the same call writes the same bytes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use fjgen::model::ModelErrors;
use fjgen::model::chain::{ChainJoint, Convention, LockSource, UrdfDetails};
use fjgen::model::placeholder::PLACEHOLDER;
use fjgen::model::{MAX_JOINTS, short, toml_key, toml_string};

/// Where the arm's rigid part comes from.
#[derive(Debug, Clone)]
pub enum Source {
    /// A URDF file, with the chain's ends (defaults as in `[dynamics.urdf]`).
    Urdf {
        file: PathBuf,
        base: Option<String>,
        tip: Option<String>,
    },
    /// A blank DH table of `joints` links in `convention`.
    Dh {
        convention: Convention,
        joints: usize,
    },
}

/// Why `fj new` wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum ScaffoldError {
    /// The name cannot be a Rust module ([`fjgen::model::name_problem`]).
    #[error("fj new {name}: {why}; the name becomes the model's Rust module")]
    BadName { name: String, why: String },
    /// The file is there and `force` is off.
    #[error("`{}` exists; give --force to replace it", .0.display())]
    Exists(PathBuf),
    /// A DH table of no joints or more than fj handles.
    #[error("--joints {0}: fj handles arms of 1 to {MAX_JOINTS} joints")]
    Joints(usize),
    /// The URDF cannot be read or has no such chain (file:line:col).
    #[error(transparent)]
    Urdf(#[from] ModelErrors),
    /// The URDF's path as seen from the output folder is not UTF-8 (a
    /// model file holds text).
    #[error("the path `{}` is not UTF-8", .0.display())]
    NotUtf8(PathBuf),
    /// A file system operation failed on `path`.
    #[error("cannot {action} `{}`: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
}

impl ScaffoldError {
    fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> ScaffoldError {
        move |source| ScaffoldError::Io {
            action,
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The word the model file uses for a DH convention.
fn convention_name(c: Convention) -> &'static str {
    match c {
        Convention::Standard => "standard",
        Convention::Modified => "modified",
    }
}

/// The gains written into every scaffold: the paper's two-link case.
const GAINS: fjcore::Gains = fjcore::Gains {
    lambda1: 9.0,
    kd: 15.0,
    l1: 120.0,
    k1: 360.0,
    k2: 180.0,
    l2: 120.0,
};

/// Amplitude (rad) and frequency (rad/s) of the scenario's sinusoids.
const SWING: f64 = 0.1;
const OMEGA: f64 = 1.0;

/// Writes `<out>/<name>.toml` and returns its path; refuses to replace an
/// existing file unless `force`.
pub fn write(
    name: &str,
    source: &Source,
    out: &Path,
    force: bool,
) -> Result<PathBuf, ScaffoldError> {
    if let Some(why) = fjgen::model::name_problem(name) {
        return Err(ScaffoldError::BadName {
            name: name.to_owned(),
            why,
        });
    }
    let path = out.join(format!("{name}.toml"));
    if path.exists() && !force {
        return Err(ScaffoldError::Exists(path));
    }
    std::fs::create_dir_all(out).map_err(ScaffoldError::io("create", out))?;
    let text = match source {
        Source::Urdf { file, base, tip } => {
            let (joints, details) =
                fjgen::model::inspect_urdf(file, base.as_deref(), tip.as_deref())?;
            let written = relative_to(file, out)?;
            urdf_text(name, &written, &joints, &details)
        }
        Source::Dh { convention, joints } => dh_text(name, *convention, *joints)?,
    };
    std::fs::write(&path, text).map_err(ScaffoldError::io("write", &path))?;
    Ok(path)
}

/// `file`'s path as seen from folder `dir`, with `/` separators (what the
/// model file's `file =` must hold, being resolved against its folder).
fn relative_to(file: &Path, dir: &Path) -> Result<String, ScaffoldError> {
    let canon = |p: &Path| p.canonicalize().map_err(ScaffoldError::io("resolve", p));
    let (file_abs, dir_abs) = (canon(file)?, canon(dir)?);
    let rel = pathdiff::diff_paths(&file_abs, &dir_abs).unwrap_or(file_abs);
    let parts: Vec<String> = rel
        .components()
        .map(|c| {
            c.as_os_str()
                .to_str()
                .map(str::to_owned)
                .ok_or_else(|| ScaffoldError::NotUtf8(rel.clone()))
        })
        .collect::<Result<_, _>>()?;
    Ok(parts.join("/"))
}

/// A value for the file: Rust's shortest round-trip form, always with a
/// decimal point or exponent, so TOML reads a float.
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// `x` rounded to 4 decimals (a readable configuration inside the limits).
fn round4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// A name from the URDF, safe inside a `#` comment (no line breaks or
/// other control characters).
fn comment_safe(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

fn list(items: impl IntoIterator<Item = String>) -> String {
    let v: Vec<String> = items.into_iter().collect();
    format!("[{}]", v.join(", "))
}

fn placeholders(n: usize) -> String {
    list((0..n).map(|_| format!("\"{PLACEHOLDER}\"")))
}

/// The opening comment: what the file is, the plant, the convention.
fn header(out: &mut String, name: &str, origin: &str, rigid: &str) {
    let _ = write!(
        out,
        "\
# {name}: a flexible-joint arm for fj, written by `fj new`
# from {origin}.
# Edit it freely: `fj new` does not overwrite it without --force.
#
# fj's plant is Spong's flexible-joint arm: a spring between each link and
# its motor,
#   D(q) q̈ + C(q, q̇) q̇ + g(q) + K (q − x1) = 0     links
#   J ẍ1 + B ẋ1 + K (x1 − q) = u                    motors
# with q the link angles, x1 the motor angles and u the motor torques.
# {rigid}
# K, J and B are marked \"{PLACEHOLDER}\": the file does not load until each is
# given (the error says which, where, and typical values). Then run
# `fj check <this file>` for every check and `fj simulate <this file>`.
#
# Convention: everything is referred to the LINK side of the gearbox. With
# gear ratio N, x1 is the motor angle divided by N and u the motor torque
# times N, so
#   K = the joint's torsional stiffness at the output, N·m/rad;
#   J = rotor inertia × N² (plus the gearbox's input inertia), kg·m²;
#   B = motor-side viscous damping × N², N·m·s/rad.
# Every key is described in docs/model-format.md of the fj repository.
"
    );
}

/// `[dynamics]` with K, J, B as placeholders and what to put there.
fn flexible_joints(out: &mut String, n: usize) {
    let _ = write!(
        out,
        "
[dynamics]
# K, joint stiffness (N·m/rad), one per joint, each > 0. Typical: 1e3–1e4
# for the harmonic-drive joints of a 5–20 kg arm, 1e4–1e5 for large
# industrial joints, 10–100 for small hobby servos.
stiffness = {p}
# J, motor inertia on the link side (kg·m²), each > 0: J = J_rotor·N².
# Typical: 0.1–1 for 100:1–160:1 harmonic drives (3e-5 kg·m² through 100:1
# is 0.3), 1e-3–1e-2 for small arms.
actuator_inertia = {p}
# B, motor damping on the link side (N·m·s/rad), each > 0: B = B_motor·N².
# Typical: 0.1–10.
actuator_damping = {p}
",
        p = placeholders(n)
    );
}

fn gains(out: &mut String) {
    out.push_str(
        "
[gains]
# The paper's two-link gains (section 4.2): a starting point, not a design
# for this arm. `fj check <this file>` says whether they work (the closed
# loop's eigenvalues, continuous and at 1 kHz); try others there with
# `--gain kd=10` before changing them here.
",
    );
    for (k, v) in fjcore::GAIN_NAMES.iter().zip(GAINS.to_array()) {
        let _ = writeln!(out, "{k} = {}", num(v));
    }
}

fn options(out: &mut String, n: usize) {
    if n >= fjgen::model::PARTIALS_OFF_FROM_JOINTS {
        out.push_str(
            "
[options]
# The explicit n×n partials of α1 and α2 serve diagnostics only and grow
# quickly with the joint count (~100 000 emitted lines for 7 joints); the
# controller never needs them.
explicit_partials = false
",
        );
    }
}

/// `[scenario]`: held at `centre` with a small sinusoid per joint;
/// `comment` says where that is (whole `#` lines).
fn scenario(out: &mut String, centre: &[f64], swing: &[f64], comment: &str) {
    let q = list(centre.iter().map(|&x| num(x)));
    let _ = write!(
        out,
        "
[scenario]
{comment}
duration = 10.0
q1 = {q}
x1 = {q}
reference = [
"
    );
    for (c, a) in centre.iter().zip(swing) {
        let _ = writeln!(
            out,
            "  {{ kind = \"sinusoid\", amplitude = {}, omega = {}, offset = {} }},",
            num(*a),
            num(OMEGA),
            num(*c)
        );
    }
    out.push_str("]\n");
}

/// The scaffold for a URDF; `written` is the URDF's path relative to the
/// model file.
pub fn urdf_text(name: &str, written: &str, joints: &[ChainJoint], u: &UrdfDetails) -> String {
    let n = joints.len();
    let file_name = Path::new(written)
        .file_name()
        .map_or(written.to_owned(), |f| f.to_string_lossy().into_owned());
    let mut out = String::new();
    header(
        &mut out,
        name,
        &format!("the URDF `{}`", comment_safe(&file_name)),
        "D, C and g come from the URDF's rigid bodies ([dynamics.urdf] below).",
    );
    let _ = writeln!(
        out,
        "\nname = {}\ndescription = {}\njoints = {n}",
        toml_string(name),
        toml_string(&format!(
            "{} from {file_name}, {} to {}",
            u.robot, u.base, u.tip
        ))
    );
    flexible_joints(&mut out, n);
    let _ = writeln!(
        out,
        "
[dynamics.urdf]
file = {}    # relative to this file
base = {}
tip = {}
# m/s² in the base link's frame: this is z up; change it if the base is
# mounted otherwise (on a wall, upside down).
gravity = [0.0, 0.0, -9.81]
#
# The chain, base to tip: joint, type, the link it moves, the URDF's limits.",
        toml_string(written),
        toml_string(&u.base),
        toml_string(&u.tip)
    );
    let width = u.joints.iter().map(|j| j.name.len()).max().unwrap_or(0);
    let link_width = u
        .joints
        .iter()
        .map(|j| j.child_link.len())
        .max()
        .unwrap_or(0);
    for (i, j) in u.joints.iter().enumerate() {
        let range = j
            .position_limits
            .map_or("no position limits".to_owned(), |(lo, hi)| {
                format!("[{}, {}] {}", short(lo), short(hi), j.kind.unit())
            });
        let effort = j.effort.map_or("no effort limit".to_owned(), |e| {
            format!("{} N·m", short(e))
        });
        let _ = writeln!(
            out,
            "#   {:>2}  {:<width$}  {:<10}  {:<link_width$}  {range}, {effort}",
            i + 1,
            comment_safe(&j.name),
            j.kind.as_str(),
            comment_safe(&j.child_link),
        );
    }
    if u.locked.is_empty() {
        out.push_str("#\n# Nothing hangs off the chain by a movable joint.\n");
    } else {
        out.push_str(
            "#
# Movable joints off the chain (a gripper's fingers, a tool): fj locks each
# one and merges the bodies below it into the chain body it hangs from
# (`fj check` lists them too):\n",
        );
        for l in &u.locked {
            let range = l.limits.map_or(String::new(), |(lo, hi)| {
                format!(", [{}, {}] {}", short(lo), short(hi), l.kind.unit())
            });
            let why = match &l.source {
                LockSource::Zero | LockSource::ModelFile => "by default".to_owned(),
                LockSource::NearestLimit => "its nearest limit: 0 is outside them".to_owned(),
                LockSource::Mimic { master, .. } => {
                    format!("as it mimics {}", comment_safe(master))
                }
            };
            let _ = writeln!(
                out,
                "#   {} ({}{range}): at {} {} ({why}), {} kg into joint {}'s body",
                comment_safe(&l.name),
                l.kind.as_str(),
                short(l.value),
                l.kind.unit(),
                short(l.mass),
                l.into + 1
            );
        }
        // Offer the joints that do not follow another one.
        let free: Vec<String> = u
            .locked
            .iter()
            .filter(|l| !matches!(l.source, LockSource::Mimic { .. }))
            .map(|l| format!("{} = {}", toml_key(&l.name), num(l.value)))
            .collect();
        let _ = writeln!(
            out,
            "# To lock them elsewhere (rad, or m for a prismatic joint; within the
# limits; a mimicking joint follows its master):
# locked = {{ {} }}",
            free.join(", ")
        );
    }
    for note in &u.notes {
        let _ = writeln!(out, "# Note: {}", comment_safe(note));
    }
    gains(&mut out);

    // Limits: the URDF's are used; a commented table to override them.
    let position = u.position_limits.as_ref();
    out.push_str("\n# Limits: ");
    out.push_str(match (position.is_some(), u.torque_limits.is_some()) {
        (true, true) => "the URDF's position limits and efforts (above) are used.",
        (true, false) => "the URDF's position limits (above) are used; it gives no efforts.",
        (false, true) => "the URDF's efforts (above) are used; it gives no position limits.",
        (false, false) => "the URDF gives none.",
    });
    out.push_str(
        "\n# A [limits] table overrides them, key by key (rad; torque in N·m,\n# |u_i| ≤ torque_i):\n# [limits]\n",
    );
    let (lower, upper) = match position {
        Some((lo, hi)) => (
            list(lo.iter().map(|&x| num(x))),
            list(hi.iter().map(|&x| num(x))),
        ),
        None => (
            list((0..n).map(|_| "\"-pi\"".to_owned())),
            list((0..n).map(|_| "\"pi\"".to_owned())),
        ),
    };
    let torque = match &u.torque_limits {
        Some(t) => list(t.iter().map(|&x| num(x))),
        None => list((0..n).map(|_| "100.0".to_owned())),
    };
    let _ = writeln!(
        out,
        "# lower = {lower}\n# upper = {upper}\n# torque = {torque}"
    );
    options(&mut out, n);

    // Mid-range (0 without limits), swinging by at most a quarter of the range.
    let (centre, swing): (Vec<f64>, Vec<f64>) = u
        .joints
        .iter()
        .map(|j| match j.position_limits {
            Some((lo, hi)) => (round4(0.5 * (lo + hi)), SWING.min(0.25 * (hi - lo))),
            None => (0.0, SWING),
        })
        .unzip();
    scenario(
        &mut out,
        &centre,
        &swing,
        "# The arm held at the middle of each joint's range (0 where the URDF gives\n\
         # none), each joint swinging by a small sinusoid about it; the motors\n\
         # start where the links are.",
    );
    out
}

/// The scaffold for a blank DH table of `n` links.
pub fn dh_text(name: &str, convention: Convention, n: usize) -> Result<String, ScaffoldError> {
    if !(1..=MAX_JOINTS).contains(&n) {
        return Err(ScaffoldError::Joints(n));
    }
    let frames = match convention {
        Convention::Standard => {
            "standard DH: frame i sits at the distal end of link i; link i is\n#   Rz(q_i + theta) Tz(d) Tx(a) Rx(alpha)"
        }
        Convention::Modified => {
            "modified DH (Craig): frame i sits at joint i; row i holds a_{i-1},\n# alpha_{i-1}, d_i, theta_i:   Rx(alpha) Tx(a) Rz(q_i + theta) Tz(d)"
        }
    };
    let convention = convention_name(convention);
    let mut out = String::new();
    header(
        &mut out,
        name,
        &format!("a blank {convention} DH table"),
        "D, C and g come from the DH table and the links' inertial data below.",
    );
    let _ = writeln!(
        out,
        "\nname = {}\ndescription = {}\njoints = {n}",
        toml_string(name),
        toml_string(&format!("{n}-joint arm, {convention} DH table"))
    );
    flexible_joints(&mut out, n);
    let _ = write!(
        out,
        "
[dynamics.chain]
convention = \"{convention}\"
# m/s² in the base frame: this is z up.
gravity = [0.0, 0.0, -9.81]
#
# One [[dynamics.chain.links]] per joint, base to tip, in the {frames}
# Every \"{PLACEHOLDER}\" must be replaced (the file does not load until then):
# a, d in m; alpha in rad (expressions such as \"pi/2\" work); theta is the
# joint-angle offset (the DH angle is q + theta); mass in kg, > 0; com the
# centre of mass in m in link i's frame; inertia the tensor about the centre
# of mass in kg·m², axes of link i's frame (positive definite; the products
# xy, xz, yz default to 0).
"
    );
    for i in 1..=n {
        let _ = write!(
            out,
            "
[[dynamics.chain.links]]          # joint {i}
a = \"{PLACEHOLDER}\"
alpha = \"{PLACEHOLDER}\"
d = \"{PLACEHOLDER}\"
theta = 0.0
mass = \"{PLACEHOLDER}\"
com = [\"{PLACEHOLDER}\", \"{PLACEHOLDER}\", \"{PLACEHOLDER}\"]
inertia = {{ xx = \"{PLACEHOLDER}\", yy = \"{PLACEHOLDER}\", zz = \"{PLACEHOLDER}\", xy = 0.0, xz = 0.0, yz = 0.0 }}
"
        );
    }
    gains(&mut out);
    let _ = write!(
        out,
        "
# Joint limits (rad) and torque limits (N·m, |u_i| ≤ torque_i), if the arm
# has them: uncomment and edit.
# [limits]
# lower = {}
# upper = {}
# torque = {}
",
        list((0..n).map(|_| "\"-pi\"".to_owned())),
        list((0..n).map(|_| "\"pi\"".to_owned())),
        list((0..n).map(|_| "100.0".to_owned()))
    );
    options(&mut out, n);
    scenario(
        &mut out,
        &vec![0.0; n],
        &vec![SWING; n],
        "# The arm held at q = 0 (edit it to a configuration inside your limits),\n\
         # each joint swinging by a small sinusoid about it; the motors start\n\
         # where the links are.",
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_as_floats() {
        for x in [0.0, -2.8973, 1.8675, 1e-5, 120.0] {
            let s = num(x);
            assert!(s.contains('.') || s.contains('e'), "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), x);
        }
        assert_eq!(round4(0.5 * (-0.0175 + 3.7525)), 1.8675);
        assert_eq!(comment_safe("a\nb"), "a?b");
    }

    #[test]
    fn dh_rejects_bad_arguments() {
        // A convention other than standard or modified cannot be passed
        // here; `fj new --dh craig2` is refused by the command line
        // (tests/scaffold.rs).
        assert!(
            dh_text("arm", Convention::Standard, 8)
                .unwrap_err()
                .to_string()
                .contains("1 to 7")
        );
        assert!(dh_text("arm", Convention::Standard, 0).is_err());
    }
}
