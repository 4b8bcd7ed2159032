//! Latency of one NMPC solve, warm-started in closed loop, and the same
//! optimal control problem handed to optimization-engine's PANOC.
//!
//! The standard problem (see `NmpcConfig::standard`): Belkheiri airframe, a
//! step from hover at the origin to (1, 1, 1) over 5 s, N = 20, dt = 0.05 s,
//! RK4, the wrench box `0 <= T <= 2 m g`, `|tau| <= 0.5`, soft roll/pitch
//! limit 0.5 rad. The controller runs at 1/dt = 20 Hz (so the warm start
//! shifts by exactly one step) on the nonlinear plant integrated at 1 kHz;
//! only the solve is timed (`iter_custom`), the plant is not.
//!
//! Before the timed groups the bench prints the PANOC comparison on a set of
//! closed-loop problems recorded from our own loop: for each, our cost at the
//! default cap, PANOC's cost when given the same wall time (equal time), the
//! PANOC iterations and time needed to reach our cost (equal
//! suboptimality), and the converged cost `J*`. Both solvers start from the
//! same warm start and evaluate the same cost and exact adjoint gradient
//! (`NmpcSolver::cost_and_gradient`).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector3, Vector4};
use optimization_engine::{constraints::Rectangle, panoc, Problem, SolverError};
use quad::control::nmpc::{Method, NmpcConfig, NmpcSolver, RtiOptions, RtiSolver};
use quad::control::{Allocator, Reference};
use quad::model::{plant_step, Disturbance, Params, Real, State, Wrench};
use std::cell::RefCell;
use std::hint::black_box;
use std::time::{Duration, Instant};

const PLANT_DT: f64 = 1e-3;
const T_END: f64 = 5.0;

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// The standard closed loop, advanced one controller period at a time.
struct Loop<T: Real, const N: usize> {
    params: Params<T>,
    alloc: Allocator<T>,
    solver: NmpcSolver<T, N>,
    fresh: NmpcSolver<T, N>,
    refs: [Reference<T>; N],
    x: State<T>,
    w: Vector4<T>,
    t: f64,
}

impl<T: Real, const N: usize> Loop<T, N> {
    fn new(cfg: impl Fn(&Params<T>) -> NmpcConfig<T>) -> Self {
        let params = Params::<T>::belkheiri2012();
        let solver = NmpcSolver::new(&params, &cfg(&params)).expect("solver");
        let target = Vector3::new(T::one(), T::one(), T::one());
        Self {
            alloc: Allocator::new(&params),
            fresh: solver.clone(),
            solver,
            refs: [Reference::hover_at(target, T::zero()); N],
            x: State::default(),
            w: params.hover().expect("hover"),
            params,
            t: 0.0,
        }
    }

    /// Restarts the step when it is over.
    fn wrap(&mut self) {
        if self.t >= T_END {
            self.solver = self.fresh.clone();
            self.x = State::default();
            self.w = self.params.hover().expect("hover");
            self.t = 0.0;
        }
    }

    /// One timed solve from the current state.
    fn solve(&mut self) -> Duration {
        let t0 = Instant::now();
        let r = self.solver.solve(&self.x, &self.refs);
        let d = t0.elapsed();
        black_box(r.expect("solve"));
        d
    }

    /// Applies the first wrench for one period and shifts the warm start.
    fn apply(&mut self) {
        let u = self.solver.first_input();
        let a = self
            .alloc
            .allocate(&Wrench::from_vector(&u))
            .expect("allocate");
        self.w = a.rotor_speeds;
        let dt = nalgebra::try_convert::<T, f64>(self.solver.config().dt).unwrap_or(0.05);
        self.x = fly_period(&self.params, &self.x, &self.w, dt);
        self.t += dt;
        self.solver.advance(T::one());
    }
}

/// The plant under rotor speeds `w` for `dt` s (1 kHz RK4 steps).
fn fly_period<T: Real>(params: &Params<T>, x: &State<T>, w: &Vector4<T>, dt: f64) -> State<T> {
    let steps = (dt / PLANT_DT).round() as usize;
    let mut x = *x;
    for _ in 0..steps {
        x = plant_step(params, &x, w, w, &Disturbance::none(), lit(PLANT_DT))
            .expect("plant")
            .0;
    }
    x
}

