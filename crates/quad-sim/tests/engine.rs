//! The engine with a test-only controller, independent of which of
//! quad-control's controllers have landed.

mod common;

use common::Pd;
use quad_sim::plot::{plot_series, PlotLabels, PLOT_FILES};
use quad_sim::{catalog, simulate_with, End};

#[test]
fn pd_flies_the_gentle_scenarios_and_ends_every_other_cleanly() {
    for s in catalog::all().unwrap() {
        let mut pd = Pd::new(&s.believed);
        let run = simulate_with(&s, &mut pd, None, None).unwrap();
        assert!(run.metrics.is_some(), "{}", s.name);
        assert_eq!(run.controller, "test-pd");
        // The test PD is crude (no tilt limit): it must fly the gentle
        // scenarios; elsewhere it only has to end cleanly.
        if ["hover-recovery", "step-1m", "belkheiri-smooth"].contains(&s.name.as_str()) {
            assert_eq!(run.end, End::Completed, "{}", s.name);
            let m = run.metrics.unwrap();
            assert!(m.distance_rms < 0.35, "{}: {}", s.name, m.distance_rms);
        }
    }
}

#[test]
fn recording_rate_and_final_sample() {
    let mut s = catalog::scenario("step-1m").unwrap().with_duration(1.0);
    s.record_rate = 50.0;
    let run = simulate_with(&s, &mut Pd::new(&s.believed), None, None).unwrap();
    // t = 0, 0.02, ..., 1.0.
    assert_eq!(run.series.len(), 51);
    assert_eq!(run.series.samples[0].t, 0.0);
    assert!((run.series.last().unwrap().t - 1.0).abs() < 1e-12);
    assert_eq!(run.metrics.unwrap().controller_updates, 1000);
}

#[test]
fn plots_are_written_as_png() {
    let s = catalog::scenario("beniak-circle-smooth").unwrap();
    let run = simulate_with(&s, &mut Pd::new(&s.believed), None, None).unwrap();
    let dir = std::env::temp_dir().join(format!("quad-sim-plots-{}", std::process::id()));
    let labels = PlotLabels {
        title: "beniak-circle-smooth / test-pd".into(),
        speed_limits: Some(([150.0; 4], [500.0; 4])),
    };
    let files = plot_series(&run.series, &labels, &dir).unwrap();
    assert_eq!(files.len(), PLOT_FILES.len());
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f:?}");
        assert!(bytes.len() > 10_000, "{f:?} looks empty");
    }
    std::fs::remove_dir_all(&dir).ok();
}
