//! Tests of the NMPC: exact gradient, closed loop on the nonlinear plant,
//! soft limits, optimality, input limits under any input, memory.

extern crate std;

use super::*;
use crate::allocation::within_limits;
use crate::trajectory::{beniak_circle_smooth, Beniak, Setpoint};
use nalgebra::{Vector3, Vector4};
use quad_model::{plant_step, Disturbance, Params, State};
use std::{print, println};

/// xorshift64 (Marsaglia 2003): deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn random_state(rng: &mut Rng, tilt: f64) -> State<f64> {
    let mut s = State::default();
    for i in 0..3 {
        s.position[i] = rng.range(-1.0, 1.0);
        s.velocity[i] = rng.range(-1.0, 1.0);
        s.euler[i] = rng.range(-tilt, tilt);
        s.rates[i] = rng.range(-0.5, 0.5);
    }
    s
}

fn random_refs<const N: usize>(rng: &mut Rng) -> [Reference<f64>; N] {
    let mut r = [Reference::default(); N];
    let base = Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(0.0, 2.0),
    );
    let v = Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    let a = Vector3::new(
        rng.range(-2.0, 2.0),
        rng.range(-2.0, 2.0),
        rng.range(-1.0, 1.0),
    );
    for (k, rk) in r.iter_mut().enumerate() {
        let s = 0.05 * (k + 1) as f64;
        *rk = Reference::new(base + v * s, v, a, rng.range(-3.0, 3.0));
    }
    r
}

/// Central differences of the cost, entry by entry.
fn fd_gradient<const N: usize>(
    s: &mut NmpcSolver<f64, N>,
    u: &[Vector4<f64>; N],
) -> [Vector4<f64>; N] {
    let mut g = [Vector4::zeros(); N];
    for k in 0..N {
        for i in 0..4 {
            // Step relative to the scale of the variable (rotor speeds are
            // hundreds of rad/s, torques tenths of N m).
            let h = 1e-6 * (1.0 + u[k][i].abs());
            let mut up = *u;
            let mut dn = *u;
            up[k][i] += h;
            dn[k][i] -= h;
            let jp = s.cost_and_gradient(&up, None).unwrap();
            let jm = s.cost_and_gradient(&dn, None).unwrap();
            g[k][i] = (jp - jm) / (2.0 * h);
        }
    }
    g
}

#[test]
fn adjoint_gradient_matches_central_differences() {
    let mut rng = Rng(0x5eed);
    let mut worst: f64 = 0.0;
    for (frame, params) in [
        ("belkheiri+drag", Params::<f64>::belkheiri2012_with_drag()),
        ("beniak", Params::beniak2016_hoverable()),
    ] {
        for rotor_mode in [false, true] {
            let mut cfg = NmpcConfig::standard(&params);
            cfg.rate = Matrix4Diag::diag(0.3, 2.0, 2.0, 2.0);
            cfg.angle_limit = 0.15; // the random tilts cross it
            cfg.attitude = AttitudeReference::Flat;
            cfg.disturbance.wind = Vector3::new(1.0, -0.5, 0.2);
            if rotor_mode {
                cfg = cfg.to_rotor_speeds(&params).unwrap();
            }
            let mut s = NmpcSolver::<f64, 8>::new(&params, &cfg).unwrap();
            let (lo, hi) = s.bounds();
            for _ in 0..4 {
                let x0 = random_state(&mut rng, 0.4);
                let refs = random_refs::<8>(&mut rng);
                s.set_problem(&x0, &refs).unwrap();
                s.set_previous_input(&Vector4::from_fn(|i, _| rng.range(lo[i], hi[i])));
                let mut u = [Vector4::zeros(); 8];
                let h = s.hover_input();
                for uk in u.iter_mut() {
                    *uk = Vector4::from_fn(|i, _| {
                        h[i] + 0.3 * (hi[i] - lo[i]) * rng.range(-0.5, 0.5)
                    });
                }
                let mut g = [Vector4::zeros(); 8];
                s.cost_and_gradient(&u, Some(&mut g)).unwrap();
                let fd = fd_gradient(&mut s, &u);
                let num: f64 = (0..8).map(|k| (g[k] - fd[k]).norm_squared()).sum::<f64>();
                let den: f64 = (0..8).map(|k| fd[k].norm_squared()).sum::<f64>();
                let rel = (num / den).sqrt();
                worst = worst.max(rel);
                assert!(
                    rel < 1e-6,
                    "{frame} rotors={rotor_mode}: relative error {rel:e}"
                );
            }
        }
    }
    println!("adjoint vs central differences: worst relative error {worst:.2e}");
}

