//! A momentum-based observer of the external force and torque on the
//! vehicle, for use as a feed-forward ([`crate::observed`]).
//!
//! # The observer
//!
//! The model of [`quad_model::dynamics`] with the external force `F` (world
//! frame) and torque `tau_e` (body frame) as unknowns reads, in momentum form,
//!
//! ```text
//! d/dt (m v)     = f(x, u) + F          f = R e3 T + F_drag(x, T) - m g e3
//! d/dt (I omega) = g(x, u) + tau_e      g = tau - omega x (I omega + h e3)
//! ```
//!
//! The generalized-momentum observer of De Luca and Mattone (2003), used
//! for aerial robots by Tomić, Ott and Haddadin (2017, section IV), sets
//! `F^' = K (F - F^)` without measuring acceleration: with the residual
//! `r = m v(t) - m v(0) - integral (f + F^) dt`, `F^ = K r` obeys exactly that
//! first-order law, so a constant disturbance is recovered with time
//! constant `1/K` and measurement noise on `v` is low-pass filtered at `K`
//! (Chen 2000's nonlinear disturbance observer has the same error dynamics).
//!
//! Sampled with the command held between updates (the zero-order hold every
//! controller here runs under), one step of length `dt` from `x_k` to
//! `x_{k+1}` compares the measured momentum change with the integral of the
//! model over the step (trapezoid, both ends under the held command `u_k`):
//!
//! ```text
//! e_k     = m (v_{k+1} - v_k) - dt (f(x_k, u_k) + f(x_{k+1}, u_k)) / 2     (the momentum residual of the step)
//! F^_{k+1} = F^_k + a (e_k / dt - F^_k),       a = 1 - exp(-K dt)
//! ```
//!
//! and the same for the torque with `I omega` and `g`. For a constant
//! disturbance the estimation error shrinks by exactly `exp(-K dt)` per
//! step, whatever `dt`, so it converges with time constant `1/K` and never
//! overshoots. The estimate is then limited to [`ObserverConfig::max_force`]
//! and [`ObserverConfig::max_torque`] (scaled along its direction), so that a
//! crash or a stuck rotor does not turn into an absurd feed-forward.
//!
//! What the observer lumps into `F` and `tau_e` is everything the believed
//! model does not explain: a payload (a wrong mass shows as a vertical force
//! `-(m_true - m) (g + a_z)`), wind through the drag terms, a shifted centre
//! of mass, a weak motor. The estimate has [`Disturbance::wind`] zero: wind
//! is seen as the force it causes.
//!
//! ```
//! use quad_control::disturbance::{DisturbanceObserver, ObserverConfig};
//! use quad_model::{plant_step, Disturbance, Params, State};
//! use nalgebra::Vector3;
//!
//! let p = Params::<f64>::belkheiri2012();
//! let mut obs = DisturbanceObserver::new(&p, &ObserverConfig::standard(&p))?;
//! // A 0.5 N push along x on the hovering vehicle, the rotors held at trim.
//! let push = Disturbance { force: Vector3::new(0.5, 0.0, 0.0), ..Disturbance::none() };
//! let w = p.hover()?;
//! let (mut x, mut speeds) = (State::default(), w);
//! for _ in 0..100 {
//!     let (x1, s1) = plant_step(&p, &x, &speeds, &w, &push, 0.01)?;
//!     obs.update(0.01, &x, &x1, &p.mixer().wrench(&w), p.rotor_momentum(&w))?;
//!     (x, speeds) = (x1, s1);
//! }
//! // One second is ten time constants of the standard 10 rad/s.
//! assert!((obs.estimate().force.x - 0.5).abs() < 1e-3);
//! # Ok::<(), quad_control::ControlError>(())
//! ```
//!
//! References: A. De Luca, R. Mattone, "Sensorless robot collision
//! detection and hybrid force/motion control", ICRA 2005 (the momentum
//! observer); T. Tomić, C. Ott, S. Haddadin, "External wrench estimation,
//! collision detection, and reflex reaction for flying robots", IEEE T-RO
//! 33(6), 2017; W.-H. Chen, D. J. Ballance, P. J. Gawthrop, J. O'Reilly,
//! "A nonlinear disturbance observer for robotic manipulators", IEEE TIE
//! 47(4), 2000.

use crate::error::{check_fields, positive, ControlError};
use nalgebra::Vector3;
use quad_model::scalar::{all_finite, c, to_f64, Real};
use quad_model::{dynamics_wrench, Disturbance, Params, State, Wrench};

/// Bandwidths and limits of a [`DisturbanceObserver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverConfig<T> {
    /// Bandwidth `K` of the force estimate [rad/s]: a constant force is
    /// recovered with time constant `1/K`.
    pub force_bandwidth: T,
    /// Bandwidth of the torque estimate [rad/s].
    pub torque_bandwidth: T,
    /// Largest force estimate, N (its norm; a larger one is scaled down).
    pub max_force: T,
    /// Largest torque estimate [N m] (its norm).
    pub max_torque: T,
}

impl<T: Real> ObserverConfig<T> {
    /// 10 rad/s for both (0.1 s time constant: ten times slower than the
    /// attitude loops and about as fast as the position loops of the
    /// shipped controllers, so the estimate does not fight them), forces up
    /// to half the weight `m g`, torques up to `m g l / 2` with `l` the
    /// longest rotor arm.
    pub fn standard(params: &Params<T>) -> Self {
        let weight = params.mass() * params.gravity();
        let arm = params
            .rotors()
            .iter()
            .map(|r| (r.position - params.com()).xy().norm())
            .fold(T::zero(), |a, b| a.max(b));
        let half: T = c(0.5);
        Self {
            force_bandwidth: c(10.0),
            torque_bandwidth: c(10.0),
            max_force: weight * half,
            max_torque: weight * arm * half,
        }
    }

