//! GENERATED from `api_f64.rs` by `tests/header.rs`: edit that file, then `QUAD_FFI_BLESS=1 cargo test -p quad-ffi --test header`.
//! (`tests/header.rs`: f32 -> f32, F32 -> F32, float -> float, below
//! the first line); the test fails when it is stale and
//! `QUAD_FFI_BLESS=1` rewrites it. cbindgen cannot
//! expand macros, so both files spell every function out; their bodies are
//! one call into the generic `imp` module.
//!
//! Every function is `unsafe` for the one reason stated in the crate's
//! Safety section (valid pointers), so they carry no section of their own.

use crate::imp::{self, ctl, EskfCell};
use crate::memory::objects;
use crate::sizes::*;
use crate::status::QuadStatus;
use crate::types::*;
use quad_control::feedback_linearization::FlLqr;
use quad_control::geometric::{Geometric, GeometricGains};
use quad_control::inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
use quad_control::lqi::{Lqi, LqiWeights};
use quad_control::lqr::{DecentralizedLqr, Lqr, LqrWeights};
use quad_control::nmpc::rti::RtiNmpc;
use quad_control::nmpc::{HoldReference, Nmpc};
use quad_control::pid_cascade::{CascadeRates, PidCascade, PidCascadeGains};
use quad_control::supervisor::Supervisor;
use quad_control::Allocator;
use quad_model::Params;

/// Rigid-body state, float.
pub type QuadStateF32 = QuadState<f32>;
/// Reference sample, float.
pub type QuadReferenceF32 = QuadReference<f32>;
/// Controller command, float.
pub type QuadCommandF32 = QuadCommand<f32>;
/// Allocation result, float.
pub type QuadAllocationF32 = QuadAllocation<f32>;
/// Solver statistics, float.
pub type QuadDiagnosticsF32 = QuadDiagnostics<f32>;
/// LQR weights, float.
pub type QuadLqrWeightsF32 = QuadLqrWeights<f32>;
/// Rotor of a symmetric frame, float.
pub type QuadRotorSpecF32 = QuadRotorSpec<f32>;
/// Inverse-dynamics gains, float.
pub type QuadInverseDynamicsGainsF32 = QuadInverseDynamicsGains<f32>;
/// Geometric-controller gains, float.
pub type QuadGeometricGainsF32 = QuadGeometricGains<f32>;
/// Cascade loop rates, float.
pub type QuadCascadeRatesF32 = QuadCascadeRates<f32>;
/// Supervisor switch policy, float.
pub type QuadSwitchPolicyF32 = QuadSwitchPolicy<f32>;
/// Supervisor status, float.
pub type QuadSupervisorStatusF32 = QuadSupervisorStatus<f32>;
/// CARE statistics, float.
pub type QuadCareInfoF32 = QuadCareInfo<f32>;
/// EKF configuration and initial deviations, float.
pub type QuadEskfConfigF32 = QuadEskfConfig<f32>;
/// EKF nominal state, float.
pub type QuadEskfNominalF32 = QuadEskfNominal<f32>;
/// EKF standard deviations, float.
pub type QuadEskfDeviationsF32 = QuadEskfDeviations<f32>;
/// What became of a measurement, float.
pub type QuadFusionF32 = QuadFusion<f32>;
/// Estimator health, float.
pub type QuadEstimatorHealthF32 = QuadEstimatorHealth<f32>;
/// Supervisor health limits, float.
pub type QuadHealthLimitsF32 = QuadHealthLimits<f32>;

/// The FL-LQR supervised by the centralized LQR, float.
type SupFlLqrF32 = Supervisor<f32, FlLqr<f32>, Lqr<f32>>;
/// NMPC with horizon 10, float.
type Nmpc10F32 = Nmpc<f32, 10, HoldReference>;
/// NMPC with horizon 20, float.
type Nmpc20F32 = Nmpc<f32, 20, HoldReference>;
/// RTI NMPC with horizon 10, float.
type Rti10F32 = RtiNmpc<f32, 10, HoldReference>;
/// RTI NMPC with horizon 20, float.
type Rti20F32 = RtiNmpc<f32, 20, HoldReference>;

