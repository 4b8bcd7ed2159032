//! Unit tests of the RTI solver: the RK4 step Jacobians against central
//! differences, the Riccati QP against a dense solve of the same QP, the
//! SQP fixed point against the gradient solver's optimum, bad input.

use super::super::tests::{converged_cost, random_state, standard_problem};
use super::*;
use crate::allocation::Allocator;
use crate::controller::Controller;
use crate::nmpc::{HoldReference, NmpcSolver};
use nalgebra::{Matrix4, SMatrix, SVector, Vector3};
use quad_model::scalar::c;
use quad_model::{linearize, plant_step};
use quad_testkit::rng::Rng;
use std::string::String;
use std::vec::Vec;
use std::{format, println};

/// Every airframe and decision mode the tests cover, with a wind so that
/// the drag terms are exercised.
fn problems() -> [(Params<f64>, NmpcConfig<f64>); 4] {
    let mk = |params: Params<f64>, rotors: bool| {
        let mut cfg = NmpcConfig::standard(&params);
        cfg.disturbance.wind = Vector3::new(0.7, -0.4, 0.3);
        if rotors {
            cfg = cfg.to_rotor_speeds(&params).unwrap();
        }
        (params, cfg)
    };
    [
        mk(Params::belkheiri2012_with_drag(), false),
        mk(Params::belkheiri2012_with_drag(), true),
        mk(Params::beniak2016_hoverable(), false),
        mk(Params::beniak2016_hoverable(), true),
    ]
}

fn random_input(rng: &mut Rng, hover: &Vector4<f64>) -> Vector4<f64> {
    Vector4::from_fn(|i, _| hover[i] * rng.range(0.5, 1.5) + rng.range(-0.1, 0.1))
}

#[test]
fn model_jacobian_has_the_block_pattern() {
    // `model_mul` skips the blocks that are zero here; a model term that
    // fills one must fail this test rather than be dropped.
    let mut rng = Rng::new(5);
    for (params, cfg) in problems() {
        let s = RtiSolver::<f64, 4>::new(&params, &cfg, &RtiOptions::default()).unwrap();
        for _ in 0..50 {
            let x = random_state(&mut rng, 1.2);
            let u = random_input(&mut rng, &s.prob.hover);
            let (_, _, input) = s.prob.input(&u);
            let a = linearize(&params, &x, &input, &cfg.disturbance).unwrap().a;
            let m = SMatrix::<f64, 12, 12>::from_fn(|_, _| rng.range(-1.0, 1.0));
            let fast = super::super::sensitivity::model_mul(&a, &m);
            let err = (fast - a * m).amax();
            assert!(err < 1e-12 * (1.0 + (a * m).amax()), "{err:e}");
        }
    }
}

#[test]
fn step_jacobians_match_central_differences() {
    let mut rng = Rng::new(17);
    let mut worst: f64 = 0.0;
    for (params, cfg) in problems() {
        let s = RtiSolver::<f64, 4>::new(&params, &cfg, &RtiOptions::default()).unwrap();
        let prob = &s.prob;
        for _ in 0..20 {
            let x = random_state(&mut rng, 1.0).to_vector();
            let u = random_input(&mut rng, &prob.hover);
            let j = prob.step_jacobians(&x, &u).unwrap();
            assert_eq!(j.next, prob.step(&x, &u).unwrap());
            // The structured Riccati products against the dense ones.
            let m = SMatrix::<f64, 12, 12>::from_fn(|_, _| rng.range(-1.0, 1.0));
            let m = m + m.transpose();
            let sens = &super::super::sensitivity::congruence;
            let dense = j.phi_x.tr_mul(&(m * j.phi_x));
            let e1 = (sens(&m, &j.phi_x) - dense).amax();
            let b = SMatrix::<f64, 12, 4>::from_fn(|_, _| rng.range(-1.0, 1.0));
            let e2 =
                (super::super::sensitivity::phi_tr_mul(&j.phi_x, &b) - j.phi_x.tr_mul(&b)).amax();
            assert!(e1.max(e2) < 1e-12 * (1.0 + dense.amax()), "{e1:e} {e2:e}");
            for i in 0..16 {
                let (hstep, plus, minus) = if i < 12 {
                    let h = 1e-6 * (1.0 + x[i].abs());
                    let mut xp = x;
                    let mut xm = x;
                    xp[i] += h;
                    xm[i] -= h;
                    (h, prob.step(&xp, &u).unwrap(), prob.step(&xm, &u).unwrap())
                } else {
                    let h = 1e-6 * (1.0 + u[i - 12].abs());
                    let mut up = u;
                    let mut um = u;
                    up[i - 12] += h;
                    um[i - 12] -= h;
                    (h, prob.step(&x, &up).unwrap(), prob.step(&x, &um).unwrap())
                };
                let fd = (plus - minus) / (2.0 * hstep);
                let an: SVector<f64, 12> = if i < 12 {
                    j.phi_x.column(i).into()
                } else {
                    j.phi_u.column(i - 12).into()
                };
                let err = (fd - an).amax() / (1.0 + an.amax());
                worst = worst.max(err);
            }
        }
    }
    println!("RK4 step Jacobians vs central differences: worst relative error {worst:.2e}");
    assert!(worst < 1e-7, "{worst:e}");
}

