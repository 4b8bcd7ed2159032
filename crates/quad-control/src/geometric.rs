//! Geometric tracking control on SE(3): Lee, Leok and McClamroch,
//! "Geometric tracking control of a quadrotor UAV on SE(3)", 49th IEEE
//! Conference on Decision and Control (CDC), 2010, pp. 5420-5425,
//! doi:10.1109/CDC.2010.5717652.
//!
//! The law, in our z-up world frame (the paper's is z down, so its
//! `-m g e3` is our `+m g e3`), with the errors of the paper's section III:
//!
//! ```text
//! e_x = x - x_d,   e_v = v - v_d
//! A   = -k_x e_x - k_v e_v + a_d + g e3           (specific force, m/s^2)
//! f   = m A . R e3                                 (thrust)
//! R_d = [b1 b2 b3] from b3 = A / |A| and the heading psi_d
//! e_R = 1/2 vee(R_d' R - R' R_d)                   (eq. 10)
//! e_W = W - R' R_r W_r                             (eq. 11)
//! M   = J (-k_R e_R - k_W e_W - hat(W) R' R_r W_r + R' R_r W_r') + W x J W
//! ```
//!
//! where `R_r, W_r, W_r'` are the attitude, rates and angular acceleration
//! the reference implies: the flatness map of `a_d + g e3` with its jerk
//! and snap and the yaw rate and acceleration
//! ([`crate::flatness::reference_attitude`]). The paper writes `R_d, W_d,
//! W_d'` there and assumes them known; at zero tracking error `R_r = R_d`
//! and the two are the same.
//!
//! then the rotor speeds from the wrench `[f, M]` through the allocator.
//! `R` is built from the Euler angles of the measured [`State`] by
//! [`quad_model::rotation::rotation`], which is a rotation at every
//! attitude (upside down included); the law itself never uses the angles.
//!
//! # Departures from the paper, and why
//!
//! - **Gains per axis, normalised.** The paper has scalar gains in force and
//!   torque units (`-k_x e_x`, `-k_R e_R`); here `k_x, k_v` are per world
//!   axis and divided by the mass, `k_R, k_W` per body axis and divided by
//!   the inertia (`M = J(-k_R e_R ...)`), so one set of gains means the same
//!   closed-loop bandwidth on any airframe, and yaw (the weak axis) can be
//!   slower than roll and pitch. With a diagonal `J`, `k_R,i J_ii` equal on
//!   all axes and `k_x` equal on all axes, the law is exactly the paper's;
//!   with uniform `k_R, k_W` (and [`GeometricGains::paper`]) it is exactly
//!   rotorpy's `SE3Control`
//!   (`u2 = J(-kp_att e_R - kd_att e_W) + W x J W`), which also drops the
//!   angular-velocity feed-forward (it uses `[0, 0, yaw_dot]` as a body
//!   rate): the two coincide for references without jerk, snap or yaw rate.
//!   The paper's stability proof (its Propositions) is for the scalar gains.
//! - **Large attitude errors** ([`AttitudeError::Saturated`], the default).
//!   `|e_R| = sin(theta)` for an error rotation of angle `theta`: it falls
//!   back to zero at `theta = pi`, so from upside down (the paper's region
//!   of attraction excludes `Psi = 2`) the paper's law gives almost no
//!   torque and the vehicle falls while it slowly turns over. Beyond a
//!   quarter turn (`tr(R_d' R) < 1`) the saturated error is the unit axis of
//!   the error rotation instead (from its quaternion, well defined at
//!   `theta = pi`): `|e_R| = sin(theta)` up to 90 degrees and 1 beyond,
//!   continuous with a continuous first derivative in `theta` at 90
//!   degrees, and the same as the paper's below it. [`AttitudeError::Paper`]
//!   is the published `e_R` everywhere.
//! - **A floor on the lift** ([`GeometricGains::min_lift`], default 0.1).
//!   The paper's `A` may point downwards whenever the feedback asks for
//!   more downward acceleration than gravity gives, and the law then turns
//!   the vehicle over to push down. A vehicle that lags above a steep
//!   descent (rotors at their lower speed limit, Beniak's eight as
//!   published) would flip. So the feedback may not bring the vertical
//!   specific force below `min_lift g`, unless the reference's own
//!   `(a_d + g e3)_z` is lower (a flip), and then not below that:
//!   `A_z >= min(min_lift g, (a_d + g e3)_z)`. `None` is the paper's law.
//! - The rotors' gyroscopic torque `W x h e3` is not cancelled (the paper's
//!   model has none); the allocator's limits may deliver less than `[f, M]`
//!   ([`crate::Command::achieved`]).
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::geometric::{Geometric, GeometricGains};
//! use quad_control::{Controller, Reference};
//! use quad_model::{Params, State};
//!
//! let p = Params::<f64>::belkheiri2012();
//! let mut lee = Geometric::new(&p, &GeometricGains::belkheiri())?;
//! // Upside down at rest, at the set point: full roll torque to turn over.
//! let mut x = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
//! x.euler[0] = core::f64::consts::PI;
//! let r = Reference::hover_at(x.position, 0.0);
//! let cmd = lee.update(0.0, &x, &r)?;
//! assert!(cmd.wrench.torque.x.abs() > 1.0);
//! // Level at the set point: hover thrust, no torque.
//! let cmd = lee.update(0.0, &State::at_rest(x.position, 0.0), &r)?;
//! assert!((cmd.wrench.thrust - 9.81).abs() < 1e-12 && cmd.wrench.torque.norm() < 1e-12);
//! # Ok::<(), quad_control::ControlError>(())
//! ```

