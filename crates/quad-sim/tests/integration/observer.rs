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
/// nmpc 0.345 / 0.345, nmpc-obs 6e-7 / 0, fl-lqr 0.736 / 0.736,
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

/// The sweep's dispersions (mass +-25 %, inertia +-30 %, drag +-50 %, no
/// added wind) on `step-1m` flown on the drag-carrying airframe (the
/// believed model drag-free), 200 runs: every run of the NMPC with the
/// observer ends within 2 cm of the reference.
///
/// Met at the end sample, narrowly: on 9546896 all 200 end within 2 cm,
/// the worst, run 88, at 1.69 cm (median 4.5e-6 m; runs 61, 101 and 142
/// end at 2.7e-4, 7.3e-4 and 5.4e-4 m). Measured as the LQI's sweep is
/// (`offset_free::sweep_every_run_settles_within_2_cm`: the largest error
/// over the last second, 5 to 6 s) it is not met: 199 of 200, run 88
/// swinging by 6.9 cm (5.4 cm at 5.5 s) and run 101 at 1.2 cm. The end
/// sample is also sensitive to rounding: a least-squares variant that
/// changed only the last bits of the CARE's P (issue 21's seventh
/// session, not kept) left 199 of 200 within 2 cm at the end, run 152
/// at 2.4 cm. When this test was written its worst was about 2e-5 m, and
/// it stayed there (1.7e-5 to 2.3e-5 m) until c4ac0e7, a change of the
/// CARE's rounding only (which inversion its 4-state blocks take), moved
/// run 88 to 1.69 cm (`git bisect`, issue 21's seventh session): run 88
/// is on a knife edge, the case to study for issue 16. Before, 75 of 200
/// (worst 0.588 m): the failing runs were those with the inertia off by
/// more than about 10 %, whose roll/pitch torque estimate follows the
/// commanded torque and swung the NMPC through the stale warm start (see
/// the steady-wind test); with the warm start moved, 198 of 200 (worst
/// 0.060 m), and the NMPC's torque estimate at 5 rad/s
/// (`registry::NMPC_OBS_TORQUE_BANDWIDTH`) settles the last two.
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
        (ok, errors(&run, 6.0).1)
    };
    let runs = quad_sim::parallel::map_indices(200, 0, one, &|| {});
    let settled = runs.iter().filter(|(ok, e)| *ok && *e < 0.02).count();
    let worst = runs.iter().map(|r| r.1).fold(0.0, f64::max);
    eprintln!("sweep: {settled}/200 settled within 2 cm, worst end error {worst} m");
    assert_eq!(settled, 200, "worst end error {worst} m");
}
