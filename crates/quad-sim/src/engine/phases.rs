//! The loop's memory between plant steps, [`Loop`], and one method per
//! phase of a step. Each phase reads and writes only the fields it names,
//! so a new plant, sensor model or latency replaces or adds one phase.

use super::record::{Recorder, Tally};
use super::RunInfo;
use crate::disturbance::{DisturbanceState, SensorFault};
use crate::error::SimError;
use crate::estimation::Estimator;
use crate::flown::SimController;
use crate::latency::DelayLine;
use crate::rng::Rng;
use crate::run::{End, Run};
use crate::scenario::{Scenario, Timing};
use crate::series::{Sample, Series, Supervision};
use nalgebra::{Vector3, Vector4};
use quad_control::metrics::MetricWeights;
use quad_control::{Command, Diagnostics, Limits, Reference};
use quad_model::{
    rigid_plant_step, Disturbance, ModelError, Params, RigidState, State, Wrench, EULER_COS_MIN,
};
use std::time::Instant;

/// The plant airframe, and the same after the rotor fault from its onset on.
struct Airframes {
    nominal: Params<f64>,
    faulted: Option<Params<f64>>,
    fault_time: f64,
}

impl Airframes {
    /// The airframe that flies during the step starting at `t`.
    fn at(&self, t: f64) -> &Params<f64> {
        if t >= self.fault_time {
            self.faulted.as_ref().unwrap_or(&self.nominal)
        } else {
            &self.nominal
        }
    }
}

/// What the last controller update produced, held until the next one
/// (zero-order hold).
struct Held {
    command: Command<f64>,
    /// The controller's solver statistics of its last update.
    diagnostics: Diagnostics<f64>,
    /// A supervisor's switching status after its last update.
    supervision: Option<Supervision>,
    /// Wall-clock time of the last update, s.
    solve_time: f64,
}

/// The largest speed and tilt seen in the final settling window.
#[derive(Default)]
struct Settling {
    speed: f64,
    tilt: f64,
}

/// Everything the closed loop remembers from one plant step to the next.
pub(super) struct Loop<'a> {
    scenario: &'a Scenario,
    timing: Timing,
    airframes: Airframes,
    /// Index of the current plant step, which starts at `t = k h`.
    k: u64,
    /// True plant state, attitude on SO(3).
    truth: RigidState<f64>,
    /// The same in Euler angles, each step continued from the last (see
    /// [`RigidState::to_euler_near`]): what the envelope, the metrics, the
    /// sensors and the log read.
    x: State<f64>,
    /// The controller reads Euler angles, so the run stops at their
    /// singularity (see [`Loop::envelope`]).
    euler_controller: bool,
    /// The sign of `cos(pitch)` at the start: the Euler chart's branch.
    euler_branch: f64,
    /// Actual rotor speeds, rad/s.
    w: Vector4<f64>,
    /// The state the controller saw at its last update.
    measured: State<f64>,
    /// The body rates the gyro measured at the last update: the noisy
    /// rates of the fresh estimate, which no estimate fault freezes.
    gyro: Vector3<f64>,
    /// The true Euler state of the last steps: the controller sees its
    /// output ([`crate::latency`]).
    state_delay: DelayLine<State<f64>>,
    /// The held commands of the last steps: the rotors follow its output.
    command_delay: DelayLine<Vector4<f64>>,
    /// Sensor noise stream.
    noise: Rng,
    /// The reference at the current step.
    reference: Reference<f64>,
    held: Held,
    /// Turbulence and its random stream.
    weather: DisturbanceState,
    /// The disturbance acting during the current step.
    disturbance: Disturbance<f64>,
    /// A stuck rotor's speed, fixed at its onset.
    stuck_speed: Option<f64>,
    tally: Tally,
    settling: Settling,
    /// Sensors and filter, flying estimated.
    estimator: Option<Estimator>,
}