use crate::allocation::Allocator;
use crate::controller::{Command, Controller};
use crate::error::ControlError;
use crate::flatness::{frame, reference_attitude, vee_skew, DesiredAttitude};
use crate::reference::Reference;
use crate::setpoint::Ctbr;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use quad_model::rotation::rotation;
use quad_model::scalar::{all_finite, c, Real};
use quad_model::{Params, State, Wrench};

/// Which attitude error the law uses (see the [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AttitudeError {
    /// `e_R = 1/2 vee(R_d' R - R' R_d)` everywhere (the paper's eq. 10).
    Paper,
    /// The paper's `e_R` up to a quarter turn of error, the unit axis of the
    /// error rotation beyond: full torque at any error.
    #[default]
    Saturated,
}

/// Gains of the geometric controller, each per axis and normalised (see
/// the [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricGains<T> {
    /// Position gain per world axis, 1/s^2 (`k_x / m` of the paper).
    pub kx: Vector3<T>,
    /// Velocity gain per world axis, 1/s (`k_v / m`).
    pub kv: Vector3<T>,
    /// Attitude gain per body axis, 1/s^2 (`J^-1 k_R`).
    pub kr: Vector3<T>,
    /// Angular-rate gain per body axis, 1/s (`J^-1 k_W`).
    pub kw: Vector3<T>,
    /// The attitude error.
    pub attitude_error: AttitudeError,
    /// Floor on the vertical specific force the feedback may ask for, as
    /// a fraction of `g` (see the [module documentation](self)); `None`
    /// for none (the paper's law).
    pub min_lift: Option<T>,
}

impl<T: Real> GeometricGains<T> {
    /// Gains `kx`, `kv`, `kr`, `kw` with the [`AttitudeError::Saturated`]
    /// error and a lift floor of 0.1 g.
    pub fn new(kx: Vector3<T>, kv: Vector3<T>, kr: Vector3<T>, kw: Vector3<T>) -> Self {
        Self {
            kx,
            kv,
            kr,
            kw,
            attitude_error: AttitudeError::Saturated,
            min_lift: Some(c(0.1)),
        }
    }

