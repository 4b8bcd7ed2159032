//! The closed-loop engine: plant, controller at its own rate with a
//! zero-order hold, disturbances, envelope checks, metrics and recording.
//!
//! Each plant step of length `h` starting at `t = k h`:
//!
//! 1. sample the reference at `t`; check the envelope (floor, distance);
//! 2. every `control_every` steps, give the controller the state estimate
//!    (the true state with sensor noise, then any sensor fault: stale or
//!    NaN) and the reference, and hold its rotor command until the next
//!    update;
//! 3. accumulate the metrics at `t` and, every `record_every` steps, record
//!    a [`Sample`] (and stream it to the [`Sink`]);
//! 4. advance the plant with [`quad_model::plant_step`] (RK4, rotor speeds
//!    clamped to their limits and following the motor lag), on the faulted
//!    airframe once the rotor fault has set in, with a stuck rotor's
//!    command replaced by its stuck speed.
//!
//! A failure inside the loop ends the run with [`End::Stopped`]; everything
//! up to that instant stays in the [`Run`] and the sink is finished all the
//! same, so a log of a crash is a complete, readable file.

use crate::disturbance::{DisturbanceState, SensorFault};
use crate::error::SimError;
use crate::registry::Registry;
use crate::rng::Rng;
use crate::run::{End, Metrics, Run};
use crate::scenario::Scenario;
use crate::series::{Sample, Series};
use nalgebra::Vector4;
use quad_control::metrics::{MetricWeights, RunMetrics};
use quad_control::{Command, Controller, Diagnostics, Limits, Reference};
use quad_model::{plant_step, Disturbance, ModelError, Params, State, Wrench};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Fixed facts about a run, given to the [`Sink`] before the first sample
/// (and written to the log's `/run_info` channel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Scenario name.
    pub scenario: String,
    /// Scenario description.
    pub description: String,
    /// Controller name.
    pub controller: String,
    /// Trajectory name.
    pub trajectory: String,
    /// Scenario duration, s.
    pub duration: f64,
    /// Plant rate, Hz.
    pub plant_rate: f64,
    /// Controller rate, Hz.
    pub controller_rate: f64,
    /// Recording rate, Hz.
    pub record_rate: f64,
    /// Seed.
    pub seed: u64,
    /// Plant rotor speed limits, rad/s.
    pub speed_min: [f64; 4],
    /// Plant rotor speed limits, rad/s.
    pub speed_max: [f64; 4],
    /// Plant mass, kg.
    pub plant_mass: f64,
    /// Believed mass, kg.
    pub believed_mass: f64,
    /// The floor, m, if any.
    pub floor: Option<f64>,
}

/// Where recorded samples go while a run is in progress (an MCAP file, a
/// network stream...). Every method may fail; a failure stops the run.
pub trait Sink {
    /// Called once before the first sample.
    fn begin(&mut self, _info: &RunInfo) -> Result<(), SimError> {
        Ok(())
    }
    /// Called for every recorded sample, in time order.
    fn sample(&mut self, sample: &Sample) -> Result<(), SimError>;
    /// Called once at the end, also when the run stopped early.
    fn end(&mut self, _run: &Run) -> Result<(), SimError> {
        Ok(())
    }
}

/// Runs `scenario` with the registered controller `controller`.
///
/// Setup errors (unknown controller, invalid scenario, failed gain
/// synthesis) are returned as `Err`; anything that happens in flight ends
/// the run with [`End::Stopped`] inside `Ok`.
pub fn simulate(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
) -> Result<Run, SimError> {
    simulate_logged(scenario, controller, registry, None)
}

/// [`simulate`] streaming every recorded sample to `sink`.
pub fn simulate_logged(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    sink: Option<&mut dyn Sink>,
) -> Result<Run, SimError> {
    let entry = registry.get(controller)?;
    let rate = scenario.controller_rate.unwrap_or(entry.default_rate);
    scenario.validate(rate)?;
    let mut c = registry.build(controller, scenario, rate)?;
    run_loop(scenario, &mut *c, controller, rate, sink)
}

/// Runs `scenario` with a controller instance (for controllers that are not
/// in a registry, such as a test's own). `rate` is the controller rate when
/// the scenario does not set one; `None` means the plant rate.
pub fn simulate_with(
    scenario: &Scenario,
    controller: &mut dyn Controller<f64>,
    rate: Option<f64>,
    sink: Option<&mut dyn Sink>,
) -> Result<Run, SimError> {
    let rate = scenario
        .controller_rate
        .or(rate)
        .unwrap_or(scenario.plant_rate);
    let name = controller.name().to_string();
    run_loop(scenario, controller, &name, rate, sink)
}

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

