//! The rigid-body state on SO(3): attitude as a unit quaternion, beside the
//! Euler [`State`], with the same physics.
//!
//! With `q` the unit quaternion of the attitude (body to world, Hamilton
//! product, `R(q) = Rz(psi) Ry(theta) Rx(phi)` for the Euler angles of the
//! same attitude) and `omega` the body rates:
//!
//! ```text
//! p'   = v
//! m v' = (force of crate::dynamics with R = R(q))
//! q'   = 1/2 q (x) (0, omega)                    (e.g. Sola, "Quaternion kinematics
//!                                                 for the error-state Kalman filter", eq. 200)
//! I omega' = tau + tau_ext - omega x (I omega + h e3)
//! ```
//!
//! Forces, torques, drag, rotor gyroscopics, the centre-of-mass offset (in
//! the mixer) and the motor lag are computed by the very functions the
//! Euler plant calls; only the attitude kinematics differ, and they have no
//! singularity: the body may pass through any attitude.
//!
//! # Integration
//!
//! [`rigid_rk4_step`] and [`rigid_plant_step`] integrate the 13 coordinates
//! `[x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r]` by the same classical
//! RK4 as the Euler plant (the same stage times and motor-lag evaluation)
//! and renormalize `q` after each step; the stages read the attitude from
//! `q / |q|`. Why this and not a Lie-group method (Crouch-Grossman,
//! RK-Munthe-Kaas):
//!
//! - the quaternion equation is linear in `q` for given rates, and RK4
//!   replaces its flow `exp(h Omega / 2)` by the degree-4 Taylor
//!   polynomial, which shrinks `|q|` by `(|omega| h / 2)^6 / 144` per step
//!   (for constant rates): 2e-18 at 5 rad/s and 1 kHz, a hundredth of an
//!   `f64` rounding. RK4 is fourth order on the group as it is off it; a
//!   group method would add exponentials to every stage to save a drift
//!   that the renormalization removes for free;
//! - what accumulates is that drift and rounding (in `f32` 1e-7 per step),
//!   and renormalizing after every step resets both; it moves `q` by its
//!   norm error, far inside the step's truncation error;
//! - the two plants then differ only in the chart, so the agreement of
//!   their trajectories tests the physics (`tests/integration/agreement.rs`).
//!
//! `tests/integration/rigid.rs` asserts the figures: over 60 s at 1 kHz, the asymmetric
//! airframe tumbling torque-free at 4.4 rad/s keeps `||q| - 1|` below 1e-13
//! without the renormalization and below `4 eps` with it, and its angular
//! momentum and energy to 1e-11 relative.
//!
//! # Conversions and bad quaternions
//!
//! [`RigidState::from_euler`] and [`RigidState::to_euler`] convert both
//! ways (`to_euler` with the gimbal-lock split of
//! [`crate::rotation::euler_from_rotation`], never NaN;
//! [`RigidState::to_euler_near`] keeps a history continuous).
//! [`attitude`] turns four numbers into a unit quaternion by documented
//! renormalization and refuses non-finite and degenerate ones. The plant
//! functions take a `RigidState` whose quaternion is unit to within
//! `sqrt(eps)` ([`UnitQuaternion::new_unchecked`] can build one that is
//! not) and refuse any other with [`ModelError::NotUnitQuaternion`].

use crate::dynamics::{accelerations, check_disturbance};
use crate::error::ModelError;
use crate::integrate::{held_step, lagged_step, Chart, Forcing};
use crate::params::Params;
use crate::rotation::{euler_from_rotation, euler_from_rotation_near};
use crate::scalar::{all_finite, c, to_f64, Real};
use crate::state::{Disturbance, State, Wrench};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3, Vector4};

/// The rigid-body state with attitude on SO(3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidState<T: Real> {
    /// Centre-of-mass position, world frame, m.
    pub position: Vector3<T>,
    /// Centre-of-mass velocity, world frame, m/s.
    pub velocity: Vector3<T>,
    /// Attitude, body to world.
    pub attitude: UnitQuaternion<T>,
    /// Body angular rates `[p, q, r]`, rad/s.
    pub rates: Vector3<T>,
}

impl<T: Real> Default for RigidState<T> {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
        }
    }
}

