//! The same optimal control problem as [`super`], solved by a
//! Gauss-Newton SQP in real-time-iteration form.
//!
//! # Real-time iteration
//!
//! The decisions are the inputs `u_0..u_{N-1}` and the states `x_0..x_N`
//! (multiple shooting). One SQP iteration linearizes at the current
//! trajectory `(xbar, ubar)` (after a shift: the previous solution moved on
//! by the time elapsed) and solves the QP of [`qp`] in the deviations:
//!
//! - dynamics `dx_{k+1} = Phi_x dx_k + Phi_u du_k + c_k`, with the exact RK4
//!   step Jacobians (forward chain rule through the four stage points with
//!   the model's analytic stage Jacobians, [`quad_model::linearize`]:
//!   `Phi_x = I + h/6 (K_1x + 2 K_2x + 2 K_3x + K_4x)`,
//!   `K_jx = A_j (I + c_j K_(j-1)x)`) and the defect
//!   `c_k = Phi(xbar_k, ubar_k) - xbar_{k+1}`;
//! - `dx_0 = x0 - xbar_0` (initial value embedding);
//! - the generalized Gauss-Newton Hessian of the cost: `Q`, `P_f`, `R`
//!   (and the block-diagonal part of the rate weight `S`: the rate
//!   penalty's off-diagonal blocks `-S` couple consecutive inputs and are
//!   dropped to keep the stage structure; the gradient stays exact, so the
//!   fixed point does not move) plus `w` on roll or pitch where the squared
//!   hinge `w (|a| - limit)_+^2` is active at `xbar`, whose curvature is
//!   `2 w` there; the gradient is exact;
//! - the input box `lo - ubar_k <= du_k <= hi - ubar_k`, inside the QP.
//!
//! The full step `xbar += dx`, `ubar += du` is taken and `ubar_0` applied
//! (Diehl, Bock and Schlöder, "A real-time iteration scheme for nonlinear
//! optimization in optimal feedback control", SIAM J. Control Optim. 43(5),
//! 2005; Gros, Zanon, Quirynen, Bemporad and Diehl, "From linear to
//! nonlinear MPC: bridging the gap via the real-time iteration", Int. J.
//! Control 93(1), 2020). Repeated with the same `x0`
//! ([`RtiOptions::sqp_iterations`] or repeated [`RtiSolver::solve`]) it
//! is a full-step Gauss-Newton SQP, whose fixed points are the KKT points
//! of the NMPC problem (the test `rti_converges_to_the_gradient_optimum`
//! holds it to the gradient solver's converged optimum).
//!
//! # Preparation and feedback
//!
//! [`RtiSolver::prepare`] does everything that does not need the new
//! measurement: the linearization (`4N` model evaluations and
//! linearizations, `6N` block products), the QP data, and the Riccati
//! factorization and vector pass for the held set guessed from the
//! previous solution. [`RtiSolver::feedback`] takes the measured `x0` and
//! runs the forward pass (the affine feedback law of the factorization),
//! checks the box and the multipliers with one adjoint pass and stops when
//! they certify the QP's solution; only when the guessed held set was wrong
//! does it refactor (projected Newton iterations, [`qp`]). The latency from
//! measurement to command is the feedback phase.
//!
//! # Bounded work
//!
//! Per SQP iteration: one linearization as above, at most
//! [`RtiOptions::qp_iterations`] Riccati factorizations (each `N` stages of
//! fixed 12 x 12 and 12 x 4 products and one 4 x 4 Cholesky; after a
//! change of the held set only the stages up to the last one that changed,
//! see [`qp`]) and at most
//! `qp_iterations * (max_backtracks + 3)` linear passes over the horizon
//! ([`NmpcConfig::max_backtracks`]). Per update: that times
//! [`RtiOptions::sqp_iterations`]. Every loop is bounded by `N` or a cap;
//! nothing depends on convergence.
//!
//! # Guarantees
//!
//! The applied input is the first input of the trajectory projected onto
//! the box, so it is inside the box (and the controller's rotor speeds
//! inside the motor limits, as [`super::Nmpc`]). NaN or infinity in the
//! state or a reference is refused with [`ControlError::NonFinite`]; a
//! linearization the model refuses gives [`ControlError::Model`]; a QP with
//! non-finite data or a Riccati block that is not positive definite gives
//! [`ControlError::Qp`] ([`QpError`]); the trajectory is then left as it
//! was. The controller ([`RtiNmpc`]) retries such an update once from the
//! hover inputs simulated from the measured state before it reports the
//! error. Deterministic.
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::nmpc::{NmpcConfig, RtiOptions, RtiSolver};
//! use quad_control::Reference;
//! use quad_model::{Params, State};
//!
//! let params = Params::<f64>::belkheiri2012();
//! let cfg = NmpcConfig::standard(&params);
//! let mut mpc = RtiSolver::<f64, 20>::new(&params, &cfg, &RtiOptions::default())?;
//! let refs = [Reference::hover_at(Vector3::new(1.0, 1.0, 1.0), 0.0); 20];
//! mpc.set_references(&refs)?;
//! mpc.initialize(&State::default())?;
//! mpc.prepare()?; // before the measurement
//! let rep = mpc.feedback(&State::default())?; // after it
//! assert!(rep.qp.converged);
//! let (lo, hi) = mpc.bounds();
//! let u = mpc.first_input();
//! assert!((0..4).all(|i| lo[i] <= u[i] && u[i] <= hi[i]));
//! assert!(u[0] > 9.81); // climbs
//! # Ok::<(), quad_control::ControlError>(())
//! ```

