//! The error-state EKF's entry points, double; `eskf_f32.rs` (float) is generated from this file by `tests/header.rs`.
//!
//! The EKF's object, its configuration default, init, IMU propagation,
//! fusion of each measurement, and its state, nominal state and health
//! (the supervisor's side is in the API file with the other controllers).
//!
//! Every function is `unsafe` for the one reason stated in the crate's
//! Safety section (valid pointers), so they carry no section of their own.

use crate::api_f64::{
    QuadEskfConfigF64, QuadEskfDeviationsF64, QuadEskfF64, QuadEskfNominalF64,
    QuadEstimatorHealthF64, QuadFusionF64, QuadStateF64,
};
use crate::imp;
use crate::status::QuadStatus;

/// Fills `config` with the EKF's defaults (see `QuadEskfConfigF64`).
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_config_default_f64(
    config: *mut QuadEskfConfigF64,
) -> QuadStatus {
    unsafe { imp::eskf_config_default(config) }
}

/// Builds the EKF with `config` (NULL: the defaults) at the position,
/// velocity and attitude (Euler angles) of `initial`, biases zero; its
/// body rates are the state's until the first propagation.
/// `QUAD_STATUS_INVALID_ARGUMENT` for a parameter out of range.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_init_f64(
    eskf: *mut QuadEskfF64,
    size: usize,
    config: *const QuadEskfConfigF64,
    initial: *const QuadStateF64,
) -> QuadStatus {
    unsafe { imp::eskf_init(eskf, size, config, initial) }
}

/// Propagates the EKF over `dt` seconds with the IMU sample held: `gyro`
/// rad/s and `accel` (specific force, `+g` along body z at rest) m/s^2,
/// body frame. `QUAD_STATUS_INVALID_ARGUMENT` for `dt <= 0`, `dt` beyond
/// `max_dt` or a sample beyond `max_gyro`/`max_accel`;
/// `QUAD_STATUS_ESTIMATOR` if the result would not be finite. On failure
/// the filter is unchanged.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_propagate_f64(
    eskf: *mut QuadEskfF64,
    gyro: *const [f64; 3],
    accel: *const [f64; 3],
    dt: f64,
) -> QuadStatus {
    unsafe { imp::eskf_propagate(eskf, gyro, accel, dt) }
}

/// Fuses a mocap pose, `position` m and `attitude` a quaternion
/// `[w, x, y, z]` body to world (renormalized), gated; writes the verdict
/// to `fusion`. A rejected pose leaves the filter unchanged but for the
/// mocap's rejection count. `QUAD_STATUS_MODEL` for a zero quaternion,
/// `QUAD_STATUS_ESTIMATOR` if the update fails (the filter unchanged).
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_fuse_pose_f64(
    eskf: *mut QuadEskfF64,
    position: *const [f64; 3],
    attitude: *const [f64; 4],
    fusion: *mut QuadFusionF64,
) -> QuadStatus {
    unsafe { imp::eskf_fuse(eskf, || imp::pose(position, attitude), fusion) }
}

/// Fuses a GPS position (local world frame, m), as
/// `quad_eskf_fuse_pose_f64`.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_fuse_gps_position_f64(
    eskf: *mut QuadEskfF64,
    position: *const [f64; 3],
    fusion: *mut QuadFusionF64,
) -> QuadStatus {
    unsafe {
        let m = || imp::vector3(position, quad_estimate::Measurement::GpsPosition);
        imp::eskf_fuse(eskf, m, fusion)
    }
}

/// Fuses a GPS velocity (world frame, m/s), as `quad_eskf_fuse_pose_f64`.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_fuse_gps_velocity_f64(
    eskf: *mut QuadEskfF64,
    velocity: *const [f64; 3],
    fusion: *mut QuadFusionF64,
) -> QuadStatus {
    unsafe {
        let m = || imp::vector3(velocity, quad_estimate::Measurement::GpsVelocity);
        imp::eskf_fuse(eskf, m, fusion)
    }
}

/// Fuses a barometric altitude (world z, m), as `quad_eskf_fuse_pose_f64`.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_fuse_baro_f64(
    eskf: *mut QuadEskfF64,
    altitude: f64,
    fusion: *mut QuadFusionF64,
) -> QuadStatus {
    unsafe { imp::eskf_fuse(eskf, || imp::baro(altitude), fusion) }
}

/// The estimate as the controllers take it: position, velocity, Euler
/// angles of the attitude and body rates (the last gyro sample minus the
/// gyro bias estimate), and, unless `deviations` is NULL, the standard
/// deviations of the error state. The Euler angles are the principal ones
/// (`near` NULL) or those on the branch nearest `near` (pass the last
/// state's angles to continue a yaw past +-pi).
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_state_f64(
    eskf: *const QuadEskfF64,
    near: *const [f64; 3],
    state: *mut QuadStateF64,
    deviations: *mut QuadEskfDeviationsF64,
) -> QuadStatus {
    unsafe { imp::eskf_state(eskf, near, state, deviations) }
}

/// The EKF's nominal state: the quaternion and the IMU bias estimates.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_nominal_f64(
    eskf: *const QuadEskfF64,
    nominal: *mut QuadEskfNominalF64,
) -> QuadStatus {
    unsafe { imp::eskf_nominal(eskf, nominal) }
}

/// The EKF's health for the supervisor: the exponential average (weight
/// 0.1, from 1) of the position source's (mocap, GPS position) NIS per
/// degree of freedom, including rejected measurements; the largest
/// position and attitude deviations; the most consecutive rejections of
/// a source.
#[no_mangle]
pub unsafe extern "C" fn quad_eskf_health_f64(
    eskf: *const QuadEskfF64,
    health: *mut QuadEstimatorHealthF64,
) -> QuadStatus {
    unsafe { imp::eskf_health(eskf, health) }
}
