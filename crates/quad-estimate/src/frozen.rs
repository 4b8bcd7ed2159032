//! Frozen-sensor detection: a measurement equal in every component to its
//! source's previous one.
//!
//! A live sensor's noise never repeats a reading exactly (a 32-bit or
//! 64-bit float drawn from a noisy source repeats with probability of
//! order `2^-23` per component), while a stuck one (a frozen barometer, a
//! mocap system re-sending its last pose) repeats it forever. The gate
//! cannot see it: fused as if fresh, the stuck value drags the estimate
//! with it and the innovations stay small (the estimate follows them).
//! [`FrozenDetector::check`] is the test, one verdict per measurement; a
//! caller does not fuse a [`Freshness::Frozen`] one.
//!
//! The detector is separate from [`crate::Eskf`] because a replayed or
//! synthetic stream (the tests, a hover on a fixed pose) may legitimately
//! repeat a value; it holds the last measurement of each source and a
//! count, no history.

use crate::measurement::{Measurement, Source};
use quad_model::Real;

/// The verdict on one measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freshness {
    /// Different from its source's previous measurement (or the first).
    Fresh,
    /// Equal in every component to its source's previous measurement.
    Frozen {
        /// The source.
        source: Source,
        /// Consecutive repeats so far, this one included (1 for the
        /// first repetition).
        repeats: u32,
    },
}

impl Freshness {
    /// `true` for [`Freshness::Frozen`].
    pub fn is_frozen(&self) -> bool {
        matches!(self, Freshness::Frozen { .. })
    }
}

/// The last measurement and the consecutive repeats of each [`Source`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrozenDetector<T: Real> {
    last: [Option<Measurement<T>>; 4],
    repeats: [u32; 4],
}

impl<T: Real> Default for FrozenDetector<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> FrozenDetector<T> {
    /// A detector that has seen nothing.
    pub fn new() -> Self {
        Self {
            last: [None; 4],
            repeats: [0; 4],
        }
    }

    /// The verdict on `m` (compared with its source's previous
    /// measurement with `==`, so a NaN never counts as a repeat: the
    /// filter refuses it anyway), and `m` becomes that source's previous
    /// one.
    pub fn check(&mut self, m: &Measurement<T>) -> Freshness {
        let source = m.source();
        let k = source as usize;
        let repeated = self.last[k] == Some(*m);
        self.last[k] = Some(*m);
        if repeated {
            self.repeats[k] = self.repeats[k].saturating_add(1);
            Freshness::Frozen {
                source,
                repeats: self.repeats[k],
            }
        } else {
            self.repeats[k] = 0;
            Freshness::Fresh
        }
    }

    /// Consecutive repeats of `source`'s last measurement (0 when it was
    /// fresh).
    pub fn repeats(&self, source: Source) -> u32 {
        self.repeats[source as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    /// GIVEN a barometer that sticks after two live readings, WHEN its
    /// readings are checked, THEN the live ones are fresh and every stuck
    /// one is frozen with its repeat count, until it moves again.
    #[test]
    fn a_stuck_reading_is_frozen_until_it_moves() {
        let mut d = FrozenDetector::<f64>::new();
        assert_eq!(d.check(&Measurement::Baro(1.0)), Freshness::Fresh);
        assert_eq!(d.check(&Measurement::Baro(1.01)), Freshness::Fresh);
        for repeats in 1..=3 {
            assert_eq!(
                d.check(&Measurement::Baro(1.01)),
                Freshness::Frozen {
                    source: Source::Baro,
                    repeats
                }
            );
        }
        assert_eq!(d.repeats(Source::Baro), 3);
        assert_eq!(d.check(&Measurement::Baro(1.02)), Freshness::Fresh);
        assert_eq!(d.repeats(Source::Baro), 0);
    }

    /// GIVEN interleaved sources, THEN each is compared with its own
    /// previous measurement only: a pose between two equal baro readings
    /// does not hide the repeat, and equal values from two sources are not
    /// a repeat; the smallest change of one component is fresh.
    #[test]
    fn sources_are_tracked_apart() {
        let mut d = FrozenDetector::<f32>::new();
        let p = Vector3::new(0.5, -0.25, 1.0);
        let pose = Measurement::Pose {
            position: p,
            attitude: UnitQuaternion::identity(),
        };
        assert!(!d.check(&Measurement::Baro(1.0)).is_frozen());
        assert!(!d.check(&pose).is_frozen());
        assert!(d.check(&Measurement::Baro(1.0)).is_frozen());
        assert!(!d.check(&Measurement::GpsPosition(p)).is_frozen());
        assert!(!d.check(&Measurement::GpsVelocity(p)).is_frozen());
        let nudged = Measurement::Pose {
            position: Vector3::new(0.5, -0.25, f32::from_bits(1.0f32.to_bits() + 1)),
            attitude: UnitQuaternion::identity(),
        };
        assert!(!d.check(&nudged).is_frozen());
        assert_eq!(
            d.check(&nudged),
            Freshness::Frozen {
                source: Source::Mocap,
                repeats: 1
            }
        );
        assert!(!d.check(&Measurement::Baro(f32::NAN)).is_frozen());
        assert!(!d.check(&Measurement::Baro(f32::NAN)).is_frozen());
    }
}