impl<'a> Loop<'a> {
    /// Checks `scenario` at controller rate `rate` and sets up the loop at
    /// `t = 0` for a controller that reads Euler angles (`euler_controller`)
    /// or not. Setup errors are returned before anything runs.
    pub(super) fn new(
        scenario: &'a Scenario,
        rate: f64,
        euler_controller: bool,
    ) -> Result<Self, SimError> {
        let timing = scenario.validate(rate)?;
        let truth = RigidState::from_euler(&scenario.initial).map_err(|e| plant_error(0.0, e))?;
        let (nominal, faulted) = scenario.plant_airframes()?;
        let weights = MetricWeights::hover_deviation(scenario.believed.hover_wrench().to_vector())?;
        let w = initial_speeds(&nominal);
        let estimator = match &scenario.estimation {
            Some(e) => Some(Estimator::new(
                e,
                &truth,
                timing.h,
                nominal.gravity(),
                Rng::stream(scenario.seed, 3),
            )?),
            None => None,
        };
        let held = Held {
            command: Command {
                wrench: Wrench::default(),
                achieved: Wrench::default(),
                rotor_speeds: w,
                limits: Limits::default(),
            },
            diagnostics: Diagnostics::default(),
            supervision: None,
            solve_time: 0.0,
        };
        Ok(Self {
            scenario,
            timing,
            airframes: Airframes {
                nominal,
                faulted,
                fault_time: scenario.fault.map(|f| f.time).unwrap_or(f64::INFINITY),
            },
            k: 0,
            truth,
            x: scenario.initial,
            euler_controller,
            euler_branch: scenario.initial.pitch().cos().signum(),
            w,
            measured: scenario.initial,
            gyro: scenario.initial.rates,
            state_delay: DelayLine::new(timing.state_delay, scenario.initial),
            command_delay: DelayLine::new(timing.command_delay, w),
            noise: Rng::stream(scenario.seed, 1),
            reference: Reference::default(),
            held,
            weather: DisturbanceState::new(
                &scenario.disturbances,
                timing.h,
                Rng::stream(scenario.seed, 2),
            ),
            disturbance: Disturbance::none(),
            stuck_speed: None,
            tally: Tally::new(weights),
            settling: Settling::default(),
            estimator,
        })
    }

    /// The fixed facts of this run with controller `name`.
    pub(super) fn info(&self, name: &str) -> RunInfo {
        RunInfo::new(self.scenario, name, &self.timing, &self.airframes.nominal)
    }

    /// How many samples a complete run records.
    pub(super) fn expected_samples(&self) -> usize {
        (self.timing.steps / self.timing.record_every + 2) as usize
    }

    /// Start of the current plant step, s.
    pub(super) fn time(&self) -> f64 {
        self.k as f64 * self.timing.h
    }

    /// Whether the current step is the scenario's last instant (it is
    /// recorded, then the run ends without another plant step).
    pub(super) fn is_last_step(&self) -> bool {
        self.k == self.timing.steps
    }

    /// Whether the controller updates at the current step.
    pub(super) fn control_due(&self) -> bool {
        self.k < self.timing.steps && self.k.is_multiple_of(self.timing.control_every)
    }

    /// Reference phase: the trajectory sampled at `t`.
    pub(super) fn reference(&mut self, t: f64) -> Result<(), SimError> {
        self.reference = self
            .scenario
            .trajectory
            .sample(t)
            .map_err(|error| SimError::Trajectory { time: t, error })?;
        Ok(())
    }

    /// Envelope phase: stops a run below the floor or too far from the
    /// reference, and keeps the largest speed and tilt of the final window.
    /// With a controller that reads Euler angles it also stops the run at
    /// their singularity: within [`EULER_COS_MIN`] of `cos(pitch) = 0`, or
    /// past it (the continued angles on the other branch, `cos(pitch)` of
    /// the other sign), which a fast tumble can reach between two steps.
    /// The plant itself flies through any attitude.
    pub(super) fn envelope(&mut self, t: f64) -> Result<(), SimError> {
        let cos_pitch = self.x.pitch().cos();
        if self.euler_controller
            && !(cos_pitch.abs() >= EULER_COS_MIN && cos_pitch.signum() == self.euler_branch)
        {
            return Err(SimError::EulerSingularity {
                time: t,
                pitch: self.x.pitch(),
            });
        }
        let envelope = &self.scenario.envelope;
        envelope.check(t, &self.x.position, &self.reference.position)?;
        if let Some(settle) = &envelope.settle {
            let end = self.timing.steps as f64 * self.timing.h;
            if t >= end - settle.window - 0.5 * self.timing.h {
                self.settling.speed = self.settling.speed.max(self.x.velocity.norm());
                self.settling.tilt = self.settling.tilt.max(self.x.tilt());
            }
        }
        Ok(())
    }

