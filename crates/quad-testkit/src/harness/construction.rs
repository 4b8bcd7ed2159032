//! The `construction` target: controller designs on arbitrary airframes
//! with arbitrary weights, gains and configurations.
//!
//! An input is a pick of one design, a `params` case (the airframe and the
//! state the built controller is updated at, see [`ParamsCase`]), then the
//! design's own numbers. Every number left out is nominal, so a pick with
//! nothing after the airframe is the design the simulator registers (thesis
//! or Belkheiri weights, agile or published gains, the standard NMPC
//! problem). One design per input: designs are the slow part of the
//! controllers (CAREs, the NMPC's terminal weight, the time-varying LQR's
//! synthesis), and fuzzing them all on every input made it crawl.
//!
//! The contract checked: a design is built or refused with a typed error
//! (most fuzzed airframes cannot hover or give a CARE without a stabilizing
//! solution); a built controller's first command keeps the contract of
//! [`check_command`] as a leaf controller (the supervisor's as a
//! supervisor). The designs of issue 16 (LQIs, the disturbance observer,
//! the autopilot, the hover-thrust estimator, stability margins) also
//! check that a bad number is refused with the typed error that names it:
//! an integrator limit that is not positive, a bandwidth or limit of the
//! observer that is not positive and finite, autopilot rates that do not
//! divide, estimator parameters out of range, a bad controller rate or
//! motor time constant; and what a built one returns is finite (the
//! observer's estimate within its limits, the estimator's state within its
//! clamps, the margins in their ranges). The LQIs, the observed law and the
//! autopilot are updated twice (10 ms apart: the integrators, the
//! observer's step and the autopilot's held set point run).

use super::controllers::{check_command, drive, Role, Update, NMPC_STEPS};
use super::decode::Bytes;
use super::model::{check_params, message, ParamsCase};
use nalgebra::{SMatrix, Vector3};
use quad_control::autopilot::{Autopilot, AutopilotGains, AutopilotRates, OUTER_NOT_DIVISOR};
use quad_control::cascade::TiltLimits;
use quad_control::disturbance::{DisturbanceObserver, ObserverConfig};
use quad_control::feedback_linearization::{AxisWeights, FlLqr, FlLqrGains};
use quad_control::hover_thrust::{HoverThrustConfig, HoverThrustEstimator};
use quad_control::inverse_dynamics::{InverseDynamics, InverseDynamicsGains};
use quad_control::lqi::{augmented, DecentralizedLqi, Lqi, LqiWeights};
use quad_control::lqr::hover_linearization;
use quad_control::lqr::{DecentralizedLqr, Lqr, LqrWeights};
use quad_control::margins::{loop_margins, LoopModel, MarginError, MarginOptions, Margins};
use quad_control::nmpc::{
    AttitudeReference, HoldReference, Method, Nmpc, NmpcConfig, StepRule, Terminal,
};
use quad_control::observed::Observed;
use quad_control::setpoint::Level;
use quad_control::supervisor::{Supervisor, SwitchPolicy};
use quad_control::trajectory::Setpoint;
use quad_control::tvlqr::{TvLqr, TvLqrConfig};
use quad_control::{ControlError, Controller, Reference};
use quad_model::Params;

/// The designs, in the order a case picks them by (new ones at the end, so
/// that a corpus input's first byte below the old count still picks the
/// design it was written for).
pub const DESIGNS: [&str; 13] = [
    "lqr",
    "dlqr",
    "fl-lqr",
    "id",
    "nmpc",
    "supervisor",
    "tvlqr",
    "lqi",
    "dlqi",
    "observer",
    "autopilot",
    "hover-thrust",
    "margins",
];

/// Longest plan of the `tvlqr` design, in control periods: the synthesis
/// costs a plant rollout per iteration and backtrack, so the harness keeps
/// plans short (the library bounds them at `tvlqr::MAX_STEPS`; a longer
/// plan exercises no other code, only more of it).
pub const TVLQR_MAX_PERIODS: usize = 20;