/// A unit quaternion from the components `(w, x, y, z)`, renormalized.
///
/// Any finite quaternion whose largest component is at least the scalar's
/// epsilon is scaled to unit norm (scaling by that component first, so
/// neither huge nor tiny components overflow or underflow). Errors:
/// [`ModelError::NonFiniteInput`] for NaN or infinity,
/// [`ModelError::DegenerateQuaternion`] for zero, subnormal and smaller
/// quaternions, which carry no attitude.
///
/// ```
/// use nalgebra::Quaternion;
/// use quad_model::{attitude, ModelError};
/// let q = attitude(Quaternion::new(2.0, 0.0, 0.0, 2.0))?;
/// assert!((q.angle() - core::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// assert!(matches!(attitude(Quaternion::new(0.0, 0.0, 5e-324, 0.0)),
///                  Err(ModelError::DegenerateQuaternion { .. })));
/// # Ok::<(), ModelError>(())
/// ```
pub fn attitude<T: Real>(q: Quaternion<T>) -> Result<UnitQuaternion<T>, ModelError> {
    if !all_finite(&q.coords) {
        return Err(ModelError::NonFiniteInput { what: "quaternion" });
    }
    let m = q.coords.amax();
    if !(m >= T::default_epsilon()) {
        return Err(ModelError::DegenerateQuaternion {
            norm: to_f64(q.norm()),
        });
    }
    let s = q / m;
    Ok(UnitQuaternion::new_unchecked(s / s.norm()))
}

impl<T: Real> RigidState<T> {
    /// At rest at `position` with yaw `psi`.
    pub fn at_rest(position: Vector3<T>, psi: T) -> Self {
        Self {
            position,
            attitude: UnitQuaternion::from_euler_angles(T::zero(), T::zero(), psi),
            ..Self::default()
        }
    }

    /// `true` when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.position)
            && all_finite(&self.velocity)
            && all_finite(&self.attitude.coords)
            && all_finite(&self.rates)
    }

    /// The attitude as a rotation matrix, body to world.
    #[inline]
    pub fn rotation(&self) -> Matrix3<T> {
        self.attitude.to_rotation_matrix().into_inner()
    }

    /// Tilt of the body z axis from the world z axis, `acos(R22)`, rad.
    pub fn tilt(&self) -> T {
        self.rotation()[(2, 2)].clamp(-T::one(), T::one()).acos()
    }

    /// The state of `s`: `q = q_z(psi) q_y(theta) q_x(phi)`, the other
    /// fields as they are. Fails with [`ModelError::NonFiniteInput`] when
    /// `s` holds NaN or infinity; any finite Euler angles are accepted
    /// (the quaternion has no singularity).
    pub fn from_euler(s: &State<T>) -> Result<Self, ModelError> {
        if !s.is_finite() {
            return Err(ModelError::NonFiniteInput { what: "state" });
        }
        Ok(Self {
            position: s.position,
            velocity: s.velocity,
            attitude: UnitQuaternion::from_euler_angles(s.euler[0], s.euler[1], s.euler[2]),
            rates: s.rates,
        })
    }

    /// The Euler state of this attitude, `theta` in `[-pi/2, pi/2]`, `phi`
    /// and `psi` in `(-pi, pi]`, with the gimbal-lock split of
    /// [`crate::rotation::euler_from_rotation`]. Same errors as
    /// [`RigidState::validate`].
    pub fn to_euler(&self) -> Result<State<T>, ModelError> {
        self.validate()?;
        Ok(self.with_euler(euler_from_rotation(&self.rotation())))
    }

    /// The Euler state of this attitude on the branch nearest the angles
    /// `near` (see [`crate::rotation::euler_from_rotation_near`]): what a
    /// history of Euler states continued from `near` would hold, the angles
    /// free to leave `(-pi, pi]`. Fails as [`RigidState::to_euler`], and
    /// with [`ModelError::NonFiniteInput`] for non-finite `near`.
    pub fn to_euler_near(&self, near: &Vector3<T>) -> Result<State<T>, ModelError> {
        self.validate()?;
        if !all_finite(near) {
            return Err(ModelError::NonFiniteInput {
                what: "previous Euler angles",
            });
        }
        Ok(self.with_euler(euler_from_rotation_near(&self.rotation(), near)))
    }

    fn with_euler(&self, euler: Vector3<T>) -> State<T> {
        State {
            position: self.position,
            velocity: self.velocity,
            euler,
            rates: self.rates,
        }
    }

    /// Checks what the plant needs: every number finite
    /// ([`ModelError::NonFiniteInput`]) and `||q| - 1| <= sqrt(eps)`
    /// ([`ModelError::NotUnitQuaternion`]).
    pub fn validate(&self) -> Result<(), ModelError> {
        if !self.is_finite() {
            return Err(ModelError::NonFiniteInput { what: "state" });
        }
        // `||q| - 1| <= d` as `(1 - d)^2 <= |q|^2 <= (1 + d)^2`: the plant
        // checks every step's state, and this spares it a square root.
        let d = T::default_epsilon().sqrt();
        let n2 = self.attitude.coords.norm_squared();
        let (lo, hi) = (T::one() - d, T::one() + d);
        if !(n2 >= lo * lo && n2 <= hi * hi) {
            return Err(ModelError::NotUnitQuaternion {
                norm: to_f64(self.attitude.coords.norm()),
            });
        }
        Ok(())
    }

    /// The state as the 13-vector `[x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r]`.
    pub fn to_vector(&self) -> SVector<T, 13> {
        let q = self.attitude.quaternion();
        let mut v = SVector::<T, 13>::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&self.position);
        v.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        v.fixed_rows_mut::<4>(6)
            .copy_from(&Vector4::new(q.w, q.i, q.j, q.k));
        v.fixed_rows_mut::<3>(10).copy_from(&self.rates);
        v
    }

    /// The state from the 13-vector of [`RigidState::to_vector`], its
    /// quaternion renormalized as by [`attitude`] (same errors).
    pub fn from_vector(v: &SVector<T, 13>) -> Result<Self, ModelError> {
        if !all_finite(v) {
            return Err(ModelError::NonFiniteInput { what: "state" });
        }
        Ok(Self {
            position: v.fixed_rows::<3>(0).into_owned(),
            velocity: v.fixed_rows::<3>(3).into_owned(),
            attitude: attitude(Quaternion::new(v[6], v[7], v[8], v[9]))?,
            rates: v.fixed_rows::<3>(10).into_owned(),
        })
    }
}

