//! The tests' one seeded generator: SplitMix64 (from `rand_xoshiro`, the
//! generator fjgen's own physical checks sample with), so that a test's
//! inputs are the same on every run and platform. Not every test that
//! includes it uses every method.

#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_xoshiro::SplitMix64;

/// A seeded stream of test inputs.
pub struct Rng(SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::seed_from_u64(seed))
    }

    /// Uniform in [0, 1): the top 53 bits of the next output as a fraction.
    pub fn unit(&mut self) -> f64 {
        self.0.random()
    }

    /// Uniform in [lo, hi): `lo + (hi − lo) · unit`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// `N` draws of [`Rng::uniform`].
    pub fn array<const N: usize>(&mut self, lo: f64, hi: f64) -> [f64; N] {
        std::array::from_fn(|_| self.uniform(lo, hi))
    }

    /// In `0..n` (`n > 0`): the next output modulo `n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.0.random::<u64>() % n as u64) as usize
    }
}