/// The update a built controller answers: at the case's state, holding
/// hover at (0, 0, 1).
fn first_update(case: &ParamsCase) -> Update {
    Update {
        t: 0.0,
        state: case.state,
        reference: Reference::hover_at(Vector3::new(0.0, 0.0, 1.0), 0.0),
        scripted: Err(ControlError::Solver { reason: "unused" }),
    }
}

/// Checks a design's outcome: its error's message, or its first command.
fn check_built<C: Controller<f64>>(
    name: &str,
    p: &Params<f64>,
    case: &ParamsCase,
    built: Result<C, ControlError>,
    role: Role,
) {
    match built {
        Ok(mut c) => {
            let u = first_update(case);
            let r = c.update(u.t, &u.state, &u.reference);
            check_command(name, p, &u, &r, role);
        }
        Err(e) => {
            message(&e);
        }
    }
}

/// As [`check_built`] with a second update 10 ms after the first, at the
/// same state (what integrators, observers and held set points need to
/// run), checked as `role` by [`drive`].
fn check_built_twice<C: Controller<f64>>(
    name: &str,
    p: &Params<f64>,
    case: &ParamsCase,
    built: Result<C, ControlError>,
    role: Role,
) {
    match built {
        Ok(mut c) => {
            let first = first_update(case);
            let second = Update { t: 0.01, ..first };
            drive(name, p, &mut c, &[first, second], role);
        }
        Err(e) => {
            message(&e);
        }
    }
}

/// Whether `v` is finite and positive.
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Whether two reported values are the same number (NaN equal to NaN).
fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// Whether `e` is [`ControlError::Parameter`] naming `name` and `value`.
fn names(e: &ControlError, name: &str, value: f64) -> bool {
    matches!(e, ControlError::Parameter { name: n, value: v } if *n == name && same(*v, value))
}

/// Checks that a refused number is named with its value: `result` is
/// [`ControlError::Parameter`] naming the first of `fields` that is not
/// accepted by `ok`, or `Ok` when none is.
fn check_named<V>(what: &str, result: &Result<V, ControlError>, fields: &[(&str, f64, bool)]) {
    let bad = fields.iter().find(|(_, _, ok)| !ok);
    match (bad, result) {
        (None, Ok(_)) => {}
        (Some((name, value, _)), Err(e)) if names(e, name, *value) => {}
        (None, Err(e)) => panic!("{what}: good numbers refused: {e}"),
        (Some((name, value, _)), r) => panic!(
            "{what}: {name} = {value} should be refused by name, got {:?}",
            r.as_ref().err()
        ),
    }
}

/// The designs with their nominal numbers on `p` (each `params` input
/// built these before designs moved here; the property tests' way, where
/// a fuzz input builds one).
pub fn check_designs(p: &Params<f64>, case: &ParamsCase) {
    let leaf = Role::Leaf;
    check_built("lqr", p, case, Lqr::new(p, &LqrWeights::thesis()), leaf);
    check_built(
        "dlqr",
        p,
        case,
        DecentralizedLqr::new(p, &LqrWeights::belkheiri()),
        leaf,
    );
    let fl = FlLqrGains::agile().and_then(|g| FlLqr::new(p, &g));
    check_built("fl-lqr", p, case, fl, leaf);
    let id = InverseDynamics::new(p, &InverseDynamicsGains::published());
    check_built("id", p, case, id, leaf);
    let nmpc = Nmpc::<f64, NMPC_STEPS, HoldReference>::holding(p, &NmpcConfig::standard(p));
    check_built("nmpc", p, case, nmpc, leaf);
}

