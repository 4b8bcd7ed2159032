//! A cascade of P and PID loops like PX4's multicopter stack
//! (`mc_pos_control` with `PositionControl`, `mc_att_control` with
//! `AttitudeControl`, `mc_rate_control` with `RateControl`), each loop at
//! its own rate:
//!
//! ```text
//! position P  (outer rate)  v_sp = k_p,pos (.) (p_ref - p) + v_ref, speeds clamped
//! velocity PID (outer rate) a_sp = a_ref + PID(v_sp, v)          (crate::pid)
//!                           A = a_sp + g e3, vertical part >= min_lift g,
//!                           tilt <= max_tilt, |A| <= max_thrust / m
//!                           R_d from A and the yaw; R_r, W_r, W_r' of the
//!                           reference (crate::flatness::reference_attitude)
//! attitude P  (att. rate)   W_sp = tilt-prioritized P(q, q_d) + R' R_r W_r
//!                           (crate::tilt_priority)
//! rate PID    (every call)  alpha = R' R_r W_r' + PID(W_sp, W)   (crate::rate_loop)
//!                           M = J alpha + W x J W,  f = m max(A . R e3, min_lift g)
//! ```
//!
//! then the rotor speeds from `[f, M]` through the allocator.
//!
//! # Rates and zero-order holds
//!
//! The controller is called at the rate of its fastest loop, the body-rate
//! loop ([`CascadeRates::base`], e.g. 1 kHz); the attitude loop runs on
//! every `attitude_every`-th call and the position and velocity loops on
//! every `position_every`-th (e.g. 4 and 10: 250 Hz and 100 Hz). Between
//! its runs a loop's output (the attitude set point and specific force; the
//! rate set point and angular-acceleration feed-forward) is held. Each
//! loop's integrator and derivative use its own period. The first call
//! after construction or [`Controller::reset`] runs all three. The time
//! argument is not used: call it at the base rate, as the simulator's
//! controller rate or a firmware's rate-loop interrupt does.
//!
//! # Anti-windup
//!
//! The velocity integrator does not wind up on an axis whose specific force
//! the tilt and thrust limits cut in the direction its error pushes, and the
//! rate integrator not on an axis whose torque the allocator could not
//! deliver in that direction ([`crate::Limits`]: roll/pitch scaled, yaw
//! scaled or clipped, and the sign of demanded minus achieved torque). Both
//! integrators are also clamped.

use crate::allocation::Allocator;
use crate::cascade::{attitude_target, TiltLimits};
use crate::controller::{Command, Controller};
use crate::error::{check_fields, components, positive, ControlError};
use crate::flatness::{frame, reference_attitude, DesiredAttitude};
use crate::pid::{shortfall, Pid3, PidGains, PidNames};
use crate::rate_loop::RateLoop;
use crate::reference::Reference;
use crate::tilt_priority::{quaternion, rate_setpoint, TiltPriorityGains};
use nalgebra::{Matrix3, Vector3};
use quad_model::rotation::rotation;
use quad_model::scalar::{c, Real};
use quad_model::{Params, State, Wrench};

/// The loop rates: the base (rate-loop) rate and the divisors of the
/// slower loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeRates<T> {
    /// Rate at which the controller is called and the rate loop runs, Hz.
    pub base: T,
    /// Calls per attitude-loop run.
    pub attitude_every: u32,
    /// Calls per position- and velocity-loop run.
    pub position_every: u32,
}

impl<T: Real> CascadeRates<T> {
    /// Base rate `base` Hz with the attitude and position loops as close to
    /// `attitude` and `position` Hz as whole divisors allow (at least one
    /// call each, so never faster than the base rate).
    pub fn new(base: T, attitude: T, position: T) -> Self {
        let div = |r: T| -> u32 {
            let d = quad_model::scalar::to_f64(base / r);
            if d.is_finite() && d >= 1.0 {
                // Rounded to the nearest (no `f64::round` without std).
                (d + 0.5).min(f64::from(u32::MAX)) as u32
            } else {
                1
            }
        };
        Self {
            base,
            attitude_every: div(attitude),
            position_every: div(position),
        }
    }

    /// PX4's rates: rate loop at 1 kHz, attitude at 250 Hz, position and
    /// velocity at 100 Hz.
    pub fn px4() -> Self {
        Self::new(c(1000.0), c(250.0), c(100.0))
    }
}

