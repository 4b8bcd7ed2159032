//! Every entry point refuses bad arguments with a status code (never a
//! crash or a panic), and every object builds and updates through the ABI.
//! The CARE entry point is checked against the closed form of the double
//! integrator.

use quad_ffi::*;
use std::ptr::{null, null_mut};

/// Zeroed (so not initialized: the tag is 0) memory for an opaque object.
fn zeroed<T>() -> Box<T> {
    let layout = std::alloc::Layout::new::<T>();
    // SAFETY: the opaque structs are non-empty byte arrays, for which all
    // zeros is a valid value; the allocation has their layout.
    unsafe {
        let p = std::alloc::alloc_zeroed(layout).cast::<T>();
        assert!(!p.is_null());
        Box::from_raw(p)
    }
}

fn params64() -> Box<QuadParamsF64> {
    let mut p = zeroed::<QuadParamsF64>();
    let s = unsafe { quad_params_preset_f64(&mut *p, size_of::<QuadParamsF64>(), 0) };
    assert_eq!(s, QuadStatus::Ok);
    p
}

fn params32() -> Box<QuadParamsF32> {
    let mut p = zeroed::<QuadParamsF32>();
    let s = unsafe { quad_params_preset_f32(&mut *p, size_of::<QuadParamsF32>(), 0) };
    assert_eq!(s, QuadStatus::Ok);
    p
}

/// The self-test's start: 1 m and 0.3 rad off the hover at (0, 0, 2).
fn start<T: From<f32> + Copy + Default>() -> (QuadState<T>, QuadReference<T>) {
    let x = QuadState::<T> {
        position: [1.0.into(), (-1.0).into(), 3.0.into()],
        euler: [0.3.into(), (-0.3).into(), 0.8.into()],
        ..Default::default()
    };
    let r = QuadReference::<T> {
        position: [0.0.into(), 0.0.into(), 2.0.into()],
        yaw: 0.5.into(),
        ..Default::default()
    };
    (x, r)
}

#[test]
fn bad_pointers_sizes_and_tags_are_refused() {
    let p = params64();
    let mut lqr = zeroed::<QuadLqrF64>();
    let n = size_of::<QuadLqrF64>();
    unsafe {
        assert_eq!(
            quad_lqr_init_f64(null_mut(), n, &*p, null()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, n, null(), null()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, 16, &*p, null()),
            QuadStatus::BufferTooSmall
        );
        // Misaligned: one byte into an aligned buffer.
        let mut raw = vec![0u64; n / 8 + 2];
        let odd = raw.as_mut_ptr().cast::<u8>().add(1).cast::<QuadLqrF64>();
        assert_eq!(
            quad_lqr_init_f64(odd, n, &*p, null()),
            QuadStatus::Misaligned
        );

        let (x, r) = start::<f64>();
        let mut cmd = QuadCommandF64::default();
        // Zeroed memory is not an LQR.
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, &r, &mut cmd),
            QuadStatus::NotInitialized
        );
        assert_eq!(quad_lqr_init_f64(&mut *lqr, n, &*p, null()), QuadStatus::Ok);
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, &r, &mut cmd),
            QuadStatus::Ok
        );
        // An LQR is not a decentralized LQR, nor f32 memory.
        let as_dlqr = (&mut *lqr as *mut QuadLqrF64).cast::<QuadDlqrF64>();
        assert_eq!(
            quad_dlqr_update_f64(as_dlqr, 0.0, &x, &r, &mut cmd),
            QuadStatus::NotInitialized
        );
        let as_f32 = (&mut *lqr as *mut QuadLqrF64).cast::<QuadLqrF32>();
        let (x32, r32) = start::<f32>();
        let mut c32 = QuadCommandF32::default();
        assert_eq!(
            quad_lqr_update_f32(as_f32, 0.0, &x32, &r32, &mut c32),
            QuadStatus::NotInitialized
        );
        // Null inputs and outputs.
        for s in [
            quad_lqr_update_f64(null_mut(), 0.0, &x, &r, &mut cmd),
            quad_lqr_update_f64(&mut *lqr, 0.0, null(), &r, &mut cmd),
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, null(), &mut cmd),
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, &r, null_mut()),
        ] {
            assert_eq!(s, QuadStatus::NullPointer);
        }
        // A failed init leaves the object unusable.
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, n, null(), null()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, &r, &mut cmd),
            QuadStatus::NotInitialized
        );
    }
}

