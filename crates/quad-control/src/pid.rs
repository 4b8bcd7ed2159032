//! A three-axis PID on a measured vector, as the loops of a multicopter
//! cascade use it (PX4's `RateControl` and velocity controller have the
//! same parts):
//!
//! ```text
//! u = u_ff + k_p e + I - k_d y'_f,      e = r - y
//! I <- clamp(I + k_i e dt, -I_max, I_max)     (unless frozen, see below)
//! y'_f <- y'_f + (dy/dt - y'_f) dt / (dt + tau),   tau = 1 / (2 pi f_c)
//! ```
//!
//! The derivative acts on the measurement, not on the error, so a step of
//! the set point does not kick the output; it is the backward difference of
//! the measurement through a first-order low-pass at `f_c` (zero on the
//! first update, when there is no previous measurement).
//!
//! Anti-windup: the integrator is clamped to `I_max` per axis, and an axis
//! is frozen (not integrated) while the output it drives is saturated in
//! the direction the error pushes it: the caller says, per axis, in which
//! direction its output fell short ([`Shortfall`]), e.g. from the
//! allocator's [`crate::Limits`] and the wrench it achieved.

use nalgebra::Vector3;
use quad_model::scalar::Real;

use crate::error::{check_fields, non_negative, positive, ControlError};

/// Gains of a [`Pid3`]; every vector is per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains<T> {
    /// Proportional gain.
    pub kp: Vector3<T>,
    /// Integral gain (per second).
    pub ki: Vector3<T>,
    /// Derivative gain on the measurement (seconds times `kp`'s unit).
    pub kd: Vector3<T>,
    /// Largest magnitude of the integral term, in the output's unit.
    pub integral_limit: Vector3<T>,
    /// Cut-off of the derivative's low-pass filter, Hz.
    pub derivative_cutoff: T,
}

/// The names a [`PidGains::validate`] error gives the gains' 13 numbers:
/// `kp.x .. kp.z`, `ki.*`, `kd.*`, `integral_limit.*`, `derivative_cutoff`,
/// each behind the name of the loop (`rate.kp.y`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PidNames(pub [&'static str; 13]);

/// [`PidNames`] for a loop called `$loop` (a string literal).
macro_rules! pid_names {
    ($loop:literal) => {
        PidNames([
            concat!($loop, ".kp.x"),
            concat!($loop, ".kp.y"),
            concat!($loop, ".kp.z"),
            concat!($loop, ".ki.x"),
            concat!($loop, ".ki.y"),
            concat!($loop, ".ki.z"),
            concat!($loop, ".kd.x"),
            concat!($loop, ".kd.y"),
            concat!($loop, ".kd.z"),
            concat!($loop, ".integral_limit.x"),
            concat!($loop, ".integral_limit.y"),
            concat!($loop, ".integral_limit.z"),
            concat!($loop, ".derivative_cutoff"),
        ])
    };
}

impl PidNames {
    /// The body-rate loop's ([`crate::rate_loop`]).
    pub const RATE: Self = pid_names!("rate");
    /// The velocity loop's ([`crate::pid_cascade`]).
    pub const VELOCITY: Self = pid_names!("velocity");
}

impl<T: Real> PidGains<T> {
    /// Checks that every gain is finite and non-negative, the proportional
    /// gains and the cut-off positive, in the order of [`PidNames`].
    ///
    /// # Errors
    /// [`ControlError::Parameter`] with the first bad number's name from
    /// `names` and its value.
    pub fn validate(&self, names: &PidNames) -> Result<(), ControlError> {
        let n = &names.0;
        let vectors = [self.kp, self.ki, self.kd, self.integral_limit];
        for (k, v) in vectors.iter().enumerate() {
            let fields = [(n[3 * k], v.x), (n[3 * k + 1], v.y), (n[3 * k + 2], v.z)];
            if k == 0 {
                check_fields(&fields, positive)?;
            } else {
                check_fields(&fields, non_negative)?;
            }
        }
        check_fields(&[(n[12], self.derivative_cutoff)], positive)
    }
}

