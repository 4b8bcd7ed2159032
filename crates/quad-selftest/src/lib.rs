#![no_std]
#![forbid(unsafe_code)]
//! quad-selftest: the closed-loop self-test of the quad workspace: a hover recovery of any [`Controller`] against the
//! quad-model plant, in fixed memory and with bounded loops, so that firmware
//! can run it on the device (in `f32`) and a host test can run the very same
//! code in `f64` and compare.
//!
//! The plant is [`plant_step`] (RK4 with the first-order motor lag and the
//! motor limits) at `plant_dt`; the controller is called every
//! `control_every` plant steps and its rotor speeds are held in between
//! (zero-order hold), the rotors starting at the hover trim. The report
//! holds the final errors, the largest tilt, the settling time, a few
//! checkpoints of the trajectory and the controller's solver statistics;
//! [`Bounds`] turns it into a verdict.
//!
//! [`Subject`] and [`run_subject`] are the firmware's suite: each
//! controller built from the airframe (its gains from the CARE solver),
//! flown through the standard recovery and judged by its bounds.
//!
//! ```
//! use quad_control::lqr::{Lqr, LqrWeights};
//! use quad_selftest::{run_subject, HoverRecovery, Subject};
//! use quad_model::Params;
//!
//! let params = Params::<f32>::belkheiri2012();
//! let mut lqr = Lqr::new(&params, &LqrWeights::thesis())?;
//! // From 1 m and 0.3 rad off, 5 s at 1 kHz with the LQR at 200 Hz.
//! let report = HoverRecovery::standard().run(&params, &mut lqr)?;
//! assert!(report.final_position_error < 1e-3 && report.settled);
//! assert_eq!(report.violation(&Subject::Lqr.bounds()), None);
//!
//! // The same through the suite, CARE residual included.
//! let r = run_subject(&params, Subject::Lqr)?;
//! assert_eq!(r.violation(), None);
//! assert!(r.care_residual < 1e-6);
//! # Ok::<(), quad_control::ControlError>(())
//! ```

#[cfg(feature = "estimator")]
mod estimated;
#[cfg(feature = "kernels")]
mod kernels;
mod meter;
mod suite;

#[cfg(feature = "estimator")]
pub use estimated::{run_lqr_estimated, EskfObserver};
#[cfg(feature = "estimator")]
pub use kernels::{measure_estimator, ESTIMATOR_KERNELS};
#[cfg(feature = "kernels")]
pub use kernels::{measure_kernels, KernelCost, KernelError, KERNELS};
pub use meter::{Meter, NoMeter, UpdateCost};
pub use suite::{
    axis_care_residual, hover_care, run_subject, run_subject_metered, Subject, SubjectReport,
    SuiteNmpc, SuiteRtiNmpc, NMPC_HORIZON,
};
#[cfg(feature = "nmpc")]
pub use suite::{nmpc_cap_costs, NMPC_CAPS};

use nalgebra::Vector3;
use quad_control::error::{check_fields, positive};
use quad_control::reference::{wrap_angle, Reference};
use quad_control::{ControlError, Controller};
use quad_model::scalar::{c, to_f64, Real};
use quad_model::{plant_step, Disturbance, Params, State};

/// Number of evenly spaced trajectory samples in a [`RecoveryReport`] (the
/// last one is the final state).
pub const CHECKPOINTS: usize = 5;

/// Largest number of plant steps [`hover_recovery`] accepts: the bound on
/// its loop (1000 s at 1 kHz).
pub const MAX_PLANT_STEPS: u32 = 1_000_000;

/// Position error (m) within which the vehicle counts as settled.
pub const SETTLE_RADIUS: f64 = 0.05;

