//! Run metrics: Beniak and Gudzenko's Table 4 criteria, accumulated one sample
//! at a time without allocation.
//!
//! # Definitions
//!
//! A run is a sequence of samples k = 0..N at times t_k (the caller gives the
//! step dt_k = t_k - t_{k-1}), each with the actual state
//! Y = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r] (workspace order,
//! world-frame velocities), the reference state Y_tr and the control vector W
//! (whatever the caller applies: the wrench [T, tau_x, tau_y, tau_z] of the
//! design's conventions, or rotor speeds). The tracking error is
//! e = Y_tr - Y with its yaw component wrapped to (-pi, pi]
//! ([`crate::reference::wrap_angle`]) so that a heading error never counts a
//! full turn.
//!
//! - Functional, Beniak and Gudzenko 2016 eq. (18):
//!   Phi = Phi(Y) + Phi(W), Phi(Y) = 1/2 int e' Q e dt,
//!   Phi(W) = 1/2 int (W - W0)' P (W - W0) dt.
//!   The paper says only that Q and P are "constant positive definite
//!   symmetric" matrices and does not print them, so Table 4's numbers cannot
//!   be reproduced exactly; [`MetricWeights::default`] uses
//!   Q = diag(1, 1, 1, 1, 1, 1, 0, 0, 1, 0, 0, 0) (position, velocity and yaw
//!   errors; roll, pitch and body rates have no reference in a
//!   [`Reference`] sample) and P = I_4, W0 = 0 (eq. 18 literally). With W the
//!   wrench, [`MetricWeights::hover_deviation`] sets W0 to the hover wrench
//!   [m g, 0, 0, 0], which weighs the control effort beyond hovering, as an
//!   LQR about hover does. Q may be positive semi-definite (zero weights are
//!   useful); both must be symmetric.
//! - Deviation of the centre of mass: d = |p_tr - p| (Euclidean, m). Reported
//!   as its time mean, its RMS sqrt(int d^2 dt / T), its standard deviation
//!   sqrt(int (d - mean)^2 dt / T) and its maximum over the samples (with the
//!   time it occurred). Table 4's "standard deviation \[m\]" is most likely the
//!   RMS deviation (the Russian "srednekvadraticheskoe otklonenie" means
//!   both; the text calls the same number the "mean deviation"), so compare
//!   it with [`MetricsSummary::distance_rms`].
//! - Position RMSE per axis: sqrt(int e_i^2 dt / T), i = x, y, z.
//! - Maximum tilt: max over samples of acos(cos phi cos theta), the angle
//!   between body z and world z for Z-Y-X Euler angles.
//! - Control energy: int W' W dt (unweighted, no offset; units of W^2 s).
//!
//! Integrals use the trapezoidal rule, treating every quantity as piecewise
//! linear between consecutive samples (exact for a constant or linear
//! integrand, and for the mean of a sampled sinusoid over whole periods);
//! T = sum of dt_k. The mean and variance of d are updated by West's weighted
//! algorithm, each interval adding its two end samples with weight dt/2, so
//! the standard deviation does not suffer the cancellation of
//! E\[d^2\] - E\[d\]^2 (a constant offset gives exactly zero).
//!
//! # Example
//!
//! ```
//! use nalgebra::{SVector, Vector3, Vector4};
//! use quad_control::metrics::{MetricWeights, RunMetrics};
//! use quad_control::reference::Reference;
//!
//! let reference = Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.0_f64);
//! // The vehicle hovers 3 cm east and 4 cm low of its set-point for 2 s.
//! let mut state = SVector::<f64, 12>::zeros();
//! state[0] = 0.03;
//! state[2] = 0.96;
//! let hover = Vector4::new(0.5 * 9.81, 0.0, 0.0, 0.0);
//! let weights = MetricWeights::hover_deviation(hover)?;
//! let mut m = RunMetrics::new(weights);
//! let dt = 0.01;
//! for _ in 0..=200 {
//!     m.push(dt, &state, &reference, &hover)?;
//! }
//! let s = m.summary()?;
//! assert!((s.duration - 2.0).abs() < 1e-12);
//! assert!((s.max_deviation - 0.05).abs() < 1e-12);
//! assert!((s.distance_rms - 0.05).abs() < 1e-12);
//! assert!(s.distance_std < 1e-12);
//! assert!((s.rmse - Vector3::new(0.03, 0.0, 0.04)).norm() < 1e-12);
//! // Phi(Y) = 1/2 * 0.05^2 * 2 s; hovering costs nothing beyond hover.
//! assert!((s.phi_state - 0.0025).abs() < 1e-12);
//! assert_eq!(s.phi_control, 0.0);
//! # Ok::<(), quad_control::metrics::MetricsError>(())
//! ```

