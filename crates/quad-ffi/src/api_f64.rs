//! The `f64` entry points. `api_f32.rs` is generated from this file
//! (`tests/header.rs`: f64 -> f32, F64 -> F32, double -> float, below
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

/// Rigid-body state, double.
pub type QuadStateF64 = QuadState<f64>;
/// Reference sample, double.
pub type QuadReferenceF64 = QuadReference<f64>;
/// Controller command, double.
pub type QuadCommandF64 = QuadCommand<f64>;
/// Allocation result, double.
pub type QuadAllocationF64 = QuadAllocation<f64>;
/// Solver statistics, double.
pub type QuadDiagnosticsF64 = QuadDiagnostics<f64>;
/// LQR weights, double.
pub type QuadLqrWeightsF64 = QuadLqrWeights<f64>;
/// Rotor of a symmetric frame, double.
pub type QuadRotorSpecF64 = QuadRotorSpec<f64>;
/// Inverse-dynamics gains, double.
pub type QuadInverseDynamicsGainsF64 = QuadInverseDynamicsGains<f64>;
/// Geometric-controller gains, double.
pub type QuadGeometricGainsF64 = QuadGeometricGains<f64>;
/// Cascade loop rates, double.
pub type QuadCascadeRatesF64 = QuadCascadeRates<f64>;
/// Supervisor switch policy, double.
pub type QuadSwitchPolicyF64 = QuadSwitchPolicy<f64>;
/// Supervisor status, double.
pub type QuadSupervisorStatusF64 = QuadSupervisorStatus<f64>;
/// CARE statistics, double.
pub type QuadCareInfoF64 = QuadCareInfo<f64>;
/// EKF configuration and initial deviations, double.
pub type QuadEskfConfigF64 = QuadEskfConfig<f64>;
/// EKF nominal state, double.
pub type QuadEskfNominalF64 = QuadEskfNominal<f64>;
/// EKF standard deviations, double.
pub type QuadEskfDeviationsF64 = QuadEskfDeviations<f64>;
/// What became of a measurement, double.
pub type QuadFusionF64 = QuadFusion<f64>;
/// Estimator health, double.
pub type QuadEstimatorHealthF64 = QuadEstimatorHealth<f64>;
/// Supervisor health limits, double.
pub type QuadHealthLimitsF64 = QuadHealthLimits<f64>;

/// The FL-LQR supervised by the centralized LQR, double.
type SupFlLqrF64 = Supervisor<f64, FlLqr<f64>, Lqr<f64>>;
/// NMPC with horizon 10, double.
type Nmpc10F64 = Nmpc<f64, 10, HoldReference>;
/// NMPC with horizon 20, double.
type Nmpc20F64 = Nmpc<f64, 20, HoldReference>;
/// RTI NMPC with horizon 10, double.
type Rti10F64 = RtiNmpc<f64, 10, HoldReference>;
/// RTI NMPC with horizon 20, double.
type Rti20F64 = RtiNmpc<f64, 20, HoldReference>;

objects! { f64;
    Params<f64> => QuadParamsF64, 1;
    Allocator<f64> => QuadAllocatorF64, 2;
    Lqr<f64> => QuadLqrF64, 3;
    DecentralizedLqr<f64> => QuadDlqrF64, 4;
    Lqi<f64> => QuadLqiF64, 5;
    FlLqr<f64> => QuadFlLqrF64, 6;
    InverseDynamics<f64> => QuadInverseDynamicsF64, 7;
    Geometric<f64> => QuadGeometricF64, 8;
    PidCascade<f64> => QuadPidCascadeF64, 9;
    Nmpc10F64 => QuadNmpc10F64, 10;
    Nmpc20F64 => QuadNmpc20F64, 11;
    Rti10F64 => QuadRti10F64, 12;
    Rti20F64 => QuadRti20F64, 13;
    SupFlLqrF64 => QuadSupervisorF64, 14;
    EskfCell<f64> => QuadEskfF64, 15;
}

