//! Tilt-prioritized quaternion attitude control: Brescianini, Hehn and
//! D'Andrea, "Nonlinear quadrocopter attitude control", Technical Report,
//! ETH Zurich, 2013 (doi:10.3929/ethz-a-009970340), the law of PX4's
//! multicopter `AttitudeControl`.
//!
//! A quadrotor turns its thrust axis with roll and pitch, which are fast,
//! and its heading with yaw, which is slow (rotor drag torque). The error is
//! therefore split into a tilt, which is corrected in full, and a rotation
//! about the thrust axis, which is corrected only in part (the yaw weight
//! `w`), so that a large yaw error never delays the tilt that keeps the
//! vehicle in the air. With unit quaternions `q` (current) and `q_d`
//! (desired), body to world, and `z(q) = q e3 q^-1` the thrust axis:
//!
//! ```text
//! q_tilt = the shortest rotation taking z(q) to z(q_d)      (world frame)
//! q_red  = q_tilt q                       desired tilt, current heading
//! q_yaw  = q_red^-1 q_d = (cos(a/2), 0, 0, sin(a/2))   (w >= 0), about body z
//! q_mix  = q_red (cos(w a/2), 0, 0, sin(w a/2))
//! q_e    = q^-1 q_mix                     (w >= 0: the short way round)
//! W_sp   = k_p (.) 2 vec(q_e)             with k_p,z / w in place of k_p,z
//! ```
//!
//! (Brescianini et al. section III, the reduced and full attitude; the
//! yaw-weight form is PX4's). `2 vec(q_e)` is `2 sin(angle/2)` times the
//! axis; dividing the yaw gain by `w` keeps the small-error yaw response at
//! `k_p,z`. When the two thrust axes are exactly opposite the tilt rotation
//! is not unique and the full error `q^-1 q_d` is used. The feed-forward
//! rate is added and the result clamped to the rate limits per axis.

use crate::error::{check_fields, components, positive, ControlError};
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use quad_model::scalar::{c, Real};

/// Gains and limits of the attitude loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltPriorityGains<T> {
    /// Proportional gain per body axis, 1/s (rate per unit of `2 vec(q_e)`).
    pub kp: Vector3<T>,
    /// Fraction of the heading error corrected at once, `(0, 1]`.
    pub yaw_weight: T,
    /// Largest body rate commanded per axis, rad/s.
    pub max_rate: Vector3<T>,
}

impl<T: Real> TiltPriorityGains<T> {
    /// PX4's multicopter defaults: `MC_ROLL_P = MC_PITCH_P = 6.5`,
    /// `MC_YAW_P = 2.8`, `MC_YAW_WEIGHT = 0.4`, rate limits 220, 220 and
    /// 200 deg/s.
    pub fn px4() -> Self {
        Self {
            kp: Vector3::new(c(6.5), c(6.5), c(2.8)),
            yaw_weight: c(0.4),
            max_rate: Vector3::new(c(3.84), c(3.84), c(3.49)),
        }
    }

    /// Checks the gains: `kp` and `max_rate` finite and positive, the yaw
    /// weight in `(0, 1]`.
    ///
    /// # Errors
    /// [`ControlError::Parameter`] naming the first bad number
    /// (`attitude.kp.x .. .z`, `attitude.yaw_weight`,
    /// `attitude.max_rate.x .. .z`) and its value.
    pub fn validate(&self) -> Result<(), ControlError> {
        const KP: [&str; 3] = ["attitude.kp.x", "attitude.kp.y", "attitude.kp.z"];
        const RATE: [&str; 3] = [
            "attitude.max_rate.x",
            "attitude.max_rate.y",
            "attitude.max_rate.z",
        ];
        check_fields(&components(&KP, &self.kp), positive)?;
        check_fields(&[("attitude.yaw_weight", self.yaw_weight)], |w| {
            positive(w) && w <= T::one()
        })?;
        check_fields(&components(&RATE, &self.max_rate), positive)
    }
}

/// The unit quaternion of a rotation matrix (body to world).
pub fn quaternion<T: Real>(r: &Matrix3<T>) -> UnitQuaternion<T> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
}

/// `q` or `-q`, whichever has a non-negative scalar part (the same
/// rotation, by the shorter way round).
fn canonical<T: Real>(q: UnitQuaternion<T>) -> UnitQuaternion<T> {
    if q.w < T::zero() {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    }
}

/// The attitude error `2 vec(q_e)` of the tilt-prioritized law (see the
/// [module documentation](self)), in the body frame.
pub fn attitude_error<T: Real>(
    q: &UnitQuaternion<T>,
    qd: &UnitQuaternion<T>,
    yaw_weight: T,
) -> Vector3<T> {
    let z = Vector3::z();
    let (ez, ez_d) = (q * z, qd * z);
    let q_mix = match UnitQuaternion::rotation_between(&ez, &ez_d) {
        Some(tilt) => {
            let q_red = tilt * q;
            let q_yaw = canonical(q_red.inverse() * qd);
            // q_yaw is a rotation about body z: its angle from (w, k).
            let a = c::<T>(2.0) * q_yaw.k.atan2(q_yaw.w);
            q_red * UnitQuaternion::from_axis_angle(&Unit::new_unchecked(z), yaw_weight * a)
        }
        None => *qd,
    };
    canonical(q.inverse() * q_mix).imag() * c::<T>(2.0)
}

