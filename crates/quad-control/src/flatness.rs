//! The attitude a thrust direction and a heading imply, with its body rates
//! and angular acceleration: the differential-flatness map of a quadrotor
//! (Mellinger and Kumar, "Minimum snap trajectory generation and control for
//! quadrotors", ICRA 2011, section III) in the frame construction of Lee,
//! Leok and McClamroch, "Geometric tracking control of a quadrotor UAV on
//! SE(3)", CDC 2010 (section III, the desired attitude `R_d`).
//!
//! With `A` the specific force the thrust must supply (world frame, m/s^2:
//! `A = a + g e3` for a desired acceleration `a`) and the heading
//! `h = [cos psi, sin psi, 0]`:
//!
//! ```text
//! b3 = A / |A|                       thrust axis
//! b2 = (b3 x h) / |b3 x h|           (Lee: b2d = b3d x b1d / |b3d x b1d|)
//! b1 = b2 x b3                       R_d = [b1 b2 b3]
//! hat(W_d)  = R_d^T dR_d/dt          so W_d  = [b3 . b2', b1 . b3', b2 . b1']
//! hat(W_d') = dR_d/dt^T dR_d/dt + R_d^T d2R_d/dt2
//!                                    so W_d' = [b3' . b2' + b3 . b2'',
//!                                               b1' . b3' + b1 . b3'',
//!                                               b2' . b1' + b2 . b1'']
//! ```
//!
//! (primes on the `b_i` are time derivatives). The derivatives of a normalised vector
//! `u = v / |v|` follow from `n = |v|`, `n' = u . v'`:
//!
//! ```text
//! u'  = (v' - u n') / n
//! u'' = (v'' - u n'') / n - 2 u' n' / n,    n'' = u' . v' + u . v''
//! ```
//!
//! [`reference_attitude`] applies the map to the reference itself,
//! `A_ref = a_d + g e3` with `A_ref' = jerk` and `A_ref'' = snap`: the
//! attitude, rates and angular acceleration the reference implies, which
//! the controllers feed forward. (The controllers' own `A` adds feedback,
//! whose derivatives would need the measured acceleration; [`frame`] gives
//! the attitude of that `A` without derivatives. The two agree at zero
//! tracking error. Feeding forward the rates of the feedback's `A` with the
//! reference's jerk instead mixes the two and is wrong when feedback
//! dominates: `|A|` small with the reference's jerk gives huge rates.)
//!
//! # Where the map is undefined
//!
//! When `|A|` is below [`MIN_SPECIFIC_FORCE`] (a commanded free fall) the
//! thrust axis has no direction, and when `|b3 x h|` is below
//! [`MIN_HEADING_SINE`] (thrust axis along the heading) the heading does not
//! fix `b1`. There the frame falls back on the current attitude (its z axis
//! for `b3`; its x or y axis, whichever is further from `b3`, for the
//! heading) and the rates and acceleration are zero: the result is always
//! finite for finite input, and [`DesiredAttitude::degenerate`] says so.

use crate::reference::Reference;
use nalgebra::{Matrix3, Vector3};
use quad_model::scalar::{c, sin_cos, Real};

/// Specific force (m/s^2) below which the thrust axis counts as undefined.
pub const MIN_SPECIFIC_FORCE: f64 = 1e-3;

/// `|b3 x h|` below which the heading counts as undefined (the thrust axis
/// within 0.06 degrees of the heading).
pub const MIN_HEADING_SINE: f64 = 1e-3;

/// A desired attitude with its body rates and angular acceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesiredAttitude<T> {
    /// `R_d = [b1 b2 b3]`, body to world.
    pub rotation: Matrix3<T>,
    /// `W_d`, body rates of `R_d` in its own frame, rad/s.
    pub rate: Vector3<T>,
    /// `W_d'`, rad/s^2.
    pub acceleration: Vector3<T>,
    /// The map was undefined (see the module documentation): the frame
    /// came from the current attitude and the rates are zero.
    pub degenerate: bool,
}