/// Airframe parameters (double), validated. Build with
/// `quad_params_preset_f64` or `quad_params_symmetric_f64`.
#[repr(C, align(8))]
pub struct QuadParamsF64 {
    opaque: [u8; QUAD_PARAMS_F64_SIZE],
}

/// Builds the airframe `preset` (a `QuadAirframe` value) into `params`
/// (`size` = `sizeof(QuadParamsF64)`).
///
/// Returns `QUAD_STATUS_INVALID_ARGUMENT` for an unknown preset.
#[no_mangle]
pub unsafe extern "C" fn quad_params_preset_f64(
    params: *mut QuadParamsF64,
    size: usize,
    preset: u32,
) -> QuadStatus {
    unsafe { imp::params_preset::<f64>(params, size, preset) }
}

/// Builds a symmetric frame from numbers: `shape` a `QuadFrameShape`,
/// `mass` kg, diagonal `inertia` kg m^2, `arm` m (hub to centre), four
/// identical rotors; gravity 9.81 m/s^2, no drag.
///
/// Returns `QUAD_STATUS_MODEL` (or `QUAD_STATUS_NON_FINITE`) when the
/// numbers do not make a valid airframe.
#[no_mangle]
pub unsafe extern "C" fn quad_params_symmetric_f64(
    params: *mut QuadParamsF64,
    size: usize,
    shape: u32,
    mass: f64,
    inertia: *const [f64; 3],
    arm: f64,
    rotor: *const QuadRotorSpecF64,
) -> QuadStatus {
    unsafe { imp::params_symmetric::<f64>(params, size, shape, mass, inertia, arm, rotor) }
}

/// The hover trim: the rotor speeds (rad/s) that hold the airframe still,
/// or `QUAD_STATUS_HOVER_INFEASIBLE`.
#[no_mangle]
pub unsafe extern "C" fn quad_params_hover_f64(
    params: *const QuadParamsF64,
    speeds: *mut [f64; 4],
) -> QuadStatus {
    unsafe { imp::params_hover::<f64>(params, speeds) }
}

/// The airframe's mass, kg.
#[no_mangle]
pub unsafe extern "C" fn quad_params_mass_f64(
    params: *const QuadParamsF64,
    mass: *mut f64,
) -> QuadStatus {
    unsafe { imp::params_mass::<f64>(params, mass) }
}

/// One step of the plant, `dt` seconds: RK4 of the rigid body with the
/// first-order motor lag from rotor speeds `speeds` towards the commanded
/// `command` (both rad/s, clamped to the rotor limits), no disturbance
/// (`plant_step` of quad-model). Writes the next state and rotor speeds;
/// `state_out` may be `state` and `speeds_out` may be `speeds` (an update
/// in place).
#[no_mangle]
pub unsafe extern "C" fn quad_plant_step_f64(
    params: *const QuadParamsF64,
    state: *const QuadStateF64,
    speeds: *const [f64; 4],
    command: *const [f64; 4],
    dt: f64,
    state_out: *mut QuadStateF64,
    speeds_out: *mut [f64; 4],
) -> QuadStatus {
    unsafe { imp::plant_step::<f64>(params, state, speeds, command, dt, state_out, speeds_out) }
}

/// Tilt of the body z axis from the world z axis,
/// `acos(cos(roll) cos(pitch))`, rad.
#[no_mangle]
pub unsafe extern "C" fn quad_state_tilt_f64(
    state: *const QuadStateF64,
    tilt: *mut f64,
) -> QuadStatus {
    unsafe { imp::state_tilt(state, tilt) }
}

/// The attitude of the state's Euler angles as a unit quaternion
/// `[w, x, y, z]`, body to world, `q = q_z(psi) q_y(theta) q_x(phi)`
/// (Hamilton): the form of a mocap pose (`quad_eskf_fuse_pose_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_state_attitude_f64(
    state: *const QuadStateF64,
    attitude: *mut [f64; 4],
) -> QuadStatus {
    unsafe { imp::state_attitude(state, attitude) }
}

