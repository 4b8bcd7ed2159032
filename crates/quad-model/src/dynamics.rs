//! The 6-DOF nonlinear model with the thesis's drag terms.
//!
//! With `R = Rz(psi) Ry(theta) Rx(phi)`, air-relative velocity
//! `v_a = v - wind`, thrust `T`, torque `tau` about the centre of mass and
//! net rotor angular momentum `h` along body z:
//!
//! ```text
//! p'   = v
//! m v' = R e3 T - T R (A_flap + A_ind) R' v_a - 1/2 rho C_drag S |v_a| v_a
//!        - S_q (.) sign(v_a) v_a^2 + F_ext - m g e3            (thesis eq. 17; Beniak eq. 7-8)
//! eta' = W^-1(phi, theta) omega                                 (thesis eq. 23)
//! I omega' = tau + tau_ext - omega x (I omega + h e3)           (thesis eq. 32; Beniak eq. 8, 10)
//! ```
//!
//! The rotational equation keeps the full inertia tensor (Beniak's
//! asymmetric airframe has products of inertia) and the rotors' gyroscopic
//! torque `omega x h e3` of Beniak eq. 10 and thesis eq. 28-31, with `h` the
//! *signed* sum `sum_i s_i J_i w_i` (the thesis's eq. 28-31 sign pattern;
//! Beniak's eq. 10 omits the signs, which would make counter-rotating rotors
//! add up).

use crate::error::ModelError;
use crate::params::Params;
use crate::rotation::{body_to_euler_rates_of, rotation_of, EulerTrig};
use crate::scalar::{all_finite, c, to_f64, Real};
use crate::state::{Disturbance, State, Wrench};
use nalgebra::{Matrix3, SVector, Vector3, Vector4};

/// Below this `|cos(theta)|` the Euler kinematics are refused
/// (|theta| within about 0.006 deg of 90 deg).
pub const EULER_COS_MIN: f64 = 1e-4;

/// The input the model is driven by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input<T> {
    /// Rotor speeds, rad/s, in the airframe's numbering.
    Rotors(Vector4<T>),
    /// A wrench about the centre of mass and the rotors' net angular
    /// momentum along body z (for the gyroscopic term; use
    /// [`Params::rotor_momentum`] of the trim speeds, or zero to ignore it).
    Wrench {
        /// Thrust and torque.
        wrench: Wrench<T>,
        /// Net rotor angular momentum, kg m^2/s.
        rotor_momentum: T,
    },
}

impl<T: Real> Input<T> {
    /// The wrench and rotor momentum this input produces on `params`.
    pub fn resolve(&self, params: &Params<T>) -> (Wrench<T>, T) {
        match self {
            Input::Rotors(w) => (params.mixer().wrench(w), params.rotor_momentum(w)),
            Input::Wrench {
                wrench,
                rotor_momentum,
            } => (*wrench, *rotor_momentum),
        }
    }
}

/// State derivative for rotor speeds `w` (rad/s), in the order of
/// [`State::to_vector`].
///
/// Errors: [`ModelError::NonFiniteInput`] for NaN or infinity in any
/// argument (or a derivative that overflows), and
/// [`ModelError::EulerSingularity`] when `|cos(theta)| <` [`EULER_COS_MIN`].
///
/// ```
/// use quad_model::{dynamics, Disturbance, Params, State};
/// let p = Params::<f64>::belkheiri2012();
/// let w = p.hover().unwrap();
/// let xdot = dynamics(&p, &State::default(), &w, &Disturbance::none()).unwrap();
/// assert!(xdot.norm() < 1e-12);
/// ```
pub fn dynamics<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    w: &Vector4<T>,
    dist: &Disturbance<T>,
) -> Result<SVector<T, 12>, ModelError> {
    if !all_finite(w) {
        return Err(ModelError::NonFiniteInput {
            what: "rotor speeds",
        });
    }
    let wrench = params.mixer().wrench(w);
    dynamics_wrench(params, state, &wrench, params.rotor_momentum(w), dist)
}

/// State derivative for a wrench about the centre of mass, with net rotor
/// angular momentum `rotor_momentum` along body z for the gyroscopic term.
/// Same errors as [`dynamics`].
pub fn dynamics_wrench<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    wrench: &Wrench<T>,
    rotor_momentum: T,
    dist: &Disturbance<T>,
) -> Result<SVector<T, 12>, ModelError> {
    let trig = check_inputs(state, wrench, rotor_momentum, dist)?;
    let d = eval(params, state, &trig, wrench, rotor_momentum, dist);
    if !all_finite(&d) {
        return Err(ModelError::NonFiniteInput {
            what: "state derivative (inputs too large)",
        });
    }
    Ok(d)
}

pub(crate) fn check_inputs<T: Real>(
    state: &State<T>,
    wrench: &Wrench<T>,
    rotor_momentum: T,
    dist: &Disturbance<T>,
) -> Result<EulerTrig<T>, ModelError> {
    if !state.is_finite() {
        return Err(ModelError::NonFiniteInput { what: "state" });
    }
    check_forcing(wrench, rotor_momentum, dist)?;
    check_attitude(state)
}