/// The standard closed loop flown by the RTI solver: `prepare` (timed
/// apart), the measurement, `feedback` (timed apart), the plant for one
/// period, the shift.
struct RtiLoop<T: Real, const N: usize> {
    params: Params<T>,
    alloc: Allocator<T>,
    solver: RtiSolver<T, N>,
    x: State<T>,
    t: f64,
}

impl<T: Real, const N: usize> RtiLoop<T, N> {
    fn new() -> Self {
        let params = Params::<T>::belkheiri2012();
        let cfg = NmpcConfig::standard(&params);
        let mut solver = RtiSolver::new(&params, &cfg, &RtiOptions::default()).expect("solver");
        let target = Vector3::new(T::one(), T::one(), T::one());
        solver
            .set_references(&[Reference::hover_at(target, T::zero()); N])
            .expect("references");
        Self {
            alloc: Allocator::new(&params),
            solver,
            x: State::default(),
            params,
            t: 0.0,
        }
    }

    /// One update: `(prepare, feedback)` durations.
    fn update(&mut self) -> (Duration, Duration) {
        if self.t >= T_END {
            self.solver.reset();
            self.x = State::default();
            self.t = 0.0;
        }
        if self.t == 0.0 {
            self.solver.initialize(&self.x).expect("initialize");
        }
        let t0 = Instant::now();
        self.solver.prepare().expect("prepare");
        let t1 = Instant::now();
        let r = self.solver.feedback(&self.x);
        let t2 = Instant::now();
        black_box(r.expect("feedback"));
        let u = self.solver.first_input();
        let w = self
            .alloc
            .allocate(&Wrench::from_vector(&u))
            .expect("allocate")
            .rotor_speeds;
        let dt = nalgebra::try_convert::<T, f64>(self.solver.config().dt).unwrap_or(0.05);
        self.x = fly_period(&self.params, &self.x, &w, dt);
        self.t += dt;
        self.solver.advance(T::one());
        (t1 - t0, t2 - t1)
    }
}

/// The whole RTI update (preparation and feedback) and the feedback phase
/// alone (the latency from measurement to command), along the standard
/// closed loop.
fn bench_rti<T: Real, const N: usize>(c: &mut Criterion, name: &str) {
    for (phase, feedback_only) in [("update", false), ("feedback", true)] {
        let mut lp = RtiLoop::<T, N>::new();
        c.bench_function(&format!("nmpc_rti_{phase}/{name}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let (p, f) = lp.update();
                    total += if feedback_only { f } else { p + f };
                }
                total
            })
        });
    }
}

fn bench_solve<T: Real, const N: usize>(c: &mut Criterion, name: &str) {
    let mut lp = Loop::<T, N>::new(NmpcConfig::standard);
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                lp.wrap();
                total += lp.solve();
                lp.apply();
            }
            total
        })
    });
}

/// A recorded problem: initial state and warm start.
#[derive(Clone, Copy)]
struct Snapshot<const N: usize> {
    x: State<f64>,
    warm: [Vector4<f64>; N],
    t: f64,
}

fn record<const N: usize>(times: &[f64]) -> Vec<Snapshot<N>> {
    let mut lp = Loop::<f64, N>::new(NmpcConfig::standard);
    let mut out = Vec::new();
    while lp.t < T_END {
        if times.iter().any(|&s| (lp.t - s).abs() < 1e-9) {
            out.push(Snapshot {
                x: lp.x,
                warm: *lp.solver.inputs(),
                t: lp.t,
            });
        }
        lp.solve();
        lp.apply();
    }
    out
}

fn flat<const N: usize>(u: &[Vector4<f64>; N]) -> Vec<f64> {
    u.iter().flat_map(|v| v.iter().copied()).collect()
}

fn unflat<const N: usize>(u: &[f64]) -> [Vector4<f64>; N] {
    core::array::from_fn(|k| Vector4::from_fn(|i, _| u[4 * k + i]))
}