/// A hover set point at `position` (m) with `yaw` (rad), all derivatives
/// zero.
#[no_mangle]
pub unsafe extern "C" fn quad_reference_hover_f64(
    position: *const [f64; 3],
    yaw: f64,
    reference: *mut QuadReferenceF64,
) -> QuadStatus {
    unsafe { imp::reference_hover(position, yaw, reference) }
}

/// The allocator of an airframe (double): wrench to rotor speeds inside
/// their limits.
#[repr(C, align(8))]
pub struct QuadAllocatorF64 {
    opaque: [u8; QUAD_ALLOCATOR_F64_SIZE],
}

/// Builds the allocator of `params` into `allocator`.
#[no_mangle]
pub unsafe extern "C" fn quad_allocator_init_f64(
    allocator: *mut QuadAllocatorF64,
    size: usize,
    params: *const QuadParamsF64,
) -> QuadStatus {
    unsafe { imp::allocator_init::<f64>(allocator, size, params) }
}

/// Rotor speeds for `wrench` (`[T, tau_x, tau_y, tau_z]`, N and N m):
/// exact when the limits allow, otherwise yaw, then roll/pitch torque are
/// scaled and thrust is shifted (the `QUAD_LIMIT_*` bits say which).
#[no_mangle]
pub unsafe extern "C" fn quad_allocate_f64(
    allocator: *const QuadAllocatorF64,
    wrench: *const [f64; 4],
    allocation: *mut QuadAllocationF64,
) -> QuadStatus {
    unsafe { imp::allocate::<f64>(allocator, wrench, allocation) }
}

/// Fills `weights` with an LQR weight preset: 0 the thesis's
/// (`Q = diag(10, 10, 30, 0, 0, 0, 10, 10, 10, 0, 0, 0)`, `R = I`),
/// 1 Belkheiri's (`Q = 0.1 I`, `R = diag(0.1, 10, 100, 10)`).
#[no_mangle]
pub unsafe extern "C" fn quad_lqr_weights_preset_f64(
    preset: u32,
    weights: *mut QuadLqrWeightsF64,
) -> QuadStatus {
    unsafe { imp::lqr_weights_preset(preset, weights) }
}

/// The centralized hover LQR (double): `u = u_hover - K (x - x_ref)` with
/// `K` from the CARE of the hover linearization, then allocation.
#[repr(C, align(8))]
pub struct QuadLqrF64 {
    opaque: [u8; QUAD_LQR_F64_SIZE],
}

/// Builds the centralized hover LQR of `params` (solving its CARE) with
/// `weights`, or the thesis's weights when `weights` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_lqr_init_f64(
    lqr: *mut QuadLqrF64,
    size: usize,
    params: *const QuadParamsF64,
    weights: *const QuadLqrWeightsF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(lqr, size, params, |p| {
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
pub unsafe extern "C" fn quad_lqr_update_f64(
    lqr: *mut QuadLqrF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Lqr<f64>>(lqr, t, state, reference, command, true) }
}

/// The decentralized hover LQR (double): the CARE solved per decoupled
/// block of the hover linearization (Belkheiri's DLQR).
#[repr(C, align(8))]
pub struct QuadDlqrF64 {
    opaque: [u8; QUAD_DLQR_F64_SIZE],
}

/// Builds the decentralized hover LQR of `params` with `weights` (NULL:
/// the thesis's).
#[no_mangle]
pub unsafe extern "C" fn quad_dlqr_init_f64(
    dlqr: *mut QuadDlqrF64,
    size: usize,
    params: *const QuadParamsF64,
    weights: *const QuadLqrWeightsF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(dlqr, size, params, |p| {
            ctl(DecentralizedLqr::new(
                p,
                &imp::lqr_weights(weights, LqrWeights::thesis())?,
            ))
        })
    }
}