use core::fmt;

use nalgebra::{RealField, SMatrix, SVector, Vector3};

use crate::reference::{wrap_angle, Reference};

/// Why metrics could not be configured, fed or summarised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MetricsError {
    /// A weight matrix or the control offset contains NaN or infinity.
    NonFiniteWeight {
        /// `"Q"`, `"P"` or `"control offset"`.
        which: &'static str,
    },
    /// A weight matrix is not symmetric.
    NotSymmetric {
        /// `"Q"` or `"P"`.
        which: &'static str,
    },
    /// A weight matrix has a negative eigenvalue (beyond rounding).
    NotPositiveSemidefinite {
        /// `"Q"` or `"P"`.
        which: &'static str,
    },
    /// The time step is zero, negative or not finite.
    BadTimeStep,
    /// A sample contains NaN or infinity; it was not accumulated.
    NonFiniteInput {
        /// `"state"`, `"reference"` or `"control"`.
        what: &'static str,
    },
    /// The sample is finite but so large that an accumulated sum overflowed;
    /// it was not accumulated.
    Overflow,
    /// Time averages need at least two samples (a positive duration).
    TooFewSamples,
}

impl fmt::Display for MetricsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteWeight { which } => write!(f, "metric weight {which} is not finite"),
            Self::NotSymmetric { which } => write!(f, "metric weight {which} is not symmetric"),
            Self::NotPositiveSemidefinite { which } => {
                write!(f, "metric weight {which} is not positive semi-definite")
            }
            Self::BadTimeStep => write!(f, "metric time step must be finite and positive"),
            Self::NonFiniteInput { what } => write!(f, "metric sample {what} is not finite"),
            Self::Overflow => write!(f, "metric sums overflowed; sample rejected"),
            Self::TooFewSamples => write!(f, "metrics need at least two samples"),
        }
    }
}

impl core::error::Error for MetricsError {}

/// The weights Q (12x12, on the state error) and P (4x4, on the control
/// deviation W - W0) of eq. (18), and the control offset W0. Validated:
/// finite, symmetric, positive semi-definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricWeights<T: RealField + Copy> {
    q: SMatrix<T, 12, 12>,
    p: SMatrix<T, 4, 4>,
    control_offset: SVector<T, 4>,
}

impl<T: RealField + Copy> MetricWeights<T> {
    /// Weights from full matrices.
    ///
    /// # Errors
    /// [`MetricsError::NonFiniteWeight`], [`MetricsError::NotSymmetric`] or
    /// [`MetricsError::NotPositiveSemidefinite`], naming the culprit.
    pub fn new(
        q: SMatrix<T, 12, 12>,
        p: SMatrix<T, 4, 4>,
        control_offset: SVector<T, 4>,
    ) -> Result<Self, MetricsError> {
        check_weight(&q, "Q")?;
        check_weight(&p, "P")?;
        if !control_offset.iter().all(|x| x.is_finite()) {
            return Err(MetricsError::NonFiniteWeight {
                which: "control offset",
            });
        }
        Ok(Self {
            q,
            p,
            control_offset,
        })
    }

