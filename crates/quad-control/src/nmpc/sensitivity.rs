//! Forward sensitivities of one RK4 step: the state and input Jacobians
//! `Phi_x`, `Phi_u` of `x+ = Phi(x, u)` formed explicitly (the adjoint of
//! [`super::problem`] only needs their products with a vector; the
//! Gauss-Newton SQP of [`super::rti`] needs the matrices).
//!
//! With the stage points `s_1 = x`, `s_2 = x + h/2 k_1`, `s_3 = x + h/2 k_2`,
//! `s_4 = x + h k_3`, `k_j = f(s_j, u)` and the model's analytic Jacobians
//! `A_j = f_x(s_j, u)`, `B_j = f_u(s_j, u)` ([`quad_model::linearize`]), the
//! chain rule through the stage points gives exactly (no truncation beyond
//! the rounding of the products)
//!
//! ```text
//! K_1x = A_1,                    K_1u = B_1
//! K_jx = A_j (I + c_j K_(j-1)x), K_ju = B_j + c_j A_j K_(j-1)u   (c_2 = c_3 = h/2, c_4 = h)
//! Phi_x = I + h/6 (K_1x + 2 K_2x + 2 K_3x + K_4x)
//! Phi_u =     h/6 (K_1u + 2 K_2u + 2 K_3u + K_4u)
//! ```
//!
//! (the forward-mode counterpart of the reverse sweep in the module
//! documentation of [`super`]; e.g. Quirynen, Vukov, Zanon, Diehl,
//! "Autogenerating microsecond solvers for nonlinear MPC: a tutorial using
//! ACADO integrators", Optim. Control Appl. Methods 36(5), 2015, sec. 3).
//!
//! The products `A_j X` use the block pattern of the model's `A`: with the
//! state in blocks `[p, v, eta, omega]`, `p' = v`, `v'` depends on `v` and
//! `eta`, `eta'` on `eta` and `omega`, `omega'` on `omega` only (drag,
//! wind and the gyroscopic term included; see [`quad_model::linearize`]),
//! so a product costs 45 % of the dense one. The step's `Phi_x` inherits
//! the pattern as a block upper triangle with an identity first block,
//! which the Riccati recursion of [`super::rti`] exploits
//! ([`congruence`], [`phi_tr_mul`]). The test
//! `model_jacobian_has_the_block_pattern` holds the model to that pattern
//! at random points, so a model term outside it fails a test instead of
//! being dropped here.

use super::problem::{Problem, X};
use nalgebra::{SMatrix, Vector4};
use quad_model::scalar::{c, Real};
use quad_model::{dynamics_wrench, linearize, Linearization, ModelError, State};

pub(crate) type M12<T> = SMatrix<T, 12, 12>;
pub(crate) type M12x4<T> = SMatrix<T, 12, 4>;

/// One RK4 step and its Jacobians.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepJacobians<T> {
    /// `Phi(x, u)`.
    pub next: X<T>,
    /// `d Phi / d x`.
    pub phi_x: M12<T>,
    /// `d Phi / d u`.
    pub phi_u: M12x4<T>,
}

/// `A X` for a model Jacobian `A` with the block pattern of the module
/// documentation.
#[inline]
pub(crate) fn model_mul<T: Real, const C: usize>(
    a: &M12<T>,
    x: &SMatrix<T, 12, C>,
) -> SMatrix<T, 12, C> {
    let mut out = SMatrix::<T, 12, C>::zeros();
    out.fixed_rows_mut::<3>(0).copy_from(&x.fixed_rows::<3>(3));
    out.fixed_rows_mut::<3>(3)
        .copy_from(&(a.fixed_view::<3, 6>(3, 3) * x.fixed_rows::<6>(3)));
    out.fixed_rows_mut::<3>(6)
        .copy_from(&(a.fixed_view::<3, 6>(6, 6) * x.fixed_rows::<6>(6)));
    out.fixed_rows_mut::<3>(9)
        .copy_from(&(a.fixed_view::<3, 3>(9, 9) * x.fixed_rows::<3>(9)));
    out
}

