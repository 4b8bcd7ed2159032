//! Latency of one step of the physical plant (`plant_step` and
//! `rigid_plant_step`: clamped command, exact first-order motor lag, RK4),
//! the step the simulator and the Gymnasium environment take at 1 kHz:
//! `lagged` on the thesis airframe with drag, wind and a 20 ms motor time
//! constant (the rotors 2 % off the command, so the lag acts in every
//! stage), `default` on the airframe of the default scenarios.
//!
//! `lanes4` is four vehicles' steps at once by [`PlantLanes`] (the
//! Gymnasium environment's path; its airframes packed once, outside the
//! loop, as the environment packs them once per environment step): divide
//! its time by 4 for a vehicle's. The bench is built for the x86-64
//! baseline (SSE2); the environment's wheel runs it with AVX2 where the
//! CPU has it.
//!
//! It lives in quad-model, not in the workspace's `benches/model.rs`, so
//! that measuring the plant builds only this crate and its test kit.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector3, Vector4};
use quad_model::{
    plant_step, rigid_plant_step, Disturbance, LaneState, Params, PlantLanes, Real, RigidState,
    State,
};
use std::hint::black_box;

fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// The airframe, the starting state, the rotor speeds and the command:
/// with `lag_and_drag`, the thesis's drag terms and a 20 ms motor time
/// constant (rotors 2 % off the command); without, the simulator's and the
/// Gymnasium environment's default plant (Belkheiri's airframe, no drag,
/// rotors following the command at once).
fn setup<T: Real>(lag_and_drag: bool) -> (Params<T>, State<T>, Vector4<T>, Vector4<T>) {
    let p = if lag_and_drag {
        let mut frame = *Params::<T>::belkheiri2012_with_drag().airframe();
        for r in frame.rotors.iter_mut() {
            r.time_constant = Some(c(0.02));
        }
        Params::new(frame).expect("valid airframe")
    } else {
        Params::<T>::belkheiri2012()
    };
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

/// A 2 m/s wind along x where the airframe has drag.
fn disturbance<T: Real>(lag_and_drag: bool) -> Disturbance<T> {
    let wind = if lag_and_drag { c(2.0) } else { T::zero() };
    Disturbance {
        wind: Vector3::new(wind, T::zero(), T::zero()),
        ..Disturbance::none()
    }
}

fn bench_euler<T: Real>(cr: &mut Criterion, name: &str, lag_and_drag: bool) {
    let (p, s, w, cmd) = setup::<T>(lag_and_drag);
    let d = disturbance(lag_and_drag);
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

fn bench_rigid<T: Real>(cr: &mut Criterion, name: &str, lag_and_drag: bool) {
    let (p, s, w, cmd) = setup::<T>(lag_and_drag);
    let x = RigidState::from_euler(&s).expect("finite");
    let d = disturbance(lag_and_drag);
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

fn bench_lanes<T: Real>(cr: &mut Criterion, name: &str, lag_and_drag: bool) {
    let (p, s, w, cmd) = setup::<T>(lag_and_drag);
    let x = RigidState::from_euler(&s).expect("finite");
    let d = disturbance(lag_and_drag);
    let dt: T = c(1e-3);
    let mut lanes = PlantLanes::<T, 4>::new([Some((&p, &d)); 4]);
    cr.bench_function(name, |b| {
        b.iter(|| {
            let lane = LaneState {
                params: &p,
                state: black_box(&x),
                speeds: black_box(&w),
                command: black_box(&cmd),
            };
            lanes.step([Some(lane); 4], dt)
        })
    });
}

fn benches(cr: &mut Criterion) {
    bench_euler::<f64>(cr, "plant_step/lagged/f64", true);
    bench_rigid::<f64>(cr, "rigid_plant_step/lagged/f64", true);
    bench_rigid::<f32>(cr, "rigid_plant_step/lagged/f32", true);
    bench_euler::<f64>(cr, "plant_step/default/f64", false);
    bench_rigid::<f64>(cr, "rigid_plant_step/default/f64", false);
    bench_lanes::<f64>(cr, "rigid_plant_step/lanes4/lagged/f64", true);
    bench_lanes::<f64>(cr, "rigid_plant_step/lanes4/default/f64", false);
}

criterion_group!(plant, benches);
criterion_main!(plant);