objects! { f32;
    Params<f32> => QuadParamsF32, 1;
    Allocator<f32> => QuadAllocatorF32, 2;
    Lqr<f32> => QuadLqrF32, 3;
    DecentralizedLqr<f32> => QuadDlqrF32, 4;
    Lqi<f32> => QuadLqiF32, 5;
    FlLqr<f32> => QuadFlLqrF32, 6;
    InverseDynamics<f32> => QuadInverseDynamicsF32, 7;
    Geometric<f32> => QuadGeometricF32, 8;
    PidCascade<f32> => QuadPidCascadeF32, 9;
    Nmpc10F32 => QuadNmpc10F32, 10;
    Nmpc20F32 => QuadNmpc20F32, 11;
    Rti10F32 => QuadRti10F32, 12;
    Rti20F32 => QuadRti20F32, 13;
    SupFlLqrF32 => QuadSupervisorF32, 14;
    EskfCell<f32> => QuadEskfF32, 15;
}

/// Airframe parameters (float), validated. Build with
/// `quad_params_preset_f32` or `quad_params_symmetric_f32`.
#[repr(C, align(8))]
pub struct QuadParamsF32 {
    opaque: [u8; QUAD_PARAMS_F32_SIZE],
}

/// Builds the airframe `preset` (a `QuadAirframe` value) into `params`
/// (`size` = `sizeof(QuadParamsF32)`).
///
/// Returns `QUAD_STATUS_INVALID_ARGUMENT` for an unknown preset.
#[no_mangle]
pub unsafe extern "C" fn quad_params_preset_f32(
    params: *mut QuadParamsF32,
    size: usize,
    preset: u32,
) -> QuadStatus {
    unsafe { imp::params_preset::<f32>(params, size, preset) }
}

/// Builds a symmetric frame from numbers: `shape` a `QuadFrameShape`,
/// `mass` kg, diagonal `inertia` kg m^2, `arm` m (hub to centre), four
/// identical rotors; gravity 9.81 m/s^2, no drag.
///
/// Returns `QUAD_STATUS_MODEL` (or `QUAD_STATUS_NON_FINITE`) when the
/// numbers do not make a valid airframe.
#[no_mangle]
pub unsafe extern "C" fn quad_params_symmetric_f32(
    params: *mut QuadParamsF32,
    size: usize,
    shape: u32,
    mass: f32,
    inertia: *const [f32; 3],
    arm: f32,
    rotor: *const QuadRotorSpecF32,
) -> QuadStatus {
    unsafe { imp::params_symmetric::<f32>(params, size, shape, mass, inertia, arm, rotor) }
}

/// The hover trim: the rotor speeds (rad/s) that hold the airframe still,
/// or `QUAD_STATUS_HOVER_INFEASIBLE`.
#[no_mangle]
pub unsafe extern "C" fn quad_params_hover_f32(
    params: *const QuadParamsF32,
    speeds: *mut [f32; 4],
) -> QuadStatus {
    unsafe { imp::params_hover::<f32>(params, speeds) }
}

/// The airframe's mass, kg.
#[no_mangle]
pub unsafe extern "C" fn quad_params_mass_f32(
    params: *const QuadParamsF32,
    mass: *mut f32,
) -> QuadStatus {
    unsafe { imp::params_mass::<f32>(params, mass) }
}

/// One step of the plant, `dt` seconds: RK4 of the rigid body with the
/// first-order motor lag from rotor speeds `speeds` towards the commanded
/// `command` (both rad/s, clamped to the rotor limits), no disturbance
/// (`plant_step` of quad-model). Writes the next state and rotor speeds;
/// `state_out` may be `state` and `speeds_out` may be `speeds` (an update
/// in place).
#[no_mangle]
pub unsafe extern "C" fn quad_plant_step_f32(
    params: *const QuadParamsF32,
    state: *const QuadStateF32,
    speeds: *const [f32; 4],
    command: *const [f32; 4],
    dt: f32,
    state_out: *mut QuadStateF32,
    speeds_out: *mut [f32; 4],
) -> QuadStatus {
    unsafe { imp::plant_step::<f32>(params, state, speeds, command, dt, state_out, speeds_out) }
}

/// Tilt of the body z axis from the world z axis,
/// `acos(cos(roll) cos(pitch))`, rad.
#[no_mangle]
pub unsafe extern "C" fn quad_state_tilt_f32(
    state: *const QuadStateF32,
    tilt: *mut f32,
) -> QuadStatus {
    unsafe { imp::state_tilt(state, tilt) }
}

