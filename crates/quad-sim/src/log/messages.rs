//! The JSON messages of the log and their JSON Schemas.
//!
//! Every field is a named number, boolean or string so that Foxglove's plot
//! panel can pick any of them by path (`/state.position.x`). The pose
//! channels use Foxglove's own `foxglove.PoseInFrame` and
//! `foxglove.FrameTransform` shapes (timestamp, frame ids, position or
//! translation, quaternion) so its 3D panel shows the flight.

use crate::engine::RunInfo;
use crate::run::Metrics;
use crate::series::Sample;
use nalgebra::Vector3;
use quad_control::{Diagnostics, Limits, Reference};
use quad_model::{Disturbance, State, Wrench};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{json, Value};

/// A 3-vector, `{x, y, z}`. A NaN component (a faulty state estimate on
/// `/measured`) is written as `null`, since JSON has no NaN, and read back
/// as NaN.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vec3 {
    /// x.
    #[serde(deserialize_with = "nan_if_null")]
    pub x: f64,
    /// y.
    #[serde(deserialize_with = "nan_if_null")]
    pub y: f64,
    /// z.
    #[serde(deserialize_with = "nan_if_null")]
    pub z: f64,
}

impl From<&Vector3<f64>> for Vec3 {
    fn from(v: &Vector3<f64>) -> Self {
        Self {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<Vec3> for Vector3<f64> {
    fn from(v: Vec3) -> Self {
        Vector3::new(v.x, v.y, v.z)
    }
}

/// Euler angles `{roll, pitch, yaw}`, rad.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Euler {
    /// Roll phi.
    #[serde(deserialize_with = "nan_if_null")]
    pub roll: f64,
    /// Pitch theta.
    #[serde(deserialize_with = "nan_if_null")]
    pub pitch: f64,
    /// Yaw psi.
    #[serde(deserialize_with = "nan_if_null")]
    pub yaw: f64,
}

/// Body rates `{p, q, r}`, rad/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    /// Roll rate.
    #[serde(deserialize_with = "nan_if_null")]
    pub p: f64,
    /// Pitch rate.
    #[serde(deserialize_with = "nan_if_null")]
    pub q: f64,
    /// Yaw rate.
    #[serde(deserialize_with = "nan_if_null")]
    pub r: f64,
}

/// `/state` and `/measured`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Position, world, m.
    pub position: Vec3,
    /// Velocity, world, m/s.
    pub velocity: Vec3,
    /// Euler angles, rad.
    pub euler: Euler,
    /// Body rates, rad/s.
    pub rates: Rates,
    /// Tilt from vertical, deg (derived, for plotting).
    #[serde(deserialize_with = "nan_if_null")]
    pub tilt_deg: f64,
}

impl StateMsg {
    /// The message for `s` at `t`.
    pub fn new(t: f64, s: &State<f64>) -> Self {
        Self {
            t,
            position: (&s.position).into(),
            velocity: (&s.velocity).into(),
            euler: Euler {
                roll: s.euler[0],
                pitch: s.euler[1],
                yaw: s.euler[2],
            },
            rates: Rates {
                p: s.rates[0],
                q: s.rates[1],
                r: s.rates[2],
            },
            tilt_deg: s.tilt().to_degrees(),
        }
    }

    /// Back to a [`State`].
    pub fn state(&self) -> State<f64> {
        State {
            position: self.position.into(),
            velocity: self.velocity.into(),
            euler: Vector3::new(self.euler.roll, self.euler.pitch, self.euler.yaw),
            rates: Vector3::new(self.rates.p, self.rates.q, self.rates.r),
        }
    }
}

/// `/reference`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Acceleration, m/s^2.
    pub acceleration: Vec3,
    /// Jerk, m/s^3.
    pub jerk: Vec3,
    /// Snap, m/s^4.
    pub snap: Vec3,
    /// Yaw, rad.
    pub yaw: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Yaw acceleration, rad/s^2.
    pub yaw_acceleration: f64,
}

impl ReferenceMsg {
    /// The message for `r` at `t`.
    pub fn new(t: f64, r: &Reference<f64>) -> Self {
        Self {
            t,
            position: (&r.position).into(),
            velocity: (&r.velocity).into(),
            acceleration: (&r.acceleration).into(),
            jerk: (&r.jerk).into(),
            snap: (&r.snap).into(),
            yaw: r.yaw,
            yaw_rate: r.yaw_rate,
            yaw_acceleration: r.yaw_acceleration,
        }
    }