/// One update of the decentralized LQR (as `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_dlqr_update_f64(
    dlqr: *mut QuadDlqrF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, DecentralizedLqr<f64>>(dlqr, t, state, reference, command, true) }
}

/// The hover LQI (double): the LQR augmented with the integrals of the
/// x, y, z and yaw errors (offset-free under constant disturbances).
#[repr(C, align(8))]
pub struct QuadLqiF64 {
    opaque: [u8; QUAD_LQI_F64_SIZE],
}

/// Builds the LQI of `params` with the thesis's weights
/// (`LqiWeights::thesis`: the thesis's LQR weights, integral weights
/// `diag(20, 20, 60, 10)`, integral limits 2 m s and 2 rad s).
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_init_f64(
    lqi: *mut QuadLqiF64,
    size: usize,
    params: *const QuadParamsF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(lqi, size, params, |p| {
            ctl(Lqi::new(p, &LqiWeights::thesis()))
        })
    }
}

/// One update of the LQI (as `quad_lqr_update_f64`; integrates the error).
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_update_f64(
    lqi: *mut QuadLqiF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Lqi<f64>>(lqi, t, state, reference, command, true) }
}

/// Forgets the LQI's integrals.
#[no_mangle]
pub unsafe extern "C" fn quad_lqi_reset_f64(lqi: *mut QuadLqiF64) -> QuadStatus {
    unsafe { imp::reset::<f64, Lqi<f64>>(lqi) }
}

/// The feedback-linearization LQR (double): exact linearization of the
/// translational and rotational dynamics, one LQR per axis.
#[repr(C, align(8))]
pub struct QuadFlLqrF64 {
    opaque: [u8; QUAD_FL_LQR_F64_SIZE],
}

/// Builds the FL-LQR of `params` from six axis weights (x, y, z, roll,
/// pitch, yaw), or the self-test's when `weights` is NULL (position
/// `Q = diag(10, 10)`, attitude `Q = diag(1e4, 100)`, `R = 1`).
#[no_mangle]
pub unsafe extern "C" fn quad_fl_lqr_init_f64(
    fl_lqr: *mut QuadFlLqrF64,
    size: usize,
    params: *const QuadParamsF64,
    weights: *const [QuadAxisWeights; 6],
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(fl_lqr, size, params, |p| {
            ctl(FlLqr::new(p, &imp::fl_lqr_gains(weights)?))
        })
    }
}

/// One update of the FL-LQR (as `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_fl_lqr_update_f64(
    fl_lqr: *mut QuadFlLqrF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, FlLqr<f64>>(fl_lqr, t, state, reference, command, true) }
}

/// The inverse-dynamics controller of Beniak and Gudzenko (double).
#[repr(C, align(8))]
pub struct QuadInverseDynamicsF64 {
    opaque: [u8; QUAD_INVERSE_DYNAMICS_F64_SIZE],
}

/// Builds the inverse-dynamics controller of `params` with `gains`, or
/// the published ones (`C1 = C2 = 16`, `C3 = 225`, `C4 = 40`, tilt limit
/// 0.6 rad, lift floor 0.1 g) when `gains` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_inverse_dynamics_init_f64(
    ctrl: *mut QuadInverseDynamicsF64,
    size: usize,
    params: *const QuadParamsF64,
    gains: *const QuadInverseDynamicsGainsF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(ctrl, size, params, |p| {
            let g = imp::inverse_dynamics_gains(gains, InverseDynamicsGains::published())?;
            ctl(InverseDynamics::new(p, &g))
        })
    }
}

/// One update of the inverse-dynamics controller (as
/// `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_inverse_dynamics_update_f64(
    ctrl: *mut QuadInverseDynamicsF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, InverseDynamics<f64>>(ctrl, t, state, reference, command, true) }
}

/// The geometric SE(3) controller of Lee, Leok and McClamroch (double).
#[repr(C, align(8))]
pub struct QuadGeometricF64 {
    opaque: [u8; QUAD_GEOMETRIC_F64_SIZE],
}

