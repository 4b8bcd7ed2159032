//! Hover-thrust estimation: PX4's one-state Kalman filter
//! (`mc_hover_thrust_estimator`, Mathieu Bresciani, 2020).
//!
//! The state is the hover thrust `h` (the collective thrust that holds the
//! vehicle at rest), a random walk; the measurement is the vertical
//! acceleration `a_z` (world frame, z up) under the vertical component
//! `u = T (R e3)_z` of the collective thrust, in the same unit as `h`
//! (normalized `[0, 1]` as in PX4, or newtons):
//!
//! ```text
//! predict:  P += Q dt^2                          (Q: process noise variance, unit^2/s^2)
//! model:    a_z = g (u / h - 1),   H = -g u / h^2
//! update:   S = max(H P H + R, R),  K = P H / S,  nu = a_z - g (u / h - 1)
//!           if nu^2 / (gate^2 S) < 1:  h += K nu (clamped to [h_min, h_max]),
//!                                      P = (1 - K H) P (clamped to [1e-10, 1] unit^2)
//!           else if the low-passed signed test ratio exceeds 0.2: P += 1e3 Q dt
//! noise:    R = (1 - a) R + a (z^2 + H P H),  z the residual less its mean,
//!           a = dt / (2 s + dt), R clamped to [1, 400] (m/s^2)^2
//! ```
//!
//! The equations and constants are those of PX4's
//! `src/modules/mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.{hpp,cpp}`
//! (the adaptive `R` after Akhlaghi, Zhou and Huang, "Adaptive adjustment of
//! noise covariance in Kalman filter for dynamic state estimation", IEEE
//! PESGM 2017); the code is written anew. The PX4 limits `[h_min, h_max]`,
//! `1e-10 .. 1` on `P` and `1 .. 400` on `R` are in normalized units and are
//! scaled with [`HoverThrustConfig::newtons`]. Departures: the world z axis
//! points up here (PX4 uses NED), so the signs of `a_z` and `g` flip together
//! and the equations read the same; PX4 clamps `P` only when it fuses, here
//! the prediction and the re-opening after rejections are capped at the same
//! upper limit too (a long `dt` would otherwise overflow `P` to infinity and
//! the next fusion would make `h` NaN); and an update whose arithmetic
//! overflows (a finite but absurd thrust) is refused and changes nothing.
//!
//! ```
//! use quad_control::hover_thrust::{HoverThrustConfig, HoverThrustEstimator};
//! // A vehicle whose true hover thrust is 0.6 (normalized), flying with a
//! // thrust that varies about it; the filter starts at PX4's 0.5.
//! let mut hte = HoverThrustEstimator::new(&HoverThrustConfig::<f64>::normalized())?;
//! let (g, h_true) = (9.81, 0.6);
//! for k in 0..2000 {
//!     let u = 0.6 + 0.05 * (k as f64 * 0.05).sin();
//!     hte.predict(0.01)?;
//!     hte.fuse(g * (u / h_true - 1.0), u)?;
//! }
//! assert!((hte.hover_thrust() - 0.6).abs() < 2e-3);
//! # Ok::<(), quad_control::ControlError>(())
//! ```

use crate::error::{check_fields, positive, ControlError};
use quad_model::scalar::{c, to_f64, Real};
use quad_model::Params;

/// Tuning of a [`HoverThrustEstimator`], PX4's defaults in
/// [`HoverThrustConfig::normalized`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverThrustConfig<T> {
    /// First guess of the hover thrust [thrust unit].
    pub initial: T,
    /// Standard deviation of the first guess [thrust unit].
    pub initial_std: T,
    /// Process noise standard deviation of the hover thrust [thrust unit/s]
    /// (PX4 `HTE_HT_NOISE`).
    pub process_noise_std: T,
    /// First acceleration noise variance [(m/s^2)^2] (then learned).
    pub accel_var: T,
    /// Innovation gate [standard deviations] (PX4 `HTE_ACC_GATE`).
    pub gate: T,
    /// Smallest hover thrust [thrust unit].
    pub min: T,
    /// Largest hover thrust [thrust unit].
    pub max: T,
    /// Gravity [m/s^2].
    pub gravity: T,
    /// The thrust unit in normalized units (1 for normalized thrust, the
    /// largest collective thrust in N for newtons): scales PX4's limits on
    /// the state variance.
    pub unit: T,
}

