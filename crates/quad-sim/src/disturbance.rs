//! Disturbances and faults: wind (constant, discrete gusts, turbulence),
//! external force and torque pulses, sensor noise on the state the
//! controller sees, a rotor that loses thrust, a rotor stuck at one speed,
//! and state-estimate faults (a stale estimate, NaN from the estimator).
//!
//! Wind only pushes an airframe that has drag: quad-model applies every
//! drag term to the air-relative velocity `v - wind`
//! ([`quad_model::Disturbance::wind`]). A drag-free airframe such as
//! [`quad_model::Params::belkheiri2012`] feels no wind at all, which is why
//! the wind scenario flies [`quad_model::Params::belkheiri2012_with_drag`].

use crate::error::SimError;
use crate::rng::Rng;
use nalgebra::Vector3;
use quad_model::{Disturbance, Params, State};

/// A discrete "1 - cosine" gust, the standard shape of airworthiness
/// codes (e.g. EASA CS-25.341): `w(t) = A/2 (1 - cos(2 pi (t - t0) / d))`
/// for `t0 <= t <= t0 + d`, zero outside, so the gust rises from and returns
/// to zero smoothly and peaks at `A` half-way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    /// Start time, s.
    pub start: f64,
    /// Length, s.
    pub duration: f64,
    /// Peak wind velocity, world frame, m/s.
    pub peak: Vector3<f64>,
}

impl Gust {
    /// The gust's wind velocity at `t`.
    pub fn at(&self, t: f64) -> Vector3<f64> {
        if t < self.start || t > self.start + self.duration {
            return Vector3::zeros();
        }
        let phase = std::f64::consts::TAU * (t - self.start) / self.duration;
        self.peak * (0.5 * (1.0 - phase.cos()))
    }
}

/// Random turbulence as a first-order Gauss-Markov process per axis,
/// `w' = -w / tau + sigma sqrt(2 / tau) n(t)`, discretised exactly at the
/// plant step (`w_k+1 = a w_k + sigma sqrt(1 - a^2) n_k`, `a = exp(-h / tau)`):
/// the simplest model with the right variance `sigma^2` and correlation time
/// `tau` (a one-pole stand-in for the Dryden spectrum).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turbulence {
    /// Standard deviation per axis (x, y, z), m/s.
    pub sigma: Vector3<f64>,
    /// Correlation time, s.
    pub time_constant: f64,
}

/// Wind: constant part, discrete gusts and optional turbulence, all summed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Wind {
    /// Constant wind velocity, world frame, m/s.
    pub constant: Vector3<f64>,
    /// Discrete gusts.
    pub gusts: Vec<Gust>,
    /// Random turbulence (seeded by the scenario's seed).
    pub turbulence: Option<Turbulence>,
}

/// An external force and torque applied for a time window (a push, a
/// bump, a payload swinging): force in the world frame, torque in the body
/// frame, as in [`quad_model::Disturbance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pulse {
    /// Start time, s.
    pub start: f64,
    /// Length, s.
    pub duration: f64,
    /// Force on the centre of mass, world frame, N.
    pub force: Vector3<f64>,
    /// Torque about the centre of mass, body frame, N m.
    pub torque: Vector3<f64>,
}

impl Pulse {
    fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }
}

/// Additive white Gaussian noise on the state the controller sees (the plant
/// integrates the true state). Standard deviations per group; zero turns a
/// group off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorNoise {
    /// Position, m.
    pub position: f64,
    /// Velocity, m/s.
    pub velocity: f64,
    /// Euler angles, rad.
    pub attitude: f64,
    /// Body rates, rad/s.
    pub rates: f64,
}

impl SensorNoise {
    /// Typical of a small vehicle with motion capture and an IMU: 5 mm,
    /// 1 cm/s, 0.1 deg, 0.3 deg/s.
    pub fn typical() -> Self {
        Self {
            position: 0.005,
            velocity: 0.01,
            attitude: 0.1_f64.to_radians(),
            rates: 0.3_f64.to_radians(),
        }
    }