/// Builds the geometric controller of `params` with `gains`, or
/// `GeometricGains::belkheiri` (the self-test's) when `gains` is NULL.
#[no_mangle]
pub unsafe extern "C" fn quad_geometric_init_f64(
    ctrl: *mut QuadGeometricF64,
    size: usize,
    params: *const QuadParamsF64,
    gains: *const QuadGeometricGainsF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(ctrl, size, params, |p| {
            let g = imp::geometric_gains(gains, GeometricGains::belkheiri())?;
            ctl(Geometric::new(p, &g))
        })
    }
}

/// One update of the geometric controller (as `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_geometric_update_f64(
    ctrl: *mut QuadGeometricF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Geometric<f64>>(ctrl, t, state, reference, command, true) }
}

/// The PX4-style P/PID cascade (double): position P, velocity PID,
/// attitude P, rate PID.
#[repr(C, align(8))]
pub struct QuadPidCascadeF64 {
    opaque: [u8; QUAD_PID_CASCADE_F64_SIZE],
}

/// Builds the cascade of `params` with PX4's gains at `rates` (NULL:
/// PX4's, 1 kHz / 250 Hz / 100 Hz). Call its update at `rates.base`.
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_init_f64(
    ctrl: *mut QuadPidCascadeF64,
    size: usize,
    params: *const QuadParamsF64,
    rates: *const QuadCascadeRatesF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(ctrl, size, params, |p| {
            let r = imp::cascade_rates(rates, CascadeRates::px4())?;
            ctl(PidCascade::new(p, &PidCascadeGains::px4(), &r))
        })
    }
}

/// One update of the cascade (as `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_update_f64(
    ctrl: *mut QuadPidCascadeF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, PidCascade<f64>>(ctrl, t, state, reference, command, true) }
}

/// Forgets the cascade's integrators and loop phase.
#[no_mangle]
pub unsafe extern "C" fn quad_pid_cascade_reset_f64(ctrl: *mut QuadPidCascadeF64) -> QuadStatus {
    unsafe { imp::reset::<f64, PidCascade<f64>>(ctrl) }
}

/// The NMPC (double), horizon 10 (the self-test's), projected-gradient
/// method, `NmpcConfig::standard` (50 ms steps), the set point held over
/// the horizon. Warm-started from its last solution.
#[repr(C, align(8))]
pub struct QuadNmpc10F64 {
    opaque: [u8; QUAD_NMPC10_F64_SIZE],
}

/// Builds the N = 10 NMPC of `params` (terminal weight by CARE) with
/// `NmpcConfig::standard`; `max_iterations` caps the gradient iterations
/// per update (0: the standard cap).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_init_f64(
    nmpc: *mut QuadNmpc10F64,
    size: usize,
    params: *const QuadParamsF64,
    max_iterations: u32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(nmpc, size, params, |p| {
            ctl(Nmpc10F64::holding(p, &imp::nmpc_config(p, max_iterations)))
        })
    }
}

/// One update of the NMPC (as `quad_lqr_update_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_update_f64(
    nmpc: *mut QuadNmpc10F64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Nmpc10F64>(nmpc, t, state, reference, command, true) }
}

/// Forgets the NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_reset_f64(nmpc: *mut QuadNmpc10F64) -> QuadStatus {
    unsafe { imp::reset::<f64, Nmpc10F64>(nmpc) }
}

/// The solver statistics of the NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc10_diagnostics_f64(
    nmpc: *const QuadNmpc10F64,
    diagnostics: *mut QuadDiagnosticsF64,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f64, Nmpc10F64>(nmpc, diagnostics) }
}

/// The NMPC (double) with horizon 20; otherwise as `QuadNmpc10F64`.
#[repr(C, align(8))]
pub struct QuadNmpc20F64 {
    opaque: [u8; QUAD_NMPC20_F64_SIZE],
}