/// The attitude of the state's Euler angles as a unit quaternion
/// `[w, x, y, z]`, body to world, `q = q_z(psi) q_y(theta) q_x(phi)`
/// (Hamilton): the form of a mocap pose (`quad_eskf_fuse_pose_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_state_attitude_f32(
    state: *const QuadStateF32,
    attitude: *mut [f32; 4],
) -> QuadStatus {
    unsafe { imp::state_attitude(state, attitude) }
}

/// A hover set point at `position` (m) with `yaw` (rad), all derivatives
/// zero.
#[no_mangle]
pub unsafe extern "C" fn quad_reference_hover_f32(
    position: *const [f32; 3],
    yaw: f32,
    reference: *mut QuadReferenceF32,
) -> QuadStatus {
    unsafe { imp::reference_hover(position, yaw, reference) }
}

/// The allocator of an airframe (float): wrench to rotor speeds inside
/// their limits.
#[repr(C, align(8))]
pub struct QuadAllocatorF32 {
    opaque: [u8; QUAD_ALLOCATOR_F32_SIZE],
}

/// Builds the allocator of `params` into `allocator`.
#[no_mangle]
pub unsafe extern "C" fn quad_allocator_init_f32(
    allocator: *mut QuadAllocatorF32,
    size: usize,
    params: *const QuadParamsF32,
) -> QuadStatus {
    unsafe { imp::allocator_init::<f32>(allocator, size, params) }
}

/// Rotor speeds for `wrench` (`[T, tau_x, tau_y, tau_z]`, N and N m):
/// exact when the limits allow, otherwise yaw, then roll/pitch torque are
/// scaled and thrust is shifted (the `QUAD_LIMIT_*` bits say which).
#[no_mangle]
pub unsafe extern "C" fn quad_allocate_f32(
    allocator: *const QuadAllocatorF32,
    wrench: *const [f32; 4],
    allocation: *mut QuadAllocationF32,
) -> QuadStatus {
    unsafe { imp::allocate::<f32>(allocator, wrench, allocation) }
}

/// Fills `weights` with an LQR weight preset: 0 the thesis's
/// (`Q = diag(10, 10, 30, 0, 0, 0, 10, 10, 10, 0, 0, 0)`, `R = I`),
/// 1 Belkheiri's (`Q = 0.1 I`, `R = diag(0.1, 10, 100, 10)`).
#[no_mangle]
pub unsafe extern "C" fn quad_lqr_weights_preset_f32(
    preset: u32,
    weights: *mut QuadLqrWeightsF32,
) -> QuadStatus {
    unsafe { imp::lqr_weights_preset(preset, weights) }
}

/// The centralized hover LQR (float): `u = u_hover - K (x - x_ref)` with
/// `K` from the CARE of the hover linearization, then allocation.
#[repr(C, align(8))]
pub struct QuadLqrF32 {
    opaque: [u8; QUAD_LQR_F32_SIZE],
}

/// Builds the centralized hover LQR of `params` (solving its CARE) with
/// `weights`, or the thesis's weights when `weights` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_lqr_init_f32(
    lqr: *mut QuadLqrF32,
    size: usize,
    params: *const QuadParamsF32,
    weights: *const QuadLqrWeightsF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(lqr, size, params, |p| {
            ctl(Lqr::new(
                p,
                &imp::lqr_weights(weights, LqrWeights::thesis())?,
            ))
        })
    }
}

/// One update at time `t` (s): the command for `state` towards
/// `reference`. Refuses non-finite inputs with `QUAD_STATUS_NON_FINITE`.
#[no_mangle]
pub unsafe extern "C" fn quad_lqr_update_f32(
    lqr: *mut QuadLqrF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Lqr<f32>>(lqr, t, state, reference, command, true) }
}

/// The decentralized hover LQR (float): the CARE solved per decoupled
/// block of the hover linearization (Belkheiri's DLQR).
#[repr(C, align(8))]
pub struct QuadDlqrF32 {
    opaque: [u8; QUAD_DLQR_F32_SIZE],
}