impl<T: Real> HoverThrustConfig<T> {
    /// PX4's defaults, thrust normalized to `[0, 1]`: first guess 0.5 with
    /// standard deviation 0.1, process noise 0.0036 /s, acceleration
    /// variance 5 (m/s^2)^2, gate 3, hover thrust within `[0.1, 0.9]`,
    /// `g = 9.80665` m/s^2.
    pub fn normalized() -> Self {
        Self {
            initial: c(0.5),
            initial_std: c(0.1),
            process_noise_std: c(0.0036),
            accel_var: c(5.0),
            gate: c(3.0),
            min: c(0.1),
            max: c(0.9),
            gravity: c(9.80665),
            unit: T::one(),
        }
    }

    /// The same with thrust in newtons for `params`: the normalized
    /// quantities times the largest collective thrust (all rotors at full
    /// speed), the first guess `m g`, and the airframe's gravity.
    pub fn newtons(params: &Params<T>) -> Self {
        let full = params.mixer().wrench(&params.speed_max()).thrust;
        let n = Self::normalized();
        Self {
            initial: params.mass() * params.gravity(),
            initial_std: n.initial_std * full,
            process_noise_std: n.process_noise_std * full,
            min: n.min * full,
            max: n.max * full,
            gravity: params.gravity(),
            unit: full,
            ..n
        }
    }

    /// Checks every field: finite, positive, the squares of `initial_std`,
    /// `process_noise_std`, `gate` and `unit` finite (and `gate`'s
    /// positive: the filter works with these squares), `min < initial <
    /// max`.
    ///
    /// Errors: [`ControlError::Parameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ControlError> {
        let fields = [
            ("initial_std", self.initial_std),
            ("process_noise_std", self.process_noise_std),
            ("accel_var", self.accel_var),
            ("gate", self.gate),
            ("min", self.min),
            ("gravity", self.gravity),
            ("unit", self.unit),
        ];
        check_fields(&fields, positive)?;
        // (name, value, whether its square must not underflow to zero)
        let squared = [
            ("initial_std", self.initial_std, false),
            ("process_noise_std", self.process_noise_std, false),
            ("gate", self.gate, true),
            ("unit", self.unit, false),
        ];
        for (name, value, nonzero) in squared {
            let sq = value * value;
            if !(sq.is_finite() && (sq > T::zero() || !nonzero)) {
                return Err(ControlError::Parameter {
                    name,
                    value: to_f64(value),
                });
            }
        }
        if !(self.max.is_finite() && self.max > self.min) {
            return Err(ControlError::Parameter {
                name: "max",
                value: to_f64(self.max),
            });
        }
        if !(self.initial >= self.min && self.initial <= self.max) {
            return Err(ControlError::Parameter {
                name: "initial",
                value: to_f64(self.initial),
            });
        }
        Ok(())
    }
}

/// What one [`HoverThrustEstimator::fuse`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverThrustStatus<T> {
    /// Innovation `a_z - g (u/h - 1)` [m/s^2].
    pub innovation: T,
    /// Its variance [(m/s^2)^2].
    pub innovation_var: T,
    /// `nu^2 / (gate^2 S)`: below 1 the measurement was fused.
    pub test_ratio: T,
    /// Whether the measurement was fused.
    pub fused: bool,
}

/// PX4's zero-order hover-thrust Kalman filter (see the
/// [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverThrustEstimator<T> {
    config: HoverThrustConfig<T>,
    hover: T,
    var: T,
    accel_var: T,
    residual_lpf: T,
    ratio_lpf: T,
    dt: T,
}

/// Time constant of the residual's and test ratio's low-pass filters, s.
const LPF_TIME_CONSTANT: f64 = 1.0;
/// Time constant of the measurement-noise learning, s.
const NOISE_TIME_CONSTANT: f64 = 2.0;