/// Diagonal 4x4 helper.
struct Matrix4Diag;
impl Matrix4Diag {
    fn diag(a: f64, b: f64, c: f64, d: f64) -> nalgebra::Matrix4<f64> {
        nalgebra::Matrix4::from_diagonal(&Vector4::new(a, b, c, d))
    }
}

/// Outcome of a closed-loop run.
#[derive(Debug, Default, Clone, Copy)]
struct Run {
    /// Largest position error after `settle` s, m.
    max_err: f64,
    /// Root-mean-square position error after `settle` s, m.
    rms_err: f64,
    /// Position error at the end, m.
    final_err: f64,
    /// Largest |roll| or |pitch| over the run, rad.
    max_angle: f64,
    /// Mean iterations per solve.
    mean_iters: f64,
    /// Solves that hit the cap.
    capped: u32,
    solves: u32,
}

/// Runs the nonlinear plant at 1 kHz (RK4 via `plant_step`) with the
/// controller at `1 / ctrl_dt` Hz, zero-order hold, rotor speeds checked
/// against the limits at every update.
fn closed_loop<H: Horizon<f64>, const N: usize>(
    params: &Params<f64>,
    ctrl: &mut Nmpc<f64, N, H>,
    x0: State<f64>,
    reference: impl Fn(f64) -> Reference<f64>,
    t_end: f64,
    ctrl_dt: f64,
    settle: f64,
) -> Run {
    let plant_dt = 1e-3;
    let per = (ctrl_dt / plant_dt).round() as usize;
    let steps = (t_end / plant_dt).round() as usize;
    let mut x = x0;
    let mut speeds = params.hover().unwrap_or(Vector4::zeros());
    let mut cmd = speeds;
    let mut run = Run::default();
    let (mut se, mut ne) = (0.0, 0usize);
    let mut iters = 0u64;
    for i in 0..=steps {
        let t = i as f64 * plant_dt;
        let r = reference(t);
        if i % per == 0 {
            let c = ctrl.update(t, &x, &r).expect("update");
            assert!(within_limits(params, &c.rotor_speeds), "{}", c.rotor_speeds);
            cmd = c.rotor_speeds;
            let rep = ctrl.report();
            iters += rep.iterations as u64;
            run.capped += rep.cap_hit as u32;
            run.solves += 1;
        }
        let e = (x.position - r.position).norm();
        if t >= settle {
            run.max_err = run.max_err.max(e);
            se += e * e;
            ne += 1;
        }
        run.final_err = e;
        run.max_angle = run.max_angle.max(x.euler[0].abs()).max(x.euler[1].abs());
        if i < steps {
            let (xn, wn) =
                plant_step(params, &x, &speeds, &cmd, &Disturbance::none(), plant_dt).unwrap();
            x = xn;
            speeds = wn;
        }
    }
    run.rms_err = (se / ne.max(1) as f64).sqrt();
    run.mean_iters = iters as f64 / run.solves.max(1) as f64;
    run
}

#[test]
fn explore_standard() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(1.0, 1.0, 1.0);
    for (acc, mem) in [
        (Method::Spg, 10),
        (Method::Fista, 1),
        (Method::TwoMetric, 1),
    ] {
        for cap in [5u32, 10, 20, 50, 500] {
            let mut cfg = NmpcConfig::standard(&params);
            cfg.max_iterations = cap;
            cfg.method = acc;
            cfg.memory = mem;
            print!("mem {mem} ");
            let mut ctrl =
                Nmpc::<f64, 20, _>::tracking(&params, &cfg, Setpoint::new(target, 0.0).unwrap())
                    .unwrap();
            let t0 = std::time::Instant::now();
            let run = closed_loop(
                &params,
                &mut ctrl,
                State::default(),
                |_| Reference::hover_at(target, 0.0),
                5.0,
                0.05,
                0.0,
            );
            println!(
                "{acc:?} cap {cap}: rms {:.5} final {:.2e} angle {:.3} iters {:.1} capped {} {:?}",
                run.rms_err,
                run.final_err,
                run.max_angle,
                run.mean_iters,
                run.capped,
                t0.elapsed()
            );
        }
    }
}

