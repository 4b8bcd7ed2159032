use super::riccati::discrete_jacobians;
use super::*;
use crate::allocation::Allocator;
use nalgebra::Vector3;
use quad_model::{plant_step, Disturbance};

use crate::trajectory::Setpoint;

fn hoverable() -> Params<f64> {
    Params::beniak2016_hoverable()
}

/// The analytic Jacobians of one control period agree with central finite
/// differences of the plant map, gyroscopic term included.
#[test]
fn discrete_jacobians_match_finite_differences() {
    let p = hoverable();
    let alloc = Allocator::new(&p);
    let s = State {
        velocity: Vector3::new(0.8, -0.3, 0.5),
        euler: Vector3::new(0.2, -0.15, 0.7),
        rates: Vector3::new(1.5, -2.0, 0.8),
        ..State::default()
    };
    let u = Vector4::new(7.5, 0.05, -0.08, 0.01);
    let w = alloc.allocate(&Wrench::from_vector(&u)).unwrap();
    assert!(!w.limits.any());
    let (dt, sub) = (1e-3, 5);
    let map = |x: &SVector<f64, 12>, u: &Vector4<f64>| {
        let w = alloc
            .allocate(&Wrench::from_vector(u))
            .unwrap()
            .rotor_speeds;
        let mut st = State::from_vector(x);
        for _ in 0..sub {
            st = plant_step(&p, &st, &w, &w, &Disturbance::none(), dt)
                .unwrap()
                .0;
        }
        st.to_vector()
    };
    let x = s.to_vector();
    let (a, b) = discrete_jacobians(&p, &x, &w.rotor_speeds, &p.speed_min(), dt, sub).unwrap();
    for j in 0..12 {
        let e = 1e-6;
        let mut xp = x;
        let mut xm = x;
        xp[j] += e;
        xm[j] -= e;
        let col = (map(&xp, &u) - map(&xm, &u)) / (2.0 * e);
        let err = (col - a.column(j)).amax();
        assert!(err < 1e-6 * (1.0 + col.amax()), "A col {j}: {err}");
    }
    for j in 0..4 {
        let e = if j == 0 { 1e-5 } else { 1e-7 };
        let mut up = u;
        let mut um = u;
        up[j] += e;
        um[j] -= e;
        let col = (map(&x, &up) - map(&x, &um)) / (2.0 * e);
        let err = (col - b.column(j)).amax();
        assert!(
            err < 1e-5 * (1.0 + col.amax()),
            "B col {j}: {err} of {}",
            col.amax()
        );
    }
}

fn setpoint() -> Setpoint<f64> {
    Setpoint::new(Vector3::new(0.3, -0.2, 0.2), 0.3).unwrap()
}

#[test]
fn synthesis_decreases_the_functional_and_reproduces_it() {
    let p = hoverable();
    // A few iterations keep this quick in debug builds.
    let cfg = TvLqrConfig::new(&p).unwrap().with_max_iterations(4);
    let (mut c, rep) = TvLqr::synthesize(&p, &setpoint(), &State::default(), 1.5, &cfg).unwrap();
    let phi = rep.functional();
    assert!(phi.len() >= 2, "{rep:?}");
    assert!(phi.windows(2).all(|w| w[1] <= w[0]), "{phi:?}");
    assert!(phi[phi.len() - 1] < 0.9 * phi[0], "{phi:?}");
    assert_eq!(c.len(), 300);
    assert!((c.horizon() - 1.5).abs() < 1e-12);
    // Flying the controller on the same model reproduces the last run.
    let traj = setpoint();
    let mut m = crate::metrics::RunMetrics::new(cfg.weights);
    let mut x = State::default();
    let mut w = p.hover().unwrap();
    let mut ach = Vector4::zeros();
    let mut cmd = w;
    for j in 0..=1500 {
        let t = j as f64 * 1e-3;
        let r = traj.sample(t).unwrap();
        if j % 5 == 0 && j < 1500 {
            let out = c.update(t, &x, &r).unwrap();
            cmd = out.rotor_speeds;
            ach = out.achieved.to_vector();
        }
        m.push(1e-3, &x.to_vector(), &r, &ach).unwrap();
        if j < 1500 {
            let (x2, w2) = plant_step(&p, &x, &w, &cmd, &Disturbance::none(), 1e-3).unwrap();
            x = x2;
            w = w2;
        }
    }
    let s = m.summary().unwrap();
    let last = rep.last().phi;
    assert!((s.phi - last).abs() < 1e-9 * last, "{} vs {}", s.phi, last);
}

