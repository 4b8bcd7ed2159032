//! Linear-quadratic regulators with integral action (LQI) on the hover
//! linearization: the [`HoverLqr`](crate::lqr::HoverLqr) law plus the
//! integrals of the position and yaw errors, so that a constant
//! disturbance (a wrong mass, steady wind, a weak battery) leaves no
//! steady offset.
//!
//! The hover error `e` of [`hover_error`] (12 states) is augmented with
//! `xi`, the integrals of its position and yaw components
//! (`C e = [e_x, e_y, e_z, e_psi]`), and the CARE is solved for
//!
//! ```text
//! d/dt [e ]   [ A  0 ] [e ]   [ B ]
//!      [xi] = [ C  0 ] [xi] + [ 0 ] u,      Q_a = diag(Q, Q_i),  R,
//!
//! u = u_hover - K_x e - K_i xi,      [K_x K_i] = R^-1 B_a' P
//! ```
//!
//! (Young and Willems 1972; Franklin, Powell and Emami-Naeini, "Feedback
//! Control of Dynamic Systems", section 7.10, "integral control"). The
//! integrals add no coupling between the hover blocks: `[x, vx, pitch, q]`
//! becomes `[x, vx, pitch, q, xi_x]`, likewise for y; `[z, vz]` and
//! `[psi, r]` get one more state each, so [`crate::care::solve`] splits the
//! 16 states into blocks of 5, 5, 3 and 3 ([`Lqi`]) and
//! [`DecentralizedLqi`] solves those four by construction.
//!
//! # The integrators
//!
//! `xi` is integrated by forward Euler over the time between updates: at
//! update `k` the error of update `k - 1` is added, `xi += C e_{k-1}
//! (t_k - t_{k-1})`, then the law is applied. Horizontal integrals are kept
//! in the world frame and rotated into the yaw frame for the law (as the
//! errors are, see [`crate::lqr`]), so a world-fixed disturbance keeps its
//! integral when the vehicle turns.
//!
//! Anti-windup, as in [`crate::pid`]: each integral is clamped to its limit
//! ([`LqiWeights::integral_limit`]), and integral `j` is frozen while the
//! allocator reported a [`crate::Limits`] flag on a wrench channel `c`
//! (thrust: `thrust_shifted`; roll and pitch torque: `roll_pitch_scaled`;
//! yaw torque: `yaw_scaled`; all: `clipped`) and integrating would push
//! that channel further the way it fell short: `s_c (-K_i[c][j] e_j) > 0`,
//! `s_c` the sign of demanded minus achieved ([`crate::pid::shortfall`]).
//!
//! [`Controller::reset`] forgets the integrals and the last sample, so the
//! next command is the plain LQR's; [`HoverLqi::align`] instead sets the
//! integrals so that the law reproduces a given wrench (bumpless transfer
//! from another controller).
//!
//! ```
//! use quad_control::lqi::{Lqi, LqiWeights};
//! use quad_control::{Controller, Reference};
//! use quad_model::{Params, State};
//!
//! let p = Params::<f64>::belkheiri2012();
//! let mut lqi = Lqi::new(&p, &LqiWeights::thesis())?;
//! for k in 0..10 {
//!     let cmd = lqi.update(0.01 * f64::from(k), &State::default(), &Reference::default())?;
//!     assert!((cmd.achieved.thrust - 9.81).abs() < 1e-9); // at the setpoint: hover
//! }
//! assert_eq!(lqi.integrals(), &nalgebra::Vector4::zeros());
//! # Ok::<(), quad_control::ControlError>(())
//! ```

use crate::allocation::{Allocator, Limits};
use crate::care::{self, CareOptions};
use crate::controller::{Command, Controller};
use crate::error::{check_fields, components, non_negative, positive, ControlError};
use crate::lqr::{
    hover_error, hover_linearization, subsystem_gain, Centralized, Decentralized, LqrWeights,
};
use crate::pid::shortfall;
use crate::reference::Reference;
use core::marker::PhantomData;
use nalgebra::{SMatrix, SVector, Vector4};
use quad_model::scalar::{all_finite, c, sin_cos, Real};
use quad_model::{Linearization, Params, State, Wrench};

/// Rows of the hover error that are integrated: x, y, z, psi.
const INTEGRATED: [usize; 4] = [0, 1, 2, 8];

