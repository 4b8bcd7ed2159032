//! The measurements the filter fuses, and each one's model: which error-state
//! components it observes and its residual (Solà 2017, sec. 6.1).
//!
//! Every model here observes a selection of error-state components, so
//! `H` is a set of rows of the identity: for the pose `H = [I 0 0 0 0; 0 0
//! I 0 0]` (to first order, Solà eq. 278-280: `Log(q^-1 q_m) = dtheta +
//! noise`), for GPS `[I 0 0 0 0]` or `[0 I 0 0 0]`, for the barometer the
//! third row of `[I 0 0 0 0]`. The filter exploits that: `P H^T` are
//! columns of `P`, `H P H^T` their rows, and the Joseph form is computed
//! from them without forming `I - K H` (see [`crate::Eskf::fuse`]).

use crate::config::MeasurementNoise;
use crate::error::{finite, EstimateError};
use crate::nominal::{index, Nominal};
use nalgebra::{SVector, UnitQuaternion, Vector3};
use quad_model::{attitude, Real};

/// A measurement, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measurement<T: Real> {
    /// A motion-capture pose: position \[m\] and attitude (body to world).
    /// The quaternion is renormalized (see [`quad_model::attitude`]).
    Pose {
        /// Position \[m\].
        position: Vector3<T>,
        /// Attitude, body to world.
        attitude: UnitQuaternion<T>,
    },
    /// A GPS position, already in the local world frame \[m\].
    GpsPosition(Vector3<T>),
    /// A GPS velocity, world frame \[m/s\].
    GpsVelocity(Vector3<T>),
    /// A barometric altitude, world z \[m\] (no baro offset is estimated:
    /// a drifting or frozen barometer shows up as rejections).
    Baro(T),
}

/// Where a measurement comes from; the filter counts consecutive
/// rejections per source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Source {
    /// [`Measurement::Pose`].
    Mocap = 0,
    /// [`Measurement::GpsPosition`].
    GpsPosition = 1,
    /// [`Measurement::GpsVelocity`].
    GpsVelocity = 2,
    /// [`Measurement::Baro`].
    Baro = 3,
}

impl Source {
    /// Every source, in the order of their discriminants.
    pub const ALL: [Source; 4] = [
        Source::Mocap,
        Source::GpsPosition,
        Source::GpsVelocity,
        Source::Baro,
    ];
}

impl<T: Real> Measurement<T> {
    /// The source of this measurement.
    pub fn source(&self) -> Source {
        match self {
            Measurement::Pose { .. } => Source::Mocap,
            Measurement::GpsPosition(_) => Source::GpsPosition,
            Measurement::GpsVelocity(_) => Source::GpsVelocity,
            Measurement::Baro(_) => Source::Baro,
        }
    }

    /// Its dimension `m`.
    pub fn dim(&self) -> usize {
        match self {
            Measurement::Pose { .. } => 6,
            Measurement::GpsPosition(_) | Measurement::GpsVelocity(_) => 3,
            Measurement::Baro(_) => 1,
        }
    }

    /// The measurement with finite numbers and a unit quaternion, or
    /// [`EstimateError::NonFinite`] / [`EstimateError::Model`].
    pub fn validated(&self) -> Result<Self, EstimateError> {
        Ok(match *self {
            Measurement::Pose {
                position,
                attitude: q,
            } => {
                finite("mocap position", &position)?;
                if !quad_model::scalar::all_finite(&q.coords) {
                    return Err(EstimateError::NonFinite {
                        what: "mocap attitude",
                    });
                }
                Measurement::Pose {
                    position,
                    attitude: attitude(q.into_inner())?,
                }
            }
            Measurement::GpsPosition(p) => {
                finite("GPS position", &p)?;
                *self
            }
            Measurement::GpsVelocity(v) => {
                finite("GPS velocity", &v)?;
                *self
            }
            Measurement::Baro(z) => {
                if !z.is_finite() {
                    return Err(EstimateError::NonFinite {
                        what: "barometric altitude",
                    });
                }
                *self
            }
        })
    }

    /// A name for errors.
    pub(crate) fn what(&self) -> &'static str {
        match self {
            Measurement::Pose { .. } => "mocap pose",
            Measurement::GpsPosition(_) => "GPS position",
            Measurement::GpsVelocity(_) => "GPS velocity",
            Measurement::Baro(_) => "barometer",
        }
    }
}

/// A measurement of dimension `M` observing error-state components
/// `indices`: its residual `y = z (-) h(x)` and noise deviations.
pub(crate) struct Model<T, const M: usize> {
    pub indices: [usize; M],
    pub residual: SVector<T, M>,
    pub sigma: SVector<T, M>,
}

const P: usize = index::POSITION;
const V: usize = index::VELOCITY;
const A: usize = index::ATTITUDE;

/// The 6-dimensional pose model: `y = [p_m - p; Log(q^-1 q_m)]`.
pub(crate) fn pose<T: Real>(
    x: &Nominal<T>,
    n: &MeasurementNoise<T>,
    position: &Vector3<T>,
    attitude: &UnitQuaternion<T>,
) -> Model<T, 6> {
    let dp = position - x.position;
    let dth = (x.attitude.inverse() * attitude).scaled_axis();
    let (sp, sa) = (n.mocap_position, n.mocap_attitude);
    Model {
        indices: [P, P + 1, P + 2, A, A + 1, A + 2],
        residual: SVector::<T, 6>::new(dp[0], dp[1], dp[2], dth[0], dth[1], dth[2]),
        sigma: SVector::<T, 6>::new(sp, sp, sp, sa, sa, sa),
    }
}

/// GPS position: `y = p_m - p`.
pub(crate) fn gps_position<T: Real>(
    x: &Nominal<T>,
    n: &MeasurementNoise<T>,
    p: &Vector3<T>,
) -> Model<T, 3> {
    Model {
        indices: [P, P + 1, P + 2],
        residual: p - x.position,
        sigma: Vector3::new(n.gps_horizontal, n.gps_horizontal, n.gps_vertical),
    }
}

/// GPS velocity: `y = v_m - v`.
pub(crate) fn gps_velocity<T: Real>(
    x: &Nominal<T>,
    n: &MeasurementNoise<T>,
    v: &Vector3<T>,
) -> Model<T, 3> {
    Model {
        indices: [V, V + 1, V + 2],
        residual: v - x.velocity,
        sigma: Vector3::repeat(n.gps_velocity),
    }
}

/// Barometer: `y = z_m - p_z`.
pub(crate) fn baro<T: Real>(x: &Nominal<T>, n: &MeasurementNoise<T>, z: T) -> Model<T, 1> {
    Model {
        indices: [P + 2],
        residual: SVector::<T, 1>::new(z - x.position[2]),
        sigma: SVector::<T, 1>::new(n.baro),
    }
}

/// `x` with the components a measurement observes set to the measured
/// values (the reset of [`crate::Eskf`]).
pub(crate) fn overwrite<T: Real>(x: &Nominal<T>, m: &Measurement<T>) -> Nominal<T> {
    let mut out = *x;
    match *m {
        Measurement::Pose { position, attitude } => {
            out.position = position;
            out.attitude = attitude;
        }
        Measurement::GpsPosition(p) => out.position = p,
        Measurement::GpsVelocity(v) => out.velocity = v,
        Measurement::Baro(z) => out.position[2] = z,
    }
    out
}