    /// Back to a [`Reference`].
    pub fn reference(&self) -> Reference<f64> {
        Reference::new(
            self.position.into(),
            self.velocity.into(),
            self.acceleration.into(),
            self.yaw,
        )
        .with_jerk(self.jerk.into())
        .with_snap(self.snap.into())
        .with_yaw_rate(self.yaw_rate)
        .with_yaw_acceleration(self.yaw_acceleration)
    }
}

/// `/tracking_error`: reference minus actual.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Position error, m.
    pub position: Vec3,
    /// Its norm, m.
    pub distance: f64,
    /// Velocity error, m/s.
    pub velocity: Vec3,
    /// Yaw error wrapped to (-pi, pi], rad.
    pub yaw: f64,
}

/// A wrench `{thrust, tau_x, tau_y, tau_z}`, N and N m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WrenchMsg {
    /// Thrust, N.
    pub thrust: f64,
    /// Roll torque, N m.
    pub tau_x: f64,
    /// Pitch torque, N m.
    pub tau_y: f64,
    /// Yaw torque, N m.
    pub tau_z: f64,
}

impl From<&Wrench<f64>> for WrenchMsg {
    fn from(w: &Wrench<f64>) -> Self {
        Self {
            thrust: w.thrust,
            tau_x: w.torque[0],
            tau_y: w.torque[1],
            tau_z: w.torque[2],
        }
    }
}

impl From<WrenchMsg> for Wrench<f64> {
    fn from(w: WrenchMsg) -> Self {
        Wrench::new(w.thrust, w.tau_x, w.tau_y, w.tau_z)
    }
}

/// Allocation limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitsMsg {
    /// Rotor at its lower limit.
    pub low: [bool; 4],
    /// Rotor at its upper limit.
    pub high: [bool; 4],
    /// Roll/pitch torque scaled down.
    pub roll_pitch_scaled: bool,
    /// Thrust moved.
    pub thrust_shifted: bool,
    /// Yaw torque scaled down.
    pub yaw_scaled: bool,
    /// Speeds clipped.
    pub clipped: bool,
    /// Any limit hit.
    pub any: bool,
}

impl From<&Limits> for LimitsMsg {
    fn from(l: &Limits) -> Self {
        Self {
            low: l.low,
            high: l.high,
            roll_pitch_scaled: l.roll_pitch_scaled,
            thrust_shifted: l.thrust_shifted,
            yaw_scaled: l.yaw_scaled,
            clipped: l.clipped,
            any: l.any(),
        }
    }
}

impl From<LimitsMsg> for Limits {
    fn from(l: LimitsMsg) -> Self {
        Limits {
            low: l.low,
            high: l.high,
            roll_pitch_scaled: l.roll_pitch_scaled,
            thrust_shifted: l.thrust_shifted,
            yaw_scaled: l.yaw_scaled,
            clipped: l.clipped,
        }
    }
}

/// `/command`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// Simulation time, s.
    pub t: f64,
    /// What the control law demanded.
    pub demanded: WrenchMsg,
    /// What allocation gave (believed airframe).
    pub achieved: WrenchMsg,
    /// What the plant's rotors produce.
    pub applied: WrenchMsg,
    /// Limits hit.
    pub limits: LimitsMsg,
}

/// Four rotor values `{w1, w2, w3, w4}`, rad/s, airframe numbering.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rotors4 {
    /// Rotor 1.
    pub w1: f64,
    /// Rotor 2.
    pub w2: f64,
    /// Rotor 3.
    pub w3: f64,
    /// Rotor 4.
    pub w4: f64,
}

impl From<&nalgebra::Vector4<f64>> for Rotors4 {
    fn from(v: &nalgebra::Vector4<f64>) -> Self {
        Self {
            w1: v[0],
            w2: v[1],
            w3: v[2],
            w4: v[3],
        }
    }
}

impl From<Rotors4> for nalgebra::Vector4<f64> {
    fn from(r: Rotors4) -> Self {
        nalgebra::Vector4::new(r.w1, r.w2, r.w3, r.w4)
    }
}

/// `/rotors`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotorsMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Commanded speeds, rad/s.
    pub command: Rotors4,
    /// Actual speeds, rad/s.
    pub speed: Rotors4,
}