/// LQR weights: each diagonal entry of `base` varied, and sometimes one
/// off-diagonal pair of `Q` (symmetric) or one entry of `R` (not).
fn weights(b: &mut Bytes, base: LqrWeights<f64>) -> LqrWeights<f64> {
    let mut w = base;
    for i in 0..12 {
        w.q[(i, i)] = b.around(w.q[(i, i)]);
    }
    for i in 0..4 {
        w.r[(i, i)] = b.around(w.r[(i, i)]);
    }
    match b.byte() % 8 {
        6 => {
            let (i, j) = (b.choose(12), b.choose(12));
            let v = b.near(0.0, 1.0);
            w.q[(i, j)] = v;
            w.q[(j, i)] = v;
        }
        7 => {
            let (i, j) = (b.choose(4), b.choose(4));
            w.r[(i, j)] = b.near(w.r[(i, j)], 1.0);
        }
        _ => {}
    }
    w
}

/// Each number through [`Bytes::around`], in order.
fn vary<const K: usize>(b: &mut Bytes, numbers: [&mut f64; K]) {
    for x in numbers {
        *x = b.around(*x);
    }
}

fn tilt_limits(b: &mut Bytes, mut l: TiltLimits<f64>) -> TiltLimits<f64> {
    vary(b, [&mut l.max_tilt, &mut l.min_lift]);
    l
}

/// Feedback-linearization gains: a preset, or per-axis weights around the
/// agile ones; then the tilt limits.
fn fl_gains(b: &mut Bytes) -> Result<FlLqrGains<f64>, ControlError> {
    let mut g = match b.byte() % 4 {
        0 => FlLqrGains::agile(),
        1 => FlLqrGains::belkheiri(),
        2 => FlLqrGains::thesis(),
        _ => {
            let w: [AxisWeights<f64>; 6] = core::array::from_fn(|i| {
                let q_pos = if i < 3 { 10.0 } else { 1e4 };
                let q_vel = if i < 3 { 10.0 } else { 100.0 };
                AxisWeights {
                    q_pos: b.around(q_pos),
                    q_vel: b.around(q_vel),
                    r: b.around(1.0),
                }
            });
            FlLqrGains::from_weights(&w)
        }
    }?;
    g.limits = tilt_limits(b, g.limits);
    Ok(g)
}

fn id_gains(b: &mut Bytes) -> InverseDynamicsGains<f64> {
    let mut g = InverseDynamicsGains::published();
    vary(b, [&mut g.c1, &mut g.c2, &mut g.c3, &mut g.c4]);
    g.limits = tilt_limits(b, g.limits);
    g
}

fn diagonal<const N: usize>(b: &mut Bytes, m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let mut out = *m;
    for i in 0..N {
        out[(i, i)] = b.around(m[(i, i)]);
    }
    out
}

/// The standard NMPC problem with every setting varied (nominal: the
/// standard problem in wrench mode).
fn nmpc_config(b: &mut Bytes, p: &Params<f64>) -> Result<NmpcConfig<f64>, ControlError> {
    let mut c = NmpcConfig::standard(p);
    c.dt = b.around(c.dt);
    c.q = diagonal(b, &c.q);
    c.r = diagonal(b, &c.r);
    for i in 0..4 {
        c.rate[(i, i)] = b.near(c.rate[(i, i)], 2.0);
    }
    c.terminal = match b.byte() % 4 {
        0 | 1 => Terminal::Lqr,
        2 => Terminal::Stage,
        _ => Terminal::Matrix(diagonal(b, &c.q)),
    };
    vary(b, [&mut c.angle_limit, &mut c.angle_weight]);
    if b.flag() {
        c.attitude = AttitudeReference::Flat;
    }
    c.disturbance.wind = Vector3::from_fn(|_, _| b.near(0.0, 5.0));
    c.max_iterations = b.count(c.max_iterations, 64);
    c.max_backtracks = b.count(c.max_backtracks, 16);
    c.tolerance = b.around(c.tolerance);
    if b.flag() {
        c.step_rule = StepRule::Armijo;
    }
    c.method = [Method::TwoMetric, Method::Spg, Method::Fista][b.choose(3)];
    c.relinearize = !b.flag();
    c.memory = b.count(c.memory, 20);
    vary(b, [&mut c.armijo, &mut c.step_min, &mut c.step_max]);
    if b.byte() % 4 == 3 {
        c = c.to_rotor_speeds(p)?;
    }
    Ok(c)
}