#[test]
fn non_finite_inputs_are_refused_and_nothing_is_written() {
    let p = params64();
    let mut lqr = zeroed::<QuadLqrF64>();
    unsafe {
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, size_of::<QuadLqrF64>(), &*p, null()),
            QuadStatus::Ok
        );
        let (x, r) = start::<f64>();
        let sentinel = QuadCommandF64 {
            limits: 0xdead,
            ..Default::default()
        };
        let mut cmd = sentinel;
        let mut bad = x;
        bad.rates[2] = f64::NAN;
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, 0.0, &bad, &r, &mut cmd),
            QuadStatus::NonFinite
        );
        let mut bad_r = r;
        bad_r.yaw = f64::INFINITY;
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, 0.0, &x, &bad_r, &mut cmd),
            QuadStatus::NonFinite
        );
        assert_eq!(
            quad_lqr_update_f64(&mut *lqr, f64::NAN, &x, &r, &mut cmd),
            QuadStatus::NonFinite
        );
        assert_eq!(cmd, sentinel, "a refused call wrote its output");

        let mut w = QuadLqrWeightsF64 {
            q: [0.0; 144],
            r: [0.0; 16],
        };
        assert_eq!(quad_lqr_weights_preset_f64(0, &mut w), QuadStatus::Ok);
        w.q[0] = f64::NAN;
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, size_of::<QuadLqrF64>(), &*p, &w),
            QuadStatus::NonFinite
        );
        let mut s1 = [0.0; 4];
        let mut s2 = QuadStateF64::default();
        assert_eq!(
            quad_plant_step_f64(&*p, &x, &[f64::NAN; 4], &[0.0; 4], 1e-3, &mut s2, &mut s1),
            QuadStatus::NonFinite
        );
        let mut a = zeroed::<QuadAllocatorF64>();
        assert_eq!(
            quad_allocator_init_f64(&mut *a, size_of::<QuadAllocatorF64>(), &*p),
            QuadStatus::Ok
        );
        let mut out = QuadAllocationF64::default();
        assert_eq!(
            quad_allocate_f64(&*a, &[f64::NAN, 0.0, 0.0, 0.0], &mut out),
            QuadStatus::NonFinite
        );
    }
}

#[test]
fn out_of_range_arguments_are_refused() {
    unsafe {
        let mut p = zeroed::<QuadParamsF64>();
        let n = size_of::<QuadParamsF64>();
        assert_eq!(
            quad_params_preset_f64(&mut *p, n, 99),
            QuadStatus::InvalidArgument
        );
        assert_eq!(
            quad_lqr_weights_preset_f64(
                7,
                &mut QuadLqrWeightsF64 {
                    q: [0.0; 144],
                    r: [0.0; 16]
                }
            ),
            QuadStatus::InvalidArgument
        );
        // The Beniak frame as published cannot hover.
        assert_eq!(quad_params_preset_f64(&mut *p, n, 2), QuadStatus::Ok);
        let mut w = [0.0; 4];
        assert_eq!(
            quad_params_hover_f64(&*p, &mut w),
            QuadStatus::HoverInfeasible
        );
        // A negative mass is not an airframe.
        let rotor = QuadRotorSpecF64 {
            k_thrust: 3e-5,
            k_torque: 1e-6,
            speed_min: 0.0,
            speed_max: 1000.0,
            inertia: 1e-5,
            time_constant: 0.02,
        };
        assert_eq!(
            quad_params_symmetric_f64(&mut *p, n, 1, -1.0, &[0.01, 0.01, 0.02], 0.2, &rotor),
            QuadStatus::Model
        );
        assert_eq!(
            quad_params_symmetric_f64(&mut *p, n, 5, 1.0, &[0.01, 0.01, 0.02], 0.2, &rotor),
            QuadStatus::InvalidArgument
        );
        assert_eq!(
            quad_params_symmetric_f64(&mut *p, n, 1, 1.0, &[0.01, 0.01, 0.02], 0.2, &rotor),
            QuadStatus::Ok
        );
        assert_eq!(quad_params_hover_f64(&*p, &mut w), QuadStatus::Ok);
        // Thrust k w^2 of four rotors carries the weight.
        let thrust: f64 = w.iter().map(|wi| 3e-5 * wi * wi).sum();
        assert!((thrust - 9.81).abs() < 1e-9, "{thrust}");

        let z = [0.0f64; 256];
        let mut out = [0.0f64; 256];
        let mut info = QuadCareInfoF64::default();
        assert_eq!(
            quad_care_solve_f64(
                3,
                1,
                z.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                out.as_mut_ptr(),
                out.as_mut_ptr(),
                &mut info
            ),
            QuadStatus::Unsupported
        );
    }
}

#[test]
fn care_matches_the_double_integrator_closed_form() {
    // A = [[0, 1], [0, 0]], B = [0; 1], Q = I, R = 1:
    // P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3].
    let a = [0.0, 1.0, 0.0, 0.0];
    let b = [0.0, 1.0];
    let q = [1.0, 0.0, 0.0, 1.0];
    let r = [1.0];
    let (mut p, mut k) = ([0.0f64; 4], [0.0f64; 2]);
    let mut info = QuadCareInfoF64::default();
    let s = unsafe {
        quad_care_solve_f64(
            2,
            1,
            a.as_ptr(),
            b.as_ptr(),
            q.as_ptr(),
            r.as_ptr(),
            p.as_mut_ptr(),
            k.as_mut_ptr(),
            &mut info,
        )
    };
    assert_eq!(s, QuadStatus::Ok);
    let s3 = 3f64.sqrt();
    for (got, want) in p.iter().zip([s3, 1.0, 1.0, s3]) {
        assert!((got - want).abs() < 1e-12, "P {p:?}");
    }
    for (got, want) in k.iter().zip([1.0, s3]) {
        assert!((got - want).abs() < 1e-12, "K {k:?}");
    }
    assert!(info.residual < 1e-12);
    // Not stabilizable: B = 0.
    let s = unsafe {
        quad_care_solve_f64(
            2,
            1,
            a.as_ptr(),
            [0.0, 0.0].as_ptr(),
            q.as_ptr(),
            r.as_ptr(),
            p.as_mut_ptr(),
            k.as_mut_ptr(),
            &mut info,
        )
    };
    assert_eq!(s, QuadStatus::Care);
}