impl<T: Real> TryFrom<State<T>> for RigidState<T> {
    type Error = ModelError;
    fn try_from(s: State<T>) -> Result<Self, ModelError> {
        Self::from_euler(&s)
    }
}

impl<T: Real> TryFrom<RigidState<T>> for State<T> {
    type Error = ModelError;
    fn try_from(s: RigidState<T>) -> Result<Self, ModelError> {
        s.to_euler()
    }
}

impl<T: Real> Chart<T, 13> for RigidState<T> {
    fn validate(&self) -> Result<(), ModelError> {
        RigidState::validate(self)
    }
    fn to_coordinates(&self) -> SVector<T, 13> {
        self.to_vector()
    }
    fn rate(
        params: &Params<T>,
        x: &SVector<T, 13>,
        forcing: &Forcing<T>,
        dist: &Disturbance<T>,
    ) -> Result<SVector<T, 13>, ModelError> {
        if !all_finite(x) {
            return Err(ModelError::NonFiniteInput { what: "state" });
        }
        Ok(eval(params, x, &forcing.wrench, forcing.momentum, dist))
    }
    fn finish(x: SVector<T, 13>) -> Result<Self, ModelError> {
        RigidState::from_vector(&x).map_err(|_| ModelError::NonFiniteInput {
            what: "state after the step (inputs too large)",
        })
    }
}