fn envelope(b: &mut Bytes) -> SwitchPolicy<f64> {
    let mut e = SwitchPolicy::default();
    vary(b, [&mut e.max_tilt, &mut e.recover_tilt, &mut e.dwell]);
    e.return_to_primary = !b.flag();
    e.max_hold = b.around(e.max_hold);
    e
}

/// A short plan (2 to [`TVLQR_MAX_PERIODS`] control periods, one or two
/// iterations) from the case's state to `setpoint`, with the synthesis
/// settings varied.
fn tvlqr(
    b: &mut Bytes,
    p: &Params<f64>,
    case: &ParamsCase,
    setpoint: &Setpoint<f64>,
) -> Result<TvLqr, ControlError> {
    let mut cfg = TvLqrConfig::new(p)?;
    cfg.control_period = b.around(cfg.control_period);
    cfg.plant_substeps = b.count(5, 8) as usize;
    cfg.max_iterations = b.count(1, 2) as usize;
    cfg.max_backtracks = b.count(2, 6) as usize;
    cfg.regularization = b.around(cfg.regularization);
    cfg.max_regularization_increases = b.count(8, 16) as usize;
    cfg.speed_margin = b.around(cfg.speed_margin);
    cfg.tolerance = b.around(cfg.tolerance);
    let periods = 2 + b.choose(TVLQR_MAX_PERIODS - 1);
    let horizon = periods as f64 * cfg.control_period;
    TvLqr::synthesize(p, setpoint, &case.state, horizon, &cfg).map(|(c, _)| c)
}

/// LQI weights: the LQR part as [`weights`], then each integral weight and
/// limit varied (zero, negative, NaN and infinite limits among them).
fn lqi_weights(b: &mut Bytes, base: LqiWeights<f64>) -> LqiWeights<f64> {
    let mut w = base;
    w.lqr = weights(b, base.lqr);
    for i in 0..4 {
        w.integral[i] = b.around(w.integral[i]);
        w.integral_limit[i] = b.around(w.integral_limit[i]);
    }
    w
}

/// An LQI design: refused by [`LqiWeights::validate`] (before any CARE)
/// exactly when an integral weight is negative or not finite or a limit
/// is not positive and finite, with the [`ControlError::Parameter`] that
/// names the first such component (weights before limits) and its value.
fn check_lqi<C: Controller<f64>>(
    name: &str,
    p: &Params<f64>,
    case: &ParamsCase,
    w: &LqiWeights<f64>,
    built: Result<C, ControlError>,
) {
    const AXES: [&str; 4] = ["x", "y", "z", "psi"];
    let weight_names = AXES.map(|a| format!("integral.{a}"));
    let limit_names = AXES.map(|a| format!("integral_limit.{a}"));
    let weights = weight_names
        .iter()
        .zip(w.integral.iter())
        .map(|(n, &q)| (n.as_str(), q, q.is_finite() && q >= 0.0));
    let limits = limit_names
        .iter()
        .zip(w.integral_limit.iter())
        .map(|(n, &l)| (n.as_str(), l, positive(l)));
    let fields: Vec<(&str, f64, bool)> = weights.chain(limits).collect();
    let v = w.validate();
    check_named(&format!("{name} weights"), &v, &fields);
    if let Err(e) = v {
        assert!(
            matches!(built.as_ref().err(), Some(b) if format!("{b:?}") == format!("{e:?}")),
            "{name}: not refused first"
        );
    }
    check_built_twice(name, p, case, built, Role::Leaf);
}

