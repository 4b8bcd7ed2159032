//! Linear-quadratic regulators on the hover linearization: centralized
//! (thesis section 2.1; Belkheiri III.A) and decentralized (Belkheiri III.B).
//! One controller, [`HoverLqr`], applies the law below; the two differ only
//! in how the gain is synthesised ([`GainSynthesis`]: [`Centralized`] for
//! [`Lqr`], [`Decentralized`] for [`DecentralizedLqr`]).
//!
//! Both linearize the airframe's own model (quad-model's analytic Jacobians,
//! gravity coupling included) at its hover trim with the wrench
//! `u = [T, tau_x, tau_y, tau_z]` as input, solve the CARE with
//! [`crate::care::solve`] at construction (so firmware computes its gains on
//! the device), and apply
//!
//! ```text
//! u = u_hover - K (x - x_ref),    x_ref = [p_ref, v_ref, 0, 0, psi_ref, 0, 0, psi_ref']
//! ```
//!
//! with the yaw error wrapped to (-pi, pi]. The linearization at yaw `psi`
//! equals the one at zero yaw with horizontal position and velocity errors
//! expressed in the yaw-rotated frame, so the errors are rotated by
//! `Rz(psi)'` first: the gain designed once holds at every heading.
//!
//! The thesis prints an `A` (eq. 46) without the gravity coupling of tilt
//! into horizontal acceleration; with it missing, `x` and `y` would be
//! uncontrollable, so our linearization keeps it (as Belkheiri's `A` does).

use crate::allocation::{cols, each4, Allocator};
use crate::care::{self, CareOptions};
use crate::controller::{Command, Controller};
use crate::error::ControlError;
use crate::reference::{wrap_angle, Reference};
use core::marker::PhantomData;
use nalgebra::{SMatrix, SVector, Vector4};
#[cfg(any(doc, test))]
use quad_model::scalar::mat_vec;
use quad_model::scalar::{c, finite, sin_cos, Real};
use quad_model::{linearize, Disturbance, Input, Linearization, Params, State, Wrench};

/// State and input weights of an LQR, `J = integral x'Qx + u'Ru`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights<T> {
    /// State weight (12 x 12), order of [`State::to_vector`].
    pub q: SMatrix<T, 12, 12>,
    /// Input weight (4 x 4) on `[T, tau_x, tau_y, tau_z]`.
    pub r: SMatrix<T, 4, 4>,
}

impl<T: Real> LqrWeights<T> {
    /// The thesis's weights (section 2.1):
    /// `Q = diag(10, 10, 30, 0, 0, 0, 10, 10, 10, 0, 0, 0)`, `R = I`.
    pub fn thesis() -> Self {
        let q = [
            10.0, 10.0, 30.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0,
        ];
        Self {
            q: SMatrix::from_diagonal(&SVector::from_fn(|i, _| c(q[i]))),
            r: SMatrix::identity(),
        }
    }

    /// Belkheiri's weights (section V): `Q = 0.1 I`, `R = diag(0.1, 10, 100, 10)`.
    pub fn belkheiri() -> Self {
        Self {
            q: SMatrix::identity() * c::<T>(0.1),
            r: SMatrix::from_diagonal(&Vector4::new(c(0.1), c(10.0), c(100.0), c(10.0))),
        }
    }
}

/// The hover linearization `(A, B)` of an airframe with the wrench as input,
/// at its trim rotor speeds (whose net angular momentum enters the
/// gyroscopic terms).
pub fn hover_linearization<T: Real>(
    params: &Params<T>,
) -> Result<(Linearization<T>, Vector4<T>), ControlError> {
    let trim = params.hover()?;
    let input = Input::Wrench {
        wrench: params.hover_wrench(),
        rotor_momentum: params.rotor_momentum(&trim),
    };
    let lin = linearize(params, &State::default(), &input, &Disturbance::none())?;
    Ok((lin, trim))
}