/// The flat outputs the map needs: the specific force and heading with
/// their first two time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustAndHeading<T> {
    /// Specific force `A` (world frame), m/s^2.
    pub force: Vector3<T>,
    /// `A'`, m/s^3.
    pub force_rate: Vector3<T>,
    /// `A''`, m/s^4.
    pub force_acceleration: Vector3<T>,
    /// Heading `psi`, rad.
    pub yaw: T,
    /// `psi'`, rad/s.
    pub yaw_rate: T,
    /// `psi''`, rad/s^2.
    pub yaw_acceleration: T,
}

/// `u = v / |v|` and its first two derivatives, from `v`, `v'`, `v''`.
fn unit_with_derivatives<T: Real>(
    v: &Vector3<T>,
    vd: &Vector3<T>,
    vdd: &Vector3<T>,
) -> [Vector3<T>; 3] {
    let n = v.norm();
    let u = v / n;
    let nd = u.dot(vd);
    let ud = (vd - u * nd) / n;
    let ndd = ud.dot(vd) + u.dot(vdd);
    let udd = (vdd - u * ndd) / n - ud * (c::<T>(2.0) * nd / n);
    [u, ud, udd]
}

/// The attitude of thrust along `f.force` at heading `f.yaw`, with its
/// rates and angular acceleration (see the module documentation).
/// `current` is the present attitude, used only where the map is undefined.
pub fn desired_attitude<T: Real>(
    f: &ThrustAndHeading<T>,
    current: &Matrix3<T>,
) -> DesiredAttitude<T> {
    let (s, co) = sin_cos(f.yaw);
    let h = Vector3::new(co, s, T::zero());
    let h_perp = Vector3::new(-s, co, T::zero());
    if f.force.norm() < c(MIN_SPECIFIC_FORCE) {
        return fallback(&current.column(2).into_owned(), &h, current);
    }
    let [b3, b3d, b3dd] = unit_with_derivatives(&f.force, &f.force_rate, &f.force_acceleration);
    let cr = b3.cross(&h);
    if cr.norm() < c(MIN_HEADING_SINE) {
        return fallback(&b3, &h, current);
    }
    let hd = h_perp * f.yaw_rate;
    let hdd = h_perp * f.yaw_acceleration - h * (f.yaw_rate * f.yaw_rate);
    let crd = b3d.cross(&h) + b3.cross(&hd);
    let crdd = b3dd.cross(&h) + b3d.cross(&hd) * c::<T>(2.0) + b3.cross(&hdd);
    let [b2, b2d, b2dd] = unit_with_derivatives(&cr, &crd, &crdd);
    let b1 = b2.cross(&b3);
    let b1d = b2d.cross(&b3) + b2.cross(&b3d);
    let b1dd = b2dd.cross(&b3) + b2d.cross(&b3d) * c::<T>(2.0) + b2.cross(&b3dd);
    DesiredAttitude {
        rotation: Matrix3::from_columns(&[b1, b2, b3]),
        rate: Vector3::new(b3.dot(&b2d), b1.dot(&b3d), b2.dot(&b1d)),
        acceleration: Vector3::new(
            b3d.dot(&b2d) + b3.dot(&b2dd),
            b1d.dot(&b3d) + b1.dot(&b3dd),
            b2d.dot(&b1d) + b2.dot(&b1dd),
        ),
        degenerate: false,
    }
}

/// The frame with thrust axis `b3` and the heading `h`, or the current x or
/// y axis where `h` is along `b3`; zero rates.
fn fallback<T: Real>(b3: &Vector3<T>, h: &Vector3<T>, current: &Matrix3<T>) -> DesiredAttitude<T> {
    let mut cr = b3.cross(h);
    if cr.norm() < c(MIN_HEADING_SINE) {
        let x = b3.cross(&current.column(0));
        let y = b3.cross(&current.column(1));
        cr = if x.norm() >= y.norm() { x } else { y };
    }
    let b2 = cr.normalize();
    DesiredAttitude {
        rotation: Matrix3::from_columns(&[b2.cross(b3), b2, *b3]),
        rate: Vector3::zeros(),
        acceleration: Vector3::zeros(),
        degenerate: true,
    }
}