/// In which direction an axis's output fell short of the demand: the sign
/// of `demanded - achieved`, or zero when it was met.
pub type Shortfall<T> = Vector3<T>;

/// The memory of a three-axis PID: integral and filtered derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid3<T> {
    pub(crate) integral: Vector3<T>,
    pub(crate) derivative: Vector3<T>,
    pub(crate) previous: Option<Vector3<T>>,
}

impl<T: Real> Default for Pid3<T> {
    fn default() -> Self {
        Self {
            integral: Vector3::zeros(),
            derivative: Vector3::zeros(),
            previous: None,
        }
    }
}

impl<T: Real> Pid3<T> {
    /// The output for set point `r`, measurement `y` and feed-forward
    /// `u_ff` with the current integral; updates the filtered derivative
    /// (step `dt`, s). Call [`Pid3::integrate`] once the output's fate is
    /// known.
    pub fn output(
        &mut self,
        g: &PidGains<T>,
        r: &Vector3<T>,
        y: &Vector3<T>,
        u_ff: &Vector3<T>,
        dt: T,
    ) -> Vector3<T> {
        self.output_along(g, r, &Vector3::zeros(), y, u_ff, dt)
    }

    /// [`Pid3::output`] for a set point `r` known to move at the rate
    /// `r_dot`: the derivative term acts on the error's rate,
    /// `-k_d (y'_f - r_dot)` with the measurement's filtered derivative
    /// `y'_f` (no kick when `r` jumps, as on the measurement alone, and no
    /// drag on an output that follows a ramping set point: on the
    /// measurement alone the term opposes the feed-forward by `k_d r_dot`).
    /// At the first call, with no previous measurement, the error's rate
    /// is unknown and the term is zero, as in [`Pid3::output`]. With
    /// `r_dot = 0` this is [`Pid3::output`].
    pub fn output_along(
        &mut self,
        g: &PidGains<T>,
        r: &Vector3<T>,
        r_dot: &Vector3<T>,
        y: &Vector3<T>,
        u_ff: &Vector3<T>,
        dt: T,
    ) -> Vector3<T> {
        let mut error_rate = Vector3::zeros();
        if let Some(prev) = self.previous {
            let tau = time_constant(g.derivative_cutoff);
            let raw = (y - prev) / dt;
            self.derivative += (raw - self.derivative) * (dt / (dt + tau));
            error_rate = self.derivative - r_dot;
        }
        self.previous = Some(*y);
        u_ff + g.kp.component_mul(&(r - y)) + self.integral - g.kd.component_mul(&error_rate)
    }

    /// Integrates the error `r - y` over `dt`, except on the axes whose
    /// output fell short in the direction the error pushes (`shortfall`
    /// and the error of the same sign), and clamps the integral.
    pub fn integrate(
        &mut self,
        g: &PidGains<T>,
        r: &Vector3<T>,
        y: &Vector3<T>,
        shortfall: &Shortfall<T>,
        dt: T,
    ) {
        let e = r - y;
        for i in 0..3 {
            let winding = shortfall[i] * e[i] > T::zero();
            if !winding {
                let lim = g.integral_limit[i];
                self.integral[i] = (self.integral[i] + g.ki[i] * e[i] * dt).clamp(-lim, lim);
            }
        }
    }

    /// The integral term, in the output's unit.
    pub fn integral(&self) -> &Vector3<T> {
        &self.integral
    }