    /// `state` plus one draw of the noise.
    pub fn apply(&self, state: &State<f64>, rng: &mut Rng) -> State<f64> {
        let mut out = *state;
        let mut add = |v: &mut Vector3<f64>, s: f64| {
            if s > 0.0 {
                for k in 0..3 {
                    v[k] += s * rng.normal();
                }
            }
        };
        add(&mut out.position, self.position);
        add(&mut out.velocity, self.velocity);
        add(&mut out.euler, self.attitude);
        add(&mut out.rates, self.rates);
        out
    }

    fn validate(&self) -> Result<(), SimError> {
        for (name, v) in [
            ("position", self.position),
            ("velocity", self.velocity),
            ("attitude", self.attitude),
            ("rates", self.rates),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::invalid(format!(
                    "sensor noise on {name} must be finite and non-negative, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// From `time` on, rotor `rotor` (0-based, in the airframe's numbering)
/// delivers `thrust_scale` of its nominal thrust (a chipped propeller, a
/// failing ESC). Its drag torque is scaled alike, since a rotor's reaction
/// torque and thrust both come from the same blade loading.
///
/// `thrust_scale` must be in (0, 1]: quad-model's validated airframe needs a
/// positive thrust coefficient (a zero column would make the mixer
/// singular), so a total loss is written as a small scale such as 0.01.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorFault {
    /// Rotor index, 0-based.
    pub rotor: usize,
    /// Onset time, s.
    pub time: f64,
    /// Fraction of the nominal thrust that remains, in (0, 1].
    pub thrust_scale: f64,
}

impl RotorFault {
    /// The plant airframe after the fault.
    pub fn apply(&self, plant: &Params<f64>) -> Result<Params<f64>, SimError> {
        if self.rotor >= 4 {
            return Err(SimError::invalid(format!(
                "faulty rotor index {} is not 0..=3",
                self.rotor
            )));
        }
        if !(self.thrust_scale > 0.0 && self.thrust_scale <= 1.0) {
            return Err(SimError::invalid(format!(
                "rotor fault thrust scale must be in (0, 1], got {}",
                self.thrust_scale
            )));
        }
        if !self.time.is_finite() {
            return Err(SimError::invalid("rotor fault time must be finite"));
        }
        let mut frame = *plant.airframe();
        let r = &mut frame.rotors[self.rotor];
        r.k_thrust *= self.thrust_scale;
        r.k_torque *= self.thrust_scale;
        Ok(Params::new(frame)?)
    }
}

/// From `time` on, rotor `rotor` (0-based) turns at one speed whatever it
/// is commanded: a seized ESC throttle or a motor whose controller has
/// locked up. `speed: None` freezes it at its speed at the onset;
/// `Some(w)` sets it to `w` rad/s (clamped to the rotor's limits). The
/// controllers are not told: they see the fault only through the motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StuckRotor {
    /// Rotor index, 0-based.
    pub rotor: usize,
    /// Onset time, s.
    pub time: f64,
    /// The speed it sticks at, rad/s, or `None` for its speed at onset.
    pub speed: Option<f64>,
}

impl StuckRotor {
    pub(crate) fn validate(&self) -> Result<(), SimError> {
        if self.rotor >= 4 {
            return Err(SimError::invalid(format!(
                "stuck rotor index {} is not 0..=3",
                self.rotor
            )));
        }
        if !self.time.is_finite() {
            return Err(SimError::invalid("stuck rotor time must be finite"));
        }
        if let Some(w) = self.speed {
            if !(w.is_finite() && w >= 0.0) {
                return Err(SimError::invalid(format!(
                    "stuck rotor speed must be finite and non-negative, got {w}"
                )));
            }
        }
        Ok(())
    }
}

/// What a faulty state estimate delivers to the controller.
///
/// Both are faults of the estimate (a lost position source, a stalled or
/// diverged filter), not of the gyro: the body rates the gyro measures
/// keep streaming, delayed and noisy like the estimate
/// ([`crate::SimController::update_with_gyro`]). A controller flown
/// directly reads the estimate alone, frozen rates included; an autopilot
/// ([`crate::autopilot`]) closes its rate loop on the gyro while its outer
/// and attitude loops read the frozen estimate, as on PX4, whose rate
/// controller reads the gyro and not the estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EstimateFault {
    /// The estimate stops updating: the controller keeps seeing the last
    /// state from before the fault (a sensor dropout, a stalled estimator).
    /// The gyro does not stop.
    Stale,
    /// Every component of the estimate is NaN (a diverged filter, a
    /// corrupted packet).
    NotANumber,
}

/// A state-estimate fault active for `start <= t < start + duration`. The
/// plant is unaffected; only the state estimate handed to the controller
/// changes (after the sensor noise, which a stale estimate does not
/// refresh); the gyro's body rates do not (see [`EstimateFault`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFault {
    /// Start, s.
    pub start: f64,
    /// Length, s.
    pub duration: f64,
    /// What the controller sees meanwhile.
    pub kind: EstimateFault,
}

impl SensorFault {
    /// Whether the fault is active at `t`.
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }

    pub(crate) fn validate(&self) -> Result<(), SimError> {
        if !(self.start.is_finite() && self.duration.is_finite() && self.duration > 0.0) {
            return Err(SimError::invalid(
                "a sensor fault needs a finite start and a positive, finite duration",
            ));
        }
        Ok(())
    }

    /// The state the controller sees at `t` given the fresh estimate
    /// `fresh` and the one it saw last, `last`, under `faults`.
    pub fn apply(
        faults: &[SensorFault],
        t: f64,
        fresh: State<f64>,
        last: &State<f64>,
    ) -> State<f64> {
        match faults.iter().find(|f| f.active(t)).map(|f| f.kind) {
            None => fresh,
            Some(EstimateFault::Stale) => *last,
            Some(EstimateFault::NotANumber) => {
                State::from_vector(&nalgebra::SVector::<f64, 12>::from_element(f64::NAN))
            }
        }
    }
}

/// Everything that acts on the plant from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Disturbances {
    /// Wind.
    pub wind: Wind,
    /// Force and torque pulses.
    pub pulses: Vec<Pulse>,
}

impl Disturbances {
    /// No disturbance.
    pub fn none() -> Self {
        Self::default()
    }

    pub(crate) fn validate(&self, noise: Option<&SensorNoise>) -> Result<(), SimError> {
        let finite3 = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite3(&self.wind.constant) {
            return Err(SimError::invalid("constant wind must be finite"));
        }
        for g in &self.wind.gusts {
            let ok = g.start.is_finite() && g.duration > 0.0 && g.duration.is_finite();
            if !ok || !finite3(&g.peak) {
                return Err(SimError::invalid(
                    "a gust needs a finite start, a positive duration and a finite peak",
                ));
            }
        }
        if let Some(t) = &self.wind.turbulence {
            let ok = t.time_constant > 0.0 && t.time_constant.is_finite();
            if !ok || !t.sigma.iter().all(|s| s.is_finite() && *s >= 0.0) {
                return Err(SimError::invalid(
                    "turbulence needs a positive time constant and finite non-negative sigmas",
                ));
            }
        }
        for p in &self.pulses {
            let ok = p.start.is_finite() && p.duration > 0.0 && p.duration.is_finite();
            if !(ok && finite3(&p.force) && finite3(&p.torque)) {
                return Err(SimError::invalid(
                    "a pulse needs a finite start, a positive duration and finite force and torque",
                ));
            }
        }
        if let Some(n) = noise {
            n.validate()?;
        }
        Ok(())
    }
}