    /// The settling verdict at the end `t` of a run that stayed inside the
    /// envelope: steady flight over the final window, if the scenario asks.
    pub(super) fn settled(&self, t: f64) -> Result<(), SimError> {
        match &self.scenario.envelope.settle {
            Some(settle)
                if !(self.settling.speed <= settle.max_speed
                    && self.settling.tilt <= settle.max_tilt) =>
            {
                Err(SimError::Unsettled {
                    time: t,
                    speed: self.settling.speed,
                    tilt: self.settling.tilt,
                })
            }
            _ => Ok(()),
        }
    }

    /// Sense phase: the state estimate the controller sees at `t`, the
    /// true state (as it was the state delay ago) with sensor noise, then
    /// any sensor fault (a stale estimate keeps the last one); and the
    /// gyro's body rates, those of the fresh estimate (same delay, same
    /// noise), which the fault leaves alone.
    pub(super) fn sense(&mut self, t: f64) -> Result<(), SimError> {
        if let Some(e) = &self.estimator {
            let (fresh, gyro) = e.state(&self.measured.euler)?;
            self.gyro = gyro;
            self.measured =
                SensorFault::apply(&self.scenario.sensor_faults, t, fresh, &self.measured);
            return Ok(());
        }
        let seen = self.state_delay.output();
        let fresh = match &self.scenario.noise {
            Some(n) => n.apply(&seen, &mut self.noise),
            None => seen,
        };
        self.gyro = fresh.rates;
        self.measured = SensorFault::apply(&self.scenario.sensor_faults, t, fresh, &self.measured);
        Ok(())
    }

    /// Control phase: one controller update on the measured state; its
    /// command is held until the next update. A controller error or a
    /// non-finite command stops the run.
    pub(super) fn control(
        &mut self,
        controller: &mut dyn SimController,
        t: f64,
    ) -> Result<(), SimError> {
        if let Some(e) = &self.estimator {
            controller.set_estimator_health(&e.health());
        }
        let start = Instant::now();
        let out = controller.update_with_gyro(t, &self.measured, &self.gyro, &self.reference);
        self.held.solve_time = start.elapsed().as_secs_f64();
        let command = out.map_err(|error| SimError::Controller { time: t, error })?;
        if !(command.rotor_speeds.iter().all(|v| v.is_finite())
            && command.wrench.is_finite()
            && command.achieved.is_finite())
        {
            return Err(SimError::NonFinite {
                time: t,
                what: "controller command".to_string(),
            });
        }
        self.held.command = command;
        self.held.diagnostics = controller.diagnostics();
        self.held.supervision = controller.supervision();
        self.tally
            .update(command.limits.any(), self.held.solve_time);
        Ok(())
    }

    /// Disturb phase: the wind, force and torque acting during the step
    /// that starts at `t`.
    pub(super) fn disturb(&mut self, t: f64) {
        self.disturbance = self.weather.at(&self.scenario.disturbances, t);
    }

    /// Record phase: the metrics accumulate at every step; a sample is
    /// recorded every `record_every` steps and at the last instant.
    pub(super) fn record(&mut self, t: f64, rec: &mut Recorder<'_>) -> Result<(), SimError> {
        self.tally.push(
            self.timing.h,
            &self.x,
            &self.reference,
            &self.held.command.achieved,
        )?;
        if self.k.is_multiple_of(self.timing.record_every) || self.is_last_step() {
            rec.push(self.sample(t))?;
            if let Some(e) = self.estimator.as_mut() {
                e.mark(t);
                for ev in e.drain() {
                    rec.sensor(&ev)?;
                }
            }
        }
        Ok(())
    }

