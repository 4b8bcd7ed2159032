//! The closed loop every behaviour test flies: a controller on the
//! nonlinear plant, its command held between updates (zero-order hold).
//!
//! The plant is quad-model's `plant_step` (RK4 with the rotors' first-order
//! lag) at a fixed step `dt`, starting at its hover trim speeds, with no
//! disturbance unless [`ClosedLoop::with_disturbance`] gives one. The controller is updated every `hold` plant steps, so its
//! period is an exact multiple of the plant step; its rotor speeds are
//! checked against the plant's limits at every update.
//!
//! Step counts are rounded, not truncated: `n = round(duration / dt)` plant
//! steps. `0.7 / 1e-3` is `700` in exact arithmetic but comes out of the
//! division as `699.999...`, and truncating that would silently drop the
//! last step (and with it, here, the last controller period); rounding
//! gives the plant sample nearest `duration`, whatever the rounding of
//! `dt`.
//!
//! A run of `n` steps visits the `n + 1` plant samples `t_j = j dt`,
//! `j = 0..=n`, start and end included. At each sample the observer sees
//! the state, the reference and the command that is held from `t_j` on
//! (updated at `j % hold == 0`, except at the last sample, whose command
//! would never be applied).

use quad_control::allocation::within_limits;
use quad_control::{Command, Controller, Reference};
use quad_model::{plant_step, Disturbance, Params, State};

/// Plant step and controller period of a loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    dt: f64,
    hold: usize,
}

impl Rates {
    /// The plant at 1 kHz and the controller at 200 Hz: the papers'
    /// scenarios and most tests.
    pub const STANDARD: Self = Self { dt: 1e-3, hold: 5 };

    /// The plant stepped every `plant_dt` s and the controller every
    /// `controller_dt` s.
    ///
    /// # Panics
    /// Unless `plant_dt > 0` and `controller_dt` is a whole multiple (at
    /// least one) of it, to `1e-9` relative.
    pub fn new(plant_dt: f64, controller_dt: f64) -> Self {
        assert!(
            plant_dt > 0.0 && plant_dt.is_finite(),
            "plant step {plant_dt}"
        );
        let hold = (controller_dt / plant_dt).round();
        assert!(
            hold >= 1.0 && (hold * plant_dt - controller_dt).abs() <= 1e-9 * controller_dt,
            "controller period {controller_dt} s is not a multiple of the plant step {plant_dt} s"
        );
        Self {
            dt: plant_dt,
            hold: hold as usize,
        }
    }

    /// Plant step, s.
    pub fn plant_dt(&self) -> f64 {
        self.dt
    }

    /// Plant steps per controller period.
    pub fn hold(&self) -> usize {
        self.hold
    }

    /// Controller period, s.
    pub fn controller_dt(&self) -> f64 {
        self.dt * self.hold as f64
    }

    /// Plant steps in `duration` s: `round(duration / dt)` (see the module
    /// documentation for why not the floor).
    ///
    /// # Panics
    /// For a negative or non-finite duration.
    pub fn steps(&self, duration: f64) -> usize {
        assert!(
            duration >= 0.0 && duration.is_finite(),
            "duration {duration}"
        );
        (duration / self.dt).round() as usize
    }
}

/// What the observer sees at one plant sample.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Sample index `j` (`0..=steps`).
    pub step: usize,
    /// Time `j dt`, s.
    pub t: f64,
    /// Plant state at `t`.
    pub state: &'a State<f64>,
    /// Reference at `t`.
    pub reference: &'a Reference<f64>,
    /// The command held from `t` on (at the last sample: the one held over
    /// the last step).
    pub command: &'a Command<f64>,
    /// Whether the controller was updated at this sample.
    pub updated: bool,
}

/// One closed-loop run: the plant, where it starts, the rates and how long.
#[derive(Clone, Copy, Debug)]
pub struct ClosedLoop<'a> {
    plant: &'a Params<f64>,
    start: State<f64>,
    rates: Rates,
    duration: f64,
    disturbance: Disturbance<f64>,
}

impl<'a> ClosedLoop<'a> {
    /// `duration` s on `plant` from `start`, at [`Rates::STANDARD`].
    pub fn new(plant: &'a Params<f64>, start: State<f64>, duration: f64) -> Self {
        Self {
            plant,
            start,
            rates: Rates::STANDARD,
            duration,
            disturbance: Disturbance::none(),
        }
    }

    /// The same run at other rates.
    pub fn with_rates(self, rates: Rates) -> Self {
        Self { rates, ..self }
    }

    /// The same run with a constant `disturbance` on the plant.
    pub fn with_disturbance(self, disturbance: Disturbance<f64>) -> Self {
        Self {
            disturbance,
            ..self
        }
    }

    /// Plant steps of the run.
    pub fn steps(&self) -> usize {
        self.rates.steps(self.duration)
    }

    /// Flies `ctrl` after `reference` (a function of time), calling
    /// `observe` with the controller and each sample, and returns the
    /// final state.
    ///
    /// # Panics
    /// If the plant cannot hover, an update fails, a command leaves the
    /// plant's rotor limits, or the plant step fails.
    pub fn fly<C: Controller<f64> + ?Sized>(
        &self,
        ctrl: &mut C,
        reference: impl Fn(f64) -> Reference<f64>,
        mut observe: impl FnMut(&C, &Sample),
    ) -> State<f64> {
        let (plant, dt, hold) = (self.plant, self.rates.dt, self.rates.hold);
        let n = self.steps();
        let mut x = self.start;
        let mut speeds = plant.hover().expect("the plant hovers");
        let mut held: Option<Command<f64>> = None;
        for j in 0..=n {
            let t = j as f64 * dt;
            let r = reference(t);
            let updated = j % hold == 0 && j < n;
            if updated {
                let c = ctrl
                    .update(t, &x, &r)
                    .unwrap_or_else(|e| panic!("{}: update at t = {t}: {e}", ctrl.name()));
                assert!(
                    within_limits(plant, &c.rotor_speeds),
                    "{}: rotor speeds {} outside the limits at t = {t}",
                    ctrl.name(),
                    c.rotor_speeds
                );
                held = Some(c);
            }
            let command = held.as_ref().expect("the first sample updates");
            observe(
                ctrl,
                &Sample {
                    step: j,
                    t,
                    state: &x,
                    reference: &r,
                    command,
                    updated,
                },
            );
            if j < n {
                (x, speeds) = plant_step(
                    plant,
                    &x,
                    &speeds,
                    &command.rotor_speeds,
                    &self.disturbance,
                    dt,
                )
                .expect("plant step");
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_counts_round_instead_of_truncating() {
        let r = Rates::STANDARD;
        // 0.35 / 1e-3 and 0.7 / 1e-3 come out just below a whole number.
        let dt = std::hint::black_box(1e-3);
        assert!(0.35 / dt < 350.0 && 0.7 / dt < 700.0);
        assert_eq!(r.steps(0.35), 350);
        assert_eq!(r.steps(0.7), 700);
        assert_eq!(r.steps(12.0), 12_000);
        assert_eq!(Rates::new(1e-3, 0.02).hold(), 20);
        assert_eq!(Rates::new(1e-3, 0.05).hold(), 50);
        assert_eq!(Rates::new(1e-3, 5e-3), Rates::STANDARD);
    }

    #[test]
    #[should_panic(expected = "not a multiple")]
    fn a_controller_period_between_plant_steps_is_refused() {
        Rates::new(1e-3, 2.5e-3);
    }
}