/// The components of [`LqiWeights::integral`] and
/// [`LqiWeights::integral_limit`] as errors name them.
const INTEGRAL_NAMES: [&str; 4] = ["integral.x", "integral.y", "integral.z", "integral.psi"];
const LIMIT_NAMES: [&str; 4] = [
    "integral_limit.x",
    "integral_limit.y",
    "integral_limit.z",
    "integral_limit.psi",
];

/// Weights and integral limits of an LQI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqiWeights<T> {
    /// Weights of the 12 hover states and the 4 inputs.
    pub lqr: LqrWeights<T>,
    /// Weights `Q_i` of the integrals `[xi_x, xi_y, xi_z, xi_psi]`
    /// (1/(m^2 s^2), 1/(rad^2 s^2) in the cost), non-negative.
    pub integral: Vector4<T>,
    /// Largest magnitude of each integral, m s (x, y, z) and rad s (psi),
    /// positive.
    pub integral_limit: Vector4<T>,
}

impl<T: Real> LqiWeights<T> {
    /// The thesis's LQR weights ([`LqrWeights::thesis`]) with
    /// `Q_i = diag(20, 20, 60, 10)`: the integral weights twice the
    /// position weights (yaw: equal), which puts the slowest closed-loop
    /// pole near -1.3 1/s, and limits of 2 m s and 2 rad s.
    pub fn thesis() -> Self {
        Self {
            lqr: LqrWeights::thesis(),
            integral: Vector4::new(c(20.0), c(20.0), c(60.0), c(10.0)),
            integral_limit: Vector4::repeat(c(2.0)),
        }
    }

    /// Weights that remove a constant disturbance within 3 s of a 1 m
    /// step: the thesis's `Q` with the altitude weight raised from 30 to
    /// 100, `Q_i = diag(50, 50, 300, 10)` and limits of 2 m s and 2 rad s.
    ///
    /// Why these: with [`LqiWeights::thesis`] on quad-sim's `step-1m-heavy`
    /// (the plant 25 % heavier than the model) the error 3 s after the
    /// step is still 4 cm, 3.6 cm of it in altitude: the `[z, vz, xi_z]`
    /// block is slow and the 1 m horizontal step, flown at up to 1.1 rad
    /// of tilt, drops the altitude while the integral catches up. Raising
    /// `Q_z` and `Q_iz` stiffens that block, and a larger horizontal
    /// integral weight shortens the tail of the step; the worst error from
    /// 3 s after the step falls to 2.4 mm (f64, 200 Hz, quad-testkit's
    /// closed loop), at the price of more tilt during the step (1.28 rad
    /// against 1.08). Larger horizontal integral weights tilt further and
    /// overshoot (100: 3.2 mm, 1.47 rad; 300: 8 mm, 1.9 rad), a larger
    /// `Q_iz` overshoots in altitude (600: 7 mm). Closed-loop poles of the
    /// augmented hover linearization of [`Params::belkheiri2012`]:
    /// each horizontal block `[x, vx, pitch, q, xi_x]` at -2.05,
    /// -2.07 +- 2.53i and -13.97 +- 13.97i 1/s (thesis: -1.39,
    /// -2.13 +- 2.34i, same fast pair), altitude `[z, vz, xi_z]` at -1.67
    /// and -2.12 +- 2.43i (thesis: -1.34, -1.56 +- 1.83i), yaw unchanged
    /// (-1.00, -10.54 +- 10.56i). The slowest pole that a position error
    /// excites is thus -1.67 1/s instead of -1.34.
    pub fn offset_free() -> Self {
        let mut lqr = LqrWeights::thesis();
        lqr.q[(2, 2)] = c(100.0);
        Self {
            lqr,
            integral: Vector4::new(c(50.0), c(50.0), c(300.0), c(10.0)),
            integral_limit: Vector4::repeat(c(2.0)),
        }
    }

    /// Belkheiri's LQR weights ([`LqrWeights::belkheiri`]) with
    /// `Q_i = 0.05 I` and limits of 2 m s and 2 rad s.
    pub fn belkheiri() -> Self {
        Self {
            lqr: LqrWeights::belkheiri(),
            integral: Vector4::repeat(c(0.05)),
            integral_limit: Vector4::repeat(c(2.0)),
        }
    }