    /// Everything known at `t`, the held command included.
    pub(super) fn sample(&self, t: f64) -> Sample {
        let command = &self.held.command;
        Sample {
            t,
            state: self.x,
            measured: self.measured,
            reference: self.reference,
            demanded: command.wrench,
            achieved: command.achieved,
            applied: self.airframes.at(t).mixer().wrench(&self.w),
            rotor_command: command.rotor_speeds,
            rotor_speeds: self.w,
            limits: command.limits,
            diagnostics: self.held.diagnostics,
            supervision: self.held.supervision,
            solve_time: self.held.solve_time,
            disturbance: self.disturbance,
        }
    }

    /// Actuate phase: the rotor speeds the motors are driven towards during
    /// the step starting at `t`, the held command of the command delay ago
    /// except for a stuck rotor.
    pub(super) fn actuate(&mut self, t: f64) -> Vector4<f64> {
        self.command_delay.push(self.held.command.rotor_speeds);
        let mut drive = self.command_delay.output();
        if let Some(s) = &self.scenario.stuck {
            if t >= s.time {
                let r = s.rotor;
                let params = self.airframes.at(t);
                let w = self.w[r];
                let speed = *self.stuck_speed.get_or_insert_with(|| {
                    s.speed
                        .unwrap_or(w)
                        .clamp(params.speed_min()[r], params.speed_max()[r])
                });
                // Seized: no lag towards the stuck speed, it is the speed.
                self.w[r] = speed;
                drive[r] = speed;
            }
        }
        drive
    }

    /// Integrate phase: one step of the SO(3) plant of length `h` from `t`
    /// with the rotors driven towards `drive` and its Euler angles continued
    /// from the last step's, then the turbulence and the clock.
    pub(super) fn integrate(&mut self, t: f64, drive: &Vector4<f64>) -> Result<(), SimError> {
        let params = self.airframes.at(t);
        let (truth, w) = rigid_plant_step(
            params,
            &self.truth,
            &self.w,
            drive,
            &self.disturbance,
            self.timing.h,
        )
        .map_err(|e| plant_error(t, e))?;
        self.x = truth
            .to_euler_near(&self.x.euler)
            .map_err(|e| plant_error(t, e))?;
        self.state_delay.push(self.x);
        self.truth = truth;
        self.w = w;
        self.weather.advance(&self.scenario.disturbances);
        self.k += 1;
        if let Some(e) = self.estimator.as_mut() {
            e.step(self.k, &self.truth)?;
        }
        Ok(())
    }

    /// The run so far, ended by `stop` (at the current step) or completed.
    pub(super) fn into_run(self, name: &str, stop: Option<SimError>) -> Run {
        let end = match stop {
            None => End::Completed,
            Some(error) => End::Stopped {
                time: self.time(),
                error,
            },
        };
        Run {
            scenario: self.scenario.name.clone(),
            controller: name.to_string(),
            series: Series::default(),
            metrics: self.tally.summary(),
            end,
            steps: self.k,
            controller_rate: self.timing.controller_rate,
            plant_rate: self.scenario.plant_rate,
            wall_time: 0.0,
            estimation: self.estimator.as_ref().map(Estimator::summary),
        }
    }
}

/// Hover speeds, or mid-range when the airframe cannot hover.
fn initial_speeds(p: &Params<f64>) -> Vector4<f64> {
    p.hover().unwrap_or_else(|_| {
        let (lo, hi) = (p.speed_min(), p.speed_max());
        (lo + hi) * 0.5
    })
}

/// The envelope and plant errors, with the time they happened.
fn plant_error(time: f64, e: ModelError) -> SimError {
    match e {
        ModelError::EulerSingularity { pitch } => SimError::EulerSingularity { time, pitch },
        ModelError::NonFiniteInput { what } => SimError::NonFinite {
            time,
            what: what.to_string(),
        },
        error => SimError::Plant { time, error },
    }
}