/// Builds `$ty` with `$init` and runs one update with `$update` from the
/// self-test's start: every controller of the ABI, in both scalars.
macro_rules! builds_and_updates {
    ($scalar:ty, $params:expr, $ty:ty, $init:expr, $update:expr) => {{
        let p = $params;
        let mut c = zeroed::<$ty>();
        let s = unsafe { $init(&mut *c as *mut $ty, size_of::<$ty>(), &*p) };
        assert_eq!(s, QuadStatus::Ok, "{} init", stringify!($ty));
        let (x, r) = start::<$scalar>();
        let mut cmd = QuadCommand::<$scalar>::default();
        let s = unsafe { $update(&mut *c as *mut $ty, 0.0, &x, &r, &mut cmd) };
        assert_eq!(s, QuadStatus::Ok, "{} update", stringify!($ty));
        // Rotors may sit at their lower limit (zero for Belkheiri's).
        assert!(cmd.rotor_speeds.iter().all(|w| w.is_finite() && *w >= 0.0));
    }};
}

#[test]
fn every_controller_builds_and_updates_in_f64() {
    builds_and_updates!(
        f64,
        params64(),
        QuadDlqrF64,
        |c, n, p| quad_dlqr_init_f64(c, n, p, null()),
        quad_dlqr_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadLqiF64,
        |c, n, p| quad_lqi_init_f64(c, n, p),
        quad_lqi_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadFlLqrF64,
        |c, n, p| quad_fl_lqr_init_f64(c, n, p, null()),
        quad_fl_lqr_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadInverseDynamicsF64,
        |c, n, p| quad_inverse_dynamics_init_f64(c, n, p, null()),
        quad_inverse_dynamics_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadGeometricF64,
        |c, n, p| quad_geometric_init_f64(c, n, p, null()),
        quad_geometric_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadPidCascadeF64,
        |c, n, p| quad_pid_cascade_init_f64(c, n, p, null()),
        quad_pid_cascade_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadNmpc10F64,
        |c, n, p| quad_nmpc10_init_f64(c, n, p, 0),
        quad_nmpc10_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadNmpc20F64,
        |c, n, p| quad_nmpc20_init_f64(c, n, p, 0),
        quad_nmpc20_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadRti10F64,
        |c, n, p| quad_rti10_init_f64(c, n, p, 0, 0),
        quad_rti10_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadRti20F64,
        |c, n, p| quad_rti20_init_f64(c, n, p, 0, 0),
        quad_rti20_update_f64
    );
    builds_and_updates!(
        f64,
        params64(),
        QuadSupervisorF64,
        |c, n, p| quad_supervisor_init_f64(c, n, p, null(), null(), null()),
        quad_supervisor_update_f64
    );
}

#[test]
fn every_controller_builds_and_updates_in_f32() {
    builds_and_updates!(
        f32,
        params32(),
        QuadDlqrF32,
        |c, n, p| quad_dlqr_init_f32(c, n, p, null()),
        quad_dlqr_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadLqiF32,
        |c, n, p| quad_lqi_init_f32(c, n, p),
        quad_lqi_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadFlLqrF32,
        |c, n, p| quad_fl_lqr_init_f32(c, n, p, null()),
        quad_fl_lqr_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadInverseDynamicsF32,
        |c, n, p| quad_inverse_dynamics_init_f32(c, n, p, null()),
        quad_inverse_dynamics_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadGeometricF32,
        |c, n, p| quad_geometric_init_f32(c, n, p, null()),
        quad_geometric_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadPidCascadeF32,
        |c, n, p| quad_pid_cascade_init_f32(c, n, p, null()),
        quad_pid_cascade_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadNmpc10F32,
        |c, n, p| quad_nmpc10_init_f32(c, n, p, 0),
        quad_nmpc10_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadNmpc20F32,
        |c, n, p| quad_nmpc20_init_f32(c, n, p, 0),
        quad_nmpc20_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadRti10F32,
        |c, n, p| quad_rti10_init_f32(c, n, p, 0, 0),
        quad_rti10_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadRti20F32,
        |c, n, p| quad_rti20_init_f32(c, n, p, 0, 0),
        quad_rti20_update_f32
    );
    builds_and_updates!(
        f32,
        params32(),
        QuadSupervisorF32,
        |c, n, p| quad_supervisor_init_f32(c, n, p, null(), null(), null()),
        quad_supervisor_update_f32
    );
}

#[test]
fn the_supervisor_holds_through_a_non_finite_state_then_refuses() {
    let p = params64();
    let mut sup = zeroed::<QuadSupervisorF64>();
    unsafe {
        let n = size_of::<QuadSupervisorF64>();
        assert_eq!(
            quad_supervisor_init_f64(&mut *sup, n, &*p, null(), null(), null()),
            QuadStatus::Ok
        );
        let (x, r) = start::<f64>();
        let mut cmd = QuadCommandF64::default();
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 0.0, &x, &r, &mut cmd),
            QuadStatus::Ok
        );
        let mut bad = x;
        bad.position[0] = f64::NAN;
        let mut held = QuadCommandF64::default();
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 0.005, &bad, &r, &mut held),
            QuadStatus::Ok
        );
        assert_eq!(held.rotor_speeds, cmd.rotor_speeds);
        let mut st = QuadSupervisorStatusF64::default();
        assert_eq!(quad_supervisor_status_f64(&*sup, &mut st), QuadStatus::Ok);
        assert_eq!(st.held, 1);
        // Past max_hold (0.1 s) the hold ends with a code.
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 1.0, &bad, &r, &mut held),
            QuadStatus::NonFinite
        );
    }
}

