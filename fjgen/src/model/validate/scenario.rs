//! `[scenario]`: the default simulation's duration, initial state and
//! references.

use toml::Spanned;

use super::super::diag;
use super::super::file::{self, RawReference, RawVector};
use super::super::{Limits, Reference, Scenario, ScenarioWaypoints};
use super::{HelpMut, Params, Validator};

impl Validator<'_> {
    /// A vector of constant numbers (numbers or constant expressions), all
    /// finite, n entries (if n is known).
    pub(super) fn numbers(
        &mut self,
        raw: &RawVector,
        n: Option<usize>,
        what: &str,
        params: &Params,
    ) -> Option<Vec<f64>> {
        let mut values = Vec::with_capacity(raw.get_ref().len());
        for (i, v) in raw.get_ref().iter().enumerate() {
            let value = self.const_value(v, &format!("`{what}` entry {}", i + 1), what, params);
            values.push(value.map(|(x, _)| x));
        }
        let n = n?;
        self.vector_len(raw, values, n, what)
    }

    /// The scenario, and its waypoints when it gives `waypoints` instead
    /// of `reference` (the reference is then each joint held at the first
    /// waypoint: what the waypoint reference is before it starts).
    pub(super) fn scenario(
        &mut self,
        raw: &Spanned<file::RawScenario>,
        n: Option<usize>,
        limits: Option<&Limits>,
        limits_from_urdf: bool,
        params: &Params,
    ) -> Option<(Scenario, Option<ScenarioWaypoints>)> {
        let s = raw.get_ref();
        let mut ok = true;
        let duration = self.const_value(
            &s.duration,
            "`scenario.duration`",
            "scenario.duration",
            params,
        );
        if let Some((d, number)) = duration
            && d <= 0.0
        {
            ok = false;
            self.err(
                s.duration.span(),
                "`scenario.duration` must be positive",
                found(d, number),
            )
            .with_help_mut("the simulated time in seconds, e.g. `duration = 10.0`".to_owned());
        }
        let q1 = self.numbers(&s.q1, n, "scenario.q1", params);
        let x1 = self.numbers(&s.x1, n, "scenario.x1", params);
        let zeros = || n.map(|n| vec![0.0; n]);
        let dq1 = match &s.dq1 {
            Some(v) => self.numbers(v, n, "scenario.dq1", params),
            None => zeros(),
        };
        let x2 = match &s.x2 {
            Some(v) => self.numbers(v, n, "scenario.x2", params),
            None => zeros(),
        };
        if let (Some(q1), Some(lim)) = (&q1, limits) {
            for (i, q) in q1.iter().enumerate() {
                let (lo, hi) = (lim.lower[i], lim.upper[i]);
                if !(lo..=hi).contains(q) {
                    ok = false;
                    let e = self.err(
                        s.q1.get_ref()[i].span(),
                        format!("initial position of joint {} is outside its limits", i + 1),
                        format!("{q} is not in [{lo}, {hi}]"),
                    );
                    if limits_from_urdf {
                        e.notes.push("the limits are the URDF's <limit lower upper>; `[limits] lower` and `upper` in the model file override them".to_owned());
                    }
                }
            }
        }
        let (reference, waypoints) = match (&s.reference, &s.waypoints) {
            (Some(refs), None) => {
                let r = self.references(refs, n, params);
                ok &= r.is_some();
                (r.unwrap_or_default(), None)
            }
            (None, Some(w)) => {
                let w = self.waypoints(w, n, params);
                ok &= w.is_some() || n.is_none();
                let held = w.as_ref().map_or_else(Vec::new, |w| {
                    let n = n.unwrap_or(0);
                    w.data
                        .positions_at(n, 0)
                        .iter()
                        .map(|&value| Reference::Constant { value })
                        .collect()
                });
                (held, w)
            }
            (Some(_), Some(w)) => {
                ok = false;
                self.err(
                    w.span(),
                    "`scenario` gives both `reference` and `waypoints`",
                    "one of the two",
                )
                .with_help_mut(
                    "`reference` is one shape per joint; `waypoints` a planner's trajectory \
                     for the whole arm: keep one"
                        .to_owned(),
                );
                (Vec::new(), None)
            }
            (None, None) => {
                ok = false;
                self.err(
                    raw.span(),
                    "`[scenario]` has no `reference` and no `waypoints`",
                    "the scenario's reference is missing",
                )
                .with_help_mut(
                    "add `reference = [{ kind = \"constant\", value = 0.0 }, …]` (one per joint) \
                     or `waypoints = \"trajectory.csv\"`"
                        .to_owned(),
                );
                (Vec::new(), None)
            }
        };
        let scenario = Scenario {
            duration: duration?.0,
            q1: q1?,
            dq1: dq1?,
            x1: x1?,
            x2: x2?,
            reference,
        };
        ok.then_some((scenario, waypoints))
    }

    /// `scenario.reference`: one valid reference per joint.
    fn references(
        &mut self,
        refs: &Spanned<Vec<Spanned<RawReference>>>,
        n: Option<usize>,
        params: &Params,
    ) -> Option<Vec<Reference>> {
        let mut ok = true;
        let list = refs.get_ref();
        let mut reference = Vec::with_capacity(list.len());
        for r in list {
            match self.reference(r, params) {
                Some(r) => reference.push(r),
                None => ok = false,
            }
        }
        if let Some(n) = n
            && list.len() != n
        {
            ok = false;
            self.err(
                refs.span(),
                format!(
                    "`scenario.reference` has {} entr{}, expected {n}",
                    list.len(),
                    if list.len() == 1 { "y" } else { "ies" }
                ),
                format!("expected {n} references (one per joint)"),
            );
        }
        ok.then_some(reference)
    }

    fn reference(&mut self, r: &Spanned<RawReference>, params: &Params) -> Option<Reference> {
        const KINDS: &[(&str, &[&str], &[&str])] = &[
            ("constant", &["value"], &[]),
            ("sinusoid", &["amplitude", "omega"], &["phase", "offset"]),
            ("point_to_point", &["from", "to", "duration"], &["start"]),
        ];
        let raw = r.get_ref();
        let kind = raw.kind.get_ref().as_str();
        let Some(&(_, required, optional)) = KINDS.iter().find(|(k, ..)| *k == kind) else {
            let e = self.err(
                raw.kind.span(),
                format!("unknown reference kind `{kind}`"),
                "unknown kind",
            );
            e.help = diag::closest(kind, KINDS.iter().map(|k| k.0))
                .map(|c| format!("did you mean `{c}`?"));
            e.notes
                .push("expected one of `constant`, `sinusoid`, `point_to_point`".to_owned());
            return None;
        };
        let mut ok = true;
        let present = raw.present_fields();
        // Evaluated fields: (name, value, whether the file gave a plain number).
        let mut values: Vec<(&str, f64, bool)> = Vec::with_capacity(present.len());
        for (name, v) in &present {
            if !required.contains(name) && !optional.contains(name) {
                ok = false;
                let fields: Vec<String> = required
                    .iter()
                    .chain(optional)
                    .map(|f| format!("`{f}`"))
                    .collect();
                self.err(
                    v.span(),
                    format!("field `{name}` does not belong to a `{kind}` reference"),
                    format!("not used by `{kind}`"),
                )
                .notes
                .push(format!("a `{kind}` reference has {}", fields.join(", ")));
            } else {
                match self.const_value(v, &format!("reference field `{name}`"), name, params) {
                    Some((x, number)) => values.push((name, x, number)),
                    None => ok = false,
                }
            }
        }
        for name in required {
            if !present.iter().any(|(p, _)| p == name) {
                ok = false;
                let example = match *name {
                    "omega" => "omega = 1.0",
                    "amplitude" => "amplitude = 1.0",
                    "duration" => "duration = 2.0",
                    "from" => "from = 0.0",
                    "to" => "to = 1.0",
                    _ => "value = 0.0",
                };
                self.err(
                    r.span(),
                    format!("`{kind}` reference is missing `{name}`"),
                    format!("`{name}` is required"),
                )
                .with_help_mut(format!("add `{example}`"));
            }
        }
        let get = |f: &str| {
            values
                .iter()
                .find(|(name, ..)| *name == f)
                .map_or(0.0, |v| v.1)
        };
        if kind == "point_to_point"
            && let Some(d) = &raw.duration
            && let Some(&(_, x, number)) = values.iter().find(|(name, ..)| *name == "duration")
            && x <= 0.0
        {
            ok = false;
            self.err(
                d.span(),
                "point-to-point `duration` must be positive",
                found(x, number),
            )
            .with_help_mut("the time (s) the move takes".to_owned());
        }
        if !ok {
            return None;
        }
        let reference = match kind {
            "constant" => Reference::Constant {
                value: get("value"),
            },
            "sinusoid" => Reference::Sinusoid {
                amplitude: get("amplitude"),
                omega: get("omega"),
                phase: get("phase"),
                offset: get("offset"),
            },
            _ => Reference::PointToPoint {
                from: get("from"),
                to: get("to"),
                start: get("start"),
                duration: get("duration"),
            },
        };
        // The one validation of a reference (the controller and the
        // simulator run the same): what the checks above leave is a
        // derivative that would overflow.
        if let Err(e) = reference.validate() {
            let span = present
                .iter()
                .find(|(name, _)| *name == e.field())
                .map_or_else(|| r.span(), |(_, v)| v.span());
            self.err(
                span,
                format!("this reference cannot be tracked: {e}"),
                "the law needs q1d and its first four derivatives finite",
            );
            return None;
        }
        Some(reference)
    }
}

/// The label of a value check: `found 0` for a number as written,
/// `evaluates to 0` for an expression.
fn found(x: f64, number: bool) -> String {
    if number {
        format!("found {x}")
    } else {
        format!("evaluates to {x}")
    }
}
