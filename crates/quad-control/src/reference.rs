//! Reference samples: one instant of the desired motion.
//!
//! A [`Reference`] carries the flat outputs of a quadrotor (centre-of-mass
//! position and yaw, Mellinger and Kumar 2011) together with their time
//! derivatives up to snap for position and up to acceleration for yaw, all in
//! the world frame (z up), SI units, yaw in radians. Trajectories in
//! [`crate::trajectory`] produce them; controllers consume them. A derivative
//! that a source does not know is zero, which is also the right value for a
//! hover.
//!
//! Yaw errors must be taken modulo a full turn; [`wrap_angle`] maps an angle to
//! the half-open interval (-pi, pi] so that a controller never turns the long
//! way round.
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::reference::{wrap_angle, Reference};
//!
//! let r = Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.5_f64)
//!     .with_velocity(Vector3::new(1.0, 0.0, 0.0))
//!     .with_yaw_rate(0.1);
//! assert_eq!(r.position.z, 1.0);
//! assert_eq!(r.acceleration, Vector3::zeros());
//! assert!(r.is_finite());
//!
//! // A yaw error of 350 degrees is really -10 degrees.
//! let e = wrap_angle(350.0_f64.to_radians());
//! assert!((e - (-10.0_f64).to_radians()).abs() < 1e-12);
//! ```

use nalgebra::{RealField, SVector, Vector3};
use quad_model::scalar::all_finite;

/// One sample of the desired motion of the centre of mass and of the heading.
///
/// Position derivatives are world-frame time derivatives (velocity m/s,
/// acceleration m/s^2, jerk m/s^3, snap m/s^4). Jerk and snap are what a
/// differential-flatness controller needs for feed-forward body rates and
/// angular accelerations; sources that cannot provide them leave them zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference<T> {
    /// Desired position of the centre of mass, m.
    pub position: Vector3<T>,
    /// Desired velocity, m/s.
    pub velocity: Vector3<T>,
    /// Desired acceleration, m/s^2.
    pub acceleration: Vector3<T>,
    /// Desired jerk, m/s^3.
    pub jerk: Vector3<T>,
    /// Desired snap, m/s^4.
    pub snap: Vector3<T>,
    /// Desired yaw (heading) psi, rad. Not necessarily wrapped: trajectories
    /// that turn continuously keep yaw continuous so that its derivatives
    /// agree with it; wrap the error, not the reference.
    pub yaw: T,
    /// Desired yaw rate d(psi)/dt, rad/s.
    pub yaw_rate: T,
    /// Desired yaw acceleration d^2(psi)/dt^2, rad/s^2.
    pub yaw_acceleration: T,
}

impl<T: RealField + Copy> Reference<T> {
    /// A sample with the given position, velocity, acceleration and yaw;
    /// jerk, snap, yaw rate and yaw acceleration are zero. Use the `with_*`
    /// builders to set the rest.
    pub fn new(
        position: Vector3<T>,
        velocity: Vector3<T>,
        acceleration: Vector3<T>,
        yaw: T,
    ) -> Self {
        Self {
            position,
            velocity,
            acceleration,
            jerk: Vector3::zeros(),
            snap: Vector3::zeros(),
            yaw,
            yaw_rate: T::zero(),
            yaw_acceleration: T::zero(),
        }
    }

    /// Hover (every derivative zero) at `position` with heading `yaw`.
    pub fn hover_at(position: Vector3<T>, yaw: T) -> Self {
        Self::new(position, Vector3::zeros(), Vector3::zeros(), yaw)
    }

    /// This sample with its velocity replaced.
    #[must_use]
    pub fn with_velocity(mut self, velocity: Vector3<T>) -> Self {
        self.velocity = velocity;
        self
    }

    /// This sample with its acceleration replaced.
    #[must_use]
    pub fn with_acceleration(mut self, acceleration: Vector3<T>) -> Self {
        self.acceleration = acceleration;
        self
    }

    /// This sample with its jerk replaced.
    #[must_use]
    pub fn with_jerk(mut self, jerk: Vector3<T>) -> Self {
        self.jerk = jerk;
        self
    }

    /// This sample with its snap replaced.
    #[must_use]
    pub fn with_snap(mut self, snap: Vector3<T>) -> Self {
        self.snap = snap;
        self
    }

    /// This sample with its yaw rate replaced.
    #[must_use]
    pub fn with_yaw_rate(mut self, yaw_rate: T) -> Self {
        self.yaw_rate = yaw_rate;
        self
    }