    /// Gains for an agile airframe such as Belkheiri's (roll and pitch
    /// acceleration up to 257 rad/s^2 at hover thrust): horizontal position
    /// `kx = 6.25 1/s^2`, `kv = 4.5 1/s` (natural frequency 2.5 rad/s,
    /// damping 0.9), vertical `kx = 16`, `kv = 7.2` (4 rad/s, 0.9); roll
    /// and pitch `kr = 400 1/s^2`, `kw = 36 1/s` (20 rad/s, 0.9: five times
    /// the vertical loop; a unit error asks for 400 rad/s^2, more than the
    /// rotors give, so a large error turns the vehicle at its torque
    /// limit); yaw `kr = 64`, `kw = 14.4` (8 rad/s, 0.9; yaw torque is
    /// rotor drag, 52 rad/s^2 at most).
    pub fn belkheiri() -> Self {
        let v = |x: f64, z: f64| Vector3::new(c(x), c(x), c(z));
        Self::new(v(6.25, 16.0), v(4.5, 7.2), v(400.0, 64.0), v(36.0, 14.4))
    }

    /// Gains for a sluggish airframe such as Beniak's (the hoverable
    /// variant gives only 31 rad/s^2 of roll and pitch acceleration and
    /// 41 of yaw at hover thrust, an eighth of Belkheiri's): roll and
    /// pitch `kr = 36`, `kw = 10.8` (6 rad/s, 0.9), yaw `kr = 16`,
    /// `kw = 7.2` (4 rad/s, 0.9), so that an error of 0.8 rad is still
    /// inside the torque the rotors give; horizontal position `kx = 2.25`,
    /// `kv = 2.7` (1.5 rad/s, 0.9) and vertical `kx = 6.25`, `kv = 4.5`
    /// (2.5 rad/s, 0.9), a quarter and under half of the attitude loop.
    /// With the agile gains the attitude loop saturates at 4 degrees of
    /// error, and on Beniak's eight the allocator's priority of torque over
    /// thrust then climbs the vehicle away from the descent.
    pub fn beniak() -> Self {
        let v = |x: f64, z: f64| Vector3::new(c(x), c(x), c(z));
        Self::new(v(2.25, 6.25), v(2.7, 4.5), v(36.0, 16.0), v(10.8, 7.2))
    }

    /// These gains with another attitude error.
    #[must_use]
    pub fn with_attitude_error(mut self, e: AttitudeError) -> Self {
        self.attitude_error = e;
        self
    }

    /// These gains with another lift floor (`None`: the paper's law).
    #[must_use]
    pub fn with_min_lift(mut self, min_lift: Option<T>) -> Self {
        self.min_lift = min_lift;
        self
    }

    /// The paper's law: its attitude error and no lift floor.
    #[must_use]
    pub fn paper(self) -> Self {
        self.with_attitude_error(AttitudeError::Paper)
            .with_min_lift(None)
    }

    /// Checks that every gain is finite and positive, and the lift floor
    /// in `[0, 1]`.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for NaN or infinity,
    /// [`ControlError::Config`] for a gain that is not positive.
    pub fn validate(&self) -> Result<(), ControlError> {
        let all = [self.kx, self.kv, self.kr, self.kw];
        if all.iter().any(|g| !all_finite(g)) {
            return Err(ControlError::NonFinite { what: "gains" });
        }
        if all.iter().any(|g| g.iter().any(|&k| !(k > T::zero()))) {
            return Err(ControlError::Config {
                reason: "geometric gains must be positive",
            });
        }
        match self.min_lift {
            Some(l) if !l.is_finite() => Err(ControlError::NonFinite { what: "min_lift" }),
            Some(l) if !(l >= T::zero() && l <= T::one()) => Err(ControlError::Config {
                reason: "min_lift must be in [0, 1]",
            }),
            _ => Ok(()),
        }
    }
}

