//! The body-rate loop of a multicopter autopilot: a three-axis PID on the
//! body rates with an angular-acceleration feed-forward, turned into a
//! torque by Euler's equation, with anti-windup from the allocator.
//!
//! ```text
//! alpha = alpha_ff + k_p (.) (W_sp - W) + I - k_d (.) W'_f     (crate::pid)
//! M     = J alpha + W x J W                                     (Euler's equation)
//! ```
//!
//! This is the structure of PX4's `RateControl` (`mc_rate_control`: PID on
//! the rate error, derivative on the measured rate through a low-pass,
//! integrator frozen while the mixer saturates; PX4 User Guide,
//! "Controller Diagrams", multicopter angular rate controller), in
//! physical units: the PID acts on angular acceleration per rate error and
//! the inertia turns it into a torque, so one set of gains means the same
//! bandwidth on any airframe (PX4 tunes normalised torque per airframe
//! instead). The gyroscopic term `W x J W` is cancelled exactly.
//!
//! # Anti-windup
//!
//! After the allocation, an axis does not integrate while the allocator
//! could not deliver its torque in the direction the error pushes
//! ([`torque_shortfall`]: roll and pitch while [`Limits::roll_pitch_scaled`]
//! or [`Limits::clipped`], yaw while [`Limits::yaw_scaled`] or clipped, with
//! the sign of demanded minus achieved torque). The integral is also
//! clamped to [`PidGains::integral_limit`].
//!
//! The PID cascade ([`crate::pid_cascade`]) and the setpoint autopilot
//! ([`crate::autopilot`]) both close their body rates with this loop.
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::pid_cascade::PidCascadeGains;
//! use quad_control::rate_loop::RateLoop;
//! use quad_model::Params;
//!
//! let p = Params::<f64>::belkheiri2012();
//! let mut rl = RateLoop::new(p.inertia(), &PidCascadeGains::px4().rate)?;
//! // At the set point with a feed-forward only: the torque is J alpha_ff.
//! let alpha = Vector3::new(2.0, 0.0, 0.0);
//! let m = rl.torque(&Vector3::zeros(), &Vector3::zeros(), &alpha, 1e-3);
//! assert!((m - p.inertia() * alpha).norm() < 1e-15);
//! // A roll-rate error of 0.1 rad/s adds k_p 0.1 = 2 rad/s^2.
//! let m = rl.torque(&Vector3::new(0.1, 0.0, 0.0), &Vector3::zeros(), &Vector3::zeros(), 1e-3);
//! assert!((m.x - p.inertia()[(0, 0)] * 2.0).abs() < 1e-12);
//! # Ok::<(), quad_control::ControlError>(())
//! ```

use crate::allocation::{Allocation, Limits};
use crate::error::{check_fields, ControlError};
use crate::pid::{shortfall, Pid3, PidGains, PidNames, Shortfall};
use nalgebra::{Matrix3, Vector3};
use quad_model::scalar::{c, Real};

/// The entries of the inertia as errors name them, row by row.
const INERTIA_NAMES: [&str; 9] = [
    "inertia.xx",
    "inertia.xy",
    "inertia.xz",
    "inertia.yx",
    "inertia.yy",
    "inertia.yz",
    "inertia.zx",
    "inertia.zy",
    "inertia.zz",
];

/// The body-rate PID and the inertia that turns its output into a torque.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateLoop<T> {
    pub(crate) gains: PidGains<T>,
    pub(crate) inertia: Matrix3<T>,
    pub(crate) pid: Pid3<T>,
}