/// Gains and limits of the cascade.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidCascadeGains<T> {
    /// Position gain per world axis, 1/s.
    pub position: Vector3<T>,
    /// Velocity PID per world axis: output in m/s^2 (gains 1/s, 1/s^2 and
    /// dimensionless).
    pub velocity: PidGains<T>,
    /// Largest commanded horizontal speed, climb rate and descent rate, m/s.
    pub max_speed: Vector3<T>,
    /// Tilt limit and smallest vertical specific force.
    pub tilt: TiltLimits<T>,
    /// Largest thrust as a fraction of what the rotors can give, `(0, 1]`.
    pub max_thrust: T,
    /// The attitude loop.
    pub attitude: TiltPriorityGains<T>,
    /// Body-rate PID per body axis: output in rad/s^2 (gains 1/s, 1/s^2
    /// and dimensionless).
    pub rate: PidGains<T>,
}

impl<T: Real> PidCascadeGains<T> {
    /// Defaults after PX4's multicopter parameters, in physical units, for
    /// the Belkheiri and the (hoverable) Beniak airframes alike (the loops
    /// act on accelerations, so mass and inertia drop out):
    ///
    /// - position P `0.95, 0.95, 1.0 1/s` (`MPC_XY_P`, `MPC_Z_P`);
    /// - velocity PID horizontal `kp 1.8 1/s, ki 0.4 1/s^2, kd 0.2`
    ///   (`MPC_XY_VEL_*_ACC`), vertical `4.0, 2.0, 0` (`MPC_Z_VEL_*_ACC`),
    ///   integral at most 3 m/s^2, derivative filtered at 5 Hz; speeds at
    ///   most 12 m/s horizontal, 3 m/s up, 1.5 m/s down;
    /// - tilt at most 45 degrees (`MPC_TILTMAX_AIR`), lift at least 0.1 g,
    ///   thrust at most 90% of the rotors' maximum;
    /// - attitude [`TiltPriorityGains::px4`];
    /// - rate PID roll and pitch `kp 20 1/s, ki 20 1/s^2, kd 0.02`, yaw
    ///   `kp 10, ki 5, kd 0`, integral at most 30 and 10 rad/s^2,
    ///   derivative filtered at 30 Hz. (PX4's rate gains act on normalised
    ///   torque; these are angular accelerations per rate error: a rate
    ///   loop of 20 rad/s under the 6.5 rad/s attitude loop.)
    pub fn px4() -> Self {
        let v = |x: f64, y: f64, z: f64| Vector3::new(c(x), c(y), c(z));
        Self {
            position: v(0.95, 0.95, 1.0),
            velocity: PidGains {
                kp: v(1.8, 1.8, 4.0),
                ki: v(0.4, 0.4, 2.0),
                kd: v(0.2, 0.2, 0.0),
                integral_limit: v(3.0, 3.0, 3.0),
                derivative_cutoff: c(5.0),
            },
            max_speed: v(12.0, 3.0, 1.5),
            tilt: TiltLimits {
                max_tilt: c(core::f64::consts::FRAC_PI_4),
                min_lift: c(0.1),
            },
            max_thrust: c(0.9),
            attitude: TiltPriorityGains::px4(),
            rate: PidGains {
                kp: v(20.0, 20.0, 10.0),
                ki: v(20.0, 20.0, 5.0),
                kd: v(0.02, 0.02, 0.0),
                integral_limit: v(30.0, 30.0, 10.0),
                derivative_cutoff: c(30.0),
            },
        }
    }

    /// Checks every gain and limit: the PIDs, the attitude loop, then
    /// `position` and `max_speed` (finite, positive), `tilt.max_tilt` in
    /// `(0, 1.5)` rad, `tilt.min_lift` and `max_thrust` in `(0, 1]`.
    ///
    /// # Errors
    /// [`ControlError::Parameter`] naming the first bad number and its
    /// value (as [`PidGains::validate`] and
    /// [`TiltPriorityGains::validate`] name theirs).
    pub fn validate(&self) -> Result<(), ControlError> {
        self.velocity.validate(&PidNames::VELOCITY)?;
        self.rate.validate(&PidNames::RATE)?;
        self.attitude.validate()?;
        const POSITION: [&str; 3] = ["position.x", "position.y", "position.z"];
        const SPEED: [&str; 3] = ["max_speed.x", "max_speed.y", "max_speed.z"];
        check_fields(&components(&POSITION, &self.position), positive)?;
        check_fields(&components(&SPEED, &self.max_speed), positive)?;
        check_fields(&[("tilt.max_tilt", self.tilt.max_tilt)], |x| {
            positive(x) && x < c(1.5)
        })?;
        let fraction = |x: T| positive(x) && x <= T::one();
        check_fields(
            &[
                ("tilt.min_lift", self.tilt.min_lift),
                ("max_thrust", self.max_thrust),
            ],
            fraction,
        )?;
        Ok(())
    }
}