/// The condensed QP `q(du) = du' H du + 2 f' du + const` of `data` for
/// `dx0`, built densely: `dx_{k+1} = S_k du + t_k`.
fn condensed<const N: usize, const M: usize>(
    data: &qp::QpData<f64, N>,
    dx0: &SVector<f64, 12>,
) -> (SMatrix<f64, M, M>, SVector<f64, M>) {
    assert_eq!(M, 4 * N);
    let mut h = SMatrix::<f64, M, M>::zeros();
    let mut f = SVector::<f64, M>::zeros();
    let mut s = SMatrix::<f64, 12, M>::zeros();
    let mut t = *dx0;
    for k in 0..N {
        h.fixed_view_mut::<4, 4>(4 * k, 4 * k).copy_from(&data.r[k]);
        f.fixed_rows_mut::<4>(4 * k).copy_from(&data.rv[k]);
        let mut e = SMatrix::<f64, 12, M>::zeros();
        e.fixed_view_mut::<12, 4>(0, 4 * k).copy_from(&data.b[k]);
        s = data.a[k] * s + e;
        t = data.a[k] * t + data.c[k];
        let w = data.w_mat(k);
        h += s.transpose() * w * s;
        f += s.transpose() * (w * t + data.wv[k]);
    }
    (h, f)
}

/// Solves the QP of the standard problem (N = 6) at a random trajectory
/// with the box shrunk by `shrink` by the Riccati projected Newton method
/// and checks it against the dense condensed QP: the KKT conditions
/// (free gradient zero, held multipliers of the right sign, box) and the
/// dense solve of the same face. Returns the worst relative error.
fn riccati_against_dense(rng: &mut Rng, shrink: f64) -> (f64, u32, bool) {
    const N: usize = 6;
    const M: usize = 24;
    let (params, cfg) = problems()[0];
    let mut s = RtiSolver::<f64, N>::new(&params, &cfg, &RtiOptions::default()).unwrap();
    let refs = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.5); N];
    s.set_references(&refs).unwrap();
    let x0 = random_state(rng, 0.6);
    let mut u = [s.prob.hover; N];
    for uk in u.iter_mut() {
        *uk = random_input(rng, &s.prob.hover);
    }
    s.set_inputs(&x0, &u).unwrap();
    // Perturbed states: defects in the QP.
    for k in 1..N {
        for i in 0..12 {
            s.xs[k][i] += rng.range(-0.05, 0.05);
        }
    }
    s.prepare().unwrap();
    let q = &mut s.qp;
    for k in 0..N {
        q.data.lo[k] *= shrink;
        q.data.hi[k] *= shrink;
    }
    let dx0 = SVector::<f64, 12>::from_fn(|_, _| rng.range(-0.1, 0.1));
    let mut rep = QpReport::default();
    q.held = [[false; 4]; N];
    q.invalidate();
    q.prepare(&mut rep).unwrap();
    q.solve(&dx0, 50, 30, 1e-4, &mut rep).unwrap();
    let (h, f) = condensed::<N, M>(&q.data, &dx0);
    let du = SVector::<f64, M>::from_fn(|i, _| q.du[i / 4][i % 4]);
    let g = h * du + f;
    let scale = f.amax() + (h * du).amax();
    let mut worst: f64 = 0.0;
    let mut free = [true; M];
    for i in 0..M {
        let (lo, hi) = (q.data.lo[i / 4][i % 4], q.data.hi[i / 4][i % 4]);
        assert!(lo <= du[i] && du[i] <= hi);
        if du[i] <= lo {
            free[i] = false;
            worst = worst.max((-g[i]).max(0.0) / scale);
        } else if du[i] >= hi {
            free[i] = false;
            worst = worst.max(g[i].max(0.0) / scale);
        } else {
            worst = worst.max(g[i].abs() / scale);
        }
    }
    // Dense solve of the face: free rows of H du = -f, held entries fixed.
    let mut hf = h;
    let mut rhs = -f;
    for i in 0..M {
        if !free[i] {
            hf.row_mut(i).fill(0.0);
            hf[(i, i)] = 1.0;
            rhs[i] = du[i];
        }
    }
    let dense = hf.lu().solve(&rhs).unwrap();
    let err = (dense - du).amax() / (1.0 + du.amax());
    worst = worst.max(err);
    (worst, rep.iterations, rep.converged)
}