/// The standard observer configuration with every field varied.
fn observer_config(b: &mut Bytes, p: &Params<f64>) -> ObserverConfig<f64> {
    let mut c = ObserverConfig::standard(p);
    vary(
        b,
        [
            &mut c.force_bandwidth,
            &mut c.torque_bandwidth,
            &mut c.max_force,
            &mut c.max_torque,
        ],
    );
    c
}

/// The observer: its configuration refused by name, or one step of an
/// arbitrary length to a state whose velocity and rates moved, whose
/// estimate is finite and within the limits (or refused, leaving the
/// estimate as it was); then inverse dynamics under it, updated twice.
fn check_observer(b: &mut Bytes, p: &Params<f64>, case: &ParamsCase) {
    let cfg = observer_config(b, p);
    let built = DisturbanceObserver::new(p, &cfg);
    check_named(
        "observer",
        &built,
        &[
            (
                "force_bandwidth",
                cfg.force_bandwidth,
                positive(cfg.force_bandwidth),
            ),
            (
                "torque_bandwidth",
                cfg.torque_bandwidth,
                positive(cfg.torque_bandwidth),
            ),
            ("max_force", cfg.max_force, positive(cfg.max_force)),
            ("max_torque", cfg.max_torque, positive(cfg.max_torque)),
        ],
    );
    if let Ok(mut obs) = built {
        let dt = b.around(0.01);
        let mut to = case.state;
        to.velocity += Vector3::from_fn(|_, _| b.near(0.0, 0.1));
        to.rates += Vector3::from_fn(|_, _| b.near(0.0, 0.5));
        let before = obs.estimate();
        match obs.update(dt, &case.state, &to, &case.wrench, case.momentum) {
            Ok(d) => {
                assert_eq!(d, obs.estimate(), "observer: returned estimate");
                let within = |v: &Vector3<f64>, max: f64| {
                    v.iter().all(|x| x.is_finite()) && v.norm() <= max * (1.0 + 1e-12)
                };
                assert!(
                    within(&d.force, cfg.max_force) && within(&d.torque, cfg.max_torque),
                    "observer: estimate {d:?} beyond the limits of {cfg:?}"
                );
                assert_eq!(d.wind, Vector3::zeros());
            }
            Err(e) => {
                message(&e);
                if !(dt > 0.0) && dt.is_finite() {
                    assert!(names(&e, "dt", dt), "observer: dt = {dt} refused as {e:?}");
                }
                assert_eq!(obs.estimate(), before, "observer: estimate changed on {e}");
            }
        }
    }
    let id = InverseDynamics::new(p, &InverseDynamicsGains::published());
    let observed = id.and_then(|id| Observed::new(p, &cfg, id));
    check_built_twice("observer", p, case, observed, Role::Leaf);
}

/// Autopilot rates: from two rates through [`AutopilotRates::new`] (which
/// must refuse any pair that does not divide, and give the divisor of a
/// pair that does), or the struct written directly, whose rate loop
/// [`Autopilot::new`] checks.
fn autopilot_rates(b: &mut Bytes) -> Result<AutopilotRates<f64>, ControlError> {
    if b.byte() % 4 == 3 {
        return Ok(AutopilotRates {
            inner: b.around(1000.0),
            outer_every: b.count(10, 20),
        });
    }
    let (inner, outer) = (b.around(1000.0), b.around(100.0));
    let r = AutopilotRates::new(inner, outer);
    match &r {
        Ok(rates) => {
            let n = inner / outer;
            let k = f64::from(rates.outer_every);
            assert!(
                positive(inner) && positive(outer) && rates.inner == inner,
                "autopilot rates {inner}, {outer} accepted"
            );
            assert!(
                rates.outer_every >= 1 && (n - k).abs() <= 1e-9 * n,
                "autopilot rates: {inner} / {outer} = {n} accepted as {k} periods"
            );
        }
        Err(e) => {
            // Refused naming the first bad rate, else (refused all the
            // same) the outer rate as not dividing the rate-loop rate.
            let fields = [
                ("inner", inner, positive(inner)),
                ("outer", outer, positive(outer)),
                (OUTER_NOT_DIVISOR, outer, false),
            ];
            check_named("autopilot rates", &r, &fields);
            message(e);
        }
    }
    r
}

