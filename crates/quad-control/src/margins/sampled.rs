//! The sampled loop: plant and motor lag discretized with a zero-order
//! hold at the controller period, the closed loop's spectral radius, and
//! the loop-at-a-time return ratio of one input channel on the unit circle.

use super::expm::expm;
use super::{LoopModel, MarginError, W};
use nalgebra::{Complex, SMatrix, Schur};
use quad_model::scalar::{sin_cos, Real};

/// Iteration cap of nalgebra's Schur (QR) iteration for the spectral radius.
const SCHUR_ITERATIONS: usize = 100 * W;

/// `x[k+1] = Phi x[k] + Gamma u[k]`, `u[k] = -Kc x[k]`: the plant with its
/// motor-lag states (the first `nx` of the `W`-sized arrays; the rest is
/// zero padding, which adds only decoupled poles at `z = 0`).
pub(super) struct Sampled<T, const M: usize> {
    phi: SMatrix<T, W, W>,
    gamma: SMatrix<T, W, M>,
    kc: SMatrix<T, M, W>,
}

impl<T: Real, const M: usize> Sampled<T, M> {
    /// Discretizes `model` with gain `k` at period `period` by Van Loan's
    /// block exponential (Van Loan 1978; Franklin, Powell & Workman,
    /// "Digital Control of Dynamic Systems", 3rd ed., 1998, section 4.3.3):
    ///
    /// ```text
    /// exp([Ac Bc; 0 0] T) = [Phi Gamma; 0 I],
    /// Ac = [A B; 0 -Lambda],  Bc = [0; Lambda]      (with motor lag)
    /// Ac = A,                 Bc = B                (without)
    /// ```
    ///
    /// where `Lambda` is the lag's rate matrix, `u_a' = Lambda (u_c - u_a)`.
    pub(super) fn new<const N: usize>(
        model: &LoopModel<T, N, M>,
        k: &SMatrix<T, M, N>,
        period: T,
    ) -> Result<Self, MarginError> {
        let nx = model.order();
        let mut e = SMatrix::<T, W, W>::zeros();
        e.fixed_view_mut::<N, N>(0, 0).copy_from(&model.a);
        match &model.lag {
            Some(lambda) => {
                e.fixed_view_mut::<N, M>(0, N).copy_from(&model.b);
                e.fixed_view_mut::<M, M>(N, N).copy_from(&(-lambda));
                e.fixed_view_mut::<M, M>(N, nx).copy_from(lambda);
            }
            None => e.fixed_view_mut::<N, M>(0, nx).copy_from(&model.b),
        }
        let x = expm(&(e * period))?;
        let mut phi = SMatrix::<T, W, W>::zeros();
        let mut gamma = SMatrix::<T, W, M>::zeros();
        for i in 0..nx {
            for j in 0..nx {
                phi[(i, j)] = x[(i, j)];
            }
            for j in 0..M {
                gamma[(i, j)] = x[(i, nx + j)];
            }
        }
        let mut kc = SMatrix::<T, M, W>::zeros();
        kc.fixed_view_mut::<M, N>(0, 0).copy_from(k);
        Ok(Self { phi, gamma, kc })
    }

    /// The spectral radius of the closed loop `Phi - Gamma Kc`: below one
    /// iff the sampled loop is stable.
    pub(super) fn spectral_radius(&self) -> Result<T, MarginError> {
        let cl = self.phi - self.gamma * self.kc;
        let schur = Schur::try_new(cl, T::default_epsilon(), SCHUR_ITERATIONS).ok_or(
            MarginError::Numerical {
                what: "no convergence of the closed loop's eigenvalues",
            },
        )?;
        let rho = schur
            .complex_eigenvalues()
            .iter()
            .fold(T::zero(), |m, z| m.max((z.re * z.re + z.im * z.im).sqrt()));
        if !rho.is_finite() {
            return Err(MarginError::NonFinite {
                what: "closed-loop eigenvalues",
            });
        }
        Ok(rho)
    }

    /// The loop-at-a-time return ratio of input `i` at `z = exp(j theta)`:
    /// with every other input closed, `L_i(z) = Kc_i (zI - Phi_i)^-1 Gamma_i`,
    /// `Phi_i = Phi - sum_{j != i} Gamma_j Kc_j` (the closed loop is
    /// `1 + L_i = 0`; Skogestad & Postlethwaite 2005, section 9.1).
    pub(super) fn channel(&self, i: usize) -> Channel<T> {
        let gi = self.gamma.column(i).into_owned();
        let ki = self.kc.row(i).into_owned();
        let phi_i = self.phi - self.gamma * self.kc + gi * ki;
        Channel { phi_i, gi, ki }
    }
}

/// One input channel's loop, broken at the plant input.
pub(super) struct Channel<T> {
    phi_i: SMatrix<T, W, W>,
    gi: SMatrix<T, W, 1>,
    ki: SMatrix<T, 1, W>,
}

impl<T: Real> Channel<T> {
    /// `L_i(exp(j theta))`, `theta = omega T` in `[0, pi]`.
    pub(super) fn at(&self, theta: T) -> Result<Complex<T>, MarginError> {
        let (s, co) = sin_cos(theta);
        let z = Complex::new(co, s);
        let m = SMatrix::<Complex<T>, W, W>::from_fn(|r, col| {
            let d = if r == col {
                z
            } else {
                Complex::new(T::zero(), T::zero())
            };
            d - Complex::new(self.phi_i[(r, col)], T::zero())
        });
        let rhs = SMatrix::<Complex<T>, W, 1>::from_fn(|r, _| Complex::new(self.gi[r], T::zero()));
        let v = m.lu().solve(&rhs).ok_or(MarginError::Numerical {
            what: "a pole of the loop on the unit circle",
        })?;
        let mut l = Complex::new(T::zero(), T::zero());
        for r in 0..W {
            l += v[r] * self.ki[r];
        }
        if !(l.re.is_finite() && l.im.is_finite()) {
            return Err(MarginError::Numerical {
                what: "a pole of the loop on the unit circle",
            });
        }
        Ok(l)
    }
}