#[test]
fn riccati_qp_matches_the_dense_solve() {
    let mut rng = Rng::new(3);
    let mut worst: f64 = 0.0;
    let mut held_cases = 0;
    for shrink in [1.0, 0.2, 0.05, 0.01] {
        for _ in 0..10 {
            let (e, iters, converged) = riccati_against_dense(&mut rng, shrink);
            assert!(
                converged,
                "shrink {shrink}: not certified after {iters} iterations"
            );
            held_cases += usize::from(iters > 1);
            worst = worst.max(e);
        }
    }
    println!("Riccati QP vs dense: worst relative KKT/solution error {worst:.2e}");
    assert!(held_cases > 10, "the box must bind in most shrunk cases");
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn rti_converges_to_the_gradient_optimum() {
    let (params, cfg, refs) = standard_problem();
    let x0 = State::default();
    let (best, best_u) = converged_cost(&params, &cfg, &x0, &refs, &[[cfg_hover(&params); 20]]);
    let mut s = RtiSolver::<f64, 20>::new(&params, &cfg, &RtiOptions::default()).unwrap();
    let mut last = f64::NAN;
    for it in 0..30 {
        let rep = s.solve(&x0, &refs).unwrap();
        last = s.simulated_cost().unwrap();
        if it < 6 || it == 29 {
            println!(
                "RTI iteration {it}: cost {last:.10}, defect {:.1e}, step {:.1e}, QP iterations {}",
                rep.defect, rep.step, rep.qp.iterations
            );
        }
    }
    let rel = (last - best) / best;
    let du = s
        .inputs()
        .iter()
        .zip(best_u.iter())
        .map(|(a, b)| (a - b).amax())
        .fold(0.0, f64::max);
    // First-order optimality of the RTI fixed point for the single-shooting
    // problem, by the gradient solver's exact adjoint: the projected
    // gradient, relative to the gradient at hover.
    let mut g = NmpcSolver::<f64, 20>::new(&params, &cfg).unwrap();
    g.set_problem(&x0, &refs).unwrap();
    let mut grad = [Vector4::zeros(); 20];
    g.cost_and_gradient(&[cfg_hover(&params); 20], Some(&mut grad))
        .unwrap();
    let g0 = grad.iter().map(|v| v.amax()).fold(0.0, f64::max);
    g.cost_and_gradient(s.inputs(), Some(&mut grad)).unwrap();
    let (lo, hi) = s.bounds();
    let mut pg: f64 = 0.0;
    for (u, gk) in s.inputs().iter().zip(grad.iter()) {
        for i in 0..4 {
            pg = pg.max((u[i] - (u[i] - gk[i]).clamp(lo[i], hi[i])).abs());
        }
    }
    println!(
        "RTI fixed point vs the gradient solver run to its tolerance: relative cost {rel:.2e} \
         (negative: RTI lower), inputs differ by {du:.2e}; projected gradient {:.2e} of the \
         gradient at hover",
        pg / g0
    );
    // The gradient solver stops at its tolerance short of the optimum; the
    // RTI fixed point must be at least as good and stationary.
    assert!(rel < 1e-9, "{rel:e}");
    assert!(pg / g0 < 1e-8, "{:e}", pg / g0);
    assert!(s.report().defect < 1e-9, "{:e}", s.report().defect);
}

fn cfg_hover(params: &Params<f64>) -> Vector4<f64> {
    NmpcSolver::<f64, 20>::new(params, &NmpcConfig::standard(params))
        .unwrap()
        .hover_input()
}

#[test]
fn inputs_stay_in_the_box_from_random_states() {
    let mut rng = Rng::new(8);
    for (params, cfg) in problems() {
        let mut s = RtiSolver::<f64, 10>::new(&params, &cfg, &RtiOptions::default()).unwrap();
        let (lo, hi) = s.bounds();
        for _ in 0..30 {
            let x0 = random_state(&mut rng, 1.0);
            let target = Vector3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), 2.0);
            let refs = [Reference::hover_at(target, rng.range(-3.0, 3.0)); 10];
            s.set_references(&refs).unwrap();
            if s.solve(&x0, &refs).is_ok() {
                let u = s.first_input();
                assert!((0..4).all(|i| lo[i] <= u[i] && u[i] <= hi[i]), "{u}");
            }
            s.advance(1.0);
        }
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let (params, cfg, refs) = standard_problem();
    let opts = RtiOptions::default();
    assert!(matches!(
        RtiSolver::<f64, 20>::new(
            &params,
            &cfg,
            &RtiOptions {
                qp_iterations: 0,
                ..opts
            }
        ),
        Err(ControlError::Config { .. })
    ));
    let mut s = RtiSolver::<f64, 20>::new(&params, &cfg, &opts).unwrap();
    let mut bad = State::default();
    bad.velocity.x = f64::NAN;
    assert!(matches!(
        s.solve(&bad, &refs),
        Err(ControlError::NonFinite { what: "state" })
    ));
    let mut r = refs;
    r[3].position.y = f64::INFINITY;
    assert!(matches!(
        s.solve(&State::default(), &r),
        Err(ControlError::NonFinite { what: "reference" })
    ));
    // Feedback without preparation.
    assert!(matches!(
        s.feedback(&State::default()),
        Err(ControlError::Config { .. })
    ));
    // Pitch at the Euler singularity: the model refuses the linearization.
    s.set_references(&refs).unwrap();
    let mut sing = State::default();
    sing.euler.y = core::f64::consts::FRAC_PI_2;
    s.initialize(&sing).unwrap();
    assert!(matches!(s.prepare(), Err(ControlError::Model(_))));
    // A QP that is not convex: negative input weight.
    s.initialize(&State::default()).unwrap();
    s.prepare().unwrap();
    s.qp.data.r[7] = -Matrix4::identity() * 1e3;
    s.qp.invalidate();
    let mut rep = QpReport::default();
    assert_eq!(
        s.qp.prepare(&mut rep),
        Err(QpError::NotPositiveDefinite { stage: 7 })
    );
    // Non-finite QP data.
    s.qp.data.c[4][2] = f64::NAN;
    assert_eq!(
        s.qp.data.check(),
        Err(QpError::NonFinite {
            what: "defect",
            stage: 4
        })
    );
    // The solver recovers from all of it.
    s.reset();
    let rep = s.solve(&State::default(), &refs).unwrap();
    assert!(rep.qp.converged);
    assert!(s.first_input().iter().all(|v| v.is_finite()));
}