/// The time-stepped part of [`Disturbances`]: turbulence has memory, so it
/// is advanced once per plant step with its own random stream.
#[derive(Clone, Debug)]
pub(crate) struct DisturbanceState {
    turbulence: Vector3<f64>,
    decay: f64,
    drive: Vector3<f64>,
    rng: Rng,
}

impl DisturbanceState {
    pub(crate) fn new(d: &Disturbances, h: f64, rng: Rng) -> Self {
        let (decay, drive, mut rng) = match &d.wind.turbulence {
            Some(t) => {
                let a = (-h / t.time_constant).exp();
                (a, t.sigma * (1.0 - a * a).sqrt(), rng)
            }
            None => (0.0, Vector3::zeros(), rng),
        };
        // Start the process in its stationary distribution.
        let turbulence = match &d.wind.turbulence {
            Some(t) => Vector3::from_fn(|k, _| t.sigma[k] * rng.normal()),
            None => Vector3::zeros(),
        };
        Self {
            turbulence,
            decay,
            drive,
            rng,
        }
    }

    /// The disturbance acting during the step that starts at `t`.
    pub(crate) fn at(&self, d: &Disturbances, t: f64) -> Disturbance<f64> {
        let mut out = Disturbance::none();
        out.wind = d.wind.constant + self.turbulence;
        for g in &d.wind.gusts {
            out.wind += g.at(t);
        }
        for p in &d.pulses {
            if p.active(t) {
                out.force += p.force;
                out.torque += p.torque;
            }
        }
        out
    }

    /// Advances the turbulence by one plant step.
    pub(crate) fn advance(&mut self, d: &Disturbances) {
        if d.wind.turbulence.is_some() {
            for k in 0..3 {
                self.turbulence[k] =
                    self.decay * self.turbulence[k] + self.drive[k] * self.rng.normal();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gust_shape() {
        let g = Gust {
            start: 1.0,
            duration: 2.0,
            peak: Vector3::new(0.0, 4.0, 0.0),
        };
        assert_eq!(g.at(0.5), Vector3::zeros());
        assert!((g.at(2.0).y - 4.0).abs() < 1e-12);
        assert!(g.at(1.0).norm() < 1e-12 && g.at(3.0).norm() < 1e-12);
        assert_eq!(g.at(3.5), Vector3::zeros());
    }

    #[test]
    fn fault_scales_one_rotor_and_rejects_bad_input() {
        let p = Params::<f64>::belkheiri2012();
        let f = RotorFault {
            rotor: 1,
            time: 0.0,
            thrust_scale: 0.5,
        };
        let q = f.apply(&p).unwrap();
        assert_eq!(q.rotors()[1].k_thrust, 0.5 * p.rotors()[1].k_thrust);
        assert_eq!(q.rotors()[0].k_thrust, p.rotors()[0].k_thrust);
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            let f = RotorFault {
                thrust_scale: bad,
                ..f
            };
            assert!(f.apply(&p).is_err());
        }
        assert!(RotorFault { rotor: 4, ..f }.apply(&p).is_err());
    }

    #[test]
    fn turbulence_has_its_variance() {
        let d = Disturbances {
            wind: Wind {
                turbulence: Some(Turbulence {
                    sigma: Vector3::new(1.0, 2.0, 0.0),
                    time_constant: 0.5,
                }),
                ..Wind::default()
            },
            pulses: vec![],
        };
        let mut s = DisturbanceState::new(&d, 0.01, Rng::new(3));
        let (mut sx, mut sy) = (0.0, 0.0);
        let n = 100_000;
        for _ in 0..n {
            s.advance(&d);
            let w = s.at(&d, 0.0).wind;
            sx += w.x * w.x;
            sy += w.y * w.y;
            assert_eq!(w.z, 0.0);
        }
        assert!((sx / n as f64 - 1.0).abs() < 0.15);
        assert!((sy / n as f64 - 4.0).abs() < 0.6);
    }
}