#[test]
fn bad_configuration_and_horizon_are_refused() {
    let p = hoverable();
    let cfg = TvLqrConfig::new(&p).unwrap();
    let sp = setpoint();
    let x0 = State::default();
    let run = |cfg: &TvLqrConfig, h: f64| TvLqr::synthesize(&p, &sp, &x0, h, cfg).map(|_| ());
    for h in [f64::NAN, f64::INFINITY, -1.0, 0.0, 0.005, 1e9] {
        assert!(
            matches!(run(&cfg, h), Err(ControlError::Config { .. })),
            "{h}"
        );
    }
    let mut fine = cfg;
    fine.plant_substeps = 10;
    assert!(matches!(
        run(&fine, 150.0),
        Err(ControlError::Config { .. })
    ));
    let mut bad = cfg;
    bad.control_period = 0.0;
    assert!(run(&bad, 1.0).is_err());
    let mut bad = cfg;
    bad.plant_substeps = 0;
    assert!(run(&bad, 1.0).is_err());
    let mut bad = cfg;
    bad.speed_margin = 0.5;
    assert!(run(&bad, 1.0).is_err());
    let mut bad = cfg;
    bad.regularization = -1.0;
    assert!(run(&bad, 1.0).is_err());
    let mut bad = cfg;
    bad.tolerance = f64::NAN;
    assert!(run(&bad, 1.0).is_err());
    let mut bad = cfg;
    bad.max_iterations = 100_000;
    assert!(run(&bad, 1.0).is_err());
    let singular = crate::metrics::MetricWeights::default()
        .with_control_offset(Vector4::zeros())
        .and_then(|w| {
            crate::metrics::MetricWeights::new(*w.q(), SMatrix::zeros(), Vector4::zeros())
        })
        .unwrap();
    assert!(run(&cfg.with_weights(singular), 1.0).is_err());
    let mut nan = x0;
    nan.position.x = f64::NAN;
    assert!(matches!(
        TvLqr::synthesize(&p, &sp, &nan, 1.0, &cfg),
        Err(ControlError::NonFinite { .. })
    ));
    // The published airframe cannot hover: the first guess refuses it.
    assert!(matches!(
        TvLqr::synthesize(&Params::beniak2016(), &sp, &x0, 1.0, &cfg),
        Err(ControlError::Model(_))
    ));
}

#[test]
fn controller_refuses_bad_input_and_stays_within_limits() {
    let p = hoverable();
    let mut cfg = TvLqrConfig::new(&p).unwrap();
    cfg.max_iterations = 1;
    let (mut c, _) = TvLqr::synthesize(&p, &setpoint(), &State::default(), 0.5, &cfg).unwrap();
    let r = Reference::default();
    let x = State::default();
    assert!(matches!(
        c.update(f64::NAN, &x, &r),
        Err(ControlError::NonFinite { .. })
    ));
    assert!(matches!(
        c.update(-0.1, &x, &r),
        Err(ControlError::Config { .. })
    ));
    assert!(matches!(
        c.update(0.6, &x, &r),
        Err(ControlError::Config { .. })
    ));
    assert!(c.update(0.5, &x, &r).is_ok());
    let mut bad = x;
    bad.rates.y = f64::INFINITY;
    assert!(c.update(0.1, &bad, &r).is_err());
    let mut rbad = r;
    rbad.yaw = f64::NAN;
    assert!(c.update(0.1, &x, &rbad).is_err());
    // Far off the plan: the gains ask for a lot; the speeds stay in limits.
    let mut far = x;
    far.position = Vector3::new(5.0, -4.0, 3.0);
    far.euler = Vector3::new(1.0, -1.0, 3.0);
    far.rates = Vector3::new(20.0, -20.0, 5.0);
    for &t in &[0.0, 0.0123, 0.25, 0.4999] {
        let cmd = c.update(t, &far, &r).unwrap();
        assert!(crate::allocation::within_limits(&p, &cmd.rotor_speeds));
    }
    assert_eq!(c.name(), "tvlqr");
    // Between grid points the schedule is interpolated: continuous in t.
    let a = c.update(0.1, &far, &r).unwrap().wrench.to_vector();
    let b = c.update(0.1 + 1e-7, &far, &r).unwrap().wrench.to_vector();
    assert!((a - b).amax() < 1e-3 * (1.0 + a.amax()));
}

#[test]
fn zero_iterations_replays_the_first_guess() {
    let p = hoverable();
    let mut cfg = TvLqrConfig::new(&p).unwrap();
    cfg.max_iterations = 0;
    let (c, rep) = TvLqr::synthesize(&p, &setpoint(), &State::default(), 0.5, &cfg).unwrap();
    assert_eq!(rep.accepted(), 0);
    assert_eq!(rep.iterations().len(), 1);
    assert_eq!(rep.stop(), StopReason::IterationCap);
    assert!(c.gain(0).unwrap().amax() == 0.0);
    assert!(c.nominal(99).is_some() && c.nominal(100).is_none());
}
