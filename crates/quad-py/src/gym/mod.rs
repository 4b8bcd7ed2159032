//! N quadrotor plants stepped together in one Rust call (`VecPlant`, in
//! `vec_plant`; this module holds the fleet it steps), the
//! engine of `quadctl.gym` (the Gymnasium environments are thin Python
//! classes over it, `python/quadctl/gym.py`).
//!
//! Each vehicle is an independent copy of a quad-sim [`RScenario`]'s plant:
//! the SO(3) truth model ([`quad_model::rigid_plant_step`], RK4 at the
//! scenario's plant rate, rotor speeds clamped and following the motor lag),
//! its constant wind, and its envelope ([`quad_sim::scenario::Envelope::check`], the same check
//! as the engine's: floor and distance to the reference; a plant error or a
//! non-finite state ends the episode too). An environment step holds the
//! action for `plant_rate / control_rate` plant steps. The plant steps of
//! four vehicles at a time go through [`PlantLanes`](quad_model::PlantLanes) (compiled for AVX2
//! where the CPU has it): the scalar step's bits, at a fraction of its
//! cost per vehicle.
//!
//! Vehicle `i`'s episode `e` draws everything random (dispersion, start,
//! random trajectory, latency) from its own stream `Rng::stream(seed, i <<
//! 32 | e)`: a vehicle's history depends only on the seed, its index and
//! the actions it was given, never on the number of vehicles or threads. So
//! vehicle 0 of N with seed `s` is the single environment with seed `s`,
//! bit for bit.
//!
//! # Observed through the sensors
//!
//! With [`Observation::Estimate`] each vehicle also carries quad-sim's
//! [`Estimator`]: its sensor streams ([`quad_sim::sensors`]: IMU, mocap or
//! GPS and barometer, with their noise, biases and latency) drawn from the
//! truth after every plant step, and quad-estimate's error-state EKF fusing
//! them, stepped inside the same vectorized call. The observation is then
//! the filter's estimate (the rate loop of the CTBR action reads the
//! bias-corrected gyro too); reward and termination stay on the truth.
//! The sensors' noise is drawn from the vehicle's stream after the rest
//! of its episode, so the true-state draws do not change with the option.
//!
//! The filter's history of delayed measurements is what costs memory
//! (each filter state a 15 x 15 f64 covariance): a vehicle keeps
//! [`SHORT_HISTORY`] IMU intervals when its sensors' latency fits in them
//! (mocap's 10 ms), else [`LONG_HISTORY`] (GPS's 100 ms) with the filter
//! state kept at every [`LONG_STRIDE`]-th only (quad-estimate's
//! `Delayed` replays from the kept state before a delayed measurement:
//! the same estimate to the bit), and no event log. [`VecPlant`]'s
//! `bytes_per_vehicle` counts it.

use crate::convert::{array_any, guarded, rows_out, value_error, vec1_out};
use crate::errors;
use nalgebra::{Vector3, Vector4};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_control::allocation::Allocator;
use quad_control::pid_cascade::PidCascadeGains;
use quad_control::rate_loop::RateLoop;
use quad_control::setpoint::{Adapter, NormalizedWrench};
use quad_control::trajectory::{MinJerkWaypoints, Trajectory, Waypoint};
use quad_control::{ControlError, Reference};
use quad_model::lanes::Wide;
use quad_model::{Disturbance, ModelError, Params, RigidState, State, Wrench};
use quad_sim::estimation::{Estimation, Estimator, HISTORY};
use quad_sim::latency::DelayLine;
use quad_sim::rng::Rng;
use quad_sim::scenario::Scenario as RScenario;
use quad_sim::sweep::{disperse, Dispersion};
use quad_sim::SimError;

/// Why an episode ended, by code (index): `REASONS[code]`. Code 0: it has
/// not ended (or was truncated by the time limit, which is not a failure).
pub const REASONS: [&str; 8] = [
    "",
    "crashed",
    "diverged",
    "non-finite",
    "plant",
    "controller",
    "trajectory",
    "estimator",
];

