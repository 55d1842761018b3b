//! A serial chain of revolute joints with the links' inertial data: what a
//! model file gives instead of D(q) and g(q) when it has a `[dynamics.chain]`
//! (Denavit–Hartenberg table) or a `[dynamics.urdf]` section.
//!
//! Every source is brought to one form: body `i`'s frame is
//! `T_i = T_{i−1} · pre_i · Rot(axis_i, q_i) · post_i` with `T_0` the base
//! frame. Standard DH (frame i at the distal end of link i) is
//! `pre = I, axis = z, post = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`; modified DH
//! (Craig: frame i at joint i) is `pre = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i),
//! axis = z, post = I`; URDF is `pre = <origin>, axis = <axis>, post = I`.
//! Each body's mass, centre of mass and inertia tensor (about the centre of
//! mass) are expressed in its own frame `T_i`.

use nalgebra::{Matrix3, Vector3};

use super::diag::FileSpan;

/// How close (in quarter turns) a constant angle must be to a multiple of
/// π/2 for [`sin_cos_exact`] to treat it as one: 1e-12 quarter turns, about
/// 1.6e-12 rad.
///
/// A model angle that close to a right angle is meant as a right angle:
/// `"pi/2"` in a model file evaluates to the f64 nearest π/2, 6e-17 rad
/// off, and a URDF's `1.5707963267948966` (or any value written to 13
/// significant digits or more) lands within the tolerance too. Taking sin
/// and cos of such an f64 gives `cos = 6.1e-17` instead of 0: a rounding
/// error of the angle's representation, not a property of the arm, that
/// would keep every product with it alive in the generated code. Turning
/// the rotation by at most 1.6e-12 rad moves a point 1 m away by 1.6 pm,
/// far below any arm's manufacturing tolerance or repeatability and below
/// what the model's own f64 data (lengths and inertias to ~16 digits of
/// values of order 1) resolve. An angle further from a right angle is left
/// as written.
pub const RIGHT_ANGLE_TOLERANCE: f64 = 1e-12;

/// Multiples of π/2 up to this many quarter turns (64 full turns) are
/// recognised; beyond it the f64 spacing of the angle itself approaches
/// the tolerance, and the angle is taken as written.
const MAX_QUARTER_TURNS: f64 = 256.0;

/// `(sin, cos)` of a constant angle of the model (a DH `alpha` or `theta`
/// offset, a URDF `rpy`, a locked joint's position), exactly 0 or ±1 when
/// the angle is a multiple of π/2 to within [`RIGHT_ANGLE_TOLERANCE`];
/// `f64::sin_cos` otherwise. Products of such exact entries are exact in
/// floating point, so composed rotations keep their exact zeros and ones
/// (the graph then drops every product with a zero).
pub fn sin_cos_exact(angle: f64) -> (f64, f64) {
    match quarter_turns(angle) {
        Some(k) => match k.rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        },
        None => angle.sin_cos(),
    }
}

/// `Some(k)` when `angle` is k·π/2 to within [`RIGHT_ANGLE_TOLERANCE`]
/// (and |k| ≤ 256), the angles [`sin_cos_exact`] makes exact.
pub fn quarter_turns(angle: f64) -> Option<i64> {
    let quarters = angle / core::f64::consts::FRAC_PI_2;
    let k = quarters.round();
    // k is a small integer when this holds, so the cast is exact.
    (quarters.is_finite()
        && k.abs() <= MAX_QUARTER_TURNS
        && (quarters - k).abs() < RIGHT_ANGLE_TOLERANCE)
        .then_some(k as i64)
}

