//! The nominal state, the IMU sample, and one step of the IMU kinematics
//! with its error-state transition matrix (Solà 2017, sec. 5.4 and 7.2).

use crate::error::{finite, EstimateError};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use quad_model::scalar::{all_finite, c};
use quad_model::{Real, RigidState};

/// Dimension of the error state `dx = [dp, dv, dtheta, dbg, dba]`.
pub const ERROR_DIM: usize = 15;

/// Offsets of the blocks of the error state (each 3 long).
pub mod index {
    /// Position error, world frame \[m\].
    pub const POSITION: usize = 0;
    /// Velocity error, world frame \[m/s\].
    pub const VELOCITY: usize = 3;
    /// Attitude error, a rotation vector in the body frame \[rad\]:
    /// `q_true = q (x) Exp(dtheta)`.
    pub const ATTITUDE: usize = 6;
    /// Gyro bias error \[rad/s\].
    pub const GYRO_BIAS: usize = 9;
    /// Accelerometer bias error \[m/s^2\].
    pub const ACCEL_BIAS: usize = 12;
}

/// The error-state covariance, 15 x 15.
pub type Covariance<T> = SMatrix<T, ERROR_DIM, ERROR_DIM>;
/// An error-state vector.
pub type ErrorState<T> = SVector<T, ERROR_DIM>;

/// One IMU sample, body frame, held over the interval that follows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample<T: Real> {
    /// Gyro: body rates plus bias and noise \[rad/s\].
    pub gyro: Vector3<T>,
    /// Accelerometer: specific force `R^T (a - g)` plus bias and noise
    /// \[m/s^2\] (at rest and level it reads `+g` along body z).
    pub accel: Vector3<T>,
}

impl<T: Real> ImuSample<T> {
    /// A sample from its two vectors.
    pub fn new(gyro: Vector3<T>, accel: Vector3<T>) -> Self {
        Self { gyro, accel }
    }

    /// [`EstimateError::NonFinite`] naming `gyro` or `accel`.
    pub fn validate(&self) -> Result<(), EstimateError> {
        finite("gyro", &self.gyro)?;
        finite("accel", &self.accel)
    }
}

/// The nominal state of the error-state filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nominal<T: Real> {
    /// Position, world frame \[m\].
    pub position: Vector3<T>,
    /// Velocity, world frame \[m/s\].
    pub velocity: Vector3<T>,
    /// Attitude, body to world (Hamilton, as [`RigidState::attitude`]).
    pub attitude: UnitQuaternion<T>,
    /// Gyro bias \[rad/s\].
    pub gyro_bias: Vector3<T>,
    /// Accelerometer bias \[m/s^2\].
    pub accel_bias: Vector3<T>,
}

impl<T: Real> Default for Nominal<T> {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
        }
    }
}

impl<T: Real> Nominal<T> {
    /// At rest at `position` with `attitude`, biases zero.
    pub fn at_rest(position: Vector3<T>, attitude: UnitQuaternion<T>) -> Self {
        Self {
            position,
            attitude,
            ..Self::default()
        }
    }

    /// `true` when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.position)
            && all_finite(&self.velocity)
            && all_finite(&self.attitude.coords)
            && all_finite(&self.gyro_bias)
            && all_finite(&self.accel_bias)
    }

    /// The rigid-body state the controllers fly on, with the body rates of
    /// a gyro reading corrected by the bias estimate.
    pub fn rigid(&self, gyro: &Vector3<T>) -> RigidState<T> {
        RigidState {
            position: self.position,
            velocity: self.velocity,
            attitude: self.attitude,
            rates: gyro - self.gyro_bias,
        }
    }

    /// The nominal state composed with an error `dx` (Solà eq. 282-283):
    /// additive for vectors, `q (x) Exp(dtheta)` for the attitude.
    pub fn inject(&self, dx: &ErrorState<T>) -> Self {
        let d = |k: usize| dx.fixed_rows::<3>(k).into_owned();
        let q = self.attitude * UnitQuaternion::from_scaled_axis(d(index::ATTITUDE));
        Self {
            position: self.position + d(index::POSITION),
            velocity: self.velocity + d(index::VELOCITY),
            attitude: UnitQuaternion::new_normalize(q.into_inner()),
            gyro_bias: self.gyro_bias + d(index::GYRO_BIAS),
            accel_bias: self.accel_bias + d(index::ACCEL_BIAS),
        }
    }

    /// The error `dx` with `truth = self.inject(dx)`: differences, and
    /// `Log(q^-1 q_truth)` for the attitude (the NEES of the tests).
    pub fn error_to(&self, truth: &Self) -> ErrorState<T> {
        let mut dx = ErrorState::zeros();
        let mut put = |k: usize, v: Vector3<T>| dx.fixed_rows_mut::<3>(k).copy_from(&v);
        put(index::POSITION, truth.position - self.position);
        put(index::VELOCITY, truth.velocity - self.velocity);
        put(
            index::ATTITUDE,
            (self.attitude.inverse() * truth.attitude).scaled_axis(),
        );
        put(index::GYRO_BIAS, truth.gyro_bias - self.gyro_bias);
        put(index::ACCEL_BIAS, truth.accel_bias - self.accel_bias);
        dx
    }
}