    /// Diagonal weights (each entry must be finite and non-negative).
    ///
    /// # Errors
    /// As [`MetricWeights::new`].
    pub fn from_diagonals(
        q: SVector<T, 12>,
        p: SVector<T, 4>,
        control_offset: SVector<T, 4>,
    ) -> Result<Self, MetricsError> {
        Self::new(
            SMatrix::from_diagonal(&q),
            SMatrix::from_diagonal(&p),
            control_offset,
        )
    }

    /// The default Q and P with the control offset W0 set to the hover control
    /// (for the wrench: [m g, 0, 0, 0]).
    ///
    /// # Errors
    /// [`MetricsError::NonFiniteWeight`] for a non-finite offset.
    pub fn hover_deviation(hover_control: SVector<T, 4>) -> Result<Self, MetricsError> {
        Self::default().with_control_offset(hover_control)
    }

    /// These weights with another control offset W0.
    ///
    /// # Errors
    /// [`MetricsError::NonFiniteWeight`] for a non-finite offset.
    pub fn with_control_offset(self, control_offset: SVector<T, 4>) -> Result<Self, MetricsError> {
        Self::new(self.q, self.p, control_offset)
    }

    /// Q.
    pub fn q(&self) -> &SMatrix<T, 12, 12> {
        &self.q
    }

    /// P.
    pub fn p(&self) -> &SMatrix<T, 4, 4> {
        &self.p
    }

    /// W0.
    pub fn control_offset(&self) -> &SVector<T, 4> {
        &self.control_offset
    }
}

impl<T: RealField + Copy> Default for MetricWeights<T> {
    /// Q = diag(1, 1, 1, 1, 1, 1, 0, 0, 1, 0, 0, 0), P = I_4, W0 = 0.
    fn default() -> Self {
        let (o, z) = (T::one(), T::zero());
        let q = SVector::<T, 12>::from_column_slice(&[o, o, o, o, o, o, z, z, o, z, z, z]);
        Self {
            q: SMatrix::from_diagonal(&q),
            p: SMatrix::identity(),
            control_offset: SVector::zeros(),
        }
    }
}

fn check_weight<T: RealField + Copy, const N: usize>(
    m: &SMatrix<T, N, N>,
    which: &'static str,
) -> Result<(), MetricsError> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(MetricsError::NonFiniteWeight { which });
    }
    let scale = m.iter().fold(T::zero(), |a, &x| a.max(x.abs()));
    if scale == T::zero() {
        return Ok(());
    }
    // Well above the rounding of a Cholesky factorisation (about N eps |M|),
    // so a semi-definite matrix with zero eigenvalues passes.
    let n: T = nalgebra::convert(N as f64);
    let tol = scale * T::default_epsilon() * n * nalgebra::convert::<f64, T>(64.0);
    for i in 0..N {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > tol {
                return Err(MetricsError::NotSymmetric { which });
            }
        }
    }
    if !cholesky_succeeds(m, tol) {
        return Err(MetricsError::NotPositiveSemidefinite { which });
    }
    Ok(())
}

/// Whether M + shift I has a Cholesky factor, i.e. whether the smallest
/// eigenvalue of M is above about -shift. Written out (N^3 / 6 steps, bounded
/// by N) rather than taken from nalgebra so that it stays generic over the
/// const dimension without allocator bounds.
fn cholesky_succeeds<T: RealField + Copy, const N: usize>(m: &SMatrix<T, N, N>, shift: T) -> bool {
    let mut l = SMatrix::<T, N, N>::zeros();
    for j in 0..N {
        let mut d = m[(j, j)] + shift;
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d <= T::zero() {
            return false;
        }
        let djj = d.sqrt();
        l[(j, j)] = djj;
        for i in (j + 1)..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / djj;
        }
    }
    true
}