impl<T: Real> RateLoop<T> {
    /// The loop with `gains` (output in rad/s^2: `kp` 1/s, `ki` 1/s^2, `kd`
    /// dimensionless) on a body of inertia `inertia` (kg m^2).
    ///
    /// # Errors
    /// As [`PidGains::validate`] with [`PidNames::RATE`] (`rate.kp.x`,
    /// ...); [`ControlError::Parameter`] naming the first entry of an
    /// inertia with NaN or infinity (`inertia.xy`: row x, column y).
    pub fn new(inertia: &Matrix3<T>, gains: &PidGains<T>) -> Result<Self, ControlError> {
        gains.validate(&PidNames::RATE)?;
        let entries: [(&'static str, T); 9] =
            core::array::from_fn(|k| (INERTIA_NAMES[k], inertia[(k / 3, k % 3)]));
        check_fields(&entries, |x| x.is_finite())?;
        Ok(Self {
            gains: *gains,
            inertia: *inertia,
            pid: Pid3::default(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains<T> {
        &self.gains
    }

    /// The torque `M = J alpha + W x J W` for the rate set point `rate_sp`
    /// (rad/s), the measured rates `rates` and the feed-forward `alpha_ff`
    /// (rad/s^2), with the current integral; updates the filtered
    /// derivative (step `dt`, s). Call [`RateLoop::integrate`] once the
    /// allocation of that torque is known.
    pub fn torque(
        &mut self,
        rate_sp: &Vector3<T>,
        rates: &Vector3<T>,
        alpha_ff: &Vector3<T>,
        dt: T,
    ) -> Vector3<T> {
        self.torque_along(rate_sp, &Vector3::zeros(), rates, alpha_ff, dt)
    }

    /// [`RateLoop::torque`] for a set point that moves at `rate_sp_dot`
    /// (rad/s^2; an autopilot's ramp between set points moves at its
    /// feed-forward): the derivative acts on the rate error's rate
    /// ([`Pid3::output_along`]), so that on the nominal model the loop
    /// gives the feed-forward's torque while the rates follow the ramp. On
    /// the measured rate alone (PX4's `RateControl`, [`RateLoop::torque`])
    /// it takes `k_d alpha_ff` off it: 2% with PX4's `k_d` of 0.02.
    pub fn torque_along(
        &mut self,
        rate_sp: &Vector3<T>,
        rate_sp_dot: &Vector3<T>,
        rates: &Vector3<T>,
        alpha_ff: &Vector3<T>,
        dt: T,
    ) -> Vector3<T> {
        let alpha = self
            .pid
            .output_along(&self.gains, rate_sp, rate_sp_dot, rates, alpha_ff, dt);
        self.inertia * alpha + rates.cross(&(self.inertia * rates))
    }

    /// Integrates the rate error over `dt`, except on the axes whose
    /// `demanded` torque `allocation` fell short of in the direction the
    /// error pushes (see the [module documentation](self)).
    pub fn integrate(
        &mut self,
        rate_sp: &Vector3<T>,
        rates: &Vector3<T>,
        demanded: &Vector3<T>,
        allocation: &Allocation<T>,
        dt: T,
    ) {
        let cut = torque_shortfall(demanded, &allocation.achieved.torque, &allocation.limits);
        self.pid.integrate(&self.gains, rate_sp, rates, &cut, dt);
    }

    /// The integral term, rad/s^2 (body frame).
    pub fn integral(&self) -> &Vector3<T> {
        self.pid.integral()
    }

    /// Forgets the integral and the derivative's history.
    pub fn reset(&mut self) {
        self.pid.reset();
    }
}

/// Per body axis, the sign of `demanded - achieved` torque where the
/// allocator reports that it cut that axis (roll and pitch: scaled or
/// clipped; yaw: scaled or clipped), zero elsewhere.
pub fn torque_shortfall<T: Real>(
    demanded: &Vector3<T>,
    achieved: &Vector3<T>,
    limits: &Limits,
) -> Shortfall<T> {
    let mut cut = shortfall(demanded, achieved, c(1e-9));
    if !(limits.roll_pitch_scaled || limits.clipped) {
        cut.x = T::zero();
        cut.y = T::zero();
    }
    if !(limits.yaw_scaled || limits.clipped) {
        cut.z = T::zero();
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::Allocator;
    use crate::pid_cascade::PidCascadeGains;
    use quad_model::{Params, Wrench};

    fn rate_loop(p: &Params<f64>) -> RateLoop<f64> {
        RateLoop::new(p.inertia(), &PidCascadeGains::px4().rate).unwrap()
    }

    /// GIVEN a body spinning about two axes WHEN the set point equals the
    /// rates THEN the torque is the gyroscopic term alone (Euler's
    /// equation: no angular acceleration asked for).
    #[test]
    fn at_the_set_point_the_torque_cancels_the_gyroscopic_term() {
        let p = Params::<f64>::beniak2016_hoverable();
        let mut rl = rate_loop(&p);
        let w = Vector3::new(1.0, -2.0, 0.5);
        let j = p.inertia();
        let m = rl.torque(&w, &w, &Vector3::zeros(), 1e-3);
        assert!((m - w.cross(&(j * w))).norm() < 1e-15);
    }

    /// GIVEN a rate error the rotors cannot answer WHEN the allocator
    /// scales roll and pitch THEN the roll integral does not move; WHEN it
    /// can answer THEN the integral grows.
    #[test]
    fn the_integrator_does_not_grow_while_the_allocator_limits_the_axis() {
        let p = Params::<f64>::belkheiri2012();
        let alloc = Allocator::new(&p);
        let mut rl = rate_loop(&p);
        let (sp, w) = (Vector3::new(30.0, 0.0, 0.0), Vector3::zeros());
        let hover = p.mass() * p.gravity();
        for _ in 0..100 {
            let m = rl.torque(&sp, &w, &Vector3::zeros(), 1e-3);
            let a = alloc
                .allocate(&Wrench {
                    thrust: hover,
                    torque: m,
                })
                .unwrap();
            assert!(a.limits.roll_pitch_scaled);
            rl.integrate(&sp, &w, &m, &a, 1e-3);
        }
        assert_eq!(*rl.integral(), Vector3::zeros());
        let sp = Vector3::new(0.1, 0.0, 0.0);
        for _ in 0..100 {
            let m = rl.torque(&sp, &w, &Vector3::zeros(), 1e-3);
            let a = alloc
                .allocate(&Wrench {
                    thrust: hover,
                    torque: m,
                })
                .unwrap();
            assert!(!a.limits.any());
            rl.integrate(&sp, &w, &m, &a, 1e-3);
        }
        // ki 20 1/s^2 on 0.1 rad/s for 0.1 s.
        assert!((rl.integral().x - 20.0 * 0.1 * 0.1).abs() < 1e-12);
    }

    /// GIVEN rates that follow a set point ramping at the feed-forward
    /// `alpha` (as an autopilot's between outer updates) WHEN the loop
    /// closes them THEN with the derivative on the error's rate it asks
    /// for `J alpha` exactly, while on the measured rate alone it takes
    /// PX4's `k_d alpha` (2%) off once the filtered derivative has
    /// converged.
    #[test]
    fn on_a_ramp_the_derivative_on_the_error_keeps_the_feed_forward() {
        let p = Params::<f64>::belkheiri2012();
        let (mut along, mut plain) = (rate_loop(&p), rate_loop(&p));
        // One axis: no gyroscopic term.
        let alpha = Vector3::new(200.0, 0.0, 0.0);
        let dt = 1e-3;
        let j = p.inertia();
        let (mut m_along, mut m_plain) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..200 {
            let w = alpha * (f64::from(k) * dt);
            m_along = along.torque_along(&w, &alpha, &w, &alpha, dt);
            m_plain = plain.torque(&w, &w, &alpha, dt);
        }
        assert!(
            (m_along - j * alpha).norm() < 1e-9 * (j * alpha).norm(),
            "{m_along}"
        );
        let kd = PidCascadeGains::<f64>::px4().rate.kd;
        let want = j * (alpha - kd.component_mul(&alpha));
        assert!(
            (m_plain - want).norm() < 1e-6 * want.norm(),
            "{m_plain} {want}"
        );
    }

    #[test]
    fn bad_gains_or_inertia_are_refused() {
        let p = Params::<f64>::belkheiri2012();
        let mut g = PidCascadeGains::<f64>::px4().rate;
        g.kp.y = -1.0;
        assert_eq!(
            RateLoop::new(p.inertia(), &g),
            Err(ControlError::Parameter {
                name: "rate.kp.y",
                value: -1.0
            })
        );
        let mut j = *p.inertia();
        j[(1, 2)] = f64::INFINITY;
        assert_eq!(
            RateLoop::new(&j, &PidCascadeGains::px4().rate),
            Err(ControlError::Parameter {
                name: "inertia.yz",
                value: f64::INFINITY
            })
        );
    }
}
