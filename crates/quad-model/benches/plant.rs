//! Latency of one step of the physical plant (`plant_step` and
//! `rigid_plant_step`: clamped command, exact first-order motor lag, RK4)
//! on the thesis airframe with drag and a 20 ms motor time constant, the
//! step the simulator and the Gymnasium environment take at 1 kHz. The
//! rotors start 2 % off the command, so the lag is active in every stage.
//!
//! It lives in quad-model, not in the workspace's `benches/model.rs`, so
//! that measuring the plant builds only this crate and its test kit.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector3, Vector4};
use quad_model::{plant_step, rigid_plant_step, Disturbance, Params, Real, RigidState, State};
use std::hint::black_box;

fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// The airframe, the starting state, the rotor speeds and the command.
fn setup<T: Real>() -> (Params<T>, State<T>, Vector4<T>, Vector4<T>) {
    let mut frame = *Params::<T>::belkheiri2012_with_drag().airframe();
    for r in frame.rotors.iter_mut() {
        r.time_constant = Some(c(0.02));
    }
    let p = Params::new(frame).expect("valid airframe");
    let cmd = p.hover().expect("hover");
    let w = cmd * c::<T>(1.02);
    let s = State {
        position: Vector3::zeros(),
        velocity: Vector3::new(c(1.0), c(0.5), c(-0.2)),
        euler: Vector3::new(c(0.1), c(-0.05), c(0.3)),
        rates: Vector3::new(c(0.2), c(-0.1), c(0.05)),
    };
    (p, s, w, cmd)
}

fn bench_euler<T: Real>(cr: &mut Criterion, name: &str) {
    let (p, s, w, cmd) = setup::<T>();
    let d = Disturbance {
        wind: Vector3::new(c(2.0), c(0.0), c(0.0)),
        ..Disturbance::none()
    };
    let dt: T = c(1e-3);
    cr.bench_function(name, |b| {
        b.iter(|| {
            plant_step(
                black_box(&p),
                black_box(&s),
                black_box(&w),
                black_box(&cmd),
                &d,
                dt,
            )
        })
    });
}

fn bench_rigid<T: Real>(cr: &mut Criterion, name: &str) {
    let (p, s, w, cmd) = setup::<T>();
    let x = RigidState::from_euler(&s).expect("finite");
    let d = Disturbance {
        wind: Vector3::new(c(2.0), c(0.0), c(0.0)),
        ..Disturbance::none()
    };
    let dt: T = c(1e-3);
    cr.bench_function(name, |b| {
        b.iter(|| {
            rigid_plant_step(
                black_box(&p),
                black_box(&x),
                black_box(&w),
                black_box(&cmd),
                &d,
                dt,
            )
        })
    });
}

fn benches(cr: &mut Criterion) {
    bench_euler::<f64>(cr, "plant_step/lagged/f64");
    bench_rigid::<f64>(cr, "rigid_plant_step/lagged/f64");
    bench_rigid::<f32>(cr, "rigid_plant_step/lagged/f32");
}

criterion_group!(plant, benches);
criterion_main!(plant);