/// Builds the decentralized hover LQR of `params` with `weights` (NULL:
/// the thesis's).
#[no_mangle]
pub unsafe extern "C" fn quad_dlqr_init_f32(
    dlqr: *mut QuadDlqrF32,
    size: usize,
    params: *const QuadParamsF32,
    weights: *const QuadLqrWeightsF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(dlqr, size, params, |p| {
            ctl(DecentralizedLqr::new(
                p,
                &imp::lqr_weights(weights, LqrWeights::thesis())?,
            ))
        })
    }
}

/// One update of the decentralized LQR (as `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_dlqr_update_f32(
    dlqr: *mut QuadDlqrF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, DecentralizedLqr<f32>>(dlqr, t, state, reference, command, true) }
}

/// The hover LQI (float): the LQR augmented with the integrals of the
/// x, y, z and yaw errors (offset-free under constant disturbances).
#[repr(C, align(8))]
pub struct QuadLqiF32 {
    opaque: [u8; QUAD_LQI_F32_SIZE],
}

/// Builds the LQI of `params` with the thesis's weights
/// (`LqiWeights::thesis`: the thesis's LQR weights, integral weights
/// `diag(20, 20, 60, 10)`, integral limits 2 m s and 2 rad s).
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_init_f32(
    lqi: *mut QuadLqiF32,
    size: usize,
    params: *const QuadParamsF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(lqi, size, params, |p| {
            ctl(Lqi::new(p, &LqiWeights::thesis()))
        })
    }
}

/// One update of the LQI (as `quad_lqr_update_f32`; integrates the error).
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_update_f32(
    lqi: *mut QuadLqiF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Lqi<f32>>(lqi, t, state, reference, command, true) }
}

/// Forgets the LQI's integrals.
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_reset_f32(lqi: *mut QuadLqiF32) -> QuadStatus {
    unsafe { imp::reset::<f32, Lqi<f32>>(lqi) }
}

/// The feedback-linearization LQR (float): exact linearization of the
/// translational and rotational dynamics, one LQR per axis.
#[repr(C, align(8))]
pub struct QuadFlLqrF32 {
    opaque: [u8; QUAD_FL_LQR_F32_SIZE],
}

/// Builds the FL-LQR of `params` from six axis weights (x, y, z, roll,
/// pitch, yaw), or the self-test's when `weights` is NULL (position
/// `Q = diag(10, 10)`, attitude `Q = diag(1e4, 100)`, `R = 1`).
#[no_mangle]
pub unsafe extern "C" fn quad_fl_lqr_init_f32(
    fl_lqr: *mut QuadFlLqrF32,
    size: usize,
    params: *const QuadParamsF32,
    weights: *const [QuadAxisWeights; 6],
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(fl_lqr, size, params, |p| {
            ctl(FlLqr::new(p, &imp::fl_lqr_gains(weights)?))
        })
    }
}

/// One update of the FL-LQR (as `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_fl_lqr_update_f32(
    fl_lqr: *mut QuadFlLqrF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, FlLqr<f32>>(fl_lqr, t, state, reference, command, true) }
}

/// The inverse-dynamics controller of Beniak and Gudzenko (float).
#[repr(C, align(8))]
pub struct QuadInverseDynamicsF32 {
    opaque: [u8; QUAD_INVERSE_DYNAMICS_F32_SIZE],
}

/// Builds the inverse-dynamics controller of `params` with `gains`, or
/// the published ones (`C1 = C2 = 16`, `C3 = 225`, `C4 = 40`, tilt limit
/// 0.6 rad, lift floor 0.1 g) when `gains` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_inverse_dynamics_init_f32(
    ctrl: *mut QuadInverseDynamicsF32,
    size: usize,
    params: *const QuadParamsF32,
    gains: *const QuadInverseDynamicsGainsF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(ctrl, size, params, |p| {
            let g = imp::inverse_dynamics_gains(gains, InverseDynamicsGains::published())?;
            ctl(InverseDynamics::new(p, &g))
        })
    }
}

/// One update of the inverse-dynamics controller (as
/// `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_inverse_dynamics_update_f32(
    ctrl: *mut QuadInverseDynamicsF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, InverseDynamics<f32>>(ctrl, t, state, reference, command, true) }
}