/// Code of [`REASONS`]' `"estimator"`: the filter refused a sample or its
/// estimate is not finite.
const ESTIMATOR: u8 = 7;

/// IMU intervals of history of a vehicle's filter when its sensors'
/// latency fits (16 ms at 1 kHz, above mocap's 10 ms): the estimator
/// takes 38 KB instead of the 338 KB of quad-sim's [`HISTORY`].
pub const SHORT_HISTORY: usize = 16;

/// Slots per kept filter state of the long history: a delayed fusion
/// propagates up to 7 intervals more than with every state kept (a GPS
/// fusion replays about 100 anyway).
pub const LONG_STRIDE: usize = 8;

/// IMU intervals of history when [`SHORT_HISTORY`] does not cover the
/// latency: quad-sim's [`HISTORY`] and a stride more, so that the
/// history spans at least [`HISTORY`] (the drop of a stride of slots at
/// once leaves `N - 7`) and every estimation the engine accepts fits.
pub const LONG_HISTORY: usize = HISTORY + LONG_STRIDE;

/// Filter states kept in the long history, one per [`LONG_STRIDE`]
/// slots: the estimator takes 69 KB instead of the 338 KB of keeping all
/// 160 (quad-sim's `keeping_every_8th_state_gives_the_gps_estimate_bit_for_bit`).
pub const LONG_STATES: usize = LONG_HISTORY / LONG_STRIDE;

const _: () = assert!(Estimator::<LONG_HISTORY, LONG_STATES>::WINDOW >= HISTORY);

/// Length of the observation: position and velocity errors (world), the
/// attitude quaternion `[w, x, y, z]` with `w >= 0`, body rates.
pub const OBS: usize = 13;

/// The action spaces, every component in `[-1, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Action {
    /// Each rotor's speed, `-1` its lower limit, `1` its upper.
    RotorSpeeds,
    /// Thrust `(a0 + 1) / 2` of the largest, torques `a1..a3` of the
    /// largest per axis, allocated to the rotors.
    NormalizedWrench,
    /// Collective thrust `(a0 + 1) / 2` of the largest and body rates
    /// `a1..a3` times `max_rates`, through the rate loop at the plant rate.
    Ctbr,
}

impl Action {
    fn from_name(s: &str) -> PyResult<Self> {
        match s {
            "rotor-speeds" => Ok(Self::RotorSpeeds),
            "normalized-wrench" => Ok(Self::NormalizedWrench),
            "ctbr" => Ok(Self::Ctbr),
            _ => Err(value_error(format!(
                "action must be \"rotor-speeds\", \"normalized-wrench\" or \"ctbr\", got {s:?}"
            ))),
        }
    }
}

/// What a vehicle's observation is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observation {
    /// The true state.
    State,
    /// The estimate of quad-sim's [`Estimator`] (sensors and EKF).
    Estimate,
}

impl Observation {
    fn from_name(s: &str) -> PyResult<Self> {
        match s {
            "state" => Ok(Self::State),
            "estimate" => Ok(Self::Estimate),
            _ => Err(value_error(format!(
                "observation must be \"state\" or \"estimate\", got {s:?}"
            ))),
        }
    }
}

/// A vehicle's estimator, its history the shortest that covers its
/// sensors' latency (see the [module documentation](self)).
enum Filter {
    Short(Estimator<SHORT_HISTORY>),
    Long(Estimator<LONG_HISTORY, LONG_STATES>),
}

impl Filter {
    fn new(
        e: &Estimation,
        short: bool,
        x: &RigidState<f64>,
        h: f64,
        gravity: f64,
        rng: Rng,
    ) -> Result<Self, SimError> {
        Ok(if short {
            Self::Short(Estimator::new(e, x, h, gravity, rng)?.without_events())
        } else {
            Self::Long(Estimator::new(e, x, h, gravity, rng)?.without_events())
        })
    }