/// What one hover recovery did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecoveryReport<T> {
    /// The state at the end of the run.
    pub final_state: State<T>,
    /// `|p - p_ref|` at the end, m.
    pub final_position_error: T,
    /// `|v - v_ref|` at the end, m/s.
    pub final_velocity_error: T,
    /// Largest of `|roll|`, `|pitch|` and the wrapped yaw error at the end, rad.
    pub final_attitude_error: T,
    /// Largest tilt of the body z axis over the run (initial state
    /// included), rad.
    pub max_tilt: T,
    /// Time after which the position error stayed within
    /// [`SETTLE_RADIUS`], s (the duration if it never settled, zero if it
    /// never left).
    pub settle_time: T,
    /// Whether the position error was within [`SETTLE_RADIUS`] at the end.
    pub settled: bool,
    /// The state at `k / CHECKPOINTS` of the duration, `k = 1..=CHECKPOINTS`.
    pub checkpoints: [State<T>; CHECKPOINTS],
    /// Plant steps taken.
    pub plant_steps: u32,
    /// Controller updates made.
    pub control_updates: u32,
    /// Updates whose allocation ran into a rotor limit.
    pub saturated_updates: u32,
    /// Largest iteration count an update reported (0 for non-iterative
    /// controllers).
    pub max_iterations: u32,
    /// Updates that stopped at their iteration cap.
    pub cap_hits: u32,
    /// What the controller updates cost on the [`Meter`] of the run (zero
    /// with [`NoMeter`]).
    pub update_cost: UpdateCost,
}

/// Pass/fail bounds on a [`RecoveryReport`] and a CARE residual.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds<T> {
    /// Largest acceptable final position error, m.
    pub final_position_error: T,
    /// Largest acceptable final attitude error, rad.
    pub final_attitude_error: T,
    /// Largest acceptable tilt over the run, rad.
    pub max_tilt: T,
    /// Largest acceptable relative CARE residual.
    pub care_residual: T,
}

impl<T: Real> Bounds<T> {
    /// The bounds of the standard recovery ([`HoverRecovery::standard`])
    /// (see [`Subject::bounds`] for each controller's tilt): within 5 cm and
    /// 0.05 rad of the set point after 5 s, never tilted beyond 0.6 rad
    /// (the start is tilted by 0.42), and a relative CARE residual of at
    /// most `1e-4` (`f32` gives about `1e-7`; the solver itself rejects
    /// residuals above `sqrt(eps)`, about `3.5e-4` in `f32`).
    pub fn standard() -> Self {
        Self {
            final_position_error: c(0.05),
            final_attitude_error: c(0.05),
            max_tilt: c(0.6),
            care_residual: c(1e-4),
        }
    }
}

impl<T: Real> RecoveryReport<T> {
    /// The first bound the run violates, or `None` when it passes. NaN
    /// violates every bound.
    pub fn violation(&self, b: &Bounds<T>) -> Option<&'static str> {
        if !(self.final_position_error <= b.final_position_error) {
            Some("final position error")
        } else if !(self.final_attitude_error <= b.final_attitude_error) {
            Some("final attitude error")
        } else if !(self.max_tilt <= b.max_tilt) {
            Some("max tilt")
        } else {
            None
        }
    }
}

/// A hover-recovery scenario: start, set point, duration and rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverRecovery<T> {
    /// Initial state.
    pub x0: State<T>,
    /// The set point (held constant).
    pub reference: Reference<T>,
    /// Simulated time, s.
    pub duration: T,
    /// Plant step, s.
    pub plant_dt: T,
    /// Plant steps per controller update.
    pub control_every: u32,
}

impl<T: Real> HoverRecovery<T> {
    /// The firmware's scenario: hover at `(0, 0, 2)` m with yaw 0.5 rad,
    /// starting at rest 1 m off in x, y and z with roll 0.3, pitch -0.3 and
    /// yaw 0.8 rad (0.3 off); 5 s with the plant at 1 kHz and the controller
    /// at 200 Hz. (The same start as quad-control's
    /// `tests/integration/closed_loop_lqr.rs`, shorter.)
    pub fn standard() -> Self {
        let reference = Reference::hover_at(Vector3::new(T::zero(), T::zero(), c(2.0)), c(0.5));
        let mut x0 = State::at_rest(
            reference.position + Vector3::new(T::one(), -T::one(), T::one()),
            reference.yaw + c(0.3),
        );
        x0.euler[0] = c(0.3);
        x0.euler[1] = c(-0.3);
        Self {
            x0,
            reference,
            duration: c(5.0),
            plant_dt: c(1e-3),
            control_every: 5,
        }
    }

    /// This scenario with the controller updated every `n` plant steps.
    #[must_use]
    pub fn with_control_every(mut self, n: u32) -> Self {
        self.control_every = n;
        self
    }

    /// Runs the scenario with `controller` on `params`; see
    /// [`hover_recovery`].
    pub fn run<C: Controller<T> + ?Sized>(
        &self,
        params: &Params<T>,
        controller: &mut C,
    ) -> Result<RecoveryReport<T>, ControlError> {
        self.run_metered(params, controller, &mut NoMeter)
    }

