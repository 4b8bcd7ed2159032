//! Rotation matrix and Euler-rate kinematics (thesis eq. 4-7 and 19-23).

use crate::scalar::{c, sin_cos, Real};
use nalgebra::{Matrix3, Vector3};

/// `R = Rz(psi) Ry(theta) Rx(phi)`, body to world (thesis eq. 7; Beniak's
/// `Rot(eta)`; Belkheiri's `R`).
#[inline]
pub fn rotation<T: Real>(phi: T, theta: T, psi: T) -> Matrix3<T> {
    rotation_of(&EulerTrig::new(&Vector3::new(phi, theta, psi)))
}

/// The sines and cosines of Euler angles `[phi, theta, psi]`, taken once
/// for the rotation matrix, the Euler-rate kinematics and the singularity
/// check of one evaluation of the dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct EulerTrig<T> {
    /// `(sin, cos)` of roll, pitch and yaw.
    pub phi: (T, T),
    pub theta: (T, T),
    pub psi: (T, T),
}

impl<T: Real> EulerTrig<T> {
    #[inline]
    pub(crate) fn new(euler: &Vector3<T>) -> Self {
        Self {
            phi: sin_cos(euler[0]),
            theta: sin_cos(euler[1]),
            psi: sin_cos(euler[2]),
        }
    }
}