/// One step of the nominal kinematics over `dt` with the IMU sample held
/// (Solà eq. 260, biases constant), and the error-state transition matrix
/// `F` of the same step (Solà eq. 269-270, in this crate's block order),
/// kept as its blocks ([`Transition`]):
///
/// ```text
/// a = R (a_m - b_a) + g,   w = w_m - b_g,   R = R(q)
/// p <- p + v dt + a dt^2 / 2
/// v <- v + a dt
/// q <- q (x) Exp(w dt)
///
///       | I  I dt  -R [a_m - b_a]x dt^2/2  0     -R dt^2/2 |
///       | 0  I    -R [a_m - b_a]x dt      0     -R dt     |
/// F  =  | 0  0     Exp(w dt)^T           -I dt   0         |
///       | 0  0     0                      I      0         |
///       | 0  0     0                      0      I         |
/// ```
///
/// The position row keeps the `dt^2 / 2` terms Solà drops: they are exact
/// for the nominal step above and cost nothing. What `F` still drops is
/// the right Jacobian of `Exp` in the bias column, `J_r(w dt) = I +
/// O(|w| dt)`.
pub(crate) fn step<T: Real>(
    x: &Nominal<T>,
    imu: &ImuSample<T>,
    gravity: T,
    dt: T,
) -> (Nominal<T>, Transition<T>) {
    let r = x.attitude.to_rotation_matrix().into_inner();
    let f_body = imu.accel - x.accel_bias;
    let w = imu.gyro - x.gyro_bias;
    let a = r * f_body - Vector3::z() * gravity;
    let dq = UnitQuaternion::from_scaled_axis(w * dt);
    let next = Nominal {
        position: x.position + x.velocity * dt + a * (dt * dt * c::<T>(0.5)),
        velocity: x.velocity + a * dt,
        attitude: UnitQuaternion::new_normalize((x.attitude * dq).into_inner()),
        ..*x
    };
    let f = Transition {
        r,
        f_body,
        rot_t: dq.to_rotation_matrix().into_inner().transpose(),
        dt,
    };
    (next, f)
}

/// The error-state transition matrix `F` of one [`step`] by its blocks:
/// of its 25 3 x 3 blocks, 5 are the identity, 14 zero, 2 multiples of
/// the identity; the rest are `R`, `R [a_m - b_a]x` and `Exp(w dt)^T`
/// times a scalar. [`Transition::apply`] multiplies by `F` without
/// forming it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Transition<T: Real> {
    /// `R(q)`, body to world, at the start of the step.
    pub r: Matrix3<T>,
    /// `a_m - b_a`, the specific force in the body frame.
    pub f_body: Vector3<T>,
    /// `Exp(w dt)^T`.
    pub rot_t: Matrix3<T>,
    /// The step \[s\].
    pub dt: T,
}

impl<T: Real> Transition<T> {
    /// `M <- F M` in place, column by column: with `m_p`, `m_v`, ... the
    /// 3-blocks of a column of `M` and `c = -R ([a_m - b_a]x m_theta +
    /// m_ba) dt` shared by the position and velocity rows,
    ///
    /// ```text
    /// m_p     <- m_p + dt m_v + (dt/2) c
    /// m_v     <- m_v + c
    /// m_theta <- Exp(w dt)^T m_theta - dt m_bg
    /// m_bg, m_ba unchanged
    /// ```
    ///
    /// 39 multiplications per column (585 in all) instead of the 3375 of
    /// the dense product; equal to it to rounding (the test module keeps
    /// the dense `F`).
    pub fn apply(&self, m: &mut Covariance<T>) {
        use index::*;
        let dt = self.dt;
        let half_dt = dt * c::<T>(0.5);
        let f = [self.f_body[0], self.f_body[1], self.f_body[2]];
        // The columns of M as arrays (nalgebra's storage is column-major):
        // written out, without the generic products' loops.
        for col in m.data.0.iter_mut() {
            let block = |k: usize| [col[k], col[k + 1], col[k + 2]];
            let (p, v, theta, bg, ba) = (
                block(POSITION),
                block(VELOCITY),
                block(ATTITUDE),
                block(GYRO_BIAS),
                block(ACCEL_BIAS),
            );
            let cross = [
                f[1] * theta[2] - f[2] * theta[1] + ba[0],
                f[2] * theta[0] - f[0] * theta[2] + ba[1],
                f[0] * theta[1] - f[1] * theta[0] + ba[2],
            ];
            let shared = mat_vec(&self.r, &cross);
            let rotated = mat_vec(&self.rot_t, &theta);
            for i in 0..3 {
                let s = -shared[i] * dt;
                col[POSITION + i] = p[i] + v[i] * dt + s * half_dt;
                col[VELOCITY + i] = v[i] + s;
                col[ATTITUDE + i] = rotated[i] - bg[i] * dt;
            }
        }
    }
}

