//! The tests' pseudo-random numbers: xorshift64 (G. Marsaglia, "Xorshift
//! RNGs", Journal of Statistical Software 8(14), 2003; shifts 13, 7, 17).
//!
//! Test data only: every randomized test and bench draws its systems,
//! states and wrenches from here, so a seed names the same data on every
//! machine and a failure replays from it. The simulator's noise generator
//! (`quad_sim::rng`, xoshiro256++) is a different thing with a runtime
//! contract of its own (a run's seed fixes its noise across versions), so
//! it stays in the simulator; tests never use it for their data, and the
//! simulator never depends on this crate.
//!
//! Deliberately free of quad-control types, so that the unit tests inside
//! quad-control's `src/` can use it through the dev-dependency (a type of
//! quad-control re-exported here would be a second, incompatible copy).

use nalgebra::SMatrix;

/// xorshift64: 64 bits of state, period `2^64 - 1`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng(u64);

impl Rng {
    /// A generator whose stream is fixed by `seed`.
    ///
    /// # Panics
    /// For `seed == 0`, the one state xorshift never leaves.
    pub const fn new(seed: u64) -> Self {
        assert!(seed != 0, "xorshift64 needs a nonzero seed");
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// Uniform in `[0, 1)`, from the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `[-1, 1)`.
    pub fn signed(&mut self) -> f64 {
        self.unit() * 2.0 - 1.0
    }

    /// Standard normal, by the Box-Muller transform (G. E. P. Box and M. E.
    /// Muller, "A note on the generation of random normal deviates", Ann.
    /// Math. Statist. 29(2), 1958) of two uniforms; the second deviate of
    /// the pair is discarded to keep the state one `u64`.
    pub fn normal(&mut self) -> f64 {
        // 1 - unit() is in (0, 1], so the logarithm is finite.
        let r = (-2.0 * (1.0 - self.unit()).ln()).sqrt();
        r * (core::f64::consts::TAU * self.unit()).cos()
    }

    /// A matrix of [`Rng::signed`] entries, drawn column by column.
    pub fn matrix<const R: usize, const C: usize>(&mut self) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| self.signed())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs for seed 1, worked by hand from the three
    /// shift-xor steps: `x = 1 ^ (1 << 13) = 0x2001`, `x ^= x >> 7`
    /// (`0x40` set), `x ^= x << 17`.
    #[test]
    fn first_output_is_marsaglias_recurrence() {
        let mut r = Rng::new(1);
        let x: u64 = 0x2001 ^ 0x40;
        assert_eq!(r.next_u64(), x ^ (x << 17));
    }

    /// Mean, variance and the 1.96-sigma tail of 200 000 deviates against
    /// N(0, 1): 0 +- 0.01, 1 +- 0.015, 5 % +- 0.3 %.
    #[test]
    fn normal_has_the_moments_of_a_standard_normal() {
        let mut r = Rng::new(0x5eed);
        let n = 200_000;
        let (mut sum, mut sq, mut tail) = (0.0, 0.0, 0);
        for _ in 0..n {
            let x = r.normal();
            sum += x;
            sq += x * x;
            tail += usize::from(x.abs() > 1.959964);
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        let frac = tail as f64 / n as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.015,
            "{mean} {var}"
        );
        assert!((frac - 0.05).abs() < 0.003, "{frac}");
    }

    #[test]
    fn draws_stay_in_their_ranges() {
        let mut r = Rng::new(0x5eed);
        for _ in 0..10_000 {
            assert!((0.0..1.0).contains(&r.unit()));
            assert!((-1.0..1.0).contains(&r.signed()));
            assert!((2.0..5.0).contains(&r.range(2.0, 5.0)));
        }
    }
}