#[test]
fn f32_builds_and_solves() {
    let params = Params::<f32>::belkheiri2012();
    let cfg = NmpcConfig::standard(&params);
    let mut s = RtiSolver::<f32, 10>::new(&params, &cfg, &RtiOptions::default()).unwrap();
    let refs = [Reference::hover_at(Vector3::new(1.0f32, 1.0, 1.0), 0.0); 10];
    let mut cost = f32::NAN;
    for _ in 0..10 {
        s.solve(&State::default(), &refs).unwrap();
        cost = s.simulated_cost().unwrap();
    }
    let (p64, c64, _) = standard_problem();
    let mut d = RtiSolver::<f64, 10>::new(&p64, &c64, &RtiOptions::default()).unwrap();
    let refs64 = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0); 10];
    let mut c = f64::NAN;
    for _ in 0..10 {
        d.solve(&State::default(), &refs64).unwrap();
        c = d.simulated_cost().unwrap();
    }
    let rel = (cost as f64 - c) / c;
    println!("f32 vs f64 RTI fixed point (N = 10): relative cost {rel:.2e}");
    assert!(rel.abs() < 1e-4, "{rel:e}");
}

#[test]
fn memory_is_fixed() {
    let n20 = core::mem::size_of::<RtiSolver<f64, 20>>();
    let n10 = core::mem::size_of::<RtiSolver<f32, 10>>();
    println!("size_of RtiSolver<f64, 20> = {n20} B, <f32, 10> = {n10} B");
    // Where the firmware's RTI NMPC (f32, N = 10) puts its RAM.
    println!(
        "f32, N = 10: RtiNmpc {} B = RtiSolver {} B (Qp {} B of which QpData {} B, \
         Problem {} B) + Allocator {} B + the rest",
        core::mem::size_of::<RtiNmpc<f32, 10, HoldReference>>(),
        n10,
        core::mem::size_of::<Qp<f32, 10>>(),
        core::mem::size_of::<qp::QpData<f32, 10>>(),
        core::mem::size_of::<Problem<f32, 10>>(),
        core::mem::size_of::<Allocator<f32>>(),
    );
    assert!(n20 < 96 * 1024, "{n20}");
}