// ---- the error-state EKF ----------------------------------------------------

/// An EKF at rest 1 m up, level, default configuration.
fn eskf64() -> Box<QuadEskfF64> {
    let mut e = zeroed::<QuadEskfF64>();
    let x = QuadStateF64 {
        position: [0.0, 0.0, 1.0],
        ..Default::default()
    };
    let s = unsafe { quad_eskf_init_f64(&mut *e, size_of::<QuadEskfF64>(), null(), &x) };
    assert_eq!(s, QuadStatus::Ok);
    e
}

/// The EKF's nominal state and deviations, to compare bit for bit.
fn snapshot64(e: &QuadEskfF64) -> (QuadEskfNominalF64, QuadEskfDeviationsF64) {
    let mut n = QuadEskfNominalF64::default();
    let mut d = QuadEskfDeviationsF64::default();
    let mut x = QuadStateF64::default();
    unsafe {
        assert_eq!(quad_eskf_nominal_f64(e, &mut n), QuadStatus::Ok);
        assert_eq!(
            quad_eskf_state_f64(e, null(), &mut x, &mut d),
            QuadStatus::Ok
        );
    }
    (n, d)
}

const LEVEL: [f64; 4] = [1.0, 0.0, 0.0, 0.0];
const HOVER_ACCEL: [f64; 3] = [0.0, 0.0, 9.81];

#[test]
fn the_eskf_refuses_bad_arguments_before_writing_anything() {
    let n = size_of::<QuadEskfF64>();
    let x = QuadStateF64 {
        position: [0.0, 0.0, 1.0],
        ..Default::default()
    };
    let mut cfg = QuadEskfConfigF64::from_defaults();
    unsafe {
        let mut e = zeroed::<QuadEskfF64>();
        // Zeroed memory, or another object, is not an EKF.
        assert_eq!(
            quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, 1e-3),
            QuadStatus::NotInitialized
        );
        let mut lqr = zeroed::<QuadLqrF64>();
        assert_eq!(
            quad_lqr_init_f64(&mut *lqr, size_of::<QuadLqrF64>(), &*params64(), null()),
            QuadStatus::Ok
        );
        let as_eskf = (&mut *lqr as *mut QuadLqrF64).cast::<QuadEskfF64>();
        assert_eq!(
            quad_eskf_propagate_f64(as_eskf, &[0.0; 3], &HOVER_ACCEL, 1e-3),
            QuadStatus::NotInitialized
        );
        assert_eq!(
            quad_eskf_init_f64(null_mut(), n, &cfg, &x),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n, &cfg, null()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n - 8, &cfg, &x),
            QuadStatus::BufferTooSmall
        );
        let mut raw = vec![0u64; n / 8 + 2];
        let odd = raw.as_mut_ptr().cast::<u8>().add(4).cast::<QuadEskfF64>();
        assert_eq!(quad_eskf_init_f64(odd, n, &cfg, &x), QuadStatus::Misaligned);
        cfg.gate[3] = f64::NAN;
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n, &cfg, &x),
            QuadStatus::NonFinite
        );
        cfg = QuadEskfConfigF64::from_defaults();
        cfg.gyro_density = -1.0;
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n, &cfg, &x),
            QuadStatus::InvalidArgument
        );
        cfg = QuadEskfConfigF64::from_defaults();
        cfg.max_rejections = 0;
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n, &cfg, &x),
            QuadStatus::InvalidArgument
        );
        let mut bad_x = x;
        bad_x.euler[1] = f64::INFINITY;
        assert_eq!(
            quad_eskf_init_f64(&mut *e, n, null(), &bad_x),
            QuadStatus::NonFinite
        );
        // A failed init leaves nothing usable.
        assert_eq!(
            quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, 1e-3),
            QuadStatus::NotInitialized
        );

        let mut e = eskf64();
        let before = snapshot64(&e);
        let nan3 = [0.0, f64::NAN, 0.0];
        for (s, want) in [
            (
                quad_eskf_propagate_f64(null_mut(), &[0.0; 3], &HOVER_ACCEL, 1e-3),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, null(), &HOVER_ACCEL, 1e-3),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], null(), 1e-3),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &nan3, &HOVER_ACCEL, 1e-3),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &nan3, 1e-3),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, f64::NAN),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, 0.0),
                QuadStatus::InvalidArgument,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, -1e-3),
                QuadStatus::InvalidArgument,
            ),
            // Beyond max_dt (0.1 s) and beyond the gyro's range (100 rad/s).
            (
                quad_eskf_propagate_f64(&mut *e, &[0.0; 3], &HOVER_ACCEL, 0.5),
                QuadStatus::InvalidArgument,
            ),
            (
                quad_eskf_propagate_f64(&mut *e, &[500.0, 0.0, 0.0], &HOVER_ACCEL, 1e-3),
                QuadStatus::InvalidArgument,
            ),
        ] {
            assert_eq!(s, want);
        }
        let sentinel = QuadFusionF64 {
            outcome: 0xdead,
            ..Default::default()
        };
        let mut f = sentinel;
        let p1 = [0.0, 0.0, 1.0];
        for (s, want) in [
            (
                quad_eskf_fuse_pose_f64(&mut *e, null(), &LEVEL, &mut f),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_fuse_pose_f64(&mut *e, &p1, null(), &mut f),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_fuse_pose_f64(&mut *e, &p1, &LEVEL, null_mut()),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_fuse_pose_f64(&mut *e, &nan3, &LEVEL, &mut f),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_fuse_pose_f64(&mut *e, &p1, &[1.0, f64::NAN, 0.0, 0.0], &mut f),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_fuse_pose_f64(&mut *e, &p1, &[0.0; 4], &mut f),
                QuadStatus::Model,
            ),
            (
                quad_eskf_fuse_gps_position_f64(&mut *e, &nan3, &mut f),
                QuadStatus::NonFinite,
            ),
            (
                quad_eskf_fuse_gps_velocity_f64(&mut *e, null(), &mut f),
                QuadStatus::NullPointer,
            ),
            (
                quad_eskf_fuse_baro_f64(&mut *e, f64::INFINITY, &mut f),
                QuadStatus::NonFinite,
            ),
        ] {
            assert_eq!(s, want);
        }
        assert_eq!(f, sentinel, "a refused fusion wrote its verdict");
        let mut st = QuadStateF64 {
            rates: [7.0; 3],
            ..Default::default()
        };
        let st0 = st;
        assert_eq!(
            quad_eskf_state_f64(&*e, &nan3, &mut st, null_mut()),
            QuadStatus::NonFinite
        );
        assert_eq!(
            quad_eskf_state_f64(&*e, null(), null_mut(), null_mut()),
            QuadStatus::NullPointer
        );
        assert_eq!(st, st0);
        let mut h = QuadEstimatorHealthF64::default();
        assert_eq!(
            quad_eskf_health_f64(null(), &mut h),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_eskf_health_f64(&*e, null_mut()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_eskf_config_default_f64(null_mut()),
            QuadStatus::NullPointer
        );
        // Nothing above changed the filter.
        assert_eq!(snapshot64(&e), before);
        // f32 refuses the same way.
        let mut e32 = zeroed::<QuadEskfF32>();
        let x32 = QuadStateF32::default();
        assert_eq!(
            quad_eskf_init_f32(&mut *e32, size_of::<QuadEskfF32>(), null(), &x32),
            QuadStatus::Ok
        );
        assert_eq!(
            quad_eskf_propagate_f32(&mut *e32, &[0.0; 3], &[0.0, 0.0, 9.81], -1.0),
            QuadStatus::InvalidArgument
        );
        assert_eq!(
            quad_eskf_fuse_baro_f32(&mut *e32, f32::NAN, &mut QuadFusionF32::default()),
            QuadStatus::NonFinite
        );
    }
}