    fn step(&mut self, k: u64, x: &RigidState<f64>) -> Result<(), SimError> {
        match self {
            Self::Short(f) => f.step(k, x),
            Self::Long(f) => f.step(k, x),
        }
    }

    fn estimate(&self) -> RigidState<f64> {
        match self {
            Self::Short(f) => f.estimate(),
            Self::Long(f) => f.estimate(),
        }
    }

    fn footprint(&self) -> usize {
        match self {
            Self::Short(f) => f.footprint(),
            Self::Long(f) => f.footprint(),
        }
    }
}

/// The tasks.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Task {
    /// Hold the scenario's reference from a random start.
    Hover,
    /// Follow the scenario's trajectory from a perturbed start.
    Track,
    /// Follow random rest-to-rest minimum-jerk segments.
    MinJerk,
}

impl Task {
    fn from_name(s: &str) -> PyResult<Self> {
        match s {
            "hover" => Ok(Self::Hover),
            "track" => Ok(Self::Track),
            "min-jerk" => Ok(Self::MinJerk),
            _ => Err(value_error(format!(
                "task must be \"hover\", \"track\" or \"min-jerk\", got {s:?}"
            ))),
        }
    }
}

/// Waypoints of a random minimum-jerk episode (the start and these).
const MIN_JERK_POINTS: usize = 4;

/// Spreads of the random start, each a half-width of a uniform draw.
#[derive(Clone, Copy, Debug)]
struct Start {
    /// Position offset from the reference per axis, m.
    position: Vector3<f64>,
    /// Velocity per axis, m/s.
    velocity: f64,
    /// Roll and pitch, rad.
    tilt: f64,
    /// Yaw offset from the reference's, rad.
    yaw: f64,
    /// Body rates per axis, rad/s.
    rates: f64,
}

/// Everything shared by the vehicles.
struct Config {
    base: RScenario,
    task: Task,
    action: Action,
    substeps: u64,
    h: f64,
    max_steps: u64,
    dispersion: Dispersion,
    motor: f64,
    latency_steps: u64,
    start: Start,
    max_rates: Vector3<f64>,
    /// Half-width of the random waypoints' box around the start, m.
    box_half: Vector3<f64>,
    /// Time between random waypoints, s.
    segment: f64,
    base_command_delay: u64,
    /// The sensors and filter of [`Observation::Estimate`], and whether
    /// [`SHORT_HISTORY`] covers their latency.
    estimation: Option<(Estimation, bool)>,
}

enum Path {
    Scenario,
    MinJerk(MinJerkWaypoints<f64, MIN_JERK_POINTS>),
}

/// One vehicle.
struct Vehicle {
    plant: Params<f64>,
    adapter: Adapter<f64>,
    allocator: Allocator<f64>,
    rate: RateLoop<f64>,
    x: RigidState<f64>,
    w: Vector4<f64>,
    wind: Vector3<f64>,
    delay: DelayLine<Vector4<f64>>,
    path: Path,
    /// The estimator, observing with [`Observation::Estimate`].
    filter: Option<Filter>,
    k: u64,
    episode: u64,
    /// The episode ended at the last step: the next step resets it.
    ended: bool,
    /// Its lane of its [`Group`] holds it (packed at its first step): the
    /// airframe, and for the CTBR action the rate loop and allocator, whose
    /// memory then lives there (`rate` keeps the episode's start).
    packed: bool,
}

/// What a step gives for one vehicle.
#[derive(Clone, Copy, Default)]
struct Out {
    obs: [f64; OBS],
    reward: f64,
    terminated: bool,
    truncated: bool,
    reason: u8,
}

fn code_of(e: &SimError) -> u8 {
    let k = e.kind();
    REASONS.iter().position(|r| *r == k).unwrap_or(4) as u8
}

