#![no_std]
#![forbid(unsafe_code)]
//! quad-estimate: the `no_std`, allocation-free state estimators of the
//! quad workspace: what a vehicle knows of its state from an IMU and a
//! position source.
//!
//! - [`Eskf`]: the error-state (multiplicative) extended Kalman filter:
//!   nominal position, velocity, attitude quaternion, gyro and
//!   accelerometer biases ([`Nominal`]); a 15-dimensional error state and
//!   its covariance; IMU propagation; gated Joseph-form updates from a
//!   mocap pose, GPS position and velocity, and a barometer
//!   ([`Measurement`]); a reset path that says why ([`ResetReason`]).
//! - [`Delayed`]: the filter with a bounded history, so that delayed and
//!   out-of-sequence measurements are fused at their time.
//! - [`FrozenDetector`]: frozen-sensor detection (a measurement equal to
//!   its source's previous one), with a typed verdict ([`Freshness`]).
//! - [`NisAverage`], [`Eskf::health_figures`]: the figures a supervisor
//!   judges the filter by ([`monitor`]).
//! - [`Mahony`]: Mahony's complementary filter with gyro-bias estimation,
//!   the light option (attitude only, no covariance).
//!
//! Conventions are the workspace's: SI units, world z up (gravity along
//! -z), body z up, the attitude a unit quaternion mapping body to world
//! (Hamilton product, as [`quad_model::RigidState::attitude`]). Everything
//! is generic over the scalar (`f32` on firmware, `f64` for analysis);
//! every loop is bounded by a constant or a const generic.
//!
//! # The error-state filter
//!
//! After J. Solà, "Quaternion kinematics for the error-state Kalman
//! filter", arXiv:1711.02508, 2017, sec. 5-7, and F. L. Markley and J. L.
//! Crassidis, "Fundamentals of Spacecraft Attitude Determination and
//! Control", Springer, 2014, ch. 6 (the multiplicative EKF). The true
//! state is the nominal state composed with a small error
//! `dx = [dp, dv, dtheta, dbg, dba]` (block offsets in [`index`]):
//! `p = p̂ + dp`, ..., `q = q̂ (x) Exp(dtheta)`, the attitude error a
//! rotation vector in the body frame, so the covariance is 15 x 15 and
//! never has to respect the quaternion's unit norm.
//!
//! **IMU model.** `w_m = w + b_g + n_g`, `a_m = R^T (a - g) + b_a + n_a`,
//! `b_g' = n_bg`, `b_a' = n_ba`, white noises of the densities of
//! [`ImuNoise`].
//!
//! **Propagation** over `dt` with the sample held (Solà eq. 260, 269-270):
//!
//! ```text
//! a = R (a_m - b_a) + g,   w = w_m - b_g
//! p <- p + v dt + a dt^2/2,   v <- v + a dt,   q <- q (x) Exp(w dt)
//!
//! dp'     = dp + dv dt - R [a_m - b_a]x dtheta dt^2/2 - R dba dt^2/2
//! dv'     = dv - R [a_m - b_a]x dtheta dt - R dba dt         + v_n
//! dtheta' = Exp(w dt)^T dtheta - dbg dt                      + theta_n
//! dbg'    = dbg + bg_n,   dba' = dba + ba_n
//!
//! P <- F P F^T + diag(0, s_a^2 dt I, s_g^2 dt I, s_bg^2 dt I, s_ba^2 dt I)
//! ```
//!
//! with `F` the matrix of the error equations (Solà's `F_x`; verified
//! against central differences of the nominal step) and `s_*` the noise
//! densities (a density `s` integrated over `dt` has variance `s^2 dt`).
//!
//! **Update** of a measurement `z` of dimension `m` (every model here
//! observes a selection of error components, see [`measurement`]):
//!
//! 1. residual `y = z (-) h(x̂)`: differences, and `Log(q̂^-1 q_m)` for
//!    the pose's attitude; Jacobian `H` (rows of the identity);
//! 2. `S = H P H^T + R`, its Cholesky factor (or
//!    [`EstimateError::InnovationNotPositive`]);
//! 3. **gating**: `NIS = y^T S^-1 y`; a measurement with `NIS >
//!    threshold[m - 1]` is rejected ([`Fusion::Rejected`]) and the filter
//!    is unchanged but for the source's rejection count. The default
//!    thresholds are the 99.9 % points of `chi2(m)` ([`CHI2_999`]: 10.83,
//!    13.82, 16.27, 18.47, 20.52, 22.46): a consistent filter rejects one
//!    good measurement in a thousand;
//! 4. `K = P H^T S^-1`, `dx = K y`, and the **Joseph form**
//!    `P <- (I - K H) P (I - K H)^T + K R K^T` (Bucy and Joseph, 1968),
//!    positive semi-definite for any gain, then symmetrized `(P + P^T)/2`;
//! 5. injection `x̂ <- x̂ (+) dx` and the reset of the error (Solà eq.
//!    284-287): `P <- G P G^T`, `G = I - \[dtheta/2\]x` on the attitude
//!    block.
//!
//! **Reset path.** Before fusing, a measurement resets the components it
//! observes instead (nominal values from the measurement, their
//! covariance the measurement noise, correlations zero) when its source
//! was rejected [`Health::max_rejections`] times in a row (the filter,
//! not the sensor, is then taken to be lost) or when a variance it
//! observes exceeds [`Health::max_variance`]; the outcome is
//! [`Fusion::Reset`] with the [`ResetReason`]. [`Eskf::reset`] does it on
//! request.
//!
//! **Refusals.** Every function checks its inputs and returns a typed
//! [`EstimateError`] naming the culprit (NaN or infinity, a bad `dt`, a
//! sample beyond full scale, a degenerate quaternion, a parameter out of
//! range); every step computes its result aside and commits it only when
//! it is finite, so an error leaves the filter exactly as it was.
//!
//! # Figures
//!
//! From the tests (synthetic flights with an analytic truth, IMU at 1 kHz,
//! default noise): mocap at 100 Hz on the Beniak circle, 0.033 deg
//! attitude and 0.49 mm position RMS (`tests/integration/accuracy.rs`); GPS at 10 Hz
//! with a barometer, 0.14 m; over 200 seeded runs the average NEES is
//! 15.2 (hover) and 15.5 (circle) and the average mocap NIS 6.01, inside
//! their 95 % intervals [14.25, 15.77] and [5.53, 6.49]
//! (`tests/integration/consistency.rs`).
//!
//! # Example
//!
//! ```
//! use nalgebra::{UnitQuaternion, Vector3};
//! use quad_estimate::{Config, Eskf, Fusion, ImuSample, Measurement, Nominal, Uncertainty};
//!
//! // At rest 1 m up, the estimate starting 0.2 rad off in roll.
//! let truth = UnitQuaternion::identity();
//! let start = Nominal::at_rest(Vector3::new(0.0, 0.0, 1.0),
//!                              UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0));
//! let mut f = Eskf::<f64>::new(Config::default(), start, Uncertainty::default())?;
//! let imu = ImuSample::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81));
//! let pose = Measurement::Pose { position: Vector3::new(0.0, 0.0, 1.0), attitude: truth };
//! for k in 1..=1000 {
//!     f.propagate(&imu, 1e-3)?;                   // IMU at 1 kHz
//!     if k % 10 == 0 {
//!         let out = f.fuse(&pose)?;               // mocap at 100 Hz
//!         assert!(matches!(out, Fusion::Accepted { .. }));
//!     }
//! }
//! assert!(f.nominal().attitude.angle_to(&truth) < 1e-3);
//! // A pose 1 m off is gated out and changes nothing.
//! let before = f.snapshot();
//! let outlier = Measurement::Pose { position: Vector3::new(1.0, 0.0, 1.0), attitude: truth };
//! assert!(matches!(f.fuse(&outlier)?, Fusion::Rejected { .. }));
//! assert_eq!(f.nominal(), before.nominal());
//! # Ok::<(), quad_estimate::EstimateError>(())
//! ```

pub mod config;
pub mod delayed;
pub mod error;
pub mod eskf;
pub mod frozen;
pub mod mahony;
pub mod measurement;
pub mod monitor;
pub mod nominal;

pub use config::{Config, Gate, Health, ImuNoise, MeasurementNoise, CHI2_999};
pub use delayed::Delayed;
pub use error::EstimateError;
pub use eskf::{Eskf, FilterState, Fusion, ResetReason, Uncertainty};
pub use frozen::{Freshness, FrozenDetector};
pub use mahony::{Mahony, MahonyGains};
pub use measurement::{Measurement, Source};
pub use monitor::{HealthFigures, NisAverage};
pub use nominal::{index, Covariance, ErrorState, ImuSample, Nominal, ERROR_DIM};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctest;
