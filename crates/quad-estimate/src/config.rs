//! The filter's parameters: IMU noise densities and bias random walks,
//! measurement noise, innovation gates and the health limits that trigger
//! a reset, each with its unit and a `validate()` that names the culprit.

use crate::error::{positive, EstimateError};
use quad_model::scalar::c;
use quad_model::Real;

/// Continuous-time noise of the IMU (Solà 2017, sec. 5.4.3; the
/// datasheet's densities, not per-sample deviations).
///
/// The defaults are those of a small MEMS IMU of the Bosch BMI088 class
/// (datasheet: gyro 0.014 deg/s/sqrt(Hz), accelerometer 175 ug/sqrt(Hz)),
/// with bias random walks of a few times the Allan-deviation floor, as
/// Kalibr and PX4 tune them for such parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuNoise<T> {
    /// Gyro white noise density [rad/s/sqrt(Hz)].
    pub gyro_density: T,
    /// Accelerometer white noise density [m/s^2/sqrt(Hz)].
    pub accel_density: T,
    /// Gyro bias random walk [rad/s^2/sqrt(Hz)].
    pub gyro_bias_walk: T,
    /// Accelerometer bias random walk [m/s^3/sqrt(Hz)].
    pub accel_bias_walk: T,
}

impl<T: Real> Default for ImuNoise<T> {
    fn default() -> Self {
        Self {
            gyro_density: c(2.5e-4),
            accel_density: c(1.8e-3),
            gyro_bias_walk: c(2.0e-5),
            accel_bias_walk: c(3.0e-4),
        }
    }
}

impl<T: Real> ImuNoise<T> {
    /// Every density finite and positive ([`EstimateError::Parameter`]).
    pub fn validate(&self) -> Result<(), EstimateError> {
        positive("gyro_density", self.gyro_density)?;
        positive("accel_density", self.accel_density)?;
        positive("gyro_bias_walk", self.gyro_bias_walk)?;
        positive("accel_bias_walk", self.accel_bias_walk)?;
        Ok(())
    }
}

/// Standard deviations of the measurements (white, per sample).
///
/// Defaults: a motion-capture system (Vicon/OptiTrack class: 1 mm, 0.2
/// deg per axis), a consumer GNSS receiver (1 m horizontal, 1.5 m vertical,
/// 0.1 m/s) and a MEMS barometer (0.3 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementNoise<T> {
    /// Mocap position, per axis \[m\].
    pub mocap_position: T,
    /// Mocap attitude, per axis of the rotation vector \[rad\].
    pub mocap_attitude: T,
    /// GPS horizontal position, per axis \[m\].
    pub gps_horizontal: T,
    /// GPS vertical position \[m\].
    pub gps_vertical: T,
    /// GPS velocity, per axis \[m/s\].
    pub gps_velocity: T,
    /// Barometric altitude \[m\].
    pub baro: T,
}

impl<T: Real> Default for MeasurementNoise<T> {
    fn default() -> Self {
        Self {
            mocap_position: c(1e-3),
            mocap_attitude: c(0.2_f64.to_radians()),
            gps_horizontal: c(1.0),
            gps_vertical: c(1.5),
            gps_velocity: c(0.1),
            baro: c(0.3),
        }
    }
}

impl<T: Real> MeasurementNoise<T> {
    /// Every deviation finite and positive ([`EstimateError::Parameter`]).
    pub fn validate(&self) -> Result<(), EstimateError> {
        positive("mocap_position", self.mocap_position)?;
        positive("mocap_attitude", self.mocap_attitude)?;
        positive("gps_horizontal", self.gps_horizontal)?;
        positive("gps_vertical", self.gps_vertical)?;
        positive("gps_velocity", self.gps_velocity)?;
        positive("baro", self.baro)?;
        Ok(())
    }
}

/// Upper 0.1 % points of the chi-square distribution with 1 to 6 degrees
/// of freedom, `F^-1(0.999; m)` (Abramowitz and Stegun, Table 26.8; scipy's
/// `chi2.ppf(0.999, m)` gives the same to the digits shown).
pub const CHI2_999: [f64; 6] = [10.828, 13.816, 16.266, 18.467, 20.515, 22.458];

/// Innovation gates: a measurement of dimension `m` whose normalized
/// innovation squared `NIS = y^T S^-1 y` exceeds `threshold[m - 1]` is
/// rejected. The defaults are [`CHI2_999`]: a consistent filter rejects one
/// good measurement in a thousand, a 1 m mocap outlier has NIS ~ 1e6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gate<T> {
    /// NIS threshold by measurement dimension (index `m - 1`).
    pub threshold: [T; 6],
}

impl<T: Real> Default for Gate<T> {
    fn default() -> Self {
        Self {
            threshold: CHI2_999.map(c),
        }
    }
}