/// PANOC on our cost and gradient, from `warm`, with an iteration cap or a
/// time budget. Returns (cost, iterations, wall time).
fn panoc_run<const N: usize>(
    base: &NmpcSolver<f64, N>,
    warm: &[Vector4<f64>; N],
    max_iter: usize,
    budget: Option<Duration>,
) -> (f64, usize, Duration) {
    let ev = RefCell::new(base.clone());
    let (lo, hi) = base.bounds();
    let lo: Vec<f64> = (0..N).flat_map(|_| lo.iter().copied()).collect();
    let hi: Vec<f64> = (0..N).flat_map(|_| hi.iter().copied()).collect();
    let bounds = Rectangle::new(Some(&lo), Some(&hi));
    let f = |u: &[f64], c: &mut f64| -> Result<(), SolverError> {
        *c = ev
            .borrow_mut()
            .cost_and_gradient(&unflat::<N>(u), None)
            .map_err(|_| SolverError::Cost("model"))?;
        Ok(())
    };
    let df = |u: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
        let mut gg = [Vector4::zeros(); N];
        ev.borrow_mut()
            .cost_and_gradient(&unflat::<N>(u), Some(&mut gg))
            .map_err(|_| SolverError::Cost("model"))?;
        g.copy_from_slice(&flat(&gg));
        Ok(())
    };
    let problem = Problem::new(&bounds, df, f);
    let mut cache = panoc::PANOCCache::new(4 * N, 1e-12, 10);
    let mut opt = panoc::PANOCOptimizer::new(problem, &mut cache).with_max_iter(max_iter.max(1));
    if let Some(b) = budget {
        opt = opt.with_max_duration(b);
    }
    let mut u = flat(warm);
    let t0 = Instant::now();
    let status = opt.solve(&mut u);
    let d = t0.elapsed();
    let iters = status.as_ref().map(|s| s.iterations()).unwrap_or(0);
    // Re-evaluate at the returned point (PANOC's reported cost is that of
    // its last forward-backward point).
    let j = base
        .clone()
        .cost_and_gradient(&unflat::<N>(&u), None)
        .unwrap_or(f64::INFINITY);
    (j, iters, d)
}

/// Our solver on a snapshot: (cost, wall time, report).
fn ours<const N: usize>(
    base: &NmpcSolver<f64, N>,
    s: &Snapshot<N>,
    refs: &[Reference<f64>; N],
) -> (f64, Duration) {
    let mut best = Duration::MAX;
    let mut j = 0.0;
    for _ in 0..20 {
        let mut sv = base.clone();
        sv.set_inputs(&s.warm);
        let t0 = Instant::now();
        let r = sv.solve(&s.x, refs).expect("solve");
        best = best.min(t0.elapsed());
        j = r.cost_after;
    }
    (j, best)
}

fn converged<const N: usize>(s: &Snapshot<N>, refs: &[Reference<f64>; N]) -> f64 {
    let params = Params::<f64>::belkheiri2012();
    let mut best = f64::INFINITY;
    for (method, iters) in [(Method::Fista, 4000), (Method::TwoMetric, 1000)] {
        let cfg = NmpcConfig {
            method,
            max_iterations: iters,
            tolerance: 1e-10,
            ..NmpcConfig::standard(&params)
        };
        let mut sv = NmpcSolver::<f64, N>::new(&params, &cfg).expect("solver");
        sv.set_inputs(&s.warm);
        best = best.min(sv.solve(&s.x, refs).expect("solve").cost_after);
    }
    best
}