/// The terms of one evaluation of the law, before allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricTerms<T> {
    /// The wrench `[f, M]` the law asks for.
    pub wrench: Wrench<T>,
    /// The specific force `A`, world frame, m/s^2.
    pub specific_force: Vector3<T>,
    /// The measured attitude `R`.
    pub rotation: Matrix3<T>,
    /// The desired attitude `R_d` (of `A`).
    pub desired: Matrix3<T>,
    /// The reference's attitude, rates and angular acceleration (the
    /// feed-forward).
    pub feed_forward: DesiredAttitude<T>,
    /// The attitude error `e_R` actually used.
    pub e_r: Vector3<T>,
    /// The angular-rate error `e_W`, rad/s.
    pub e_w: Vector3<T>,
}

/// The geometric SE(3) tracking controller. The law holds no memory
/// between updates; the struct keeps the last update's terms, of which
/// [`Controller::ctbr`] forms the CTBR set point when asked (an update
/// flown through rotor speeds does not pay for it).
#[derive(Clone, Copy, Debug)]
pub struct Geometric<T> {
    gains: GeometricGains<T>,
    mass: T,
    gravity: T,
    inertia: Matrix3<T>,
    allocator: Allocator<T>,
    /// The last update's terms and body rates (`None` before the first
    /// update, after a reset and after a failed update).
    last: Option<(GeometricTerms<T>, Vector3<T>)>,
}