#[test]
fn explore_single() {
    let params = Params::<f64>::belkheiri2012();
    let target = Vector3::new(1.0, 1.0, 1.0);
    let mut cfg = NmpcConfig::standard(&params);
    cfg.max_iterations = 2000;
    cfg.tolerance = 0.0;
    let mut s = NmpcSolver::<f64, 20>::new(&params, &cfg).unwrap();
    println!("pf diag {:?}", s.terminal_weight().diagonal());
    let refs = [Reference::hover_at(target, 0.0); 20];
    let rep = s.solve(&State::default(), &refs).unwrap();
    println!("{rep:?}");
    println!("u0 {:?}", s.first_input());
    for (acc, mem) in [
        (Method::Spg, 10),
        (Method::Fista, 1),
        (Method::TwoMetric, 1),
    ] {
        for cap in [1u32, 5, 20, 100, 500, 2000, 5000] {
            let mut c2 = cfg;
            c2.max_iterations = cap;
            c2.method = acc;
            c2.memory = mem;
            print!("mem {mem} ");
            let mut s2 = NmpcSolver::<f64, 20>::new(&params, &c2).unwrap();
            let rep = s2.solve(&State::default(), &refs).unwrap();
            println!(
                "{acc:?} cap {cap}: J {:.4} -> {:.4} stop {:?} pg {:.2e} it {} evals {} grads {} step {:.3e}",
                rep.cost_before,
                rep.cost_after,
                rep.stop,
                rep.gradient_norm,
                rep.iterations,
                rep.cost_evaluations,
                rep.gradient_evaluations,
                rep.step
            );
        }
    }
}

#[test]
fn explore_timing() {
    use quad_model::{dynamics_wrench, linearize, Input};
    let params = Params::<f64>::belkheiri2012();
    let mut rng = Rng(3);
    let x = random_state(&mut rng, 0.3);
    let w = params.hover_wrench();
    let n = 200_000;
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for i in 0..n {
        let mut s = x;
        s.position[0] += i as f64 * 1e-9;
        acc += dynamics_wrench(&params, &s, &w, 0.0, &Disturbance::none()).unwrap()[3];
    }
    println!("dynamics {:?}/call {acc}", t0.elapsed() / n);
    let t0 = std::time::Instant::now();
    for i in 0..n {
        let mut s = x;
        s.position[0] += i as f64 * 1e-9;
        acc += linearize(
            &params,
            &s,
            &Input::Wrench {
                wrench: w,
                rotor_momentum: 0.0,
            },
            &Disturbance::none(),
        )
        .unwrap()
        .a[(3, 7)];
    }
    println!("linearize {:?}/call {acc}", t0.elapsed() / n);
    let cfg = NmpcConfig::standard(&params);
    let mut s = NmpcSolver::<f64, 20>::new(&params, &cfg).unwrap();
    let refs = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0); 20];
    s.set_problem(&x, &refs).unwrap();
    let u = [params.hover_wrench().to_vector(); 20];
    let mut g = [Vector4::zeros(); 20];
    let m = 2000;
    let t0 = std::time::Instant::now();
    for _ in 0..m {
        acc += s.cost_and_gradient(&u, None).unwrap();
    }
    println!("cost N=20 {:?}", t0.elapsed() / m);
    let t0 = std::time::Instant::now();
    for _ in 0..m {
        acc += s.cost_and_gradient(&u, Some(&mut g)).unwrap();
    }
    println!("cost+grad N=20 {:?} {acc}", t0.elapsed() / m);
}

#[test]
fn vjp_matches_model_jacobians() {
    use quad_model::{linearize, Input};
    let mut rng = Rng(99);
    let mut worst: f64 = 0.0;
    for params in [
        Params::<f64>::belkheiri2012_with_drag(),
        Params::beniak2016_hoverable(),
    ] {
        for rotor_mode in [false, true] {
            let mut cfg = NmpcConfig::standard(&params);
            cfg.disturbance.wind = Vector3::new(0.7, -0.4, 0.3);
            if rotor_mode {
                cfg = cfg.to_rotor_speeds(&params).unwrap();
            }
            let s = NmpcSolver::<f64, 4>::new(&params, &cfg).unwrap();
            let prob = &s.prob;
            for _ in 0..50 {
                let x = random_state(&mut rng, 1.2).to_vector();
                let g = nalgebra::SVector::<f64, 12>::from_fn(|_, _| rng.range(-1.0, 1.0));
                let h = prob.hover;
                let u = Vector4::from_fn(|i, _| h[i] * rng.range(0.5, 1.5) + rng.range(-0.1, 0.1));
                let (wrench, mom, input) = prob.input(&u);
                let rot = if rotor_mode { Some(&u) } else { None };
                let (gx, gu) = prob.stage_vjp(&x, &wrench, mom, rot, &g);
                let lin =
                    linearize(&params, &State::from_vector(&x), &input, &cfg.disturbance).unwrap();
                let ex = (gx - lin.a.tr_mul(&g)).amax() / (1.0 + lin.a.tr_mul(&g).amax());
                let eu = (gu - lin.b.tr_mul(&g)).amax() / (1.0 + lin.b.tr_mul(&g).amax());
                worst = worst.max(ex).max(eu);
                let _ = Input::Rotors(u);
            }
        }
    }
    println!("stage VJP vs linearize: worst relative error {worst:.2e}");
    assert!(worst < 1e-12, "{worst:e}");
}
