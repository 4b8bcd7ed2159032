//! The sensor and estimator channels of a run flown estimated
//! ([`crate::estimation`]): `/imu`, `/mocap`, `/gps`, `/baro` (each
//! delivered measurement with what the filter did with it) and
//! `/estimate` (the filter's state, deviations and health at every
//! recorded sample), so that Foxglove plots truth (`/state`),
//! measurement and estimate side by side.

use super::{derived, QuaternionMsg, Vec3};
use crate::estimation::{Outcome, SensorEvent};
use crate::sensors::Delivery;
use nalgebra::UnitQuaternion;
use quad_estimate::Measurement;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::Value;

fn quaternion(q: &UnitQuaternion<f64>) -> QuaternionMsg {
    QuaternionMsg {
        w: q.w,
        v: (&q.imag()).into(),
    }
}

/// `/imu`: one IMU sample, body frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Imu")]
pub struct ImuMsg {
    /// End of the interval the sample covers, s.
    pub t: f64,
    /// Gyro: body rates with scale error, bias and noise, rad/s.
    pub gyro: Vec3,
    /// Accelerometer: specific force with scale error, bias and noise, m/s^2.
    pub accel: Vec3,
}

/// What the filter did with a measurement, and its normalized innovation
/// squared (accepted or rejected ones).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Fusion")]
pub struct FusionMsg {
    /// `accepted`, `rejected` (gated out), `reset`, `too-old` or `frozen`
    /// (a stuck sensor, not fused).
    pub outcome: String,
    /// NIS `y^T S^-1 y`, when gated.
    pub nis: Option<f64>,
    /// Whether an injected fault (outlier, frozen) altered the value.
    pub faulted: bool,
    /// Capture time, s (the log time is the delivery time).
    pub stamp: f64,
}

impl FusionMsg {
    fn new(d: &Delivery, o: &Outcome) -> Self {
        Self {
            outcome: o.label().to_string(),
            nis: o.nis(),
            faulted: d.faulted,
            stamp: d.stamp,
        }
    }
}

/// `/mocap`: a motion-capture pose, world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.MocapPose")]
pub struct MocapMsg {
    /// Delivery time, s.
    pub t: f64,
    /// Measured position, m.
    pub position: Vec3,
    /// Measured attitude, body to world.
    pub attitude: QuaternionMsg,
    /// The filter's verdict.
    pub fusion: FusionMsg,
}

/// `/gps`: a GPS position or velocity, local world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Gps")]
pub struct GpsMsg {
    /// Delivery time, s.
    pub t: f64,
    /// Measured position, m (`null` on a velocity message).
    pub position: Option<Vec3>,
    /// Measured velocity, m/s (`null` on a position message).
    pub velocity: Option<Vec3>,
    /// The filter's verdict.
    pub fusion: FusionMsg,
}

/// `/baro`: a barometric altitude.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Baro")]
pub struct BaroMsg {
    /// Delivery time, s.
    pub t: f64,
    /// Measured altitude (world z), m.
    pub altitude: f64,
    /// The filter's verdict.
    pub fusion: FusionMsg,
}

/// `/estimate`: the filter's state, its deviations and its health.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Estimate")]
pub struct EstimateMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Position, world, m.
    pub position: Vec3,
    /// Velocity, world, m/s.
    pub velocity: Vec3,
    /// Attitude, body to world.
    pub attitude: QuaternionMsg,
    /// Gyro bias estimate, rad/s.
    pub gyro_bias: Vec3,
    /// Accelerometer bias estimate, m/s^2.
    pub accel_bias: Vec3,
    /// Position standard deviations, m.
    pub position_sigma: Vec3,
    /// Attitude standard deviations (body rotation vector), rad.
    pub attitude_sigma: Vec3,
    /// Recent NIS per degree of freedom of the position source.
    pub nis_per_dof: f64,
    /// Consecutive rejections of the most-rejected source.
    pub consecutive_rejections: u32,
}

/// One message of a sensor event: its topic, log time and JSON value.
pub(crate) fn event_message(e: &SensorEvent) -> (&'static str, f64, Value) {
    match e {
        SensorEvent::Imu { t, sample } => (
            super::super::topics::IMU,
            *t,
            json(&ImuMsg {
                t: *t,
                gyro: (&sample.gyro).into(),
                accel: (&sample.accel).into(),
            }),
        ),
        SensorEvent::Measurement { delivery, outcome } => {
            let t = delivery.arrival;
            let fusion = FusionMsg::new(delivery, outcome);
            // The topic follows the measurement: a pose is a motion-capture pose
            // whichever stream delivered it.
            match delivery.measurement {
                Measurement::GpsPosition(p) => (
                    super::super::topics::GPS,
                    t,
                    json(&GpsMsg {
                        t,
                        position: Some((&p).into()),
                        velocity: None,
                        fusion,
                    }),
                ),
                Measurement::GpsVelocity(vel) => (
                    super::super::topics::GPS,
                    t,
                    json(&GpsMsg {
                        t,
                        position: None,
                        velocity: Some((&vel).into()),
                        fusion,
                    }),
                ),
                Measurement::Baro(z) => (
                    super::super::topics::BARO,
                    t,
                    json(&BaroMsg {
                        t,
                        altitude: z,
                        fusion,
                    }),
                ),
                Measurement::Pose { position, attitude } => (
                    super::super::topics::MOCAP,
                    t,
                    json(&MocapMsg {
                        t,
                        position: (&position).into(),
                        attitude: quaternion(&attitude),
                        fusion,
                    }),
                ),
            }
        }
        SensorEvent::Estimate {
            t,
            nominal,
            position_sigma,
            attitude_sigma,
            health,
        } => (
            super::super::topics::ESTIMATE,
            *t,
            json(&EstimateMsg {
                t: *t,
                position: (&nominal.position).into(),
                velocity: (&nominal.velocity).into(),
                attitude: quaternion(&nominal.attitude),
                gyro_bias: (&nominal.gyro_bias).into(),
                accel_bias: (&nominal.accel_bias).into(),
                position_sigma: position_sigma.into(),
                attitude_sigma: attitude_sigma.into(),
                nis_per_dof: health.nis_per_dof,
                consecutive_rejections: health.consecutive_rejections,
            }),
        ),
    }
}

/// A message as a JSON value (`null` if it cannot be serialized, which
/// these plain structs always can).
fn json<T: Serialize>(x: &T) -> Value {
    serde_json::to_value(x).unwrap_or(Value::Null)
}

/// The topic, schema name and schema of every sensor channel.
pub(crate) fn sensor_channels() -> [(&'static str, &'static str, Value); 5] {
    use super::super::topics;
    [
        (topics::IMU, "quad.Imu", derived::<ImuMsg>()),
        (topics::MOCAP, "quad.MocapPose", derived::<MocapMsg>()),
        (topics::GPS, "quad.Gps", derived::<GpsMsg>()),
        (topics::BARO, "quad.Baro", derived::<BaroMsg>()),
        (topics::ESTIMATE, "quad.Estimate", derived::<EstimateMsg>()),
    ]
}
