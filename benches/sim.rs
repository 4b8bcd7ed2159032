//! Simulation throughput: simulated seconds per wall-clock second for a
//! 10 s hover of the Belkheiri airframe under the registered LQR, 1 kHz
//! plant and controller, without and with MCAP logging (100 Hz recording,
//! zstd chunks, to a temporary file). Targets: 1000x real time without
//! logging, 200x with.
//!
//! Criterion reports time per run; the throughput line it prints is
//! "elements" = simulated milliseconds per second, so divide by 1000 for
//! the real-time factor (the bench also prints that factor directly).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use quad::control::trajectory::Setpoint;
use quad::model::{Params, State};
use quad::sim::log::McapSink;
use quad::sim::{simulate, simulate_logged, Registry, Scenario};
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

const SECONDS: f64 = 10.0;

fn hover() -> Scenario {
    let p = Vector3::new(0.0, 0.0, 1.0);
    let setpoint = Setpoint::new(p, 0.0).expect("finite set-point");
    let mut s = Scenario::new(
        "bench-hover",
        Params::belkheiri2012(),
        Arc::new(setpoint),
        State::at_rest(Vector3::new(0.1, -0.1, 0.9), 0.0),
        SECONDS,
    );
    s.controller_rate = Some(1000.0);
    s
}

fn factor(mut f: impl FnMut()) -> f64 {
    // Best of a few runs, to report a real-time factor beside criterion's.
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    SECONDS / best
}

fn bench_sim(c: &mut Criterion) {
    let registry = Registry::builtin();
    let s = hover();
    let path = std::env::temp_dir().join(format!("quad-bench-{}.mcap", std::process::id()));
    let plain = || {
        let run = simulate(black_box(&s), "lqr", &registry).expect("runs");
        assert!(run.end.is_completed());
    };
    let logged = || {
        let mut sink = McapSink::create(&path).expect("temp file");
        let run = simulate_logged(black_box(&s), "lqr", &registry, Some(&mut sink)).expect("runs");
        assert!(run.end.is_completed());
    };
    eprintln!(
        "hover/lqr/1kHz: {:.0}x real time without logging, {:.0}x with MCAP logging",
        factor(plain),
        factor(logged)
    );

    let mut g = c.benchmark_group("sim_hover_lqr_1khz_10s");
    g.throughput(Throughput::Elements((SECONDS * 1000.0) as u64));
    g.sample_size(20);
    g.bench_function("no_log", |b| b.iter(plain));
    g.bench_function("mcap", |b| b.iter(logged));
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench_sim);
criterion_main!(benches);