/// The attitude with thrust along `force` at heading `yaw`, without
/// derivatives (`current` where the map is undefined, as in
/// [`desired_attitude`]), and whether it was.
pub fn frame<T: Real>(force: &Vector3<T>, yaw: T, current: &Matrix3<T>) -> (Matrix3<T>, bool) {
    let (s, co) = sin_cos(yaw);
    let h = Vector3::new(co, s, T::zero());
    let n = force.norm();
    let b3 = if n < c(MIN_SPECIFIC_FORCE) {
        return (
            fallback(&current.column(2).into_owned(), &h, current).rotation,
            true,
        );
    } else {
        force / n
    };
    let cr = b3.cross(&h);
    if cr.norm() < c(MIN_HEADING_SINE) {
        return (fallback(&b3, &h, current).rotation, true);
    }
    let b2 = cr.normalize();
    (Matrix3::from_columns(&[b2.cross(&b3), b2, b3]), false)
}

/// The attitude, rates and angular acceleration the reference implies:
/// [`desired_attitude`] of `A_ref = a_d + g e3`, its jerk and snap, and
/// the yaw with its derivatives.
pub fn reference_attitude<T: Real>(
    r: &Reference<T>,
    gravity: T,
    current: &Matrix3<T>,
) -> DesiredAttitude<T> {
    let mut force = r.acceleration;
    force.z += gravity;
    desired_attitude(
        &ThrustAndHeading {
            force,
            force_rate: r.jerk,
            force_acceleration: r.snap,
            yaw: r.yaw,
            yaw_rate: r.yaw_rate,
            yaw_acceleration: r.yaw_acceleration,
        },
        current,
    )
}