impl<T: Real> Geometric<T> {
    /// The controller for the airframe `params` believes in.
    ///
    /// # Errors
    /// As [`GeometricGains::validate`].
    pub fn new(params: &Params<T>, gains: &GeometricGains<T>) -> Result<Self, ControlError> {
        gains.validate()?;
        Ok(Self {
            gains: *gains,
            mass: params.mass(),
            gravity: params.gravity(),
            inertia: *params.inertia(),
            allocator: Allocator::new(params),
            last: None,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &GeometricGains<T> {
        &self.gains
    }

    /// Evaluates the law at `state` for `reference` (no allocation).
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for a state or reference with NaN or
    /// infinity; [`ControlError::Solver`] if the wrench overflowed.
    pub fn terms(
        &self,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<GeometricTerms<T>, ControlError> {
        if !state.is_finite() {
            return Err(ControlError::NonFinite { what: "state" });
        }
        if !reference.is_finite() {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        let g = &self.gains;
        let r = rotation(state.roll(), state.pitch(), state.yaw());
        let e_x = state.position - reference.position;
        let e_v = state.velocity - reference.velocity;
        let mut a = reference.acceleration - g.kx.component_mul(&e_x) - g.kv.component_mul(&e_v);
        a.z += self.gravity;
        if let Some(lift) = g.min_lift {
            let own = reference.acceleration.z + self.gravity;
            a.z = a.z.max((lift * self.gravity).min(own));
        }
        let (desired, _) = frame(&a, reference.yaw, &r);
        let ff = reference_attitude(reference, self.gravity, &r);
        let thrust = self.mass * a.dot(&r.column(2));
        let e_r = attitude_error(&(desired.transpose() * r), g.attitude_error);
        let rt_rr = r.transpose() * ff.rotation;
        let w_d = rt_rr * ff.rate;
        let w = state.rates;
        let e_w = w - w_d;
        let alpha = -g.kr.component_mul(&e_r) - g.kw.component_mul(&e_w) - w.cross(&w_d)
            + rt_rr * ff.acceleration;
        let torque = self.inertia * alpha + w.cross(&(self.inertia * w));
        let wrench = Wrench { thrust, torque };
        if !wrench.is_finite() {
            return Err(ControlError::Solver {
                reason: "geometric control produced a non-finite wrench",
            });
        }
        Ok(GeometricTerms {
            wrench,
            specific_force: a,
            rotation: r,
            desired,
            feed_forward: ff,
            e_r,
            e_w,
        })
    }
}

impl<T: Real> Geometric<T> {
    /// The law as collective thrust and body rates: the thrust `f` of
    /// [`Geometric::terms`] and the rate set point of its attitude loop
    /// ([`Geometric::ctbr_of`] those terms).
    ///
    /// # Errors
    /// As [`Geometric::terms`] and [`Geometric::ctbr_of`].
    pub fn ctbr(
        &self,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Ctbr<T>, ControlError> {
        self.ctbr_of(&self.terms(state, reference)?, &state.rates)
    }

    /// The CTBR set point of the law's `terms`, evaluated at body rates
    /// `rates` (those of the state the terms are of).
    ///
    /// The law's angular acceleration is a rate loop of gain `k_W` around
    /// an attitude loop of gain `k_R / k_W`:
    ///
    /// ```text
    /// alpha = -k_R e_R - k_W (W - W_d) + W_d'_body
    ///       = k_W (W_sp - W) + W_d'_body,   W_sp = W_d - (k_R / k_W) e_R
    /// W_d'_body = d/dt (R' R_r W_r) = -W x W_d + R' R_r W_r'
    /// ```
    ///
    /// (per body axis, `/` component-wise), so the set point is `W_sp` and
    /// its rate of change the feed-forward `W_d'_body`: an autopilot's rate
    /// loop closes `W_sp` on the gyro at its own rate, and between outer
    /// updates only the attitude error is held, not the torque it asks
    /// for. This is the body-rate output of Mellinger and Kumar's and
    /// Lee's SE(3) laws on PX4 offboard and Crazyflie (rate feed-forward
    /// from the reference's jerk, [`crate::flatness`], plus a P term on the
    /// attitude error).
    ///
    /// # Errors
    /// [`ControlError::Solver`] for rates or an acceleration that are not
    /// finite.
    pub fn ctbr_of(
        &self,
        terms: &GeometricTerms<T>,
        rates: &Vector3<T>,
    ) -> Result<Ctbr<T>, ControlError> {
        let (t, g, w) = (terms, &self.gains, *rates);
        let r = &t.rotation;
        let w_d = w - t.e_w;
        let rt_rr = r.transpose() * t.feed_forward.rotation;
        let acceleration = rt_rr * t.feed_forward.acceleration - w.cross(&w_d);
        let rates = w_d - g.kr.component_div(&g.kw).component_mul(&t.e_r);
        // Rotors that only push: a thrust the law asks below zero (the body
        // upside down) is none, as the allocator makes it flown directly.
        let thrust = t.wrench.thrust.max(T::zero());
        if !(all_finite(&rates) && all_finite(&acceleration)) {
            return Err(ControlError::Solver {
                reason: "geometric control produced non-finite body rates",
            });
        }
        Ok(Ctbr {
            thrust,
            rates,
            acceleration,
        })
    }
}

/// The attitude error of the error rotation `e = R_d' R`: the paper's
/// `1/2 vee(e - e')` (`sin(theta)` times the axis), or for
/// [`AttitudeError::Saturated`] beyond a quarter turn (`tr(e) < 1`) the
/// unit axis, signed so that the rotation angle is at most `pi`.
pub fn attitude_error<T: Real>(e: &Matrix3<T>, kind: AttitudeError) -> Vector3<T> {
    let paper = vee_skew(e);
    if kind == AttitudeError::Paper || e.trace() >= T::one() {
        return paper;
    }
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*e));
    let mut axis = q.imag();
    if q.w < T::zero() {
        axis = -axis;
    }
    // |imag| = sin(theta / 2) >= sin(pi / 4) here.
    axis / axis.norm()
}

impl<T: Real> Controller<T> for Geometric<T> {
    fn update(
        &mut self,
        _t: T,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Command<T>, ControlError> {
        self.last = None;
        let terms = self.terms(state, reference)?;
        let alloc = self.allocator.allocate(&terms.wrench)?;
        self.last = Some((terms, state.rates));
        Ok(Command::from_allocation(terms.wrench, &alloc))
    }

    fn name(&self) -> &'static str {
        "geometric"
    }

    /// [`Geometric::ctbr_of`] the last update's terms.
    fn ctbr(&self) -> Option<Result<Ctbr<T>, ControlError>> {
        self.last.as_ref().map(|(t, w)| self.ctbr_of(t, w))
    }

    fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn lee() -> Geometric<f64> {
        Geometric::new(&Params::belkheiri2012(), &GeometricGains::belkheiri()).unwrap()
    }

    #[test]
    fn hover_at_the_reference_is_hover_thrust_and_no_torque() {
        let p = Params::<f64>::beniak2016_hoverable();
        let mut c = Geometric::new(&p, &GeometricGains::belkheiri()).unwrap();
        let x = State::at_rest(Vector3::new(1.0, -2.0, 3.0), 0.4);
        let r = Reference::hover_at(x.position, 0.4);
        let cmd = c.update(0.0, &x, &r).unwrap();
        assert!((cmd.wrench.thrust - p.mass() * p.gravity()).abs() < 1e-12);
        assert!(cmd.wrench.torque.norm() < 1e-12);
        assert!((cmd.achieved.thrust - cmd.wrench.thrust).abs() < 1e-9);
        assert!(!cmd.limits.any());
    }

    #[test]
    fn attitude_error_is_zero_at_the_desired_attitude() {
        // Tilted, moving, on a curved reference: at R = R_d and W = W_d
        // both errors vanish, whatever the attitude.
        let c = lee();
        let r = Reference::new(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 0.5, 0.0),
            Vector3::new(3.0, -2.0, 1.0),
            0.3,
        )
        .with_jerk(Vector3::new(1.0, 2.0, -1.0))
        .with_yaw_rate(0.5);
        let mut x = State::at_rest(r.position, 0.0);
        x.velocity = r.velocity;
        let t = c.terms(&x, &r).unwrap();
        let rd = t.desired;
        // Euler angles of R_d (Z-Y-X), then the state at R_d with W = W_d.
        x.euler = Vector3::new(
            rd[(2, 1)].atan2(rd[(2, 2)]),
            (-rd[(2, 0)]).asin(),
            rd[(1, 0)].atan2(rd[(0, 0)]),
        );
        x.rates = t.feed_forward.rate;
        let t = c.terms(&x, &r).unwrap();
        assert!(t.e_r.norm() < 1e-14 && t.e_w.norm() < 1e-14, "{t:?}");
        // Thrust is the specific force times the mass (along b3 = R e3).
        assert!((t.wrench.thrust - t.specific_force.norm()).abs() < 1e-12);
    }

    #[test]
    fn paper_error_is_sin_theta_and_saturated_is_unit_beyond_a_quarter_turn() {
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        for k in 1..40 {
            let theta = PI * k as f64 / 40.0;
            let e =
                *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), theta).matrix();
            let paper = attitude_error(&e, AttitudeError::Paper);
            assert!((paper - axis * theta.sin()).norm() < 1e-14);
            let sat = attitude_error(&e, AttitudeError::Saturated);
            let want = if theta <= PI / 2.0 { theta.sin() } else { 1.0 };
            assert!((sat - axis * want).norm() < 1e-12, "{theta}: {sat}");
        }
        // Exactly upside down: the paper gives nothing, the saturated error
        // a unit axis along roll.
        let e = rotation(PI, 0.0, 0.0);
        assert!(attitude_error(&e, AttitudeError::Paper).norm() < 1e-15);
        let s = attitude_error(&e, AttitudeError::Saturated);
        assert!((s.x.abs() - 1.0).abs() < 1e-15 && s.y == 0.0 && s.z == 0.0);
    }

    /// GIVEN the vehicle 2 m above its set point WHEN the feedback asks for
    /// more than gravity's downward acceleration THEN the floor keeps 0.1 g
    /// of lift (the paper's law asks for negative thrust), except where the
    /// reference itself asks for less (a flip).
    #[test]
    fn the_lift_floor_keeps_the_thrust_axis_up() {
        let p = Params::<f64>::belkheiri2012();
        let x = State::at_rest(Vector3::new(0.0, 0.0, 3.0), 0.0);
        let r = Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.0);
        let floor = lee().terms(&x, &r).unwrap();
        assert!((floor.specific_force.z - 0.981).abs() < 1e-12);
        assert!((floor.wrench.thrust - 0.981).abs() < 1e-12);
        let paper = Geometric::new(&p, &GeometricGains::belkheiri().paper()).unwrap();
        let t = paper.terms(&x, &r).unwrap();
        assert!((t.specific_force.z - (9.81 - 32.0)).abs() < 1e-12);
        assert!(t.wrench.thrust < 0.0);
        // The reference falls faster than gravity (inverted, thrusting
        // down): the floor is the reference's own vertical specific force.
        let r = r.with_acceleration(Vector3::new(0.0, 0.0, -15.0));
        let t = lee().terms(&x, &r).unwrap();
        assert!((t.specific_force.z - (9.81 - 15.0)).abs() < 1e-12);
        let mut bad = GeometricGains::belkheiri();
        bad.min_lift = Some(1.5);
        assert!(Geometric::new(&p, &bad).is_err());
    }

