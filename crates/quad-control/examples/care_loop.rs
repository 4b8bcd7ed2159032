//! Profiling loop for the CARE solver: solves the dense 12-state, 4-input
//! problem of `benches/care.rs` (or the 12-state hover LQR with `hover`,
//! with Belkheiri et al.'s weights with `belkheiri`, the 2-state double
//! integrator with `n2`)
//! `reps` times and prints the mean time per solve, so that `perf record`
//! sees nothing but the solver.
//!
//! `cargo run --release -p quad-control --example care_loop -- dense 20000`

use nalgebra::SMatrix;
use quad_control::care::{self, CareOptions};
use quad_control::lqr::LqrWeights;
use quad_testkit::fixtures::{belkheiri_hover, random_care_problem};
use quad_testkit::rng::Rng;
use std::hint::black_box;
use std::time::Instant;

fn run<const N: usize, const M: usize>(
    d: &(
        SMatrix<f64, N, N>,
        SMatrix<f64, N, M>,
        SMatrix<f64, N, N>,
        SMatrix<f64, M, M>,
    ),
    opts: &CareOptions<f64>,
    reps: u32,
) {
    let s = care::solve(&d.0, &d.1, &d.2, &d.3, opts).expect("solvable");
    // A hash of the bits of P and K: equal hashes, equal answers.
    let bits =
        s.p.iter()
            .chain(s.k.iter())
            .fold(0u64, |h, v| h.rotate_left(5) ^ v.to_bits());
    println!(
        "sign steps {}, refinement steps {}, blocks {}, residual {:.2e}, bits {bits:016x}",
        s.sign_iterations, s.refinement_steps, s.blocks, s.residual
    );
    let t = Instant::now();
    for _ in 0..reps {
        black_box(care::solve(
            black_box(&d.0),
            black_box(&d.1),
            black_box(&d.2),
            black_box(&d.3),
            opts,
        ))
        .ok();
    }
    println!(
        "{:.2} us per solve",
        t.elapsed().as_secs_f64() * 1e6 / f64::from(reps)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("dense", String::as_str);
    let reps = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let opts = CareOptions::default();
    match what {
        "hover" => {
            let (a, b) = belkheiri_hover::<f64>();
            let LqrWeights { q, r } = LqrWeights::<f64>::thesis();
            let coupled = CareOptions {
                decouple: false,
                ..opts
            };
            run(&(a, b, q, r), &opts, reps);
            run(&(a, b, q, r), &coupled, reps);
        }
        "n2" => {
            // The per-axis double integrator of Belkheiri Table II
            // (`benches/care.rs`).
            let a = SMatrix::<f64, 2, 2>::new(0.0, 1.0, 0.0, 0.0);
            let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
            let q = SMatrix::<f64, 2, 2>::identity() * 100.0;
            let r = SMatrix::<f64, 1, 1>::identity();
            run(&(a, b, q, r), &opts, reps);
        }
        "belkheiri" => {
            let (a, b) = belkheiri_hover::<f64>();
            let LqrWeights { q, r } = LqrWeights::<f64>::belkheiri();
            run(&(a, b, q, r), &opts, reps);
        }
        _ => {
            let d = random_care_problem::<12, 4>(&mut Rng::new(0x9e37_79b9_7f4a_7c15));
            run(&d, &opts, reps);
        }
    }
}
