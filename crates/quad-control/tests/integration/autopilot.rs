//! The rate loop and the setpoint autopilot on the nonlinear plant
//! (quad-model's `plant_step` at 1 kHz through `quad_testkit::closed_loop`),
//! and the adapter's round trip from a wrench to each level and back.

use nalgebra::Vector3;
use quad_control::allocation::Allocator;
use quad_control::autopilot::{Autopilot, AutopilotGains, AutopilotRates, OUTER_NOT_DIVISOR};
use quad_control::geometric::{Geometric, GeometricGains};
use quad_control::pid::time_constant;
use quad_control::pid_cascade::PidCascadeGains;
use quad_control::rate_loop::RateLoop;
use quad_control::setpoint::{Adapter, Level, Setpoint};
use quad_control::{Command, ControlError, Controller, Reference};
use quad_model::rotation::rotation;
use quad_model::{Params, State, Wrench};
use quad_testkit::closed_loop::{ClosedLoop, Rates};

/// Hover thrust and a fixed body-rate set point through the rate loop:
/// the smallest controller that exercises the loop alone.
struct RateStep {
    rate: RateLoop<f64>,
    alloc: Allocator<f64>,
    thrust: f64,
    target: Vector3<f64>,
}

impl Controller<f64> for RateStep {
    fn update(
        &mut self,
        _t: f64,
        x: &State<f64>,
        _r: &Reference<f64>,
    ) -> Result<Command<f64>, ControlError> {
        let dt = 1e-3;
        let m = self
            .rate
            .torque(&self.target, &x.rates, &Vector3::zeros(), dt);
        let w = Wrench {
            thrust: self.thrust,
            torque: m,
        };
        let a = self.alloc.allocate(&w)?;
        self.rate.integrate(&self.target, &x.rates, &m, &a, dt);
        Ok(Command::from_allocation(w, &a))
    }
    fn name(&self) -> &'static str {
        "rate-step"
    }
}

/// GIVEN a 1 rad/s roll-rate step from hover WHEN the rate loop (PX4
/// gains: kp 20, ki 20, kd 0.02) closes it at 1 kHz on the nonlinear plant
/// THEN the roll rate follows the closed form of the loop. With the torque
/// cancelling the gyroscopic term, `p' = alpha`, and the PID with the
/// derivative on the measurement gives
/// `p / p_sp = (kp s + ki) / ((1 + kd) s^2 + kp s + ki)`: poles `s_1, s_2`
/// (-18.9 and -1.06), and the step response
/// `1 + sum_i (kp s_i + ki) / ((1 + kd) s_i (s_i - s_j)) exp(s_i t)`, which
/// overshoots by 4% (the slow pole is not quite cancelled by the zero at
/// `-ki / kp`). Checked at four instants to 0.015 rad/s (the 30 Hz
/// derivative filter and the 1 ms hold are not in the closed form); pitch
/// and yaw rates stay near zero.
#[test]
fn the_rate_loop_tracks_a_step_in_body_rate_on_the_nonlinear_model() {
    let p = Params::<f64>::belkheiri2012();
    let gains = PidCascadeGains::<f64>::px4().rate;
    let (kp, ki, a) = (gains.kp.x, gains.ki.x, 1.0 + gains.kd.x);
    let disc = (kp * kp - 4.0 * a * ki).sqrt();
    let (s1, s2) = ((-kp - disc) / (2.0 * a), (-kp + disc) / (2.0 * a));
    let closed_form = |t: f64| {
        let term = |si: f64, sj: f64| (kp * si + ki) / (a * si * (si - sj)) * (si * t).exp();
        1.0 + term(s1, s2) + term(s2, s1)
    };
    let mut c = RateStep {
        rate: RateLoop::new(p.inertia(), &gains).unwrap(),
        alloc: Allocator::new(&p),
        thrust: p.mass() * p.gravity(),
        target: Vector3::new(1.0, 0.0, 0.0),
    };
    let x0 = State::at_rest(Vector3::new(0.0, 0.0, 10.0), 0.0);
    let r = Reference::hover_at(x0.position, 0.0);
    let mut worst = 0.0_f64;
    let mut cross = 0.0_f64;
    ClosedLoop::new(&p, x0, 0.3)
        .with_rates(Rates::new(1e-3, 1e-3))
        .fly(
            &mut c,
            |_| r,
            |_, s| {
                if [20, 50, 100, 300].contains(&s.step) {
                    worst = worst.max((s.state.rates.x - closed_form(s.t)).abs());
                }
                cross = cross.max(s.state.rates.yz().norm());
            },
        );
    assert!(closed_form(0.3) > 1.03, "the closed form overshoots");
    assert!(worst < 0.015, "roll rate off the closed form by {worst}");
    assert!(cross < 0.02, "pitch/yaw rate {cross}");
}