/// PX4's autopilot gains with every number varied.
fn autopilot_gains(b: &mut Bytes) -> AutopilotGains<f64> {
    let mut g = AutopilotGains::px4();
    for i in 0..3 {
        let r = &mut g.rate;
        vary(
            b,
            [
                &mut r.kp[i],
                &mut r.ki[i],
                &mut r.kd[i],
                &mut r.integral_limit[i],
            ],
        );
        let a = &mut g.attitude;
        vary(b, [&mut a.kp[i], &mut a.max_rate[i]]);
    }
    vary(
        b,
        [&mut g.rate.derivative_cutoff, &mut g.attitude.yaw_weight],
    );
    g
}

/// Inverse dynamics through an autopilot at any level, rates and gains.
fn check_autopilot(b: &mut Bytes, p: &Params<f64>, case: &ParamsCase) {
    let level = Level::ALL[b.choose(Level::ALL.len())];
    let built = autopilot_rates(b).and_then(|rates| {
        let gains = autopilot_gains(b);
        let id = InverseDynamics::new(p, &InverseDynamicsGains::published())?;
        let ap = Autopilot::new(p, id, level, &gains, &rates);
        if !(positive(rates.inner) && rates.outer_every >= 1) {
            assert!(ap.is_err(), "autopilot built with {rates:?}");
        }
        ap
    });
    check_built_twice("autopilot", p, case, built, Role::Held);
}

/// The hover-thrust estimator: PX4's normalized defaults or the ones in
/// newtons for `p`, every number varied; refused by name, or a few
/// predictions and fusions of arbitrary numbers that keep its state finite
/// and within its clamps (or are refused and change nothing).
fn check_hover_thrust(b: &mut Bytes, p: &Params<f64>) {
    let mut c = if b.flag() {
        HoverThrustConfig::newtons(p)
    } else {
        HoverThrustConfig::normalized()
    };
    let nominal = c.initial;
    vary(
        b,
        [
            &mut c.initial,
            &mut c.initial_std,
            &mut c.process_noise_std,
            &mut c.accel_var,
            &mut c.gate,
            &mut c.min,
            &mut c.max,
            &mut c.gravity,
            &mut c.unit,
        ],
    );
    let built = HoverThrustEstimator::new(&c);
    check_named(
        "hover-thrust",
        &built,
        &[
            ("initial_std", c.initial_std, positive(c.initial_std)),
            (
                "process_noise_std",
                c.process_noise_std,
                positive(c.process_noise_std),
            ),
            ("accel_var", c.accel_var, positive(c.accel_var)),
            ("gate", c.gate, positive(c.gate)),
            ("min", c.min, positive(c.min)),
            ("gravity", c.gravity, positive(c.gravity)),
            ("unit", c.unit, positive(c.unit)),
            (
                "initial_std",
                c.initial_std,
                (c.initial_std * c.initial_std).is_finite(),
            ),
            (
                "process_noise_std",
                c.process_noise_std,
                (c.process_noise_std * c.process_noise_std).is_finite(),
            ),
            ("gate", c.gate, positive(c.gate * c.gate)),
            ("unit", c.unit, (c.unit * c.unit).is_finite()),
            ("max", c.max, c.max.is_finite() && c.max > c.min),
            (
                "initial",
                c.initial,
                c.initial >= c.min && c.initial <= c.max,
            ),
        ],
    );
    let Ok(mut h) = built else { return };
    for _ in 0..3 {
        let before = h;
        let dt = b.around(0.01);
        match h.predict(dt) {
            Ok(()) => {
                assert!(positive(dt), "hover-thrust: predicted over {dt}");
                assert!(h.variance().is_finite(), "hover-thrust: {h:?} after {dt} s");
            }
            Err(e) => {
                assert!(
                    names(&e, "dt", dt),
                    "hover-thrust: dt = {dt} refused as {e:?}"
                );
                assert_eq!(h, before, "hover-thrust: changed by a refused dt");
            }
        }
        let before = h;
        let (acc, thrust) = (b.near(0.0, 5.0), b.around(nominal));
        match h.fuse(acc, thrust) {
            Ok(s) => {
                let finite = [s.innovation, s.innovation_var, s.test_ratio]
                    .iter()
                    .all(|x| x.is_finite());
                assert!(
                    finite,
                    "hover-thrust: {s:?} fusing {acc}, {thrust} into {before:?}"
                );
                assert!(!s.fused || s.test_ratio < 1.0);
            }
            Err(e) => {
                message(&e);
                assert_eq!(h, before, "hover-thrust: changed by a refused fusion");
            }
        }
        let (ht, var, av) = (h.hover_thrust(), h.variance(), h.accel_var());
        assert!(
            ht >= c.min
                && ht <= c.max
                && var.is_finite()
                && var >= 0.0
                && (1.0..=400.0).contains(&av),
            "hover-thrust: state {h:?} out of its clamps"
        );
    }
}