/// The defaults the ABI fills are quad-estimate's.
trait FromDefaults {
    fn from_defaults() -> Self;
}

impl FromDefaults for QuadEskfConfigF64 {
    fn from_defaults() -> Self {
        let mut c = std::mem::MaybeUninit::<QuadEskfConfigF64>::zeroed();
        assert_eq!(
            unsafe { quad_eskf_config_default_f64(c.as_mut_ptr()) },
            QuadStatus::Ok
        );
        // SAFETY: written by quad_eskf_config_default_f64.
        unsafe { c.assume_init() }
    }
}

#[test]
fn the_default_config_is_quad_estimates() {
    let c = QuadEskfConfigF64::from_defaults();
    let d = quad_estimate::Config::<f64>::default();
    let u = quad_estimate::Uncertainty::<f64>::default();
    assert_eq!(c.gyro_density, d.imu.gyro_density);
    assert_eq!(c.accel_bias_walk, d.imu.accel_bias_walk);
    assert_eq!(c.mocap_attitude, d.noise.mocap_attitude);
    assert_eq!(c.baro, d.noise.baro);
    assert_eq!(c.gate, d.gate.threshold);
    assert_eq!(c.max_rejections, d.health.max_rejections);
    assert_eq!(c.max_dt, d.max_dt);
    assert_eq!(c.initial_attitude, u.attitude);
    assert_eq!(c.initial_accel_bias, u.accel_bias);
}

/// Converges the EKF on 0.5 s of level hover with poses at 100 Hz.
unsafe fn settle(e: &mut QuadEskfF64) {
    let mut f = QuadFusionF64::default();
    for k in 1..=500 {
        unsafe {
            assert_eq!(
                quad_eskf_propagate_f64(e, &[0.0; 3], &HOVER_ACCEL, 1e-3),
                QuadStatus::Ok
            );
            if k % 10 == 0 {
                assert_eq!(
                    quad_eskf_fuse_pose_f64(e, &[0.0, 0.0, 1.0], &LEVEL, &mut f),
                    QuadStatus::Ok
                );
                assert_eq!(f.outcome, QuadFusionOutcome::Accepted as u32);
            }
        }
    }
}

