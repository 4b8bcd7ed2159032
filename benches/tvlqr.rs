//! Synthesis of the time-varying LQR for Beniak and Gudzenko's circle
//! (smoothed, one lap, 1339 control steps at 200 Hz) on the hoverable
//! asymmetric airframe, from the inverse-dynamics first guess to
//! convergence (about 7 iLQR iterations), and one update of the resulting
//! controller.

use criterion::{criterion_group, criterion_main, Criterion};
use quad::control::trajectory::{presets, Beniak, Trajectory};
use quad::control::tvlqr::{TvLqr, TvLqrConfig};
use quad::control::Controller;
use quad::model::{Params, State};
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let p = Params::<f64>::beniak2016_hoverable();
    let traj = presets::beniak_circle_smooth::<f64>();
    let r0 = traj.sample(0.0).expect("sample");
    let x0 = State::at_rest(r0.position, r0.yaw);
    let horizon = Beniak::<f64>::lap_end();
    let config = TvLqrConfig::new(&p).expect("config");

    let mut group = c.benchmark_group("tvlqr");
    // One synthesis takes a fraction of a second to seconds: few samples.
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(30));
    group.bench_function("synthesis/beniak_circle_smooth", |b| {
        b.iter(|| TvLqr::synthesize(black_box(&p), &traj, black_box(&x0), horizon, &config))
    });
    let one = config.with_max_iterations(1);
    group.bench_function("synthesis/beniak_circle_smooth/1_iteration", |b| {
        b.iter(|| TvLqr::synthesize(black_box(&p), &traj, black_box(&x0), horizon, &one))
    });
    group.finish();

    let (mut ctrl, _) = TvLqr::synthesize(&p, &traj, &x0, horizon, &config).expect("synthesis");
    let t = 3.0;
    let r = traj.sample(t).expect("sample");
    c.bench_function("tvlqr_update+clip/f64", |b| {
        b.iter(|| ctrl.update(black_box(t), black_box(&x0), black_box(&r)))
    });
}

criterion_group!(tvlqr, benches);
criterion_main!(tvlqr);