/// Margin sweep options: mostly a coarse valid grid (a few points per
/// channel: the sweep is the cost), sometimes out of range.
fn margin_options(b: &mut Bytes) -> MarginOptions {
    MarginOptions {
        decades: b.count(1, 3) as usize,
        points_per_decade: b.count(4, 8) as usize,
        bisection_steps: if b.byte() % 16 == 15 {
            201
        } else {
            b.count(4, 8) as usize
        },
    }
}

/// Checks a margin result: the ranges of each margin, or a typed error.
fn check_margins<const M: usize>(r: &Result<Margins<f64, M>, MarginError>, rate: f64) {
    match r {
        Ok(m) => {
            assert!(positive(rate) && m.rate == rate, "margins at {rate} Hz");
            let rho = m.spectral_radius;
            assert!((0.0..1.0).contains(&rho), "margins: spectral radius {rho}");
            for ch in &m.channels {
                let ok = |v: Option<f64>, lo: f64, hi: f64| v.is_none_or(|v| v >= lo && v <= hi);
                let pi = core::f64::consts::PI;
                assert!(
                    ok(ch.gain_margin, 1.0, f64::MAX)
                        && ok(ch.gain_reduction_margin, 0.0, 1.0)
                        && ok(ch.phase_margin, -pi, pi)
                        && ok(ch.delay_margin, 0.0, f64::MAX)
                        && ok(ch.crossover, f64::MIN_POSITIVE, f64::MAX)
                        && ok(ch.phase_crossover, f64::MIN_POSITIVE, f64::MAX),
                    "margins: {ch:?}"
                );
            }
        }
        Err(e) => {
            if !positive(rate) {
                let named = matches!(e, MarginError::BadRate { value } if same(*value, rate));
                assert!(named, "margins: rate {rate} refused as {e:?}");
            }
            message(e);
        }
    }
}

