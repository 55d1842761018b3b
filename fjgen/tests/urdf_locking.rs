//! Movable joints off a URDF chain are locked and their bodies merged into
//! the chain body they hang from; the URDF's limits become the model's
//! unless the model file gives them. Small hand-made arms, each written to
//! its own scratch folder with its model file.

use std::path::{Path, PathBuf};

use fjgen::model::chain::{Inertial, LockSource};
use fjgen::model::{self, LimitSource, Model, ModelErrors};
use nalgebra::{Matrix3, Vector3};

/// A one-joint arm (`shoulder`, about z) whose link `upper` carries what
/// `extra` adds to the URDF.
fn urdf(extra: &str, shoulder_limit: &str, shoulder_type: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="test_arm">
  <link name="base"/>
  <joint name="shoulder" type="{shoulder_type}">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="upper"/>
    <axis xyz="0 0 1"/>
    {shoulder_limit}
  </joint>
  <link name="upper">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
{extra}
</robot>
"#
    )
}

const LIMIT: &str = r#"<limit lower="-1.5" upper="1.5" effort="20" velocity="1"/>"#;

/// A model file for the one-joint arm; `urdf_extra` goes into
/// `[dynamics.urdf]`, `rest` at the end.
fn model_text(urdf_extra: &str, rest: &str, q1: f64) -> String {
    format!(
        r#"name = "test_arm"
joints = 1

[dynamics]
stiffness = [100.0]
actuator_inertia = [0.1]
actuator_damping = [1.0]

[dynamics.urdf]
file = "arm.urdf"
tip = "upper"
gravity = [0.0, -9.81, 0.0]
{urdf_extra}

[gains]
lambda1 = 9.0
kd = 15.0
l1 = 120.0
k1 = 360.0
k2 = 180.0
l2 = 120.0

[scenario]
duration = 1.0
q1 = [{q1:?}]
x1 = [{q1:?}]
reference = [{{ kind = "constant", value = {q1:?} }}]
{rest}
"#
    )
}

fn write(name: &str, urdf: &str, model: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("urdf_locking")
        .join(name);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    std::fs::write(dir.join("arm.urdf"), urdf).expect("write urdf");
    let file = dir.join("arm.toml");
    std::fs::write(&file, model).expect("write model");
    file
}

fn load(name: &str, urdf: &str, model: &str) -> Result<Model, ModelErrors> {
    model::load(&write(name, urdf, model))
}

fn body(m: &Model) -> Inertial {
    m.chain.as_ref().expect("a chain").joints[0].body
}

/// (line, col) of the first `needle` in `text`, 1-based.
fn pos_of(text: &str, needle: &str) -> (usize, usize) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} not in the text"));
    let before = &text[..at];
    (
        before.matches('\n').count() + 1,
        at - before.rfind('\n').map_or(0, |i| i + 1) + 1,
    )
}

/// Independent parallel-axis sum of point bodies (mass, com, tensor about
/// the com, all in one frame).
fn sum(parts: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    let c = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / m;
    let mut i = Matrix3::zeros();
    for (mi, ci, ii) in parts {
        let r = ci - c;
        i += ii + (Matrix3::identity() * r.dot(&r) - r * r.transpose()) * *mi;
    }
    (m, c, i)
}

/// A paddle on a revolute joint 0.5 m along `upper`'s x axis, about z;
/// its centre of mass 0.2 m along its own x axis.
const PADDLE: &str = r#"  <joint name="flap" type="revolute">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="upper"/>
    <child link="paddle"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <link name="paddle">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>"#;

#[test]
fn a_revolute_joint_off_the_chain_locked_at_an_angle_places_its_body() {
    let u = urdf(PADDLE, LIMIT, "revolute");
    let upper = (
        1.0,
        Vector3::new(0.25, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(0.001, 0.01, 0.01)),
    );
    // Locked at π/2 about z: the paddle's centre is at (0.5, 0.2, 0) and
    // its x and y moments swap.
    let half_pi = std::f64::consts::FRAC_PI_2;
    let m = load(
        "revolute_locked",
        &u,
        &model_text("locked = { flap = \"pi/2\" }", "", 0.0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let want = sum(&[
        upper,
        (
            2.0,
            Vector3::new(0.5, 0.2, 0.0),
            Matrix3::from_diagonal(&Vector3::new(0.02, 0.01, 0.03)),
        ),
    ]);
    let b = body(&m);
    assert_eq!(b.mass, 3.0);
    assert!(
        (b.com - want.1).norm() < 1e-15,
        "{:?} vs {:?}",
        b.com,
        want.1
    );
    assert!(
        (b.inertia - want.2).norm() < 1e-15,
        "{} vs {}",
        b.inertia,
        want.2
    );
    let locked = &m.chain.as_ref().unwrap().urdf.as_ref().unwrap().locked;
    assert_eq!(locked.len(), 1);
    assert_eq!(
        (locked[0].name.as_str(), locked[0].value, locked[0].mass),
        ("flap", half_pi, 2.0)
    );
    assert_eq!(locked[0].source, LockSource::ModelFile);
    assert_eq!(
        (locked[0].into, locked[0].parent_link.as_str()),
        (0, "upper")
    );
    let report = m.urdf_report().join("\n");
    assert!(
        report.contains("merged: `flap` (revolute) locked at 1.5708 rad ([dynamics.urdf] locked): link `paddle` and below, 2 kg, into the body of joint 1 `shoulder`"),
        "{report}"
    );

    // By default at 0: the paddle straight out along x.
    let m =
        load("revolute_default", &u, &model_text("", "", 0.0)).unwrap_or_else(|e| panic!("{e}"));
    let want = sum(&[
        upper,
        (
            2.0,
            Vector3::new(0.7, 0.0, 0.0),
            Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.03)),
        ),
    ]);
    assert!((body(&m).com - want.1).norm() < 1e-15);
    assert!((body(&m).inertia - want.2).norm() < 1e-15);
}