/// A rigid transform: rotation then translation (`x ↦ R x + p`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Frame {
    /// The identity transform.
    pub fn identity() -> Self {
        Frame {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A pure rotation about x.
    pub fn rot_x(angle: f64) -> Self {
        Frame::rot_axis(&Vector3::x(), angle)
    }

    /// A pure rotation about z.
    pub fn rot_z(angle: f64) -> Self {
        Frame::rot_axis(&Vector3::z(), angle)
    }

    /// A pure rotation by `angle` about the unit vector `axis`:
    /// `cos I + sin [u]× + (1 − cos) u uᵀ` (Rodrigues, the formula
    /// nalgebra's `Rotation3::from_axis_angle` evaluates), with sin and cos
    /// from [`sin_cos_exact`]. The identity for a zero angle or a zero (or
    /// non-finite) axis.
    pub fn rot_axis(axis: &Vector3<f64>, angle: f64) -> Self {
        let norm = axis.norm();
        if angle == 0.0 || !(norm.is_finite() && norm > 0.0) {
            return Frame::identity();
        }
        let u = axis / norm;
        let (s, c) = sin_cos_exact(angle);
        let (ux, uy, uz) = (u[0], u[1], u[2]);
        let (sqx, sqy, sqz) = (ux * ux, uy * uy, uz * uz);
        let one_m_cos = 1.0 - c;
        Frame {
            rotation: Matrix3::new(
                sqx + (1.0 - sqx) * c,
                ux * uy * one_m_cos - uz * s,
                ux * uz * one_m_cos + uy * s,
                ux * uy * one_m_cos + uz * s,
                sqy + (1.0 - sqy) * c,
                uy * uz * one_m_cos - ux * s,
                ux * uz * one_m_cos - uy * s,
                uy * uz * one_m_cos + ux * s,
                sqz + (1.0 - sqz) * c,
            ),
            translation: Vector3::zeros(),
        }
    }

    /// A pure translation.
    pub fn translate(x: f64, y: f64, z: f64) -> Self {
        Frame {
            rotation: Matrix3::identity(),
            translation: Vector3::new(x, y, z),
        }
    }

    /// URDF's `<origin xyz rpy>`: `Rz(yaw) Ry(pitch) Rx(roll)`, then the
    /// offset (the product written out as nalgebra's
    /// `Rotation3::from_euler_angles` does), with sin and cos from
    /// [`sin_cos_exact`].
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let (sr, cr) = sin_cos_exact(rpy[0]);
        let (sp, cp) = sin_cos_exact(rpy[1]);
        let (sy, cy) = sin_cos_exact(rpy[2]);
        Frame {
            rotation: Matrix3::new(
                cy * cp,
                cy * sp * sr - sy * cr,
                cy * sp * cr + sy * sr,
                sy * cp,
                sy * sp * sr + cy * cr,
                sy * sp * cr - cy * sr,
                -sp,
                cp * sr,
                cp * cr,
            ),
            translation: Vector3::from(xyz),
        }
    }

    /// `self · other`.
    pub fn then(&self, other: &Frame) -> Frame {
        Frame {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// True if this is the identity up to rounding.
    pub fn is_identity(&self) -> bool {
        (self.rotation - Matrix3::identity()).abs().max() < 1e-15
            && self.translation.abs().max() < 1e-15
    }
}

/// Mass, centre of mass and rotational inertia of one rigid body, in the
/// body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// kg, > 0.
    pub mass: f64,
    /// Centre of mass (m) in the body frame.
    pub com: Vector3<f64>,
    /// Inertia tensor (kg m²) about the centre of mass, axes of the body frame.
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    /// The inertial data of `self` and `other` as one rigid body, both in the
    /// same frame (a URDF fixed joint merges the child into its parent).
    pub fn merged(&self, other: &Inertial) -> Inertial {
        let mass = self.mass + other.mass;
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        // Parallel-axis theorem: I about c of a body of mass m centred at r.
        let shift = |m: f64, r: Vector3<f64>| -> Matrix3<f64> {
            (Matrix3::identity() * r.dot(&r) - r * r.transpose()) * m
        };
        let inertia = self.inertia
            + shift(self.mass, self.com - com)
            + other.inertia
            + shift(other.mass, other.com - com);
        Inertial { mass, com, inertia }
    }

    /// `self` and `other` as one body, both in the same frame; a massless
    /// side adds only its inertia tensor (a URDF link without `<inertial>`
    /// has mass 0, and [`Inertial::merged`] of two such would divide 0 by 0).
    pub fn combined(&self, other: &Inertial) -> Inertial {
        if self.mass + other.mass > 0.0 {
            self.merged(other)
        } else {
            Inertial {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: self.inertia + other.inertia,
            }
        }
    }

    /// No mass, no inertia.
    pub fn zero() -> Inertial {
        Inertial {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The same body seen from a frame `f` (body frame = `f` · this frame).
    pub fn transformed(&self, f: &Frame) -> Inertial {
        Inertial {
            mass: self.mass,
            com: f.rotation * self.com + f.translation,
            inertia: f.rotation * self.inertia * f.rotation.transpose(),
        }
    }
}

/// One revolute joint and the body it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// For messages: `link 3` or the URDF joint's name.
    pub name: String,
    /// Fixed transform from the previous body frame to the joint.
    pub pre: Frame,
    /// Unit rotation axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Fixed transform from the rotated joint frame to the body frame.
    pub post: Frame,
    /// The body's inertial data in its frame.
    pub body: Inertial,
    /// Where the link was written (the model file's link entry, or the
    /// model file's `[dynamics.urdf]` table for a URDF).
    pub span: FileSpan,
}

/// Which convention a DH table is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convention {
    /// Standard (distal) DH: `Rz(θ) Tz(d) Tx(a) Rx(α)`.
    Standard,
    /// Modified (proximal, Craig) DH: `Rx(α) Tx(a) Rz(θ) Tz(d)`.
    Modified,
}

/// Where a chain came from.
#[derive(Debug, Clone, PartialEq)]
pub enum ChainSource {
    /// A DH table in the model file.
    Dh(Convention),
    /// A URDF file (path as written, resolved against the model file).
    Urdf { path: String },
}

/// A serial chain of revolute joints, base to tip.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    pub joints: Vec<ChainJoint>,
    /// Gravitational acceleration in the base frame (m/s²), e.g. (0, 0, −9.81).
    pub gravity: Vector3<f64>,
    pub source: ChainSource,
    /// The `[dynamics.chain]` or `[dynamics.urdf]` table in the model file.
    pub span: FileSpan,
    /// What the URDF said besides the bodies, for a chain read from one.
    pub urdf: Option<UrdfDetails>,
}

