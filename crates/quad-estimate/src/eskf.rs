//! The error-state (multiplicative) extended Kalman filter: IMU
//! propagation, gated Joseph-form updates, and the reset path. The
//! equations are in the [crate documentation](crate#the-error-state-filter).

use crate::config::Config;
use crate::error::{non_negative, EstimateError};
use crate::measurement::{self, Measurement, Model, Source};
use crate::nominal::{index, mat_vec, step, Covariance, ErrorState, ImuSample, Nominal, ERROR_DIM};
use nalgebra::{Matrix3, SMatrix, SVector};
use quad_model::rotation::skew;
use quad_model::scalar::{all_finite, c, to_f64};
use quad_model::Real;

/// Initial standard deviations of the error state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty<T> {
    /// Position, per axis \[m\].
    pub position: T,
    /// Velocity, per axis \[m/s\].
    pub velocity: T,
    /// Attitude, per axis of the rotation vector \[rad\].
    pub attitude: T,
    /// Gyro bias, per axis \[rad/s\].
    pub gyro_bias: T,
    /// Accelerometer bias, per axis \[m/s^2\].
    pub accel_bias: T,
}

impl<T: Real> Default for Uncertainty<T> {
    /// 1 m, 1 m/s, 0.5 rad (about 30 deg), 0.02 rad/s, 0.2 m/s^2.
    fn default() -> Self {
        Self {
            position: c(1.0),
            velocity: c(1.0),
            attitude: c(0.5),
            gyro_bias: c(0.02),
            accel_bias: c(0.2),
        }
    }
}

impl<T: Real> Uncertainty<T> {
    /// The diagonal covariance of these deviations, or the
    /// [`EstimateError::Parameter`] naming a negative or non-finite one.
    pub fn covariance(&self) -> Result<Covariance<T>, EstimateError> {
        let blocks = [
            ("initial position deviation", self.position),
            ("initial velocity deviation", self.velocity),
            ("initial attitude deviation", self.attitude),
            ("initial gyro bias deviation", self.gyro_bias),
            ("initial accel bias deviation", self.accel_bias),
        ];
        let mut p = Covariance::zeros();
        for (b, (name, s)) in blocks.into_iter().enumerate() {
            let s = non_negative(name, s)?;
            for k in 0..3 {
                p[(3 * b + k, 3 * b + k)] = s * s;
            }
        }
        Ok(p)
    }
}

/// What became of a measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fusion<T> {
    /// Fused; `nis` is its normalized innovation squared `y^T S^-1 y`.
    Accepted {
        /// Normalized innovation squared.
        nis: T,
    },
    /// Outside the gate: the filter is unchanged but for the source's
    /// rejection count.
    Rejected {
        /// Normalized innovation squared.
        nis: T,
        /// The gate it exceeded.
        threshold: T,
    },
    /// The filter was reinitialized from the measurement instead.
    Reset {
        /// Why.
        reason: ResetReason<T>,
    },
}

impl<T: Copy> Fusion<T> {
    /// The NIS of an accepted or rejected measurement.
    pub fn nis(&self) -> Option<T> {
        match *self {
            Fusion::Accepted { nis } | Fusion::Rejected { nis, .. } => Some(nis),
            Fusion::Reset { .. } => None,
        }
    }

    /// `true` for [`Fusion::Accepted`].
    pub fn accepted(&self) -> bool {
        matches!(self, Fusion::Accepted { .. })
    }
}

/// Why the filter reinitialized from a measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResetReason<T> {
    /// The caller asked for it ([`Eskf::reset`]).
    Requested,
    /// The source's measurements were rejected this many times in a row
    /// (at least [`crate::Health::max_rejections`]): the filter, not the
    /// sensor, is taken to be wrong.
    Rejections {
        /// The source.
        source: Source,
        /// Consecutive rejections.
        count: u32,
    },
    /// A variance of a component the measurement observes exceeded
    /// [`crate::Health::max_variance`] (or was not finite).
    Variance {
        /// Error-state index (see [`crate::index`]).
        index: usize,
        /// Its variance.
        variance: T,
    },
}