/// The tracking error `x - x_ref` of a hover controller, with horizontal
/// position and velocity errors rotated into the current yaw frame and the
/// yaw error wrapped to (-pi, pi].
pub fn hover_error<T: Real>(
    state: &State<T>,
    reference: &Reference<T>,
) -> Result<SVector<T, 12>, ControlError> {
    if !state.is_finite() {
        return Err(ControlError::NonFinite { what: "state" });
    }
    if !reference.is_finite() {
        return Err(ControlError::NonFinite { what: "reference" });
    }
    let (s, co) = sin_cos(state.yaw());
    // Written out component by component (the same operations in the same
    // order as the rotated vector differences, so the same bits): at
    // `opt-level = "z"` the firmware called nalgebra's `zeros`, `sub` and
    // `copy_from` for each block.
    let (p, pr) = (&state.position, &reference.position);
    let (v, vr) = (&state.velocity, &reference.velocity);
    let (dx, dy) = (p.x - pr.x, p.y - pr.y);
    let (dvx, dvy) = (v.x - vr.x, v.y - vr.y);
    Ok(SVector::<T, 12>::from([
        co * dx + s * dy,
        -s * dx + co * dy,
        p.z - pr.z,
        co * dvx + s * dvy,
        -s * dvx + co * dvy,
        v.z - vr.z,
        state.roll(),
        state.pitch(),
        wrap_angle(state.yaw() - reference.yaw),
        state.rates.x,
        state.rates.y,
        state.rates.z - reference.yaw_rate,
    ]))
}

/// The law `u = u_hover - K e` for the gain `k` (4 x 12) and the error `e`
/// of [`hover_error`], as `[T, tau_x, tau_y, tau_z]`.
///
/// The product is written out on the column-major storage in the order of
/// [`mat_vec`] (`K e = K[:, 11] e_11 + (... + (K[:, 1] e_1 + K[:, 0] e_0))`,
/// then `u_hover - K e` element by element), so it gives the bits of
/// `hover.to_vector() - mat_vec(k, e)`: at `opt-level = "z"` the loops of
/// `mat_vec` stay loops with their index arithmetic (about 12 instructions
/// per entry on the Cortex-M4F), straight-line code is a load, a multiply
/// and an add.
#[inline]
pub fn hover_law<T: Real>(hover: &Wrench<T>, k: &SMatrix<T, 4, 12>, e: &SVector<T, 12>) -> [T; 4] {
    let (k, e) = (cols(k), &cols(e)[0]);
    let tau = &cols(&hover.torque)[0];
    let h = [hover.thrust, tau[0], tau[1], tau[2]];
    each4!(|i| {
        let mut y = k[0][i] * e[0];
        y = k[1][i] * e[1] + y;
        y = k[2][i] * e[2] + y;
        y = k[3][i] * e[3] + y;
        y = k[4][i] * e[4] + y;
        y = k[5][i] * e[5] + y;
        y = k[6][i] * e[6] + y;
        y = k[7][i] * e[7] + y;
        y = k[8][i] * e[8] + y;
        y = k[9][i] * e[9] + y;
        y = k[10][i] * e[10] + y;
        y = k[11][i] * e[11] + y;
        h[i] - y
    })
}

/// How a hover LQR's gain is synthesised from the hover linearization and
/// the weights: [`Centralized`] or [`Decentralized`].
pub trait GainSynthesis {
    /// The controller's [`Controller::name`].
    const NAME: &'static str;

    /// The gain `K` (4 x 12) for `lin` and `weights`, and the relative
    /// residual of the Riccati solution behind it (the largest over the
    /// CAREs solved).
    ///
    /// # Errors
    /// [`ControlError::Care`] if a Riccati equation has no stabilizing
    /// solution.
    fn gain<T: Real>(lin: &Linearization<T>, weights: &LqrWeights<T>) -> Synthesized<T>;
}

/// What a [`GainSynthesis`] returns: the gain `K` (4 x 12) and the largest
/// relative residual of the Riccati solutions behind it.
pub type Synthesized<T> = Result<(SMatrix<T, 4, 12>, T), ControlError>;