fn panoc_comparison(c: &mut Criterion) {
    const N: usize = 20;
    let params = Params::<f64>::belkheiri2012();
    let base = NmpcSolver::<f64, N>::new(&params, &NmpcConfig::standard(&params)).expect("solver");
    let refs = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0); N];
    let snaps = record::<N>(&[0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0]);
    eprintln!("\nPANOC comparison, standard problem, N = {N}, f64 (times: best of 20 runs)");
    eprintln!(
        "{:>5} {:>10} {:>10} {:>9} | {:>12} {:>8} | {:>10} {:>10} | {:>9}",
        "t", "J*", "ours J", "ours us", "PANOC J@=t", "gap %", "PANOC it", "PANOC us", "ratio"
    );
    let mut eq_iters = Vec::new();
    for s in &snaps {
        let mut pb = base.clone();
        pb.set_problem(&s.x, &refs).expect("problem");
        let jstar = converged(s, &refs);
        let (j, t_ours) = ours(&base, s, &refs);
        // Equal wall time: PANOC with our time as its budget.
        let (jp, _, _) = panoc_run(&pb, &s.warm, 100_000, Some(t_ours));
        // Equal suboptimality: fewest PANOC iterations reaching our cost.
        let mut k = 1;
        let mut found = None;
        while k <= 4000 {
            let (jk, _, _) = panoc_run(&pb, &s.warm, k, None);
            // Our cost, with the rounding of a converged solve allowed.
            if jk <= j + 1e-9 * (1.0 + j.abs()) {
                let mut tbest = Duration::MAX;
                for _ in 0..10 {
                    tbest = tbest.min(panoc_run(&pb, &s.warm, k, None).2);
                }
                found = Some((k, tbest));
                break;
            }
            k += if k < 20 { 1 } else { k / 10 };
        }
        let (kit, tp) = found.unwrap_or((0, Duration::ZERO));
        eq_iters.push((s.t, kit));
        let gap = 100.0 * (jp / jstar - 1.0);
        let (it_s, tp_s, ratio_s) = if kit > 0 {
            (
                format!("{kit}"),
                format!("{:.1}", tp.as_secs_f64() * 1e6),
                format!("{:.2}", tp.as_secs_f64() / t_ours.as_secs_f64()),
            )
        } else {
            ("none<=4000".into(), "-".into(), "-".into())
        };
        eprintln!(
            "{:5.2} {:10.4} {:10.4} {:9.1} | {:12.4} {:8.2} | {:>10} {:>10} | {:>9}",
            s.t,
            jstar,
            j,
            t_ours.as_secs_f64() * 1e6,
            jp,
            gap,
            it_s,
            tp_s,
            ratio_s
        );
    }
    // Timed, side by side: ours at the default cap and PANOC at the
    // iteration count that reaches the same cost, on the t = 1 s problem.
    let s = snaps[2];
    let kit = eq_iters[2].1.max(1);
    let mut pb = base.clone();
    pb.set_problem(&s.x, &refs).expect("problem");
    let mut g = c.benchmark_group("standard_t1s");
    g.bench_function("nmpc_default_cap", |b| {
        b.iter_batched(
            || {
                let mut sv = base.clone();
                sv.set_inputs(&s.warm);
                sv
            },
            |mut sv| black_box(sv.solve(&s.x, &refs).expect("solve")),
            criterion::BatchSize::SmallInput,
        )
    });
    // PANOC's own solve time only (problem set-up and caches excluded).
    g.bench_function(format!("panoc_{kit}_iterations_same_cost"), |b| {
        b.iter_custom(|iters| {
            (0..iters)
                .map(|_| panoc_run(&pb, &s.warm, kit, None).2)
                .sum::<Duration>()
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_rti::<f64, 10>(c, "f64/N=10");
    bench_rti::<f64, 20>(c, "f64/N=20");
    bench_rti::<f64, 40>(c, "f64/N=40");
    bench_rti::<f32, 20>(c, "f32/N=20");
    bench_solve::<f64, 10>(c, "nmpc_solve/f64/N=10");
    bench_solve::<f64, 20>(c, "nmpc_solve/f64/N=20");
    bench_solve::<f64, 40>(c, "nmpc_solve/f64/N=40");
    bench_solve::<f32, 10>(c, "nmpc_solve/f32/N=10");
    bench_solve::<f32, 20>(c, "nmpc_solve/f32/N=20");
    bench_solve::<f32, 40>(c, "nmpc_solve/f32/N=40");
    panoc_comparison(c);
}

criterion_group!(nmpc, benches);
criterion_main!(nmpc);