/// The `Debug` text of every update's result (command or error) of `ctrl`
/// flying the self-test's hover recovery for `updates` updates at 100 Hz
/// (plant `plant_step` at 1 kHz, zero-order hold). `Debug` prints each
/// float with the shortest digits that round-trip, so equal texts are
/// bit-identical results.
fn flown<T: Real, C: Controller<T>>(
    params: &Params<T>,
    ctrl: &mut C,
    updates: usize,
) -> Vec<String> {
    let mut x = State::<T> {
        position: Vector3::new(T::one(), T::one(), T::one()),
        euler: Vector3::new(c(0.3), c(-0.3), c(0.8)),
        ..State::default()
    };
    let goal = Reference::hover_at(Vector3::new(T::zero(), T::zero(), c(2.0)), c(0.5));
    let mut w = params.hover().unwrap();
    let mut out = Vec::new();
    for i in 0..updates * 10 {
        let t = c::<T>(i as f64 * 1e-3);
        if i % 10 == 0 {
            let r = ctrl.update(t, &x, &goal);
            if let Ok(cmd) = &r {
                w = cmd.rotor_speeds;
            }
            out.push(format!("{r:?}"));
        }
        x = plant_step(params, &x, &w, &w, &Disturbance::none(), c(1e-3))
            .unwrap()
            .0;
    }
    out
}