/// Everything the filter remembers: nominal state, covariance and the
/// rejection counts. [`Eskf::snapshot`] and [`Eskf::restore`] move it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterState<T: Real> {
    nominal: Nominal<T>,
    covariance: Covariance<T>,
    rejections: [u32; 4],
}

impl<T: Real> FilterState<T> {
    /// The nominal state.
    pub fn nominal(&self) -> &Nominal<T> {
        &self.nominal
    }

    /// The error-state covariance.
    pub fn covariance(&self) -> &Covariance<T> {
        &self.covariance
    }
}

/// The error-state extended Kalman filter (see the [crate
/// documentation](crate#the-error-state-filter)).
///
/// Its memory is its configuration and a [`FilterState`]: one 15 x 15
/// covariance, the 16 numbers of the nominal state and four counters.
#[derive(Clone, Debug, PartialEq)]
pub struct Eskf<T: Real> {
    config: Config<T>,
    state: FilterState<T>,
}

impl<T: Real> Eskf<T> {
    /// A filter at `nominal` with the covariance of `uncertainty`. Errors:
    /// the first invalid parameter of `config` or `uncertainty`,
    /// [`EstimateError::NonFinite`] for a non-finite `nominal`.
    pub fn new(
        config: Config<T>,
        nominal: Nominal<T>,
        uncertainty: Uncertainty<T>,
    ) -> Result<Self, EstimateError> {
        config.validate()?;
        let covariance = uncertainty.covariance()?;
        if !nominal.is_finite() {
            return Err(EstimateError::NonFinite {
                what: "initial state",
            });
        }
        let mut nominal = nominal;
        nominal.attitude = quad_model::attitude(nominal.attitude.into_inner())?;
        Ok(Self {
            config,
            state: FilterState {
                nominal,
                covariance,
                rejections: [0; 4],
            },
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config<T> {
        &self.config
    }

    /// The nominal state: the estimate.
    pub fn nominal(&self) -> &Nominal<T> {
        &self.state.nominal
    }

    /// The error-state covariance, symmetric positive semi-definite.
    pub fn covariance(&self) -> &Covariance<T> {
        &self.state.covariance
    }

    /// Consecutive rejections of `source`'s measurements.
    pub fn rejections(&self, source: Source) -> u32 {
        self.state.rejections[source as usize]
    }

    /// A copy of everything the filter remembers.
    pub fn snapshot(&self) -> FilterState<T> {
        self.state
    }

    /// Back to a [`Eskf::snapshot`] (of this or another filter).
    pub fn restore(&mut self, state: &FilterState<T>) {
        self.state = *state;
    }

    /// Propagates over `dt` seconds with the IMU sample held (see
    /// [`crate::nominal`]'s step and the crate documentation):
    /// `P <- F P F^T + Q dt`, then symmetrized. `F` is applied by its
    /// blocks, twice: `F P F^T = F (F P)^T` for the symmetric `P`, without
    /// a dense 15 x 15 product.
    ///
    /// Errors (the filter unchanged): [`EstimateError::NonFinite`] for the
    /// sample, [`EstimateError::OutOfRange`] for a component beyond
    /// `max_gyro` or `max_accel`, [`EstimateError::Parameter`] for `dt`
    /// not in `(0, max_dt]`,
    /// [`EstimateError::Diverged`] if the result would not be finite.
    pub fn propagate(&mut self, imu: &ImuSample<T>, dt: T) -> Result<(), EstimateError> {
        imu.validate()?;
        for (what, v, limit) in [
            ("gyro", imu.gyro, self.config.max_gyro),
            ("accel", imu.accel, self.config.max_accel),
        ] {
            if !(v.amax() <= limit) {
                return Err(EstimateError::OutOfRange {
                    what,
                    value: to_f64(v.amax()),
                    limit: to_f64(limit),
                });
            }
        }
        if !(dt > T::zero() && dt <= self.config.max_dt) {
            return Err(EstimateError::Parameter {
                name: "dt",
                value: to_f64(dt),
            });
        }
        let (nominal, f) = step(&self.state.nominal, imu, self.config.gravity, dt);
        let n = &self.config.imu;
        // F (F P)^T = F P^T F^T = F P F^T: P is symmetric (every commit
        // symmetrizes it).
        let mut p = self.state.covariance;
        f.apply(&mut p);
        transpose(&mut p);
        f.apply(&mut p);
        symmetrize(&mut p);
        let densities = [
            (index::VELOCITY, n.accel_density),
            (index::ATTITUDE, n.gyro_density),
            (index::GYRO_BIAS, n.gyro_bias_walk),
            (index::ACCEL_BIAS, n.accel_bias_walk),
        ];
        for (block, sigma) in densities {
            for k in block..block + 3 {
                p[(k, k)] += sigma * sigma * dt;
            }
        }
        self.commit(nominal, p, "propagation")
    }

    /// Fuses one measurement, gated, or resets from it (see the crate
    /// documentation for the order of the checks).
    ///
    /// Errors (the filter unchanged): [`EstimateError::NonFinite`] or
    /// [`EstimateError::Model`] for a bad measurement,
    /// [`EstimateError::InnovationNotPositive`],
    /// [`EstimateError::Diverged`].
    pub fn fuse(&mut self, m: &Measurement<T>) -> Result<Fusion<T>, EstimateError> {
        let m = m.validated()?;
        if let Some(reason) = self.reset_reason(&m) {
            self.reset_from(&m)?;
            return Ok(Fusion::Reset { reason });
        }
        let (x, n) = (&self.state.nominal, &self.config.noise);
        let what = m.what();
        let fused = match m {
            Measurement::Pose { position, attitude } => {
                self.correct(what, &measurement::pose(x, n, &position, &attitude))
            }
            Measurement::GpsPosition(p) => self.correct(what, &measurement::gps_position(x, n, &p)),
            Measurement::GpsVelocity(v) => self.correct(what, &measurement::gps_velocity(x, n, &v)),
            Measurement::Baro(z) => self.correct(what, &measurement::baro(x, n, z)),
        }?;
        let count = &mut self.state.rejections[m.source() as usize];
        *count = if fused.accepted() {
            0
        } else {
            count.saturating_add(1)
        };
        Ok(fused)
    }

    /// Reinitializes the components `m` observes from it (a pose: position
    /// and attitude; GPS: position or velocity; barometer: altitude): the
    /// nominal values become the measured ones, their covariance the
    /// measurement noise, their correlations with the rest zero. Same
    /// errors as [`Eskf::fuse`].
    pub fn reset(&mut self, m: &Measurement<T>) -> Result<(), EstimateError> {
        self.reset_from(&m.validated()?)
    }

    /// Why `m` should reset the filter rather than be fused, if it should.
    fn reset_reason(&self, m: &Measurement<T>) -> Option<ResetReason<T>> {
        let source = m.source();
        let count = self.state.rejections[source as usize];
        if count >= self.config.health.max_rejections {
            return Some(ResetReason::Rejections { source, count });
        }
        let p = &self.state.covariance;
        let observed: &[usize] = match m {
            Measurement::Pose { .. } => &[0, 1, 2, 6, 7, 8],
            Measurement::GpsPosition(_) => &[0, 1, 2],
            Measurement::GpsVelocity(_) => &[3, 4, 5],
            Measurement::Baro(_) => &[2],
        };
        observed
            .iter()
            .find(|&&k| !(p[(k, k)] <= self.config.health.max_variance))
            .map(|&k| ResetReason::Variance {
                index: k,
                variance: p[(k, k)],
            })
    }

    fn reset_from(&mut self, m: &Measurement<T>) -> Result<(), EstimateError> {
        let (x, n) = (&self.state.nominal, &self.config.noise);
        let (indices, sigma): (&[usize], SVector<T, 6>) = match *m {
            Measurement::Pose { position, attitude } => {
                let model = measurement::pose(x, n, &position, &attitude);
                (&[0, 1, 2, 6, 7, 8], model.sigma)
            }
            Measurement::GpsPosition(p) => {
                let s = measurement::gps_position(x, n, &p).sigma;
                (
                    &[0, 1, 2],
                    SVector::<T, 6>::new(s[0], s[1], s[2], s[2], s[2], s[2]),
                )
            }
            Measurement::GpsVelocity(_) => (&[3, 4, 5], SVector::repeat(n.gps_velocity)),
            Measurement::Baro(_) => (&[2], SVector::repeat(n.baro)),
        };
        let mut p = self.state.covariance;
        for (j, &k) in indices.iter().enumerate() {
            p.row_mut(k).fill(T::zero());
            p.column_mut(k).fill(T::zero());
            p[(k, k)] = sigma[j] * sigma[j];
        }
        let nominal = measurement::overwrite(x, m);
        self.commit(nominal, p, "reset")?;
        self.state.rejections[m.source() as usize] = 0;
        Ok(())
    }

    /// The gated Joseph-form update for a measurement of dimension `M`
    /// (crate documentation, steps 1-5). Commits only an accepted update.
    fn correct<const M: usize>(
        &mut self,
        what: &'static str,
        model: &Model<T, M>,
    ) -> Result<Fusion<T>, EstimateError> {
        let p = &self.state.covariance;
        // P H^T: the observed columns of P; H P H^T: their observed rows.
        let mut pht = SMatrix::<T, ERROR_DIM, M>::zeros();
        for (j, &k) in model.indices.iter().enumerate() {
            pht.data.0[j] = p.data.0[k];
        }
        let mut s = SMatrix::<T, M, M>::from_diagonal(&model.sigma.component_mul(&model.sigma));
        for (i, &k) in model.indices.iter().enumerate() {
            for j in 0..M {
                s[(i, j)] += pht[(k, j)];
            }
        }
        let s = symmetric(&s);
        let chol = s
            .cholesky()
            .ok_or(EstimateError::InnovationNotPositive { what })?;
        let nis = model.residual.dot(&chol.solve(&model.residual));
        if !nis.is_finite() {
            return Err(EstimateError::Diverged { what });
        }
        let threshold = self.config.gate.threshold[M - 1];
        if !(nis <= threshold) {
            return Ok(Fusion::Rejected { nis, threshold });
        }
        let k = gain(chol.l_dirty(), &pht);
        let dx: ErrorState<T> = k * model.residual;
        let r = model.sigma.component_mul(&model.sigma);
        let mut p_new = joseph(p, &pht, &k, &model.indices, &r);
        reset_covariance(&mut p_new, &dx);
        let nominal = self.state.nominal.inject(&dx);
        self.commit(nominal, p_new, what)?;
        Ok(Fusion::Accepted { nis })
    }

    fn commit(
        &mut self,
        nominal: Nominal<T>,
        p: Covariance<T>,
        what: &'static str,
    ) -> Result<(), EstimateError> {
        if !(nominal.is_finite() && all_finite(&p)) {
            return Err(EstimateError::Diverged { what });
        }
        self.state.nominal = nominal;
        self.state.covariance = p;
        Ok(())
    }
}

/// `P <- (P + P^T) / 2` in place, pair by pair.
#[allow(clippy::needless_range_loop)] // the pairs (i, j) and (j, i)
fn symmetrize<T: Real>(p: &mut Covariance<T>) {
    let half = c::<T>(0.5);
    let a = &mut p.data.0; // a[column][row]
    for i in 0..ERROR_DIM {
        for j in i + 1..ERROR_DIM {
            let mean = (a[j][i] + a[i][j]) * half;
            a[j][i] = mean;
            a[i][j] = mean;
        }
    }
}

/// `P <- P^T` in place.
#[allow(clippy::needless_range_loop)] // the pairs (i, j) and (j, i)
fn transpose<T: Real>(p: &mut Covariance<T>) {
    let a = &mut p.data.0;
    for i in 0..ERROR_DIM {
        for j in i + 1..ERROR_DIM {
            let t = a[j][i];
            a[j][i] = a[i][j];
            a[i][j] = t;
        }
    }
}

/// `(P + P^T) / 2`.
fn symmetric<T: Real, const N: usize>(p: &SMatrix<T, N, N>) -> SMatrix<T, N, N> {
    (p + p.transpose()) * c::<T>(0.5)
}

/// The gain `K = U S^-1` from the Cholesky factor `L` of `S = L L^T`
/// (only its lower triangle is read), row by row: `K_i^T = L^-T (L^-1
/// U_i^T)`, forward then back substitution.
fn gain<T: Real, const M: usize>(
    l: &SMatrix<T, M, M>,
    u: &SMatrix<T, ERROR_DIM, M>,
) -> SMatrix<T, ERROR_DIM, M> {
    let (l, u) = (&l.data.0, &u.data.0); // l[column][row]
    let mut k = SMatrix::<T, ERROR_DIM, M>::zeros();
    let ka = &mut k.data.0;
    for i in 0..ERROR_DIM {
        let mut y = [T::zero(); M];
        for r in 0..M {
            let mut sum = u[r][i];
            for col in 0..r {
                sum -= l[col][r] * y[col];
            }
            y[r] = sum / l[r][r];
        }
        for r in (0..M).rev() {
            let mut sum = y[r];
            for row in r + 1..M {
                sum -= l[r][row] * ka[row][i];
            }
            ka[r][i] = sum / l[r][r];
        }
    }
    k
}

/// The Joseph form `(I - K H) P (I - K H)^T + K R K^T` (Bucy and Joseph,
/// 1968) for a selection `H` (rows `indices` of the identity), `U = P H^T`
/// and a diagonal `R = diag(r)`, without forming `I - K H`. With
/// `A = I - K H`: `A P = P - K U^T`, `(A P) H^T = W = U - K (H U)`, so
///
/// ```text
/// A P A^T + K R K^T = P - K U^T - W K^T + K R K^T = P - K V^T - W K^T,
/// V = U - K R,
/// ```
///
/// the same matrix for any gain `K` (so positive semi-definite for any
/// `K`, the point of the Joseph form), at `2 M` multiplications per
/// element. Only the upper triangle is computed and mirrored: the result
/// is exactly symmetric.
fn joseph<T: Real, const M: usize>(
    p: &Covariance<T>,
    u: &SMatrix<T, ERROR_DIM, M>,
    k: &SMatrix<T, ERROR_DIM, M>,
    indices: &[usize; M],
    r: &SVector<T, M>,
) -> Covariance<T> {
    // Column-major arrays: k[m][i] = K_im.
    let (k, u) = (&k.data.0, &u.data.0);
    let (mut v, mut w) = ([[T::zero(); ERROR_DIM]; M], [[T::zero(); ERROR_DIM]; M]);
    for m in 0..M {
        for i in 0..ERROR_DIM {
            // W = U - K (H U), (H U)_nm = U_{indices[n], m}; V = U - K R.
            let mut sum = u[m][i];
            for (n, &row) in indices.iter().enumerate() {
                sum -= k[n][i] * u[m][row];
            }
            w[m][i] = sum;
            v[m][i] = u[m][i] - k[m][i] * r[m];
        }
    }
    let mut out = *p;
    let o = &mut out.data.0;
    for i in 0..ERROR_DIM {
        for j in i..ERROR_DIM {
            let mut sum = o[j][i];
            for m in 0..M {
                sum -= k[m][i] * v[m][j] + w[m][i] * k[m][j];
            }
            o[j][i] = sum;
            o[i][j] = sum;
        }
    }
    out
}

/// The covariance after the reset of the error that follows the
/// injection of `dx` (Solà eq. 284-287): `G P G^T` with `G` the identity
/// but for `G_a = I - [dtheta / 2]x` on the attitude block, so only the
/// attitude rows and columns change: `(G P G^T)_{a,j} = G_a P_{a,j}`,
/// `(G P G^T)_{a,a} = G_a P_{a,a} G_a^T`. Exactly symmetric for a
/// symmetric `P` (the attitude block is symmetrized).
#[allow(clippy::needless_range_loop)] // column j and its mirror, row j
fn reset_covariance<T: Real>(p: &mut Covariance<T>, dx: &ErrorState<T>) {
    const A: usize = index::ATTITUDE;
    let half = dx.fixed_rows::<3>(A) * c::<T>(0.5);
    let g = Matrix3::identity() - skew(&half.into_owned());
    // Column j of the attitude rows: G_a P_{a,j}; mirrored into row j.
    let a = &mut p.data.0; // a[column][row]
    for j in 0..ERROR_DIM {
        let rotated = mat_vec(&g, &[a[j][A], a[j][A + 1], a[j][A + 2]]);
        for (i, v) in rotated.into_iter().enumerate() {
            a[j][A + i] = v;
            if !(A..A + 3).contains(&j) {
                a[A + i][j] = v;
            }
        }
    }
    // The attitude block is now G_a P_aa; times G_a^T, symmetrized.
    let rows = p.fixed_view::<3, 3>(A, A).into_owned();
    let block = symmetric(&(rows * g.transpose()));
    p.fixed_view_mut::<3, 3>(A, A).copy_from(&block);
}

#[cfg(test)]
mod tests {
    //! The blockwise propagation and update against the dense formulas
    //! they replace (kept here only, as the reference).
    extern crate std;
    use super::*;
    use crate::nominal::tests::dense;
    use nalgebra::{UnitQuaternion, Vector3};
    use std::eprintln;

    /// The dense `F P F^T + Q dt`, symmetrized.
    fn dense_propagation<T: Real>(f: &Eskf<T>, imu: &ImuSample<T>, dt: T) -> Covariance<T> {
        let (_, t) = step(f.nominal(), imu, f.config.gravity, dt);
        let fd = dense(&t);
        let mut p = fd * f.covariance() * fd.transpose();
        let n = &f.config.imu;
        for (block, sigma) in [
            (index::VELOCITY, n.accel_density),
            (index::ATTITUDE, n.gyro_density),
            (index::GYRO_BIAS, n.gyro_bias_walk),
            (index::ACCEL_BIAS, n.accel_bias_walk),
        ] {
            for k in block..block + 3 {
                p[(k, k)] += sigma * sigma * dt;
            }
        }
        symmetric(&p)
    }

    /// The dense Joseph update with the full `I - K H` and the dense reset
    /// Jacobian `G`, symmetrized.
    fn dense_update<T: Real, const M: usize>(
        p: &Covariance<T>,
        model: &Model<T, M>,
    ) -> Covariance<T> {
        let mut h = SMatrix::<T, M, ERROR_DIM>::zeros();
        for (i, &k) in model.indices.iter().enumerate() {
            h[(i, k)] = T::one();
        }
        let r = SMatrix::<T, M, M>::from_diagonal(&model.sigma.component_mul(&model.sigma));
        let s = h * p * h.transpose() + r;
        let k = p * h.transpose() * s.try_inverse().unwrap();
        let dx = k * model.residual;
        let a = Covariance::identity() - k * h;
        let joseph = a * p * a.transpose() + k * r * k.transpose();
        let half = dx.fixed_rows::<3>(index::ATTITUDE) * c::<T>(0.5);
        let mut g = Covariance::identity();
        g.fixed_view_mut::<3, 3>(index::ATTITUDE, index::ATTITUDE)
            .copy_from(&(Matrix3::identity() - skew(&half.into_owned())));
        symmetric(&(g * joseph * g.transpose()))
    }

    fn relative<T: Real>(a: &Covariance<T>, reference: &Covariance<T>) -> f64 {
        to_f64((a - reference).amax() / reference.amax())
    }

    /// A flight with correlated covariance: a turning, accelerating IMU
    /// and every measurement type, each step compared with the dense
    /// formulas from the same prior; the worst relative difference
    /// `max |P - P_dense| / max |P_dense|` must be below `tol`.
    fn blockwise_equals_dense<T: Real>(tol: f64) {
        let start = Nominal::at_rest(
            Vector3::new(c(0.1), c(-0.2), c(1.0)),
            UnitQuaternion::from_euler_angles(c(0.1), c(-0.2), c(0.7)),
        );
        let mut f = Eskf::<T>::new(Config::default(), start, Uncertainty::default()).unwrap();
        let dt = c::<T>(2e-3);
        let (mut worst_p, mut worst_u) = (0.0f64, 0.0f64);
        for i in 0..400 {
            let t = c::<T>(i as f64 * 2e-3);
            let imu = ImuSample::new(
                Vector3::new(t.sin() * c(0.5), c(-0.3), t.cos() * c(0.8)),
                Vector3::new(c(0.6), t.cos() * c(-0.4), c(9.9)),
            );
            let reference = dense_propagation(&f, &imu, dt);
            f.propagate(&imu, dt).unwrap();
            worst_p = worst_p.max(relative(f.covariance(), &reference));
            let x = *f.nominal();
            let off = Vector3::new(c(0.003), c(-0.002), c(0.004));
            let m = match i % 10 {
                4 => Measurement::GpsPosition(x.position + off),
                6 => Measurement::GpsVelocity(x.velocity - off),
                8 => Measurement::Baro(x.position[2] + c(0.01)),
                9 => Measurement::Pose {
                    position: x.position + off * c::<T>(0.1),
                    attitude: x.attitude
                        * UnitQuaternion::from_euler_angles(c(0.0004), c(-0.0006), c(0.0002)),
                },
                _ => continue,
            };
            let (p, n) = (*f.covariance(), f.config.noise);
            let reference = match m {
                Measurement::Pose { position, attitude } => {
                    dense_update(&p, &measurement::pose(&x, &n, &position, &attitude))
                }
                Measurement::GpsPosition(z) => {
                    dense_update(&p, &measurement::gps_position(&x, &n, &z))
                }
                Measurement::GpsVelocity(z) => {
                    dense_update(&p, &measurement::gps_velocity(&x, &n, &z))
                }
                Measurement::Baro(z) => dense_update(&p, &measurement::baro(&x, &n, z)),
            };
            assert!(f.fuse(&m).unwrap().accepted(), "step {i}");
            worst_u = worst_u.max(relative(f.covariance(), &reference));
            let cov = f.covariance();
            assert_eq!(cov, &cov.transpose(), "step {i}: not symmetric");
        }
        eprintln!("worst relative difference: propagation {worst_p:e}, update {worst_u:e}");
        assert!(
            worst_p < tol && worst_u < tol,
            "propagation {worst_p:e}, update {worst_u:e} (tolerance {tol:e})"
        );
        // Positive semi-definite at the end: a Cholesky factor exists.
        assert!(f.covariance().cholesky().is_some());
    }

    #[test]
    fn blockwise_propagation_and_update_equal_the_dense_formulas_f64() {
        blockwise_equals_dense::<f64>(1e-14);
    }

    #[test]
    fn blockwise_propagation_and_update_equal_the_dense_formulas_f32() {
        blockwise_equals_dense::<f32>(4e-6);
    }
}