mod controller;
pub mod qp;
#[cfg(test)]
mod tests;

pub use controller::RtiNmpc;

pub use qp::QpReport;

use super::problem::{Problem, X};
use super::NmpcConfig;
use crate::controller::Diagnostics;
use crate::reference::{wrap_angle, Reference};
use crate::ControlError;
use core::fmt;
use nalgebra::Vector4;
use qp::Qp;
use quad_model::scalar::Real;
use quad_model::{Disturbance, Params, State};

/// Why the QP of a Gauss-Newton step could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpError {
    /// The Riccati block `R_k + B_k' P_{k+1} B_k` of a stage has no
    /// Cholesky factor (the QP is not strictly convex on the free inputs).
    NotPositiveDefinite {
        /// The stage `k`.
        stage: usize,
    },
    /// A datum or a result of the QP is NaN or infinite.
    NonFinite {
        /// Which one.
        what: &'static str,
        /// The stage where it was found.
        stage: usize,
    },
}

impl fmt::Display for QpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QpError::NotPositiveDefinite { stage } => {
                write!(f, "Riccati block of stage {stage} is not positive definite")
            }
            QpError::NonFinite { what, stage } => {
                write!(f, "{what} is not finite at stage {stage}")
            }
        }
    }
}

impl core::error::Error for QpError {}

/// The iteration budget of the RTI solver (the line search's
/// [`NmpcConfig::max_backtracks`] and [`NmpcConfig::armijo`] come from the
/// problem's configuration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtiOptions {
    /// SQP iterations per update (1: the real-time iteration).
    pub sqp_iterations: u32,
    /// Cap on projected Newton iterations (face solves) per QP.
    pub qp_iterations: u32,
}

impl Default for RtiOptions {
    /// One SQP iteration, at most 8 QP iterations.
    fn default() -> Self {
        Self {
            sqp_iterations: 1,
            qp_iterations: 8,
        }
    }
}

impl RtiOptions {
    /// Checks the caps.
    ///
    /// Errors: [`ControlError::Config`] for a zero cap.
    pub fn validate(&self) -> Result<(), ControlError> {
        if self.sqp_iterations == 0 {
            return Err(ControlError::Config {
                reason: "sqp_iterations must be at least 1",
            });
        }
        if self.qp_iterations == 0 {
            return Err(ControlError::Config {
                reason: "qp_iterations must be at least 1",
            });
        }
        Ok(())
    }
}

