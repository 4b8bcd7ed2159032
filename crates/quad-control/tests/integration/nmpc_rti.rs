//! The RTI solver of the NMPC in closed loop on the nonlinear plant, next
//! to the gradient solver on the same problem: hover recovery (both
//! decision modes, drag on), the standard step, the f32 build.
//!
//! The f64 loops are `nmpc_closed_loop`'s, on `quad_testkit::closed_loop`:
//! `plant_step` (RK4) at 1 kHz, the controller at `1 / ctrl_dt` Hz with
//! zero-order hold, rotor speeds checked against the limits at every
//! update (it panics otherwise). `ClosedLoop` is f64 only, so the f32
//! recovery flies its own loop.

use super::nmpc_closed_loop::{closed_loop, Run};
use nalgebra::Vector3;
use quad_control::nmpc::{Nmpc, NmpcConfig, RtiNmpc, RtiOptions};
use quad_control::trajectory::Setpoint;
use quad_control::{Controller, Reference};
use quad_model::{Params, State};

/// [`closed_loop`] to hover at `target`.
fn fly<C: Controller<f64>>(
    params: &Params<f64>,
    ctrl: &mut C,
    x0: State<f64>,
    target: Vector3<f64>,
    t_end: f64,
    ctrl_dt: f64,
    settle: f64,
) -> Run {
    let goal = Reference::hover_at(target, 0.0);
    closed_loop(params, ctrl, x0, |_| goal, t_end, ctrl_dt, settle)
}

fn rti<const N: usize>(
    params: &Params<f64>,
    cfg: &NmpcConfig<f64>,
    target: Vector3<f64>,
) -> RtiNmpc<f64, N, quad_control::nmpc::Tracking<Setpoint<f64>>> {
    RtiNmpc::tracking(
        params,
        cfg,
        &RtiOptions::default(),
        Setpoint::new(target, 0.0).unwrap(),
    )
    .unwrap()
}

/// A position of 1e300 m: every QP datum is finite but the cost overflows;
/// the update is refused with a typed error instead of a report whose
/// cost is infinite.
#[test]
fn rti_refuses_an_overflowing_cost() {
    let p = Params::<f64>::belkheiri2012();
    let cfg = NmpcConfig::standard(&p);
    let mut c = rti::<10>(&p, &cfg, Vector3::zeros());
    let x = State::at_rest(Vector3::new(1e300, 0.0, 0.0), 0.0);
    match c.update(0.0, &x, &Reference::hover_at(Vector3::zeros(), 0.0)) {
        Err(quad_control::ControlError::NonFinite { .. }) => {}
        other => panic!("expected a NonFinite error, got {other:?}"),
    }
    let ok = c.update(
        0.0,
        &State::at_rest(Vector3::zeros(), 0.0),
        &Reference::hover_at(Vector3::zeros(), 0.0),
    );
    assert!(ok.is_ok(), "{ok:?}");
}

/// Hover recovery on the nonlinear plant (drag on; tilted, moving and
/// spinning at the start), in both decision modes, by both solvers under
/// the same bounds.
#[test]
fn hover_recovery_on_the_nonlinear_plant() {
    let params = Params::<f64>::belkheiri2012_with_drag();
    let x0 = State {
        euler: Vector3::new(0.3, -0.25, 0.4),
        velocity: Vector3::new(1.0, -0.8, 0.5),
        rates: Vector3::new(0.5, -0.5, 0.3),
        ..State::default()
    };
    let origin = Vector3::zeros();
    for rotors in [false, true] {
        let mut cfg = NmpcConfig::standard(&params);
        if rotors {
            cfg = cfg.to_rotor_speeds(&params).unwrap();
        }
        let mut gradient =
            Nmpc::<f64, 20, _>::tracking(&params, &cfg, Setpoint::new(origin, 0.0).unwrap())
                .unwrap();
        let runs = [
            (
                "gradient",
                fly(&params, &mut gradient, x0, origin, 4.0, 0.02, 3.0),
            ),
            (
                "RTI",
                fly(
                    &params,
                    &mut rti::<20>(&params, &cfg, origin),
                    x0,
                    origin,
                    4.0,
                    0.02,
                    3.0,
                ),
            ),
        ];
        for (solver, run) in runs {
            println!("{solver} hover recovery (rotors={rotors}): {run:?}");
            assert!(run.max_err < 0.02, "{solver}: {run:?}");
            assert!(run.final_err < 0.01, "{solver}: {run:?}");
            // The soft limit (0.5 rad) lets the start's own tilt and rates
            // carry a little past it.
            assert!(run.max_angle < 0.6, "{solver}: {run:?}");
        }
    }
}