/// Returns a fixed wrench, allocated.
struct FixedWrench {
    alloc: Allocator<f64>,
    wrench: Wrench<f64>,
}

impl Controller<f64> for FixedWrench {
    fn update(
        &mut self,
        _t: f64,
        _x: &State<f64>,
        _r: &Reference<f64>,
    ) -> Result<Command<f64>, ControlError> {
        Ok(Command::from_allocation(
            self.wrench,
            &self.alloc.allocate(&self.wrench)?,
        ))
    }
    fn name(&self) -> &'static str {
        "fixed-wrench"
    }
}

/// GIVEN hover and a wrench inside the rotors' limits WHEN it goes through
/// each level and the autopilot closes it THEN the first command is the
/// same wrench: same thrust, torque parallel and of the same size (the
/// rate and attitude errors are zero at the instant of the set point, so
/// the feed-forward alone carries the torque).
#[test]
fn wrench_through_each_level_and_back_is_the_same_wrench_at_hover() {
    let p = Params::<f64>::belkheiri2012();
    let w = Wrench::new(10.5, 0.2, -0.1, 0.03);
    let rates = AutopilotRates::new(1000.0, 100.0).unwrap();
    let x = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.4);
    let r = Reference::hover_at(x.position, 0.4);
    for level in [Level::NormalizedWrench, Level::Ctbr, Level::ThrustAttitude] {
        let outer = FixedWrench {
            alloc: Allocator::new(&p),
            wrench: w,
        };
        let mut ap = Autopilot::new(&p, outer, level, &AutopilotGains::px4(), &rates).unwrap();
        let cmd = ap.update(0.0, &x, &r).unwrap();
        assert_eq!(ap.setpoint().map(Setpoint::level), Some(level));
        let (a, b) = (cmd.wrench.torque, w.torque);
        assert!((cmd.wrench.thrust - w.thrust).abs() < 1e-12, "{level}");
        assert!(
            a.dot(&b) / (a.norm() * b.norm()) > 1.0 - 1e-12,
            "{level}: {a}"
        );
        assert!(
            (a.norm() - b.norm()).abs() < 1e-12 * b.norm(),
            "{level}: {a}"
        );
    }
}

/// GIVEN hover 0.3 m beside the set point WHEN the geometric law's specific
/// force gives the attitude by flatness and the tilt-prioritized attitude
/// loop and the rate loop close it THEN the torque points where the
/// geometric law's own torque points (both turn the thrust axis towards
/// the force).
#[test]
fn attitude_from_the_force_turns_the_way_the_geometric_law_does() {
    let p = Params::<f64>::belkheiri2012();
    let lee = Geometric::new(&p, &GeometricGains::belkheiri()).unwrap();
    let x = State::at_rest(Vector3::new(0.3, -0.2, 2.0), 0.0);
    let r = Reference::hover_at(Vector3::new(0.0, 0.0, 2.0), 0.0);
    let terms = lee.terms(&x, &r).unwrap();
    let adapter = Adapter::new(&p).unwrap();
    let s = adapter
        .thrust_attitude_from_force(&terms.specific_force, &x, &r)
        .unwrap();
    assert!((s.thrust - terms.wrench.thrust).abs() < 1e-12);
    let b3 = s.attitude * Vector3::z();
    assert!((b3 - terms.specific_force.normalize()).norm() < 1e-12);
    let mut rl = RateLoop::new(p.inertia(), &AutopilotGains::px4().rate).unwrap();
    let g = AutopilotGains::<f64>::px4().attitude;
    let q = quad_control::tilt_priority::quaternion(&rotation(0.0, 0.0, 0.0));
    let w_sp = quad_control::tilt_priority::rate_setpoint(&g, &q, &s.attitude, &Vector3::zeros());
    let m = rl.torque(&w_sp, &Vector3::zeros(), &Vector3::zeros(), 1e-3);
    let l = terms.wrench.torque;
    assert!(m.dot(&l) / (m.norm() * l.norm()) > 0.999, "{m} vs {l}");
}