/// The geometric SE(3) controller of Lee, Leok and McClamroch (float).
#[repr(C, align(8))]
pub struct QuadGeometricF32 {
    opaque: [u8; QUAD_GEOMETRIC_F32_SIZE],
}

/// Builds the geometric controller of `params` with `gains`, or
/// `GeometricGains::belkheiri` (the self-test's) when `gains` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_geometric_init_f32(
    ctrl: *mut QuadGeometricF32,
    size: usize,
    params: *const QuadParamsF32,
    gains: *const QuadGeometricGainsF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(ctrl, size, params, |p| {
            let g = imp::geometric_gains(gains, GeometricGains::belkheiri())?;
            ctl(Geometric::new(p, &g))
        })
    }
}

/// One update of the geometric controller (as `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_geometric_update_f32(
    ctrl: *mut QuadGeometricF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Geometric<f32>>(ctrl, t, state, reference, command, true) }
}

/// The PX4-style P/PID cascade (float): position P, velocity PID,
/// attitude P, rate PID.
#[repr(C, align(8))]
pub struct QuadPidCascadeF32 {
    opaque: [u8; QUAD_PID_CASCADE_F32_SIZE],
}

/// Builds the cascade of `params` with PX4's gains at `rates` (NULL:
/// PX4's, 1 kHz / 250 Hz / 100 Hz). Call its update at `rates.base`.
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_init_f32(
    ctrl: *mut QuadPidCascadeF32,
    size: usize,
    params: *const QuadParamsF32,
    rates: *const QuadCascadeRatesF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(ctrl, size, params, |p| {
            let r = imp::cascade_rates(rates, CascadeRates::px4())?;
            ctl(PidCascade::new(p, &PidCascadeGains::px4(), &r))
        })
    }
}

/// One update of the cascade (as `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_update_f32(
    ctrl: *mut QuadPidCascadeF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, PidCascade<f32>>(ctrl, t, state, reference, command, true) }
}

/// Forgets the cascade's integrators and loop phase.
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_reset_f32(ctrl: *mut QuadPidCascadeF32) -> QuadStatus {
    unsafe { imp::reset::<f32, PidCascade<f32>>(ctrl) }
}

/// The NMPC (float), horizon 10 (the self-test's), projected-gradient
/// method, `NmpcConfig::standard` (50 ms steps), the set point held over
/// the horizon. Warm-started from its last solution.
#[repr(C, align(8))]
pub struct QuadNmpc10F32 {
    opaque: [u8; QUAD_NMPC10_F32_SIZE],
}

/// Builds the N = 10 NMPC of `params` (terminal weight by CARE) with
/// `NmpcConfig::standard`; `max_iterations` caps the gradient iterations
/// per update (0: the standard cap).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_init_f32(
    nmpc: *mut QuadNmpc10F32,
    size: usize,
    params: *const QuadParamsF32,
    max_iterations: u32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(nmpc, size, params, |p| {
            ctl(Nmpc10F32::holding(p, &imp::nmpc_config(p, max_iterations)))
        })
    }
}

/// One update of the NMPC (as `quad_lqr_update_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_update_f32(
    nmpc: *mut QuadNmpc10F32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Nmpc10F32>(nmpc, t, state, reference, command, true) }
}

/// Forgets the NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_reset_f32(nmpc: *mut QuadNmpc10F32) -> QuadStatus {
    unsafe { imp::reset::<f32, Nmpc10F32>(nmpc) }
}

/// The solver statistics of the NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_diagnostics_f32(
    nmpc: *const QuadNmpc10F32,
    diagnostics: *mut QuadDiagnosticsF32,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f32, Nmpc10F32>(nmpc, diagnostics) }
}

/// The NMPC (float) with horizon 20; otherwise as `QuadNmpc10F32`.
#[repr(C, align(8))]
pub struct QuadNmpc20F32 {
    opaque: [u8; QUAD_NMPC20_F32_SIZE],
}

/// Builds the N = 20 NMPC (as `quad_nmpc10_init_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_init_f32(
    nmpc: *mut QuadNmpc20F32,
    size: usize,
    params: *const QuadParamsF32,
    max_iterations: u32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(nmpc, size, params, |p| {
            ctl(Nmpc20F32::holding(p, &imp::nmpc_config(p, max_iterations)))
        })
    }
}