    /// Forgets the integral and the derivative's history.
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// The per-axis sign of `demanded - achieved`, zero where they agree to
/// `tol` (absolute).
pub fn shortfall<T: Real>(demanded: &Vector3<T>, achieved: &Vector3<T>, tol: T) -> Shortfall<T> {
    Vector3::from_fn(|i, _| {
        let d = demanded[i] - achieved[i];
        if d > tol {
            T::one()
        } else if d < -tol {
            -T::one()
        } else {
            T::zero()
        }
    })
}

/// The low-pass time constant of a cut-off `fc` (Hz), `1 / (2 pi fc)`, s.
pub fn time_constant<T: Real>(fc: T) -> T {
    T::one() / (T::two_pi() * fc)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> PidGains<f64> {
        PidGains {
            kp: Vector3::new(2.0, 2.0, 1.0),
            ki: Vector3::new(1.0, 1.0, 0.5),
            kd: Vector3::new(0.1, 0.1, 0.0),
            integral_limit: Vector3::new(0.5, 0.5, 0.5),
            derivative_cutoff: 20.0,
        }
    }

    #[test]
    fn proportional_integral_and_derivative_parts() {
        let g = gains();
        let mut pid = Pid3::default();
        let r = Vector3::new(1.0, 0.0, 0.0);
        let y = Vector3::zeros();
        let u = pid.output(&g, &r, &y, &Vector3::new(0.0, 0.0, 3.0), 0.01);
        // First call: no derivative yet, no integral.
        assert_eq!(u, Vector3::new(2.0, 0.0, 3.0));
        pid.integrate(&g, &r, &y, &Vector3::zeros(), 0.01);
        assert!((pid.integral().x - 0.01).abs() < 1e-15);
        // The measurement moves by 0.01 in 0.01 s: derivative 1, filtered.
        let y2 = Vector3::new(0.01, 0.0, 0.0);
        let u = pid.output(&g, &r, &y2, &Vector3::zeros(), 0.01);
        let a = 0.01 / (0.01 + time_constant(20.0));
        let want = 2.0 * 0.99 + 0.01 - 0.1 * a;
        assert!((u.x - want).abs() < 1e-12, "{u}");
    }

    #[test]
    fn integral_is_clamped_and_frozen_while_the_output_falls_short() {
        let g = gains();
        let mut pid = Pid3::default();
        let r = Vector3::new(1.0, -1.0, 1.0);
        let y = Vector3::zeros();
        for _ in 0..1000 {
            pid.integrate(&g, &r, &y, &Vector3::zeros(), 0.01);
        }
        assert_eq!(*pid.integral(), Vector3::new(0.5, -0.5, 0.5));
        pid.reset();
        // x fell short upwards and its error pushes up: frozen. y fell
        // short upwards but its error pushes down: it integrates (unwinds).
        let short = shortfall(
            &Vector3::new(2.0, 2.0, 0.0),
            &Vector3::new(1.0, 1.0, 0.0),
            1e-9,
        );
        assert_eq!(short, Vector3::new(1.0, 1.0, 0.0));
        pid.integrate(&g, &r, &y, &short, 0.1);
        assert_eq!(pid.integral().x, 0.0);
        assert!(pid.integral().y < 0.0 && pid.integral().z > 0.0);
    }

    #[test]
    fn bad_gains_are_refused() {
        let mut g = gains();
        assert!(g.validate(&PidNames::RATE).is_ok());
        g.kp.x = 0.0;
        assert_eq!(
            g.validate(&PidNames::RATE),
            Err(ControlError::Parameter {
                name: "rate.kp.x",
                value: 0.0
            })
        );
        g.kp.x = f64::NAN;
        assert!(matches!(
            g.validate(&PidNames::VELOCITY),
            Err(ControlError::Parameter { name: "velocity.kp.x", value }) if value.is_nan()
        ));
        let mut g = gains();
        g.kd.z = -0.5;
        assert_eq!(
            g.validate(&PidNames::RATE),
            Err(ControlError::Parameter {
                name: "rate.kd.z",
                value: -0.5
            })
        );
        let mut g = gains();
        g.derivative_cutoff = 0.0;
        assert_eq!(
            g.validate(&PidNames::RATE),
            Err(ControlError::Parameter {
                name: "rate.derivative_cutoff",
                value: 0.0
            })
        );
    }
}
