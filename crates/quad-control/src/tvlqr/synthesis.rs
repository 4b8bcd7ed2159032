//! The iteration: first guess, linearization, backward pass, line search,
//! regularization schedule, and its report.

use std::time::{Duration, Instant};
use std::vec::Vec;

use nalgebra::{SMatrix, SVector, Vector4};
use quad_model::{Params, State};

use super::config::TvLqrConfig;
use super::riccati::{backward, discrete_jacobians, Backward};
use super::rollout::{rollout, Nominal, Policy, Problem};
use super::TvLqr;
use crate::controller::Controller;
use crate::error::ControlError;
use crate::metrics::MetricsSummary;
use crate::trajectory::Trajectory;

/// Longest plan, in control steps (200 s at 200 Hz). The synthesis keeps
/// the Jacobians of every step (1.5 kB each), so this bounds its memory
/// and time.
pub const MAX_STEPS: usize = 40_000;

/// Most plant steps of a plan (200 s at 1 kHz); the reference is sampled
/// at each of them once.
pub const MAX_PLANT_STEPS: usize = 200_000;

/// Factor by which the regularization changes (Tassa et al. 2012 use 1.6).
const MU_FACTOR: f64 = 2.0;
/// Smallest regularization once it is lowered; below it the schedule
/// would only creep.
const MU_MIN: f64 = 1e-3;
/// Fraction of the predicted decrease a step must achieve (Armijo).
const ARMIJO: f64 = 1e-4;

/// Why the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// An accepted iteration improved the functional by less than the
    /// tolerance.
    Converged,
    /// The backward pass predicted less decrease than the tolerance (a
    /// stationary point of the sampled problem).
    NoPredictedDecrease,
    /// No step of the line search decreased the functional, at any of the
    /// allowed regularizations.
    LineSearchFailed,
    /// The iteration cap was reached.
    IterationCap,
}

/// One entry of the synthesis history: iteration 0 is the first guess.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// 0 for the first guess, then 1, 2, ... for accepted iLQR iterations.
    pub iteration: usize,
    /// Eq. 18 and the other criteria of the closed loop on the model.
    pub summary: MetricsSummary<f64>,
    /// The accepted step `alpha` (1 for the first guess).
    pub step: f64,
    /// Regularization `mu` of the accepted backward pass (0 for the first
    /// guess).
    pub regularization: f64,
    /// Closed-loop simulations this iteration ran (1 for the first guess).
    pub rollouts: usize,
    /// The decrease the linear-quadratic model predicted for `step`.
    pub predicted_decrease: f64,
}

/// What the synthesis did. Built only by the synthesis, so it always holds
/// the first guess.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthesisReport {
    // Never empty: the first guess comes first.
    iterations: Vec<Iteration>,
    backward_passes: usize,
    rollouts: usize,
    stop: StopReason,
    elapsed: Duration,
}

impl SynthesisReport {
    /// The first guess (iteration 0) followed by every accepted iteration;
    /// the functional `summary.phi` is non-increasing along it.
    pub fn iterations(&self) -> &[Iteration] {
        &self.iterations
    }

    /// Accepted iLQR iterations (not counting the first guess).
    pub fn accepted(&self) -> usize {
        self.iterations.len() - 1
    }

    /// The first guess's criteria.
    pub fn first_guess(&self) -> &MetricsSummary<f64> {
        &self.iterations[0].summary
    }

    /// The criteria of the returned controller on the model.
    pub fn last(&self) -> &MetricsSummary<f64> {
        &self.iterations[self.iterations.len() - 1].summary
    }

    /// The functional (eq. 18) per iteration, first guess first.
    pub fn functional(&self) -> Vec<f64> {
        self.iterations.iter().map(|i| i.summary.phi).collect()
    }

    /// Backward passes run (accepted or not).
    pub fn backward_passes(&self) -> usize {
        self.backward_passes
    }

    /// Closed-loop simulations run, the first guess included.
    pub fn rollouts(&self) -> usize {
        self.rollouts
    }

    /// Why the iteration stopped.
    pub fn stop(&self) -> StopReason {
        self.stop
    }

    /// Wall-clock time of the synthesis.
    pub fn elapsed(&self) -> Duration {
        self.elapsed
    }
}

/// The policy the controller will fly: nominal states, nominal commanded
/// wrenches and gains on the control grid.
type Schedule = (
    Vec<SVector<f64, 12>>,
    Vec<Vector4<f64>>,
    Vec<SMatrix<f64, 4, 12>>,
);