/// One update of the N = 20 NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_update_f32(
    nmpc: *mut QuadNmpc20F32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Nmpc20F32>(nmpc, t, state, reference, command, true) }
}

/// Forgets the N = 20 NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_reset_f32(nmpc: *mut QuadNmpc20F32) -> QuadStatus {
    unsafe { imp::reset::<f32, Nmpc20F32>(nmpc) }
}

/// The solver statistics of the N = 20 NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_diagnostics_f32(
    nmpc: *const QuadNmpc20F32,
    diagnostics: *mut QuadDiagnosticsF32,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f32, Nmpc20F32>(nmpc, diagnostics) }
}

/// The NMPC (float) solved by Gauss-Newton SQP in real-time-iteration
/// form (`RtiNmpc`), horizon 10, `NmpcConfig::standard`.
#[repr(C, align(8))]
pub struct QuadRti10F32 {
    opaque: [u8; QUAD_RTI10_F32_SIZE],
}

/// Builds the N = 10 RTI NMPC of `params`: `sqp_iterations` SQP
/// iterations per update (0: 1, the real-time iteration) and at most
/// `qp_iterations` projected-Newton iterations per QP (0: 8).
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_init_f32(
    rti: *mut QuadRti10F32,
    size: usize,
    params: *const QuadParamsF32,
    sqp_iterations: u32,
    qp_iterations: u32,
) -> QuadStatus {
    unsafe { imp::rti_init::<f32, 10>(rti, size, params, sqp_iterations, qp_iterations) }
}

/// One update of the N = 10 RTI NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_update_f32(
    rti: *mut QuadRti10F32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Rti10F32>(rti, t, state, reference, command, true) }
}

/// Forgets the N = 10 RTI NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_reset_f32(rti: *mut QuadRti10F32) -> QuadStatus {
    unsafe { imp::reset::<f32, Rti10F32>(rti) }
}

/// The solver statistics of the N = 10 RTI NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_diagnostics_f32(
    rti: *const QuadRti10F32,
    diagnostics: *mut QuadDiagnosticsF32,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f32, Rti10F32>(rti, diagnostics) }
}

/// The RTI NMPC (float) with horizon 20; otherwise as `QuadRti10F32`.
#[repr(C, align(8))]
pub struct QuadRti20F32 {
    opaque: [u8; QUAD_RTI20_F32_SIZE],
}

/// Builds the N = 20 RTI NMPC (as `quad_rti10_init_f32`).
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_init_f32(
    rti: *mut QuadRti20F32,
    size: usize,
    params: *const QuadParamsF32,
    sqp_iterations: u32,
    qp_iterations: u32,
) -> QuadStatus {
    unsafe { imp::rti_init::<f32, 20>(rti, size, params, sqp_iterations, qp_iterations) }
}

/// One update of the N = 20 RTI NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_update_f32(
    rti: *mut QuadRti20F32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, Rti20F32>(rti, t, state, reference, command, true) }
}

/// Forgets the N = 20 RTI NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_reset_f32(rti: *mut QuadRti20F32) -> QuadStatus {
    unsafe { imp::reset::<f32, Rti20F32>(rti) }
}

/// The solver statistics of the N = 20 RTI NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_diagnostics_f32(
    rti: *const QuadRti20F32,
    diagnostics: *mut QuadDiagnosticsF32,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f32, Rti20F32>(rti, diagnostics) }
}

/// The supervisor (float): the FL-LQR as primary, the centralized LQR as
/// fallback; switches on a primary error, a non-finite or out-of-limits
/// command or a tilt outside the envelope, and holds the last good command
/// briefly through a non-finite state.
#[repr(C, align(8))]
pub struct QuadSupervisorF32 {
    opaque: [u8; QUAD_SUPERVISOR_F32_SIZE],
}

