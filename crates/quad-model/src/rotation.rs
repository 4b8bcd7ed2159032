//! Rotation matrix and Euler-rate kinematics (thesis eq. 4-7 and 19-23).

use crate::scalar::Real;
use nalgebra::Matrix3;

/// `R = Rz(psi) Ry(theta) Rx(phi)`, body to world (thesis eq. 7; Beniak's
/// `Rot(eta)`; Belkheiri's `R`).
#[inline]
pub fn rotation<T: Real>(phi: T, theta: T, psi: T) -> Matrix3<T> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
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
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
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
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let z = T::zero();
    let o = T::one();
    Matrix3::new(o, z, -st, z, cf, sf * ct, z, -sf, cf * ct)
}

/// `W^-1`, mapping body rates to Euler rates (thesis eq. 23). The caller must
/// keep `cos(theta)` away from zero; [`crate::dynamics`] checks it.
#[inline]
pub fn body_to_euler_rates<T: Real>(phi: T, theta: T) -> Matrix3<T> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let tt = st / ct;
    let z = T::zero();
    Matrix3::new(T::one(), tt * sf, tt * cf, z, cf, -sf, z, sf / ct, cf / ct)
}

/// The partial derivatives `(dW^-1/dphi, dW^-1/dtheta)` of [`body_to_euler_rates`].
pub fn body_to_euler_rates_partials<T: Real>(phi: T, theta: T) -> [Matrix3<T>; 2] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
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

/// The skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew<T: Real>(v: &nalgebra::Vector3<T>) -> Matrix3<T> {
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