/// The criteria of a run so far (see the [module documentation](self) for the
/// definitions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSummary<T> {
    /// Number of samples accumulated.
    pub samples: usize,
    /// Total time T covered, s.
    pub duration: T,
    /// Phi = Phi(Y) + Phi(W), eq. (18).
    pub phi: T,
    /// Phi(Y) = 1/2 int e' Q e dt.
    pub phi_state: T,
    /// Phi(W) = 1/2 int (W - W0)' P (W - W0) dt.
    pub phi_control: T,
    /// Time mean of the centre-of-mass distance d, m.
    pub distance_mean: T,
    /// RMS of d, m (compare with Table 4's "standard deviation").
    pub distance_rms: T,
    /// Standard deviation of d about its mean, m.
    pub distance_std: T,
    /// Largest d over the samples, m.
    pub max_deviation: T,
    /// Time of the largest d, s from the first sample.
    pub max_deviation_time: T,
    /// Per-axis position RMSE, m.
    pub rmse: Vector3<T>,
    /// Largest tilt acos(cos phi cos theta) over the samples, rad.
    pub max_tilt: T,
    /// int W' W dt.
    pub control_energy: T,
}

/// Integrands of one sample, kept for the next trapezoid.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point<T> {
    state_cost: T,
    control_cost: T,
    energy: T,
    squared_error: Vector3<T>,
    distance: T,
}

/// Accumulates the run metrics one sample at a time; fixed size, no
/// allocation, O(1) per sample (one 12x12 and one 4x4 quadratic form).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunMetrics<T: RealField + Copy> {
    weights: MetricWeights<T>,
    samples: usize,
    time: T,
    state_cost: T,
    control_cost: T,
    energy: T,
    squared_error: Vector3<T>,
    // West's weighted mean and sum of squared deviations of the distance.
    mean: T,
    m2: T,
    max_deviation: T,
    max_deviation_time: T,
    max_tilt: T,
    last: Option<Point<T>>,
}

impl<T: RealField + Copy> RunMetrics<T> {
    /// An empty accumulator with the given weights.
    pub fn new(weights: MetricWeights<T>) -> Self {
        let z = T::zero();
        Self {
            weights,
            samples: 0,
            time: z,
            state_cost: z,
            control_cost: z,
            energy: z,
            squared_error: Vector3::zeros(),
            mean: z,
            m2: z,
            max_deviation: z,
            max_deviation_time: z,
            max_tilt: z,
            last: None,
        }
    }

    /// Clears the accumulated run, keeping the weights.
    pub fn reset(&mut self) {
        *self = Self::new(self.weights);
    }

    /// The weights in use.
    pub fn weights(&self) -> &MetricWeights<T> {
        &self.weights
    }

    /// Adds a sample whose reference is a [`Reference`] (its position,
    /// velocity, yaw and yaw rate; see [`Reference::state_vector`]). `dt` is
    /// the time since the previous sample; for the first sample it is checked
    /// but unused (the run starts there).
    ///
    /// # Errors
    /// [`MetricsError::BadTimeStep`], [`MetricsError::NonFiniteInput`] or
    /// [`MetricsError::Overflow`]; the accumulator is then left unchanged.
    pub fn push(
        &mut self,
        dt: T,
        state: &SVector<T, 12>,
        reference: &Reference<T>,
        control: &SVector<T, 4>,
    ) -> Result<(), MetricsError> {
        if !reference.is_finite() {
            return Err(MetricsError::NonFiniteInput { what: "reference" });
        }
        self.push_state_reference(dt, state, &reference.state_vector(), control)
    }