pub(crate) fn synthesize(
    params: &Params<f64>,
    trajectory: &dyn Trajectory<f64>,
    initial: &State<f64>,
    horizon: f64,
    config: &TvLqrConfig,
    first_guess: &mut dyn Controller<f64>,
) -> Result<(TvLqr, SynthesisReport), ControlError> {
    let start = Instant::now();
    config.validate()?;
    if !initial.is_finite() {
        return Err(ControlError::NonFinite {
            what: "initial state",
        });
    }
    let steps = horizon / config.control_period;
    if !(steps.is_finite() && steps >= 2.0 - 1e-9) {
        return Err(ControlError::Config {
            reason: "horizon must be finite and span at least two control periods",
        });
    }
    if steps > MAX_STEPS as f64 {
        return Err(ControlError::Config {
            reason: "horizon longer than MAX_STEPS control periods",
        });
    }
    // Round up to the grid, tolerating the rounding of horizon / period.
    let steps = (steps - 1e-9).ceil() as usize;
    if steps * config.plant_substeps > MAX_PLANT_STEPS {
        return Err(ControlError::Config {
            reason: "horizon longer than MAX_PLANT_STEPS plant steps",
        });
    }
    let mut problem = Problem::new(
        params,
        trajectory,
        *initial,
        steps,
        config.plant_substeps,
        config.control_period,
        config.weights,
    )?;
    problem.speed_margin = config.speed_margin;

    first_guess.reset();
    let mut nominal = rollout(&problem, Policy::Controller(first_guess))?;
    let mut rollouts = 1;
    let mut backward_passes = 0;
    let mut iterations = std::vec![Iteration {
        iteration: 0,
        summary: nominal.summary,
        step: 1.0,
        regularization: 0.0,
        rollouts: 1,
        predicted_decrease: 0.0,
    }];
    let mut schedule: Option<Schedule> = None;
    let mut stop = StopReason::IterationCap;
    let mut mu = config.regularization;
    let mut factor = 1.0;
    // The bottom of the band the plan leaves free for feedback.
    let floor =
        params.speed_min() + (params.speed_max() - params.speed_min()) * config.speed_margin;

    'outer: for it in 1..=config.max_iterations {
        let mut jac = Vec::with_capacity(steps);
        for k in 0..steps {
            jac.push(discrete_jacobians(
                params,
                &nominal.x[k],
                &nominal.w[k],
                &floor,
                problem.plant_dt,
                problem.substeps,
            )?);
        }
        let phi = nominal.summary.phi;
        let mut found: Option<(Nominal, Backward, f64, usize, f64)> = None;
        let mut this_rollouts = 0;
        for attempt in 0..=config.max_regularization_increases {
            let bw = backward(&problem, &nominal, &jac, mu)?;
            backward_passes += 1;
            if schedule.is_none() {
                // If nothing is ever accepted, fly these gains at alpha = 0,
                // which repeats the first guess's run.
                schedule = Some((nominal.x.clone(), nominal.u.clone(), bw.gains.clone()));
            }
            // Even a full step would gain less than the tolerance: done.
            if attempt == 0 && !(-(bw.dv1 + bw.dv2) > config.tolerance * phi.abs()) {
                stop = StopReason::NoPredictedDecrease;
                break 'outer;
            }
            let mut alpha = 1.0;
            for _ in 0..=config.max_backtracks {
                let predicted = -(alpha * bw.dv1 + alpha * alpha * bw.dv2);
                let trial = rollout(
                    &problem,
                    Policy::Affine {
                        nominal: &nominal,
                        gains: &bw.gains,
                        feedforward: &bw.feedforward,
                        alpha,
                    },
                );
                rollouts += 1;
                this_rollouts += 1;
                // A run the model refuses (say, through the Euler
                // singularity) is no decrease.
                if let Ok(trial) = trial {
                    if phi - trial.summary.phi > ARMIJO * predicted {
                        found = Some((trial, bw, alpha, this_rollouts, predicted));
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if found.is_some() {
                break;
            }
            // Trust the linear model less (Tassa et al. 2012, section II-F).
            factor = (factor * MU_FACTOR).max(MU_FACTOR);
            mu = (mu * factor).max(MU_MIN);
        }
        let Some((trial, bw, alpha, this_rollouts, predicted)) = found else {
            stop = StopReason::LineSearchFailed;
            break;
        };
        iterations.push(Iteration {
            iteration: it,
            summary: trial.summary,
            step: alpha,
            regularization: mu,
            rollouts: this_rollouts,
            predicted_decrease: predicted,
        });
        // Trust it more after a full step; keep mu after a shortened one.
        if alpha == 1.0 {
            factor = (factor / MU_FACTOR).min(1.0 / MU_FACTOR);
            mu = (mu * factor).max(MU_MIN);
        }
        let improvement = (phi - trial.summary.phi) / phi.abs().max(f64::MIN_POSITIVE);
        // u = u_nom + alpha d - K (x - x_nom) is u_cmd,k - K (x - x_new,k)
        // along the new run, which is how the controller stores it.
        schedule = Some((trial.x.clone(), trial.u_cmd.clone(), bw.gains));
        nominal = trial;
        if improvement < config.tolerance {
            stop = StopReason::Converged;
            break;
        }
    }

    let (mut x, u, k) = schedule.unwrap_or_else(|| {
        // No iteration at all (max_iterations = 0): the first guess's
        // achieved wrenches without feedback repeat its run on the model.
        (
            nominal.x.clone(),
            nominal.u.clone(),
            std::vec![SMatrix::zeros(); steps],
        )
    });
    x.truncate(steps);
    let ctrl = TvLqr {
        params: *params,
        period: config.control_period,
        x,
        u,
        k,
        disturbance: quad_model::Disturbance::none(),
    };
    let report = SynthesisReport {
        iterations,
        backward_passes,
        rollouts,
        stop,
        elapsed: start.elapsed(),
    };
    Ok((ctrl, report))
}