/// Builds the N = 20 NMPC (as `quad_nmpc10_init_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_init_f64(
    nmpc: *mut QuadNmpc20F64,
    size: usize,
    params: *const QuadParamsF64,
    max_iterations: u32,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(nmpc, size, params, |p| {
            ctl(Nmpc20F64::holding(p, &imp::nmpc_config(p, max_iterations)))
        })
    }
}

/// One update of the N = 20 NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_update_f64(
    nmpc: *mut QuadNmpc20F64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Nmpc20F64>(nmpc, t, state, reference, command, true) }
}

/// Forgets the N = 20 NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_reset_f64(nmpc: *mut QuadNmpc20F64) -> QuadStatus {
    unsafe { imp::reset::<f64, Nmpc20F64>(nmpc) }
}

/// The solver statistics of the N = 20 NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_nmpc20_diagnostics_f64(
    nmpc: *const QuadNmpc20F64,
    diagnostics: *mut QuadDiagnosticsF64,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f64, Nmpc20F64>(nmpc, diagnostics) }
}

/// The NMPC (double) solved by Gauss-Newton SQP in real-time-iteration
/// form (`RtiNmpc`), horizon 10, `NmpcConfig::standard`.
#[repr(C, align(8))]
pub struct QuadRti10F64 {
    opaque: [u8; QUAD_RTI10_F64_SIZE],
}

/// Builds the N = 10 RTI NMPC of `params`: `sqp_iterations` SQP
/// iterations per update (0: 1, the real-time iteration) and at most
/// `qp_iterations` projected-Newton iterations per QP (0: 8).
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_init_f64(
    rti: *mut QuadRti10F64,
    size: usize,
    params: *const QuadParamsF64,
    sqp_iterations: u32,
    qp_iterations: u32,
) -> QuadStatus {
    unsafe { imp::rti_init::<f64, 10>(rti, size, params, sqp_iterations, qp_iterations) }
}

/// One update of the N = 10 RTI NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_update_f64(
    rti: *mut QuadRti10F64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Rti10F64>(rti, t, state, reference, command, true) }
}

/// Forgets the N = 10 RTI NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_reset_f64(rti: *mut QuadRti10F64) -> QuadStatus {
    unsafe { imp::reset::<f64, Rti10F64>(rti) }
}

/// The solver statistics of the N = 10 RTI NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_rti10_diagnostics_f64(
    rti: *const QuadRti10F64,
    diagnostics: *mut QuadDiagnosticsF64,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f64, Rti10F64>(rti, diagnostics) }
}

/// The RTI NMPC (double) with horizon 20; otherwise as `QuadRti10F64`.
#[repr(C, align(8))]
pub struct QuadRti20F64 {
    opaque: [u8; QUAD_RTI20_F64_SIZE],
}

/// Builds the N = 20 RTI NMPC (as `quad_rti10_init_f64`).
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_init_f64(
    rti: *mut QuadRti20F64,
    size: usize,
    params: *const QuadParamsF64,
    sqp_iterations: u32,
    qp_iterations: u32,
) -> QuadStatus {
    unsafe { imp::rti_init::<f64, 20>(rti, size, params, sqp_iterations, qp_iterations) }
}

/// One update of the N = 20 RTI NMPC.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_update_f64(
    rti: *mut QuadRti20F64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, Rti20F64>(rti, t, state, reference, command, true) }
}

/// Forgets the N = 20 RTI NMPC's warm start.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_reset_f64(rti: *mut QuadRti20F64) -> QuadStatus {
    unsafe { imp::reset::<f64, Rti20F64>(rti) }
}

/// The solver statistics of the N = 20 RTI NMPC's last update.
#[no_mangle]
pub unsafe extern "C" fn quad_rti20_diagnostics_f64(
    rti: *const QuadRti20F64,
    diagnostics: *mut QuadDiagnosticsF64,
) -> QuadStatus {
    unsafe { imp::diagnostics::<f64, Rti20F64>(rti, diagnostics) }
}