/// `vee` of a 3 x 3 matrix's skew part: `[S32, S13, S21]` of `(M - M') / 2`.
#[inline]
pub fn vee_skew<T: Real>(m: &Matrix3<T>) -> Vector3<T> {
    let h = c::<T>(0.5);
    Vector3::new(
        (m[(2, 1)] - m[(1, 2)]) * h,
        (m[(0, 2)] - m[(2, 0)]) * h,
        (m[(1, 0)] - m[(0, 1)]) * h,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::rotation::rotation;

    /// A smooth specific-force and heading history: `A(t)` and `psi(t)`
    /// with their exact derivatives.
    fn history(t: f64) -> ThrustAndHeading<f64> {
        let a = |t: f64| {
            Vector3::new(
                3.0 * (1.3 * t).sin(),
                -2.0 * (0.7 * t).cos() + t * t,
                9.81 + 4.0 * (2.1 * t).sin(),
            )
        };
        let ad = |t: f64| {
            Vector3::new(
                3.9 * (1.3 * t).cos(),
                1.4 * (0.7 * t).sin() + 2.0 * t,
                8.4 * (2.1 * t).cos(),
            )
        };
        let add = |t: f64| {
            Vector3::new(
                -5.07 * (1.3 * t).sin(),
                0.98 * (0.7 * t).cos() + 2.0,
                -17.64 * (2.1 * t).sin(),
            )
        };
        ThrustAndHeading {
            force: a(t),
            force_rate: ad(t),
            force_acceleration: add(t),
            yaw: 0.4 + 0.8 * (1.1 * t).sin(),
            yaw_rate: 0.88 * (1.1 * t).cos(),
            yaw_acceleration: -0.968 * (1.1 * t).sin(),
        }
    }

    #[test]
    fn frame_is_a_rotation_with_thrust_along_b3_and_heading_in_the_b1_b3_plane() {
        for k in 0..20 {
            let f = history(0.37 * k as f64);
            let d = desired_attitude(&f, &Matrix3::identity());
            let r = d.rotation;
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            assert!((r.column(2) - f.force.normalize()).norm() < 1e-14);
            let h = Vector3::new(f.yaw.cos(), f.yaw.sin(), 0.0);
            assert!(r.column(1).dot(&h).abs() < 1e-14, "b2 is normal to h");
            assert!(r.column(0).dot(&h) > 0.0, "b1 points along the heading");
            assert!(!d.degenerate);
        }
    }

    /// The rates and angular acceleration against central differences of
    /// `R_d(t)`: `hat(W_d) = R_d' dR_d/dt`, and `W_d'` against differences
    /// of `W_d`.
    #[test]
    fn rates_and_acceleration_match_finite_differences() {
        let h = 1e-5;
        for k in 0..20 {
            let t = 0.41 * k as f64;
            let at = |t: f64| desired_attitude(&history(t), &Matrix3::identity());
            let d = at(t);
            let rdot = (at(t + h).rotation - at(t - h).rotation) / (2.0 * h);
            let w_fd = vee_skew(&(d.rotation.transpose() * rdot));
            assert!((w_fd - d.rate).norm() < 1e-7, "{t}: {w_fd} vs {}", d.rate);
            let wd_fd = (at(t + h).rate - at(t - h).rate) / (2.0 * h);
            assert!((wd_fd - d.acceleration).norm() < 1e-6, "{t}");
        }
    }

    #[test]
    fn hover_at_a_heading_is_the_yaw_rotation_spinning_at_the_yaw_rate() {
        let f = ThrustAndHeading {
            force: Vector3::new(0.0, 0.0, 9.81),
            force_rate: Vector3::zeros(),
            force_acceleration: Vector3::zeros(),
            yaw: 0.7,
            yaw_rate: 0.3,
            yaw_acceleration: -0.2,
        };
        let d = desired_attitude(&f, &Matrix3::identity());
        assert!((d.rotation - rotation(0.0, 0.0, 0.7)).norm() < 1e-15);
        assert!((d.rate - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-15);
        assert!((d.acceleration - Vector3::new(0.0, 0.0, -0.2)).norm() < 1e-15);
    }

    #[test]
    fn undefined_directions_fall_back_on_the_current_attitude() {
        let current = rotation(0.3, -0.2, 1.0);
        let mut f = history(0.5);
        f.force = Vector3::zeros();
        let d = desired_attitude(&f, &current);
        assert!(d.degenerate);
        assert!((d.rotation.column(2) - current.column(2)).norm() < 1e-15);
        assert_eq!(d.rate, Vector3::zeros());
        // Thrust axis exactly along the heading.
        f.force = Vector3::new(5.0, 0.0, 0.0);
        f.yaw = 0.0;
        let d = desired_attitude(&f, &current);
        assert!(d.degenerate);
        let r = d.rotation;
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        assert!((r.column(2) - Vector3::x()).norm() < 1e-15);
        // Single precision: finite and a rotation.
        let f32_case = ThrustAndHeading::<f32> {
            force: Vector3::new(0.0, 0.0, 1e-6),
            force_rate: Vector3::new(1.0, 0.0, 0.0),
            force_acceleration: Vector3::zeros(),
            yaw: 0.0,
            yaw_rate: 0.0,
            yaw_acceleration: 0.0,
        };
        let d = desired_attitude(&f32_case, &Matrix3::identity());
        assert!(d.degenerate && d.rotation.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn frame_is_the_desired_attitude_without_derivatives() {
        let current = rotation(0.3, -0.2, 1.0);
        for k in 0..10 {
            let f = history(0.7 * k as f64);
            let (r, degenerate) = frame(&f.force, f.yaw, &current);
            assert!(!degenerate);
            assert!((r - desired_attitude(&f, &current).rotation).norm() < 1e-15);
        }
        let (r, degenerate) = frame(&Vector3::zeros(), 0.3, &current);
        assert!(degenerate && (r.column(2) - current.column(2)).norm() < 1e-15);
    }
}
