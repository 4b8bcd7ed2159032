//! The messages of the pose channels in Foxglove's own shapes,
//! `foxglove.PoseInFrame` and `foxglove.FrameTransform`, and their JSON
//! Schemas as Foxglove publishes them (`foxglove/schemas`, JSON Schema
//! flavour): field names, nesting and titles must stay exactly these for
//! Foxglove's 3D panel to recognise the messages, so these schemas are
//! transcribed, not derived.

use super::Vec3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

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

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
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
