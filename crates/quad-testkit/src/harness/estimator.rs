//! The `estimator` target: the error-state filter behind its delay
//! history (f64), the same filter in f32 without it, and the
//! complementary filter, on an arbitrary stream of IMU samples and
//! measurements (any numbers, any stamps, any order).
//!
//! The contract checked after every input, accepted or refused: the
//! filters' states are finite, the quaternions unit, the covariance
//! exactly symmetric and positive semi-definite (eigenvalues of `P /
//! max |P_ij|`, smallest at least `-1e-9` of the
//! largest in f64, `-1e-5` in f32); a refused input
//! (`Err`) leaves the filter exactly as it was; an `Ok` only for finite
//! inputs. quad-estimate's tests/integration/properties.rs replays the check on
//! proptest-generated streams.

use super::decode::Bytes;
use nalgebra::{Quaternion, SMatrix, UnitQuaternion, Vector3};
use quad_estimate::{
    Config, Covariance, Delayed, Eskf, ImuSample, Mahony, MahonyGains, Measurement, Nominal,
    Uncertainty,
};
use quad_model::Real;

/// Inputs per stream, at most.
pub const MAX_OPS: usize = 64;

/// One input of a stream.
#[derive(Clone, Copy, Debug)]
pub enum Op {
    /// An IMU sample `dt_us` after the present.
    Imu {
        /// Body rates \[rad/s\].
        gyro: Vector3<f64>,
        /// Specific force \[m/s^2\].
        accel: Vector3<f64>,
        /// Interval \[us\] (0 is a stamp that does not advance).
        dt_us: u64,
    },
    /// A measurement stamped `age_us` before the present.
    Measure {
        /// 0 pose, 1 GPS position, 2 GPS velocity, 3 barometer.
        kind: u8,
        /// Position or velocity (the barometer reads `v.z`).
        v: Vector3<f64>,
        /// Quaternion components `[w, x, y, z]` of a pose.
        q: [f64; 4],
        /// Age \[us\].
        age_us: u64,
    },
}

impl Op {
    /// The measurement of a [`Op::Measure`] (the quaternion renormalized
    /// only if finite and non-zero: the filter must refuse the rest).
    pub fn measurement(kind: u8, v: Vector3<f64>, q: [f64; 4]) -> Measurement<f64> {
        match kind % 4 {
            0 => Measurement::Pose {
                position: v,
                attitude: UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
            },
            1 => Measurement::GpsPosition(v),
            2 => Measurement::GpsVelocity(v),
            _ => Measurement::Baro(v.z),
        }
    }
}

/// Decodes a stream; the empty input is no input.
pub fn decode(data: &[u8]) -> Vec<Op> {
    let mut b = Bytes::new(data);
    let mut ops = Vec::new();
    while !b.is_empty() && ops.len() < MAX_OPS {
        let v3 = |b: &mut Bytes, n: [f64; 3], s: f64| {
            Vector3::new(b.near(n[0], s), b.near(n[1], s), b.near(n[2], s))
        };
        let op = if b.flag() {
            Op::Imu {
                gyro: v3(&mut b, [0.0; 3], 1.0),
                accel: v3(&mut b, [0.0, 0.0, 9.81], 5.0),
                dt_us: [1000, 0, 1, 250_000][b.choose(4)].max(u64::from(b.count(0, 255)) * 40),
            }
        } else {
            Op::Measure {
                kind: b.byte(),
                v: v3(&mut b, [0.0, 0.0, 1.0], 2.0),
                q: [
                    b.near(1.0, 1.0),
                    b.near(0.0, 1.0),
                    b.near(0.0, 1.0),
                    b.near(0.0, 1.0),
                ],
                age_us: [0, 1000, 15_000, 10_000_000][b.choose(4)] + u64::from(b.byte()) * 100,
            }
        };
        ops.push(op);
    }
    ops
}

/// The fuzz target: [`check_stream`] of [`decode`].
pub fn fuzz_estimator(data: &[u8]) {
    check_stream(&decode(data));
}

fn to32(v: &Vector3<f64>) -> Vector3<f32> {
    v.map(|x| x as f32)
}