/// The standard step to (1, 1, 1) at the prediction rate (20 Hz), one RTI
/// iteration per update, against the gradient solver capped at 2000
/// iterations (its converged closed loop, which BENCHMARKS.md holds to
/// IPOPT's): the RMS position error over the whole run within 0.5 %.
#[test]
fn rti_step_tracks_within_half_a_percent_of_converged_gradient_solves() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(1.0, 1.0, 1.0);
    let cfg = NmpcConfig::standard(&params);
    let mut r = rti::<20>(&params, &cfg, target);
    let rti_run = fly(&params, &mut r, State::default(), target, 5.0, cfg.dt, 0.0);
    let conv = NmpcConfig {
        max_iterations: 2000,
        ..cfg
    };
    let mut g =
        Nmpc::<f64, 20, _>::tracking(&params, &conv, Setpoint::new(target, 0.0).unwrap()).unwrap();
    let g_run = fly(&params, &mut g, State::default(), target, 5.0, cfg.dt, 0.0);
    let rel = rti_run.rms_err / g_run.rms_err - 1.0;
    println!(
        "standard step: RTI {rti_run:?}\n  gradient (2000 iterations) {g_run:?}\n  RTI RMS {:+.3} %",
        rel * 100.0
    );
    assert!(
        rel < 0.005,
        "RTI RMS {} against {}",
        rti_run.rms_err,
        g_run.rms_err
    );
    assert!(rti_run.final_err < 0.01, "{rti_run:?}");
}

/// One metre along x at 50 Hz (updates between prediction steps: the
/// trajectory is shifted by fractional steps).
#[test]
fn rti_one_metre_step_at_50_hz() {
    let params = Params::<f64>::belkheiri2012();
    let cfg = NmpcConfig::standard(&params);
    let target = Vector3::new(1.0, 0.0, 0.0);
    let mut ctrl = rti::<20>(&params, &cfg, target);
    let run = fly(&params, &mut ctrl, State::default(), target, 4.0, 0.02, 2.5);
    println!("RTI 1 m step: {run:?}");
    assert!(run.max_err < 0.01, "{run:?}");
}

/// The f32 build at the firmware's horizon (N = 10): both solvers recover
/// a tilted, moving start inside the rotor limits at every update.
#[test]
fn f32_hover_recovery() {
    let params = Params::<f32>::belkheiri2012();
    let cfg = NmpcConfig::standard(&params);
    let origin = Setpoint::new(Vector3::zeros(), 0.0).unwrap();
    let mut gradient = Nmpc::<f32, 10, _>::tracking(&params, &cfg, origin).unwrap();
    let mut rti =
        RtiNmpc::<f32, 10, _>::tracking(&params, &cfg, &RtiOptions::default(), origin).unwrap();
    for (solver, end) in [
        ("gradient", recover_f32(&params, &mut gradient)),
        ("RTI", recover_f32(&params, &mut rti)),
    ] {
        println!("{solver} f32 hover recovery: final position error {end:.2e} m");
        assert!(end < 0.02, "{solver}: {end}");
    }
}

/// Flies `ctrl` at 50 Hz for 3 s from a tilted, moving start and returns
/// the final distance to the origin; panics on rotor speeds outside the
/// limits.
fn recover_f32<C: Controller<f32>>(params: &Params<f32>, ctrl: &mut C) -> f32 {
    use quad_model::{plant_step, Disturbance};
    let mut x = State::<f32> {
        euler: Vector3::new(0.2, -0.2, 0.1),
        velocity: Vector3::new(0.5, 0.5, -0.5),
        ..State::default()
    };
    let mut w = params.hover().unwrap();
    for i in 0..3000 {
        if i % 20 == 0 {
            let c = ctrl
                .update(i as f32 * 1e-3, &x, &Reference::default())
                .unwrap();
            assert!(quad_control::allocation::within_limits(
                params,
                &c.rotor_speeds
            ));
            w = c.rotor_speeds;
        }
        x = plant_step(params, &x, &w, &w, &Disturbance::none(), 1e-3)
            .unwrap()
            .0;
    }
    x.position.norm()
}