/// GIVEN the geometric law through CTBR at 100 Hz over the rate loop at
/// 1 kHz WHEN it flies a 1 m step on the nonlinear plant THEN it arrives
/// (within 2 cm after 5 s), like the law flown directly.
#[test]
fn a_controller_flown_through_ctbr_reaches_a_step() {
    let p = Params::<f64>::belkheiri2012();
    let lee = Geometric::new(&p, &GeometricGains::belkheiri()).unwrap();
    let rates = AutopilotRates::new(1000.0, 100.0).unwrap();
    let mut ap = Autopilot::new(&p, lee, Level::Ctbr, &AutopilotGains::px4(), &rates).unwrap();
    let x0 = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
    let r = Reference::hover_at(Vector3::new(1.0, 0.0, 2.0), 0.0);
    let x = ClosedLoop::new(&p, x0, 5.0)
        .with_rates(Rates::new(1e-3, 1e-3))
        .fly(&mut ap, |_| r, |_, _| {});
    assert!((x.position - r.position).norm() < 0.02, "{}", x.position);
}

/// GIVEN a hover wrench (zero torque) converted to CTBR at an estimate at
/// rest WHEN the gyro, read apart from the estimate, measures a 1 rad/s
/// roll rate THEN the set point's rates start at the gyro's, not the
/// estimate's, so that the rate loop reproduces the law's (zero) torque
/// about the rates the vehicle has instead of braking it to the rates of
/// a stale estimate (a rate about one principal axis has no gyroscopic
/// torque); the next update closes the rates on the gyro: a reading
/// 0.1 rad/s above the set point gets `-kp J_xx 0.1` plus the filtered
/// derivative's share. A non-finite gyro reading passes the outer law's
/// own command through, as a non-finite estimate does.
#[test]
fn the_rate_loop_closes_on_the_gyro_not_on_a_stale_estimate() {
    let p = Params::<f64>::belkheiri2012();
    let hover = Wrench::new(p.mass() * p.gravity(), 0.0, 0.0, 0.0);
    let rates = AutopilotRates::new(1000.0, 100.0).unwrap();
    let gains = AutopilotGains::px4();
    let autopilot = || {
        let outer = FixedWrench {
            alloc: Allocator::new(&p),
            wrench: hover,
        };
        Autopilot::new(&p, outer, Level::Ctbr, &gains, &rates).unwrap()
    };
    let x = State::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
    let r = Reference::hover_at(x.position, 0.0);
    let (mut stale, mut live) = (autopilot(), autopilot());
    let on_estimate = stale.update(0.0, &x, &r).unwrap();
    assert!(on_estimate.wrench.torque.norm() < 1e-12);
    let gyro = Vector3::new(1.0, 0.0, 0.0);
    let on_gyro = live.update_with_gyro(0.0, &x, &gyro, &r).unwrap();
    assert!(
        on_gyro.wrench.torque.norm() < 1e-12,
        "{}",
        on_gyro.wrench.torque
    );
    assert!((on_gyro.wrench.thrust - hover.thrust).abs() < 1e-12);
    let Some(Setpoint::Ctbr(s)) = live.setpoint() else {
        panic!("no CTBR set point")
    };
    assert!((s.rates - gyro).norm() < 1e-12, "{}", s.rates);
    let Some(Setpoint::Ctbr(s)) = stale.setpoint() else {
        panic!("no CTBR set point")
    };
    assert!(s.rates.norm() < 1e-12, "{}", s.rates);
    let fast = Vector3::new(1.1, 0.0, 0.0);
    let tau = live
        .update_with_gyro(1e-3, &x, &fast, &r)
        .unwrap()
        .wrench
        .torque;
    let j = p.inertia()[(0, 0)];
    let proportional = -gains.rate.kp.x * j * 0.1;
    let tau_f = time_constant(gains.rate.derivative_cutoff);
    let derivative = -gains.rate.kd.x * j * (0.1 / 1e-3) * (1e-3 / (1e-3 + tau_f));
    let expected = proportional + derivative;
    assert!(
        (tau.x - expected).abs() < 1e-9 * expected.abs(),
        "{tau} vs {expected}"
    );
    let blind = live
        .update_with_gyro(2e-3, &x, &Vector3::new(f64::NAN, 0.0, 0.0), &r)
        .unwrap();
    assert_eq!(blind.wrench, hover);
}