#[test]
fn a_rejected_measurement_leaves_the_eskf_unchanged_and_rejections_reset_it() {
    let mut cfg = QuadEskfConfigF64::from_defaults();
    cfg.max_rejections = 3;
    let x = QuadStateF64 {
        position: [0.0, 0.0, 1.0],
        ..Default::default()
    };
    let mut e = zeroed::<QuadEskfF64>();
    unsafe {
        assert_eq!(
            quad_eskf_init_f64(&mut *e, size_of::<QuadEskfF64>(), &cfg, &x),
            QuadStatus::Ok
        );
        settle(&mut e);
        let before = snapshot64(&e);
        let mut f = QuadFusionF64::default();
        let outlier = [1.0, 0.0, 1.0];
        for k in 1..=3 {
            assert_eq!(
                quad_eskf_fuse_pose_f64(&mut *e, &outlier, &LEVEL, &mut f),
                QuadStatus::Ok
            );
            assert_eq!(f.outcome, QuadFusionOutcome::Rejected as u32, "{k}");
            assert!(f.nis > f.threshold && f.threshold == cfg.gate[5], "{f:?}");
            // Bit for bit as before: a rejection changes only the count.
            assert_eq!(snapshot64(&e), before);
            let mut h = QuadEstimatorHealthF64::default();
            assert_eq!(quad_eskf_health_f64(&*e, &mut h), QuadStatus::Ok);
            assert_eq!(h.consecutive_rejections, k);
        }
        // The fourth in a row resets position and attitude from it.
        assert_eq!(
            quad_eskf_fuse_pose_f64(&mut *e, &outlier, &LEVEL, &mut f),
            QuadStatus::Ok
        );
        assert_eq!(f.outcome, QuadFusionOutcome::Reset as u32);
        assert_eq!(f.reset_reason, QuadResetReason::Rejections as u32);
        assert_eq!(f.reset_source, QuadSource::Mocap as u32);
        assert_eq!(f.reset_count, 3);
        let (n, d) = snapshot64(&e);
        assert_eq!(n.position, outlier);
        assert_eq!(d.position, [cfg.mocap_position; 3]);
    }
}

#[test]
fn bad_estimator_health_switches_the_supervisor_with_reason_6() {
    let p = params64();
    let mut sup = zeroed::<QuadSupervisorF64>();
    let mut e = eskf64();
    unsafe {
        let n = size_of::<QuadSupervisorF64>();
        assert_eq!(
            quad_supervisor_init_f64(&mut *sup, n, &*p, null(), null(), null()),
            QuadStatus::Ok
        );
        settle(&mut e);
        let mut h = QuadEstimatorHealthF64::default();
        assert_eq!(quad_eskf_health_f64(&*e, &mut h), QuadStatus::Ok);
        // A settled filter is healthy: the primary flies on.
        assert!(h.nis_per_dof < 4.0 && h.position_sigma < 0.01, "{h:?}");
        assert_eq!(h.consecutive_rejections, 0);
        let r = QuadReferenceF64 {
            position: [0.0, 0.0, 1.0],
            ..Default::default()
        };
        let mut x = QuadStateF64::default();
        assert_eq!(
            quad_eskf_state_f64(&*e, null(), &mut x, null_mut()),
            QuadStatus::Ok
        );
        let mut cmd = QuadCommandF64::default();
        let mut st = QuadSupervisorStatusF64::default();
        assert_eq!(
            quad_supervisor_set_estimator_health_f64(&mut *sup, &h),
            QuadStatus::Ok
        );
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 0.0, &x, &r, &mut cmd),
            QuadStatus::Ok
        );
        assert_eq!(quad_supervisor_status_f64(&*sup, &mut st), QuadStatus::Ok);
        assert_eq!((st.active, st.last_reason, st.estimator_faults), (0, 0, 0));
        // Six outliers in a row: the filter's health breaks the supervisor's
        // bounds (NIS per dof and 6 > 5 rejections).
        let mut f = QuadFusionF64::default();
        for _ in 0..6 {
            assert_eq!(
                quad_eskf_fuse_pose_f64(&mut *e, &[1.0, 0.0, 1.0], &LEVEL, &mut f),
                QuadStatus::Ok
            );
            assert_eq!(f.outcome, QuadFusionOutcome::Rejected as u32);
        }
        assert_eq!(quad_eskf_health_f64(&*e, &mut h), QuadStatus::Ok);
        assert_eq!(h.consecutive_rejections, 6);
        assert_eq!(
            quad_supervisor_set_estimator_health_f64(&mut *sup, &h),
            QuadStatus::Ok
        );
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 0.01, &x, &r, &mut cmd),
            QuadStatus::Ok
        );
        assert_eq!(quad_supervisor_status_f64(&*sup, &mut st), QuadStatus::Ok);
        assert_eq!(
            (st.active, st.last_reason, st.estimator_faults, st.switches),
            (1, 6, 1, 1)
        );
        assert_eq!(st.last_time, 0.01);
        // Limits: refused when not positive or not finite; looser limits
        // that admit this health let the primary back after the dwell.
        let mut l = QuadHealthLimitsF64 {
            max_nis_per_dof: -1.0,
            max_position_sigma: 1.0,
            max_attitude_sigma: 0.1,
            max_rejections: 5,
        };
        assert_eq!(
            quad_supervisor_set_health_limits_f64(&mut *sup, &l),
            QuadStatus::Config
        );
        l.max_nis_per_dof = f64::NAN;
        assert_eq!(
            quad_supervisor_set_health_limits_f64(&mut *sup, &l),
            QuadStatus::NonFinite
        );
        assert_eq!(
            quad_supervisor_set_health_limits_f64(&mut *sup, null()),
            QuadStatus::NullPointer
        );
        assert_eq!(
            quad_supervisor_set_estimator_health_f64(&mut *sup, null()),
            QuadStatus::NullPointer
        );
        l.max_nis_per_dof = 1e300;
        l.max_rejections = 100;
        assert_eq!(
            quad_supervisor_set_health_limits_f64(&mut *sup, &l),
            QuadStatus::Ok
        );
        assert_eq!(
            quad_supervisor_update_f64(&mut *sup, 1.5, &x, &r, &mut cmd),
            QuadStatus::Ok
        );
        assert_eq!(quad_supervisor_status_f64(&*sup, &mut st), QuadStatus::Ok);
        assert_eq!((st.active, st.last_reason, st.estimator_faults), (0, 5, 1));
        // f32: a NaN figure is a fault too, not a refusal.
        let p32 = params32();
        let mut s32 = zeroed::<QuadSupervisorF32>();
        assert_eq!(
            quad_supervisor_init_f32(
                &mut *s32,
                size_of::<QuadSupervisorF32>(),
                &*p32,
                null(),
                null(),
                null()
            ),
            QuadStatus::Ok
        );
        let bad = QuadEstimatorHealthF32 {
            nis_per_dof: f32::NAN,
            ..Default::default()
        };
        assert_eq!(
            quad_supervisor_set_estimator_health_f32(&mut *s32, &bad),
            QuadStatus::Ok
        );
        let (x32, r32) = start::<f32>();
        let mut c32 = QuadCommandF32::default();
        assert_eq!(
            quad_supervisor_update_f32(&mut *s32, 0.0, &x32, &r32, &mut c32),
            QuadStatus::Ok
        );
        let mut st32 = QuadSupervisorStatusF32::default();
        assert_eq!(quad_supervisor_status_f32(&*s32, &mut st32), QuadStatus::Ok);
        assert_eq!((st32.active, st32.last_reason), (1, 6));
    }
}