/// `Phi' P Phi` for a symmetric `P` and a step Jacobian `Phi_x` with the
/// model's pattern: block upper triangular in `[p, v, eta, omega]` with an
/// identity first block (nothing depends on the position), as the
/// products of [`model_mul`] leave it. Only the upper block triangle is
/// formed, from the rows of `P Phi` it reads (block column `j` of `P Phi`
/// down to block row `j`), and mirrored: 40 % of the dense product's work.
/// The diagonal blocks are symmetric only to rounding.
#[inline]
pub(crate) fn congruence<T: Real>(p: &M12<T>, a: &M12<T>) -> M12<T> {
    let (a1, a2, a3) = (
        a.fixed_view::<6, 3>(0, 3),
        a.fixed_view::<9, 3>(0, 6),
        a.fixed_columns::<3>(9),
    );
    let pa1 = p.fixed_view::<6, 6>(0, 0) * a1;
    let pa2 = p.fixed_view::<9, 9>(0, 0) * a2;
    let pa3 = p * a3;
    let mut out = M12::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&p.fixed_view::<3, 3>(0, 0));
    out.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&pa1.fixed_rows::<3>(0));
    out.fixed_view_mut::<3, 3>(0, 6)
        .copy_from(&pa2.fixed_rows::<3>(0));
    out.fixed_view_mut::<3, 3>(0, 9)
        .copy_from(&pa3.fixed_rows::<3>(0));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&a1.tr_mul(&pa1));
    out.fixed_view_mut::<3, 3>(3, 6)
        .copy_from(&a1.tr_mul(&pa2.fixed_rows::<6>(0)));
    out.fixed_view_mut::<3, 3>(3, 9)
        .copy_from(&a1.tr_mul(&pa3.fixed_rows::<6>(0)));
    out.fixed_view_mut::<3, 3>(6, 6).copy_from(&a2.tr_mul(&pa2));
    out.fixed_view_mut::<3, 3>(6, 9)
        .copy_from(&a2.tr_mul(&pa3.fixed_rows::<9>(0)));
    out.fixed_view_mut::<3, 3>(9, 9).copy_from(&a3.tr_mul(&pa3));
    for i in 3..12 {
        for j in 0..(i / 3) * 3 {
            out[(i, j)] = out[(j, i)];
        }
    }
    out
}

/// `Phi' X` for a step Jacobian with the pattern of [`congruence`].
#[inline]
pub(crate) fn phi_tr_mul<T: Real, const C: usize>(
    a: &M12<T>,
    x: &SMatrix<T, 12, C>,
) -> SMatrix<T, 12, C> {
    let mut out = SMatrix::<T, 12, C>::zeros();
    out.fixed_rows_mut::<3>(0).copy_from(&x.fixed_rows::<3>(0));
    out.fixed_rows_mut::<3>(3)
        .copy_from(&a.fixed_view::<6, 3>(0, 3).tr_mul(&x.fixed_rows::<6>(0)));
    out.fixed_rows_mut::<3>(6)
        .copy_from(&a.fixed_view::<9, 3>(0, 6).tr_mul(&x.fixed_rows::<9>(0)));
    out.fixed_rows_mut::<3>(9)
        .copy_from(&a.fixed_columns::<3>(9).tr_mul(x));
    out
}

impl<T: Real, const N: usize> Problem<T, N> {
    /// The RK4 step of the prediction model from `x` under decision `u`
    /// (the same step as [`Problem::rollout`]) and its exact Jacobians.
    ///
    /// Errors: the model's (Euler singularity, non-finite numbers).
    pub fn step_jacobians(&self, x: &X<T>, u: &Vector4<T>) -> Result<StepJacobians<T>, ModelError> {
        let (wrench, momentum, input) = self.input(u);
        let stage = |s: &X<T>| -> Result<(X<T>, Linearization<T>), ModelError> {
            let st = State::from_vector(s);
            let k = dynamics_wrench(&self.params, &st, &wrench, momentum, &self.dist)?;
            let lin = linearize(&self.params, &st, &input, &self.dist)?;
            Ok((k, lin))
        };
        let h = self.dt;
        let half = h * c::<T>(0.5);
        let two = c::<T>(2.0);
        let (k1, l1) = stage(x)?;
        let (k2, l2) = stage(&(x + k1 * half))?;
        let k2x = l2.a + model_mul(&l2.a, &l1.a) * half;
        let k2u = l2.b + model_mul(&l2.a, &l1.b) * half;
        let (k3, l3) = stage(&(x + k2 * half))?;
        let k3x = l3.a + model_mul(&l3.a, &k2x) * half;
        let k3u = l3.b + model_mul(&l3.a, &k2u) * half;
        let (k4, l4) = stage(&(x + k3 * h))?;
        let k4x = l4.a + model_mul(&l4.a, &k3x) * h;
        let k4u = l4.b + model_mul(&l4.a, &k3u) * h;
        let sixth = h / c::<T>(6.0);
        let next = x + (k1 + (k2 + k3) * two + k4) * sixth;
        let phi_x = M12::identity() + (l1.a + (k2x + k3x) * two + k4x) * sixth;
        let phi_u = (l1.b + (k2u + k3u) * two + k4u) * sixth;
        let ok = next
            .iter()
            .chain(phi_x.iter())
            .chain(phi_u.iter())
            .all(|v| v.is_finite());
        if ok {
            Ok(StepJacobians { next, phi_x, phi_u })
        } else {
            Err(ModelError::NonFiniteInput {
                what: "Jacobian (inputs too large)",
            })
        }
    }
}