/// What the slower loops hold between their runs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Held<T> {
    /// Specific force after the limits (world), m/s^2.
    force: Vector3<T>,
    /// Attitude set point `R_d`.
    desired: Matrix3<T>,
    /// The reference's attitude, rates and angular acceleration.
    feed_forward: DesiredAttitude<T>,
    /// Body-rate set point, rad/s.
    rate: Vector3<T>,
    /// Angular-acceleration feed-forward in the body frame, rad/s^2.
    alpha_ff: Vector3<T>,
}

/// The P/PID cascade controller.
#[derive(Clone, Copy, Debug)]
pub struct PidCascade<T> {
    gains: PidCascadeGains<T>,
    rates: CascadeRates<T>,
    mass: T,
    gravity: T,
    /// Largest specific force the thrust limit allows, m/s^2.
    max_force: T,
    allocator: Allocator<T>,
    velocity: Pid3<T>,
    rate: RateLoop<T>,
    held: Held<T>,
    /// Calls until the attitude and position loops run again.
    attitude_in: u32,
    position_in: u32,
}

impl<T: Real> PidCascade<T> {
    /// The cascade for the airframe `params` believes in, called at
    /// `rates.base`.
    ///
    /// # Errors
    /// As [`PidCascadeGains::validate`]; [`ControlError::Parameter`] for a
    /// base rate that is not positive and finite or a divisor of zero.
    pub fn new(
        params: &Params<T>,
        gains: &PidCascadeGains<T>,
        rates: &CascadeRates<T>,
    ) -> Result<Self, ControlError> {
        gains.validate()?;
        check_fields(&[("base", rates.base)], positive)?;
        let every = [
            ("attitude_every", rates.attitude_every),
            ("position_every", rates.position_every),
        ];
        if let Some(&(name, _)) = every.iter().find(|&&(_, n)| n == 0) {
            return Err(ControlError::Parameter { name, value: 0.0 });
        }
        let w = params.speed_max();
        let max_total = params.mixer().wrench(&w).thrust;
        let g = params.gravity();
        Ok(Self {
            gains: *gains,
            rates: *rates,
            mass: params.mass(),
            gravity: g,
            max_force: gains.max_thrust * max_total / params.mass(),
            allocator: Allocator::new(params),
            velocity: Pid3::default(),
            rate: RateLoop::new(params.inertia(), &gains.rate)?,
            held: Held {
                force: Vector3::new(T::zero(), T::zero(), g),
                desired: Matrix3::identity(),
                feed_forward: DesiredAttitude {
                    rotation: Matrix3::identity(),
                    rate: Vector3::zeros(),
                    acceleration: Vector3::zeros(),
                    degenerate: false,
                },
                rate: Vector3::zeros(),
                alpha_ff: Vector3::zeros(),
            },
            attitude_in: 0,
            position_in: 0,
        })
    }

    /// The loop rates.
    pub fn rates(&self) -> &CascadeRates<T> {
        &self.rates
    }

    /// The held attitude set point `R_d` (body to world).
    pub fn attitude_setpoint(&self) -> &Matrix3<T> {
        &self.held.desired
    }

    /// The held body-rate set point, rad/s.
    pub fn rate_setpoint(&self) -> &Vector3<T> {
        &self.held.rate
    }

    /// The integral terms of the velocity loop (m/s^2, world) and of the
    /// rate loop (rad/s^2, body).
    pub fn integrals(&self) -> (Vector3<T>, Vector3<T>) {
        (*self.velocity.integral(), *self.rate.integral())
    }

    /// The position and velocity loops: the limited specific force and the
    /// attitude it implies, held until their next run.
    fn position_loop(&mut self, x: &State<T>, r: &Reference<T>, rot: &Matrix3<T>, dt: T) {
        let g = &self.gains;
        let ms = &g.max_speed;
        let mut v_sp = g.position.component_mul(&(r.position - x.position)) + r.velocity;
        let h = v_sp.xy().norm();
        if h > ms.x {
            let s = ms.x / h;
            v_sp.x *= s;
            v_sp.y *= s;
        }
        v_sp.z = v_sp.z.clamp(-ms.z, ms.y);
        let a_sp = self
            .velocity
            .output(&g.velocity, &v_sp, &x.velocity, &r.acceleration, dt);
        let mut a = attitude_target(&a_sp, self.gravity, r.yaw, &g.tilt).specific_force;
        let n = a.norm();
        if n > self.max_force {
            // Vertical first, as PX4 does: what is left goes sideways.
            a.z = a.z.min(self.max_force);
            let room = (self.max_force * self.max_force - a.z * a.z)
                .max(T::zero())
                .sqrt();
            let hz = a.xy().norm();
            if hz > room {
                a.x *= room / hz;
                a.y *= room / hz;
            }
        }
        let mut unlimited = a_sp;
        unlimited.z += self.gravity;
        let cut = shortfall(&unlimited, &a, c(1e-9));
        self.velocity
            .integrate(&g.velocity, &v_sp, &x.velocity, &cut, dt);
        self.held.force = a;
        self.held.desired = frame(&a, r.yaw, rot).0;
        self.held.feed_forward = reference_attitude(r, self.gravity, rot);
    }