fn model_code(e: &ModelError) -> u8 {
    match e {
        ModelError::NonFiniteInput { .. } => 3,
        _ => 4,
    }
}

impl Config {
    /// The reference of `path` at time `t`.
    fn sample(
        &self,
        path: &Path,
        t: f64,
    ) -> Result<Reference<f64>, quad_control::trajectory::TrajectoryError> {
        match path {
            Path::Scenario => self.base.trajectory.sample(t),
            Path::MinJerk(m) => m.sample(t),
        }
    }

    fn reference(&self, v: &Vehicle, t: f64) -> Result<Reference<f64>, u8> {
        self.sample(&v.path, t).map_err(|_| 6)
    }

    /// A fresh vehicle for episode `episode` of vehicle `index`.
    fn vehicle(&self, seed: u64, index: usize, episode: u64) -> Result<Vehicle, SimError> {
        let mut rng = Rng::stream(seed, ((index as u64) << 32) | (episode & 0xFFFF_FFFF));
        let s = disperse(&self.base, &self.dispersion, &mut rng)?;
        let (plant, _) = s.plant_airframes()?;
        let k_motor = 1.0 + rng.uniform_in(-self.motor, self.motor);
        let mut frame = *plant.airframe();
        for r in frame.rotors.iter_mut() {
            r.time_constant = r.time_constant.map(|t| t * k_motor);
        }
        let plant = Params::new(frame)?;
        let extra = if self.latency_steps > 0 {
            (rng.uniform() * (self.latency_steps + 1) as f64).floor() as u64
        } else {
            0
        };
        let delay_steps = (self.base_command_delay + extra).min(quad_sim::latency::MAX_DELAY_STEPS);
        let path = match self.task {
            Task::MinJerk => {
                let p0 = self
                    .base
                    .trajectory
                    .sample(0.0)
                    .map_err(|error| SimError::Trajectory { time: 0.0, error })?
                    .position;
                let mut pts = [Waypoint::new(0.0, p0, 0.0); MIN_JERK_POINTS];
                for (j, w) in pts.iter_mut().enumerate().skip(1) {
                    let d = Vector3::from_fn(|a, _| {
                        rng.uniform_in(-self.box_half[a], self.box_half[a])
                    });
                    *w = Waypoint::new(j as f64 * self.segment, p0 + d, 0.0);
                }
                Path::MinJerk(
                    MinJerkWaypoints::new(&pts)
                        .map_err(|error| SimError::Trajectory { time: 0.0, error })?,
                )
            }
            _ => Path::Scenario,
        };
        let r0 = self
            .sample(&path, 0.0)
            .map_err(|error| SimError::Trajectory { time: 0.0, error })?;
        let st = &self.start;
        let u = |rng: &mut Rng, a: f64| rng.uniform_in(-a, a);
        let position = r0.position
            + Vector3::new(
                u(&mut rng, st.position.x),
                u(&mut rng, st.position.y),
                u(&mut rng, st.position.z),
            );
        let velocity = r0.velocity
            + Vector3::new(
                u(&mut rng, st.velocity),
                u(&mut rng, st.velocity),
                u(&mut rng, st.velocity),
            );
        let euler = Vector3::new(
            u(&mut rng, st.tilt),
            u(&mut rng, st.tilt),
            r0.yaw + u(&mut rng, st.yaw),
        );
        let rates = Vector3::new(
            u(&mut rng, st.rates),
            u(&mut rng, st.rates),
            u(&mut rng, st.rates),
        );
        let x = RigidState::from_euler(&State {
            position,
            velocity,
            euler,
            rates,
        })?;
        let w = plant.hover().unwrap_or_else(|_| {
            let (lo, hi) = (plant.speed_min(), plant.speed_max());
            (lo + hi) * 0.5
        });
        // Last, so that the other draws are those of the true-state option.
        let filter = match &self.estimation {
            Some((e, short)) => Some(Filter::new(
                e,
                *short,
                &x,
                self.h,
                plant.gravity(),
                Rng::stream(rng.next_u64(), 3),
            )?),
            None => None,
        };
        let gains = PidCascadeGains::<f64>::px4().rate;
        let ctl = |e: ControlError| SimError::ControllerSetup {
            controller: "gym".to_string(),
            error: e,
        };
        Ok(Vehicle {
            adapter: Adapter::new(&plant).map_err(ctl)?,
            allocator: Allocator::new(&plant),
            rate: RateLoop::new(plant.inertia(), &gains).map_err(ctl)?,
            plant,
            x,
            w,
            wind: s.disturbances.wind.constant,
            delay: DelayLine::new(delay_steps, w),
            path,
            filter,
            k: 0,
            episode,
            ended: false,
            packed: false,
        })
    }