    /// [`HoverRecovery::run`], with every controller update measured on
    /// `meter` ([`RecoveryReport::update_cost`]).
    pub fn run_metered<C: Controller<T> + ?Sized>(
        &self,
        params: &Params<T>,
        controller: &mut C,
        meter: &mut dyn Meter,
    ) -> Result<RecoveryReport<T>, ControlError> {
        hover_recovery_metered(
            params,
            controller,
            &self.x0,
            &self.reference,
            self.duration,
            self.plant_dt,
            self.control_every,
            meter,
        )
    }
}

/// Flies `controller` from `x0` towards the constant set point `reference`
/// for `duration` seconds: the plant ([`plant_step`], no disturbance) at
/// `plant_dt`, the controller every `control_every` plant steps with
/// zero-order hold, the rotors starting at the hover trim.
///
/// The number of plant steps is `duration / plant_dt` rounded to the
/// nearest integer. The controller is not reset first.
///
/// # Errors
///
/// [`ControlError::Parameter`] naming the value if `duration` or
/// `plant_dt` is not positive and finite, `control_every` is zero, or the
/// run would take no step or more than [`MAX_PLANT_STEPS`] (the ratio
/// `duration / plant_dt`); [`ControlError::NonFinite`] for a non-finite
/// initial state or reference; [`ControlError::Model`] if the airframe
/// cannot hover or the plant refuses a step (for example at the Euler
/// singularity); any error of the controller's update.
pub fn hover_recovery<T: Real, C: Controller<T> + ?Sized>(
    params: &Params<T>,
    controller: &mut C,
    x0: &State<T>,
    reference: &Reference<T>,
    duration: T,
    plant_dt: T,
    control_every: u32,
) -> Result<RecoveryReport<T>, ControlError> {
    hover_recovery_metered(
        params,
        controller,
        x0,
        reference,
        duration,
        plant_dt,
        control_every,
        &mut NoMeter,
    )
}

/// [`hover_recovery`], with every controller update (the call of
/// [`Controller::update`] alone) measured on `meter`.
///
/// # Errors
///
/// As [`hover_recovery`].
#[allow(clippy::too_many_arguments)]
pub fn hover_recovery_metered<T: Real, C: Controller<T> + ?Sized>(
    params: &Params<T>,
    controller: &mut C,
    x0: &State<T>,
    reference: &Reference<T>,
    duration: T,
    plant_dt: T,
    control_every: u32,
    meter: &mut dyn Meter,
) -> Result<RecoveryReport<T>, ControlError> {
    hover_recovery_observed(
        params,
        controller,
        x0,
        reference,
        duration,
        plant_dt,
        control_every,
        &mut Truth,
        meter,
    )
}

/// What the controller of a [`hover_recovery_observed`] sees of the
/// plant: the true state ([`Truth`]) or an estimator's.
pub trait Observer<T: Real> {
    /// After every plant step: the true state before and after the step
    /// of `dt` seconds (what the observer's sensors would sample).
    ///
    /// # Errors
    /// Any error of the observer, which ends the run.
    fn plant_step(
        &mut self,
        before: &State<T>,
        after: &State<T>,
        dt: T,
    ) -> Result<(), ControlError>;

    /// The state the controller gets at an update, given the true one.
    ///
    /// # Errors
    /// Any error of the observer, which ends the run.
    fn state(&mut self, truth: &State<T>) -> Result<State<T>, ControlError>;
}

/// The observer that hands the controller the true state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Truth;

impl<T: Real> Observer<T> for Truth {
    fn plant_step(&mut self, _: &State<T>, _: &State<T>, _: T) -> Result<(), ControlError> {
        Ok(())
    }

    fn state(&mut self, truth: &State<T>) -> Result<State<T>, ControlError> {
        Ok(*truth)
    }
}