/// The in-place path (`unconfigured` + `configure`) gives bit-identical
/// commands to the by-value `new`, in f64 (N = 20, both decision modes)
/// and in the firmware's f32, N = 10; so does a controller reconfigured
/// after it flew another configuration (every buffer `configure` does not
/// reset must be written before it is read).
#[test]
fn in_place_construction_matches_by_value() {
    let opts = RtiOptions::default();
    for (params, cfg) in problems() {
        let mut by_value = RtiNmpc::<f64, 20, _>::holding(&params, &cfg, &opts).unwrap();
        let want = flown(&params, &mut by_value, 150);
        assert!(want.iter().all(|r| r.starts_with("Ok(")), "{want:?}");

        let mut in_place = RtiNmpc::<f64, 20, _>::unconfigured(&params, HoldReference);
        assert!(!in_place.is_configured());
        in_place.configure(&params, &cfg, &opts).unwrap();
        assert!(in_place.is_configured());
        assert_eq!(flown(&params, &mut in_place, 150), want);

        // Fly another problem (twice the state weight, a rate weight,
        // another step, fewer QP iterations), then reconfigure for this one.
        let mut other = cfg;
        other.q *= 2.0;
        other.dt = 0.04;
        other.rate = Matrix4::identity() * 0.01;
        let few = RtiOptions {
            qp_iterations: 2,
            ..opts
        };
        in_place.configure(&params, &other, &few).unwrap();
        flown(&params, &mut in_place, 40);
        in_place.configure(&params, &cfg, &opts).unwrap();
        assert_eq!(flown(&params, &mut in_place, 150), want);
    }

    let params = Params::<f32>::belkheiri2012();
    let cfg = NmpcConfig::standard(&params);
    let mut by_value = RtiNmpc::<f32, 10, _>::holding(&params, &cfg, &opts).unwrap();
    let want = flown(&params, &mut by_value, 300);
    let mut in_place = RtiNmpc::<f32, 10, _>::unconfigured(&params, HoldReference);
    in_place.configure(&params, &cfg, &opts).unwrap();
    assert_eq!(flown(&params, &mut in_place, 300), want);
}

/// A bad configuration through the in-place path: the typed error, no
/// panic, and the object as it was: unconfigured (every update and solve
/// refused with `ControlError::Config`) or, when it was configured, still
/// flying its previous configuration bit for bit.
#[test]
fn bad_config_in_place_is_typed_and_keeps_the_object_usable() {
    let (params, cfg, refs) = standard_problem();
    let opts = RtiOptions::default();
    let zero_qp = RtiOptions {
        qp_iterations: 0,
        ..opts
    };
    let mut bad_dt = cfg;
    bad_dt.dt = -0.05;
    let mut nan_q = cfg;
    nan_q.q[(3, 3)] = f64::NAN;
    let bad: [(NmpcConfig<f64>, RtiOptions); 3] = [(cfg, zero_qp), (bad_dt, opts), (nan_q, opts)];

    let mut s = RtiNmpc::<f64, 20, _>::unconfigured(&params, HoldReference);
    let goal = Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0);
    for (bc, bo) in &bad {
        let e = s.configure(&params, bc, bo).unwrap_err();
        assert!(
            matches!(
                e,
                ControlError::Config { .. } | ControlError::NonFinite { .. }
            ),
            "{e:?}"
        );
        assert!(!s.is_configured());
        assert!(matches!(
            s.update(0.0, &State::default(), &goal),
            Err(ControlError::Config { .. })
        ));
        let solver = s.solver_mut();
        assert!(matches!(
            solver.solve(&State::default(), &refs),
            Err(ControlError::Config { .. })
        ));
        assert!(matches!(solver.prepare(), Err(ControlError::Config { .. })));
        assert!(matches!(
            solver.feedback(&State::default()),
            Err(ControlError::Config { .. })
        ));
    }
    assert_eq!(
        s.configure(&params, &cfg, &zero_qp),
        Err(ControlError::Config {
            reason: "qp_iterations must be at least 1"
        })
    );
    assert_eq!(
        s.configure(&params, &bad_dt, &opts),
        Err(ControlError::Config {
            reason: "dt must be positive and finite"
        })
    );
    assert_eq!(
        s.configure(&params, &nan_q, &opts),
        Err(ControlError::NonFinite { what: "weights" })
    );

    // Still usable: a good configuration then flies as the by-value one.
    let mut fresh = RtiNmpc::<f64, 20, _>::holding(&params, &cfg, &opts).unwrap();
    let want = flown(&params, &mut fresh, 60);
    s.configure(&params, &cfg, &opts).unwrap();
    let mut twin = s.clone();
    assert_eq!(flown(&params, &mut s, 60), want);

    // A configured controller keeps flying its configuration after a
    // refused one, bit for bit like its untouched twin.
    let tail = flown(&params, &mut twin.clone(), 30);
    for (bc, bo) in &bad {
        assert!(twin.configure(&params, bc, bo).is_err());
        assert!(twin.is_configured());
    }
    assert_eq!(flown(&params, &mut twin, 30), tail);
}