/// An LQR on the hover linearization: the law
/// `u = u_hover - K (x - x_ref)` of the [module documentation](self), with the
/// gain synthesised by `S` at construction. Use it through [`Lqr`] or
/// [`DecentralizedLqr`].
#[derive(Clone, Copy, Debug)]
pub struct HoverLqr<T, S> {
    k: SMatrix<T, 4, 12>,
    hover: Wrench<T>,
    allocator: Allocator<T>,
    residual: T,
    synthesis: PhantomData<S>,
}

/// Centralized LQR on the full 12-state hover linearization.
///
/// ```
/// use quad_control::lqr::{Lqr, LqrWeights};
/// use quad_control::{Controller, Reference};
/// use quad_model::{Params, State};
///
/// let p = Params::<f64>::belkheiri2012();
/// let mut lqr = Lqr::new(&p, &LqrWeights::thesis())?;
/// let cmd = lqr.update(0.0, &State::default(), &Reference::default())?;
/// assert!((cmd.achieved.thrust - 9.81).abs() < 1e-9); // at the setpoint: hover
/// # Ok::<(), quad_control::ControlError>(())
/// ```
pub type Lqr<T> = HoverLqr<T, Centralized>;

/// Decentralized LQR: four independent subsystems cut out of the hover
/// linearization, each with its own CARE; cross-couplings (present on an
/// asymmetric airframe) are ignored by design.
pub type DecentralizedLqr<T> = HoverLqr<T, Decentralized>;

impl<T: Real, S: GainSynthesis> HoverLqr<T, S> {
    /// Linearizes `params` at hover and synthesises the gain for `weights`
    /// ([`Centralized`]: one CARE for the whole model; [`Decentralized`]:
    /// one per subsystem, with the diagonal blocks of `weights`).
    ///
    /// # Errors
    /// [`ControlError::Model`] if the airframe cannot hover,
    /// [`ControlError::Care`] if a Riccati equation has no stabilizing
    /// solution.
    pub fn new(params: &Params<T>, weights: &LqrWeights<T>) -> Result<Self, ControlError> {
        let (lin, _) = hover_linearization(params)?;
        let (k, residual) = S::gain(&lin, weights)?;
        Ok(Self {
            k,
            hover: params.hover_wrench(),
            allocator: Allocator::new(params),
            residual,
            synthesis: PhantomData,
        })
    }

    /// The gain `K` (4 x 12).
    pub fn gain(&self) -> &SMatrix<T, 4, 12> {
        &self.k
    }

    /// Relative residual of the Riccati solution behind the gain (the
    /// largest over the subsystems of [`DecentralizedLqr`]).
    pub fn care_residual(&self) -> T {
        self.residual
    }
}

impl<T: Real, S: GainSynthesis> Controller<T> for HoverLqr<T, S> {
    fn update(
        &mut self,
        _t: T,
        state: &State<T>,
        reference: &Reference<T>,
    ) -> Result<Command<T>, ControlError> {
        let e = hover_error(state, reference)?;
        let u = hover_law(&self.hover, &self.k, &e);
        if !(finite(u[0]) && finite(u[1]) && finite(u[2]) && finite(u[3])) {
            return Err(ControlError::Solver {
                reason: "LQR produced a non-finite wrench",
            });
        }
        let wrench = Wrench::new(u[0], u[1], u[2], u[3]);
        let alloc = self.allocator.allocate(&wrench)?;
        Ok(Command::from_allocation(wrench, &alloc))
    }

    fn name(&self) -> &'static str {
        S::NAME
    }
}

/// One CARE for the full 12-state hover linearization (thesis section 2.1;
/// Belkheiri III.A).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Centralized {}

impl GainSynthesis for Centralized {
    const NAME: &'static str = "lqr";

    fn gain<T: Real>(lin: &Linearization<T>, weights: &LqrWeights<T>) -> Synthesized<T> {
        let sol = care::solve_lqr(
            &lin.a,
            &lin.b,
            &weights.q,
            &weights.r,
            &CareOptions::default(),
        )?;
        Ok((sol.k, sol.residual))
    }
}