/// The sines and cosines of the state's Euler angles, or
/// [`ModelError::EulerSingularity`] where the Euler kinematics divide by
/// `cos(theta)` too close to zero. The state is finite (callers checked).
#[inline]
pub(crate) fn check_attitude<T: Real>(state: &State<T>) -> Result<EulerTrig<T>, ModelError> {
    let trig = EulerTrig::new(&state.euler);
    if trig.theta.1.abs() < c(EULER_COS_MIN) {
        return Err(ModelError::EulerSingularity {
            pitch: to_f64(state.pitch()),
        });
    }
    Ok(trig)
}

/// The checks of the inputs other than the state, shared by both charts.
pub(crate) fn check_forcing<T: Real>(
    wrench: &Wrench<T>,
    rotor_momentum: T,
    dist: &Disturbance<T>,
) -> Result<(), ModelError> {
    check_wrench(wrench, rotor_momentum)?;
    check_disturbance(dist)
}

/// The wrench and rotor momentum are finite.
#[inline]
pub(crate) fn check_wrench<T: Real>(
    wrench: &Wrench<T>,
    rotor_momentum: T,
) -> Result<(), ModelError> {
    if !wrench.is_finite() || !rotor_momentum.is_finite() {
        return Err(ModelError::NonFiniteInput { what: "input" });
    }
    Ok(())
}

/// The disturbance is finite.
#[inline]
pub(crate) fn check_disturbance<T: Real>(dist: &Disturbance<T>) -> Result<(), ModelError> {
    if !dist.is_finite() {
        return Err(ModelError::NonFiniteInput {
            what: "disturbance",
        });
    }
    Ok(())
}

/// The right-hand side without checks (callers have validated the inputs
/// and taken the angles' sines and cosines, `trig`).
#[inline]
pub(crate) fn eval<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    trig: &EulerTrig<T>,
    wrench: &Wrench<T>,
    h: T,
    dist: &Disturbance<T>,
) -> SVector<T, 12> {
    let r = rotation_of(trig);
    let (acc, om_dot) = accelerations(params, &r, &state.velocity, &state.rates, wrench, h, dist);
    let eta_dot = body_to_euler_rates_of(trig.phi, trig.theta) * state.rates;

    let mut d = SVector::<T, 12>::zeros();
    d.fixed_rows_mut::<3>(0).copy_from(&state.velocity);
    d.fixed_rows_mut::<3>(3).copy_from(&acc);
    d.fixed_rows_mut::<3>(6).copy_from(&eta_dot);
    d.fixed_rows_mut::<3>(9).copy_from(&om_dot);
    d
}

/// The physics both attitude charts share: the linear acceleration `v'`
/// (world frame) and the angular acceleration `omega'` (body frame) of the
/// module's equations, for attitude `r` (body to world), velocity `v`, body
/// rates `om`, the wrench about the centre of mass and the net rotor
/// momentum `h`. The Euler plant ([`eval`]) and the SO(3) plant
/// ([`crate::rigid`]) differ only in how they get `r` and integrate the
/// attitude, so this is the one place forces and torques are computed.
#[inline]
pub(crate) fn accelerations<T: Real>(
    params: &Params<T>,
    r: &Matrix3<T>,
    v: &Vector3<T>,
    om: &Vector3<T>,
    wrench: &Wrench<T>,
    h: T,
    dist: &Disturbance<T>,
) -> (Vector3<T>, Vector3<T>) {
    let m = params.mass();
    let t = wrench.thrust;
    let mut force = r.column(2) * t + drag_force(params, r, t, &(v - dist.wind));
    force += dist.force;
    let mut acc = force / m;
    acc[2] -= params.gravity();

    let i = params.inertia();
    let l = i * om + Vector3::new(T::zero(), T::zero(), h);
    let om_dot = params.inertia_inv() * (wrench.torque + dist.torque - om.cross(&l));
    (acc, om_dot)
}

/// The aerodynamic force on the vehicle, world frame, for attitude `r`,
/// thrust `t` and air-relative velocity `va` (see [`crate::Aero`]). Terms
/// whose coefficients are all zero are not evaluated (a drag-free airframe
/// gives zero force for any `va`).
#[inline]
pub fn drag_force<T: Real>(
    params: &Params<T>,
    r: &Matrix3<T>,
    t: T,
    va: &Vector3<T>,
) -> Vector3<T> {
    let aero = params.aero();
    let a = aero.rotor_drag_matrix();
    // A term whose coefficients are zero would subtract (signed) zeros
    // from the finite force: skipping it changes no value, and spares the
    // drag-free airframes (most presets) its products and the square root
    // of `|v_a|`. The terms evaluated keep main's operations in their
    // order (the closed-loop tests are sensitive to the plant's bits).
    let z = T::zero();
    let mut f = Vector3::zeros();
    if aero.c_a != z || aero.c_b != z || aero.c_dx != z || aero.c_dy != z {
        f -= (r * (a * (r.transpose() * va))) * t;
    }
    let gain = aero.parasitic_gain();
    if gain != z {
        f -= va * (gain * va.norm());
    }
    if aero.quadratic.iter().any(|&k| k != z) {
        f -= Vector3::from_fn(|k, _| aero.quadratic[k] * va[k] * va[k].abs());
    }
    f
}