impl<T: Real> Gate<T> {
    /// Every threshold finite and positive ([`EstimateError::Parameter`]).
    pub fn validate(&self) -> Result<(), EstimateError> {
        const NAMES: [&str; 6] = [
            "gate threshold (m = 1)",
            "gate threshold (m = 2)",
            "gate threshold (m = 3)",
            "gate threshold (m = 4)",
            "gate threshold (m = 5)",
            "gate threshold (m = 6)",
        ];
        for (t, name) in self.threshold.iter().zip(NAMES) {
            positive(name, *t)?;
        }
        Ok(())
    }
}

/// When the filter reinitializes from a measurement instead of fusing it
/// (see [`crate::ResetReason`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Health<T> {
    /// Consecutive rejections of one source after which its next
    /// measurement resets the components it observes.
    pub max_rejections: u32,
    /// Largest variance of any error-state component [SI units squared];
    /// beyond it the next measurement resets what it observes.
    pub max_variance: T,
}

impl<T: Real> Default for Health<T> {
    fn default() -> Self {
        Self {
            max_rejections: 20,
            max_variance: c(1e6),
        }
    }
}

impl<T: Real> Health<T> {
    /// `max_rejections >= 1` and `max_variance` finite and positive.
    pub fn validate(&self) -> Result<(), EstimateError> {
        if self.max_rejections == 0 {
            return Err(EstimateError::Parameter {
                name: "max_rejections",
                value: 0.0,
            });
        }
        positive("max_variance", self.max_variance)?;
        Ok(())
    }
}

/// Everything the error-state filter is configured by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<T> {
    /// IMU noise.
    pub imu: ImuNoise<T>,
    /// Measurement noise.
    pub noise: MeasurementNoise<T>,
    /// Innovation gates.
    pub gate: Gate<T>,
    /// Reset triggers.
    pub health: Health<T>,
    /// Gravitational acceleration, along world -z \[m/s^2\].
    pub gravity: T,
    /// Longest accepted IMU interval \[s\]; a longer gap is a lost stream,
    /// not something to integrate over.
    pub max_dt: T,
    /// Largest accepted gyro component \[rad/s\] (default 100, beyond the
    /// 35 rad/s full scale of MEMS gyros).
    pub max_gyro: T,
    /// Largest accepted accelerometer component \[m/s^2\] (default 1000,
    /// beyond the 24 g full scale of MEMS accelerometers). With both
    /// bounds the covariance grows at most polynomially between
    /// measurements, whatever the samples.
    pub max_accel: T,
}

impl<T: Real> Default for Config<T> {
    fn default() -> Self {
        Self {
            imu: ImuNoise::default(),
            noise: MeasurementNoise::default(),
            gate: Gate::default(),
            health: Health::default(),
            gravity: c(9.81),
            max_dt: c(0.1),
            max_gyro: c(100.0),
            max_accel: c(1000.0),
        }
    }
}

impl<T: Real> Config<T> {
    /// Validates every part; the error names the first bad value.
    pub fn validate(&self) -> Result<(), EstimateError> {
        self.imu.validate()?;
        self.noise.validate()?;
        self.gate.validate()?;
        self.health.validate()?;
        positive("gravity", self.gravity)?;
        positive("max_dt", self.max_dt)?;
        positive("max_gyro", self.max_gyro)?;
        positive("max_accel", self.max_accel)?;
        Ok(())
    }

    /// With other IMU noise.
    pub fn with_imu(mut self, imu: ImuNoise<T>) -> Self {
        self.imu = imu;
        self
    }

    /// With other measurement noise.
    pub fn with_noise(mut self, noise: MeasurementNoise<T>) -> Self {
        self.noise = noise;
        self
    }

    /// With other gates.
    pub fn with_gate(mut self, gate: Gate<T>) -> Self {
        self.gate = gate;
        self
    }

    /// With other reset triggers.
    pub fn with_health(mut self, health: Health<T>) -> Self {
        self.health = health;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_in_both_scalars() {
        assert!(Config::<f64>::default().validate().is_ok());
        assert!(Config::<f32>::default().validate().is_ok());
    }

    #[test]
    fn a_bad_value_is_named() {
        let mut cfg = Config::<f64>::default();
        cfg.noise.baro = f64::NAN;
        assert!(matches!(
            cfg.validate(),
            Err(EstimateError::Parameter { name: "baro", .. })
        ));
        let mut cfg = Config::<f64>::default();
        cfg.gate.threshold[2] = 0.0;
        assert!(matches!(
            cfg.validate(),
            Err(EstimateError::Parameter {
                name: "gate threshold (m = 3)",
                ..
            })
        ));
        cfg = Config::default();
        cfg.health.max_rejections = 0;
        assert!(cfg.validate().is_err());
    }
}
