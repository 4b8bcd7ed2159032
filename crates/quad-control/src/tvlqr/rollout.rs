//! The closed-loop simulation every iteration is judged by: the believed
//! airframe integrated by [`plant_step`] at the plant rate, the controller
//! sampled at the control rate with a zero-order hold, and eq. 18 evaluated
//! by [`RunMetrics`] on every plant sample (the same loop the tests run on
//! the "real" plant, so the functional reported by the synthesis is the one
//! a user measures).

use std::vec::Vec;

use nalgebra::{SMatrix, SVector, Vector4};
use quad_model::{plant_step, Disturbance, Params, State, Wrench};

use crate::allocation::{Allocation, Limits};
use crate::controller::Controller;
use crate::error::ControlError;
use crate::metrics::{MetricWeights, MetricsSummary, RunMetrics};
use crate::reference::{wrap_angle, Reference};
use crate::trajectory::Trajectory;

/// `x - x_nom` with the yaw difference wrapped to (-pi, pi].
#[inline]
pub(crate) fn deviation(x: &SVector<f64, 12>, nominal: &SVector<f64, 12>) -> SVector<f64, 12> {
    let mut dx = x - nominal;
    dx[8] = wrap_angle(dx[8]);
    dx
}

/// Everything fixed over a synthesis: the model, the time grids and the
/// reference sampled on the plant grid.
pub(crate) struct Problem<'a> {
    pub params: &'a Params<f64>,
    pub weights: MetricWeights<f64>,
    pub initial: State<f64>,
    /// Controller steps N.
    pub steps: usize,
    /// Plant steps per controller step.
    pub substeps: usize,
    /// Controller period h, s.
    pub period: f64,
    /// Plant step h / substeps, s.
    pub plant_dt: f64,
    /// Fraction of the speed range feed-forward steps keep free.
    pub speed_margin: f64,
    /// Reference at the plant times j * plant_dt, j = 0..=N * substeps.
    pub refs: Vec<Reference<f64>>,
}

impl<'a> Problem<'a> {
    pub fn new(
        params: &'a Params<f64>,
        trajectory: &dyn Trajectory<f64>,
        initial: State<f64>,
        steps: usize,
        substeps: usize,
        period: f64,
        weights: MetricWeights<f64>,
    ) -> Result<Self, ControlError> {
        let plant_dt = period / substeps as f64;
        let n = steps * substeps;
        let mut refs = Vec::with_capacity(n + 1);
        for j in 0..=n {
            let r =
                trajectory
                    .sample(j as f64 * plant_dt)
                    .map_err(|_| ControlError::NonFinite {
                        what: "trajectory sample",
                    })?;
            refs.push(r);
        }
        Ok(Self {
            params,
            weights,
            initial,
            steps,
            substeps,
            period,
            plant_dt,
            speed_margin: 0.0,
            refs,
        })
    }

    /// The reference state `Y_tr` at controller step `k`.
    #[inline]
    pub fn reference_state(&self, k: usize) -> SVector<f64, 12> {
        self.refs[k * self.substeps].state_vector()
    }
}

/// One simulated closed loop, sampled at the controller steps.
#[derive(Clone, Debug)]
pub(crate) struct Nominal {
    /// State at each controller step, k = 0..=N.
    pub x: Vec<SVector<f64, 12>>,
    /// Commanded wrench, k = 0..N.
    pub u_cmd: Vec<Vector4<f64>>,
    /// Wrench the allocated rotor speeds produce (what the plant receives).
    pub u: Vec<Vector4<f64>>,
    /// Allocated rotor speeds.
    pub w: Vec<Vector4<f64>>,
    /// Eq. 18 and the other criteria over the plant samples.
    pub summary: MetricsSummary<f64>,
}

/// Who computes the command in a rollout.
pub(crate) enum Policy<'p> {
    /// Any controller (the first guess).
    Controller(&'p mut dyn Controller<f64>),
    /// The iLQR update `u = u_nom + alpha d - K (x - x_nom)` around a nominal.
    Affine {
        nominal: &'p Nominal,
        gains: &'p [SMatrix<f64, 4, 12>],
        feedforward: &'p [Vector4<f64>],
        alpha: f64,
    },
}