/// [`rotation`] from the angles' sines and cosines.
#[inline]
pub(crate) fn rotation_of<T: Real>(trig: &EulerTrig<T>) -> Matrix3<T> {
    let ((sf, cf), (st, ct), (sp, cp)) = (trig.phi, trig.theta, trig.psi);
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// The partial derivatives `(dR/dphi, dR/dtheta, dR/dpsi)` of [`rotation`],
/// used by the analytic linearization.
pub fn rotation_partials<T: Real>(phi: T, theta: T, psi: T) -> [Matrix3<T>; 3] {
    let (sf, cf) = sin_cos(phi);
    let (st, ct) = sin_cos(theta);
    let (sp, cp) = sin_cos(psi);
    let z = T::zero();
    let d_phi = Matrix3::new(
        z,
        cp * st * cf + sp * sf,
        -cp * st * sf + sp * cf,
        z,
        sp * st * cf - cp * sf,
        -sp * st * sf - cp * cf,
        z,
        ct * cf,
        -ct * sf,
    );
    let d_theta = Matrix3::new(
        -cp * st,
        cp * ct * sf,
        cp * ct * cf,
        -sp * st,
        sp * ct * sf,
        sp * ct * cf,
        -ct,
        -st * sf,
        -st * cf,
    );
    let d_psi = Matrix3::new(
        -sp * ct,
        -sp * st * sf - cp * cf,
        -sp * st * cf + cp * sf,
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        z,
        z,
        z,
    );
    [d_phi, d_theta, d_psi]
}

/// `W`, mapping Euler rates to body rates: `[p, q, r] = W [phi', theta', psi']`
/// (thesis eq. 22; Beniak's `Lambda`, eq. 2).
#[inline]
pub fn euler_rates_to_body<T: Real>(phi: T, theta: T) -> Matrix3<T> {
    let (sf, cf) = sin_cos(phi);
    let (st, ct) = sin_cos(theta);
    let z = T::zero();
    let o = T::one();
    Matrix3::new(o, z, -st, z, cf, sf * ct, z, -sf, cf * ct)
}

/// `W^-1`, mapping body rates to Euler rates (thesis eq. 23). The caller must
/// keep `cos(theta)` away from zero; [`crate::dynamics`] checks it.
#[inline]
pub fn body_to_euler_rates<T: Real>(phi: T, theta: T) -> Matrix3<T> {
    body_to_euler_rates_of(sin_cos(phi), sin_cos(theta))
}

/// [`body_to_euler_rates`] from `(sin, cos)` of roll and pitch.
#[inline]
pub(crate) fn body_to_euler_rates_of<T: Real>((sf, cf): (T, T), (st, ct): (T, T)) -> Matrix3<T> {
    let tt = st / ct;
    let z = T::zero();
    Matrix3::new(T::one(), tt * sf, tt * cf, z, cf, -sf, z, sf / ct, cf / ct)
}

/// The partial derivatives `(dW^-1/dphi, dW^-1/dtheta)` of [`body_to_euler_rates`].
pub fn body_to_euler_rates_partials<T: Real>(phi: T, theta: T) -> [Matrix3<T>; 2] {
    let (sf, cf) = sin_cos(phi);
    let (st, ct) = sin_cos(theta);
    let tt = st / ct;
    let sec2 = T::one() / (ct * ct);
    let z = T::zero();
    let d_phi = Matrix3::new(z, tt * cf, -tt * sf, z, -sf, -cf, z, cf / ct, -sf / ct);
    let d_theta = Matrix3::new(
        z,
        sf * sec2,
        cf * sec2,
        z,
        z,
        z,
        z,
        sf * st * sec2,
        cf * st * sec2,
    );
    [d_phi, d_theta]
}

/// Z-Y-X Euler angles `[phi, theta, psi]` of a rotation matrix `r` (body
/// to world, `r = Rz(psi) Ry(theta) Rx(phi)`), with `theta` in
/// `[-pi/2, pi/2]` and `phi`, `psi` in `(-pi, pi]`.
///
/// With `c = hypot(r00, r10) = |cos theta|`: `psi = atan2(r10, r00)`,
/// `theta = atan2(-r20, c)`, and for that `psi`
///
/// ```text
/// phi = atan2(s_psi r02 - c_psi r12,  c_psi r11 - s_psi r01)
/// ```
///
/// an exact identity of `Rz Ry Rx` for any `psi` and `theta` (it gives
/// `sin phi` and `cos phi`), which is what makes this robust; on the other
/// branch `theta = atan2(-r20, c_psi r00 + s_psi r10)` (see
/// [`euler_from_rotation_near`]). At gimbal lock, `c <= 4 eps` (zero within the
/// rounding of the entries), only `phi - psi` (pitch up) or `phi + psi`
/// (pitch down) is defined: the split is `psi = 0`, the whole rotation
/// about the vertical in `phi`. Close to the lock `psi` is ill-conditioned
/// (it carries an error of about `eps / c`) but `phi` and `theta` follow it
/// exactly. Every angle comes from `atan2` of finite numbers, so a finite
/// `r` never gives NaN, and [`rotation`] of the result reproduces `r` to
/// rounding at, near and away from the lock.
pub fn euler_from_rotation<T: Real>(r: &Matrix3<T>) -> Vector3<T> {
    let psi = if locked(r) {
        T::zero()
    } else {
        r[(1, 0)].atan2(r[(0, 0)])
    };
    let mut e = angles_given_yaw(r, psi);
    // c_psi r00 + s_psi r10 is c for this psi up to rounding, which at the
    // lock could put theta an ulp beyond pi/2; c itself cannot.
    e[1] = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    e
}

/// [`euler_from_rotation`] on the branch nearest `near` (the previous
/// angles of a continuous history): of the two Euler triples of `r`,
/// `(phi, theta, psi)` and `(phi + pi, pi - theta, psi + pi)`, each shifted
/// by whole turns towards `near`, the one with the smaller sum of absolute
/// differences. At gimbal lock (see [`euler_from_rotation`]) yaw keeps
/// `near`'s yaw and roll takes the rest. A history through any attitude is
/// so continuous, and `theta` leaves `[-pi/2, pi/2]` (`cos theta` changes
/// sign) exactly when it passes the lock.
///
/// The shifted angles are `near` plus less than a turn, so they carry its
/// rounding: an error of about `eps |near|` each, which the rotation they
/// describe inherits (1e-8 at `|near|` = 1e8 rad in f64; beyond about
/// 1e15 rad in f64, or 1e6 in f32, whole turns are no longer resolved and
/// the angles no longer describe `r`). A history that winds up that far
/// should be re-wrapped (with [`euler_from_rotation`]) first.
pub fn euler_from_rotation_near<T: Real>(r: &Matrix3<T>, near: &Vector3<T>) -> Vector3<T> {
    if locked(r) {
        return unwrapped(angles_given_yaw(r, near[2]), near);
    }
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    let a = unwrapped(angles_given_yaw(r, unwrap(psi, near[2])), near);
    let b = unwrapped(angles_given_yaw(r, unwrap(psi + T::pi(), near[2])), near);
    if (b - near).abs().sum() < (a - near).abs().sum() {
        b
    } else {
        a
    }
}

/// `true` when `|cos theta| = hypot(r00, r10)` is zero within the rounding
/// of a rotation matrix's entries, so that `atan2(r10, r00)` is noise.
fn locked<T: Real>(r: &Matrix3<T>) -> bool {
    !(r[(0, 0)].hypot(r[(1, 0)]) > c::<T>(4.0) * T::default_epsilon())
}

/// `[phi, theta, psi]` of `r` for the given `psi` (see [`euler_from_rotation`]).
fn angles_given_yaw<T: Real>(r: &Matrix3<T>, psi: T) -> Vector3<T> {
    let (sp, cp) = sin_cos(psi);
    let phi = (sp * r[(0, 2)] - cp * r[(1, 2)]).atan2(cp * r[(1, 1)] - sp * r[(0, 1)]);
    let theta = (-r[(2, 0)]).atan2(cp * r[(0, 0)] + sp * r[(1, 0)]);
    Vector3::new(phi, theta, psi)
}

/// `a` shifted by whole turns to within half a turn of `reference`.
fn unwrap<T: Real>(a: T, reference: T) -> T {
    let turn = T::two_pi();
    a + turn * ((reference - a) / turn).round()
}

fn unwrapped<T: Real>(e: Vector3<T>, near: &Vector3<T>) -> Vector3<T> {
    Vector3::from_fn(|k, _| unwrap(e[k], near[k]))
}

/// The skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v[2], v[1], v[2], z, -v[0], -v[1], v[0], z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_with_unit_determinant() {
        for &(f, t, p) in &[(0.1, -0.4, 2.0), (1.2, 0.7, -3.0), (-2.5, 1.4, 0.3)] {
            let r = rotation::<f64>(f, t, p);
            let e = r.transpose() * r - Matrix3::identity();
            assert!(e.norm() < 1e-14, "R'R - I = {}", e.norm());
            assert!((r.determinant() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn rotation_is_rz_ry_rx() {
        let (f, t, p) = (0.3_f64, -0.2, 1.1);
        let rx = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), f);
        let ry = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), t);
        let rz = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), p);
        let r = (rz * ry * rx).into_inner();
        assert!((r - rotation(f, t, p)).norm() < 1e-14);
    }

    #[test]
    fn w_times_w_inverse_is_identity() {
        for &(f, t) in &[(0.1, -0.4), (1.2, 0.7), (-2.5, 1.4), (3.0, -1.3)] {
            let e =
                euler_rates_to_body::<f64>(f, t) * body_to_euler_rates(f, t) - Matrix3::identity();
            assert!(e.norm() < 1e-12, "W W^-1 - I = {}", e.norm());
        }
    }

    #[test]
    fn partials_match_finite_differences() {
        let (f, t, p) = (0.4_f64, -0.3, 0.9);
        let h = 1e-6;
        let d = rotation_partials(f, t, p);
        let fd = [
            (rotation(f + h, t, p) - rotation(f - h, t, p)) / (2.0 * h),
            (rotation(f, t + h, p) - rotation(f, t - h, p)) / (2.0 * h),
            (rotation(f, t, p + h) - rotation(f, t, p - h)) / (2.0 * h),
        ];
        for k in 0..3 {
            assert!((d[k] - fd[k]).norm() < 1e-8);
        }
        let dw = body_to_euler_rates_partials(f, t);
        let fdw = [
            (body_to_euler_rates(f + h, t) - body_to_euler_rates(f - h, t)) / (2.0 * h),
            (body_to_euler_rates(f, t + h) - body_to_euler_rates(f, t - h)) / (2.0 * h),
        ];
        for k in 0..2 {
            assert!((dw[k] - fdw[k]).norm() < 1e-8);
        }
    }
}
