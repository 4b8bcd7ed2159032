//! The attitude quaternion of the state messages.

use super::{nan_if_null, Quat, Vec3};
use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A unit quaternion `{w, x, y, z}` (Hamilton, scalar first), body to
/// world: the scalar part `w` and the vector part's `x`, `y`, `z`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(title = "quad.Quaternion")]
pub struct QuaternionMsg {
    /// Scalar part (`null`: NaN).
    #[serde(deserialize_with = "nan_if_null")]
    #[schemars(with = "Option<f64>")]
    pub w: f64,
    /// Vector part.
    #[serde(flatten)]
    pub v: Vec3,
}

impl QuaternionMsg {
    /// What a log written before the field existed reads as: not recorded.
    pub(super) fn unrecorded() -> Self {
        Quat::from_euler(f64::NAN, 0.0, 0.0).into()
    }
}

impl From<Quat> for QuaternionMsg {
    fn from(q: Quat) -> Self {
        let v = Vector3::new(q.x, q.y, q.z);
        Self {
            w: q.w,
            v: (&v).into(),
        }
    }
}
