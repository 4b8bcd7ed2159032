//! The error-state EKF through the ABI: refusals that write nothing, the
//! default configuration, rejected measurements, the supervisor's
//! estimator-health switch, and agreement with quad-estimate's `Eskf`.

use super::*;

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