/// A deterministic stream of IMU samples at 1 kHz and mocap poses at
/// 100 Hz (every 500th step also a GPS fix, a GPS velocity and a
/// barometer reading) of a vehicle hovering 1 m up, with constant IMU
/// biases and xorshift noise, in `f64`; `(gyro, accel, pose)` per step.
/// The pose of step 1500 is an outlier 1 m off.
#[allow(clippy::type_complexity)]
fn stream(steps: usize) -> Vec<([f64; 3], [f64; 3], Option<([f64; 3], [f64; 4])>)> {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut noise = move |scale: f64| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        scale * ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    };
    (1..=steps)
        .map(|k| {
            let gyro = [0.01 + noise(2e-3), -0.005 + noise(2e-3), 0.02 + noise(2e-3)];
            let accel = [
                0.05 + noise(2e-2),
                -0.03 + noise(2e-2),
                9.81 + 0.02 + noise(2e-2),
            ];
            let pose = (k % 10 == 0).then(|| {
                let q = nalgebra::UnitQuaternion::from_euler_angles(
                    noise(2e-3),
                    noise(2e-3),
                    noise(2e-3),
                );
                let q = q.quaternion();
                let off = if k == 1500 { 1.0 } else { 0.0 };
                (
                    [off + noise(2e-3), noise(2e-3), 1.0 + noise(2e-3)],
                    [q.w, q.i, q.j, q.k],
                )
            });
            (gyro, accel, pose)
        })
        .collect()
}