/// State indices and input of each decoupled subsystem of Belkheiri
/// eq. 15-18, in our state order: x-theta driven by `tau_y`, y-phi by
/// `tau_x`, z by `T`, psi by `tau_z`. (Belkheiri's eq. 15 pairs x-theta with
/// `U_2` and `1/I_x`; pitch is driven by `tau_theta = U_3` through `I_y`.)
const SUBSYSTEMS4: [([usize; 4], usize); 2] = [([0, 3, 7, 10], 2), ([1, 4, 6, 9], 1)];
const SUBSYSTEMS2: [([usize; 2], usize); 2] = [([2, 5], 0), ([8, 11], 3)];

/// Four CAREs, one per subsystem of Belkheiri eq. 15-18 (Belkheiri III.B),
/// each cut out of the hover linearization with the diagonal blocks of the
/// weights; their gains assembled into a block gain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decentralized {}

impl GainSynthesis for Decentralized {
    const NAME: &'static str = "dlqr";

    fn gain<T: Real>(lin: &Linearization<T>, weights: &LqrWeights<T>) -> Synthesized<T> {
        let mut k = SMatrix::<T, 4, 12>::zeros();
        let mut residual = T::zero();
        let whole = (&lin.a, &lin.b, &weights.q, &weights.r);
        let opts = CareOptions::default();
        for (idx, input) in SUBSYSTEMS4 {
            residual = residual.max(subsystem_gain(whole, &idx, input, &opts, &mut k)?);
        }
        for (idx, input) in SUBSYSTEMS2 {
            residual = residual.max(subsystem_gain(whole, &idx, input, &opts, &mut k)?);
        }
        Ok((k, residual))
    }
}

/// A whole problem `(A, B, Q, R)` of `NX` states and the four wrench inputs.
pub(crate) type Whole<'a, T, const NX: usize> = (
    &'a SMatrix<T, NX, NX>,
    &'a SMatrix<T, NX, 4>,
    &'a SMatrix<T, NX, NX>,
    &'a SMatrix<T, 4, 4>,
);

/// Solves the CARE of the subsystem of `whole` with states `idx` and the
/// single input `input` with options `opts`, writes its gain into row
/// `input` of `k`, and returns its residual.
pub(crate) fn subsystem_gain<T: Real, const NX: usize, const D: usize>(
    (wa, wb, wq, wr): Whole<'_, T, NX>,
    idx: &[usize; D],
    input: usize,
    opts: &CareOptions<T>,
    k: &mut SMatrix<T, 4, NX>,
) -> Result<T, ControlError> {
    let a = SMatrix::<T, D, D>::from_fn(|i, j| wa[(idx[i], idx[j])]);
    let b = SMatrix::<T, D, 1>::from_fn(|i, _| wb[(idx[i], input)]);
    let q = SMatrix::<T, D, D>::from_fn(|i, j| wq[(idx[i], idx[j])]);
    let r = SMatrix::<T, 1, 1>::new(wr[(input, input)]);
    let sol = care::solve_lqr(&a, &b, &q, &r, opts)?;
    for (i, &s) in idx.iter().enumerate() {
        k[(input, s)] = sol.k[(0, i)];
    }
    Ok(sol.residual)
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_testkit::rng::Rng;

    /// [`hover_law`] gives the bits of `hover - mat_vec(K, e)` (f64, f32).
    #[test]
    fn hover_law_has_the_bits_of_the_gain_product() {
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let k = rng.matrix::<4, 12>() * 10.0;
            let e = rng.matrix::<12, 1>();
            let h = Wrench::new(
                9.81 + rng.signed(),
                rng.signed(),
                rng.signed(),
                rng.signed(),
            );
            assert_eq!(
                Vector4::from(hover_law(&h, &k, &e)),
                h.to_vector() - mat_vec(&k, &e)
            );
            let (k, e) = (k.cast::<f32>(), e.cast::<f32>());
            let h = Wrench::new(
                h.thrust as f32,
                h.torque.x as f32,
                h.torque.y as f32,
                h.torque.z as f32,
            );
            assert_eq!(
                Vector4::from(hover_law(&h, &k, &e)),
                h.to_vector() - mat_vec(&k, &e)
            );
        }
    }
}