    /// What `v` observes of its state: the truth, or its estimator's
    /// estimate.
    fn seen(v: &Vehicle) -> RigidState<f64> {
        match &v.filter {
            Some(f) => f.estimate(),
            None => v.x,
        }
    }

    /// Observation of `v` against `r` (the seen state's, [`Config::seen`])
    /// and reward (the truth's).
    fn observe(&self, v: &Vehicle, r: &Reference<f64>) -> ([f64; OBS], f64) {
        let x = Self::seen(v);
        let ep = x.position - r.position;
        let ev = x.velocity - r.velocity;
        let q = x.attitude.quaternion();
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        let w = x.rates;
        let obs = [
            ep.x,
            ep.y,
            ep.z,
            ev.x,
            ev.y,
            ev.z,
            s * q.w,
            s * q.i,
            s * q.j,
            s * q.k,
            w.x,
            w.y,
            w.z,
        ];
        // Positive and bounded, so that ending an episode early never pays
        // (with a cost that can go below -1 per step, a policy learns to
        // crash rather than fly on far from the reference).
        let (ep, ev, w) = (
            v.x.position - r.position,
            v.x.velocity - r.velocity,
            v.x.rates,
        );
        let cost = ep.norm() + 0.1 * ev.norm() + 0.5 * v.x.tilt() + 0.05 * w.norm();
        let reward = 1.0 / (1.0 + cost);
        (obs, reward)
    }

    /// The rotor command of action `a` (each in `[-1, 1]`) for `v`, at one
    /// plant step (the CTBR rate loop runs at every one).
    fn command(&self, v: &mut Vehicle, a: &[f64; 4]) -> Result<Vector4<f64>, u8> {
        let half = |x: f64| 0.5 * (x + 1.0);
        match self.action {
            Action::RotorSpeeds => {
                let (lo, hi) = (v.plant.speed_min(), v.plant.speed_max());
                Ok(Vector4::from_fn(|i, _| {
                    lo[i] + half(a[i]) * (hi[i] - lo[i])
                }))
            }
            Action::NormalizedWrench => {
                let n = NormalizedWrench {
                    thrust: half(a[0]),
                    torque: Vector3::new(a[1], a[2], a[3]),
                };
                let wrench = v.adapter.wrench(&n).map_err(|_| 5)?;
                Ok(v.allocator.allocate(&wrench).map_err(|_| 5)?.rotor_speeds)
            }
            Action::Ctbr => {
                let thrust = half(a[0]) * v.adapter.max_thrust();
                let sp = Vector3::new(a[1], a[2], a[3]).component_mul(&self.max_rates);
                let rates = Self::seen(v).rates;
                let torque = v.rate.torque(&sp, &rates, &Vector3::zeros(), self.h);
                let wrench = Wrench { thrust, torque };
                if !wrench.is_finite() {
                    return Err(3);
                }
                let alloc = v.allocator.allocate(&wrench).map_err(|_| 5)?;
                v.rate.integrate(&sp, &rates, &torque, &alloc, self.h);
                Ok(alloc.rotor_speeds)
            }
        }
    }