struct Recorder<'a> {
    series: Series,
    sink: Option<&'a mut dyn Sink>,
}

impl Recorder<'_> {
    fn push(&mut self, s: Sample) -> Result<(), SimError> {
        self.series.samples.push(s);
        match self.sink.as_mut() {
            Some(sink) => sink.sample(&s),
            None => Ok(()),
        }
    }

    fn last_time(&self) -> Option<f64> {
        self.series.last().map(|s| s.t)
    }
}

fn run_loop(
    scenario: &Scenario,
    controller: &mut dyn Controller<f64>,
    name: &str,
    rate: f64,
    sink: Option<&mut dyn Sink>,
) -> Result<Run, SimError> {
    let wall = Instant::now();
    let timing = scenario.validate(rate)?;
    let (plant, faulted) = scenario.plant_airframes()?;
    let h = timing.h;
    let fault_time = scenario.fault.map(|f| f.time).unwrap_or(f64::INFINITY);
    let trajectory = &*scenario.trajectory;
    let weights = MetricWeights::hover_deviation(scenario.believed.hover_wrench().to_vector())?;
    let mut metrics = RunMetrics::new(weights);
    let mut noise_rng = Rng::stream(scenario.seed, 1);
    let mut dist = DisturbanceState::new(&scenario.disturbances, h, Rng::stream(scenario.seed, 2));

    let info = RunInfo {
        scenario: scenario.name.clone(),
        description: scenario.description.clone(),
        controller: name.to_string(),
        trajectory: trajectory.name().to_string(),
        duration: timing.steps as f64 * h,
        plant_rate: scenario.plant_rate,
        controller_rate: timing.controller_rate,
        record_rate: scenario.record_rate,
        seed: scenario.seed,
        speed_min: plant.speed_min().into(),
        speed_max: plant.speed_max().into(),
        plant_mass: plant.mass(),
        believed_mass: scenario.believed.mass(),
        floor: scenario.envelope.floor,
    };
    let mut rec = Recorder {
        series: Series {
            samples: Vec::with_capacity((timing.steps / timing.record_every + 2) as usize),
        },
        sink,
    };
    let mut stop: Option<SimError> = None;
    if let Some(s) = rec.sink.as_mut() {
        if let Err(e) = s.begin(&info) {
            stop = Some(e);
        }
    }

    let mut x = scenario.initial;
    let mut w = initial_speeds(&plant);
    let mut measured = x;
    let mut cmd = Command {
        wrench: Wrench::default(),
        achieved: Wrench::default(),
        rotor_speeds: w,
        limits: Limits::default(),
    };
    let mut diagnostics = Diagnostics::<f64>::default();
    let (mut updates, mut saturated) = (0u64, 0u64);
    let (mut solve_total, mut solve_max, mut solve_last) = (0.0f64, 0.0f64, 0.0f64);
    let mut reference = Reference::<f64>::default();
    let mut disturbance = Disturbance::none();
    let mut k: u64 = 0;
    let mut stop_time = 0.0;
    let mut stuck_speed: Option<f64> = None;
    let end_time = timing.steps as f64 * h;
    let (mut settle_speed, mut settle_tilt) = (0.0f64, 0.0f64);

    let sample_now = |t: f64,
                      x: &State<f64>,
                      measured: &State<f64>,
                      reference: &Reference<f64>,
                      cmd: &Command<f64>,
                      w: &Vector4<f64>,
                      diagnostics: &Diagnostics<f64>,
                      solve_time: f64,
                      disturbance: &Disturbance<f64>| {
        let params = if t >= fault_time {
            faulted.as_ref().unwrap_or(&plant)
        } else {
            &plant
        };
        Sample {
            t,
            state: *x,
            measured: *measured,
            reference: *reference,
            demanded: cmd.wrench,
            achieved: cmd.achieved,
            applied: params.mixer().wrench(w),
            rotor_command: cmd.rotor_speeds,
            rotor_speeds: *w,
            limits: cmd.limits,
            diagnostics: *diagnostics,
            solve_time,
            disturbance: *disturbance,
        }
    };

    while stop.is_none() {
        let t = k as f64 * h;
        stop_time = t;
        reference = match trajectory.sample(t) {
            Ok(r) => r,
            Err(error) => {
                stop = Some(SimError::Trajectory { time: t, error });
                break;
            }
        };
        if let Some(floor) = scenario.envelope.floor {
            if x.position.z < floor {
                stop = Some(SimError::Crashed {
                    time: t,
                    z: x.position.z,
                    floor,
                });
                break;
            }
        }
        let distance = (reference.position - x.position).norm();
        if !(distance <= scenario.envelope.max_distance) {
            stop = Some(SimError::Diverged {
                time: t,
                distance,
                limit: scenario.envelope.max_distance,
            });
            break;
        }
        if k < timing.steps && k.is_multiple_of(timing.control_every) {
            let fresh = match &scenario.noise {
                Some(n) => n.apply(&x, &mut noise_rng),
                None => x,
            };
            measured = SensorFault::apply(&scenario.sensor_faults, t, fresh, &measured);
            let start = Instant::now();
            let out = controller.update(t, &measured, &reference);
            solve_last = start.elapsed().as_secs_f64();
            match out {
                Ok(c) => {
                    if !(c.rotor_speeds.iter().all(|v| v.is_finite())
                        && c.wrench.is_finite()
                        && c.achieved.is_finite())
                    {
                        stop = Some(SimError::NonFinite {
                            time: t,
                            what: "controller command".to_string(),
                        });
                        break;
                    }
                    cmd = c;
                }
                Err(error) => {
                    stop = Some(SimError::Controller { time: t, error });
                    break;
                }
            }
            diagnostics = controller.diagnostics();
            updates += 1;
            if cmd.limits.any() {
                saturated += 1;
            }
            solve_total += solve_last;
            solve_max = solve_max.max(solve_last);
        }
        disturbance = dist.at(&scenario.disturbances, t);
        if let Err(e) = metrics.push(h, &x.to_vector(), &reference, &cmd.achieved.to_vector()) {
            stop = Some(SimError::Metrics(e));
            break;
        }
        if k.is_multiple_of(timing.record_every) || k == timing.steps {
            let s = sample_now(
                t,
                &x,
                &measured,
                &reference,
                &cmd,
                &w,
                &diagnostics,
                solve_last,
                &disturbance,
            );
            if let Err(e) = rec.push(s) {
                stop = Some(e);
                break;
            }
        }
        if let Some(settle) = &scenario.envelope.settle {
            if t >= end_time - settle.window - 0.5 * h {
                settle_speed = settle_speed.max(x.velocity.norm());
                settle_tilt = settle_tilt.max(x.tilt());
            }
        }
        if k == timing.steps {
            if let Some(settle) = &scenario.envelope.settle {
                if !(settle_speed <= settle.max_speed && settle_tilt <= settle.max_tilt) {
                    stop = Some(SimError::Unsettled {
                        time: t,
                        speed: settle_speed,
                        tilt: settle_tilt,
                    });
                }
            }
            break;
        }
        let params = if t >= fault_time {
            faulted.as_ref().unwrap_or(&plant)
        } else {
            &plant
        };
        let mut drive = cmd.rotor_speeds;
        if let Some(s) = &scenario.stuck {
            if t >= s.time {
                let r = s.rotor;
                let speed = *stuck_speed.get_or_insert_with(|| {
                    s.speed
                        .unwrap_or(w[r])
                        .clamp(params.speed_min()[r], params.speed_max()[r])
                });
                // Seized: no lag towards the stuck speed, it is the speed.
                w[r] = speed;
                drive[r] = speed;
            }
        }
        match plant_step(params, &x, &w, &drive, &disturbance, h) {
            Ok((nx, nw)) => {
                x = nx;
                w = nw;
            }
            Err(e) => {
                stop = Some(plant_error(t, e));
                break;
            }
        }
        dist.advance(&scenario.disturbances);
        k += 1;
    }

    // Keep the instant the run stopped at (the state that left the envelope).
    if stop.is_some() && rec.last_time() != Some(stop_time) {
        let s = sample_now(
            stop_time,
            &x,
            &measured,
            &reference,
            &cmd,
            &w,
            &diagnostics,
            solve_last,
            &disturbance,
        );
        if let Err(e) = rec.push(s) {
            stop.get_or_insert(e);
        }
    }

    let summary = metrics
        .summary()
        .ok()
        .map(|s| Metrics::from_summary(&s, saturated, updates, solve_total, solve_max));
    let end = match stop {
        None => End::Completed,
        Some(error) => End::Stopped {
            time: stop_time,
            error,
        },
    };
    let Recorder { series, sink } = rec;
    let mut run = Run {
        scenario: scenario.name.clone(),
        controller: name.to_string(),
        series,
        metrics: summary,
        end,
        steps: k,
        controller_rate: timing.controller_rate,
        plant_rate: scenario.plant_rate,
        wall_time: 0.0,
    };
    run.wall_time = wall.elapsed().as_secs_f64();
    if let Some(s) = sink {
        if let Err(error) = s.end(&run) {
            if run.end.is_completed() {
                run.end = End::Stopped {
                    time: stop_time,
                    error,
                };
            }
        }
    }
    Ok(run)
}