/// `/disturbance`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DisturbanceMsg {
    /// Simulation time, s.
    pub t: f64,
    /// External force, world, N.
    pub force: Vec3,
    /// External torque, body, N m.
    pub torque: Vec3,
    /// Wind, world, m/s.
    pub wind: Vec3,
}

fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `/diagnostics`. Non-finite solver numbers are written as `null` (JSON
/// has no NaN) and read back as NaN.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticsMsg {
    /// Simulation time, s.
    pub t: f64,
    /// Iterations of the last update.
    pub iterations: u32,
    /// Whether it hit its cap.
    pub cap_hit: bool,
    /// Cost before optimisation.
    #[serde(deserialize_with = "nan_if_null")]
    pub cost_before: f64,
    /// Cost after.
    #[serde(deserialize_with = "nan_if_null")]
    pub cost_after: f64,
    /// Gradient norm at the end.
    #[serde(deserialize_with = "nan_if_null")]
    pub gradient_norm: f64,
    /// Worst soft-constraint violation, rad.
    #[serde(deserialize_with = "nan_if_null")]
    pub constraint_violation: f64,
    /// Wall-clock time of the update, microseconds.
    pub solve_time_us: f64,
    /// A supervisor's fallback is in charge (older logs: false).
    #[serde(default)]
    pub on_fallback: bool,
    /// Supervisor switches so far.
    #[serde(default)]
    pub switches: u32,
    /// Supervisor updates answered with a held command so far.
    #[serde(default)]
    pub held: u32,
}

/// Foxglove `time`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000).min(u32::MAX as u64) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A unit quaternion `{x, y, z, w}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quat {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quat {
    /// The quaternion of `R = Rz(psi) Ry(theta) Rx(phi)` (body to world),
    /// `q = q_z(psi) q_y(theta) q_x(phi)`.
    pub fn from_euler(phi: f64, theta: f64, psi: f64) -> Self {
        let (sf, cf) = (0.5 * phi).sin_cos();
        let (st, ct) = (0.5 * theta).sin_cos();
        let (sp, cp) = (0.5 * psi).sin_cos();
        Self {
            w: cf * ct * cp + sf * st * sp,
            x: sf * ct * cp - cf * st * sp,
            y: cf * st * cp + sf * ct * sp,
            z: cf * ct * sp - sf * st * cp,
        }
    }
}

/// Foxglove `Pose`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

/// `foxglove.PoseInFrame`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseInFrame {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of the pose.
    pub frame_id: String,
    /// The pose.
    pub pose: Pose,
}

/// `foxglove.FrameTransform`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameTransform {
    /// Timestamp.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// Child origin in the parent frame.
    pub translation: Vec3,
    /// Child orientation in the parent frame.
    pub rotation: Quat,
}

/// `/metrics`: written once, at the end of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsMsg {
    /// Simulation time of the end, s.
    pub t: f64,
    /// `"completed"` or the kind of error that stopped the run.
    pub end: String,
    /// The error's message, if the run stopped early.
    pub error: Option<String>,
    /// The criteria (absent if the run lasted less than one plant step).
    pub metrics: Option<Metrics>,
    /// Plant steps taken.
    pub steps: u64,
    /// Wall-clock time, s.
    pub wall_time: f64,
}

/// The messages of one sample, ready to write.
pub(crate) struct SampleMessages {
    pub state: StateMsg,
    pub measured: StateMsg,
    pub reference: ReferenceMsg,
    pub error: ErrorMsg,
    pub command: CommandMsg,
    pub rotors: RotorsMsg,
    pub disturbance: DisturbanceMsg,
    pub diagnostics: DiagnosticsMsg,
}