/// What the last update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RtiReport<T> {
    /// The last SQP iteration's QP.
    pub qp: QpReport<T>,
    /// QP iterations summed over the update's SQP iterations.
    pub qp_iterations: u32,
    /// SQP iterations done.
    pub sqp_iterations: u32,
    /// The cost of the NMPC problem at the last linearization point (states
    /// and inputs of the trajectory, not re-simulated).
    pub cost: T,
    /// Largest defect `|Phi(xbar_k, ubar_k) - xbar_{k+1}|` (max norm) at
    /// the last linearization point: zero on a simulated trajectory.
    pub defect: T,
    /// Largest input step `|du|` (max norm) of the last QP.
    pub step: T,
    /// Worst excess of |roll| or |pitch| over the soft limit along the new
    /// trajectory, rad.
    pub violation: T,
}

impl<T: Real> Default for RtiReport<T> {
    fn default() -> Self {
        Self {
            qp: QpReport::default(),
            qp_iterations: 0,
            sqp_iterations: 0,
            cost: T::zero(),
            defect: T::zero(),
            step: T::zero(),
            violation: T::zero(),
        }
    }
}

impl<T: Real> RtiReport<T> {
    /// The report as the [`Diagnostics`] every controller exposes: the cost
    /// before is that of the linearization point, after it the QP's
    /// prediction; the cap counts as hit when the QP was not certified.
    pub fn diagnostics(&self) -> Diagnostics<T> {
        Diagnostics {
            iterations: self.qp_iterations,
            cap_hit: !self.qp.converged,
            cost_before: self.cost,
            cost_after: self.cost + self.qp.decrease,
            gradient_norm: T::zero(),
            constraint_violation: self.violation,
        }
    }
}

/// The RTI solver for a horizon of `N` steps: problem, trajectory, QP and
/// every buffer in fixed memory (`size_of::<RtiSolver<T, N>>()`, linear in
/// `N`; mostly the QP's 12 x 12 matrices, three per stage).
#[derive(Clone, Debug)]
pub struct RtiSolver<T, const N: usize> {
    prob: Problem<T, N>,
    cfg: NmpcConfig<T>,
    opts: RtiOptions,
    /// `xbar_0..xbar_{N-1}` and `xbar_N`.
    xs: [X<T>; N],
    x_end: X<T>,
    us: [Vector4<T>; N],
    qp: Qp<T, N>,
    /// Whether [`RtiSolver::configure`] succeeded.
    configured: bool,
    initialized: bool,
    prepared: bool,
    report: RtiReport<T>,
}

impl<T: Real, const N: usize> RtiSolver<T, N> {
    /// Builds the solver for the same problem as [`super::NmpcSolver::new`]
    /// (whose iteration settings other than `max_backtracks` and `armijo`
    /// it does not use). The trajectory starts at hover inputs, not yet
    /// simulated (see [`Self::initialize`]). The same as
    /// [`Self::unconfigured`] followed by [`Self::configure`], which builds
    /// the solver where it is to live instead of returning it by value.
    ///
    /// Errors: as [`super::NmpcSolver::new`], and [`ControlError::Config`]
    /// for bad options.
    pub fn new(
        params: &Params<T>,
        cfg: &NmpcConfig<T>,
        opts: &RtiOptions,
    ) -> Result<Self, ControlError> {
        let mut s = Self::unconfigured(params);
        s.configure(params, cfg, opts)?;
        Ok(s)
    }

    /// The solver's memory, not configured: zeroed buffers and a
    /// placeholder problem ([`NmpcConfig::standard`] for `params`, no
    /// CARE), on which every solve ([`Self::prepare`],
    /// [`Self::solve_current`], [`Self::solve`]) refuses with
    /// [`ControlError::Config`] until [`Self::configure`] succeeds.
    /// Infallible and cheap: build it where it is to stay (e.g. the frame
    /// that runs the control loop) and configure it there, so that the
    /// solver's buffers (`size_of::<RtiSolver<f32, 10>>()` is about 25 KB,
    /// see [`Self::configure`]) are never moved through a `Result`. Not
    /// inlined, so that the caller's slot is its return slot and no copy
    /// of the solver lands in the caller's frame.
    #[inline(never)]
    pub fn unconfigured(params: &Params<T>) -> Self {
        let placeholder = NmpcConfig::standard(params);
        let hover = Vector4::zeros();
        Self {
            prob: Problem::new(params, &placeholder, placeholder.q, hover, T::zero()),
            cfg: placeholder,
            opts: RtiOptions::default(),
            xs: [X::zeros(); N],
            x_end: X::zeros(),
            us: [hover; N],
            qp: Qp::zeroed(),
            configured: false,
            initialized: false,
            prepared: false,
            report: RtiReport::default(),
        }
    }