/// Runs the stream through the three filters, checking the contract
/// after every input.
pub fn check_stream(ops: &[Op]) {
    let x0 = Nominal::at_rest(Vector3::new(0.0, 0.0, 1.0), UnitQuaternion::identity());
    let eskf = Eskf::new(Config::default(), x0, Uncertainty::default()).expect("default filter");
    let mut delayed = Delayed::<f64, 16>::new(eskf, 0).expect("N > 0");
    let x32 = Nominal::at_rest(Vector3::new(0.0, 0.0, 1.0), UnitQuaternion::identity());
    let mut f32_filter =
        Eskf::<f32>::new(Config::default(), x32, Uncertainty::default()).expect("default filter");
    let mut mahony =
        Mahony::new(MahonyGains::default(), UnitQuaternion::identity(), 9.81).expect("default");
    for (i, op) in ops.iter().enumerate() {
        let before = (delayed.clone(), f32_filter.snapshot(), mahony);
        let (r64, r32, rm) = match *op {
            Op::Imu { gyro, accel, dt_us } => {
                let imu = ImuSample::new(gyro, accel);
                let dt = dt_us as f64 * 1e-6;
                let r = delayed.propagate(&imu, delayed.now().saturating_add(dt_us));
                let r32 =
                    f32_filter.propagate(&ImuSample::new(to32(&gyro), to32(&accel)), dt as f32);
                let rm = mahony.update(&imu, dt);
                let finite = gyro.iter().chain(accel.iter()).all(|x| x.is_finite());
                assert!(
                    finite || (r.is_err() && rm.is_err()),
                    "op {i}: non-finite sample accepted"
                );
                (r.map(|_| ()), r32.map(|_| ()), rm)
            }
            Op::Measure { kind, v, q, age_us } => {
                let m = Op::measurement(kind, v, q);
                let stamp = delayed.now().saturating_sub(age_us);
                let r = delayed.fuse(&m, stamp);
                let m32 = match m {
                    Measurement::Pose { position, attitude } => Measurement::Pose {
                        position: to32(&position),
                        attitude: UnitQuaternion::new_unchecked(Quaternion::from(
                            attitude.coords.map(|x| x as f32),
                        )),
                    },
                    Measurement::GpsPosition(p) => Measurement::GpsPosition(to32(&p)),
                    Measurement::GpsVelocity(p) => Measurement::GpsVelocity(to32(&p)),
                    Measurement::Baro(z) => Measurement::Baro(z as f32),
                };
                let r32 = f32_filter.fuse(&m32);
                let finite = match kind % 4 {
                    0 => v.iter().chain(q.iter()).all(|x| x.is_finite()),
                    1 | 2 => v.iter().all(|x| x.is_finite()),
                    _ => v.z.is_finite(),
                };
                assert!(
                    finite || r.is_err(),
                    "op {i}: non-finite measurement fused: {r:?}"
                );
                (r.map(|_| ()), r32.map(|_| ()), Ok(()))
            }
        };
        if r64.is_err() {
            assert!(
                delayed.filter().snapshot() == before.0.filter().snapshot(),
                "op {i}: {r64:?} changed the filter"
            );
        }
        if r32.is_err() {
            assert!(
                f32_filter.snapshot() == before.1,
                "op {i}: {r32:?} changed the f32 filter"
            );
        }
        if rm.is_err() {
            assert!(
                mahony == before.2,
                "op {i}: {rm:?} changed the complementary filter"
            );
        }
        check_filter(delayed.filter(), 1e-9, i);
        check_filter(&f32_filter, 1e-5, i);
        let q = mahony.attitude().coords;
        assert!(
            q.iter().all(|x| x.is_finite()) && (q.norm() - 1.0).abs() < 1e-9,
            "op {i}: Mahony {q:?}"
        );
        assert!(
            mahony.bias().iter().all(|x| x.is_finite()),
            "op {i}: Mahony bias"
        );
    }
}

/// Finite state, unit quaternion, symmetric PSD covariance.
pub fn check_filter<T: Real>(f: &Eskf<T>, psd_tol: f64, i: usize) {
    let to = quad_model::scalar::to_f64::<T>;
    let x = f.nominal();
    assert!(x.is_finite(), "op {i}: non-finite state {x:?}");
    let qn = to(x.attitude.coords.norm());
    assert!(
        (qn - 1.0).abs() < 1e3 * to(T::default_epsilon()),
        "op {i}: |q| = {qn}"
    );
    let p: Covariance<T> = *f.covariance();
    assert!(p == p.transpose(), "op {i}: covariance not symmetric");
    let p: SMatrix<f64, 15, 15> = p.map(to);
    assert!(
        p.iter().all(|x| x.is_finite()),
        "op {i}: non-finite covariance"
    );
    // Scaled so that the eigen solver's squares cannot overflow.
    let m = p.amax();
    let p = if m > 0.0 { p / m } else { p };
    let e = p.symmetric_eigen().eigenvalues;
    let scale = e.amax();
    assert!(
        e.min() >= -psd_tol * scale,
        "op {i}: covariance not PSD: eigenvalues {:?}",
        e.as_slice()
    );
}
