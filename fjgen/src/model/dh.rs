//! `[dynamics.chain]`: a Denavit–Hartenberg table with inertial data per
//! link, read into a [`Chain`], every problem reported where it was
//! written.

use nalgebra::{Matrix3, Vector3};
use toml::Spanned;

use super::chain::{Chain, ChainJoint, ChainSource, Convention, DhRow, Inertial, inertia_problem};
use super::file::{RawChain, RawEntry, RawInertiaTensor, RawLink, RawVector};
use super::validate::{Params, Validator};

impl Validator<'_> {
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
    pub(super) fn chain_gravity(
        &mut self,
        raw: &RawVector,
        params: &Params,
    ) -> Option<Vector3<f64>> {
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
    pub(in crate::model) fn chain(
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
}

/// True when `alpha` is k·π for an integer k, to within the tolerance the
/// chain's frames use ([`super::chain::quarter_turns`]): the DH joint axes
/// before and after it are then exactly parallel.
fn is_multiple_of_pi(alpha: f64) -> bool {
    super::chain::quarter_turns(alpha).is_some_and(|k| k % 2 == 0)
}
