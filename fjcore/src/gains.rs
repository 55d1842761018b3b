//! The paper's design constants (section 3), one value per joint.
//!
//! The paper writes every gain as a scalar; the law and its stability
//! argument hold unchanged with positive diagonal matrices
//! Λ1 = diag(λ1ᵢ), Kd, L1, K1, K2, L2 (docs/control-law.md, "Per-joint
//! gains"), which is what lets a heavy shoulder and a light wrist have
//! gains of their own. A [`Gains<V>`] holds one `V` per gain: `[f64; N]`
//! in the controller, `Vec<f64>` in the simulator, per-joint graph symbols
//! in the generator; `Gains<f64>` is one value for every joint
//! ([`Gains::per_joint`]).

/// Names of the gains, in [`Gains::to_array`] order.
pub const GAIN_NAMES: [&str; 6] = ["lambda1", "kd", "l1", "k1", "k2", "l2"];

/// The paper's design constants. Run-time values of the generated
/// controllers: changing a gain never needs regeneration. `Gains<T>` holds
/// anything per gain: per-joint values (`[f64; N]`, `Vec<f64>`), one value
/// for every joint (`f64`), graph symbols, where the model file wrote it.
/// `repr(C)`: laid out the same for any two `T` of one layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(C)]
pub struct Gains<T = f64> {
    /// λ1 > 0, the filtered-error slope (`r1 = ė1 + λ1 e1`).
    pub lambda1: T,
    /// kd > 0, the link damping gain of α1 (eq 9).
    pub kd: T,
    /// l1 > 0, the link velocity observer gain (eqs 10–11).
    pub l1: T,
    /// k1 > 0, the z1 gain of α2 (eq 21).
    pub k1: T,
    /// k2 > 0, the z2 gain of u (eq 28).
    pub k2: T,
    /// l2 > 0, the actuator velocity observer gain (eqs 23–24).
    pub l2: T,
}

impl<T> Gains<T> {
    /// From the values in [`GAIN_NAMES`] order.
    pub fn from_array([lambda1, kd, l1, k1, k2, l2]: [T; 6]) -> Self {
        Gains {
            lambda1,
            kd,
            l1,
            k1,
            k2,
            l2,
        }
    }

    /// The values in [`GAIN_NAMES`] order.
    pub fn to_array(self) -> [T; 6] {
        [self.lambda1, self.kd, self.l1, self.k1, self.k2, self.l2]
    }

    /// Each gain mapped through `f`.
    pub fn map<U>(self, f: impl FnMut(T) -> U) -> Gains<U> {
        Gains::from_array(self.to_array().map(f))
    }

    /// The gain of that name ([`GAIN_NAMES`]).
    pub fn get(&self, name: &str) -> Option<&T> {
        Some(match name {
            "lambda1" => &self.lambda1,
            "kd" => &self.kd,
            "l1" => &self.l1,
            "k1" => &self.k1,
            "k2" => &self.k2,
            "l2" => &self.l2,
            _ => return None,
        })
    }

    /// The gain of that name, to change it.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut T> {
        Some(match name {
            "lambda1" => &mut self.lambda1,
            "kd" => &mut self.kd,
            "l1" => &mut self.l1,
            "k1" => &mut self.k1,
            "k2" => &mut self.k2,
            "l2" => &mut self.l2,
            _ => return None,
        })
    }
}

impl<T: Copy> Gains<T> {
    /// The same gains on each of `N` joints (what a scalar in a model file
    /// or on `--gain` means).
    pub fn per_joint<const N: usize>(self) -> Gains<[T; N]> {
        self.map(|v| [v; N])
    }
}

impl<V> Gains<V> {
    /// Each gain by reference.
    pub fn as_ref<E: ?Sized>(&self) -> Gains<&E>
    where
        V: AsRef<E>,
    {
        Gains {
            lambda1: self.lambda1.as_ref(),
            kd: self.kd.as_ref(),
            l1: self.l1.as_ref(),
            k1: self.k1.as_ref(),
            k2: self.k2.as_ref(),
            l2: self.l2.as_ref(),
        }
    }

    /// The scalar gains of joint `i` (`None` past the last joint).
    pub fn joint<T: Copy>(&self, i: usize) -> Option<Gains<T>>
    where
        V: AsRef<[T]>,
    {
        Some(Gains {
            lambda1: *self.lambda1.as_ref().get(i)?,
            kd: *self.kd.as_ref().get(i)?,
            l1: *self.l1.as_ref().get(i)?,
            k1: *self.k1.as_ref().get(i)?,
            k2: *self.k2.as_ref().get(i)?,
            l2: *self.l2.as_ref().get(i)?,
        })
    }
}

impl<V: AsRef<[f64]>> Gains<V> {
    /// True when every gain of every joint is finite and positive (what the
    /// law's proof and the controller's checks need) and every gain has
    /// `n` values.
    pub fn is_valid(&self, n: usize) -> bool {
        let g = self.as_ref::<[f64]>();
        g.to_array()
            .iter()
            .all(|v| v.len() == n && v.iter().all(|x| x.is_finite() && *x > 0.0))
    }

    /// The gains when each is the same on every joint (`None` otherwise,
    /// or for an arm without joints).
    pub fn uniform(&self) -> Option<Gains<f64>> {
        let g = self.as_ref::<[f64]>();
        let one = |v: &[f64]| -> Option<f64> {
            let first = *v.first()?;
            v.iter()
                .all(|x| x.to_bits() == first.to_bits())
                .then_some(first)
        };
        Some(Gains {
            lambda1: one(g.lambda1)?,
            kd: one(g.kd)?,
            l1: one(g.l1)?,
            k1: one(g.k1)?,
            k2: one(g.k2)?,
            l2: one(g.l2)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_fields_agree() {
        let g = Gains::from_array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        for (i, name) in GAIN_NAMES.iter().enumerate() {
            assert_eq!(g.get(name), Some(&(i as f64 + 1.0)));
        }
        assert_eq!(g.get("k3"), None);
        let mut h = g;
        *h.get_mut("kd").unwrap() = 9.0;
        assert_eq!(h.kd, 9.0);
        assert_eq!(g.map(|x| x * 2.0).k2, 10.0);
    }

    #[test]
    fn per_joint_gains() {
        let g = Gains::from_array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).per_joint::<3>();
        assert_eq!(g.kd, [2.0; 3]);
        assert!(g.is_valid(3));
        assert!(!g.is_valid(2));
        assert_eq!(
            g.uniform(),
            Some(Gains::from_array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
        );
        assert_eq!(g.joint(2), g.uniform());
        assert_eq!(g.joint::<f64>(3), None);
        let mut h = g;
        h.kd[2] = 0.5;
        assert_eq!(h.uniform(), None);
        assert_eq!(h.joint(2).map(|j| j.kd), Some(0.5));
        assert!(h.is_valid(3));
        h.l2[0] = 0.0;
        assert!(!h.is_valid(3));
        h.l2[0] = f64::NAN;
        assert!(!h.is_valid(3));
        let empty = Gains::from_array([[0.0f64; 0]; 6]);
        assert_eq!(empty.uniform(), None);
        assert!(empty.is_valid(0));
    }
}