/// The ABI's EKF and quad-estimate's `Eskf`, fed the same stream, give
/// the same estimates, deviations, verdicts and controller states bit for
/// bit, in both scalars.
macro_rules! eskf_matches_rust {
    ($name:ident, $t:ty, $opaque:ty, $init:ident, $prop:ident, $pose:ident, $gps:ident,
     $gpsv:ident, $baro:ident, $state:ident, $nominal:ident, $health:ident) => {
        #[test]
        fn $name() {
            use nalgebra::{Quaternion, UnitQuaternion, Vector3};
            use quad_estimate::{Config, Eskf, Fusion, ImuSample, Measurement, Nominal};
            use quad_model::{RigidState, State};
            let c = |x: f64| x as $t;
            let c3 = |a: [f64; 3]| a.map(c);
            let start = QuadState::<$t> {
                position: [c(0.05), c(-0.02), c(0.9)],
                euler: [c(0.02), c(-0.01), c(0.1)],
                ..Default::default()
            };
            let mut e = zeroed::<$opaque>();
            assert_eq!(
                unsafe { $init(&mut *e, size_of::<$opaque>(), null(), &start) },
                QuadStatus::Ok
            );
            let s0 = State {
                position: Vector3::from(start.position),
                euler: Vector3::from(start.euler),
                ..Default::default()
            };
            let r0 = RigidState::from_euler(&s0).unwrap();
            let mut rust = Eskf::<$t>::new(
                Config::default(),
                Nominal {
                    position: r0.position,
                    attitude: r0.attitude,
                    ..Nominal::default()
                },
                Default::default(),
            )
            .unwrap();
            let (mut accepted, mut others) = (0, 0);
            let same = |a: &[$t], b: &[$t], what: &str, k: usize| {
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    assert_eq!(
                        x.to_bits(),
                        y.to_bits(),
                        "{what}[{i}] at step {k}: {x} vs {y}"
                    );
                }
            };
            for (k, (g, a, pose)) in stream(3000).into_iter().enumerate() {
                let (g, a) = (c3(g), c3(a));
                assert_eq!(unsafe { $prop(&mut *e, &g, &a, c(1e-3)) }, QuadStatus::Ok);
                let imu = ImuSample::new(Vector3::from(g), Vector3::from(a));
                rust.propagate(&imu, c(1e-3)).unwrap();
                let mut ms: Vec<(Measurement<$t>, QuadFusion<$t>)> = Vec::new();
                if let Some((p, q)) = pose {
                    let (p, q) = (c3(p), q.map(c));
                    let mut f = QuadFusion::<$t>::default();
                    assert_eq!(unsafe { $pose(&mut *e, &p, &q, &mut f) }, QuadStatus::Ok);
                    let m = Measurement::Pose {
                        position: Vector3::from(p),
                        attitude: UnitQuaternion::new_unchecked(Quaternion::new(
                            q[0], q[1], q[2], q[3],
                        )),
                    };
                    ms.push((m, f));
                }
                if k % 500 == 499 {
                    let p = [c(0.3), c(-0.2), c(1.5)];
                    let mut f = QuadFusion::<$t>::default();
                    assert_eq!(unsafe { $gps(&mut *e, &p, &mut f) }, QuadStatus::Ok);
                    ms.push((Measurement::GpsPosition(Vector3::from(p)), f));
                    let v = [c(0.01), c(0.02), c(-0.03)];
                    assert_eq!(unsafe { $gpsv(&mut *e, &v, &mut f) }, QuadStatus::Ok);
                    ms.push((Measurement::GpsVelocity(Vector3::from(v)), f));
                    assert_eq!(unsafe { $baro(&mut *e, c(1.1), &mut f) }, QuadStatus::Ok);
                    ms.push((Measurement::Baro(c(1.1)), f));
                }
                for (m, f) in ms {
                    let z = c(0.0);
                    let (outcome, nis, threshold) = match rust.fuse(&m).unwrap() {
                        Fusion::Accepted { nis } => (0, nis, z),
                        Fusion::Rejected { nis, threshold } => (1, nis, threshold),
                        Fusion::Reset { .. } => (2, z, z),
                    };
                    assert_eq!(f.outcome, outcome, "step {k}");
                    same(&[f.nis, f.threshold], &[nis, threshold], "fusion", k);
                    if outcome == 0 {
                        accepted += 1;
                    } else {
                        others += 1;
                    }
                }
                let mut n = QuadEskfNominal::<$t>::default();
                assert_eq!(unsafe { $nominal(&*e, &mut n) }, QuadStatus::Ok);
                let rn = rust.nominal();
                let rq = rn.attitude.quaternion();
                same(&n.position, rn.position.as_slice(), "position", k);
                same(&n.velocity, rn.velocity.as_slice(), "velocity", k);
                same(&n.attitude, &[rq.w, rq.i, rq.j, rq.k], "attitude", k);
                same(&n.gyro_bias, rn.gyro_bias.as_slice(), "gyro bias", k);
                same(&n.accel_bias, rn.accel_bias.as_slice(), "accel bias", k);
                let mut x = QuadState::<$t>::default();
                let mut d = QuadEskfDeviations::<$t>::default();
                assert_eq!(
                    unsafe { $state(&*e, null(), &mut x, &mut d) },
                    QuadStatus::Ok
                );
                let rx = rn.rigid(&imu.gyro).to_euler().unwrap();
                same(&x.euler, rx.euler.as_slice(), "euler", k);
                same(&x.rates, rx.rates.as_slice(), "rates", k);
                let p = rust.covariance();
                let sd: Vec<$t> = (0..15).map(|i| p[(i, i)].max(0.0).sqrt()).collect();
                let dv: Vec<$t> = [
                    d.position,
                    d.velocity,
                    d.attitude,
                    d.gyro_bias,
                    d.accel_bias,
                ]
                .concat();
                same(&dv, &sd, "deviation", k);
            }
            let mut h = QuadEstimatorHealth::<$t>::default();
            assert_eq!(unsafe { $health(&*e, &mut h) }, QuadStatus::Ok);
            // The stream exercised both verdicts: poses and fixes fused,
            // the outlier rejected.
            assert!(
                accepted >= 300 && others >= 1,
                "{accepted} accepted, {others} others"
            );
            assert!(h.position_sigma > 0.0 && h.position_sigma < 0.01, "{h:?}");
        }
    };
}

eskf_matches_rust!(
    the_abi_eskf_matches_rust_bit_for_bit_in_f64,
    f64,
    QuadEskfF64,
    quad_eskf_init_f64,
    quad_eskf_propagate_f64,
    quad_eskf_fuse_pose_f64,
    quad_eskf_fuse_gps_position_f64,
    quad_eskf_fuse_gps_velocity_f64,
    quad_eskf_fuse_baro_f64,
    quad_eskf_state_f64,
    quad_eskf_nominal_f64,
    quad_eskf_health_f64
);

eskf_matches_rust!(
    the_abi_eskf_matches_rust_bit_for_bit_in_f32,
    f32,
    QuadEskfF32,
    quad_eskf_init_f32,
    quad_eskf_propagate_f32,
    quad_eskf_fuse_pose_f32,
    quad_eskf_fuse_gps_position_f32,
    quad_eskf_fuse_gps_velocity_f32,
    quad_eskf_fuse_baro_f32,
    quad_eskf_state_f32,
    quad_eskf_nominal_f32,
    quad_eskf_health_f32
);