/// Simulates the closed loop over the whole horizon.
pub(crate) fn rollout(
    problem: &Problem<'_>,
    mut policy: Policy<'_>,
) -> Result<Nominal, ControlError> {
    let p = problem.params;
    let n = problem.steps;
    let mut metrics = RunMetrics::new(problem.weights);
    let mut x = problem.initial;
    // The rotors start at the speeds that give the hover wrench (the trim
    // when hover is feasible); they only matter with a motor lag.
    let mut speeds = clip(p, &p.hover_wrench().to_vector()).rotor_speeds;
    let mut xs = Vec::with_capacity(n + 1);
    let mut u_cmds = Vec::with_capacity(n);
    let mut us = Vec::with_capacity(n);
    let mut ws = Vec::with_capacity(n);
    let none = Disturbance::none();
    let mut achieved = Vector4::zeros();
    for k in 0..n {
        let j0 = k * problem.substeps;
        let xv = x.to_vector();
        let (u_cmd, w_cmd) = match &mut policy {
            Policy::Controller(c) => {
                let cmd = c.update(k as f64 * problem.period, &x, &problem.refs[j0])?;
                (cmd.wrench.to_vector(), cmd.rotor_speeds)
            }
            Policy::Affine {
                nominal,
                gains,
                feedforward,
                alpha,
            } => {
                let dx = deviation(&xv, &nominal.x[k]);
                let u = nominal.u[k] + feedforward[k] * *alpha - gains[k] * dx;
                let alloc = clip(p, &u);
                (u, alloc.rotor_speeds)
            }
        };
        // Clamp as the plant does, so the recorded input is what it receives.
        let w = Vector4::from_fn(|i, _| {
            let r = &p.rotors()[i];
            w_cmd[i].clamp(r.speed_min, r.speed_max)
        });
        achieved = p.mixer().wrench(&w).to_vector();
        xs.push(xv);
        u_cmds.push(u_cmd);
        us.push(achieved);
        ws.push(w);
        for j in j0..j0 + problem.substeps {
            push(&mut metrics, problem, &x, j, &achieved)?;
            let (x2, s2) = plant_step(p, &x, &speeds, &w, &none, problem.plant_dt)?;
            x = x2;
            speeds = s2;
        }
    }
    push(&mut metrics, problem, &x, n * problem.substeps, &achieved)?;
    xs.push(x.to_vector());
    let summary = metrics.summary().map_err(|_| ControlError::Config {
        reason: "horizon too short for the metrics",
    })?;
    Ok(Nominal {
        x: xs,
        u_cmd: u_cmds,
        u: us,
        w: ws,
        summary,
    })
}

fn push(
    metrics: &mut RunMetrics<f64>,
    problem: &Problem<'_>,
    x: &State<f64>,
    j: usize,
    control: &Vector4<f64>,
) -> Result<(), ControlError> {
    metrics
        .push(problem.plant_dt, &x.to_vector(), &problem.refs[j], control)
        .map_err(|_| ControlError::Solver {
            reason: "closed loop left the range the functional can be evaluated in",
        })
}

/// The wrench `u` as rotor speeds by clipping each squared speed
/// `(E^-1 u)_i` to `[w_min^2, w_max^2]` (the allocator's last resort; see
/// [`crate::allocation`]).
///
/// This, not the allocator's prioritised desaturation, is how the
/// time-varying LQR saturates, in synthesis and in flight alike: it is the
/// saturation that control-limited iLQR models (a rotor at its limit stops
/// responding, the others are unaffected), so the plan's predicted effect
/// of a step matches the simulated one; the allocator's trade of thrust for
/// torque is a different nonlinearity the linear model cannot see, and with
/// it the line search stalls on plans that touch the limits. Near its plan
/// the controller stays inside the limits (see `speed_margin`) and both
/// agree.
pub(crate) fn clip(params: &Params<f64>, u: &Vector4<f64>) -> Allocation<f64> {
    let wrench = Wrench::from_vector(u);
    let v = params.mixer().squared_speeds(&wrench);
    let mut limits = Limits::default();
    let w = Vector4::from_fn(|i, _| {
        let r = &params.rotors()[i];
        let w = v[i].max(0.0).sqrt();
        limits.low[i] = w <= r.speed_min;
        limits.high[i] = w >= r.speed_max;
        w.clamp(r.speed_min, r.speed_max)
    });
    let achieved = params.mixer().wrench(&w);
    let any = limits.low.iter().chain(limits.high.iter()).any(|&b| b);
    // Fractions of the demanded torque delivered, along the demand.
    let fraction = |got: f64, want: f64| {
        if want == 0.0 {
            1.0
        } else {
            (got / want).clamp(0.0, 1.0)
        }
    };
    let rp = nalgebra::Vector2::new(wrench.torque.x, wrench.torque.y);
    let rp_got = nalgebra::Vector2::new(achieved.torque.x, achieved.torque.y);
    let n2 = rp.norm_squared();
    let roll_pitch_scale = if any && n2 > 0.0 {
        (rp.dot(&rp_got) / n2).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let yaw_scale = if any {
        fraction(achieved.torque.z, wrench.torque.z)
    } else {
        1.0
    };
    if any {
        let tol = 1e-9 * (1.0 + wrench.thrust.abs());
        limits.clipped = true;
        limits.thrust_shifted = (achieved.thrust - wrench.thrust).abs() > tol;
        limits.roll_pitch_scaled = roll_pitch_scale < 1.0;
        limits.yaw_scaled = yaw_scale < 1.0;
    }
    Allocation {
        rotor_speeds: w,
        achieved,
        roll_pitch_scale,
        yaw_scale,
        limits,
    }
}
