//! Every shipped scenario runs with every applicable registered controller
//! without error; motor-fault scenarios may end in a reported crash.

use quad_sim::{catalog, simulate, End, Registry};

/// The NMPC costs hundreds of microseconds per solve when optimised and
/// some milliseconds in a debug build: there it flies the first 0.3 s of
/// each scenario (30 solves), the others the whole of it. `cargo test
/// --release` flies everything in full.
fn test_duration(full: f64, controller: &str) -> f64 {
    if cfg!(debug_assertions) && controller == "nmpc" {
        full.min(0.3)
    } else {
        full
    }
}

#[test]
fn every_scenario_with_every_applicable_controller() {
    let registry = Registry::builtin();
    let mut ran = 0;
    for full in catalog::all().unwrap() {
        for c in registry.names() {
            if !full.applies_to(&c) {
                continue;
            }
            let d = test_duration(full.duration, &c);
            let s = full.clone().with_duration(d);
            let run = simulate(&s, &c, &registry)
                .unwrap_or_else(|e| panic!("{} / {c} did not start: {e}", s.name));
            let m = run
                .metrics
                .unwrap_or_else(|| panic!("{} / {c}: no metrics", s.name));
            assert!(m.phi.is_finite() && m.distance_rms.is_finite());
            assert!(!run.series.is_empty());
            match &run.end {
                End::Completed => {
                    assert_eq!(run.steps as f64, (s.duration * s.plant_rate).round());
                    assert!((m.duration - run.steps as f64 / s.plant_rate).abs() < 1e-9);
                }
                End::Stopped { error, time } => {
                    assert!(
                        s.fault.is_some() && error.is_envelope(),
                        "{} / {c} stopped at {time}: {error}",
                        s.name
                    );
                    assert_eq!(run.series.last().unwrap().t, *time);
                }
            }
            ran += 1;
        }
    }
    assert!(ran >= catalog::SCENARIOS.len(), "only {ran} runs");
}

#[test]
fn each_scenario_flies_its_papers_airframe() {
    use quad_model::Params;
    for s in catalog::all().unwrap() {
        let expected = if s.name.starts_with("beniak") {
            Params::<f64>::beniak2016_hoverable().mass()
        } else {
            Params::<f64>::belkheiri2012().mass()
        };
        let m = s.believed.mass();
        assert_eq!(m, expected, "{}", s.name);
        assert!(s.believed.hover().is_ok(), "{} cannot hover", s.name);
    }
}
