//! What hangs off the chain: every link below a chain body that is not on
//! the chain, the movable joints among them locked at one position each
//! (`locked`, then mimics, then 0 or the nearest limit), and their bodies
//! merged into the chain body they hang from.

use std::collections::{HashMap, HashSet};

use nalgebra::{Matrix3, Vector3};

use super::super::chain::{ChainJoint, Frame, Inertial, JointKind, LockSource, LockedJoint};
use super::super::diag;
use super::tree::{Tree, movable_kind, position_limits, type_name};
use super::xml::Positions;
use super::{LockRequest, UrdfErrors, names, toml_key};

/// A link off the chain, in depth-first order below the chain body it
/// belongs to.
pub(super) struct OffChain<'r> {
    /// Index of the chain joint whose body it joins.
    body: usize,
    link: &'r urdf_rs::Link,
    /// The entry above it and the joint between them; `None` for a link of
    /// the chain itself (placed at `root_frame` in the body frame).
    parent: Option<(usize, &'r urdf_rs::Joint)>,
    root_frame: Frame,
}

/// Everything hanging off each chain body (`roots`: the body's own links),
/// depth first in the URDF's order; `None` (reported) on a loop. A joint
/// off the chain that cannot be locked (floating, planar, spherical) is
/// reported and left out.
pub(super) fn off_chain<'r>(
    ux: &mut UrdfErrors,
    pos: &Positions<'_, '_>,
    tree: &Tree<'r>,
    base: &str,
    path: &[&'r urdf_rs::Joint],
    on_path: &HashSet<&str>,
    roots: &[(usize, &'r urdf_rs::Link, Frame)],
) -> Option<Vec<OffChain<'r>>> {
    let mut visited: HashSet<&str> = HashSet::new();
    visited.insert(base);
    for j in path {
        visited.insert(j.child.link.as_str());
    }
    let mut entries: Vec<OffChain<'_>> = Vec::new();
    for (body, link, frame) in roots {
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
            let kids = tree.children_of(at);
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
                    link: tree.links[child],
                    parent: Some((here, j)),
                    root_frame: Frame::identity(),
                });
            }
        }
    }
    if ux.failed() {
        return None;
    }
    Some(entries)
}

/// The movable joints among the entries off the chain: the `k`-th is the
/// joint above entry `index[k]`.
pub(super) struct Lockable<'e, 'r> {
    entries: &'e [OffChain<'r>],
    index: Vec<usize>,
    by_name: HashMap<&'r str, usize>,
}

impl<'e, 'r> Lockable<'e, 'r> {
    pub(super) fn new(entries: &'e [OffChain<'r>]) -> Self {
        let index: Vec<usize> = (0..entries.len())
            .filter(|&e| {
                entries[e]
                    .parent
                    .is_some_and(|(_, j)| movable_kind(&j.joint_type).is_some())
            })
            .collect();
        let by_name: HashMap<&str, usize> = index
            .iter()
            .enumerate()
            .map(|(k, &e)| (entries[e].parent.expect("lockable").1.name.as_str(), k))
            .collect();
        Lockable {
            entries,
            index,
            by_name,
        }
    }

    fn len(&self) -> usize {
        self.index.len()
    }

    fn joint(&self, k: usize) -> &'r urdf_rs::Joint {
        self.entries[self.index[k]].parent.expect("lockable").1
    }

    fn kind(&self, k: usize) -> JointKind {
        movable_kind(&self.joint(k).joint_type).expect("movable")
    }

    fn limits(&self, pos: &Positions<'_, '_>, k: usize) -> Option<(f64, f64)> {
        position_limits(pos, self.joint(k), self.kind(k))
    }

    fn names(&self) -> String {
        if self.index.is_empty() {
            "this URDF has no movable joints off the chain".to_owned()
        } else {
            format!(
                "the joints that can be locked: {}",
                names((0..self.len()).map(|k| self.joint(k).name.as_str()))
            )
        }
    }
}

/// Where each lockable joint is locked and why: `locked` first, then
/// mimics, then 0 (or the nearest limit when 0 is outside the joint's
/// limits); `None` (reported) if a request or a mimic cannot be met.
pub(super) fn lock_positions(
    ux: &mut UrdfErrors,
    pos: &Positions<'_, '_>,
    tree: &Tree<'_>,
    on_path: &HashSet<&str>,
    lockable: &Lockable<'_, '_>,
    requests: &[LockRequest],
) -> Option<Vec<Option<(f64, LockSource)>>> {
    let mut value: Vec<Option<(f64, LockSource)>> = vec![None; lockable.len()];
    for r in requests {
        let Some(&k) = lockable.by_name.get(r.name.as_str()) else {
            let why = match tree.joint_by_name.get(r.name.as_str()) {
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
                (0..lockable.len()).map(|k| lockable.joint(k).name.as_str()),
            )
            .map(|c| format!("did you mean `{c}`?"));
            let m = ux.model(r.key.clone(), why, "not a joint fj can lock");
            m.notes.push(lockable.names());
            m.help = help;
            continue;
        };
        let unit = lockable.kind(k).unit();
        if let Some((lo, hi)) = lockable.limits(pos, k)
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
    let default_of = |k: usize| match lockable.limits(pos, k) {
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
        let mut in_seq: HashSet<usize> = [k].into_iter().collect();
        let resolved = loop {
            let cur = *seq.last().expect("nonempty");
            if value[cur].is_some() {
                break true;
            }
            let j = lockable.joint(cur);
            let Some(m) = &j.mimic else {
                value[cur] = Some(default_of(cur));
                break true;
            };
            match lockable.by_name.get(m.joint.as_str()) {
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
                    let why = match tree.joint_by_name.get(m.joint.as_str()) {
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
            let j = lockable.joint(e);
            let m = j.mimic.as_ref().expect("a mimic");
            let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            let v = multiplier * mv + offset;
            let limits = lockable.limits(pos, e);
            if !v.is_finite() || limits.is_some_and(|(lo, hi)| !(lo..=hi).contains(&v)) {
                let unit = lockable.kind(e).unit();
                let range = limits.map_or(String::new(), |(lo, hi)| {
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
    Some(value)
}

/// Places every entry in its chain body's frame (a locked joint moved to
/// its `value`) and merges it into that body of `joints`; returns the
/// locked joints, or `None` (reported) on a bad mass or a zero axis.
pub(super) fn merge(
    ux: &mut UrdfErrors,
    pos: &Positions<'_, '_>,
    lockable: &Lockable<'_, '_>,
    value: &[Option<(f64, LockSource)>],
    joints: &mut [ChainJoint],
) -> Option<Vec<LockedJoint>> {
    let entries = lockable.entries;
    let mut frames: Vec<Frame> = Vec::with_capacity(entries.len());
    let mut subtree_mass: Vec<f64> = vec![0.0; entries.len()];
    let mut lock_of_entry: HashMap<usize, usize> = HashMap::new();
    for (k, &e) in lockable.index.iter().enumerate() {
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
                        } else if lockable.kind(k) == JointKind::Prismatic {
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
    let locked = lockable
        .index
        .iter()
        .enumerate()
        .map(|(k, &e)| {
            let j = lockable.joint(k);
            let (v, source) = value[k].clone().unwrap_or((0.0, LockSource::Zero));
            LockedJoint {
                name: j.name.clone(),
                kind: lockable.kind(k),
                value: v,
                source,
                limits: lockable.limits(pos, k),
                parent_link: j.parent.link.clone(),
                child_link: j.child.link.clone(),
                into: entries[e].body,
                mass: subtree_mass[e],
            }
        })
        .collect();
    Some(locked)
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
