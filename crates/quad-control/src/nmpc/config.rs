//! Configuration of the NMPC: horizon step, weights, soft limits, decision
//! variables and iteration budget.

use crate::ControlError;
use nalgebra::{Matrix4, SMatrix, Vector4};
use quad_model::scalar::{all_finite, c, Real};
use quad_model::{Disturbance, Params};

/// The longest memory of the non-monotone line search, as a literal, so that
/// [`MAX_MEMORY`] and the message of [`NmpcConfig::validate`] are one number.
macro_rules! max_memory {
    () => {
        16
    };
}

/// Longest memory of the non-monotone line search ([`NmpcConfig::memory`]).
pub const MAX_MEMORY: usize = max_memory!();

/// What [`NmpcConfig::validate`] says about a memory outside `1..=MAX_MEMORY`.
const MEMORY_RANGE: &str = concat!("memory must be in 1..=", max_memory!());

/// What the optimiser chooses at each step of the horizon. Both are boxes,
/// so the input limits are met exactly by projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision<T> {
    /// The four rotor speeds (rad/s), boxed by each rotor's
    /// `speed_min..=speed_max`: the motor limits themselves. The model is
    /// driven by [`quad_model::Input::Rotors`], gyroscopic term included.
    RotorSpeeds,
    /// The wrench `[T, tau_x, tau_y, tau_z]` inside the box `lo..=hi`. The
    /// model is driven by [`quad_model::Input::Wrench`] with the rotor
    /// momentum of the hover trim; the first wrench is turned into rotor
    /// speeds by the [`crate::Allocator`], which keeps them inside the motor
    /// limits (so a box wider than the rotors can deliver is cut there).
    Wrench {
        /// Lower corner of the box.
        lo: Vector4<T>,
        /// Upper corner of the box.
        hi: Vector4<T>,
    },
}

/// The terminal weight `P_f` on the last predicted state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Terminal<T> {
    /// `P / dt`, with `P` the stabilizing solution of the continuous
    /// algebraic Riccati equation of the hover linearization for the same
    /// `Q` and `R` (computed by [`crate::care::solve`]). The stage costs are
    /// summed without a factor `dt`, so the continuous cost-to-go
    /// `x' P x = integral (x'Qx + u'Ru) dt` is `1/dt` times larger in the
    /// units of the sum.
    Lqr,
    /// The stage weight `Q` again.
    Stage,
    /// A given symmetric positive semidefinite matrix.
    Matrix(SMatrix<T, 12, 12>),
}

/// How the first trial step of each iteration is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepRule {
    /// Twice the last accepted step, then Armijo backtracking.
    Armijo,
    /// The Barzilai-Borwein step `s's / s'y` (safeguarded to
    /// `[step_min, step_max]`), then Armijo backtracking.
    BarzilaiBorwein,
}

/// The iteration: which projected-gradient variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Spectral projected gradient (Birgin, Martínez and Raydan 2000) in
    /// the diagonally scaled variables, with the [`StepRule`] and the
    /// (non-)monotone Armijo rule of memory [`NmpcConfig::memory`].
    Spg,
    /// FISTA momentum (Beck and Teboulle 2009) with backtracking and the
    /// function-value restart of O'Donoghue and Candès (2015), kept
    /// monotone; the [`StepRule`] is not used.
    Fista,
    /// Two-metric projection (Bertsekas 1982): the gradient scaled by the
    /// inverse hover Hessian on the free inputs (a Riccati sweep) and by the
    /// diagonal on the inputs held at a bound, then projected, with Armijo
    /// backtracking on the projected arc.
    TwoMetric,
}

/// What roll and pitch the tracking error is taken against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttitudeReference {
    /// Level: roll and pitch references are zero (as
    /// [`crate::Reference::state_vector`]).
    Level,
    /// The attitude that points the thrust along `a_ref + g e3` at the
    /// reference yaw (differential flatness, Mellinger and Kumar 2011,
    /// drag neglected), so a curved trajectory is not penalised for the
    /// tilt it needs.
    Flat,
}