/// The supervisor (double): the FL-LQR as primary, the centralized LQR as
/// fallback; switches on a primary error, a non-finite or out-of-limits
/// command or a tilt outside the envelope, and holds the last good command
/// briefly through a non-finite state.
#[repr(C, align(8))]
pub struct QuadSupervisorF64 {
    opaque: [u8; QUAD_SUPERVISOR_F64_SIZE],
}

/// Builds the supervisor of `params`: the FL-LQR with `fl_weights` (NULL:
/// as `quad_fl_lqr_init_f64`), the LQR with `lqr_weights` (NULL: the
/// thesis's), switching by `policy` (NULL: the defaults).
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_init_f64(
    supervisor: *mut QuadSupervisorF64,
    size: usize,
    params: *const QuadParamsF64,
    fl_weights: *const [QuadAxisWeights; 6],
    lqr_weights: *const QuadLqrWeightsF64,
    policy: *const QuadSwitchPolicyF64,
) -> QuadStatus {
    unsafe {
        imp::controller_init::<f64, _>(supervisor, size, params, |p| {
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
pub unsafe extern "C" fn quad_supervisor_update_f64(
    supervisor: *mut QuadSupervisorF64,
    t: f64,
    state: *const QuadStateF64,
    reference: *const QuadReferenceF64,
    command: *mut QuadCommandF64,
) -> QuadStatus {
    unsafe { imp::update::<f64, SupFlLqrF64>(supervisor, t, state, reference, command, false) }
}

/// The supervisor's switching state.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_status_f64(
    supervisor: *const QuadSupervisorF64,
    status: *mut QuadSupervisorStatusF64,
) -> QuadStatus {
    unsafe { imp::supervisor_status::<f64, FlLqr<f64>, Lqr<f64>>(supervisor, status) }
}

/// Hands the state estimator's health (`quad_eskf_health_f64`) to the
/// supervisor for its next updates, until replaced; before the first call
/// no health check is made. When the health breaks a bound of the health
/// limits (`quad_supervisor_set_health_limits_f64`) the supervisor hands
/// over to its fallback (switch reason 6) and stays there until the
/// health is back. A NaN figure is such a fault, not a refusal.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_set_estimator_health_f64(
    supervisor: *mut QuadSupervisorF64,
    health: *const QuadEstimatorHealthF64,
) -> QuadStatus {
    unsafe { imp::supervisor_set_health::<f64, FlLqr<f64>, Lqr<f64>>(supervisor, health) }
}

/// Replaces the supervisor's bounds on the estimator's health (defaults:
/// NIS per dof 4, position deviation 1 m, attitude deviation 0.1 rad, 5
/// rejections). `QUAD_STATUS_CONFIG` for a bound that is not positive.
#[no_mangle]
pub unsafe extern "C" fn quad_supervisor_set_health_limits_f64(
    supervisor: *mut QuadSupervisorF64,
    limits: *const QuadHealthLimitsF64,
) -> QuadStatus {
    unsafe { imp::supervisor_set_limits::<f64, FlLqr<f64>, Lqr<f64>>(supervisor, limits) }
}

/// The error-state (multiplicative) EKF of quad-estimate (double): nominal
/// position, velocity, attitude and IMU biases, a 15-state error
/// covariance, IMU propagation, gated Joseph-form updates from a mocap
/// pose, GPS and a barometer, and a reset path (Sola 2017, sec. 5-7).
#[repr(C, align(8))]
pub struct QuadEskfF64 {
    opaque: [u8; QUAD_ESKF_F64_SIZE],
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
pub unsafe extern "C" fn quad_care_solve_f64(
    n: usize,
    m: usize,
    a: *const f64,
    b: *const f64,
    q: *const f64,
    r: *const f64,
    p: *mut f64,
    k: *mut f64,
    info: *mut QuadCareInfoF64,
) -> QuadStatus {
    unsafe { imp::care_solve(n, m, a, b, q, r, p, k, info) }
}