    /// Sets the solver up, in place, for the problem of `params` and `cfg`
    /// (as [`Self::new`]): validates the options and the configuration,
    /// finds the hover trim, solves the terminal weight's CARE if asked
    /// to, and resets the trajectory to hover inputs (not yet simulated).
    /// The only temporary the size of a part of the solver is the
    /// problem (`Problem<f32, 10>`, 2,380 B); the QP's buffers are
    /// written where they are.
    ///
    /// Errors: as [`Self::new`]. On an error nothing is changed: an
    /// unconfigured solver stays unconfigured (and refuses to solve), a
    /// configured one keeps its problem and trajectory.
    pub fn configure(
        &mut self,
        params: &Params<T>,
        cfg: &NmpcConfig<T>,
        opts: &RtiOptions,
    ) -> Result<(), ControlError> {
        opts.validate()?;
        Self::build_problem(params, cfg, &mut self.prob)?;
        self.cfg = *cfg;
        self.opts = *opts;
        self.xs.fill(X::zeros());
        self.x_end = X::zeros();
        // Every other buffer of the QP is written before it is read (by
        // `prepare`, `factor` after `invalidate`, and the passes).
        self.qp.data.wq = self.prob.q;
        self.qp.data.wf = self.prob.pf;
        self.qp.invalidate();
        self.configured = true;
        self.reset();
        Ok(())
    }

    /// Whether a [`Self::configure`] (or [`Self::new`]) succeeded: only
    /// then does the solver solve.
    pub fn is_configured(&self) -> bool {
        self.configured
    }

    /// [`ControlError::Config`] on an unconfigured solver.
    fn check_configured(&self) -> Result<(), ControlError> {
        if self.configured {
            Ok(())
        } else {
            Err(ControlError::Config {
                reason: "the RTI solver is not configured (configure it first)",
            })
        }
    }

