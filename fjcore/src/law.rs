//! What the law reads and what it returns, over any per-joint storage `V`:
//! `[f64; N]` in the controller, `Vec<f64>` in the simulator, vectors of
//! graph nodes in the generator.

use crate::reference::ReferenceSample;

/// Names of the law's input vectors, in [`LawInputs::fields`] order; the
/// generator's symbols are `q1_0`, `x1_0`, …, `q1d_d4_{n−1}`.
pub const INPUT_NAMES: [&str; 9] = [
    "q1", "x1", "p1", "p2", "q1d", "q1d_dot", "q1d_ddot", "q1d_d3", "q1d_d4",
];

/// Names of the law's outputs, in [`ControlOutput::fields`] order.
pub const OUTPUT_NAMES: [&str; 4] = ["u", "p1_dot", "p2_dot", "v"];

/// The arguments of α1's explicit partials, in order (`dalpha1_dq1`,
/// `dalpha1_dq1d`, …), each one of [`INPUT_NAMES`].
pub const ALPHA1_PARTIAL_ARGS: [&str; 5] = ["q1", "q1d", "q1d_dot", "q1d_ddot", "p1"];

/// The arguments of α2's explicit partials, in order (`dalpha2_dq1`,
/// `dalpha2_dx1`, …).
pub const ALPHA2_PARTIAL_ARGS: [&str; 7] =
    ["q1", "x1", "q1d", "q1d_dot", "q1d_ddot", "q1d_d3", "p1"];

/// Everything the law reads at one instant: measurements, observer states
/// and the reference with four derivatives, one `V` (a per-joint vector)
/// each. The reference's five fields are those of a [`ReferenceSample`]
/// ([`LawInputs::new`], [`LawInputs::reference`]), kept flat so that the
/// generated law reads them as `x.q1d[i]`. `repr(C)`: laid out the same for any two `V` of one layout, which
/// lets a controller read `[f64; N]` inputs as those of an `f64` wrapper.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct LawInputs<V> {
    /// Measured link positions q1.
    pub q1: V,
    /// Measured actuator positions x1.
    pub x1: V,
    /// Link velocity observer state p1 (eq 10).
    pub p1: V,
    /// Actuator velocity observer state p2 (eq 23).
    pub p2: V,
    /// Reference q1d.
    pub q1d: V,
    /// q̇1d.
    pub q1d_dot: V,
    /// q̈1d.
    pub q1d_ddot: V,
    /// q1d⁽³⁾.
    pub q1d_d3: V,
    /// q1d⁽⁴⁾.
    pub q1d_d4: V,
}

impl<V> LawInputs<V> {
    /// The inputs from the measurements q1, x1, the observer states p1, p2
    /// and a reference sample.
    pub fn new(q1: V, x1: V, p1: V, p2: V, reference: ReferenceSample<V>) -> Self {
        let ReferenceSample {
            q1d,
            q1d_dot,
            q1d_ddot,
            q1d_d3,
            q1d_d4,
        } = reference;
        LawInputs {
            q1,
            x1,
            p1,
            p2,
            q1d,
            q1d_dot,
            q1d_ddot,
            q1d_d3,
            q1d_d4,
        }
    }

    /// The reference part (q1d and its four derivatives), by reference.
    pub fn reference(&self) -> ReferenceSample<&V> {
        ReferenceSample {
            q1d: &self.q1d,
            q1d_dot: &self.q1d_dot,
            q1d_ddot: &self.q1d_ddot,
            q1d_d3: &self.q1d_d3,
            q1d_d4: &self.q1d_d4,
        }
    }

    /// Replaces the reference part.
    pub fn set_reference(&mut self, reference: ReferenceSample<V>) {
        let [a, b, c, d, e] = reference.to_array();
        (
            self.q1d,
            self.q1d_dot,
            self.q1d_ddot,
            self.q1d_d3,
            self.q1d_d4,
        ) = (a, b, c, d, e);
    }

    /// `(name, vector)` for each input, in [`INPUT_NAMES`] order.
    pub fn fields(&self) -> [(&'static str, &V); 9] {
        [
            ("q1", &self.q1),
            ("x1", &self.x1),
            ("p1", &self.p1),
            ("p2", &self.p2),
            ("q1d", &self.q1d),
            ("q1d_dot", &self.q1d_dot),
            ("q1d_ddot", &self.q1d_ddot),
            ("q1d_d3", &self.q1d_d3),
            ("q1d_d4", &self.q1d_d4),
        ]
    }

    /// The input of that name ([`INPUT_NAMES`]).
    pub fn get(&self, name: &str) -> Option<&V> {
        self.fields()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }

    /// The input of that name, to change it.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut V> {
        Some(match name {
            "q1" => &mut self.q1,
            "x1" => &mut self.x1,
            "p1" => &mut self.p1,
            "p2" => &mut self.p2,
            "q1d" => &mut self.q1d,
            "q1d_dot" => &mut self.q1d_dot,
            "q1d_ddot" => &mut self.q1d_ddot,
            "q1d_d3" => &mut self.q1d_d3,
            "q1d_d4" => &mut self.q1d_d4,
            _ => return None,
        })
    }

