//! CARE solver timings: the 12-state hover LQR (f64 and f32), small
//! problems (n = 2, 4) and a dense 12-state, 4-input problem.
//!
//! Run with `cargo bench --bench care`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{RealField, SMatrix};
use quad_control::care::{self, CareOptions};

/// The hover linearization (state `[x,y,z,vx,vy,vz,phi,theta,psi,p,q,r]`,
/// input `[T,tau_x,tau_y,tau_z]`) of the Belkheiri airframe.
fn hover<T: RealField + Copy>() -> (SMatrix<T, 12, 12>, SMatrix<T, 12, 4>) {
    let f = |x: f64| nalgebra::convert::<f64, T>(x);
    let (m, ix, iy, iz, g) = (1.0, 8.1e-3, 8.1e-3, 14.2e-3, 9.81);
    let mut a = SMatrix::<T, 12, 12>::zeros();
    a[(0, 3)] = f(1.0);
    a[(1, 4)] = f(1.0);
    a[(2, 5)] = f(1.0);
    a[(3, 7)] = f(g);
    a[(4, 6)] = f(-g);
    a[(6, 9)] = f(1.0);
    a[(7, 10)] = f(1.0);
    a[(8, 11)] = f(1.0);
    let mut b = SMatrix::<T, 12, 4>::zeros();
    b[(5, 0)] = f(1.0 / m);
    b[(9, 1)] = f(1.0 / ix);
    b[(10, 2)] = f(1.0 / iy);
    b[(11, 3)] = f(1.0 / iz);
    (a, b)
}

/// Thesis weights `Q = diag(10,10,30,0,0,0,10,10,10,0,0,0)`, `R = I`.
fn thesis_weights<T: RealField + Copy>() -> (SMatrix<T, 12, 12>, SMatrix<T, 4, 4>) {
    let d = [
        10.0, 10.0, 30.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0,
    ];
    let q =
        SMatrix::<T, 12, 12>::from_fn(|i, j| nalgebra::convert(if i == j { d[i] } else { 0.0 }));
    (q, SMatrix::identity())
}

/// xorshift64: deterministic data without a dependency.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn matrix<const R: usize, const C: usize>(&mut self) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| self.uniform())
    }
}

type Problem<const N: usize, const M: usize> = (
    SMatrix<f64, N, N>,
    SMatrix<f64, N, M>,
    SMatrix<f64, N, N>,
    SMatrix<f64, M, M>,
);

/// Dense random `A` (with unstable eigenvalues), `B`, `Q = C'C + 0.01 I`,
/// `R = D'D + 0.1 I`: nothing for the decoupling to exploit.
fn dense<const N: usize, const M: usize>(seed: u64) -> Problem<N, M> {
    let mut rng = Rng(seed);
    let a = rng.matrix::<N, N>() * 2.0;
    let b = rng.matrix::<N, M>();
    let c = rng.matrix::<N, N>();
    let d = rng.matrix::<M, M>();
    (
        a,
        b,
        c.transpose() * c + SMatrix::<f64, N, N>::identity() * 0.01,
        d.transpose() * d + SMatrix::<f64, M, M>::identity() * 0.1,
    )
}

fn bench_care(c: &mut Criterion) {
    let opts = CareOptions::default();

    let (a, b) = hover::<f64>();
    let (q, r) = thesis_weights::<f64>();
    c.bench_function("care/hover12_f64", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&a),
                black_box(&b),
                black_box(&q),
                black_box(&r),
                &opts,
            )
        })
    });
    let coupled = CareOptions {
        decouple: false,
        ..CareOptions::default()
    };
    c.bench_function("care/hover12_f64_no_decoupling", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&a),
                black_box(&b),
                black_box(&q),
                black_box(&r),
                &coupled,
            )
        })
    });

    let (a32, b32) = hover::<f32>();
    let (q32, r32) = thesis_weights::<f32>();
    let opts32 = CareOptions::<f32>::default();
    c.bench_function("care/hover12_f32", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&a32),
                black_box(&b32),
                black_box(&q32),
                black_box(&r32),
                &opts32,
            )
        })
    });

    // n = 2: the per-axis double integrator of Belkheiri Table II.
    let a2 = SMatrix::<f64, 2, 2>::new(0.0, 1.0, 0.0, 0.0);
    let b2 = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
    let q2 = SMatrix::<f64, 2, 2>::identity() * 100.0;
    let r2 = SMatrix::<f64, 1, 1>::identity();
    c.bench_function("care/n2_double_integrator_f64", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&a2),
                black_box(&b2),
                black_box(&q2),
                black_box(&r2),
                &opts,
            )
        })
    });

    // n = 4: a dense random 4-state, 2-input problem.
    let (a4, b4, q4, r4) = dense::<4, 2>(0x2545_f491_4f6c_dd1d);
    c.bench_function("care/n4_dense_f64", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&a4),
                black_box(&b4),
                black_box(&q4),
                black_box(&r4),
                &opts,
            )
        })
    });

    // n = 12, m = 4, fully dense.
    let (ad, bd, qd, rd) = dense::<12, 4>(0x9e37_79b9_7f4a_7c15);
    c.bench_function("care/dense12x4_f64", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&ad),
                black_box(&bd),
                black_box(&qd),
                black_box(&rd),
                &opts,
            )
        })
    });
    let (ad32, bd32, qd32, rd32) = (
        ad.map(|x| x as f32),
        bd.map(|x| x as f32),
        qd.map(|x| x as f32),
        rd.map(|x| x as f32),
    );
    c.bench_function("care/dense12x4_f32", |bch| {
        bch.iter(|| {
            care::solve(
                black_box(&ad32),
                black_box(&bd32),
                black_box(&qd32),
                black_box(&rd32),
                &opts32,
            )
        })
    });

    // Print what is being timed once, so the numbers can be trusted.
    for (name, res) in [
        (
            "hover12_f64",
            care::solve(&a, &b, &q, &r, &opts)
                .map(|s| (s.residual, s.sign_iterations, s.refinement_steps)),
        ),
        (
            "dense12x4_f64",
            care::solve(&ad, &bd, &qd, &rd, &opts)
                .map(|s| (s.residual, s.sign_iterations, s.refinement_steps)),
        ),
    ] {
        match res {
            Ok((res, its, refine)) => {
                eprintln!(
                    "{name}: residual {res:e}, {its} sign iterations, {refine} refinement steps"
                )
            }
            Err(e) => panic!("{name}: {e}"),
        }
    }
}

criterion_group!(benches, bench_care);
criterion_main!(benches);
