//! The chain in the URDF's tree: the robot as urdf-rs reads it, its links
//! and joints by name, the path of joints from the base link to the tip,
//! and that path walked into the chain's joints (fixed joints folded into
//! their neighbours).

use std::collections::{HashMap, HashSet};

use nalgebra::Vector3;

use super::super::chain::{ChainJoint, Frame, Inertial, JointKind, UrdfJoint};
use super::xml::Positions;
use super::{UrdfErrors, UrdfRequest, names};

/// The URDF's robot; `None` (reported) if urdf-rs rejects it or fails.
pub(super) fn parse_robot(
    ux: &mut UrdfErrors,
    doc: &roxmltree::Document<'_>,
    text: &str,
) -> Option<urdf_rs::Robot> {
    // urdf-rs does the URDF parsing; guard against a panic in it.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
    match parsed {
        Ok(Ok(r)) => Some(r),
        Ok(Err(e)) => {
            let r = doc.root_element().range();
            ux.push(
                r.start..(r.start + 1).min(text.len()),
                format!("not a valid URDF robot: {e}"),
                "in this document",
            );
            None
        }
        Err(_) => {
            ux.push(0..0, "the URDF parser failed on this file", "here");
            None
        }
    }
}

/// A robot's links and joints by name, and its tree.
pub(super) struct Tree<'r> {
    pub(super) robot: &'r urdf_rs::Robot,
    pub(super) links: HashMap<&'r str, &'r urdf_rs::Link>,
    pub(super) joint_by_name: HashMap<&'r str, &'r urdf_rs::Joint>,
    /// Child link → the joint above it; a URDF is a tree, so each link has
    /// one parent.
    parent_joint: HashMap<&'r str, &'r urdf_rs::Joint>,
    /// Parent link → the joints below it, in the URDF's order.
    children: HashMap<&'r str, Vec<&'r urdf_rs::Joint>>,
}

impl<'r> Tree<'r> {
    /// Indexes `robot`; `None` (reported) when a joint names a link the
    /// URDF does not define, or a link is the child of two joints.
    pub(super) fn new(
        ux: &mut UrdfErrors,
        pos: &Positions<'_, '_>,
        robot: &'r urdf_rs::Robot,
    ) -> Option<Self> {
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
        Some(Tree {
            robot,
            links,
            joint_by_name,
            parent_joint,
            children,
        })
    }

    /// The joints below link `at`, in the URDF's order.
    pub(super) fn children_of(&self, at: &str) -> &[&'r urdf_rs::Joint] {
        self.children.get(at).map(Vec::as_slice).unwrap_or(&[])
    }

    fn link_list(&self) -> String {
        format!(
            "the URDF's links: {}",
            names(self.robot.links.iter().map(|l| l.name.as_str()))
        )
    }

    /// The chain's base link: the requested one, else the URDF's root
    /// link; `None` (reported) if there is none or it is not a link.
    pub(super) fn base(&self, ux: &mut UrdfErrors, request: &UrdfRequest) -> Option<String> {
        let base = match &request.base {
            Some((b, _)) => b.clone(),
            None => match self
                .robot
                .links
                .iter()
                .find(|l| !self.parent_joint.contains_key(l.name.as_str()))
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
        if !self.links.contains_key(base.as_str()) {
            let span = request.base.as_ref().map_or(0..0, |b| b.1.clone());
            ux.model(
                span,
                format!("the URDF has no link `{base}`"),
                self.link_list(),
            );
            return None;
        }
        Some(base)
    }

    /// The path of joints from `base` to the requested tip, or (no tip
    /// requested) down from `base` while the way to a revolute joint is
    /// unique; `None` (reported) if the tip is unknown or not below the
    /// base, or the way branches.
    pub(super) fn path(
        &self,
        ux: &mut UrdfErrors,
        pos: &Positions<'_, '_>,
        request: &UrdfRequest,
        base: &str,
    ) -> Option<Vec<&'r urdf_rs::Joint>> {
        let robot = self.robot;
        // Links that have a revolute or continuous joint somewhere below
        // them: the default chain follows them (a gripper's prismatic
        // fingers or a fixed tool do not make a branch).
        let mut leads_to_revolute: HashSet<&str> = HashSet::new();
        for j in &robot.joints {
            if matches!(
                j.joint_type,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
            ) {
                let mut at = j.parent.link.as_str();
                // Each link is marked once, so this stops on a loop too.
                while leads_to_revolute.insert(at) {
                    match self.parent_joint.get(at) {
                        Some(p) => at = p.parent.link.as_str(),
                        None => break,
                    }
                }
            }
        }
        let path: Vec<&urdf_rs::Joint> = match &request.tip {
            Some((tip, tip_span)) => {
                if !self.links.contains_key(tip.as_str()) {
                    ux.model(
                        tip_span.clone(),
                        format!("the URDF has no link `{tip}`"),
                        self.link_list(),
                    );
                    return None;
                }
                let mut path = Vec::new();
                let mut at = tip.as_str();
                while at != base {
                    match self.parent_joint.get(at) {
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
                let mut at = base;
                loop {
                    let kids = self.children_of(at);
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
        Some(path)
    }
}

/// The chain's joints read off the path, before the bodies off the chain
/// are merged into them.
pub(super) struct Walked<'r> {
    /// The chain's joints, bodies empty.
    pub(super) joints: Vec<ChainJoint>,
    /// The same joints as the URDF gives them.
    pub(super) urdf_joints: Vec<UrdfJoint>,
    /// Each chain body's own links (the joint's child link and the links
    /// fixed to it on the path), where they sit in the body frame.
    pub(super) roots: Vec<(usize, &'r urdf_rs::Link, Frame)>,
}

/// Walks the path: fixed joints fold into the next joint's `pre` (before
/// the first revolute joint) or into the current body (after it); `None`
/// (reported) on a zero axis or a joint that is neither revolute,
/// continuous nor fixed.
pub(super) fn walk<'r>(
    ux: &mut UrdfErrors,
    pos: &Positions<'_, '_>,
    tree: &Tree<'r>,
    path: &[&'r urdf_rs::Joint],
) -> Option<Walked<'r>> {
    let mut joints: Vec<ChainJoint> = Vec::new();
    let mut urdf_joints: Vec<UrdfJoint> = Vec::new();
    let mut roots: Vec<(usize, &urdf_rs::Link, Frame)> = Vec::new();
    let mut pending = Frame::identity(); // from the last body frame to here
    for j in path {
        let origin = Frame::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
        let link = tree.links[j.child.link.as_str()];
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
                    position_limits: position_limits(pos, j, kind),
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
    Some(Walked {
        joints,
        urdf_joints,
        roots,
    })
}

/// The kind of a movable URDF joint, `None` for fixed, floating, planar and
/// spherical ones.
pub(super) fn movable_kind(t: &urdf_rs::JointType) -> Option<JointKind> {
    match t {
        urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
        urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
        urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
        _ => None,
    }
}

pub(super) fn type_name(t: &urdf_rs::JointType) -> String {
    format!("{t:?}").to_lowercase()
}

/// A joint's `<limit lower upper>`, when both are written, finite and
/// `lower < upper`; continuous joints have none.
pub(super) fn position_limits(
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