/// The kind of a URDF joint fj can move (on the chain) or lock (off it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
}

impl JointKind {
    /// The URDF `type` attribute.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// The unit of the joint's position.
    pub fn unit(self) -> &'static str {
        match self {
            JointKind::Prismatic => "m",
            _ => "rad",
        }
    }
}

/// One chain joint as the URDF gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    pub name: String,
    /// The link the joint moves.
    pub child_link: String,
    pub kind: JointKind,
    /// `<limit lower upper>` when both are given and `lower < upper`.
    pub position_limits: Option<(f64, f64)>,
    /// `<limit effort>` when given and > 0 (N·m at the joint, i.e. on the
    /// link side of the gearbox).
    pub effort: Option<f64>,
}

/// Why a locked joint sits where it does.
#[derive(Debug, Clone, PartialEq)]
pub enum LockSource {
    /// At 0, the default.
    Zero,
    /// At the nearest end of its limits, because 0 is outside them.
    NearestLimit,
    /// At the value of `[dynamics.urdf] locked`.
    ModelFile,
    /// By `<mimic joint multiplier offset>`: `multiplier · master + offset`.
    Mimic {
        master: String,
        multiplier: f64,
        offset: f64,
    },
}

/// A movable joint off the chain that fj locked, merging the bodies below
/// it into the chain body it hangs from.
#[derive(Debug, Clone, PartialEq)]
pub struct LockedJoint {
    pub name: String,
    pub kind: JointKind,
    /// The position it is locked at (rad, or m for a prismatic joint).
    pub value: f64,
    pub source: LockSource,
    /// `<limit lower upper>`, if given (and `lower < upper`).
    pub limits: Option<(f64, f64)>,
    /// The link it hangs from and the link it moves.
    pub parent_link: String,
    pub child_link: String,
    /// Index of the chain joint whose body took the merged bodies.
    pub into: usize,
    /// Mass of everything below the joint (its child link and what hangs
    /// off that), kg.
    pub mass: f64,
}

/// The URDF side of a chain read from a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfDetails {
    /// `<robot name>`.
    pub robot: String,
    pub base: String,
    pub tip: String,
    /// One per chain joint, base to tip.
    pub joints: Vec<UrdfJoint>,
    /// Movable joints off the chain, in the URDF's order below each chain
    /// body (depth first).
    pub locked: Vec<LockedJoint>,
    /// Joint position limits from the URDF, when every chain joint has
    /// them (lower, upper).
    pub position_limits: Option<(Vec<f64>, Vec<f64>)>,
    /// Torque limits from the URDF's efforts, when every chain joint has one.
    pub torque_limits: Option<Vec<f64>>,
    /// Why limits were not taken, and similar remarks for `fj check`.
    pub notes: Vec<String>,
}

/// One row of a DH table, with the link's inertial data in the link frame
/// of the same convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    pub a: f64,
    pub alpha: f64,
    pub d: f64,
    /// Joint angle offset: the DH θ is `q + theta`.
    pub theta: f64,
}

impl DhRow {
    /// `(pre, post)` of this row for `convention`.
    pub fn frames(&self, convention: Convention) -> (Frame, Frame) {
        match convention {
            Convention::Standard => (
                Frame::identity(),
                Frame::rot_z(self.theta)
                    .then(&Frame::translate(0.0, 0.0, self.d))
                    .then(&Frame::translate(self.a, 0.0, 0.0))
                    .then(&Frame::rot_x(self.alpha)),
            ),
            Convention::Modified => (
                Frame::rot_x(self.alpha)
                    .then(&Frame::translate(self.a, 0.0, 0.0))
                    .then(&Frame::rot_z(self.theta))
                    .then(&Frame::translate(0.0, 0.0, self.d)),
                Frame::identity(),
            ),
        }
    }
}

