//! Offset-free flight with the disturbance observer (issue 16): the
//! observer-augmented controllers against their plain laws on a plant 25 %
//! heavier than they believe, in a steady 5 m/s wind, and over a Monte
//! Carlo of plant dispersions.
//!
//! Run with `--nocapture` to see the before/after table.

use nalgebra::Vector3;
use quad_sim::rng::Rng;
use quad_sim::sweep::{disperse, Dispersion};
use quad_sim::{catalog, simulate, Registry, Run, Scenario};

/// Worst position error from `from` s to the end, and at the end, m.
fn errors(run: &Run, from: f64) -> (f64, f64) {
    let err = |s: &quad_sim::Sample| (s.state.position - s.reference.position).norm();
    let worst = run
        .series
        .samples
        .iter()
        .filter(|s| s.t >= from - 1e-9)
        .map(err)
        .fold(0.0, f64::max);
    let end = run.series.samples.last().map(err).unwrap_or(f64::NAN);
    (worst, end)
}

fn fly(s: &Scenario, controller: &str) -> Run {
    let run = simulate(s, controller, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{} / {controller}: {e}", s.name));
    if let Err(e) = run.result() {
        panic!("{} / {controller} failed: {e}", s.name);
    }
    run
}

/// The plain laws and their observed versions on `scenario`; prints the
/// table and returns the worst error from `from` s on, per controller.
fn table(s: &Scenario, from: f64) -> Vec<(&'static str, f64, f64)> {
    let names = [
        "nmpc",
        "nmpc-obs",
        "fl-lqr",
        "fl-lqr-obs",
        "id",
        "id-obs",
        "tvlqr",
        "tvlqr-obs",
    ];
    eprintln!("{}: worst error from {from} s / at the end, m", s.name);
    names
        .iter()
        .map(|&c| {
            let (worst, end) = errors(&fly(s, c), from);
            eprintln!("  {c:<11} {worst:>10.5} {end:>10.5}");
            (c, worst, end)
        })
        .collect()
}

/// 3 s after the step of `step-1m-heavy` (at 0.5 s).
const AFTER_STEP: f64 = 3.5;

/// `step-1m-heavy`: the plant is 25 % heavier than every controller
/// believes. From 3 s after the step to the end of the run the NMPC with
/// the observer stays within 5 mm of the reference (issue 16's target),
/// and every observed law ends closer than its plain law.
#[test]
fn heavy_step_is_offset_free_with_the_observer() {
    let s = catalog::scenario("step-1m-heavy").unwrap();
    let rows = table(&s, AFTER_STEP);
    let get = |c: &str| rows.iter().find(|r| r.0 == c).unwrap();
    let (_, worst, _) = get("nmpc-obs");
    assert!(*worst < 5e-3, "nmpc-obs: {worst} m after the step");
    for plain in ["nmpc", "fl-lqr", "id", "tvlqr"] {
        let obs = format!("{plain}-obs");
        assert!(
            get(&obs).2 < get(plain).2,
            "{obs} ends at {} m, {plain} at {} m",
            get(&obs).2,
            get(plain).2
        );
    }
}

/// `wind-gust` without gusts, turbulence or noise and with a constant
/// 5 m/s wind along x: the drag-carrying plant, the drag-free believed
/// model. From 5 s on (the hover settled) the NMPC with the observer holds
/// the point within 5 mm.
///
/// Met. Measured from 5 s to the end (10 s), worst / end error in m:
/// nmpc 0.345 / 0.345, nmpc-obs 2e-5 / 0 (6e-7 with the standard body-rate
/// weight, before `registry::NMPC_OBS_RATE_WEIGHT`), fl-lqr 0.736 / 0.736,
/// fl-lqr-obs 0.0016 / 1e-5, id 0.146 / 0.146, id-obs 0.0003 / 0,
/// tvlqr 1.077 / 1.052, tvlqr-obs 1.077 / 1.052 (its feed-forward cancels
/// only the thrust-axis force, by design). Before the NMPC's warm start
/// moved with the disturbance equilibrium (`NmpcSolver::set_disturbance`)
/// nmpc-obs swung in the wind, 1.306 / 0.289: each new estimate left the
/// warm-started plan off the new equilibrium, the capped solve removed only
/// part of that, and the late compensation of the roll/pitch torque that
/// the 20 ms motor lag puts into the estimate closed an oscillating loop.
#[test]
fn steady_wind_is_offset_free_with_the_observer() {
    let mut s = catalog::scenario("wind-gust").unwrap();
    s.name = "wind-5ms".into();
    s.disturbances.wind.gusts.clear();
    s.disturbances.wind.turbulence = None;
    s.disturbances.wind.constant = Vector3::new(5.0, 0.0, 0.0);
    s.noise = None;
    let rows = table(&s, 5.0);
    let (_, worst, _) = rows.iter().find(|r| r.0 == "nmpc-obs").unwrap();
    assert!(*worst < 5e-3, "nmpc-obs: {worst} m in 5 m/s wind");
}

/// The dispersion sweep's settling window: the last second of the 6 s
/// run, as the LQI's sweep measures it.
const SETTLED_FROM: f64 = 5.0;

/// The sweep's dispersions (mass +-25 %, inertia +-30 %, drag +-50 %, no
/// added wind) on `step-1m` flown on the drag-carrying airframe (the
/// believed model drag-free), 200 runs: every run of the NMPC with the
/// observer completes and stays within 2 cm of the reference over the
/// last second (5 to 6 s), the measure of the LQI's sweep
/// (`offset_free::sweep_every_run_settles_within_2_cm`).
///
/// Met with margin: the worst run, 122, at 0.37 mm, median 0.059 mm. The
/// same figures to 1e-11 m with the NMPC's terminal weight `P` scaled by
/// 1 +- 1e-12 and 1 +- 1e-9 (a throwaway experiment), and no run still
/// swinging at NMPC caps of 20 to 100 iterations or torque bandwidths of
/// 2.5 to 10 rad/s (`registry::NMPC_OBS_RATE_WEIGHT`).
///
/// Before that weight (body rates weighted 0.1 instead of 0.4) the test
/// took only the end sample, and passed narrowly: worst run 88 at 1.69 cm
/// at the end, but swinging by 6.9 cm over 5 to 6 s (199 of 200 within
/// 2 cm by this measure, run 101 at 1.2 cm). Run 88 (mass -24 %, inertia
/// +20 %, drag -10 %) was caught in a second attractor of the capped
/// gradient NMPC, a 2 Hz roll/pitch coning of 0.2 rad and 2.5 rad/s in
/// which every solve ends at the iteration cap with damped steps; the
/// 1 m step's transient falls into it or not by a hair. Scaling `P` by
/// 1 + 1e-12 left 198 of 200 (run 152 at 6.4 cm), by 1 - 1e-12 199 (run
/// 16 at 3.1 cm); c4ac0e7, a rounding-only change of the CARE, had moved
/// run 88 from 2e-5 m to 1.69 cm at the end (`git bisect`, issue 21's
/// seventh session). Earlier still, 75 of 200 (worst 0.588 m) before the
/// NMPC's warm start moved with the disturbance equilibrium (see the
/// steady-wind test).
#[test]
fn every_dispersed_run_settles_within_2_cm() {
    let mut s = catalog::scenario("step-1m").unwrap();
    s.plant = quad_model::Params::belkheiri2012_with_drag();
    let d = Dispersion {
        mass: 0.25,
        inertia: 0.30,
        drag: 0.50,
        wind: 0.0,
    };
    let registry = Registry::builtin();
    let one = |i: usize| {
        let mut rng = Rng::stream(16, 1000 + i as u64);
        let run = disperse(&s, &d, &mut rng)
            .and_then(|s| simulate(&s, "nmpc-obs", &registry))
            .unwrap_or_else(|e| panic!("run {i}: {e}"));
        let ok = run.result().is_ok();
        (ok, run.series.worst_position_error_since(SETTLED_FROM))
    };
    let runs = quad_sim::parallel::map_indices(200, 0, one, &|| {});
    let settled = runs.iter().filter(|(ok, e)| *ok && *e < 0.02).count();
    let (worst_run, worst) = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.1))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let mut sorted: Vec<f64> = runs.iter().map(|r| r.1).collect();
    sorted.sort_by(f64::total_cmp);
    eprintln!(
        "sweep: {settled}/200 settled within 2 cm over {SETTLED_FROM} s to the end, \
         worst run {worst_run} at {worst} m, median {} m",
        sorted[100]
    );
    assert_eq!(settled, 200, "worst run {worst_run}: {worst} m");
}