/// Margins of the thesis LQR on the hover loop (with or without a motor
/// lag of arbitrary time constant) or of the offset-free LQI on its
/// augmented loop, at an arbitrary controller rate, on a coarse grid.
fn check_margin_design(b: &mut Bytes, p: &Params<f64>) {
    let lqi = b.flag();
    let rate = b.around(200.0);
    let opts = margin_options(b);
    if lqi {
        let Ok(c) = Lqi::new(p, &LqiWeights::offset_free()) else {
            return;
        };
        let Ok((lin, _)) = hover_linearization(p) else {
            return;
        };
        let (a, bm) = augmented(&lin);
        check_margins(
            &loop_margins(&LoopModel::new(a, bm), c.gain(), rate, &opts),
            rate,
        );
        return;
    }
    let model = match LoopModel::hover(p) {
        Ok(m) if b.flag() => {
            let tau = b.around(0.02);
            let lagged = m.with_time_constant(tau);
            if !positive(tau) {
                let named = matches!(lagged, Err(MarginError::BadTimeConstant { value }) if same(value, tau));
                assert!(named, "margins: time constant {tau} gave {lagged:?}");
            }
            lagged
        }
        other => other,
    };
    match (model, Lqr::new(p, &LqrWeights::thesis())) {
        (Ok(m), Ok(c)) => check_margins(&loop_margins(&m, c.gain(), rate, &opts), rate),
        (Err(e), _) => {
            message(&e);
        }
        (_, Err(e)) => {
            message(&e);
        }
    }
}

/// Builds design `k` of [`DESIGNS`] on `p` from the numbers in `b` and
/// checks it.
///
/// # Panics
/// When a check fails, and for `k >= DESIGNS.len()`.
pub fn check_design(k: usize, p: &Params<f64>, case: &ParamsCase, b: &mut Bytes) {
    let (name, leaf) = (DESIGNS[k], Role::Leaf);
    match k {
        0 => check_built(
            name,
            p,
            case,
            Lqr::new(p, &weights(b, LqrWeights::thesis())),
            leaf,
        ),
        1 => {
            let w = weights(b, LqrWeights::belkheiri());
            check_built(name, p, case, DecentralizedLqr::new(p, &w), leaf);
        }
        2 => check_built(
            name,
            p,
            case,
            fl_gains(b).and_then(|g| FlLqr::new(p, &g)),
            leaf,
        ),
        3 => check_built(name, p, case, InverseDynamics::new(p, &id_gains(b)), leaf),
        4 => {
            let nmpc = nmpc_config(b, p)
                .and_then(|c| Nmpc::<f64, NMPC_STEPS, HoldReference>::holding(p, &c));
            check_built(name, p, case, nmpc, leaf);
        }
        5 => {
            // The simulator's pairing with a cheap primary: inverse
            // dynamics under the envelope, the thesis LQR as fallback.
            let sup = InverseDynamics::new(p, &InverseDynamicsGains::published()).and_then(|id| {
                let lqr = Lqr::new(p, &LqrWeights::thesis())?;
                Supervisor::new(p, id, lqr, &envelope(b))
            });
            check_built(name, p, case, sup, Role::Supervisor);
        }
        6 => {
            let target = Vector3::new(b.near(0.0, 2.0), b.near(0.0, 2.0), b.near(1.0, 2.0));
            match Setpoint::new(target, b.near(0.0, 4.0)) {
                Ok(sp) => check_built(name, p, case, tvlqr(b, p, case, &sp), leaf),
                Err(e) => {
                    message(&e);
                }
            }
        }
        7 => {
            let w = lqi_weights(b, LqiWeights::offset_free());
            check_lqi(name, p, case, &w, Lqi::new(p, &w));
        }
        8 => {
            let w = lqi_weights(b, LqiWeights::belkheiri());
            check_lqi(name, p, case, &w, DecentralizedLqi::new(p, &w));
        }
        9 => check_observer(b, p, case),
        10 => check_autopilot(b, p, case),
        11 => check_hover_thrust(b, p),
        12 => check_margin_design(b, p),
        _ => panic!("no design {k}"),
    }
}

/// Decodes and runs one `construction` input: the design, the airframe
/// case (checked as in the `params` target), then the design's numbers.
pub fn fuzz_construction(data: &[u8]) {
    let mut b = Bytes::new(data);
    let k = b.choose(DESIGNS.len());
    let case = ParamsCase::decode(&mut b);
    if let Some(p) = check_params(&case) {
        check_design(k, &p, &case, &mut b);
    }
}
