mod common;

use common::Pd;
use quad_sim::{catalog, simulate_with, End};

#[test]
fn pd_flies_every_scenario() {
    for s in catalog::all().unwrap() {
        let mut pd = Pd::new(&s.believed);
        let t0 = std::time::Instant::now();
        let run = simulate_with(&s, &mut pd, None, None).unwrap();
        let m = run.metrics.unwrap();
        eprintln!(
            "{:22} {:>10} rms {:.3} max {:.3} tilt {:.1} sat {:.2} rt {:.0}x {:?}",
            s.name,
            run.end.label(),
            m.distance_rms,
            m.max_deviation,
            m.max_tilt.to_degrees(),
            m.saturation_share,
            run.real_time_factor(),
            t0.elapsed()
        );
        // The test PD is crude (no tilt limit): it must fly the gentle
        // scenarios; elsewhere it only has to end cleanly.
        if ["hover-recovery", "step-1m", "belkheiri-smooth"].contains(&s.name.as_str()) {
            assert_eq!(run.end, End::Completed, "{}", s.name);
        }
    }
}

#[test]
fn registered_controllers_timing() {
    let reg = quad_sim::Registry::builtin();
    for s in catalog::all().unwrap() {
        for c in reg.names() {
            if !s.applies_to(&c) {
                continue;
            }
            let run = quad_sim::simulate(&s, &c, &reg).unwrap();
            let m = run.metrics.unwrap();
            eprintln!(
                "{:22} {:7} {:>18} rms {:.3} max {:.3} tilt {:5.1} sat {:.2} solve {:6.1}us rt {:6.0}x",
                s.name,
                c,
                run.end.label(),
                m.distance_rms,
                m.max_deviation,
                m.max_tilt.to_degrees(),
                m.saturation_share,
                m.mean_solve_time * 1e6,
                run.real_time_factor(),
            );
        }
    }
}

#[test]
fn plot_smoke() {
    let s = catalog::scenario("beniak-eight-smooth").unwrap();
    let run = quad_sim::simulate(&s, "lqr", &quad_sim::Registry::builtin()).unwrap();
    let dir = std::env::temp_dir().join("quad-sim-plot-smoke");
    let t0 = std::time::Instant::now();
    let files = quad_sim::plot::plot_series(
        &run.series,
        &quad_sim::plot::PlotLabels {
            title: "beniak-eight-smooth / lqr".into(),
            speed_limits: Some(([150.0; 4], [500.0; 4])),
        },
        &dir,
    )
    .unwrap();
    eprintln!("plots in {:?}: {:?}", t0.elapsed(), files);
}