/// `m v` for a 3 x 3 matrix, written out.
#[inline(always)]
pub(crate) fn mat_vec<T: Real>(m: &Matrix3<T>, v: &[T; 3]) -> [T; 3] {
    let a = &m.data.0; // a[column][row]
    [
        a[0][0] * v[0] + a[1][0] * v[1] + a[2][0] * v[2],
        a[0][1] * v[0] + a[1][1] * v[1] + a[2][1] * v[2],
        a[0][2] * v[0] + a[1][2] * v[1] + a[2][2] * v[2],
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use quad_model::rotation::skew;

    /// The dense `F` of [`step`]'s documentation, the reference
    /// [`Transition::apply`] and the filter's propagation are tested
    /// against.
    pub(crate) fn dense<T: Real>(t: &Transition<T>) -> Covariance<T> {
        let mut f = Covariance::identity();
        let i3 = Matrix3::identity();
        let mut put = |row: usize, col: usize, m: Matrix3<T>| {
            f.fixed_view_mut::<3, 3>(row, col).copy_from(&m);
        };
        use index::*;
        let dt = t.dt;
        put(POSITION, VELOCITY, i3 * dt);
        let half_dt2 = dt * dt * c::<T>(0.5);
        let r_f = t.r * skew(&t.f_body);
        put(POSITION, ATTITUDE, -r_f * half_dt2);
        put(POSITION, ACCEL_BIAS, -t.r * half_dt2);
        put(VELOCITY, ATTITUDE, -r_f * dt);
        put(VELOCITY, ACCEL_BIAS, -t.r * dt);
        put(ATTITUDE, ATTITUDE, t.rot_t);
        put(ATTITUDE, GYRO_BIAS, -i3 * dt);
        f
    }

    fn state() -> Nominal<f64> {
        Nominal {
            position: Vector3::new(0.3, -0.2, 1.0),
            velocity: Vector3::new(0.5, 0.1, -0.2),
            attitude: UnitQuaternion::from_euler_angles(0.2, -0.1, 0.7),
            gyro_bias: Vector3::new(0.01, -0.02, 0.005),
            accel_bias: Vector3::new(0.05, 0.02, -0.03),
        }
    }

    /// `F` against central differences of the nominal step through the
    /// error injection: `F e_k ~ (x(+h e_k) (-) x(-h e_k)) / 2h`, the
    /// verification the analytic Jacobian must pass, not its own output.
    #[test]
    fn transition_matrix_matches_finite_differences() {
        let x = state();
        let imu = ImuSample::new(Vector3::new(0.4, -0.3, 0.8), Vector3::new(0.6, -0.4, 9.9));
        let dt = 0.01;
        let (next, t) = step(&x, &imu, 9.81, dt);
        let f = dense(&t);
        let h = 1e-6;
        for k in 0..ERROR_DIM {
            let mut e = ErrorState::zeros();
            e[k] = h;
            let plus = step(&x.inject(&e), &imu, 9.81, dt).0;
            let minus = step(&x.inject(&-e), &imu, 9.81, dt).0;
            let col = (next.error_to(&plus) - next.error_to(&minus)) / (2.0 * h);
            let err = (col - f.column(k)).amax();
            // F drops O(|w| dt^2) ~ 1e-4 of the bias-attitude coupling.
            assert!(err < 2e-4, "column {k}: {err:e}");
        }
    }

    /// `F M` by blocks against the dense product, for a full `M` with
    /// entries of both signs: equal to rounding (relative 1e-14).
    #[test]
    fn blockwise_product_is_the_dense_one() {
        let x = state();
        let imu = ImuSample::new(Vector3::new(0.4, -0.3, 0.8), Vector3::new(0.6, -0.4, 9.9));
        for dt in [1e-3, 0.01, 0.05] {
            let (_, t) = step(&x, &imu, 9.81, dt);
            let m = Covariance::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 - 4.7);
            let dense = dense(&t) * m;
            let mut blockwise = m;
            t.apply(&mut blockwise);
            let err = (blockwise - dense).amax() / dense.amax();
            assert!(err < 1e-14, "dt {dt}: {err:e}");
        }
    }

    #[test]
    fn injection_and_error_are_inverse() {
        let x = state();
        let mut dx = ErrorState::zeros();
        for k in 0..ERROR_DIM {
            dx[k] = 0.01 * (k as f64 - 7.0);
        }
        let back = x.error_to(&x.inject(&dx));
        assert!((back - dx).amax() < 1e-12, "{:e}", (back - dx).amax());
    }

    #[test]
    fn level_hover_is_an_equilibrium() {
        let x = Nominal::at_rest(Vector3::new(0.0, 0.0, 1.0), UnitQuaternion::identity());
        let imu = ImuSample::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81));
        let (next, _) = step(&x, &imu, 9.81, 1e-3);
        assert_eq!(next, x);
    }
}