    /// Adds a sample with a full reference state Y_tr (for instance the
    /// nominal state of a time-varying LQR, with roll, pitch and body rates).
    ///
    /// # Errors
    /// As [`RunMetrics::push`].
    pub fn push_state_reference(
        &mut self,
        dt: T,
        state: &SVector<T, 12>,
        reference_state: &SVector<T, 12>,
        control: &SVector<T, 4>,
    ) -> Result<(), MetricsError> {
        if !dt.is_finite() || dt <= T::zero() {
            return Err(MetricsError::BadTimeStep);
        }
        let finite = |v: &[T]| v.iter().all(|x| x.is_finite());
        if !finite(state.as_slice()) {
            return Err(MetricsError::NonFiniteInput { what: "state" });
        }
        if !finite(reference_state.as_slice()) {
            return Err(MetricsError::NonFiniteInput { what: "reference" });
        }
        if !finite(control.as_slice()) {
            return Err(MetricsError::NonFiniteInput { what: "control" });
        }

        let mut e = reference_state - state;
        e[8] = wrap_angle(e[8]);
        let half: T = nalgebra::convert(0.5);
        let dw = control - self.weights.control_offset;
        let ep = Vector3::new(e[0], e[1], e[2]);
        let point = Point {
            state_cost: e.dot(&(self.weights.q * e)),
            control_cost: dw.dot(&(self.weights.p * dw)),
            energy: control.dot(control),
            squared_error: ep.component_mul(&ep),
            distance: ep.norm(),
        };
        let tilt = (state[6].cos() * state[7].cos())
            .clamp(-T::one(), T::one())
            .acos();

        // Work on a copy so that a sample that overflows leaves no trace.
        let mut next = *self;
        if let Some(prev) = self.last {
            let w = dt * half;
            next.time += dt;
            next.state_cost += w * (prev.state_cost + point.state_cost);
            next.control_cost += w * (prev.control_cost + point.control_cost);
            next.energy += w * (prev.energy + point.energy);
            next.squared_error += (prev.squared_error + point.squared_error) * w;
            // West's update with the two ends of the interval, weight dt/2 each;
            // the running total weight is the time before and after each.
            let mut total = self.time;
            for x in [prev.distance, point.distance] {
                total += w;
                let delta = x - next.mean;
                // w / total is exactly 1 for the first weight, so the mean
                // starts exactly at the first distance.
                next.mean += delta * (w / total);
                next.m2 += w * delta * (x - next.mean);
            }
        }
        if self.last.is_none() || point.distance > next.max_deviation {
            next.max_deviation = point.distance;
            next.max_deviation_time = next.time;
        }
        next.max_tilt = next.max_tilt.max(tilt);
        next.samples = self.samples.saturating_add(1);
        next.last = Some(point);

        let sums = [
            next.time,
            next.state_cost,
            next.control_cost,
            next.energy,
            next.mean,
            next.m2,
            point.state_cost,
            point.control_cost,
            point.energy,
            point.distance,
        ];
        if !sums.iter().all(|x| x.is_finite()) || !finite(next.squared_error.as_slice()) {
            return Err(MetricsError::Overflow);
        }
        *self = next;
        Ok(())
    }