/// [`hover_recovery_metered`] with the controller fed by `observer`
/// instead of the true state (the report's errors, tilt and checkpoints
/// are of the true state).
///
/// # Errors
///
/// As [`hover_recovery`], and any error of the observer.
// Not inlined: its locals then never share a frame with a controller
// being built, which keeps the firmware's peak stack down.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub fn hover_recovery_observed<T: Real, C: Controller<T> + ?Sized>(
    params: &Params<T>,
    controller: &mut C,
    x0: &State<T>,
    reference: &Reference<T>,
    duration: T,
    plant_dt: T,
    control_every: u32,
    observer: &mut dyn Observer<T>,
    meter: &mut dyn Meter,
) -> Result<RecoveryReport<T>, ControlError> {
    check_fields(&[("duration", duration), ("plant_dt", plant_dt)], positive)?;
    if control_every == 0 {
        return Err(ControlError::Parameter {
            name: "control_every",
            value: 0.0,
        });
    }
    if !x0.is_finite() {
        return Err(ControlError::NonFinite {
            what: "initial state",
        });
    }
    if !reference.is_finite() {
        return Err(ControlError::NonFinite { what: "reference" });
    }
    let ratio = to_f64(duration) / to_f64(plant_dt);
    if !(ratio >= 0.5 && ratio < f64::from(MAX_PLANT_STEPS) + 0.5) {
        return Err(ControlError::Parameter {
            name: "duration / plant_dt (must round to 1..=MAX_PLANT_STEPS steps)",
            value: ratio,
        });
    }
    // In range and positive by the check above, so the cast is exact.
    let steps = (ratio + 0.5) as u32;

    let settle_radius: T = c(SETTLE_RADIUS);
    let trim = params.hover()?;
    let mut x = *x0;
    let mut w = trim;
    let mut cmd = trim;
    let mut report = RecoveryReport {
        final_state: x,
        final_position_error: T::zero(),
        final_velocity_error: T::zero(),
        final_attitude_error: T::zero(),
        max_tilt: x.tilt(),
        settle_time: T::zero(),
        settled: false,
        checkpoints: [x; CHECKPOINTS],
        plant_steps: 0,
        control_updates: 0,
        saturated_updates: 0,
        max_iterations: 0,
        cap_hits: 0,
        update_cost: UpdateCost::default(),
    };
    if (x.position - reference.position).norm() > settle_radius {
        report.settle_time = plant_dt;
    }
    let mut next_checkpoint = 0usize;
    let dist = Disturbance::none();
    for k in 0..steps {
        let t = plant_dt * c::<T>(f64::from(k));
        if k % control_every == 0 {
            let seen = observer.state(&x)?;
            let start = meter.now();
            let command = controller.update(t, &seen, reference);
            let end = meter.now();
            let command = command?;
            report.update_cost.add(meter.cost(start, end));
            cmd = command.rotor_speeds;
            report.control_updates += 1;
            if command.limits.any() {
                report.saturated_updates += 1;
            }
            let d = controller.diagnostics();
            report.max_iterations = report.max_iterations.max(d.iterations);
            if d.cap_hit {
                report.cap_hits += 1;
            }
        }
        let (x2, w2) = plant_step(params, &x, &w, &cmd, &dist, plant_dt)?;
        observer.plant_step(&x, &x2, plant_dt)?;
        x = x2;
        w = w2;
        report.plant_steps = k + 1;
        let t_next = plant_dt * c::<T>(f64::from(k + 1));
        report.max_tilt = report.max_tilt.max(x.tilt());
        if (x.position - reference.position).norm() > settle_radius {
            report.settle_time = t_next;
        }
        // Checkpoint j (1-based) is at step round(j * steps / CHECKPOINTS).
        while next_checkpoint < CHECKPOINTS && checkpoint_step(next_checkpoint + 1, steps) <= k + 1
        {
            report.checkpoints[next_checkpoint] = x;
            next_checkpoint += 1;
        }
    }
    report.final_state = x;
    report.final_position_error = (x.position - reference.position).norm();
    report.final_velocity_error = (x.velocity - reference.velocity).norm();
    report.final_attitude_error = x
        .roll()
        .abs()
        .max(x.pitch().abs())
        .max(wrap_angle(x.yaw() - reference.yaw).abs());
    report.settled = report.final_position_error <= settle_radius;
    if !(x.is_finite() && report.max_tilt.is_finite()) {
        return Err(ControlError::NonFinite {
            what: "closed-loop state",
        });
    }
    Ok(report)
}