impl SampleMessages {
    pub(crate) fn new(s: &Sample) -> Self {
        let t = s.t;
        let e = s.position_error();
        let d: &Diagnostics<f64> = &s.diagnostics;
        let dist: &Disturbance<f64> = &s.disturbance;
        Self {
            state: StateMsg::new(t, &s.state),
            measured: StateMsg::new(t, &s.measured),
            reference: ReferenceMsg::new(t, &s.reference),
            error: ErrorMsg {
                t,
                position: (&e).into(),
                distance: e.norm(),
                velocity: (&(s.reference.velocity - s.state.velocity)).into(),
                yaw: quad_control::reference::wrap_angle(s.reference.yaw - s.state.yaw()),
            },
            command: CommandMsg {
                t,
                demanded: (&s.demanded).into(),
                achieved: (&s.achieved).into(),
                applied: (&s.applied).into(),
                limits: (&s.limits).into(),
            },
            rotors: RotorsMsg {
                t,
                command: (&s.rotor_command).into(),
                speed: (&s.rotor_speeds).into(),
            },
            disturbance: DisturbanceMsg {
                t,
                force: (&dist.force).into(),
                torque: (&dist.torque).into(),
                wind: (&dist.wind).into(),
            },
            diagnostics: DiagnosticsMsg {
                t,
                iterations: d.iterations,
                cap_hit: d.cap_hit,
                cost_before: d.cost_before,
                cost_after: d.cost_after,
                gradient_norm: d.gradient_norm,
                constraint_violation: d.constraint_violation,
                solve_time_us: s.solve_time * 1e6,
                on_fallback: d.on_fallback,
                switches: d.switches,
                held: d.held,
            },
        }
    }
}

// ---- JSON Schemas -------------------------------------------------------

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

/// A number that may be `null`, standing for NaN.
fn num_or_nan(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": format!("{description} (null: NaN)")})
}

fn int(description: &str) -> Value {
    json!({"type": "integer", "description": description})
}

fn boolean(description: &str) -> Value {
    json!({"type": "boolean", "description": description})
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

fn object(title: &str, description: &str, fields: &[(&str, Value)]) -> Value {
    let mut props = serde_json::Map::new();
    for (k, v) in fields {
        props.insert((*k).to_string(), v.clone());
    }
    let required: Vec<&str> = fields.iter().map(|(k, _)| *k).collect();
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": Value::Object(props),
        "required": required,
    })
}

fn vec3(description: &str, unit: &str) -> Value {
    object(
        "quad.Vec3",
        description,
        &[
            ("x", num_or_nan(&format!("x, {unit}"))),
            ("y", num_or_nan(&format!("y, {unit}"))),
            ("z", num_or_nan(&format!("z, {unit}"))),
        ],
    )
}

fn t_field() -> (&'static str, Value) {
    ("t", num("simulation time, s"))
}

fn wrench(description: &str) -> Value {
    object(
        "quad.Wrench",
        description,
        &[
            ("thrust", num("total thrust along body z, N")),
            ("tau_x", num("roll torque, N m")),
            ("tau_y", num("pitch torque, N m")),
            ("tau_z", num("yaw torque, N m")),
        ],
    )
}

fn rotors(description: &str) -> Value {
    object(
        "quad.Rotors",
        description,
        &[
            ("w1", num("rotor 1, rad/s")),
            ("w2", num("rotor 2, rad/s")),
            ("w3", num("rotor 3, rad/s")),
            ("w4", num("rotor 4, rad/s")),
        ],
    )
}

fn bools4(description: &str) -> Value {
    json!({"type": "array", "items": {"type": "boolean"}, "minItems": 4, "maxItems": 4, "description": description})
}

/// Schema of [`StateMsg`].
pub fn state_schema(title: &str, description: &str) -> Value {
    object(
        title,
        description,
        &[
            t_field(),
            (
                "position",
                vec3("centre-of-mass position, world frame (z up)", "m"),
            ),
            (
                "velocity",
                vec3("centre-of-mass velocity, world frame", "m/s"),
            ),
            (
                "euler",
                object(
                    "quad.Euler",
                    "Z-Y-X Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll)",
                    &[
                        ("roll", num_or_nan("roll phi, rad")),
                        ("pitch", num_or_nan("pitch theta, rad")),
                        ("yaw", num_or_nan("yaw psi, rad")),
                    ],
                ),
            ),
            (
                "rates",
                object(
                    "quad.Rates",
                    "body angular rates",
                    &[
                        ("p", num_or_nan("roll rate, rad/s")),
                        ("q", num_or_nan("pitch rate, rad/s")),
                        ("r", num_or_nan("yaw rate, rad/s")),
                    ],
                ),
            ),
            ("tilt_deg", num_or_nan("tilt of body z from world z, deg")),
        ],
    )
}