    /// The problem into `out`, in a frame of its own (the terminal
    /// weight's CARE needs a deep stack, gone before the solver runs);
    /// `out` is left alone on an error.
    #[inline(never)]
    fn build_problem(
        params: &Params<T>,
        cfg: &NmpcConfig<T>,
        out: &mut Problem<T, N>,
    ) -> Result<(), ControlError> {
        *out = super::solver::setup::<T, N>(params, cfg)?.0;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &NmpcConfig<T> {
        &self.cfg
    }

    /// The iteration budget.
    pub fn options(&self) -> &RtiOptions {
        &self.opts
    }

    /// The airframe of the prediction model.
    pub fn params(&self) -> &Params<T> {
        &self.prob.params
    }

    /// The box of each decision vector, `(lo, hi)`.
    pub fn bounds(&self) -> (Vector4<T>, Vector4<T>) {
        (self.prob.lo, self.prob.hi)
    }

    /// The decision at hover, clamped to the box.
    pub fn hover_input(&self) -> Vector4<T> {
        self.prob.hover
    }

    /// The input trajectory (after a feedback: its result).
    pub fn inputs(&self) -> &[Vector4<T>; N] {
        &self.us
    }

    /// The first input of the trajectory, inside the box: what to apply.
    pub fn first_input(&self) -> Vector4<T> {
        self.prob.project(&self.us[0])
    }

    /// The state `xbar_i` of the trajectory (`i = 0..=N`; past `N` gives
    /// `xbar_N`). After a feedback it is the QP's linear prediction.
    pub fn predicted(&self, i: usize) -> State<T> {
        State::from_vector(if i < N { &self.xs[i] } else { &self.x_end })
    }

    /// The report of the last update.
    pub fn report(&self) -> &RtiReport<T> {
        &self.report
    }

    /// Sets the initial state and the references (as
    /// [`super::NmpcSolver::set_problem`]) without solving.
    ///
    /// Errors: [`ControlError::NonFinite`] for NaN or infinity in the state
    /// or a reference.
    pub fn set_problem(
        &mut self,
        x0: &State<T>,
        refs: &[Reference<T>; N],
    ) -> Result<(), ControlError> {
        self.prob.set_initial_state(x0)?;
        self.set_references(refs)
    }

    /// The initial state last set (by [`Self::set_problem`],
    /// [`Self::initialize`] or an update).
    pub fn initial_state(&self) -> State<T> {
        State::from_vector(&self.prob.x0)
    }

    /// The terminal weight `P_f` in use.
    pub fn terminal_weight(&self) -> &nalgebra::SMatrix<T, 12, 12> {
        &self.prob.pf
    }

    /// The cost of the problem last set at `u` (used as is, not projected),
    /// simulated from the initial state, and its exact gradient into `grad`
    /// if given: the same function and adjoint as
    /// [`super::NmpcSolver::cost_and_gradient`], for checking a solution.
    /// The rollout lives on the stack (`48 N` scalars).
    ///
    /// Errors: [`ControlError::Model`] if the prediction fails.
    pub fn cost_and_gradient(
        &self,
        u: &[Vector4<T>; N],
        grad: Option<&mut [Vector4<T>; N]>,
    ) -> Result<T, ControlError> {
        let mut ro = super::problem::Rollout::zeroed();
        let j = self.prob.rollout(u, &mut ro)?;
        if let Some(g) = grad {
            self.prob.gradient(u, &ro, g)?;
        }
        Ok(j)
    }

    /// Sets the references (`refs[k]` for the predicted state `x_{k+1}`).
    ///
    /// Errors: [`ControlError::NonFinite`].
    pub fn set_references(&mut self, refs: &[Reference<T>; N]) -> Result<(), ControlError> {
        if !refs.iter().all(|r| r.is_finite()) {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        for k in 0..N {
            self.prob.set_reference(k, &refs[k])?;
        }
        self.prepared = false;
        Ok(())
    }

    /// The input assumed applied before the horizon (rate penalty).
    pub fn set_previous_input(&mut self, u: &Vector4<T>) {
        self.prob.u_prev = self.prob.project(u);
        self.prepared = false;
    }

    /// Sets the disturbance of the prediction model, moving the cost's
    /// equilibrium and the input trajectory with it (as
    /// [`super::NmpcSolver::set_disturbance`]).
    ///
    /// Errors: as [`super::NmpcSolver::set_disturbance`].
    pub fn set_disturbance(&mut self, d: &Disturbance<T>) -> Result<(), ControlError> {
        let shift = self.prob.set_disturbance(d)?;
        for k in 0..N {
            self.us[k] = self.prob.project(&(self.us[k] + shift));
        }
        self.prepared = false;
        Ok(())
    }

    /// The disturbance the prediction model assumes.
    pub fn disturbance(&self) -> &Disturbance<T> {
        &self.prob.dist
    }

    /// Replaces the input trajectory (projected onto the box) and
    /// simulates the state trajectory from `x0` under it.
    ///
    /// Errors: [`ControlError::NonFinite`] for a non-finite state.
    pub fn set_inputs(&mut self, x0: &State<T>, u: &[Vector4<T>; N]) -> Result<(), ControlError> {
        for k in 0..N {
            self.us[k] = self.prob.project(&u[k]);
        }
        self.initialize(x0)
    }

    /// Simulates the state trajectory from `x0` under the current inputs
    /// (a cold start; the held set is forgotten). Where the model refuses
    /// a step (e.g. at the Euler singularity) the rest of the trajectory
    /// repeats the last state it reached; multiple shooting does not need
    /// a consistent start.
    ///
    /// Errors: [`ControlError::NonFinite`] for a non-finite state.
    pub fn initialize(&mut self, x0: &State<T>) -> Result<(), ControlError> {
        self.prob.set_initial_state(x0)?;
        let mut x = self.prob.x0;
        self.xs[0] = x;
        for k in 0..N {
            let u = self.prob.project(&self.us[k]);
            self.us[k] = u;
            if let Ok(next) = self.prob.step(&x, &u) {
                if next.iter().all(|v| v.is_finite()) {
                    x = next;
                }
            }
            if k + 1 < N {
                self.xs[k + 1] = x;
            } else {
                self.x_end = x;
            }
        }
        self.qp.held = [[false; 4]; N];
        self.initialized = true;
        self.prepared = false;
        Ok(())
    }

    /// Forgets the trajectory: hover inputs, to be simulated from the next
    /// initial state.
    pub fn reset(&mut self) {
        self.us = [self.prob.hover; N];
        self.prob.u_prev = self.prob.hover;
        self.qp.held = [[false; 4]; N];
        self.initialized = false;
        self.prepared = false;
        self.report = RtiReport::default();
    }

    /// Shifts the trajectory by `steps` prediction steps (fractional steps
    /// interpolate linearly; the tail repeats the last state and input; the
    /// held set moves with it) and records the first input as applied.
    /// A non-finite or non-positive `steps` leaves it alone.
    pub fn advance(&mut self, steps: T) {
        let Some((whole, rest)) = super::solver::split_steps::<T, N>(steps) else {
            return;
        };
        self.prob.u_prev = self.prob.project(&self.us[0]);
        let (us, xs, xe, held) = (self.us, self.xs, self.x_end, self.qp.held);
        let u_at = |j: usize| us[j.min(N - 1)];
        let x_at = |j: usize| if j < N { xs[j] } else { xe };
        for k in 0..N {
            let j = k + whole;
            self.us[k] = u_at(j) + (u_at(j + 1) - u_at(j)) * rest;
            self.xs[k] = x_at(j) + (x_at(j + 1) - x_at(j)) * rest;
            // An interpolated input may have left its bound; `prepare`
            // keeps only the held inputs still at one.
            self.qp.held[k] = held[j.min(N - 1)];
        }
        self.x_end = xe;
        self.prepared = false;
    }

    /// The preparation phase: linearizes at the current trajectory (after
    /// [`Self::advance`]), builds the QP and factors it for the held set of
    /// the previous solution. Without a trajectory yet, it first simulates
    /// one from the last initial state ([`Self::initialize`]).
    ///
    /// Errors: [`ControlError::Config`] on an unconfigured solver
    /// ([`Self::unconfigured`]), [`ControlError::Model`] when the model
    /// refuses a linearization point, [`ControlError::NonFinite`] when the
    /// cost at it overflows, [`ControlError::Qp`] for non-finite QP data or
    /// a Riccati block that is not positive definite.
    pub fn prepare(&mut self) -> Result<(), ControlError> {
        self.prepared = false;
        self.check_configured()?;
        if !self.initialized {
            let x0 = State::from_vector(&self.prob.x0);
            self.initialize(&x0)?;
        }
        let mut cost = T::zero();
        let mut defect = T::zero();
        for k in 0..N {
            self.us[k] = self.prob.project(&self.us[k]);
        }
        for k in 0..N {
            let j = self.prob.step_jacobians(&self.xs[k], &self.us[k])?;
            let xn = if k + 1 < N {
                self.xs[k + 1]
            } else {
                self.x_end
            };
            let mut c = j.next - xn;
            // A yaw that wrapped between the measurement and the shifted
            // trajectory is the same attitude.
            c[8] = wrap_angle(c[8]);
            defect = defect.max(c.amax());
            let d = &mut self.qp.data;
            d.a[k] = j.phi_x;
            d.b[k] = j.phi_u;
            d.c[k] = c;
            (d.hinge[k], d.wv[k]) = self.prob.state_model(&xn, k + 1);
            let (r, rv) = self.prob.input_model(&self.us, k);
            d.r[k] = r;
            d.rv[k] = rv;
            d.lo[k] = self.prob.lo - self.us[k];
            d.hi[k] = self.prob.hi - self.us[k];
            cost += self.prob.input_cost(&self.us, k) + self.prob.state_cost(&xn, k + 1);
        }
        self.qp.invalidate();
        self.qp.data.check()?;
        // Finite QP data can still sum to an infinite cost (errors of 1e300
        // m squared); the report must not carry it silently.
        if !cost.is_finite() {
            return Err(ControlError::NonFinite {
                what: "NMPC cost at the linearization point",
            });
        }
        let mut rep = RtiReport {
            cost,
            defect,
            ..RtiReport::default()
        };
        self.qp.prepare(&mut rep.qp)?;
        self.report = rep;
        self.prepared = true;
        Ok(())
    }

    /// The feedback phase: the QP's solution for the measured `x0`, the
    /// full step on the trajectory, and the report. The input to apply is
    /// then [`Self::first_input`].
    ///
    /// Errors: [`ControlError::NonFinite`] for a non-finite state,
    /// [`ControlError::Config`] without a preceding [`Self::prepare`],
    /// [`ControlError::Qp`] when the QP fails (the trajectory is kept).
    pub fn feedback(&mut self, x0: &State<T>) -> Result<RtiReport<T>, ControlError> {
        self.prob.set_initial_state(x0)?;
        if !self.prepared {
            return Err(ControlError::Config {
                reason: "feedback needs a prepared step (call prepare first)",
            });
        }
        self.prepared = false;
        let mut dx0 = self.prob.x0 - self.xs[0];
        dx0[8] = wrap_angle(dx0[8]);
        let mut rep = self.report;
        self.qp.solve(
            &dx0,
            self.opts.qp_iterations,
            self.cfg.max_backtracks,
            self.cfg.armijo,
            &mut rep.qp,
        )?;
        let mut step = T::zero();
        for k in 0..N {
            step = step.max(self.qp.du[k].amax());
            self.us[k] = self.prob.project(&(self.us[k] + self.qp.du[k]));
            if k + 1 < N {
                self.xs[k + 1] += self.qp.dx[k];
            } else {
                self.x_end += self.qp.dx[k];
            }
        }
        self.xs[0] = self.prob.x0;
        rep.step = step;
        rep.violation = self.violation();
        rep.sqp_iterations = self.report.sqp_iterations + 1;
        rep.qp_iterations = self.report.qp_iterations + rep.qp.iterations;
        self.report = rep;
        Ok(rep)
    }

    /// Sets the problem and runs [`RtiOptions::sqp_iterations`] SQP
    /// iterations from the current trajectory (simulated from `x0` first
    /// if there is none yet). Errors: as [`Self::prepare`] and
    /// [`Self::feedback`].
    pub fn solve(
        &mut self,
        x0: &State<T>,
        refs: &[Reference<T>; N],
    ) -> Result<RtiReport<T>, ControlError> {
        self.set_problem(x0, refs)?;
        self.solve_current()
    }

    /// [`Self::solve`] for the problem last set.
    pub fn solve_current(&mut self) -> Result<RtiReport<T>, ControlError> {
        self.check_configured()?;
        let x0 = State::from_vector(&self.prob.x0);
        if !self.initialized {
            self.initialize(&x0)?;
        }
        let (mut iters, mut sqp) = (0, 0);
        let mut rep = RtiReport::default();
        for _ in 0..self.opts.sqp_iterations {
            self.prepare()?;
            self.report.qp_iterations = iters;
            self.report.sqp_iterations = sqp;
            rep = self.feedback(&x0)?;
            iters = rep.qp_iterations;
            sqp = rep.sqp_iterations;
        }
        Ok(rep)
    }

    /// The cost of the NMPC problem for the current inputs, simulated from
    /// the last initial state (single shooting, as the gradient solver
    /// measures it): an independent check of the trajectory.
    ///
    /// Errors: [`ControlError::Model`] when the simulation fails.
    pub fn simulated_cost(&self) -> Result<T, ControlError> {
        let mut x = self.prob.x0;
        let mut cost = T::zero();
        for k in 0..N {
            x = self.prob.step(&x, &self.us[k])?;
            cost += self.prob.input_cost(&self.us, k) + self.prob.state_cost(&x, k + 1);
        }
        Ok(cost)
    }

    fn violation(&self) -> T {
        let mut worst = T::zero();
        for i in 1..=N {
            let a = if i < N { &self.xs[i] } else { &self.x_end };
            let v = (a[6].abs().max(a[7].abs()) - self.prob.angle_limit).max(T::zero());
            worst = worst.max(v);
        }
        worst
    }

    pub(crate) fn problem_mut(&mut self) -> &mut Problem<T, N> {
        self.prepared = false;
        &mut self.prob
    }

    pub(crate) fn problem(&self) -> &Problem<T, N> {
        &self.prob
    }
}