impl<T: Real> HoverThrustEstimator<T> {
    /// The filter at its first guess.
    ///
    /// Errors: as [`HoverThrustConfig::validate`].
    pub fn new(config: &HoverThrustConfig<T>) -> Result<Self, ControlError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            hover: config.initial,
            var: config.initial_std * config.initial_std,
            accel_var: config.accel_var,
            residual_lpf: T::zero(),
            ratio_lpf: T::zero(),
            dt: c(0.02),
        })
    }

    /// Back to the first guess.
    pub fn reset(&mut self) {
        let cfg = self.config;
        *self = Self {
            config: cfg,
            hover: cfg.initial,
            var: cfg.initial_std * cfg.initial_std,
            accel_var: cfg.accel_var,
            residual_lpf: T::zero(),
            ratio_lpf: T::zero(),
            dt: c(0.02),
        };
    }

    /// The hover-thrust estimate [thrust unit].
    pub fn hover_thrust(&self) -> T {
        self.hover
    }

    /// Its variance [thrust unit^2].
    pub fn variance(&self) -> T {
        self.var
    }

    /// The learned acceleration noise variance [(m/s^2)^2].
    pub fn accel_var(&self) -> T {
        self.accel_var
    }

    /// The time update over `dt` s.
    ///
    /// Errors: [`ControlError::Parameter`] unless `dt` is finite and
    /// positive (nothing changes).
    pub fn predict(&mut self, dt: T) -> Result<(), ControlError> {
        if !(dt.is_finite() && dt > T::zero()) {
            return Err(ControlError::Parameter {
                name: "dt",
                value: to_f64(dt),
            });
        }
        let q = self.process_var();
        self.var = (self.var + q * dt * dt).min(self.max_var());
        self.dt = dt;
        Ok(())
    }

    /// The measurement update with vertical acceleration `acc_z` [m/s^2]
    /// (world frame, z up) under vertical thrust `thrust_z` [thrust unit].
    ///
    /// Errors: [`ControlError::NonFinite`] for NaN or infinity, or for
    /// numbers so large that the update overflows (nothing changes).
    pub fn fuse(&mut self, acc_z: T, thrust_z: T) -> Result<HoverThrustStatus<T>, ControlError> {
        if !(acc_z.is_finite() && thrust_z.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "acceleration or thrust",
            });
        }
        let mut next = *self;
        let status = next.fuse_unchecked(acc_z, thrust_z);
        let state = [
            next.hover,
            next.var,
            next.accel_var,
            next.residual_lpf,
            next.ratio_lpf,
            status.innovation,
            status.innovation_var,
            status.test_ratio,
        ];
        if !state.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "hover-thrust update (acceleration or thrust too large)",
            });
        }
        *self = next;
        Ok(status)
    }

    /// [`HoverThrustEstimator::fuse`] on finite numbers, without checking
    /// what it computes.
    fn fuse_unchecked(&mut self, acc_z: T, thrust_z: T) -> HoverThrustStatus<T> {
        let g = self.config.gravity;
        let u2 = self.config.unit * self.config.unit;
        let h_jac = -g * thrust_z / (self.hover * self.hover);
        let innov_var = (h_jac * self.var * h_jac + self.accel_var).max(self.accel_var);
        let innov = acc_z - self.predicted(thrust_z);
        let gain = self.var * h_jac / innov_var;
        let gate = self.config.gate;
        let ratio = innov * innov / (gate * gate * innov_var);
        let fused = ratio < T::one();
        let mut residual = innov;
        if fused {
            self.hover = (self.hover + gain * innov).clamp(self.config.min, self.config.max);
            self.var = ((T::one() - gain * h_jac) * self.var).clamp(c::<T>(1e-10) * u2, u2);
            residual = acc_z - self.predicted(thrust_z);
        } else if self.ratio_lpf.abs() > c(0.2) {
            // Measurements rejected for a while: the hover thrust jumped
            // (payload dropped) or the filter diverged; open it up again.
            self.var = (self.var + c::<T>(1e3) * self.process_var() * self.dt).min(self.max_var());
        }
        let signed = if innov < T::zero() { -ratio } else { ratio };
        let dt = self.dt;
        let a = dt / (c::<T>(LPF_TIME_CONSTANT) + dt);
        self.residual_lpf = (T::one() - a) * self.residual_lpf + a * residual;
        self.ratio_lpf = (T::one() - a) * self.ratio_lpf + a * signed.clamp(-T::one(), T::one());
        let b = dt / (c::<T>(NOISE_TIME_CONSTANT) + dt);
        let z = residual - self.residual_lpf;
        self.accel_var = ((T::one() - b) * self.accel_var + b * (z * z + h_jac * self.var * h_jac))
            .clamp(T::one(), c(400.0));
        HoverThrustStatus {
            innovation: innov,
            innovation_var: innov_var,
            test_ratio: ratio,
            fused,
        }
    }

    /// The upper clamp of the state variance, `unit^2` (PX4's 1 in
    /// normalized units).
    fn max_var(&self) -> T {
        self.config.unit * self.config.unit
    }

    fn process_var(&self) -> T {
        self.config.process_noise_std * self.config.process_noise_std
    }

    fn predicted(&self, thrust_z: T) -> T {
        let g = self.config.gravity;
        g * thrust_z / self.hover - g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN a vehicle of mass m flying with a varying thrust in newtons
    /// WHEN its true vertical acceleration T/m - g (with noise) is fused
    /// THEN the estimate converges to the true hover thrust m g.
    #[test]
    fn converges_to_the_weight_in_newtons() {
        let p = Params::<f64>::belkheiri2012();
        let m_true = p.mass() * 1.25;
        let g = p.gravity();
        let mut hte = HoverThrustEstimator::new(&HoverThrustConfig::newtons(&p)).unwrap();
        let mut rng = quad_testkit::rng::Rng::new(7);
        // Uniform in [-1, 1): standard deviation 0.58, times 0.5.
        let mut noise = move || 0.5 * rng.signed();
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let thrust = m_true * g * (1.0 + 0.1 * (2.0 * t).sin());
            let acc = thrust / m_true - g + noise();
            hte.predict(0.01).unwrap();
            hte.fuse(acc, thrust).unwrap();
        }
        let truth = m_true * g;
        assert!(
            (hte.hover_thrust() - truth).abs() < 0.01 * truth,
            "{} vs {truth}",
            hte.hover_thrust()
        );
    }

    #[test]
    fn bad_parameters_and_inputs_are_refused_without_change() {
        let mut cfg = HoverThrustConfig::<f64>::normalized();
        cfg.gate = -1.0;
        assert_eq!(
            HoverThrustEstimator::new(&cfg).unwrap_err(),
            ControlError::Parameter {
                name: "gate",
                value: -1.0
            }
        );
        let mut cfg = HoverThrustConfig::<f64>::normalized();
        cfg.initial = 0.95;
        assert!(matches!(
            cfg.validate(),
            Err(ControlError::Parameter {
                name: "initial",
                ..
            })
        ));
        let mut hte = HoverThrustEstimator::new(&HoverThrustConfig::<f64>::normalized()).unwrap();
        let before = hte;
        assert!(hte.fuse(f64::NAN, 0.5).is_err());
        assert!(hte.predict(0.0).is_err());
        assert!(hte.predict(f64::INFINITY).is_err());
        assert_eq!(hte, before);
    }

    /// GIVEN a prediction over an absurdly long step, or a thrust of 1e300
    /// WHEN the filter updates THEN its state stays finite (the variance
    /// at its upper clamp; before the caps the first made the next fusion's
    /// hover thrust NaN, the second its noise variance) or the update is
    /// refused unchanged; and a configuration whose squares overflow is
    /// refused by name.
    #[test]
    fn absurd_steps_and_thrusts_leave_the_state_finite() {
        let cfg = HoverThrustConfig::<f64>::normalized();
        let mut hte = HoverThrustEstimator::new(&cfg).unwrap();
        hte.predict(1e300).unwrap();
        assert_eq!(hte.variance(), 1.0);
        hte.fuse(0.0, 0.5).unwrap();
        assert!(hte.hover_thrust().is_finite() && hte.variance().is_finite());
        let before = hte;
        assert!(matches!(
            hte.fuse(0.0, 1e300),
            Err(ControlError::NonFinite { .. })
        ));
        assert_eq!(hte, before);
        for _ in 0..100 {
            hte.predict(0.01).unwrap();
            let s = hte.fuse(-9.0, 0.5).unwrap();
            assert!(s.test_ratio.is_finite());
        }
        assert!(hte.variance() <= 1.0 && hte.accel_var().is_finite());
        let mut huge = cfg;
        huge.process_noise_std = 1e200;
        assert_eq!(
            huge.validate(),
            Err(ControlError::Parameter {
                name: "process_noise_std",
                value: 1e200
            })
        );
        let mut tiny = cfg;
        tiny.gate = 1e-200;
        assert!(matches!(
            tiny.validate(),
            Err(ControlError::Parameter { name: "gate", .. })
        ));
    }

    /// An outlier far outside the gate is not fused.
    #[test]
    fn outliers_are_gated() {
        let mut hte = HoverThrustEstimator::new(&HoverThrustConfig::<f64>::normalized()).unwrap();
        hte.predict(0.01).unwrap();
        let s = hte.fuse(500.0, 0.5).unwrap();
        assert!(!s.fused && s.test_ratio > 1.0);
        assert_eq!(hte.hover_thrust(), 0.5);
    }

    #[test]
    fn runs_in_f32() {
        let mut hte = HoverThrustEstimator::new(&HoverThrustConfig::<f32>::normalized()).unwrap();
        for _ in 0..2000 {
            hte.predict(0.01).unwrap();
            hte.fuse(9.80665 * (0.5 / 0.4 - 1.0), 0.5).unwrap();
        }
        assert!((hte.hover_thrust() - 0.4).abs() < 1e-3);
    }
}