#[test]
fn bad_rates_and_inputs_are_typed_errors() {
    let param = |name: &'static str, value: f64| Err(ControlError::Parameter { name, value });
    assert_eq!(
        AutopilotRates::<f64>::new(1000.0, 300.0),
        param(OUTER_NOT_DIVISOR, 300.0)
    );
    assert_eq!(
        AutopilotRates::<f64>::new(100.0, 1000.0),
        param(OUTER_NOT_DIVISOR, 1000.0)
    );
    assert_eq!(
        AutopilotRates::<f64>::new(-1000.0, 100.0),
        param("inner", -1000.0)
    );
    assert_eq!(
        AutopilotRates::<f64>::new(1000.0, f64::INFINITY),
        param("outer", f64::INFINITY)
    );
    assert!(matches!(
        AutopilotRates::<f32>::new(f32::NAN, 100.0),
        Err(ControlError::Parameter { name: "inner", value }) if value.is_nan()
    ));
    assert_eq!(
        AutopilotRates::<f64>::new(1000.0, 300.0)
            .unwrap_err()
            .to_string(),
        "parameter outer (must divide inner) = 300 is out of range"
    );
    assert_eq!(
        AutopilotRates::<f32>::new(1000.0, 250.0).map(|r| r.outer_every),
        Ok(4)
    );
    // A huge rate over a tiny one: the ratio overflows to infinity, which
    // no whole number of periods divides (it was accepted as u32::MAX
    // periods before the ratio had to be finite).
    for (inner, outer) in [(f64::MAX, 0.5), (1e300, 1e-300), (1e200, 5e-324)] {
        assert_eq!(
            AutopilotRates::<f64>::new(inner, outer),
            param(OUTER_NOT_DIVISOR, outer),
            "{inner} / {outer}"
        );
    }
    assert_eq!(
        AutopilotRates::<f32>::new(f32::MAX, 1e-3),
        Err(ControlError::Parameter {
            name: OUTER_NOT_DIVISOR,
            value: f64::from(1e-3_f32)
        })
    );
    let p = Params::<f64>::belkheiri2012();
    let rates = AutopilotRates::new(1000.0, 100.0).unwrap();
    let mut gains = AutopilotGains::px4();
    gains.attitude.yaw_weight = 0.0;
    let lee = Geometric::new(&p, &GeometricGains::belkheiri()).unwrap();
    assert!(Autopilot::new(&p, lee, Level::Ctbr, &gains, &rates).is_err());
    let mut ap = Autopilot::new(&p, lee, Level::Ctbr, &AutopilotGains::px4(), &rates).unwrap();
    let mut x = State::at_rest(Vector3::zeros(), 0.0);
    x.rates.z = f64::NAN;
    assert_eq!(
        ap.update(0.0, &x, &Reference::default()),
        Err(ControlError::NonFinite { what: "state" })
    );
    // A law that asks the rotors to pull has no CTBR set point.
    let pull = FixedWrench {
        alloc: Allocator::new(&p),
        wrench: Wrench::new(-1.0, 0.0, 0.0, 0.0),
    };
    let adapter = Adapter::new(&p).unwrap();
    let mut pull = pull;
    let cmd = pull
        .update(0.0, &State::default(), &Reference::default())
        .unwrap();
    // The allocator delivers zero thrust at best, so the achieved wrench
    // converts; the demanded one does not.
    assert!(adapter
        .setpoint(Level::Ctbr, &cmd, &State::default())
        .is_ok());
    assert!(matches!(
        adapter.ctbr(&cmd.wrench, &State::default()),
        Err(ControlError::LevelUnavailable {
            level: Level::Ctbr,
            ..
        })
    ));
}