/// Why an inertia tensor is not physical, if it is not: symmetric by
/// construction; it must be positive definite and satisfy the triangle
/// inequalities of its principal moments.
pub fn inertia_problem(i: &Matrix3<f64>) -> Option<String> {
    let eig = i.symmetric_eigenvalues();
    let mut e: Vec<f64> = eig.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    let scale = e[2].abs().max(1e-300);
    if !e.iter().all(|x| x.is_finite()) {
        return Some("its entries are not finite".to_owned());
    }
    if e[0] <= 1e-12 * scale {
        return Some(format!(
            "it is not positive definite (principal moments {:.6e}, {:.6e}, {:.6e})",
            e[0], e[1], e[2]
        ));
    }
    if e[0] + e[1] < e[2] * (1.0 - 1e-9) {
        return Some(format!(
            "its principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality (the two smaller must add up to at least the largest)",
            e[0], e[1], e[2]
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dh_conventions_agree_on_a_planar_arm() {
        // A planar 2-link arm: standard DH a = l, modified DH shifts a by one row.
        let std = [
            DhRow {
                a: 1.0,
                alpha: 0.0,
                d: 0.0,
                theta: 0.0,
            },
            DhRow {
                a: 0.5,
                alpha: 0.0,
                d: 0.0,
                theta: 0.0,
            },
        ];
        let (p0, q0) = std[0].frames(Convention::Standard);
        assert!(p0.is_identity());
        assert!((q0.translation - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        let m = DhRow {
            a: 1.0,
            alpha: 0.0,
            d: 0.0,
            theta: 0.0,
        };
        let (p, q) = m.frames(Convention::Modified);
        assert!(q.is_identity());
        assert!((p.translation - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    #[allow(clippy::approx_constant)] // π/2 as files write it is the point here
    fn right_angles_have_exact_sines_and_cosines() {
        use core::f64::consts::{FRAC_PI_2, PI};
        for (k, angle) in [0.0, FRAC_PI_2, PI, 3.0 * FRAC_PI_2, 2.0 * PI]
            .into_iter()
            .enumerate()
        {
            let want = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)][k % 4];
            assert_eq!(sin_cos_exact(angle), want, "{k}·π/2");
            assert_eq!(sin_cos_exact(-angle), (-want.0, want.1), "−{k}·π/2");
        }
        // As a URDF writes it, and to 13 significant digits.
        assert_eq!(sin_cos_exact(1.5707963267948966), (1.0, 0.0));
        assert_eq!(sin_cos_exact(-1.570796326795), (-1.0, 0.0));
        assert_eq!(quarter_turns(100.0 * PI), Some(200));
        // Further off than the tolerance: taken as written.
        for angle in [FRAC_PI_2 + 1e-10, 1.5707963, 0.3, 1e-9, f64::NAN, 1e300] {
            let (s, c) = sin_cos_exact(angle);
            assert_eq!(s.to_bits(), angle.sin().to_bits(), "{angle}");
            assert_eq!(c.to_bits(), angle.cos().to_bits(), "{angle}");
        }
        // Rotations built from them are exact, and so are their products.
        let r = Frame::rot_x(FRAC_PI_2)
            .then(&Frame::rot_z(-FRAC_PI_2))
            .then(&Frame::from_xyz_rpy([0.0; 3], [FRAC_PI_2, PI, -FRAC_PI_2]));
        assert!(
            r.rotation.iter().all(|x| [0.0, 1.0, -1.0].contains(x)),
            "{r:?}"
        );
        // A general angle gives what nalgebra gives.
        let axis = Vector3::new(1.0, 2.0, -0.5);
        let ours = Frame::rot_axis(&axis, 0.7).rotation;
        let theirs =
            *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.7)
                .matrix();
        assert!((ours - theirs).abs().max() <= 1e-16, "{ours} {theirs}");
        let ours = Frame::from_xyz_rpy([0.0; 3], [0.1, -0.2, 0.3]).rotation;
        let theirs = *nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.3).matrix();
        assert_eq!(ours, theirs);
    }

    #[test]
    fn merging_two_point_masses() {
        let a = Inertial {
            mass: 1.0,
            com: Vector3::new(1.0, 0.0, 0.0),
            inertia: Matrix3::zeros(),
        };
        let b = Inertial {
            mass: 1.0,
            com: Vector3::new(-1.0, 0.0, 0.0),
            inertia: Matrix3::zeros(),
        };
        let m = a.merged(&b);
        assert_eq!(m.mass, 2.0);
        assert!(m.com.norm() < 1e-15);
        // two unit masses at ±1 on x: Iyy = Izz = 2, Ixx = 0
        assert!((m.inertia - Matrix3::from_diagonal(&Vector3::new(0.0, 2.0, 2.0))).norm() < 1e-15);
    }

    #[test]
    fn inertia_checks() {
        assert!(inertia_problem(&Matrix3::identity()).is_none());
        assert!(inertia_problem(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))).is_some());
        assert!(inertia_problem(&Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))).is_some());
    }
}