#[test]
fn a_prismatic_mimic_follows_its_master() {
    // Two sliders along y; the second mimics the first with multiplier −2
    // and offset 0.01.
    let extra = r#"  <joint name="slide_a" type="prismatic">
    <origin xyz="0.5 0 0"/>
    <parent link="upper"/>
    <child link="a"/>
    <axis xyz="0 2 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="0.1"/>
  </joint>
  <link name="a"><inertial><mass value="0.5"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="slide_b" type="prismatic">
    <origin xyz="0.5 0 0"/>
    <parent link="upper"/>
    <child link="b"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.05" upper="0.05" effort="10" velocity="0.1"/>
    <mimic joint="slide_a" multiplier="-2" offset="0.01"/>
  </joint>
  <link name="b"><inertial><mass value="0.5"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>"#;
    let m = load(
        "mimic",
        &urdf(extra, LIMIT, "revolute"),
        &model_text("locked = { slide_a = 0.02 }", "", 0.0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let locked = &m.chain.as_ref().unwrap().urdf.as_ref().unwrap().locked;
    let values: Vec<(&str, f64)> = locked.iter().map(|l| (l.name.as_str(), l.value)).collect();
    assert_eq!(values, [("slide_a", 0.02), ("slide_b", -2.0 * 0.02 + 0.01)]);
    assert!(
        matches!(&locked[1].source, LockSource::Mimic { master, multiplier, offset }
        if master == "slide_a" && *multiplier == -2.0 && *offset == 0.01)
    );
    // a at y = 0.02 (the axis is normalised), b at y = −0.03.
    let b = body(&m);
    let want_com = (Vector3::new(0.25, 0.0, 0.0)
        + Vector3::new(0.5, 0.02, 0.0) * 0.5
        + Vector3::new(0.5, -0.03, 0.0) * 0.5)
        / 2.0;
    assert!((b.com - want_com).norm() < 1e-15, "{:?}", b.com);
}

#[test]
fn a_default_lock_outside_the_limits_takes_the_nearest_limit() {
    let u = urdf(
        &PADDLE.replace("lower=\"-2\"", "lower=\"0.5\""),
        LIMIT,
        "revolute",
    );
    let m = load("nearest", &u, &model_text("", "", 0.0)).unwrap_or_else(|e| panic!("{e}"));
    let l = &m.chain.as_ref().unwrap().urdf.as_ref().unwrap().locked[0];
    assert_eq!((l.value, l.source.clone()), (0.5, LockSource::NearestLimit));
}

#[test]
fn bad_locks_are_reported_where_written() {
    let u = urdf(PADDLE, LIMIT, "revolute");
    for (name, entry, needle, message, note) in [
        (
            "unknown",
            "locked = { flapp = 0.1 }",
            "flapp",
            "the URDF has no joint `flapp`",
            "the joints that can be locked: `flap`",
        ),
        (
            "on_chain",
            "locked = { shoulder = 0.1 }",
            "shoulder",
            "joint `shoulder` is on the chain: it is one of the model's joints",
            "the joints that can be locked: `flap`",
        ),
        (
            "outside",
            "locked = { flap = 2.5 }",
            "2.5",
            "joint `flap` cannot be locked at 2.5 rad: outside its limits",
            "",
        ),
    ] {
        let text = model_text(entry, "", 0.0);
        let errs = load(name, &u, &text).expect_err(name);
        assert_eq!(errs.len(), 1, "{errs}");
        let e = &errs.0[0];
        assert_eq!(e.message, message, "{e}");
        assert_eq!(e.location(), pos_of(&text, needle), "{e}");
        assert!(e.to_string().contains("arm.toml:"), "{e}");
        if !note.is_empty() {
            assert!(e.notes.iter().any(|n| n == note), "{e}");
        }
        if name == "unknown" {
            assert_eq!(e.help.as_deref(), Some("did you mean `flap`?"));
        }
    }
}

#[test]
fn a_floating_joint_off_the_chain_is_an_error() {
    let u = urdf(
        &PADDLE.replace("type=\"revolute\"", "type=\"floating\""),
        LIMIT,
        "revolute",
    );
    let errs = load("floating", &u, &model_text("", "", 0.0)).expect_err("floating");
    let e = &errs.0[0];
    assert_eq!(
        e.message,
        "joint `flap` is floating and hangs off the chain below link `upper`: fj cannot lock it"
    );
    assert_eq!(e.location(), pos_of(&u, "floating"));
    assert!(
        e.help
            .as_deref()
            .is_some_and(|h| h.contains("make the joint fixed"))
    );
}

#[test]
fn a_mimic_of_a_chain_joint_needs_an_explicit_lock() {
    let u = urdf(
        &PADDLE.replace("<limit", "<mimic joint=\"shoulder\"/>\n    <limit"),
        LIMIT,
        "revolute",
    );
    let errs = load("mimic_chain", &u, &model_text("", "", 0.0)).expect_err("mimic of chain");
    assert!(
        errs.0[0]
            .message
            .contains("mimics `shoulder`: a joint of the chain"),
        "{errs}"
    );
    assert_eq!(errs.0[0].location(), pos_of(&u, "shoulder\"/>"));
    // Locked explicitly, it loads.
    load(
        "mimic_chain_locked",
        &u,
        &model_text("locked = { flap = 0.3 }", "", 0.0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn limits_come_from_the_urdf_unless_the_file_gives_them() {
    let u = urdf("", LIMIT, "revolute");
    let m = load("limits_urdf", &u, &model_text("", "", 0.0)).unwrap_or_else(|e| panic!("{e}"));
    let l = m.limits.as_ref().expect("position limits");
    assert_eq!(
        (l.lower.as_slice(), l.upper.as_slice()),
        (&[-1.5][..], &[1.5][..])
    );
    assert_eq!(m.torque_limits.as_deref(), Some(&[20.0][..]));
    assert_eq!(
        (m.limits_origin.position, m.limits_origin.torque),
        (LimitSource::Urdf, LimitSource::Urdf)
    );

    // The file's `torque` overrides the URDF's effort, key by key.
    let m = load(
        "limits_torque_file",
        &u,
        &model_text("", "[limits]\ntorque = [5.0]", 0.0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.torque_limits.as_deref(), Some(&[5.0][..]));
    assert_eq!(m.limits.as_ref().map(|l| l.upper[0]), Some(1.5));
    assert_eq!(
        (m.limits_origin.position, m.limits_origin.torque),
        (LimitSource::Urdf, LimitSource::ModelFile)
    );
    let m = load(
        "limits_position_file",
        &u,
        &model_text("", "[limits]\nlower = [-0.5]\nupper = [0.5]", 0.0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.limits.as_ref().map(|l| l.upper[0]), Some(0.5));
    assert_eq!(m.torque_limits.as_deref(), Some(&[20.0][..]));

    // Initial positions are checked against the URDF's limits too.
    let text = model_text("", "", 1.6);
    let errs = load("limits_outside", &u, &text).expect_err("outside the URDF's limits");
    let e = &errs.0[0];
    assert_eq!(
        e.message,
        "initial position of joint 1 is outside its limits"
    );
    assert_eq!(e.location(), pos_of(&text, "1.6"));
    assert!(
        e.notes
            .iter()
            .any(|n| n.contains("the URDF's <limit lower upper>")),
        "{e}"
    );

    // A continuous joint has no position limits: none are taken.
    let u = urdf("", r#"<limit effort="20" velocity="1"/>"#, "continuous");
    let m =
        load("limits_continuous", &u, &model_text("", "", 0.0)).unwrap_or_else(|e| panic!("{e}"));
    assert!(m.limits.is_none());
    assert_eq!(m.torque_limits.as_deref(), Some(&[20.0][..]));
    let report = m.urdf_report().join("\n");
    assert!(
        report.contains("note: no joint position limits from the URDF (`shoulder` is continuous)"),
        "{report}"
    );
}

#[test]
fn a_urdf_model_carries_its_drive_table() {
    let u = urdf("", LIMIT, "revolute");
    let m = load("drive_none", &u, &model_text("", "", 0.0)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.drive, None);
    let m = load(
        "drive_urdf",
        &u,
        &model_text(
            "",
            "[drive]\ndelay = 1.0\nmotor_coulomb = 0.5\nlink_viscous = [0.02]",
            0.0,
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let d = m.drive.as_ref().expect("the file's [drive]");
    assert_eq!(d.delay, 1.0);
    assert_eq!(d.motor_coulomb, [0.5]);
    assert_eq!(d.link_coulomb, [0.0]);
    assert_eq!(d.link_viscous, [0.02]);
    assert_eq!(d.friction_velocity, fjcore::DEFAULT_FRICTION_VELOCITY);
    // The URDF's limits are still taken beside it.
    assert_eq!(m.torque_limits.as_deref(), Some(&[20.0][..]));
}
