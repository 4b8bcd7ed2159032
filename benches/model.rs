//! Latency of the plant model: one RK4 step (Euler and SO(3) charts), the
//! conversion from SO(3) to Euler angles, and one analytic linearization.

use criterion::{criterion_group, criterion_main, Criterion};
use quad::model::{
    linearize, rigid_rk4_step, rk4_step, Disturbance, Input, Params, Real, RigidState, State,
};
use std::hint::black_box;

fn tilted<T: Real>() -> State<T> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    State {
        position: nalgebra::Vector3::zeros(),
        velocity: nalgebra::Vector3::new(c(1.0), c(0.5), c(-0.2)),
        euler: nalgebra::Vector3::new(c(0.1), c(-0.05), c(0.3)),
        rates: nalgebra::Vector3::new(c(0.2), c(-0.1), c(0.05)),
    }
}

fn bench_rk4<T: Real>(c: &mut Criterion, name: &str) {
    let p = Params::<T>::belkheiri2012_with_drag();
    let w = p.hover().expect("hover");
    let s = tilted::<T>();
    let d = Disturbance::none();
    let dt: T = nalgebra::convert(1e-3);
    c.bench_function(name, |b| {
        b.iter(|| rk4_step(black_box(&p), black_box(&s), black_box(&w), &d, dt))
    });
}

fn bench_rigid<T: Real>(c: &mut Criterion, name: &str) {
    let p = Params::<T>::belkheiri2012_with_drag();
    let w = p.hover().expect("hover");
    let s = RigidState::from_euler(&tilted::<T>()).expect("finite");
    let d = Disturbance::none();
    let dt: T = nalgebra::convert(1e-3);
    c.bench_function(name, |b| {
        b.iter(|| rigid_rk4_step(black_box(&p), black_box(&s), black_box(&w), &d, dt))
    });
}

fn bench_to_euler(c: &mut Criterion) {
    let e = tilted::<f64>();
    let s = RigidState::from_euler(&e).expect("finite");
    c.bench_function("rigid_to_euler_near/f64", |b| {
        b.iter(|| black_box(&s).to_euler_near(black_box(&e.euler)))
    });
}

fn bench_linearize(c: &mut Criterion) {
    let p = Params::<f64>::beniak2016_hoverable();
    let w = p.hover().expect("hover");
    let s = tilted::<f64>();
    let d = Disturbance::none();
    c.bench_function("linearize/rotors/f64", |b| {
        b.iter(|| linearize(black_box(&p), black_box(&s), &Input::Rotors(w), &d))
    });
    let (wrench, h) = Input::Rotors(w).resolve(&p);
    let input = Input::Wrench {
        wrench,
        rotor_momentum: h,
    };
    c.bench_function("linearize/wrench/f64", |b| {
        b.iter(|| linearize(black_box(&p), black_box(&s), black_box(&input), &d))
    });
}

fn benches(c: &mut Criterion) {
    bench_rk4::<f64>(c, "rk4_step/f64");
    bench_rk4::<f32>(c, "rk4_step/f32");
    bench_rigid::<f64>(c, "rigid_rk4_step/f64");
    bench_rigid::<f32>(c, "rigid_rk4_step/f32");
    bench_to_euler(c);
    bench_linearize(c);
}

criterion_group!(model, benches);
criterion_main!(model);
