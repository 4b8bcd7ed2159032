//! Latency of one controller update (control law plus allocation) and of
//! one allocation alone.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use quad::control::allocation::Allocator;
use quad::control::feedback_linearization::{FlLqr, FlLqrGains};
use quad::control::geometric::{Geometric, GeometricGains};
use quad::control::inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
use quad::control::lqr::{Lqr, LqrWeights};
use quad::control::pid_cascade::{CascadeRates, PidCascade, PidCascadeGains};
use quad::control::{Controller, Reference};
use quad::model::{Params, Real, State, Wrench};
use std::hint::black_box;

fn offset_state<T: Real>() -> State<T> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let mut s = State::at_rest(Vector3::new(c(0.3), c(-0.2), c(1.1)), c(0.1));
    s.euler[0] = c(0.05);
    s.velocity = Vector3::new(c(0.2), c(0.1), c(-0.1));
    s.rates = Vector3::new(c(0.1), c(-0.05), c(0.02));
    s
}

fn bench_update<T: Real>(c: &mut Criterion, name: &str, ctrl: &mut dyn Controller<T>) {
    let s = offset_state::<T>();
    let r = Reference::hover_at(Vector3::new(T::zero(), T::zero(), T::one()), T::zero());
    let t = T::zero();
    c.bench_function(name, |b| {
        b.iter(|| ctrl.update(black_box(t), black_box(&s), black_box(&r)))
    });
}

fn benches(c: &mut Criterion) {
    let p64 = Params::<f64>::belkheiri2012();
    let p32 = Params::<f32>::belkheiri2012();
    bench_update(
        c,
        "lqr_update+alloc/f64",
        &mut Lqr::new(&p64, &LqrWeights::thesis()).unwrap(),
    );
    bench_update(
        c,
        "lqr_update+alloc/f32",
        &mut Lqr::new(&p32, &LqrWeights::thesis()).unwrap(),
    );
    bench_update(
        c,
        "fl_lqr_update+alloc/f64",
        &mut FlLqr::new(&p64, &FlLqrGains::belkheiri().unwrap()).unwrap(),
    );
    bench_update(
        c,
        "geometric_update+alloc/f64",
        &mut Geometric::new(&p64, &GeometricGains::belkheiri()).unwrap(),
    );
    bench_update(
        c,
        "geometric_update+alloc/f32",
        &mut Geometric::new(&p32, &GeometricGains::belkheiri()).unwrap(),
    );
    // One call of the cascade at its rate-loop rate; every 4th and 10th
    // call also runs the attitude and position loops, so the figure is
    // the mean over the mix a 1 kHz caller sees.
    bench_update(
        c,
        "pid_cascade_update+alloc/f64",
        &mut PidCascade::new(&p64, &PidCascadeGains::px4(), &CascadeRates::px4()).unwrap(),
    );
    bench_update(
        c,
        "pid_cascade_update+alloc/f32",
        &mut PidCascade::new(&p32, &PidCascadeGains::px4(), &CascadeRates::px4()).unwrap(),
    );
    let pb = Params::<f64>::beniak2016_hoverable();
    bench_update(
        c,
        "inverse_dynamics_update+alloc/f64",
        &mut InverseDynamics::new(&pb, &InverseDynamicsGains::published()).unwrap(),
    );

    let alloc = Allocator::new(&p64);
    let feasible = Wrench::new(10.0, 0.05, -0.03, 0.01);
    let saturating = Wrench::new(12.0, 3.0, -2.0, 0.8);
    c.bench_function("allocate/feasible/f64", |b| {
        b.iter(|| alloc.allocate(black_box(&feasible)))
    });
    c.bench_function("allocate/saturating/f64", |b| {
        b.iter(|| alloc.allocate(black_box(&saturating)))
    });
}

criterion_group!(control, benches);
criterion_main!(control);