    /// Checks the integral weights (finite, non-negative) and limits
    /// (finite, positive), in the order `integral.x, .y, .z, .psi`, then
    /// `integral_limit.x .. .psi`; `Q` and `R` are checked by the CARE.
    ///
    /// # Errors
    /// [`ControlError::Parameter`] naming the first bad component (for
    /// example `integral_limit.y`) and its value.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_fields(&components(&INTEGRAL_NAMES, &self.integral), non_negative)?;
        check_fields(&components(&LIMIT_NAMES, &self.integral_limit), positive)
    }

    /// The augmented weight `Q_a = diag(Q, Q_i)` (16 x 16).
    fn augmented_q(&self) -> SMatrix<T, 16, 16> {
        let mut q = SMatrix::<T, 16, 16>::zeros();
        q.fixed_view_mut::<12, 12>(0, 0).copy_from(&self.lqr.q);
        for i in 0..4 {
            q[(12 + i, 12 + i)] = self.integral[i];
        }
        q
    }
}

/// The augmented hover linearization `(A_a, B_a)` of the
/// [module documentation](self).
pub fn augmented<T: Real>(lin: &Linearization<T>) -> (SMatrix<T, 16, 16>, SMatrix<T, 16, 4>) {
    let mut a = SMatrix::<T, 16, 16>::zeros();
    a.fixed_view_mut::<12, 12>(0, 0).copy_from(&lin.a);
    for (i, &row) in INTEGRATED.iter().enumerate() {
        a[(12 + i, row)] = T::one();
    }
    let mut b = SMatrix::<T, 16, 4>::zeros();
    b.fixed_view_mut::<12, 4>(0, 0).copy_from(&lin.b);
    (a, b)
}

/// How an LQI's gain on the 16 augmented states is synthesised:
/// implemented by [`Centralized`] and [`Decentralized`].
pub trait IntegralSynthesis {
    /// The controller's [`Controller::name`].
    const NAME: &'static str;

    /// The gain `[K_x K_i]` (4 x 16) for the augmented problem and the
    /// largest relative residual of the Riccati solutions behind it.
    ///
    /// # Errors
    /// [`ControlError::Care`] if a Riccati equation has no stabilizing
    /// solution.
    fn gain<T: Real>(
        a: &SMatrix<T, 16, 16>,
        b: &SMatrix<T, 16, 4>,
        q: &SMatrix<T, 16, 16>,
        r: &SMatrix<T, 4, 4>,
    ) -> Result<(SMatrix<T, 4, 16>, T), ControlError>;
}

impl IntegralSynthesis for Centralized {
    const NAME: &'static str = "lqi";

    fn gain<T: Real>(
        a: &SMatrix<T, 16, 16>,
        b: &SMatrix<T, 16, 4>,
        q: &SMatrix<T, 16, 16>,
        r: &SMatrix<T, 4, 4>,
    ) -> Result<(SMatrix<T, 4, 16>, T), ControlError> {
        let sol = care::solve_lqr(a, b, q, r, &options())?;
        Ok((sol.k, sol.residual))
    }
}

/// The CARE options of the LQI: the defaults, but with a Newton-Kleinman
/// refinement step tried on every block (`residual_target = 0`; a step is
/// kept only if it lowers the residual). The integral blocks are worse
/// conditioned than the hover ones: in `f32` the yaw block
/// `[psi, r, xi_psi]` of the thesis weights comes out of the sign
/// iteration with a normwise residual of 5e-8, below the default target,
/// but 4e-4 relative to the terms summed, above the acceptance limit, so
/// the default options refuse it as inaccurate; two refinement steps bring
/// its gain to single precision.
fn options<T: Real>() -> CareOptions<T> {
    CareOptions {
        residual_target: T::zero(),
        ..CareOptions::default()
    }
}

/// The decoupled subsystems of [`crate::lqr::Decentralized`], each with its
/// integral (states 12..16 are `xi_x, xi_y, xi_z, xi_psi`).
const SUBSYSTEMS5: [([usize; 5], usize); 2] = [([0, 3, 7, 10, 12], 2), ([1, 4, 6, 9, 13], 1)];
const SUBSYSTEMS3: [([usize; 3], usize); 2] = [([2, 5, 14], 0), ([8, 11, 15], 3)];

impl IntegralSynthesis for Decentralized {
    const NAME: &'static str = "dlqi";

