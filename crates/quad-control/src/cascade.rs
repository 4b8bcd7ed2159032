//! Pieces shared by the cascaded controllers (feedback-linearization LQR and
//! inverse dynamics): the exact inversion of a desired acceleration into
//! roll, pitch and thrust, and the torque that produces a desired Euler-angle
//! acceleration.

use nalgebra::{Matrix3, Vector3};
use quad_model::rotation::euler_rates_to_body;
use quad_model::scalar::{c, sin_cos, Real};
use quad_model::State;

/// Limits applied when inverting a desired acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltLimits<T> {
    /// Largest tilt of the thrust axis from vertical, rad (default 0.6).
    pub max_tilt: T,
    /// Smallest vertical specific force `nu_z + g`, as a fraction of `g`
    /// (default 0.1): the vehicle never commands free fall or inversion.
    pub min_lift: T,
}

impl<T: Real> Default for TiltLimits<T> {
    fn default() -> Self {
        Self {
            max_tilt: c(0.6),
            min_lift: c(0.1),
        }
    }
}

/// Desired roll and pitch, and the specific force actually kept after
/// the limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTarget<T> {
    /// Desired roll, rad.
    pub roll: T,
    /// Desired pitch, rad.
    pub pitch: T,
    /// The specific force `nu + g e3` after limiting (world frame, m/s^2).
    pub specific_force: Vector3<T>,
}

/// Roll and pitch that point the thrust axis along `nu + g e3` at yaw `psi`.
///
/// `R e3 = Rz(psi) [sin(theta) cos(phi), -sin(phi), cos(theta) cos(phi)]`,
/// so with `a' = Rz(-psi) (nu + g e3)`:
/// `theta = atan2(a'_x, a_z)`, `phi = atan2(-a'_y, sqrt(a'_x^2 + a_z^2))`.
/// This is Beniak eq. 13 written with `atan2` (exact at any yaw). The
/// thesis's eq. 58 assigns `nu_x` to roll and `nu_y` to pitch and drops yaw;
/// Belkheiri's eq. 23 drops yaw and, in our z-up frame, has the roll sign
/// reversed (positive roll tilts thrust towards -y). Before inverting, the
/// vertical component is floored at `min_lift g` and the horizontal part is
/// shortened so the tilt stays within `max_tilt`.
pub fn attitude_target<T: Real>(
    nu: &Vector3<T>,
    g: T,
    psi: T,
    lim: &TiltLimits<T>,
) -> AttitudeTarget<T> {
    let mut a = Vector3::new(nu.x, nu.y, (nu.z + g).max(lim.min_lift * g));
    let horiz = (a.x * a.x + a.y * a.y).sqrt();
    let max_h = a.z * lim.max_tilt.tan();
    if horiz > max_h {
        let s = max_h / horiz;
        a.x *= s;
        a.y *= s;
    }
    let (sp, cp) = sin_cos(psi);
    let ax = cp * a.x + sp * a.y;
    let ay = -sp * a.x + cp * a.y;
    AttitudeTarget {
        pitch: ax.atan2(a.z),
        roll: (-ay).atan2((ax * ax + a.z * a.z).sqrt()),
        specific_force: a,
    }
}

/// The body torque that gives Euler-angle acceleration `eta_dd` at `state`,
/// cancelling the gyroscopic terms exactly with the full inertia tensor:
///
/// ```text
/// omega = W eta',  omega' = W eta'' + W' eta'
/// tau = I omega' + omega x (I omega + h e3)
/// ```
///
/// (thesis eq. 32, and eq. 59 of section 2.2; Beniak eq. 8, 10, 15).
/// Beniak's eq. 15 writes the inertia as `J = Lambda' I Lambda` while also
/// multiplying by `Lambda`, which mixes the body and Euler-rate frames; the
/// body-frame form above is the one that matches the model.
pub fn euler_torque<T: Real>(
    inertia: &Matrix3<T>,
    rotor_momentum: T,
    state: &State<T>,
    eta_dd: &Vector3<T>,
) -> Vector3<T> {
    let (phi, theta) = (state.roll(), state.pitch());
    let omega = state.rates;
    let w = euler_rates_to_body(phi, theta);
    // eta' from the body rates (W is invertible away from the singularity,
    // which the model refuses anyway).
    let eta_d = quad_model::rotation::body_to_euler_rates(phi, theta) * omega;
    let (sf, cf) = sin_cos(phi);
    let (st, ct) = sin_cos(theta);
    let (fd, td, pd) = (eta_d.x, eta_d.y, eta_d.z);
    let wdot_eta = Vector3::new(
        -ct * td * pd,
        -sf * fd * td + (cf * ct * fd - sf * st * td) * pd,
        -cf * fd * td + (-sf * ct * fd - cf * st * td) * pd,
    );
    let omega_dot = w * eta_dd + wdot_eta;
    let l = inertia * omega + Vector3::new(T::zero(), T::zero(), rotor_momentum);
    inertia * omega_dot + omega.cross(&l)
}

/// Euler-angle rates of a state, `W^-1 omega`.
pub fn euler_rates<T: Real>(state: &State<T>) -> Vector3<T> {
    quad_model::rotation::body_to_euler_rates(state.roll(), state.pitch()) * state.rates
}