    /// One environment step of the vehicles `vs` (indices `first..`, at
    /// most [`LANES`] of them) with actions `acts`, or the reset of those
    /// whose episode ended at the last step, on their lane `group`. Each
    /// vehicle's history is the one it would have alone (the group holds
    /// only its packed airframe and, for the CTBR action, its rate loop
    /// and allocator): its plant steps are
    /// [`quad_model::rigid_plant_step`]'s bits ([`PlantLanes`](quad_model::PlantLanes) shares
    /// only the work) and its CTBR commands [`Config::command`]'s
    /// (quad-control's lanes), taken in the same order as its filter.
    #[inline(always)]
    fn step_lanes_in(
        &self,
        group: &mut Group,
        seed: u64,
        first: usize,
        vs: &mut [Vehicle],
        acts: &[[f64; 4]],
        outs: &mut [Out],
    ) {
        debug_assert!(vs.len() <= LANES && vs.len() == acts.len() && vs.len() == outs.len());
        // Which vehicles step in this call (not those reset), and the
        // reason a vehicle's episode ended in its plant steps, if it did.
        let mut stepping = [false; LANES];
        let mut stop: [Option<u8>; LANES] = [None; LANES];
        for (l, v) in vs.iter_mut().enumerate() {
            if v.ended {
                outs[l] = match self.vehicle(seed, first + l, v.episode + 1) {
                    Ok(fresh) => {
                        *v = fresh;
                        self.reset_out(v)
                    }
                    // Setups that worked once work again (the draws stay
                    // in the ranges checked at construction); should one
                    // not, the vehicle ends again at once rather than panic.
                    Err(e) => Out {
                        terminated: true,
                        reason: code_of(&e),
                        ..Out::default()
                    },
                };
            } else {
                stepping[l] = true;
            }
        }
        let ctbr = self.action == Action::Ctbr;
        let Group { plant, lanes } = group;
        for (l, v) in vs.iter_mut().enumerate() {
            if stepping[l] {
                if !v.packed {
                    let dist = Disturbance {
                        wind: v.wind,
                        ..Disturbance::none()
                    };
                    plant.load(l, Some((&v.plant, &dist)));
                    if ctbr {
                        lanes.load(l, v);
                    }
                    v.packed = true;
                }
                // The lanes hold the state over the plant steps; it is
                // written back once, after them, unless the estimator or
                // the scalar `command` reads it in between.
                plant.set_state(l, &v.x, &v.w);
            }
        }
        if ctbr {
            lanes.act(self, acts, &stepping);
        }
        // The rotor commands the plant steps take, in lanes.
        let mut drive = [Wide::splat(0.0); 4];
        for _ in 0..self.substeps {
            match ctbr {
                // The CTBR action closes the lanes' rates together
                // (quad-control's lanes: each lane the scalar `command`'s
                // bits), the true rates read from the plant's lanes.
                true => lanes.command(self, vs, plant.rates(), &stepping, &mut stop, &mut drive),
                false => {
                    for (l, v) in vs.iter_mut().enumerate() {
                        if !stepping[l] || stop[l].is_some() {
                            continue;
                        }
                        match self.command(v, &acts[l]) {
                            Ok(cmd) => {
                                v.delay.push(cmd);
                                let out = v.delay.output();
                                for (d, o) in drive.iter_mut().zip(out.iter()) {
                                    d.0[l] = *o;
                                }
                            }
                            Err(c) => stop[l] = Some(c),
                        }
                    }
                }
            }
            let steps: [Option<&Params<f64>>; LANES] = core::array::from_fn(|l| {
                let v = vs.get(l).filter(|_| stepping[l] && stop[l].is_none())?;
                Some(&v.plant)
            });
            if steps.iter().all(Option::is_none) {
                break;
            }
            let stepped = plant.advance_lanes(steps, &drive, self.h);
            for ((l, v), r) in vs.iter_mut().enumerate().zip(stepped) {
                match r {
                    None => {}
                    Some(Ok(())) => {
                        v.k += 1;
                        if !ctbr || v.filter.is_some() {
                            (v.x, v.w) = plant.state(l);
                        }
                        if let Some(f) = v.filter.as_mut() {
                            if f.step(v.k, &v.x).is_err() || !f.estimate().is_finite() {
                                stop[l] = Some(ESTIMATOR);
                            }
                        }
                    }
                    Some(Err(e)) => stop[l] = Some(model_code(&e)),
                }
            }
        }
        for (l, v) in vs.iter_mut().enumerate() {
            if stepping[l] {
                (v.x, v.w) = plant.state(l);
            }
        }
        for (l, v) in vs.iter_mut().enumerate() {
            if stepping[l] {
                outs[l] = self.finish_step(v, stop[l]);
            }
        }
    }