/// Builds the supervisor of `params`: the FL-LQR with `fl_weights` (NULL:
/// as `quad_fl_lqr_init_f32`), the LQR with `lqr_weights` (NULL: the
/// thesis's), switching by `policy` (NULL: the defaults).
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_init_f32(
    supervisor: *mut QuadSupervisorF32,
    size: usize,
    params: *const QuadParamsF32,
    fl_weights: *const [QuadAxisWeights; 6],
    lqr_weights: *const QuadLqrWeightsF32,
    policy: *const QuadSwitchPolicyF32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f32, _>(supervisor, size, params, |p| {
            let primary = ctl(FlLqr::new(p, &imp::fl_lqr_gains(fl_weights)?))?;
            let lw = imp::lqr_weights(lqr_weights, LqrWeights::thesis())?;
            let fallback = ctl(Lqr::new(p, &lw))?;
            ctl(Supervisor::new(
                p,
                primary,
                fallback,
                &imp::switch_policy(policy)?,
            ))
        })
    }
}

/// One update of the supervisor. Unlike the other controllers it accepts
/// a non-finite state (it holds the last good command for up to
/// `max_hold`, then refuses with `QUAD_STATUS_NON_FINITE`).
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_update_f32(
    supervisor: *mut QuadSupervisorF32,
    t: f32,
    state: *const QuadStateF32,
    reference: *const QuadReferenceF32,
    command: *mut QuadCommandF32,
) -> QuadStatus {
    unsafe { imp::update::<f32, SupFlLqrF32>(supervisor, t, state, reference, command, false) }
}

/// The supervisor's switching state.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_status_f32(
    supervisor: *const QuadSupervisorF32,
    status: *mut QuadSupervisorStatusF32,
) -> QuadStatus {
    unsafe { imp::supervisor_status::<f32, FlLqr<f32>, Lqr<f32>>(supervisor, status) }
}

/// Hands the state estimator's health (`quad_eskf_health_f32`) to the
/// supervisor for its next updates, until replaced; before the first call
/// no health check is made. When the health breaks a bound of the health
/// limits (`quad_supervisor_set_health_limits_f32`) the supervisor hands
/// over to its fallback (switch reason 6) and stays there until the
/// health is back. A NaN figure is such a fault, not a refusal.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_set_estimator_health_f32(
    supervisor: *mut QuadSupervisorF32,
    health: *const QuadEstimatorHealthF32,
) -> QuadStatus {
    unsafe { imp::supervisor_set_health::<f32, FlLqr<f32>, Lqr<f32>>(supervisor, health) }
}

/// Replaces the supervisor's bounds on the estimator's health (defaults:
/// NIS per dof 4, position deviation 1 m, attitude deviation 0.1 rad, 5
/// rejections). `QUAD_STATUS_CONFIG` for a bound that is not positive.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_set_health_limits_f32(
    supervisor: *mut QuadSupervisorF32,
    limits: *const QuadHealthLimitsF32,
) -> QuadStatus {
    unsafe { imp::supervisor_set_limits::<f32, FlLqr<f32>, Lqr<f32>>(supervisor, limits) }
}

/// The error-state (multiplicative) EKF of quad-estimate (float): nominal
/// position, velocity, attitude and IMU biases, a 15-state error
/// covariance, IMU propagation, gated Joseph-form updates from a mocap
/// pose, GPS and a barometer, and a reset path (Sola 2017, sec. 5-7).
#[repr(C, align(8))]
pub struct QuadEskfF32 {
    opaque: [u8; QUAD_ESKF_F32_SIZE],
}

/// Solves the continuous algebraic Riccati equation
/// `A'P + PA - PBR^-1B'P + Q = 0` for the stabilizing `P` (n x n) and the
/// gain `K = R^-1 B'P` (m x n) by the Hamiltonian matrix sign function with
/// Newton-Kleinman refinement (quad-control's `care::solve`). All matrices
/// row-major: `a` n x n, `b` n x m, `q` n x n, `r` m x m.
///
/// Sizes built in: (n, m) = (2, 1) (one FL-LQR axis), (12, 4) (the hover
/// LQR), (16, 4) (the LQI); others give `QUAD_STATUS_UNSUPPORTED`.
/// `QUAD_STATUS_CARE` when the problem has no stabilizing solution or the
/// solver cannot certify one.
#[no_mangle]
pub unsafe extern "C" fn quad_care_solve_f32(
    n: usize,
    m: usize,
    a: *const f32,
    b: *const f32,
    q: *const f32,
    r: *const f32,
    p: *mut f32,
    k: *mut f32,
    info: *mut QuadCareInfoF32,
) -> QuadStatus {
    unsafe { imp::care_solve(n, m, a, b, q, r, p, k, info) }
}
