//! Every entry point refuses bad arguments with a status code (never a
//! crash or a panic), and every object builds and updates through the ABI.
//! The CARE entry point is checked against the closed form of the double
//! integrator.

use quad_ffi::*;
use std::ptr::{null, null_mut};

mod eskf;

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