/// The body-rate set point: `k_p (.) 2 vec(q_e)` (yaw gain divided by the
/// yaw weight) plus `feed_forward`, clamped to the rate limits.
pub fn rate_setpoint<T: Real>(
    g: &TiltPriorityGains<T>,
    q: &UnitQuaternion<T>,
    qd: &UnitQuaternion<T>,
    feed_forward: &Vector3<T>,
) -> Vector3<T> {
    let e = attitude_error(q, qd, g.yaw_weight);
    let kp = Vector3::new(g.kp.x, g.kp.y, g.kp.z / g.yaw_weight);
    let w = kp.component_mul(&e) + feed_forward;
    Vector3::from_fn(|i, _| w[i].clamp(-g.max_rate[i], g.max_rate[i]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::rotation::rotation;

    fn q(phi: f64, theta: f64, psi: f64) -> UnitQuaternion<f64> {
        quaternion(&rotation(phi, theta, psi))
    }

    #[test]
    fn the_error_is_zero_at_the_desired_attitude() {
        for (f, t, p) in [(0.0, 0.0, 0.0), (0.4, -0.3, 2.0), (3.0, 0.2, -1.0)] {
            let a = q(f, t, p);
            assert!(attitude_error(&a, &a, 0.4).norm() < 1e-15);
            // The antipodal quaternion is the same attitude.
            let b = UnitQuaternion::new_unchecked(-a.into_inner());
            assert!(attitude_error(&a, &b, 0.4).norm() < 1e-15);
        }
    }

    /// GIVEN a desired attitude that differs only by a turn about the
    /// thrust axis WHEN the error is taken THEN it has no roll or pitch
    /// part, at any tilt, and its yaw part is the weighted turn.
    #[test]
    fn a_pure_yaw_error_gives_no_roll_or_pitch_rate() {
        let g = TiltPriorityGains::<f64>::px4();
        for (f, t, p) in [(0.0, 0.0, 0.3), (0.5, -0.4, 1.0), (-2.8, 0.3, 0.0)] {
            let a = q(f, t, p);
            for turn in [0.3, -1.2, 3.0] {
                let b = a * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn);
                let w = rate_setpoint(&g, &a, &b, &Vector3::zeros());
                assert!(w.x.abs() < 1e-12 && w.y.abs() < 1e-12, "{w}");
                let e = attitude_error(&a, &b, g.yaw_weight);
                assert!((e.z - 2.0 * (0.4 * turn / 2.0).sin()).abs() < 1e-12);
            }
        }
    }

    /// GIVEN a pure tilt error WHEN the error is taken THEN it is the full
    /// tilt, whatever the yaw weight.
    #[test]
    fn a_pure_tilt_error_is_corrected_in_full() {
        let a = q(0.0, 0.0, 0.7);
        let b = q(0.5, 0.0, 0.7);
        // Rz(psi) Rx(0.5) is level-at-psi rolled by 0.5 about body x.
        for w in [0.1, 0.4, 1.0] {
            let e = attitude_error(&a, &b, w);
            assert!((e - Vector3::new(2.0 * 0.25_f64.sin(), 0.0, 0.0)).norm() < 1e-12);
        }
    }

    /// GIVEN tilt and yaw errors together WHEN the yaw weight is small THEN
    /// the tilt is corrected first: the error's tilt part is larger than
    /// its yaw part, and with weight 1 the error is the full `q^-1 q_d`.
    #[test]
    fn tilt_comes_first_and_weight_one_is_the_full_error() {
        let a = q(0.0, 0.0, 0.0);
        let b = q(0.6, 0.2, 1.5);
        let e = attitude_error(&a, &b, 0.2);
        assert!(e.xy().norm() > 2.0 * e.z.abs(), "{e}");
        let full = canonical(a.inverse() * b).imag() * 2.0;
        assert!((attitude_error(&a, &b, 1.0) - full).norm() < 1e-12);
    }

    #[test]
    fn upside_down_takes_the_full_error_and_rates_are_clamped() {
        let g = TiltPriorityGains::<f64>::px4();
        let a = q(core::f64::consts::PI, 0.0, 0.0);
        let b = q(0.0, 0.0, 0.0);
        let e = attitude_error(&a, &b, g.yaw_weight);
        assert!((e.norm() - 2.0).abs() < 1e-12, "{e}");
        let w = rate_setpoint(&g, &a, &b, &Vector3::new(0.0, 0.0, 100.0));
        for i in 0..3 {
            assert!(w[i].abs() <= g.max_rate[i]);
        }
        assert_eq!(w.z, g.max_rate.z);
    }

    #[test]
    fn bad_gains_are_refused() {
        let mut g = TiltPriorityGains::<f64>::px4();
        assert!(g.validate().is_ok());
        let param = |name, value| Err(ControlError::Parameter { name, value });
        g.yaw_weight = 0.0;
        assert_eq!(g.validate(), param("attitude.yaw_weight", 0.0));
        g.yaw_weight = 1.5;
        assert_eq!(g.validate(), param("attitude.yaw_weight", 1.5));
        g = TiltPriorityGains::px4();
        g.max_rate.y = -1.0;
        assert_eq!(g.validate(), param("attitude.max_rate.y", -1.0));
        g.kp.z = f64::NAN;
        assert!(matches!(
            g.validate(),
            Err(ControlError::Parameter { name: "attitude.kp.z", value }) if value.is_nan()
        ));
    }
}