/// Everything the NMPC needs besides the airframe.
///
/// The weights act on the deviation of the state from the reference and of
/// the input from hover, in the units of the decision variables: `r` and
/// `rate` are per (rad/s)^2 in [`Decision::RotorSpeeds`] mode and per N^2
/// and (N m)^2 in [`Decision::Wrench`] mode; [`NmpcConfig::to_rotor_speeds`]
/// converts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NmpcConfig<T> {
    /// Prediction step, s.
    pub dt: T,
    /// State weight `Q` (12 x 12, symmetric positive semidefinite).
    pub q: SMatrix<T, 12, 12>,
    /// Input weight `R` on the deviation from hover (4 x 4, symmetric
    /// positive definite).
    pub r: Matrix4<T>,
    /// Input-rate weight `S` on `u_k - u_{k-1}` (symmetric positive
    /// semidefinite; zero switches it off). `u_{-1}` is the input applied at
    /// the previous solve (hover before the first).
    pub rate: Matrix4<T>,
    /// Terminal weight.
    pub terminal: Terminal<T>,
    /// Roll and pitch beyond which the soft penalty acts, rad.
    pub angle_limit: T,
    /// Weight `w` of the soft penalty `w (|angle| - limit)^2` beyond the
    /// limit, per rad^2 and per predicted state; zero switches it off.
    pub angle_weight: T,
    /// The decision variables.
    pub decision: Decision<T>,
    /// The roll and pitch references.
    pub attitude: AttitudeReference,
    /// Disturbance the prediction model assumes (wind, force, torque).
    pub disturbance: Disturbance<T>,
    /// Hard cap on iterations per solve.
    pub max_iterations: u32,
    /// Hard cap on step-size trials per iteration.
    pub max_backtracks: u32,
    /// Stop when the scaled projected-gradient norm is at most this.
    pub tolerance: T,
    /// Initial-step rule.
    pub step_rule: StepRule,
    /// The iteration.
    pub method: Method,
    /// [`Method::TwoMetric`] only: re-linearize its model at the current
    /// state and first warm-start input at every solve (one linearization
    /// and one Riccati factorization per solve) instead of keeping the
    /// hover linearization.
    pub relinearize: bool,
    /// Memory `M` of the non-monotone line search (Grippo, Lampariello and
    /// Lucidi 1986): a trial is accepted against the worst of the last `M`
    /// costs; 1 is the monotone Armijo rule. At most
    /// [`super::MAX_MEMORY`]. The best iterate is returned either way.
    pub memory: u32,
    /// Armijo constant `sigma` in `(0, 1)`.
    pub armijo: T,
    /// Smallest trial step.
    pub step_min: T,
    /// Largest trial step.
    pub step_max: T,
}

impl<T: Real> NmpcConfig<T> {
    /// The workspace's standard problem (used by the benches and the Python
    /// peer comparison): `dt = 0.05 s`,
    /// `Q = diag(10, 10, 30, 1, 1, 1, 1, 1, 1, 0.1, 0.1, 0.1)`,
    /// `R = diag(0.1, 1, 1, 1)` on the wrench deviation from hover, the
    /// wrench box `0 <= T <= 2 m g`, `|tau| <= 0.5 N m`, soft roll/pitch
    /// limit 0.5 rad with weight 1e3, terminal from the CARE, level attitude
    /// reference, two-metric projected steps, at most 40 iterations of at
    /// most 8 trials each.
    ///
    /// The cap of 40 keeps the closed loop of the standard step within 5 %
    /// of the one with converged solutions (RMS position error; asserted by
    /// the test `default_cap_tracks_within_5_percent_of_converged_solves`
    /// against solves capped at 2000 iterations); most solves stop much
    /// earlier, at the gradient tolerance. A tighter real-time budget is a
    /// smaller `max_iterations`, traded against tracking. `BENCHMARKS.md`
    /// measures both: the closed loop against IPOPT's exact solutions under
    /// "NMPC closed loop, step to (1, 1, 1)", the sweep of the cap under
    /// "NMPC: memory, cap sweep, optimality".
    ///
    /// On a plant far from the believed model the capped solves can hold a
    /// second closed-loop attractor: on quad-sim's 200 dispersed plants of
    /// `step-1m` (mass +-25 %, inertia +-30 %), 4 runs of the plain NMPC
    /// still swung in roll and pitch 5 to 6 s after the step, the 2 Hz
    /// coning (about 0.2 rad) that the same sweep showed in `nmpc-obs`,
    /// where every solve of it ended at the cap. Weighting the
    /// body rates 0.4 instead of 0.1 removes it (quad-sim's `nmpc-obs`,
    /// `registry::NMPC_OBS_RATE_WEIGHT`, has the figures); the standard
    /// problem keeps 0.1, the weights its peer comparisons are made with.
    pub fn standard(params: &Params<T>) -> Self {
        let q =
            SMatrix::<T, 12, 12>::from_diagonal(&nalgebra::SVector::<T, 12>::from_column_slice(&[
                c(10.0),
                c(10.0),
                c(30.0),
                T::one(),
                T::one(),
                T::one(),
                T::one(),
                T::one(),
                T::one(),
                c(0.1),
                c(0.1),
                c(0.1),
            ]));
        let r = Matrix4::from_diagonal(&Vector4::new(c(0.1), T::one(), T::one(), T::one()));
        let mg = params.mass() * params.gravity();
        let tau: T = c(0.5);
        Self {
            dt: c(0.05),
            q,
            r,
            rate: Matrix4::zeros(),
            terminal: Terminal::Lqr,
            angle_limit: c(0.5),
            angle_weight: c(1e3),
            decision: Decision::Wrench {
                lo: Vector4::new(T::zero(), -tau, -tau, -tau),
                hi: Vector4::new(mg * c(2.0), tau, tau, tau),
            },
            attitude: AttitudeReference::Level,
            disturbance: Disturbance::none(),
            max_iterations: 40,
            max_backtracks: 8,
            // 1e-6 in f64; in f32 rounding of the cost keeps the projected
            // gradient above that, so stop at a few sqrt(eps) instead.
            tolerance: c::<T>(1e-6).max(T::default_epsilon().sqrt() * c(3.0)),
            step_rule: StepRule::BarzilaiBorwein,
            method: Method::TwoMetric,
            relinearize: true,
            memory: 1,
            armijo: c(1e-4),
            step_min: c(1e-8),
            step_max: c(1e4),
        }
    }