/// The right-hand side in the coordinates of [`RigidState::to_vector`],
/// without checks: the attitude of the stage is `q / |q|`, the quaternion
/// rate `1/2 q (x) (0, omega) = 1/2 (-u . omega, w omega + u x omega)` for
/// `q = (w, u)`.
fn eval<T: Real>(
    params: &Params<T>,
    x: &SVector<T, 13>,
    wrench: &Wrench<T>,
    h: T,
    dist: &Disturbance<T>,
) -> SVector<T, 13> {
    let v: Vector3<T> = x.fixed_rows::<3>(3).into_owned();
    let om: Vector3<T> = x.fixed_rows::<3>(10).into_owned();
    let q = Quaternion::new(x[6], x[7], x[8], x[9]);
    let r = UnitQuaternion::new_normalize(q)
        .to_rotation_matrix()
        .into_inner();
    let (acc, om_dot) = accelerations(params, &r, &v, &om, wrench, h, dist);
    let half = c::<T>(0.5);
    let u = q.imag();
    let w_dot = -u.dot(&om) * half;
    let u_dot = (om * q.w + u.cross(&om)) * half;

    let mut d = SVector::<T, 13>::zeros();
    d.fixed_rows_mut::<3>(0).copy_from(&v);
    d.fixed_rows_mut::<3>(3).copy_from(&acc);
    d[6] = w_dot;
    d.fixed_rows_mut::<3>(7).copy_from(&u_dot);
    d.fixed_rows_mut::<3>(10).copy_from(&om_dot);
    d
}

/// The derivative of `state` for rotor speeds `w` (rad/s), in the order of
/// [`RigidState::to_vector`].
///
/// Errors: [`ModelError::NonFiniteInput`] for NaN or infinity in any
/// argument (or a derivative that overflows) and
/// [`ModelError::NotUnitQuaternion`]; no attitude is refused.
///
/// ```
/// use quad_model::{rigid_dynamics, Disturbance, Params, RigidState};
/// let p = Params::<f64>::belkheiri2012();
/// let w = p.hover().unwrap();
/// let xdot = rigid_dynamics(&p, &RigidState::default(), &w, &Disturbance::none()).unwrap();
/// assert!(xdot.norm() < 1e-12);
/// ```
pub fn rigid_dynamics<T: Real>(
    params: &Params<T>,
    state: &RigidState<T>,
    w: &Vector4<T>,
    dist: &Disturbance<T>,
) -> Result<SVector<T, 13>, ModelError> {
    if !all_finite(w) {
        return Err(ModelError::NonFiniteInput {
            what: "rotor speeds",
        });
    }
    state.validate()?;
    let forcing = Forcing::of_speeds(params, w)?;
    check_disturbance(dist)?;
    let d = <RigidState<T> as Chart<T, 13>>::rate(params, &state.to_vector(), &forcing, dist)?;
    if !all_finite(&d) {
        return Err(ModelError::NonFiniteInput {
            what: "state derivative (inputs too large)",
        });
    }
    Ok(d)
}

/// One RK4 step of length `dt` holding rotor speeds `w` constant, then the
/// quaternion renormalized: [`crate::rk4_step`] on SO(3). Errors as
/// [`crate::rk4_step`], and [`ModelError::NotUnitQuaternion`].
pub fn rigid_rk4_step<T: Real>(
    params: &Params<T>,
    state: &RigidState<T>,
    w: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<RigidState<T>, ModelError> {
    held_step(params, state, w, dist, dt)
}

/// One step of the physical plant on SO(3): [`crate::plant_step`] (clamped
/// commands, exact first-order motor lag, RK4) with the quaternion
/// renormalized at the end. Returns the new state and the rotor speeds at
/// the end of the step. Errors as [`crate::plant_step`], and
/// [`ModelError::NotUnitQuaternion`]; no attitude is refused.
///
/// ```
/// use nalgebra::Vector3;
/// use quad_model::{rigid_plant_step, Disturbance, Params, RigidState, State};
/// let p = Params::<f64>::belkheiri2012();
/// let trim = p.hover()?;
/// // Upside down, where the Euler plant's roll is pi: it falls, thrust down.
/// let mut s = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
/// s.euler[0] = core::f64::consts::PI;
/// let (mut x, mut w) = (RigidState::from_euler(&s)?, trim);
/// for _ in 0..500 {
///     (x, w) = rigid_plant_step(&p, &x, &w, &trim, &Disturbance::none(), 1e-3)?;
/// }
/// // z = 2 - (2 g) t^2 / 2 after 0.5 s.
/// assert!((x.position.z - (2.0 - 9.81 * 0.25)).abs() < 1e-9);
/// # Ok::<(), quad_model::ModelError>(())
/// ```
pub fn rigid_plant_step<T: Real>(
    params: &Params<T>,
    state: &RigidState<T>,
    speeds: &Vector4<T>,
    command: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<(RigidState<T>, Vector4<T>), ModelError> {
    lagged_step(params, state, speeds, command, dist, dt)
}