    /// This sample with its yaw acceleration replaced.
    #[must_use]
    pub fn with_yaw_acceleration(mut self, yaw_acceleration: T) -> Self {
        self.yaw_acceleration = yaw_acceleration;
        self
    }

    /// Whether every number in the sample is finite. Controllers should refuse
    /// a sample for which this is false.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.position)
            && all_finite(&self.velocity)
            && all_finite(&self.acceleration)
            && all_finite(&self.jerk)
            && all_finite(&self.snap)
            && self.yaw.is_finite()
            && self.yaw_rate.is_finite()
            && self.yaw_acceleration.is_finite()
    }

    /// The reference as a rigid-body state in the workspace order
    /// `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`.
    ///
    /// Roll, pitch and the body rates p, q are not outputs of a trajectory
    /// (they follow from the acceleration through the airframe's dynamics), so
    /// they are zero here, and r is set to the yaw rate, which it equals at
    /// level attitude. A caller with a full nominal state (for instance from a
    /// flatness map) should use that instead.
    pub fn state_vector(&self) -> SVector<T, 12> {
        let mut y = SVector::<T, 12>::zeros();
        y.fixed_rows_mut::<3>(0).copy_from(&self.position);
        y.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        y[8] = self.yaw;
        y[11] = self.yaw_rate;
        y
    }
}

impl<T: RealField + Copy> Default for Reference<T> {
    /// Hover at the origin with zero yaw.
    fn default() -> Self {
        Self::hover_at(Vector3::zeros(), T::zero())
    }
}

/// Wraps an angle (rad) to the half-open interval (-pi, pi].
///
/// Exactly `-pi` maps to `pi`, so every heading has one representative. The
/// remainder is exact, so the result is the input minus a whole number of
/// (floating-point) turns and stays in range for any finite input. A non-finite input gives NaN: there is no angle to
/// return, and NaN makes the caller's own finiteness check fire instead of
/// hiding the fault behind a plausible heading.
pub fn wrap_angle<T: RealField + Copy>(a: T) -> T {
    if !a.is_finite() {
        return T::zero() / T::zero();
    }
    let pi = T::pi();
    let two_pi = T::two_pi();
    if a > -pi && a <= pi {
        return a;
    }
    // `%` is the exact IEEE remainder-toward-zero (fmod) for f32 and f64, so
    // no precision is lost and nothing overflows even for huge inputs.
    let mut r = a % two_pi;
    if r <= -pi {
        r += two_pi;
    }
    if r > pi {
        r -= two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn default_is_hover_at_origin() {
        let r = Reference::<f64>::default();
        assert_eq!(r, Reference::hover_at(Vector3::zeros(), 0.0));
        assert!(r.is_finite());
    }

    #[test]
    fn builders_set_fields() {
        let r = Reference::new(
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(0.1, 0.2, 0.3),
            Vector3::new(0.0, 0.0, 1.0),
            0.3_f32,
        )
        .with_jerk(Vector3::new(1.0, 0.0, 0.0))
        .with_snap(Vector3::new(0.0, 1.0, 0.0))
        .with_yaw_rate(0.5)
        .with_yaw_acceleration(0.25);
        assert_eq!(r.jerk.x, 1.0);
        assert_eq!(r.snap.y, 1.0);
        assert_eq!(r.yaw_rate, 0.5);
        assert_eq!(r.yaw_acceleration, 0.25);
        let y = r.state_vector();
        assert_eq!(y[2], 3.0);
        assert_eq!(y[5], 0.3);
        assert_eq!(y[8], 0.3);
        assert_eq!(y[11], 0.5);
        assert_eq!(y[6], 0.0);
    }

    #[test]
    fn non_finite_detected() {
        let mut r = Reference::<f64>::default();
        r.snap.z = f64::NAN;
        assert!(!r.is_finite());
        let r = Reference::<f64>::default().with_yaw_rate(f64::INFINITY);
        assert!(!r.is_finite());
    }

    #[test]
    fn wrap_angle_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_angle(-2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-12);
        for k in -2000..2000 {
            let a = k as f64 * 0.37;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let turns = (a - w) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-9);
            let w32 = wrap_angle(a as f32);
            assert!(w32 > -core::f32::consts::PI && w32 <= core::f32::consts::PI);
        }
        for a in [1e30_f64, -1e30, f64::MAX, f64::MIN] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
        }
        assert!(wrap_angle(f64::NAN).is_nan());
        assert!(wrap_angle(f64::INFINITY).is_nan());
        assert!(wrap_angle(f32::NEG_INFINITY).is_nan());
    }
}