    /// The same with bandwidth `k` [rad/s] for force and torque.
    pub fn with_bandwidth(self, k: T) -> Self {
        Self {
            force_bandwidth: k,
            torque_bandwidth: k,
            ..self
        }
    }

    /// Checks every field: each must be finite and positive.
    ///
    /// Errors: [`ControlError::Parameter`] naming the first bad field and
    /// its value.
    pub fn validate(&self) -> Result<(), ControlError> {
        let fields = [
            ("force_bandwidth", self.force_bandwidth),
            ("torque_bandwidth", self.torque_bandwidth),
            ("max_force", self.max_force),
            ("max_torque", self.max_torque),
        ];
        check_fields(&fields, positive)
    }
}

/// The momentum-based force/torque observer (see the
/// [module documentation](self)).
#[derive(Clone, Copy, Debug)]
pub struct DisturbanceObserver<T> {
    params: Params<T>,
    config: ObserverConfig<T>,
    force: Vector3<T>,
    torque: Vector3<T>,
}

impl<T: Real> DisturbanceObserver<T> {
    /// The observer of the airframe `params` believes in, estimate zero.
    ///
    /// Errors: as [`ObserverConfig::validate`].
    pub fn new(params: &Params<T>, config: &ObserverConfig<T>) -> Result<Self, ControlError> {
        config.validate()?;
        Ok(Self {
            params: *params,
            config: *config,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ObserverConfig<T> {
        &self.config
    }

    /// The airframe the model residual is taken on.
    pub fn params(&self) -> &Params<T> {
        &self.params
    }

    /// The current estimate: force (world frame, N) and torque (body frame,
    /// N m), wind zero.
    pub fn estimate(&self) -> Disturbance<T> {
        Disturbance {
            force: self.force,
            torque: self.torque,
            wind: Vector3::zeros(),
        }
    }

    /// Forgets the estimate (back to zero).
    pub fn reset(&mut self) {
        self.force = Vector3::zeros();
        self.torque = Vector3::zeros();
    }

    /// One step of `dt` s from `from` to `to` under the held `wrench` with
    /// net rotor momentum `rotor_momentum` (kg m^2/s, as in
    /// [`quad_model::Input::Wrench`]); returns the new estimate.
    ///
    /// Errors, with the estimate left as it was:
    /// [`ControlError::NonFinite`] for NaN or infinity in any argument,
    /// [`ControlError::Parameter`] for `dt <= 0`, and
    /// [`ControlError::Model`] if the model refuses a state (the Euler
    /// singularity).
    pub fn update(
        &mut self,
        dt: T,
        from: &State<T>,
        to: &State<T>,
        wrench: &Wrench<T>,
        rotor_momentum: T,
    ) -> Result<Disturbance<T>, ControlError> {
        if !dt.is_finite() {
            return Err(ControlError::NonFinite { what: "time step" });
        }
        if !(dt > T::zero()) {
            return Err(ControlError::Parameter {
                name: "dt",
                value: to_f64(dt),
            });
        }
        if !from.is_finite() || !to.is_finite() {
            return Err(ControlError::NonFinite { what: "state" });
        }
        if !wrench.is_finite() || !rotor_momentum.is_finite() {
            return Err(ControlError::NonFinite { what: "wrench" });
        }
        let none = Disturbance::none();
        let d0 = dynamics_wrench(&self.params, from, wrench, rotor_momentum, &none)?;
        let d1 = dynamics_wrench(&self.params, to, wrench, rotor_momentum, &none)?;
        let half: T = c(0.5);
        let m = self.params.mass();
        let inertia = self.params.inertia();
        // Model accelerations averaged over the step (trapezoid), turned
        // into momentum rates.
        let model_acc = (d0.fixed_rows::<3>(3) + d1.fixed_rows::<3>(3)) * half;
        let model_om = (d0.fixed_rows::<3>(9) + d1.fixed_rows::<3>(9)) * half;
        let force_rate = ((to.velocity - from.velocity) / dt - model_acc) * m;
        let torque_rate = inertia * ((to.rates - from.rates) / dt - model_om);
        let af = gain(self.config.force_bandwidth, dt);
        let at = gain(self.config.torque_bandwidth, dt);
        let force = limit(
            self.force + (force_rate - self.force) * af,
            self.config.max_force,
        );
        let torque = limit(
            self.torque + (torque_rate - self.torque) * at,
            self.config.max_torque,
        );
        if !(all_finite(&force) && all_finite(&torque)) {
            return Err(ControlError::NonFinite {
                what: "disturbance estimate (inputs too large)",
            });
        }
        self.force = force;
        self.torque = torque;
        Ok(self.estimate())
    }
}

/// `1 - exp(-k dt)`: the fraction of the error a first-order filter of
/// bandwidth `k` removes in one step of `dt`, exactly.
fn gain<T: Real>(k: T, dt: T) -> T {
    T::one() - (-k * dt).exp()
}

/// `v` scaled down to norm `max` if longer.
fn limit<T: Real>(v: Vector3<T>, max: T) -> Vector3<T> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}

#[cfg(test)]
mod tests;
