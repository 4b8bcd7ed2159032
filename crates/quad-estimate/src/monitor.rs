//! The figures a supervisor judges the filter by (quad-control's
//! `EstimatorHealth`), computed in one place for every caller: quad-sim's
//! estimated closed loop and the C ABI.
//!
//! - The recent normalized innovation squared of the position source per
//!   degree of freedom, [`NisAverage`]: `E[NIS] = m` for a consistent
//!   filter and a measurement of dimension `m` (Bar-Shalom, Li,
//!   Kirubarajan, "Estimation with Applications to Tracking and
//!   Navigation", 2001, sec. 5.4), so the average is near 1.
//! - The largest position and attitude standard deviations of the
//!   covariance, and the most consecutive rejections of any source
//!   ([`Eskf::health_figures`]).
//!
//! A NaN in the covariance stays NaN in the figures, so that a supervisor
//! that refuses non-finite health sees it (`f64::max` would drop it).

use crate::eskf::Eskf;
use crate::measurement::{Measurement, Source};
use crate::nominal::{index, Covariance};
use quad_model::scalar::c;
use quad_model::Real;

/// `x` is NaN (the only value not ordered against itself).
fn is_nan<T: Real>(x: T) -> bool {
    x.partial_cmp(&x).is_none()
}

/// The standard deviation of error-state component `k`: the square root
/// of the covariance's diagonal entry, a negative rounding residue read as
/// 0, NaN kept.
pub fn deviation<T: Real>(p: &Covariance<T>, k: usize) -> T {
    let v = p[(k, k)];
    if is_nan(v) {
        v
    } else {
        v.max(T::zero()).sqrt()
    }
}

/// The standard deviations of the three components from `k`.
pub fn deviations3<T: Real>(p: &Covariance<T>, k: usize) -> [T; 3] {
    core::array::from_fn(|i| deviation(p, k + i))
}

/// The largest of `v`, NaN when any entry is NaN.
fn largest<T: Real>(v: [T; 3]) -> T {
    let mut m = v[0];
    for &x in &v[1..] {
        if !is_nan(m) && (is_nan(x) || x > m) {
            m = x;
        }
    }
    m
}

/// The NIS of measurement `m` per degree of freedom when `m` comes from a
/// position source (mocap pose, GPS position), the innovations the health
/// figures average; `None` for the others (GPS velocity, barometer).
pub fn position_nis_per_dof<T: Real>(m: &Measurement<T>, nis: T) -> Option<T> {
    matches!(m.source(), Source::Mocap | Source::GpsPosition).then(|| nis / c::<T>(m.dim() as f64))
}

/// Exponential average of the position source's NIS per degree of
/// freedom ([`position_nis_per_dof`]) with weight [`NisAverage::WEIGHT`]
/// (about the last ten measurements), starting at 1, a consistent
/// filter's mean. For a consistent filter NIS/m has variance 2/m; the
/// average's variance is smaller by `w / (2 - w)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NisAverage<T> {
    value: T,
}

impl<T: Real> Default for NisAverage<T> {
    fn default() -> Self {
        Self { value: T::one() }
    }
}

impl<T: Real> NisAverage<T> {
    /// The weight of the newest measurement.
    pub const WEIGHT: f64 = 0.1;

    /// Adds one NIS per degree of freedom.
    pub fn add(&mut self, per_dof: T) {
        self.value += c::<T>(Self::WEIGHT) * (per_dof - self.value);
    }

    /// The average now.
    pub fn value(&self) -> T {
        self.value
    }
}

/// The health figures of a filter (the fields of quad-control's
/// `EstimatorHealth`, which does not know this crate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthFigures<T> {
    /// Recent NIS per degree of freedom of the position source.
    pub nis_per_dof: T,
    /// Largest position standard deviation, m.
    pub position_sigma: T,
    /// Largest attitude standard deviation, rad.
    pub attitude_sigma: T,
    /// Consecutive rejections of the most-rejected source.
    pub consecutive_rejections: u32,
}

impl<T: Real> Eskf<T> {
    /// The filter's health figures, with `nis` the caller's average of
    /// the innovations it has seen.
    pub fn health_figures(&self, nis: &NisAverage<T>) -> HealthFigures<T> {
        let p = self.covariance();
        HealthFigures {
            nis_per_dof: nis.value(),
            position_sigma: largest(deviations3(p, index::POSITION)),
            attitude_sigma: largest(deviations3(p, index::ATTITUDE)),
            consecutive_rejections: Source::ALL
                .iter()
                .map(|&s| self.rejections(s))
                .max()
                .unwrap_or(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn nan_variance_stays_nan_and_a_negative_residue_reads_zero() {
        let mut p = Covariance::<f64>::identity() * 4.0;
        assert_eq!(deviations3(&p, index::POSITION), [2.0; 3]);
        p[(index::POSITION + 1, index::POSITION + 1)] = f64::NAN;
        p[(index::ATTITUDE, index::ATTITUDE)] = -1e-18;
        assert!(deviation(&p, index::POSITION + 1).is_nan());
        assert!(largest(deviations3(&p, index::POSITION)).is_nan());
        assert_eq!(deviation(&p, index::ATTITUDE), 0.0);
        assert_eq!(largest(deviations3(&p, index::ATTITUDE)), 2.0);
    }

    #[test]
    fn position_sources_count_per_dof_and_the_average_moves_by_its_weight() {
        let pose = Measurement::Pose {
            position: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
        };
        let baro = Measurement::Baro(1.0);
        assert_eq!(position_nis_per_dof(&baro, 100.0), None);
        let gps_velocity = Measurement::GpsVelocity(Vector3::zeros());
        assert_eq!(position_nis_per_dof(&gps_velocity, 100.0), None);
        assert_eq!(
            position_nis_per_dof(&Measurement::GpsPosition(Vector3::zeros()), 6.0),
            Some(2.0)
        );
        let mut a = NisAverage::<f64>::default();
        assert_eq!(a.value(), 1.0);
        // A 6-dof pose with NIS 18: 3 per dof, 0.1 of the way from 1.
        a.add(position_nis_per_dof(&pose, 18.0).unwrap());
        assert!((a.value() - 1.2).abs() < 1e-15, "{}", a.value());
    }
}