    /// The end of `v`'s environment step, `stop` the reason it ended in
    /// its plant steps if it did: the reference, the envelope, the
    /// observation and the reward.
    fn finish_step(&self, v: &mut Vehicle, stop: Option<u8>) -> Out {
        let t = v.k as f64 * self.h;
        let r = self.reference(v, t);
        let stop = stop.or_else(|| match &r {
            Err(c) => Some(*c),
            Ok(_) if !v.x.is_finite() => Some(3),
            Ok(r) => self
                .base
                .envelope
                .check(t, &v.x.position, &r.position)
                .err()
                .map(|e| code_of(&e)),
        });
        let (obs, reward) = match &r {
            Ok(r) if v.x.is_finite() => self.observe(v, r),
            _ => ([0.0; OBS], 0.0),
        };
        let obs = obs.map(|o| if o.is_finite() { o } else { 0.0 });
        let terminated = stop.is_some();
        let truncated = !terminated && v.k >= self.max_steps;
        v.ended = terminated || truncated;
        Out {
            obs,
            reward: if terminated {
                TERMINATION_PENALTY
            } else if reward.is_finite() {
                reward
            } else {
                0.0
            },
            terminated,
            truncated,
            reason: stop.unwrap_or(0),
        }
    }

    fn reset_out(&self, v: &Vehicle) -> Out {
        let (obs, _) = match self.reference(v, 0.0) {
            Ok(r) => self.observe(v, &r),
            Err(_) => ([0.0; OBS], 0.0),
        };
        Out {
            obs,
            ..Out::default()
        }
    }
}

impl Config {
    /// [`Config::step_lanes_in`], compiled for AVX2 where the CPU has it
    /// (the wheel targets the x86-64 baseline, SSE2): the lanes of the
    /// plant step, the rate loop and the allocator then fill 256-bit
    /// vectors. Not for FMA: every lane must keep the scalar code's
    /// roundings.
    fn step_lanes(
        &self,
        group: &mut Group,
        seed: u64,
        first: usize,
        vs: &mut [Vehicle],
        acts: &[[f64; 4]],
        outs: &mut [Out],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            #[target_feature(enable = "avx2")]
            fn avx2(
                cfg: &Config,
                group: &mut Group,
                seed: u64,
                first: usize,
                vs: &mut [Vehicle],
                acts: &[[f64; 4]],
                outs: &mut [Out],
            ) {
                cfg.step_lanes_in(group, seed, first, vs, acts, outs)
            }
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { avx2(self, group, seed, first, vs, acts, outs) };
        }
        self.step_lanes_in(group, seed, first, vs, acts, outs)
    }
}

/// The reward of the step that ends an episode by termination.
pub const TERMINATION_PENALTY: f64 = -10.0;

mod lanes;
mod vec_plant;
use lanes::{Group, LANES};
pub use vec_plant::VecPlant;