    /// The attitude loop: the rate set point and the angular-acceleration
    /// feed-forward, held until its next run.
    fn attitude_loop(&mut self, rot: &Matrix3<T>) {
        let ff = &self.held.feed_forward;
        let rt_rr = rot.transpose() * ff.rotation;
        let w_ff = rt_rr * ff.rate;
        let (q, qd) = (quaternion(rot), quaternion(&self.held.desired));
        self.held.rate = rate_setpoint(&self.gains.attitude, &q, &qd, &w_ff);
        self.held.alpha_ff = rt_rr * ff.acceleration;
    }
}

impl<T: Real> Controller<T> for PidCascade<T> {
    fn update(
        &mut self,
        _t: T,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Command<T>, ControlError> {
        if !state.is_finite() {
            return Err(ControlError::NonFinite { what: "state" });
        }
        if !reference.is_finite() {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        let dt = T::one() / self.rates.base;
        let rot = rotation(state.roll(), state.pitch(), state.yaw());
        if self.position_in == 0 {
            let every = self.rates.position_every;
            self.position_loop(state, reference, &rot, dt * c(f64::from(every)));
            self.position_in = every;
        }
        if self.attitude_in == 0 {
            self.attitude_loop(&rot);
            self.attitude_in = self.rates.attitude_every;
        }
        self.position_in -= 1;
        self.attitude_in -= 1;

        let w = state.rates;
        let (rate_sp, alpha_ff) = (self.held.rate, self.held.alpha_ff);
        let torque = self.rate.torque(&rate_sp, &w, &alpha_ff, dt);
        let lift = self.gains.tilt.min_lift * self.gravity;
        let thrust = self.mass * self.held.force.dot(&rot.column(2)).max(lift);
        let wrench = Wrench { thrust, torque };
        if !wrench.is_finite() {
            return Err(ControlError::Solver {
                reason: "PID cascade produced a non-finite wrench",
            });
        }
        let alloc = self.allocator.allocate(&wrench)?;
        self.rate.integrate(&rate_sp, &w, &torque, &alloc, dt);
        Ok(Command::from_allocation(wrench, &alloc))
    }

    fn name(&self) -> &'static str {
        "pid-cascade"
    }

    fn reset(&mut self) {
        self.velocity.reset();
        self.rate.reset();
        self.attitude_in = 0;
        self.position_in = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cascade(p: &Params<f64>) -> PidCascade<f64> {
        PidCascade::new(p, &PidCascadeGains::px4(), &CascadeRates::px4()).unwrap()
    }

    #[test]
    fn hover_at_the_reference_is_hover_thrust_and_no_torque() {
        for p in [Params::belkheiri2012(), Params::beniak2016_hoverable()] {
            let mut c = cascade(&p);
            let x = State::at_rest(Vector3::new(0.5, 0.0, 2.0), 0.3);
            let r = Reference::hover_at(x.position, 0.3);
            for _ in 0..25 {
                let cmd = c.update(0.0, &x, &r).unwrap();
                assert!((cmd.wrench.thrust - p.mass() * p.gravity()).abs() < 1e-9);
                assert!(cmd.wrench.torque.norm() < 1e-9, "{:?}", cmd.wrench);
            }
        }
    }

    /// GIVEN the PX4 rates (1 kHz, 250 Hz, 100 Hz) WHEN the reference moves
    /// at every call THEN the attitude set point changes only on every
    /// tenth call and the rate set point only on every fourth.
    #[test]
    fn slower_loops_hold_their_outputs_between_runs() {
        let p = Params::belkheiri2012();
        let mut c = cascade(&p);
        assert_eq!(
            (c.rates().attitude_every, c.rates().position_every),
            (4, 10)
        );
        let x = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
        let (mut att, mut rate) = (*c.attitude_setpoint(), *c.rate_setpoint());
        for k in 0..40 {
            let r = Reference::hover_at(Vector3::new(0.01 * k as f64, 0.0, 2.0), 0.0);
            c.update(0.0, &x, &r).unwrap();
            assert_eq!(
                *c.attitude_setpoint() != att,
                k % 10 == 0 && k > 0,
                "call {k}"
            );
            if k % 4 != 0 {
                assert_eq!(*c.rate_setpoint(), rate, "call {k}");
            }
            att = *c.attitude_setpoint();
            rate = *c.rate_setpoint();
        }
        // After a reset all loops run on the next call.
        c.reset();
        let r = Reference::hover_at(Vector3::new(-1.0, 0.0, 2.0), 0.0);
        c.update(0.0, &x, &r).unwrap();
        assert_ne!(*c.attitude_setpoint(), att);
    }

    /// GIVEN level flight and a heading error only WHEN the cascade runs
    /// THEN it commands no roll or pitch torque.
    #[test]
    fn a_pure_yaw_error_gives_no_roll_or_pitch_torque() {
        let p = Params::belkheiri2012();
        let mut c = cascade(&p);
        let x = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
        let r = Reference::hover_at(x.position, 1.0);
        for _ in 0..20 {
            let cmd = c.update(0.0, &x, &r).unwrap();
            assert!(cmd.wrench.torque.xy().norm() < 1e-12, "{:?}", cmd.wrench);
            assert!(cmd.wrench.torque.z > 0.0);
        }
    }

    /// GIVEN a rate error the rotors cannot answer in full WHEN it persists
    /// THEN the roll integrator does not wind up, while without saturation
    /// it does.
    #[test]
    fn the_rate_integrator_does_not_wind_up_against_the_allocator() {
        let p = Params::belkheiri2012();
        let r = Reference::hover_at(Vector3::new(0.0, 0.0, 2.0), 0.0);
        let mut x = State::at_rest(r.position, 0.0);
        let mut c = cascade(&p);
        // Spinning at 3 rad/s against a zero rate set point: roll/pitch
        // torque saturates (the allocator scales it).
        x.rates = Vector3::new(-30.0, 0.0, 0.0);
        for _ in 0..200 {
            let cmd = c.update(0.0, &x, &r).unwrap();
            assert!(cmd.limits.roll_pitch_scaled);
        }
        assert_eq!(c.integrals().1.x, 0.0);
        let mut c = cascade(&p);
        x.rates = Vector3::new(-0.5, 0.0, 0.0);
        for _ in 0..200 {
            let cmd = c.update(0.0, &x, &r).unwrap();
            assert!(!cmd.limits.roll_pitch_scaled);
        }
        assert!(c.integrals().1.x > 0.5, "{:?}", c.integrals());
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let p = Params::belkheiri2012();
        let mut c = cascade(&p);
        let r = Reference::<f64>::default();
        let mut x = State::default();
        x.velocity.y = f64::NAN;
        assert_eq!(
            c.update(0.0, &x, &r),
            Err(ControlError::NonFinite { what: "state" })
        );
        let bad = Reference::default().with_snap(Vector3::new(f64::INFINITY, 0.0, 0.0));
        assert_eq!(
            c.update(0.0, &State::default(), &bad),
            Err(ControlError::NonFinite { what: "reference" })
        );
        let x = State {
            rates: Vector3::new(1e200, 0.0, 1e200),
            ..State::default()
        };
        assert!(matches!(
            c.update(0.0, &x, &r),
            Err(ControlError::Solver { .. })
        ));
        let mut g = PidCascadeGains::px4();
        g.max_thrust = 1.5;
        assert!(PidCascade::new(&p, &g, &CascadeRates::px4()).is_err());
        let rates = CascadeRates {
            base: 1000.0,
            attitude_every: 0,
            position_every: 1,
        };
        assert!(PidCascade::new(&p, &PidCascadeGains::px4(), &rates).is_err());
        let rates = CascadeRates::new(f64::NAN, 250.0, 100.0);
        assert!(PidCascade::new(&p, &PidCascadeGains::px4(), &rates).is_err());
    }

    #[test]
    fn divisors_round_to_the_nearest_and_never_go_below_one() {
        let r = CascadeRates::<f64>::new(200.0, 250.0, 100.0);
        assert_eq!((r.attitude_every, r.position_every), (1, 2));
        let r = CascadeRates::<f32>::new(500.0, 250.0, 50.0);
        assert_eq!((r.attitude_every, r.position_every), (2, 10));
    }
}
