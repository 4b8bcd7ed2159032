//! Fixed-step integration: a generic classical Runge-Kutta step and the
//! plant step with rotor speeds held or following a first-order motor lag.

use crate::dynamics::{check_inputs, eval};
use crate::error::ModelError;
use crate::params::Params;
use crate::scalar::{all_finite, c, to_f64, Real};
use crate::state::{Disturbance, State, Wrench};
use nalgebra::{SVector, Vector4};

/// One classical fourth-order Runge-Kutta step of `x' = f(t, x)` for any
/// fixed-size state: `x + h/6 (k1 + 2 k2 + 2 k3 + k4)`. An error from `f`
/// stops the step and is returned.
#[inline]
pub fn rk4<T: Real, const N: usize, E>(
    mut f: impl FnMut(T, &SVector<T, N>) -> Result<SVector<T, N>, E>,
    t: T,
    x: &SVector<T, N>,
    h: T,
) -> Result<SVector<T, N>, E> {
    let half = h * c::<T>(0.5);
    let k1 = f(t, x)?;
    let k2 = f(t + half, &(x + k1 * half))?;
    let k3 = f(t + half, &(x + k2 * half))?;
    let k4 = f(t + h, &(x + k3 * h))?;
    Ok(x + (k1 + (k2 + k3) * c::<T>(2.0) + k4) * (h / c(6.0)))
}

fn check_dt<T: Real>(dt: T) -> Result<(), ModelError> {
    if dt.is_finite() && dt > T::zero() {
        Ok(())
    } else {
        Err(ModelError::BadTimeStep { dt: to_f64(dt) })
    }
}

fn check_speeds<T: Real>(w: &Vector4<T>, what: &'static str) -> Result<(), ModelError> {
    if all_finite(w) {
        Ok(())
    } else {
        Err(ModelError::NonFiniteInput { what })
    }
}

/// A state the plant steps integrate: its coordinates as an `N`-vector and
/// its right-hand side there. The Euler [`State`] (`N = 12`) and the SO(3)
/// [`crate::RigidState`] (`N = 13`) are the two charts; both evaluate the
/// same forces and torques ([`crate::dynamics`]), and every step below
/// treats them alike.
pub(crate) trait Chart<T: Real, const N: usize>: Sized {
    /// Refuses a starting state the stages would not see as such (the
    /// Euler chart checks every stage, so it has nothing to add).
    fn validate(&self) -> Result<(), ModelError> {
        Ok(())
    }
    /// The coordinates.
    fn to_coordinates(&self) -> SVector<T, N>;
    /// The checked right-hand side at an RK4 stage.
    fn rate(
        params: &Params<T>,
        x: &SVector<T, N>,
        wrench: &Wrench<T>,
        h: T,
        dist: &Disturbance<T>,
    ) -> Result<SVector<T, N>, ModelError>;
    /// The state after a step, or why its coordinates are unusable.
    fn finish(x: SVector<T, N>) -> Result<Self, ModelError>;
}

impl<T: Real> Chart<T, 12> for State<T> {
    fn to_coordinates(&self) -> SVector<T, 12> {
        self.to_vector()
    }
    fn rate(
        params: &Params<T>,
        x: &SVector<T, 12>,
        wrench: &Wrench<T>,
        h: T,
        dist: &Disturbance<T>,
    ) -> Result<SVector<T, 12>, ModelError> {
        let s = State::from_vector(x);
        check_inputs(&s, wrench, h, dist)?;
        Ok(eval(params, &s, wrench, h, dist))
    }
    fn finish(x: SVector<T, 12>) -> Result<Self, ModelError> {
        if all_finite(&x) {
            Ok(State::from_vector(&x))
        } else {
            Err(ModelError::NonFiniteInput {
                what: "state after the step (inputs too large)",
            })
        }
    }
}

/// One RK4 step of length `dt` holding rotor speeds `w` constant. The speeds
/// are used as given (no limits applied), as in [`crate::dynamics`].
pub fn rk4_step<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    w: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<State<T>, ModelError> {
    held_step(params, state, w, dist, dt)
}

/// [`rk4_step`] in any chart.
pub(crate) fn held_step<T: Real, const N: usize, S: Chart<T, N>>(
    params: &Params<T>,
    state: &S,
    w: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<S, ModelError> {
    check_dt(dt)?;
    check_speeds(w, "rotor speeds")?;
    state.validate()?;
    let wrench = params.mixer().wrench(w);
    let h = params.rotor_momentum(w);
    let x = rk4(
        |_, x: &SVector<T, N>| S::rate(params, x, &wrench, h, dist),
        T::zero(),
        &state.to_coordinates(),
        dt,
    )?;
    S::finish(x)
}

/// One step of the physical plant: the commanded speeds are clamped to each
/// rotor's limits, then each rotor follows its first-order lag
/// `tau w' = w_cmd - w` exactly, `w(s) = w_cmd + (w0 - w_cmd) exp(-s / tau)`
/// (instantly when it has no time constant); the body is integrated by RK4
/// with the rotor speeds evaluated exactly at each stage time.
///
/// Returns the new state and the rotor speeds at the end of the step.
pub fn plant_step<T: Real>(
    params: &Params<T>,
    state: &State<T>,
    speeds: &Vector4<T>,
    command: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<(State<T>, Vector4<T>), ModelError> {
    lagged_step(params, state, speeds, command, dist, dt)
}

/// [`plant_step`] in any chart.
pub(crate) fn lagged_step<T: Real, const N: usize, S: Chart<T, N>>(
    params: &Params<T>,
    state: &S,
    speeds: &Vector4<T>,
    command: &Vector4<T>,
    dist: &Disturbance<T>,
    dt: T,
) -> Result<(S, Vector4<T>), ModelError> {
    check_dt(dt)?;
    check_speeds(speeds, "rotor speeds")?;
    check_speeds(command, "rotor command")?;
    state.validate()?;
    let rotors = params.rotors();
    let cmd = Vector4::from_fn(|i, _| command[i].clamp(rotors[i].speed_min, rotors[i].speed_max));
    let speed_at = |s: T| -> Vector4<T> {
        Vector4::from_fn(|i, _| match rotors[i].time_constant {
            Some(tau) => cmd[i] + (speeds[i] - cmd[i]) * (-s / tau).exp(),
            None => cmd[i],
        })
    };
    let x = rk4(
        |s, x: &SVector<T, N>| {
            let w = speed_at(s);
            let wrench = params.mixer().wrench(&w);
            let h = params.rotor_momentum(&w);
            S::rate(params, x, &wrench, h, dist)
        },
        T::zero(),
        &state.to_coordinates(),
        dt,
    )?;
    Ok((S::finish(x)?, speed_at(dt)))
}
