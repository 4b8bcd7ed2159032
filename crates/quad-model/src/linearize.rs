//! Analytic Jacobians of the model, drag terms included.
//!
//! Unlike the thesis's printed hover linearization (eq. 46), which drops the
//! coupling of tilt into horizontal acceleration, this keeps every term:
//! at hover `d vx'/d theta = g` and `d vy'/d phi = -g` (as in Belkheiri's
//! `A`). The derivatives, with `F` the force of [`crate::dynamics`],
//! `A_r = A_flap + A_ind`, `k_p = rho C_drag S / 2`, `L = I omega + h e3`:
//!
//! ```text
//! d v'/d v      = (-T R A_r R' - k_p (|v_a| 1 + v_a v_a'/|v_a|) - 2 diag(S_q |v_a|)) / m
//! d v'/d eta_k  = (dR_k e3 T - T (dR_k A_r R' + R A_r dR_k') v_a) / m
//! d v'/d T      = (R e3 - R A_r R' v_a) / m
//! d eta'/d eta  = [dW^-1/dphi omega, dW^-1/dtheta omega, 0],  d eta'/d omega = W^-1
//! d omega'/d omega = -I^-1 ([omega]x I - [L]x),  d omega'/d tau = I^-1
//! d omega'/d h  = -I^-1 (omega x e3)
//! ```
//!
//! For rotor-speed inputs, `B = B_wrench E diag(2 |w_i|) + (d f/d h) s_i J_i`.

use crate::dynamics::{check_inputs, Input};
use crate::error::ModelError;
use crate::params::Params;
use crate::rotation::{
    body_to_euler_rates, body_to_euler_rates_partials, rotation, rotation_partials, skew,
};
use crate::scalar::{all_finite, c, Real};
use crate::state::{Disturbance, State};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// `A = df/dx` (12x12) and `B = df/du` (12x4) of the model at a state and
/// input, in the state order of [`State::to_vector`]. With
/// [`Input::Wrench`], `u` is `[T, tau_x, tau_y, tau_z]`; with
/// [`Input::Rotors`], `u` is the four rotor speeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization<T> {
    /// State Jacobian.
    pub a: SMatrix<T, 12, 12>,
    /// Input Jacobian.
    pub b: SMatrix<T, 12, 4>,
}

/// The analytic linearization of the model. Same errors as
/// [`crate::dynamics`].
///
/// ```
/// use quad_model::{linearize, Disturbance, Input, Params, State};
/// let p = Params::<f64>::belkheiri2012();
/// let lin = linearize(&p, &State::default(), &Input::Rotors(p.hover().unwrap()),
///                     &Disturbance::none()).unwrap();
/// // pitch tilts thrust into +x: dvx'/dtheta = g
/// assert!((lin.a[(3, 7)] - 9.81).abs() < 1e-12);
/// ```
pub fn linearize<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    input: &Input<T>,
    dist: &Disturbance<T>,
) -> Result<Linearization<T>, ModelError> {
    if let Input::Rotors(w) = input {
        if !all_finite(w) {
            return Err(ModelError::NonFiniteInput {
                what: "rotor speeds",
            });
        }
    }
    let (wrench, h) = input.resolve(params);
    check_inputs(state, &wrench, h, dist)?;

    let (phi, theta, psi) = (state.euler[0], state.euler[1], state.euler[2]);
    let m = params.mass();
    let inv_m = T::one() / m;
    let t = wrench.thrust;
    let r = rotation(phi, theta, psi);
    let dr = rotation_partials(phi, theta, psi);
    let aero = params.aero();
    let ar = aero.rotor_drag_matrix();
    let va = state.velocity - dist.wind;
    let e3 = Vector3::new(T::zero(), T::zero(), T::one());

    let mut a = SMatrix::<T, 12, 12>::zeros();
    let mut b = SMatrix::<T, 12, 4>::zeros();

    // Position kinematics.
    for k in 0..3 {
        a[(k, 3 + k)] = T::one();
    }

    // Translational dynamics.
    let rar = r * ar * r.transpose();
    let speed = va.norm();
    let kp = aero.parasitic_gain();
    let mut dv = -rar * t;
    if speed > T::zero() {
        dv -= (Matrix3::identity() * speed + va * va.transpose() / speed) * kp;
    }
    for k in 0..3 {
        dv[(k, k)] -= c::<T>(2.0) * aero.quadratic[k] * va[k].abs();
    }
    a.fixed_view_mut::<3, 3>(3, 3).copy_from(&(dv * inv_m));
    for (k, drk) in dr.iter().enumerate() {
        let col =
            drk.column(2) * t - (drk * ar * r.transpose() + r * ar * drk.transpose()) * va * t;
        a.fixed_view_mut::<3, 1>(3, 6 + k).copy_from(&(col * inv_m));
    }
    let dthrust = (r * e3 - rar * va) * inv_m;
    b.fixed_view_mut::<3, 1>(3, 0).copy_from(&dthrust);

    // Euler kinematics.
    let om = state.rates;
    let dw = body_to_euler_rates_partials(phi, theta);
    a.fixed_view_mut::<3, 1>(6, 6).copy_from(&(dw[0] * om));
    a.fixed_view_mut::<3, 1>(6, 7).copy_from(&(dw[1] * om));
    a.fixed_view_mut::<3, 3>(6, 9)
        .copy_from(&body_to_euler_rates(phi, theta));

    // Rotational dynamics.
    let inertia = params.inertia();
    let iinv = params.inertia_inv();
    let l = inertia * om + e3 * h;
    let domega = -iinv * (skew(&om) * inertia - skew(&l));
    a.fixed_view_mut::<3, 3>(9, 9).copy_from(&domega);
    b.fixed_view_mut::<3, 3>(9, 1).copy_from(iinv);

    if let Input::Rotors(w) = input {
        // Chain through the mixer and the rotor momentum.
        let e = params.mixer().effectiveness();
        let dh = -iinv * om.cross(&e3);
        let mut br = SMatrix::<T, 12, 4>::zeros();
        for i in 0..4 {
            let du = c::<T>(2.0) * w[i].abs();
            let col: SVector<T, 12> = b * e.column(i) * du;
            br.set_column(i, &col);
            let jr = params.rotors()[i].momentum(T::one());
            for k in 0..3 {
                br[(9 + k, i)] += dh[k] * jr;
            }
        }
        b = br;
    }
    if !(all_finite(&a) && all_finite(&b)) {
        return Err(ModelError::NonFiniteInput {
            what: "Jacobian (inputs too large)",
        });
    }
    Ok(Linearization { a, b })
}
