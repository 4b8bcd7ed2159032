//! Mahony's explicit complementary filter on SO(3) with gyro-bias
//! estimation: the light option beside the error-state filter (no
//! covariance, a few dozen flops per sample).
//!
//! R. Mahony, T. Hamel and J.-M. Pflimlin, "Nonlinear complementary
//! filters on the special orthogonal group", IEEE Trans. Automatic
//! Control 53(5), 2008, eq. (32) and Theorem 5.1 (the "explicit
//! complementary filter with bias correction"). With measured directions
//! `v_i` in the body frame of known world directions `v0_i`, and their
//! predictions `v̂_i = R̂^T v0_i`:
//!
//! ```text
//! w_mes = sum_i k_i v_i x v̂_i                   (= -vex(sum k_i/2 (v_i v̂_i^T - v̂_i v_i^T)))
//! R̂'    = R̂ [w_y - b̂ + k_P w_mes]x
//! b̂'    = -k_I w_mes
//! ```
//!
//! integrated over a sample as `q <- q (x) Exp((w_y - b̂ + k_P w_mes) dt)`,
//! `b̂ <- b̂ - k_I w_mes dt`.
//!
//! The accelerometer gives `v_1 = a / |a|` for `v0_1 = e3` (world up: at
//! rest the body reads `+g` along the world vertical), trusted only while
//! `||a| - g| <= accel_band g` (the paper assumes unaccelerated flight; in
//! a turn the specific force is not gravity). An optional second pair (a
//! magnetometer's field, or a mocap heading) makes yaw and the z bias
//! observable; without it they drift with the gyro, as the paper notes.

use crate::error::{finite, non_negative, positive, EstimateError};
use crate::nominal::ImuSample;
use nalgebra::{UnitQuaternion, Vector3};
use quad_model::scalar::{c, to_f64};
use quad_model::Real;

/// Gains of the complementary filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MahonyGains<T> {
    /// Proportional gain `k_P` \[rad/s\]: the attitude correction's
    /// bandwidth. Default 1 rad/s (Mahony et al. sec. VI use 1).
    pub kp: T,
    /// Integral gain `k_I` [rad/s^2 per rad]: the bias estimate's.
    /// Default `k_P / 10` = 0.1.
    pub ki: T,
    /// Weight `k_2` of the heading pair relative to gravity's `k_1 = 1`.
    /// Default 1.
    pub heading_weight: T,
    /// The accelerometer is used while `||a| - g| <= accel_band g`.
    /// Default 0.2.
    pub accel_band: T,
}

impl<T: Real> Default for MahonyGains<T> {
    fn default() -> Self {
        Self {
            kp: c(1.0),
            ki: c(0.1),
            heading_weight: c(1.0),
            accel_band: c(0.2),
        }
    }
}

impl<T: Real> MahonyGains<T> {
    /// `kp` positive, the others not negative, all finite.
    pub fn validate(&self) -> Result<(), EstimateError> {
        positive("kp", self.kp)?;
        non_negative("ki", self.ki)?;
        non_negative("heading_weight", self.heading_weight)?;
        non_negative("accel_band", self.accel_band)?;
        Ok(())
    }
}

/// The complementary filter's state: attitude (body to world) and gyro bias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mahony<T: Real> {
    gains: MahonyGains<T>,
    gravity: T,
    attitude: UnitQuaternion<T>,
    bias: Vector3<T>,
}

impl<T: Real> Mahony<T> {
    /// A filter at `attitude` with zero bias. Errors: the gains' and
    /// `gravity`'s [`EstimateError::Parameter`], a non-finite attitude.
    pub fn new(
        gains: MahonyGains<T>,
        attitude: UnitQuaternion<T>,
        gravity: T,
    ) -> Result<Self, EstimateError> {
        gains.validate()?;
        positive("gravity", gravity)?;
        let attitude = quad_model::attitude(attitude.into_inner())?;
        Ok(Self {
            gains,
            gravity,
            attitude,
            bias: Vector3::zeros(),
        })
    }

    /// The attitude estimate, body to world.
    pub fn attitude(&self) -> &UnitQuaternion<T> {
        &self.attitude
    }

    /// The gyro bias estimate \[rad/s\].
    pub fn bias(&self) -> &Vector3<T> {
        &self.bias
    }

    /// One sample with gravity as the only reference.
    pub fn update(&mut self, imu: &ImuSample<T>, dt: T) -> Result<(), EstimateError> {
        self.step(imu, None, dt)
    }

    /// One sample with a second reference: the unit-free direction `body`
    /// measured in the body frame of the world direction `world` (both
    /// normalized here). Errors as [`Mahony::update`], and
    /// [`EstimateError::Parameter`] for a zero-length vector.
    pub fn update_with_heading(
        &mut self,
        imu: &ImuSample<T>,
        body: &Vector3<T>,
        world: &Vector3<T>,
        dt: T,
    ) -> Result<(), EstimateError> {
        finite("heading (body)", body)?;
        finite("heading (world)", world)?;
        let b = unit("heading (body) norm", body)?;
        let w = unit("heading (world) norm", world)?;
        self.step(imu, Some((b, w)), dt)
    }

    fn step(
        &mut self,
        imu: &ImuSample<T>,
        heading: Option<(Vector3<T>, Vector3<T>)>,
        dt: T,
    ) -> Result<(), EstimateError> {
        imu.validate()?;
        positive("dt", dt)?;
        let rt = self.attitude.inverse();
        let mut w_mes = Vector3::zeros();
        let norm = imu.accel.norm();
        if (norm - self.gravity).abs() <= self.gains.accel_band * self.gravity && norm > T::zero() {
            w_mes += (imu.accel / norm).cross(&(rt * Vector3::z()));
        }
        if let Some((b, w)) = heading {
            w_mes += b.cross(&(rt * w)) * self.gains.heading_weight;
        }
        let rate = imu.gyro - self.bias + w_mes * self.gains.kp;
        let q = self.attitude * UnitQuaternion::from_scaled_axis(rate * dt);
        let bias = self.bias - w_mes * (self.gains.ki * dt);
        let q = UnitQuaternion::new_normalize(q.into_inner());
        if !(quad_model::scalar::all_finite(&q.coords) && quad_model::scalar::all_finite(&bias)) {
            return Err(EstimateError::Diverged {
                what: "complementary filter step",
            });
        }
        self.attitude = q;
        self.bias = bias;
        Ok(())
    }
}

fn unit<T: Real>(name: &'static str, v: &Vector3<T>) -> Result<Vector3<T>, EstimateError> {
    let n = v.norm();
    if n > T::zero() && n.is_finite() {
        Ok(v / n)
    } else {
        Err(EstimateError::Parameter {
            name,
            value: to_f64(n),
        })
    }
}