fn checkpoint_step(j: usize, steps: u32) -> u32 {
    // j <= CHECKPOINTS and steps <= MAX_PLANT_STEPS, so this fits in u64.
    let s = (u64::from(steps) * j as u64 + CHECKPOINTS as u64 / 2) / CHECKPOINTS as u64;
    s.max(1) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meter::Ticks;
    use quad_control::feedback_linearization::FlLqrGains;
    use quad_control::lqr::{Lqr, LqrWeights};

    #[test]
    fn bad_arguments_are_typed_errors() {
        let p = Params::<f64>::belkheiri2012();
        let mut lqr = Lqr::new(&p, &LqrWeights::thesis()).unwrap();
        let s = HoverRecovery::<f64>::standard();
        let run = |lqr: &mut Lqr<f64>, d: f64, dt: f64, every: u32| {
            hover_recovery(&p, lqr, &s.x0, &s.reference, d, dt, every)
        };
        let steps = "duration / plant_dt (must round to 1..=MAX_PLANT_STEPS steps)";
        for (d, dt, every, name, value) in [
            (0.0, 1e-3, 5, "duration", 0.0),
            (f64::NAN, 1e-3, 5, "duration", f64::NAN),
            (1.0, 0.0, 5, "plant_dt", 0.0),
            (1.0, -1e-3, 5, "plant_dt", -1e-3),
            (1.0, f64::INFINITY, 5, "plant_dt", f64::INFINITY),
            (1.0, 1e-3, 0, "control_every", 0.0),
            (1e4, 1e-3, 5, steps, 1e7),
            (1e-4, 1e-3, 5, steps, 0.1),
        ] {
            match run(&mut lqr, d, dt, every) {
                Err(ControlError::Parameter { name: n, value: v }) => {
                    assert_eq!(n, name, "{d} {dt} {every}");
                    let same = v == value || (v.is_nan() && value.is_nan());
                    assert!(same || (v - value).abs() < 1e-9 * value, "{v} vs {value}");
                }
                other => panic!("{d} {dt} {every}: {other:?}"),
            }
        }
        let mut x0 = s.x0;
        x0.velocity.x = f64::NAN;
        let e = hover_recovery(&p, &mut lqr, &x0, &s.reference, 1.0, 1e-3, 5);
        assert!(matches!(e, Err(ControlError::NonFinite { .. })));
    }

    #[test]
    fn the_meter_is_read_around_every_update() {
        let p = Params::<f64>::belkheiri2012();
        let mut lqr = Lqr::new(&p, &LqrWeights::thesis()).unwrap();
        let s = HoverRecovery::<f64>::standard();
        let r = s.run_metered(&p, &mut lqr, &mut Ticks(0)).unwrap();
        let c = r.update_cost;
        assert_eq!(c.count, r.control_updates);
        assert_eq!(
            (c.first, c.max, c.total),
            (1, 1, u64::from(r.control_updates))
        );
        let plain = s
            .run(&p, &mut Lqr::new(&p, &LqrWeights::thesis()).unwrap())
            .unwrap();
        assert_eq!((plain.update_cost.max, plain.update_cost.total), (0, 0));
        assert_eq!(plain.final_state, r.final_state);
    }

    #[test]
    fn fl_lqr_weights_are_the_agile_preset() {
        let w = Subject::fl_lqr_weights::<f64>();
        assert_eq!(
            FlLqrGains::from_weights(&w).unwrap(),
            FlLqrGains::agile().unwrap()
        );
    }

    #[test]
    fn checkpoints_are_evenly_spaced_and_the_last_is_final() {
        assert_eq!(checkpoint_step(1, 5000), 1000);
        assert_eq!(checkpoint_step(5, 5000), 5000);
        assert_eq!(checkpoint_step(1, 1), 1);
        let p = Params::<f64>::belkheiri2012();
        let mut lqr = Lqr::new(&p, &LqrWeights::thesis()).unwrap();
        let s = HoverRecovery::<f64>::standard();
        let r = hover_recovery(&p, &mut lqr, &s.x0, &s.reference, 0.003, 1e-3, 1).unwrap();
        assert_eq!(r.plant_steps, 3);
        assert_eq!(r.control_updates, 3);
        assert_eq!(r.checkpoints[CHECKPOINTS - 1], r.final_state);
        let r = s.run(&p, &mut lqr).unwrap();
        assert_eq!((r.plant_steps, r.control_updates), (5000, 1000));
        assert_eq!(r.checkpoints[CHECKPOINTS - 1], r.final_state);
    }
}
