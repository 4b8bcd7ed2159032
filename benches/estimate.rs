//! Latency of the error-state filter: one IMU propagation and one mocap
//! pose update (gated Joseph form, 6-dimensional), in f64 and f32; and one
//! step of the complementary filter.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{UnitQuaternion, Vector3};
use quad::estimate::{
    Config, Eskf, ImuSample, Mahony, MahonyGains, Measurement, Nominal, Uncertainty,
};
use quad::model::Real;
use std::hint::black_box;

fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

fn filter<T: Real>() -> Eskf<T> {
    let x = Nominal::at_rest(
        Vector3::new(c(0.1), c(-0.2), c(1.0)),
        UnitQuaternion::from_euler_angles(c(0.05), c(-0.03), c(0.4)),
    );
    Eskf::new(Config::default(), x, Uncertainty::default()).expect("filter")
}

fn imu<T: Real>() -> ImuSample<T> {
    ImuSample::new(
        Vector3::new(c(0.1), c(-0.05), c(0.2)),
        Vector3::new(c(0.3), c(-0.1), c(9.9)),
    )
}

fn bench_propagate<T: Real>(cr: &mut Criterion, name: &str) {
    let f = filter::<T>();
    let s = imu::<T>();
    let dt = c::<T>(1e-3);
    cr.bench_function(name, |b| {
        b.iter_batched_ref(
            || f.clone(),
            |f| f.propagate(black_box(&s), dt),
            criterion::BatchSize::SmallInput,
        )
    });
}

fn bench_pose<T: Real>(cr: &mut Criterion, name: &str) {
    let f = filter::<T>();
    let pose = Measurement::Pose {
        position: Vector3::new(c(0.101), c(-0.199), c(1.0)),
        attitude: UnitQuaternion::from_euler_angles(c(0.051), c(-0.03), c(0.401)),
    };
    cr.bench_function(name, |b| {
        b.iter_batched_ref(
            || f.clone(),
            |f| f.fuse(black_box(&pose)),
            criterion::BatchSize::SmallInput,
        )
    });
}

fn bench_mahony(cr: &mut Criterion) {
    let m = Mahony::new(MahonyGains::default(), UnitQuaternion::identity(), 9.81_f32).unwrap();
    let s = imu::<f32>();
    cr.bench_function("mahony_update_f32", |b| {
        b.iter_batched_ref(
            || m,
            |m| m.update(black_box(&s), 1e-3),
            criterion::BatchSize::SmallInput,
        )
    });
}

fn benches(c: &mut Criterion) {
    bench_propagate::<f64>(c, "eskf_propagate_f64");
    bench_propagate::<f32>(c, "eskf_propagate_f32");
    bench_pose::<f64>(c, "eskf_pose_update_f64");
    bench_pose::<f32>(c, "eskf_pose_update_f32");
    bench_mahony(c);
}

criterion_group!(estimate, benches);
criterion_main!(estimate);