/// Schema of [`ReferenceMsg`].
pub fn reference_schema() -> Value {
    object(
        "quad.Reference",
        "reference sample: flat outputs and their derivatives",
        &[
            t_field(),
            ("position", vec3("desired position, world", "m")),
            ("velocity", vec3("desired velocity", "m/s")),
            ("acceleration", vec3("desired acceleration", "m/s^2")),
            ("jerk", vec3("desired jerk", "m/s^3")),
            ("snap", vec3("desired snap", "m/s^4")),
            ("yaw", num("desired yaw, rad")),
            ("yaw_rate", num("desired yaw rate, rad/s")),
            ("yaw_acceleration", num("desired yaw acceleration, rad/s^2")),
        ],
    )
}

/// Schema of [`ErrorMsg`].
pub fn error_schema() -> Value {
    object(
        "quad.TrackingError",
        "reference minus actual",
        &[
            t_field(),
            ("position", vec3("position error", "m")),
            ("distance", num("norm of the position error, m")),
            ("velocity", vec3("velocity error", "m/s")),
            ("yaw", num("yaw error wrapped to (-pi, pi], rad")),
        ],
    )
}

/// Schema of [`CommandMsg`].
pub fn command_schema() -> Value {
    object(
        "quad.Command",
        "controller command held until the next update",
        &[
            t_field(),
            ("demanded", wrench("wrench the control law demanded")),
            (
                "achieved",
                wrench("wrench of the allocated speeds on the believed airframe"),
            ),
            ("applied", wrench("wrench the plant's rotors produce")),
            (
                "limits",
                object(
                    "quad.Limits",
                    "allocation limits hit",
                    &[
                        ("low", bools4("rotor i at its lower speed limit")),
                        ("high", bools4("rotor i at its upper speed limit")),
                        (
                            "roll_pitch_scaled",
                            boolean("roll/pitch torque scaled down"),
                        ),
                        ("thrust_shifted", boolean("thrust moved from the demand")),
                        ("yaw_scaled", boolean("yaw torque scaled down")),
                        ("clipped", boolean("speeds clipped (limits infeasible)")),
                        ("any", boolean("any limit hit")),
                    ],
                ),
            ),
        ],
    )
}

/// Schema of [`RotorsMsg`].
pub fn rotors_schema() -> Value {
    object(
        "quad.RotorSpeeds",
        "rotor angular speeds, airframe numbering",
        &[
            t_field(),
            ("command", rotors("commanded speeds")),
            ("speed", rotors("actual speeds (after motor lag)")),
        ],
    )
}

/// Schema of [`DisturbanceMsg`].
pub fn disturbance_schema() -> Value {
    object(
        "quad.Disturbance",
        "external influences on the plant",
        &[
            t_field(),
            ("force", vec3("external force, world frame", "N")),
            ("torque", vec3("external torque, body frame", "N m")),
            ("wind", vec3("wind velocity, world frame", "m/s")),
        ],
    )
}

/// Schema of [`DiagnosticsMsg`].
pub fn diagnostics_schema() -> Value {
    let nullable = |d: &str| json!({"type": ["number", "null"], "description": d});
    object(
        "quad.Diagnostics",
        "controller diagnostics of the last update",
        &[
            t_field(),
            ("iterations", int("iterations of the last update")),
            ("cap_hit", boolean("stopped at its iteration cap")),
            ("cost_before", nullable("cost before optimisation")),
            ("cost_after", nullable("cost after optimisation")),
            ("gradient_norm", nullable("final (projected) gradient norm")),
            (
                "constraint_violation",
                nullable("worst soft-constraint violation, rad"),
            ),
            (
                "solve_time_us",
                num("wall-clock time of the update, microseconds"),
            ),
            (
                "on_fallback",
                boolean("a supervisor's fallback controller is in charge"),
            ),
            ("switches", int("supervisor switches so far")),
            (
                "held",
                int("supervisor updates answered with the last good command so far"),
            ),
        ],
    )
}

fn foxglove_time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

fn foxglove_vec3(description: &str) -> Value {
    object(
        "foxglove.Vector3",
        description,
        &[
            ("x", num("x coordinate length")),
            ("y", num("y coordinate length")),
            ("z", num("z coordinate length")),
        ],
    )
}

fn foxglove_quat(description: &str) -> Value {
    object(
        "foxglove.Quaternion",
        description,
        &[
            ("x", num("x value")),
            ("y", num("y value")),
            ("z", num("z value")),
            ("w", num("w value")),
        ],
    )
}