    fn gain<T: Real>(
        a: &SMatrix<T, 16, 16>,
        b: &SMatrix<T, 16, 4>,
        q: &SMatrix<T, 16, 16>,
        r: &SMatrix<T, 4, 4>,
    ) -> Result<(SMatrix<T, 4, 16>, T), ControlError> {
        let mut k = SMatrix::<T, 4, 16>::zeros();
        let mut residual = T::zero();
        for (idx, input) in SUBSYSTEMS5 {
            residual = residual.max(subsystem_gain(
                (a, b, q, r),
                &idx,
                input,
                &options(),
                &mut k,
            )?);
        }
        for (idx, input) in SUBSYSTEMS3 {
            residual = residual.max(subsystem_gain(
                (a, b, q, r),
                &idx,
                input,
                &options(),
                &mut k,
            )?);
        }
        Ok((k, residual))
    }
}

/// What the integrators keep of the last update: its time, the
/// integrated errors in the yaw frame with the frozen ones zeroed, and the
/// yaw that rotates them back into the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample<T> {
    t: T,
    rate: Vector4<T>,
    yaw: T,
}

/// An LQI on the hover linearization: the law of the
/// [module documentation](self), gain synthesised by `S` at construction.
/// Use it through [`Lqi`] or [`DecentralizedLqi`].
#[derive(Clone, Copy, Debug)]
pub struct HoverLqi<T, S> {
    k: SMatrix<T, 4, 16>,
    hover: Wrench<T>,
    allocator: Allocator<T>,
    residual: T,
    limit: Vector4<T>,
    /// `[xi_x, xi_y]` in the world frame, `xi_z`, `xi_psi`.
    xi: Vector4<T>,
    last: Option<Sample<T>>,
    synthesis: PhantomData<S>,
}

/// Centralized LQI: one CARE on the 16 augmented states.
pub type Lqi<T> = HoverLqi<T, Centralized>;

/// Decentralized LQI: one CARE per hover subsystem with its integral;
/// cross-couplings are ignored, as in [`crate::lqr::DecentralizedLqr`].
pub type DecentralizedLqi<T> = HoverLqi<T, Decentralized>;

impl<T: Real, S: IntegralSynthesis> HoverLqi<T, S> {
    /// Linearizes `params` at hover, augments it with the integrals and
    /// synthesises the gain for `weights`.
    ///
    /// # Errors
    /// [`ControlError::Parameter`] for bad integral weights or limits (as
    /// [`LqiWeights::validate`]), [`ControlError::Model`] if the airframe
    /// cannot hover, [`ControlError::Care`] if a Riccati equation has no
    /// stabilizing solution (or bad `Q`, `R`).
    pub fn new(params: &Params<T>, weights: &LqiWeights<T>) -> Result<Self, ControlError> {
        weights.validate()?;
        let (lin, _) = hover_linearization(params)?;
        let (a, b) = augmented(&lin);
        let (k, residual) = S::gain(&a, &b, &weights.augmented_q(), &weights.lqr.r)?;
        Ok(Self {
            k,
            hover: params.hover_wrench(),
            allocator: Allocator::new(params),
            residual,
            limit: weights.integral_limit,
            xi: Vector4::zeros(),
            last: None,
            synthesis: PhantomData,
        })
    }

    /// The gain `[K_x K_i]` (4 x 16).
    pub fn gain(&self) -> &SMatrix<T, 4, 16> {
        &self.k
    }

    /// Relative residual of the Riccati solution behind the gain (the
    /// largest over the subsystems of [`DecentralizedLqi`]).
    pub fn care_residual(&self) -> T {
        self.residual
    }

    /// The integrals `[xi_x, xi_y, xi_z, xi_psi]`, horizontal ones in the
    /// world frame.
    pub fn integrals(&self) -> &Vector4<T> {
        &self.xi
    }