    /// Each input by reference (e.g. `LawInputs<&[f64]>` of
    /// `LawInputs<Vec<f64>>`).
    pub fn as_ref<E: ?Sized>(&self) -> LawInputs<&E>
    where
        V: AsRef<E>,
    {
        LawInputs {
            q1: self.q1.as_ref(),
            x1: self.x1.as_ref(),
            p1: self.p1.as_ref(),
            p2: self.p2.as_ref(),
            q1d: self.q1d.as_ref(),
            q1d_dot: self.q1d_dot.as_ref(),
            q1d_ddot: self.q1d_ddot.as_ref(),
            q1d_d3: self.q1d_d3.as_ref(),
            q1d_d4: self.q1d_d4.as_ref(),
        }
    }

    /// Each input mapped through `f` (e.g. to another scalar type).
    pub fn map<W>(self, mut f: impl FnMut(V) -> W) -> LawInputs<W> {
        LawInputs {
            q1: f(self.q1),
            x1: f(self.x1),
            p1: f(self.p1),
            p2: f(self.p2),
            q1d: f(self.q1d),
            q1d_dot: f(self.q1d_dot),
            q1d_ddot: f(self.q1d_ddot),
            q1d_d3: f(self.q1d_d3),
            q1d_d4: f(self.q1d_d4),
        }
    }
}

/// The law's outputs: the torque u (eq 28), the observer state derivatives
/// ṗ1 (eq 11), ṗ2 (eq 24), and v (after eq 29), which u cancels inside ṗ2;
/// v is computed on the way to u and returned so that a controller can
/// leave it out of ṗ2 on a torque-limited joint without evaluating the law
/// again. `repr(C)`, as [`LawInputs`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct ControlOutput<V> {
    /// Actuator torques u.
    pub u: V,
    /// ṗ1.
    pub p1_dot: V,
    /// ṗ2.
    pub p2_dot: V,
    /// v.
    pub v: V,
}

impl<V> ControlOutput<V> {
    /// From the outputs in [`OUTPUT_NAMES`] order.
    pub fn from_array([u, p1_dot, p2_dot, v]: [V; 4]) -> Self {
        ControlOutput {
            u,
            p1_dot,
            p2_dot,
            v,
        }
    }

    /// The outputs in [`OUTPUT_NAMES`] order.
    pub fn to_array(self) -> [V; 4] {
        [self.u, self.p1_dot, self.p2_dot, self.v]
    }

    /// `(name, vector)` for each output, in [`OUTPUT_NAMES`] order.
    pub fn fields(&self) -> [(&'static str, &V); 4] {
        [
            ("u", &self.u),
            ("p1_dot", &self.p1_dot),
            ("p2_dot", &self.p2_dot),
            ("v", &self.v),
        ]
    }

    /// Each output by mutable reference, to be written in place.
    pub fn as_mut<E: ?Sized>(&mut self) -> ControlOutput<&mut E>
    where
        V: AsMut<E>,
    {
        ControlOutput {
            u: self.u.as_mut(),
            p1_dot: self.p1_dot.as_mut(),
            p2_dot: self.p2_dot.as_mut(),
            v: self.v.as_mut(),
        }
    }

    /// Each output mapped through `f`.
    pub fn map<W>(self, mut f: impl FnMut(V) -> W) -> ControlOutput<W> {
        ControlOutput {
            u: f(self.u),
            p1_dot: f(self.p1_dot),
            p2_dot: f(self.p2_dot),
            v: f(self.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_fields_agree() {
        let mut x = LawInputs::<u8>::default();
        for (k, name) in INPUT_NAMES.iter().enumerate() {
            *x.get_mut(name).unwrap() = k as u8;
        }
        for (k, (name, v)) in x.fields().into_iter().enumerate() {
            assert_eq!((name, *v), (INPUT_NAMES[k], k as u8));
        }
        for arg in ALPHA1_PARTIAL_ARGS.iter().chain(&ALPHA2_PARTIAL_ARGS) {
            assert!(INPUT_NAMES.contains(arg), "{arg}");
        }
        let o = ControlOutput {
            u: 1,
            p1_dot: 2,
            p2_dot: 3,
            v: 4,
        };
        let names: [&str; 4] = o.fields().map(|(n, _)| n);
        assert_eq!(names, OUTPUT_NAMES);
        assert_eq!(ControlOutput::from_array(o.to_array()), o);
        assert_eq!(o.to_array(), [1, 2, 3, 4]);
        assert_eq!(x.map(u16::from).q1d_d4, 8);
        let r: [&str; 5] = x.reference().fields().map(|(n, _)| n);
        assert_eq!(r, crate::REFERENCE_NAMES);
        assert_eq!(INPUT_NAMES[4..], crate::REFERENCE_NAMES);
        assert_eq!(*x.reference().q1d_dot, 5);
        let mut y = LawInputs::new(0, 1, 2, 3, ReferenceSample::from_array([4, 5, 6, 7, 8]));
        assert_eq!(y, x);
        y.set_reference(ReferenceSample::from_array([9; 5]));
        assert_eq!((y.q1d, y.q1d_d4, y.p2), (9, 9, 3));
    }
}
