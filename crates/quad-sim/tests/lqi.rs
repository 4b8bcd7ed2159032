//! Issue 16's offset-free targets for the LQIs (`lqi`, `dlqi`), measured
//! on the simulator: the heavy-plant step, constant wind through drag,
//! and a Monte Carlo sweep over the plant's parameters.

use nalgebra::Vector3;
use quad_sim::disturbance::{Disturbances, Wind};
use quad_sim::rng::Rng;
use quad_sim::sweep::{disperse, Dispersion};
use quad_sim::{catalog, simulate, End, Registry, Run, Scenario};

/// Largest distance to the reference over the recorded samples from `t0`
/// on, and the distance at the last sample.
fn error_from(run: &Run, t0: f64) -> (f64, f64) {
    let worst = run
        .series
        .iter()
        .filter(|s| s.t >= t0 - 1e-9)
        .map(|s| s.position_error().norm())
        .fold(0.0, f64::max);
    let last = run
        .series
        .last()
        .map_or(f64::NAN, |s| s.position_error().norm());
    (worst, last)
}

fn fly(s: &Scenario, controller: &str) -> Run {
    let run = simulate(s, controller, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{} / {controller}: {e}", s.name));
    assert!(
        matches!(run.end, End::Completed),
        "{} / {controller}: {:?}",
        s.name,
        run.end
    );
    run
}

/// `step-1m-heavy` (the plant 25 % heavier than the model, a 1 m step
/// at 0.5 s, 6 s): from 3 s after the step the LQIs stay within 5 mm,
/// where the LQR keeps its altitude offset.
#[test]
fn heavy_step_lqi_within_5_mm_3_s_after_the_step() {
    let s = catalog::scenario("step-1m-heavy").unwrap();
    let mut worst = Vec::new();
    for c in ["lqr", "lqi", "dlqi"] {
        let (w, last) = error_from(&fly(&s, c), 3.5);
        println!("step-1m-heavy / {c}: worst from 3.5 s {w:.3e} m, at the end {last:.3e} m");
        worst.push(w);
    }
    assert!(worst[0] > 0.3, "the LQR's offset {}", worst[0]);
    assert!(worst[1] < 5e-3 && worst[2] < 5e-3, "{worst:?}");
}

/// Hover at (0, 0, 1) m on the Belkheiri airframe with the thesis's drag
/// in a constant 5 m/s wind along x; the controllers believe the
/// drag-free model. 10 s; the offset is the largest distance over the
/// last 2 s.
fn steady_wind() -> Scenario {
    let mut s = catalog::scenario("wind-gust").unwrap();
    s.name = "steady-wind-5".to_string();
    s.disturbances = Disturbances {
        wind: Wind {
            constant: Vector3::new(5.0, 0.0, 0.0),
            gusts: vec![],
            turbulence: None,
        },
        ..Disturbances::none()
    };
    s.noise = None;
    s.motor_time_constant = None;
    s.with_duration(10.0)
}

#[test]
fn constant_wind_offset_below_5_mm() {
    let s = steady_wind();
    let mut offsets = Vec::new();
    for c in ["lqr", "lqi", "dlqi"] {
        let (w, last) = error_from(&fly(&s, c), 8.0);
        println!("5 m/s wind / {c}: worst over the last 2 s {w:.3e} m, at the end {last:.3e} m");
        offsets.push(w);
    }
    assert!(offsets[1] < 5e-3 && offsets[2] < 5e-3, "{offsets:?}");
}

/// 200 draws of the plant of `step-1m` on the drag-carrying airframe
/// (mass +-25 %, inertia +-30 %, drag +-50 %, no wind; the controller
/// believes the nominal drag-free model): every run completes and ends
/// settled within 2 cm, the largest distance over the last second (5 to
/// 6 s) below 2 cm.
#[test]
fn sweep_every_run_settles_within_2_cm() {
    let mut s = catalog::scenario("step-1m").unwrap();
    s.plant = quad_model::Params::belkheiri2012_with_drag();
    let d = Dispersion {
        mass: 0.25,
        inertia: 0.30,
        drag: 0.50,
        wind: 0.0,
    };
    let registry = Registry::builtin();
    for c in ["lqi", "dlqi"] {
        let worst = quad_sim::parallel::map_indices(
            200,
            0,
            |i| {
                let mut rng = Rng::stream(16, 1000 + i as u64);
                let drawn = disperse(&s, &d, &mut rng).unwrap();
                match simulate(&drawn, c, &registry) {
                    Ok(run) if matches!(run.end, End::Completed) => error_from(&run, 5.0).0,
                    _ => f64::INFINITY,
                }
            },
            &|| {},
        );
        let settled = worst.iter().filter(|&&w| w < 0.02).count();
        let max = worst.iter().copied().fold(0.0, f64::max);
        println!("sweep / {c}: {settled} of 200 settled within 2 cm, worst {max:.3e} m");
        assert_eq!(settled, 200, "{c}: worst {max}");
    }
}