    /// GIVEN a tilted, spinning vehicle off a curved reference WHEN the law
    /// is given as CTBR THEN a rate loop of gain `k_W` (no integral, no
    /// derivative) on that set point asks for the law's own torque, and a
    /// vehicle upside down above its set point gets no thrust rather than
    /// a negative one.
    #[test]
    fn ctbr_through_a_rate_loop_of_gain_kw_is_the_law() {
        use crate::pid::PidGains;
        use crate::rate_loop::RateLoop;
        let p = Params::<f64>::belkheiri2012();
        let c = lee();
        let (x, r) = off_a_curve();
        let law = c.terms(&x, &r).unwrap().wrench;
        let s = c.ctbr(&x, &r).unwrap();
        assert_eq!(s.thrust, law.thrust);
        let g = PidGains {
            kp: c.gains().kw,
            ki: Vector3::zeros(),
            kd: Vector3::zeros(),
            integral_limit: Vector3::repeat(1.0),
            derivative_cutoff: 100.0,
        };
        let mut rl = RateLoop::new(p.inertia(), &g).unwrap();
        let m = rl.torque(&s.rates, &x.rates, &s.acceleration, 1e-3);
        assert!(
            (m - law.torque).norm() < 1e-12 * law.torque.norm(),
            "{m} {}",
            law.torque
        );
        let mut up = State::at_rest(Vector3::new(0.0, 0.0, 3.0), 0.0);
        up.euler.x = 3.0;
        let hover = Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.0);
        assert!(c.terms(&up, &hover).unwrap().wrench.thrust < 0.0);
        assert_eq!(c.ctbr(&up, &hover).unwrap().thrust, 0.0);
    }

    /// A tilted, spinning vehicle off a curved reference with jerk.
    fn off_a_curve() -> (State<f64>, Reference<f64>) {
        let r = Reference::new(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 0.5, 0.0),
            Vector3::new(3.0, -2.0, 1.0),
            0.3,
        )
        .with_jerk(Vector3::new(1.0, 2.0, -1.0))
        .with_yaw_rate(0.5);
        let mut x = State::at_rest(Vector3::new(0.1, -0.1, 1.2), 0.1);
        x.velocity = Vector3::new(0.8, 0.6, 0.1);
        x.euler = Vector3::new(0.3, -0.2, 0.1);
        x.rates = Vector3::new(0.5, -0.4, 0.2);
        (x, r)
    }

    /// GIVEN a sequence of updates WHEN the set point is asked through
    /// the trait THEN it is, bit for bit, the set point of the terms of
    /// the last update (its kept terms, not another state's); none before the
    /// first update or after a reset, and none kept from an update that
    /// failed.
    #[test]
    fn the_trait_ctbr_is_the_last_updates_set_point() {
        let mut c = lee();
        assert!(Controller::ctbr(&c).is_none());
        let (mut x, r) = off_a_curve();
        for k in 0..5 {
            x.euler.x += 0.1 * f64::from(k);
            x.rates.y -= 0.3;
            c.update(0.0, &x, &r).unwrap();
            let fresh = lee().ctbr(&x, &r).unwrap();
            assert_eq!(Controller::ctbr(&c), Some(Ok(fresh)));
        }
        let mut bad = x;
        bad.rates.z = f64::NAN;
        assert!(c.update(0.0, &bad, &r).is_err());
        assert!(Controller::ctbr(&c).is_none());
        c.update(0.0, &x, &r).unwrap();
        c.reset();
        assert!(Controller::ctbr(&c).is_none());
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let mut c = lee();
        let r = Reference::<f64>::default();
        for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY] {
            let mut x = State::default();
            x.euler[1] = bad;
            assert_eq!(
                c.update(0.0, &x, &r),
                Err(ControlError::NonFinite { what: "state" })
            );
            let r2 = Reference::default().with_jerk(Vector3::new(0.0, bad, 0.0));
            assert_eq!(
                c.update(0.0, &State::default(), &r2),
                Err(ControlError::NonFinite { what: "reference" })
            );
        }
        // Huge but finite: an error, not a panic or a NaN command.
        let x = State {
            rates: Vector3::new(1e200, 0.0, 1e200),
            ..State::default()
        };
        assert!(matches!(
            c.update(0.0, &x, &r),
            Err(ControlError::Solver { .. })
        ));
        let g = GeometricGains::<f64>::belkheiri();
        let p = Params::belkheiri2012();
        let mut bad = g;
        bad.kr.y = 0.0;
        assert!(matches!(
            Geometric::new(&p, &bad),
            Err(ControlError::Config { .. })
        ));
        bad.kr.y = f64::NAN;
        assert!(matches!(
            Geometric::new(&p, &bad),
            Err(ControlError::NonFinite { .. })
        ));
    }

    #[test]
    fn f32_agrees_with_f64() {
        let p32 = Params::<f32>::belkheiri2012();
        let p64 = Params::<f64>::belkheiri2012();
        let mut a = Geometric::new(&p32, &GeometricGains::belkheiri()).unwrap();
        let mut b = Geometric::new(&p64, &GeometricGains::belkheiri()).unwrap();
        let mut x = State::<f64>::at_rest(Vector3::new(0.3, -0.2, 1.1), 0.2);
        x.euler = Vector3::new(0.4, -0.3, 0.2);
        x.rates = Vector3::new(0.5, -0.4, 0.1);
        let r = Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.1).with_yaw_rate(0.2);
        let x32 = State::<f32>::from_vector(&x.to_vector().cast());
        let r32 = Reference::<f32> {
            position: r.position.cast(),
            velocity: r.velocity.cast(),
            acceleration: r.acceleration.cast(),
            jerk: r.jerk.cast(),
            snap: r.snap.cast(),
            yaw: r.yaw as f32,
            yaw_rate: r.yaw_rate as f32,
            yaw_acceleration: r.yaw_acceleration as f32,
        };
        let ca = a.update(0.0, &x32, &r32).unwrap();
        let cb = b.update(0.0, &x, &r).unwrap();
        let d = ca.wrench.to_vector().cast::<f64>() - cb.wrench.to_vector();
        assert!(d.norm() < 1e-4 * cb.wrench.to_vector().norm(), "{d}");
    }
}