    /// Bumpless transfer: sets the integrals (clamped to their limits) so
    /// that the law at `state` and `reference` asks for `wrench`, and
    /// forgets the last sample.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for non-finite inputs,
    /// [`ControlError::Solver`] if the integral gain `K_i` is singular (an
    /// integral weight of zero).
    pub fn align(
        &mut self,
        state: &State<T>,
        reference: &Reference<T>,
        wrench: &Wrench<T>,
    ) -> Result<(), ControlError> {
        if !wrench.is_finite() {
            return Err(ControlError::NonFinite { what: "wrench" });
        }
        let e = hover_error(state, reference)?;
        let kx = self.k.fixed_view::<4, 12>(0, 0);
        let ki = self.k.fixed_view::<4, 4>(0, 12).into_owned();
        let rhs = self.hover.to_vector() - kx * e - wrench.to_vector();
        let xi_yaw = ki
            .lu()
            .solve(&rhs)
            .filter(all_finite)
            .ok_or(ControlError::Solver {
                reason: "LQI integral gain is singular",
            })?;
        self.xi = to_world(&xi_yaw, state.yaw());
        self.clamp();
        self.last = None;
        Ok(())
    }

    /// Adds the last sample's integrated errors over the time since it.
    fn integrate(&mut self, t: T) -> Result<(), ControlError> {
        let Some(last) = self.last else {
            return Ok(());
        };
        let h = t - last.t;
        if !h.is_finite() {
            return Err(ControlError::NonFinite { what: "time step" });
        }
        if h < T::zero() {
            return Err(ControlError::Config {
                reason: "LQI update time went backwards (reset first)",
            });
        }
        self.xi += to_world(&last.rate, last.yaw) * h;
        self.clamp();
        Ok(())
    }

    fn clamp(&mut self) {
        for i in 0..4 {
            self.xi[i] = self.xi[i].clamp(-self.limit[i], self.limit[i]);
        }
    }

    /// The integrated errors of this update, zeroed where integrating
    /// would wind up against the limits the allocator reported.
    fn rates(&self, e: &SVector<T, 12>, u: &Wrench<T>, got: &Wrench<T>, l: &Limits) -> Vector4<T> {
        let tol = c(1e-9);
        let mut short = Vector4::zeros();
        let d = u.thrust - got.thrust;
        if l.thrust_shifted || l.clipped {
            short[0] = if d > tol {
                T::one()
            } else if d < -tol {
                -T::one()
            } else {
                T::zero()
            };
        }
        let torque = shortfall(&u.torque, &got.torque, tol);
        if l.roll_pitch_scaled || l.clipped {
            short[1] = torque.x;
            short[2] = torque.y;
        }
        if l.yaw_scaled || l.clipped {
            short[3] = torque.z;
        }
        Vector4::from_fn(|j, _| {
            let ej = e[INTEGRATED[j]];
            let winding = (0..4).any(|ch| short[ch] * (-self.k[(ch, 12 + j)] * ej) > T::zero());
            if winding {
                T::zero()
            } else {
                ej
            }
        })
    }
}

/// Integrals in the yaw frame rotated into the world frame (x, y only).
fn to_world<T: Real>(v: &Vector4<T>, yaw: T) -> Vector4<T> {
    let (s, co) = sin_cos(yaw);
    Vector4::new(co * v.x - s * v.y, s * v.x + co * v.y, v.z, v.w)
}

/// Integrals in the world frame rotated into the yaw frame (x, y only).
fn to_yaw<T: Real>(v: &Vector4<T>, yaw: T) -> Vector4<T> {
    to_world(v, -yaw)
}

impl<T: Real, S: IntegralSynthesis> Controller<T> for HoverLqi<T, S> {
    fn update(
        &mut self,
        t: T,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Command<T>, ControlError> {
        if !t.is_finite() {
            return Err(ControlError::NonFinite { what: "time" });
        }
        let e = hover_error(state, reference)?;
        self.integrate(t)?;
        let yaw = state.yaw();
        let kx = self.k.fixed_view::<4, 12>(0, 0);
        let ki = self.k.fixed_view::<4, 4>(0, 12);
        let u = self.hover.to_vector() - kx * e - ki * to_yaw(&self.xi, yaw);
        if !all_finite(&u) {
            return Err(ControlError::Solver {
                reason: "LQI produced a non-finite wrench",
            });
        }
        let wrench = Wrench::from_vector(&u);
        let alloc = self.allocator.allocate(&wrench)?;
        let rate = self.rates(&e, &wrench, &alloc.achieved, &alloc.limits);
        self.last = Some(Sample { t, rate, yaw });
        Ok(Command::from_allocation(wrench, &alloc))
    }

    fn name(&self) -> &'static str {
        S::NAME
    }

    fn reset(&mut self) {
        self.xi = Vector4::zeros();
        self.last = None;
    }
}

#[cfg(test)]
mod tests;