    /// Number of samples accumulated.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The criteria so far.
    ///
    /// # Errors
    /// [`MetricsError::TooFewSamples`] before two samples (zero duration).
    pub fn summary(&self) -> Result<MetricsSummary<T>, MetricsError> {
        if self.samples < 2 || self.time <= T::zero() {
            return Err(MetricsError::TooFewSamples);
        }
        let half: T = nalgebra::convert(0.5);
        let inv_t = T::one() / self.time;
        let phi_state = half * self.state_cost;
        let phi_control = half * self.control_cost;
        let sq = self.squared_error * inv_t;
        let distance_rms = (sq.x + sq.y + sq.z).sqrt();
        Ok(MetricsSummary {
            samples: self.samples,
            duration: self.time,
            phi: phi_state + phi_control,
            phi_state,
            phi_control,
            distance_mean: self.mean,
            distance_rms,
            distance_std: (self.m2 * inv_t).max(T::zero()).sqrt(),
            max_deviation: self.max_deviation,
            max_deviation_time: self.max_deviation_time,
            rmse: sq.map(|x| x.sqrt()),
            max_tilt: self.max_tilt,
            control_energy: self.energy,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;
    use nalgebra::Vector4;

    fn state_at(p: Vector3<f64>) -> SVector<f64, 12> {
        let mut y = SVector::<f64, 12>::zeros();
        y.fixed_rows_mut::<3>(0).copy_from(&p);
        y
    }

    #[test]
    fn constant_offset() {
        let r = Reference::hover_at(Vector3::new(1.0, 2.0, 3.0), 0.0);
        let y = state_at(Vector3::new(1.3, 2.0, 2.6));
        let w = Vector4::new(1.0, 2.0, 0.0, 0.0);
        let mut m = RunMetrics::new(MetricWeights::default());
        let dt = 0.01;
        for _ in 0..=200 {
            m.push(dt, &y, &r, &w).unwrap();
        }
        let s = m.summary().unwrap();
        assert_eq!(s.samples, 201);
        assert!((s.duration - 2.0).abs() < 1e-12);
        assert!((s.rmse - Vector3::new(0.3, 0.0, 0.4)).norm() < 1e-12);
        assert!((s.distance_rms - 0.5).abs() < 1e-12);
        assert!((s.distance_mean - 0.5).abs() < 1e-12);
        assert_eq!(s.distance_std, 0.0);
        assert!((s.max_deviation - 0.5).abs() < 1e-15);
        assert_eq!(s.max_deviation_time, 0.0);
        // 1/2 * 0.25 m^2 * 2 s; 1/2 * 5 * 2 s; 5 * 2 s.
        assert!((s.phi_state - 0.25).abs() < 1e-12);
        assert!((s.phi_control - 5.0).abs() < 1e-12);
        assert!((s.phi - 5.25).abs() < 1e-12);
        assert!((s.control_energy - 10.0).abs() < 1e-12);
        assert_eq!(s.max_tilt, 0.0);

        // Measured from hover W0 = (1, 0, 0, 0): (W - W0)' (W - W0) = 4.
        let hover = MetricWeights::hover_deviation(Vector4::new(1.0, 0.0, 0.0, 0.0)).unwrap();
        let mut m = RunMetrics::new(hover);
        for _ in 0..=200 {
            m.push(dt, &y, &r, &w).unwrap();
        }
        let s = m.summary().unwrap();
        assert!((s.phi_control - 4.0).abs() < 1e-12);
        assert!((s.control_energy - 10.0).abs() < 1e-12);
    }

    #[test]
    fn sinusoid() {
        // e_x = A sin(2 pi t / Tp) over 3 whole periods, 100 samples each:
        // the trapezoid gives int e^2 = A^2 T / 2 exactly (up to rounding).
        let (a, tp) = (0.2, 2.0);
        let n = 300;
        let dt = 3.0 * tp / n as f64;
        let r = Reference::hover_at(Vector3::zeros(), 0.0);
        let mut m = RunMetrics::new(MetricWeights::default());
        for k in 0..=n {
            let t = k as f64 * dt;
            let e = a * (2.0 * PI * t / tp).sin();
            m.push(
                dt,
                &state_at(Vector3::new(-e, 0.0, 0.0)),
                &r,
                &Vector4::zeros(),
            )
            .unwrap();
        }
        let s = m.summary().unwrap();
        assert!((s.rmse.x - a / 2.0_f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.rmse.y, 0.0);
        assert!((s.distance_rms - a / 2.0_f64.sqrt()).abs() < 1e-12);
        // Mean of |sin| is 2/pi; the trapezoid's error at the kinks is
        // O(dt^2) ~ 1e-4 relative here.
        let mean = 2.0 * a / PI;
        assert!((s.distance_mean - mean).abs() < 1e-4);
        let std = (a * a / 2.0 - mean * mean).sqrt();
        assert!((s.distance_std - std).abs() < 1e-4);
        // The sampled peak, at a quarter period.
        assert!((s.max_deviation - a).abs() < 1e-12);
        assert!((s.max_deviation_time - tp / 4.0).abs() < 1e-12);
        assert!((s.phi_state - 0.5 * a * a / 2.0 * 6.0).abs() < 1e-12);
    }

    #[test]
    fn velocity_yaw_and_tilt() {
        let r = Reference::hover_at(Vector3::zeros(), PI - 0.1)
            .with_velocity(Vector3::new(1.0, 0.0, 0.0));
        let mut y = SVector::<f64, 12>::zeros();
        y[3] = 0.5;
        y[6] = 0.3;
        y[7] = -0.4;
        y[8] = -PI + 0.1;
        let mut m = RunMetrics::new(MetricWeights::default());
        m.push(0.1, &y, &r, &Vector4::zeros()).unwrap();
        m.push(0.1, &y, &r, &Vector4::zeros()).unwrap();
        let s = m.summary().unwrap();
        // Velocity error 0.5, yaw error wrapped to -0.2 (not 2 pi - 0.2).
        let cost = 0.25 + 0.04;
        assert!(
            (s.phi_state - 0.5 * cost * 0.1).abs() < 1e-12,
            "{}",
            s.phi_state
        );
        assert!((s.max_tilt - (0.3_f64.cos() * 0.4_f64.cos()).acos()).abs() < 1e-15);
        assert_eq!(s.distance_rms, 0.0);
    }

    #[test]
    fn full_state_reference_and_custom_weights() {
        let q = SVector::<f64, 12>::from_element(2.0);
        let p = SVector::<f64, 4>::from_element(0.5);
        let w = MetricWeights::from_diagonals(q, p, SVector::zeros()).unwrap();
        let mut m = RunMetrics::new(w);
        let y = SVector::<f64, 12>::zeros();
        let mut yr = SVector::<f64, 12>::zeros();
        yr[6] = 0.1;
        yr[10] = 0.2;
        for _ in 0..11 {
            m.push_state_reference(0.1, &y, &yr, &Vector4::new(2.0, 0.0, 0.0, 0.0))
                .unwrap();
        }
        let s = m.summary().unwrap();
        assert!((s.phi_state - 0.5 * 2.0 * 0.05).abs() < 1e-12);
        assert!((s.phi_control - 0.5 * 0.5 * 4.0).abs() < 1e-12);
        m.reset();
        assert_eq!(m.samples(), 0);
        assert_eq!(m.summary(), Err(MetricsError::TooFewSamples));
    }

    #[test]
    fn perfect_tracking_of_a_trajectory() {
        use crate::trajectory::{beniak_eight_smooth, Trajectory};
        let tr = beniak_eight_smooth::<f64>();
        let mut m = RunMetrics::new(MetricWeights::default());
        for k in 0..=700 {
            let r = tr.sample(k as f64 * 0.01).unwrap();
            m.push(0.01, &r.state_vector(), &r, &Vector4::zeros())
                .unwrap();
        }
        let s = m.summary().unwrap();
        assert_eq!(s.phi, 0.0);
        assert_eq!(s.max_deviation, 0.0);
        assert!((s.duration - 7.0).abs() < 1e-9);
    }

    #[test]
    fn bad_input_is_refused_and_leaves_no_trace() {
        let r = Reference::<f64>::default();
        let y = state_at(Vector3::new(0.1, 0.0, 0.0));
        let w = Vector4::zeros();
        let mut m = RunMetrics::new(MetricWeights::default());
        assert_eq!(m.summary(), Err(MetricsError::TooFewSamples));
        m.push(0.1, &y, &r, &w).unwrap();
        assert_eq!(m.summary(), Err(MetricsError::TooFewSamples));
        let before = m;
        assert_eq!(m.push(0.0, &y, &r, &w), Err(MetricsError::BadTimeStep));
        assert_eq!(m.push(-0.1, &y, &r, &w), Err(MetricsError::BadTimeStep));
        assert_eq!(m.push(f64::NAN, &y, &r, &w), Err(MetricsError::BadTimeStep));
        let mut bad = y;
        bad[4] = f64::NAN;
        assert_eq!(
            m.push(0.1, &bad, &r, &w),
            Err(MetricsError::NonFiniteInput { what: "state" })
        );
        let rb = r.with_snap(Vector3::new(f64::INFINITY, 0.0, 0.0));
        assert_eq!(
            m.push(0.1, &y, &rb, &w),
            Err(MetricsError::NonFiniteInput { what: "reference" })
        );
        let wb = Vector4::new(0.0, f64::NAN, 0.0, 0.0);
        assert_eq!(
            m.push(0.1, &y, &r, &wb),
            Err(MetricsError::NonFiniteInput { what: "control" })
        );
        let huge = state_at(Vector3::new(1e200, 0.0, 0.0));
        assert_eq!(m.push(0.1, &huge, &r, &w), Err(MetricsError::Overflow));
        assert_eq!(m, before);
        m.push(0.1, &y, &r, &w).unwrap();
        assert!((m.summary().unwrap().rmse.x - 0.1).abs() < 1e-15);
    }

    #[test]
    fn weight_validation() {
        let z = SVector::<f64, 4>::zeros();
        let mut q = SMatrix::<f64, 12, 12>::identity();
        q[(0, 1)] = 0.5;
        assert_eq!(
            MetricWeights::new(q, SMatrix::identity(), z),
            Err(MetricsError::NotSymmetric { which: "Q" })
        );
        q[(1, 0)] = 0.5;
        assert!(MetricWeights::new(q, SMatrix::identity(), z).is_ok());
        q[(0, 1)] = 2.0;
        q[(1, 0)] = 2.0;
        assert_eq!(
            MetricWeights::new(q, SMatrix::identity(), z),
            Err(MetricsError::NotPositiveSemidefinite { which: "Q" })
        );
        let p = SVector::<f64, 4>::new(1.0, -1.0, 1.0, 1.0);
        assert_eq!(
            MetricWeights::from_diagonals(SVector::zeros(), p, z),
            Err(MetricsError::NotPositiveSemidefinite { which: "P" })
        );
        let p = SVector::<f64, 4>::new(1.0, f64::NAN, 1.0, 1.0);
        assert_eq!(
            MetricWeights::from_diagonals(SVector::zeros(), p, z),
            Err(MetricsError::NonFiniteWeight { which: "P" })
        );
        assert_eq!(
            MetricWeights::<f64>::hover_deviation(Vector4::new(f64::INFINITY, 0.0, 0.0, 0.0)),
            Err(MetricsError::NonFiniteWeight {
                which: "control offset"
            })
        );
        // Zero weights are allowed (nothing is measured).
        assert!(MetricWeights::<f32>::from_diagonals(
            SVector::zeros(),
            SVector::zeros(),
            SVector::zeros()
        )
        .is_ok());
        let d = MetricWeights::<f64>::default();
        assert_eq!(d.q()[(8, 8)], 1.0);
        assert_eq!(d.q()[(6, 6)], 0.0);
        assert_eq!(*d.p(), SMatrix::<f64, 4, 4>::identity());
        assert_eq!(*d.control_offset(), z);
    }

    #[test]
    fn f32_agrees_with_f64() {
        let mut a = RunMetrics::<f32>::new(MetricWeights::default());
        let mut b = RunMetrics::<f64>::new(MetricWeights::default());
        for k in 0..=100 {
            let t = k as f64 * 0.02;
            let e = 0.1 * (3.0 * t).sin();
            let yb = state_at(Vector3::new(e, 0.5 * e, 0.0));
            let ya = yb.map(|x| x as f32);
            let w = Vector4::new(4.0, 0.01 * t, 0.0, 0.0);
            b.push(0.02, &yb, &Reference::default(), &w).unwrap();
            a.push(0.02, &ya, &Reference::default(), &w.map(|x| x as f32))
                .unwrap();
        }
        let (sa, sb) = (a.summary().unwrap(), b.summary().unwrap());
        let close = |x: f32, y: f64| (f64::from(x) - y).abs() <= 1e-5 * y.abs().max(1.0);
        assert!(close(sa.phi, sb.phi));
        assert!(close(sa.distance_rms, sb.distance_rms));
        assert!(close(sa.distance_std, sb.distance_std));
        assert!(close(sa.max_deviation, sb.max_deviation));
        assert!(close(sa.control_energy, sb.control_energy));
        assert!(close(sa.rmse.y, sb.rmse.y));
    }
}
