//! The paper's design constants (section 3).

/// Names of the gains, in [`Gains::to_array`] order.
pub const GAIN_NAMES: [&str; 6] = ["lambda1", "kd", "l1", "k1", "k2", "l2"];

/// The paper's design constants. Run-time values of the generated
/// controllers: changing a gain never needs regeneration. `Gains<T>` holds
/// anything per gain (a value, a graph node, where the model file wrote it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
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

impl Gains<f64> {
    /// True when every gain is finite and positive (what the law's proof
    /// and the controller's checks need).
    pub fn is_valid(&self) -> bool {
        self.to_array().iter().all(|g| g.is_finite() && *g > 0.0)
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
        assert!(g.is_valid());
        assert!(!Gains { l2: 0.0, ..g }.is_valid());
        assert!(!Gains { k1: f64::NAN, ..g }.is_valid());
        assert_eq!(g.map(|x| x * 2.0).k2, 10.0);
    }
}