/// The `foxglove.PoseInFrame` JSON Schema (its required fields).
pub fn pose_in_frame_schema() -> Value {
    let mut v = object(
        "foxglove.PoseInFrame",
        "A timestamped pose for an object or reference frame in 3D space",
        &[
            ("timestamp", foxglove_time("Timestamp of pose")),
            (
                "frame_id",
                string("Frame of reference for pose position and orientation"),
            ),
            (
                "pose",
                object(
                    "foxglove.Pose",
                    "Pose in 3D space",
                    &[
                        (
                            "position",
                            foxglove_vec3("Point denoting position in 3D space"),
                        ),
                        (
                            "orientation",
                            foxglove_quat("Quaternion denoting orientation in 3D space"),
                        ),
                    ],
                ),
            ),
        ],
    );
    v["$comment"] = json!("foxglove.PoseInFrame, JSON encoding");
    v
}

/// The `foxglove.FrameTransform` JSON Schema.
pub fn frame_transform_schema() -> Value {
    object(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        &[
            ("timestamp", foxglove_time("Timestamp of transform")),
            ("parent_frame_id", string("Name of the parent frame")),
            ("child_frame_id", string("Name of the child frame")),
            (
                "translation",
                foxglove_vec3("Translation component of the transform"),
            ),
            (
                "rotation",
                foxglove_quat("Rotation component of the transform"),
            ),
        ],
    )
}

/// Schema of [`RunInfo`].
pub fn run_info_schema() -> Value {
    let arr4 = |d: &str| json!({"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4, "description": d});
    object(
        "quad.RunInfo",
        "fixed facts about the run",
        &[
            ("scenario", string("scenario name")),
            ("description", string("scenario description")),
            ("controller", string("controller name")),
            ("trajectory", string("trajectory name")),
            ("duration", num("scenario duration, s")),
            ("plant_rate", num("plant rate, Hz")),
            ("controller_rate", num("controller rate, Hz")),
            ("record_rate", num("recording rate, Hz")),
            ("seed", int("seed of the random streams")),
            ("speed_min", arr4("plant rotor lower speed limits, rad/s")),
            ("speed_max", arr4("plant rotor upper speed limits, rad/s")),
            ("plant_mass", num("plant mass, kg")),
            ("believed_mass", num("believed mass, kg")),
            (
                "floor",
                json!({"type": ["number", "null"], "description": "floor altitude, m"}),
            ),
        ],
    )
}

/// Schema of [`MetricsMsg`].
pub fn metrics_schema() -> Value {
    let m = object(
        "quad.Metrics",
        "run criteria (Beniak Table 4 and more)",
        &[
            ("duration", num("simulated time covered, s")),
            (
                "phi",
                num("functional Phi = Phi(Y) + Phi(W), Beniak eq. 18"),
            ),
            ("phi_state", num("Phi(Y)")),
            ("phi_control", num("Phi(W)")),
            ("distance_mean", num("mean distance to the reference, m")),
            ("distance_rms", num("RMS distance, m")),
            ("distance_std", num("standard deviation of the distance, m")),
            ("max_deviation", num("largest distance, m")),
            ("max_deviation_time", num("time of the largest distance, s")),
            (
                "rmse",
                json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "per-axis RMSE x, y, z, m"}),
            ),
            ("max_tilt", num("largest tilt, rad")),
            ("control_energy", num("integral of W'W, N^2 s")),
            ("saturation_share", num("share of updates that hit a limit")),
            ("controller_updates", int("number of controller updates")),
            ("mean_solve_time", num("mean update time, s")),
            ("max_solve_time", num("longest update, s")),
        ],
    );
    object(
        "quad.RunMetrics",
        "written once at the end of the run",
        &[
            t_field(),
            (
                "end",
                string("completed, or the kind of error that stopped the run"),
            ),
            (
                "error",
                json!({"type": ["string", "null"], "description": "error message"}),
            ),
            ("metrics", json!({"anyOf": [m, {"type": "null"}]})),
            ("steps", int("plant steps taken")),
            ("wall_time", num("wall-clock time, s")),
        ],
    )
}

impl RunInfo {
    pub(crate) fn schema() -> Value {
        run_info_schema()
    }
}