    /// This configuration with rotor speeds as decision variables and the
    /// wrench weights `R`, `S` carried over to rotor speeds at hover,
    /// `J' R J` with `J = d wrench / d w = E diag(2 w_hover)`, so that the
    /// cost is the same to first order around hover. A
    /// [`Method::TwoMetric`] configuration without
    /// [`NmpcConfig::relinearize`] switches to [`Method::Spg`] with memory 10
    /// (see the module documentation for why).
    ///
    /// Errors: [`ControlError::Model`] if the airframe cannot hover.
    pub fn to_rotor_speeds(mut self, params: &Params<T>) -> Result<Self, ControlError> {
        if let Decision::Wrench { .. } = self.decision {
            let w = params.hover()?;
            let j = params.mixer().effectiveness() * Matrix4::from_diagonal(&(w * c::<T>(2.0)));
            self.r = j.transpose() * self.r * j;
            self.rate = j.transpose() * self.rate * j;
            self.decision = Decision::RotorSpeeds;
            if self.method == Method::TwoMetric && !self.relinearize {
                // A metric kept at hover is a Gauss-Newton model in which
                // the inputs enter linearly; rotor speeds enter squared, and
                // far from hover the curvature it leaves out (thrust ~ w^2
                // times a large adjoint) makes its steps poor. The
                // diagonally scaled, non-monotone SPG does not rely on it.
                self.method = Method::Spg;
                self.memory = 10;
            }
        }
        Ok(self)
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ControlError> {
        let cfg = |reason| Err(ControlError::Config { reason });
        if !(self.dt.is_finite() && self.dt > T::zero()) {
            return cfg("dt must be positive and finite");
        }
        if !all_finite(&self.q) || !all_finite(&self.r) || !all_finite(&self.rate) {
            return Err(ControlError::NonFinite { what: "weights" });
        }
        if !symmetric(&self.q) || !(0..12).all(|i| self.q[(i, i)] >= T::zero()) {
            return cfg("Q must be symmetric with a non-negative diagonal");
        }
        if !symmetric(&self.r) || self.r.cholesky().is_none() {
            return cfg("R must be symmetric positive definite");
        }
        if !symmetric(&self.rate) || !(0..4).all(|i| self.rate[(i, i)] >= T::zero()) {
            return cfg("the rate weight must be symmetric with a non-negative diagonal");
        }
        if let Terminal::Matrix(p) = &self.terminal {
            if !all_finite(p) {
                return Err(ControlError::NonFinite {
                    what: "terminal weight",
                });
            }
            if !symmetric(p) || !(0..12).all(|i| p[(i, i)] >= T::zero()) {
                return cfg("the terminal weight must be symmetric with a non-negative diagonal");
            }
        }
        if !(self.angle_limit.is_finite() && self.angle_limit > T::zero()) {
            return cfg("angle_limit must be positive and finite");
        }
        if !(self.angle_weight.is_finite() && self.angle_weight >= T::zero()) {
            return cfg("angle_weight must be non-negative and finite");
        }
        if let Decision::Wrench { lo, hi } = &self.decision {
            if !all_finite(lo) || !all_finite(hi) {
                return Err(ControlError::NonFinite { what: "wrench box" });
            }
            if !(0..4).all(|i| lo[i] <= hi[i]) {
                return cfg("the wrench box needs lo <= hi");
            }
        }
        if !self.disturbance.is_finite() {
            return Err(ControlError::NonFinite {
                what: "model disturbance",
            });
        }
        if self.max_backtracks == 0 {
            return cfg("max_backtracks must be at least 1");
        }
        if self.memory == 0 || self.memory as usize > MAX_MEMORY {
            return cfg(MEMORY_RANGE);
        }
        if !(self.tolerance.is_finite() && self.tolerance >= T::zero()) {
            return cfg("tolerance must be non-negative and finite");
        }
        if !(self.armijo > T::zero() && self.armijo < T::one()) {
            return cfg("the Armijo constant must lie in (0, 1)");
        }
        if !(self.step_min.is_finite()
            && self.step_max.is_finite()
            && self.step_min > T::zero()
            && self.step_min <= self.step_max)
        {
            return cfg("need 0 < step_min <= step_max, finite");
        }
        Ok(())
    }
}

fn symmetric<T: Real, const D: usize>(m: &SMatrix<T, D, D>) -> bool {
    let scale = m.amax();
    (m - m.transpose()).amax() <= c::<T>(1e-9) * scale
}
