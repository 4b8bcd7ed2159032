//! The hover metric: the Hessian of the cost for the RK4-discretized hover
//! linearization, restricted to the free inputs, applied through a Riccati
//! recursion (never formed: it is `4N x 4N`).
//!
//! For a gradient `g` and a set of inputs held at their bounds, the
//! direction `d = -H_FF^-1 g_F` (zero on the held inputs) is the minimiser of
//! the linear-quadratic problem
//!
//! ```text
//! min  sum_{k<N} (dx_{k+1}' W_{k+1} dx_{k+1} + d_k' R_e d_k) + g' d,
//!      dx_{k+1} = Phi_x dx_k + Phi_u d_k,  dx_0 = 0,   d_k,i = 0 if held,
//! ```
//!
//! (`W = Q`, `P_f` at `N`; `R_e` is `R` plus the diagonal part of the rate
//! penalty, an approximation that keeps the recursion on 12 states). With
//! `V_k(x) = x' P_k x + 2 p_k' x`: `M_k = R_e + Phi_u' P_{k+1} Phi_u`,
//! `K_k = Phi_u' P_{k+1} Phi_x`, `P_k = W_k + Phi_x' P_{k+1} Phi_x - K_k' M_k^-1 K_k`,
//! `p_k = Phi_x' p_{k+1} - K_k' M_k^-1 e_k`, `e_k = Phi_u' p_{k+1} + g_k / 2`,
//! and forward `d_k = -M_k^-1 (K_k dx_k + e_k)`. Held inputs get a unit row
//! and column in `M_k` and zero rows in `K_k`, `e_k`. The matrices depend on
//! the held set only, so they are refactored only when it changes.

use super::problem::Problem;
use nalgebra::{Matrix4, SMatrix, SVector, Vector4};
use quad_model::scalar::{c, Real};

type M12<T> = SMatrix<T, 12, 12>;
type M4x12<T> = SMatrix<T, 4, 12>;

/// The nonzeros of a 12 x 12 matrix (the hover `Phi_x` has about a third
/// of its entries nonzero: kinematic chains and the gravity coupling).
#[derive(Clone, Copy, Debug)]
struct Sparse12<T> {
    idx: [(u8, u8); 144],
    val: [T; 144],
    nnz: usize,
}

impl<T: Real> Sparse12<T> {
    fn new(m: &M12<T>) -> Self {
        let mut s = Self {
            idx: [(0, 0); 144],
            val: [T::zero(); 144],
            nnz: 0,
        };
        for j in 0..12 {
            for i in 0..12 {
                if m[(i, j)] != T::zero() {
                    s.idx[s.nnz] = (i as u8, j as u8);
                    s.val[s.nnz] = m[(i, j)];
                    s.nnz += 1;
                }
            }
        }
        s
    }

    /// `P A` for a dense `P`.
    fn right_mul(&self, p: &M12<T>) -> M12<T> {
        let mut out = M12::zeros();
        for n in 0..self.nnz {
            let (i, j) = (self.idx[n].0 as usize, self.idx[n].1 as usize);
            let a = self.val[n];
            for r in 0..12 {
                out[(r, j)] += p[(r, i)] * a;
            }
        }
        out
    }

    /// `A' X` for a dense `X`.
    fn tr_left_mul(&self, x: &M12<T>) -> M12<T> {
        let mut out = M12::zeros();
        for n in 0..self.nnz {
            let (i, j) = (self.idx[n].0 as usize, self.idx[n].1 as usize);
            let a = self.val[n];
            for col in 0..12 {
                out[(j, col)] += a * x[(i, col)];
            }
        }
        out
    }

    /// `A x`.
    fn mul_vec(&self, x: &SVector<T, 12>) -> SVector<T, 12> {
        let mut out = SVector::zeros();
        for n in 0..self.nnz {
            let (i, j) = (self.idx[n].0 as usize, self.idx[n].1 as usize);
            out[i] += self.val[n] * x[j];
        }
        out
    }

    /// `A' x`.
    fn tr_mul_vec(&self, x: &SVector<T, 12>) -> SVector<T, 12> {
        let mut out = SVector::zeros();
        for n in 0..self.nnz {
            let (i, j) = (self.idx[n].0 as usize, self.idx[n].1 as usize);
            out[j] += self.val[n] * x[i];
        }
        out
    }
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct HoverMetric<T, const N: usize> {
    ad: Sparse12<T>,
    bd: SMatrix<T, 12, 4>,
    q: M12<T>,
    pf: M12<T>,
    re: Matrix4<T>,
    minv: [Matrix4<T>; N],
    k: [M4x12<T>; N],
    held: [[bool; 4]; N],
    valid: bool,
}

impl<T: Real, const N: usize> HoverMetric<T, N> {
    pub fn new(prob: &Problem<T, N>, a: &M12<T>, b: &SMatrix<T, 12, 4>) -> Self {
        let (ad, bd) = Problem::<T, N>::equilibrium_step_jacobians(a, b, prob.dt);
        let mut re = prob.r;
        for i in 0..4 {
            re[(i, i)] += prob.s[(i, i)] * c::<T>(2.0);
        }
        Self {
            ad: Sparse12::new(&ad),
            bd,
            q: prob.q,
            pf: prob.pf,
            re,
            minv: [Matrix4::zeros(); N],
            k: [M4x12::zeros(); N],
            held: [[false; 4]; N],
            valid: false,
        }
    }

    /// Replaces the model by the RK4 step Jacobians of `(a, b)` (a
    /// linearization somewhere else than hover); the factors are redone at
    /// the next direction.
    pub fn relinearize(&mut self, a: &M12<T>, b: &SMatrix<T, 12, 4>, dt: T) {
        let (ad, bd) = Problem::<T, N>::equilibrium_step_jacobians(a, b, dt);
        self.ad = Sparse12::new(&ad);
        self.bd = bd;
        self.valid = false;
    }

    /// Refactors for the held set if it changed. Returns `false` when a
    /// block `M_k` is not positive definite (then the caller falls back to
    /// the diagonal metric).
    fn factor(&mut self, held: &[[bool; 4]; N]) -> bool {
        if self.valid && self.held == *held {
            return true;
        }
        self.valid = false;
        let mut p = self.pf;
        for k in (0..N).rev() {
            let pb = p * self.bd;
            let pa = self.ad.right_mul(&p);
            let mut m = self.re + self.bd.transpose() * pb;
            let mut kk = self.bd.transpose() * pa;
            for i in 0..4 {
                if held[k][i] {
                    for j in 0..4 {
                        m[(i, j)] = T::zero();
                        m[(j, i)] = T::zero();
                    }
                    m[(i, i)] = T::one();
                    for j in 0..12 {
                        kk[(i, j)] = T::zero();
                    }
                }
            }
            let Some(ch) = m.cholesky() else {
                return false;
            };
            let minv = ch.inverse();
            if k > 0 {
                let next = self.q + self.ad.tr_left_mul(&pa) - kk.transpose() * (minv * kk);
                p = (next + next.transpose()) * c::<T>(0.5);
            }
            self.minv[k] = minv;
            self.k[k] = kk;
        }
        self.held = *held;
        self.valid = p.iter().all(|v| v.is_finite());
        self.valid
    }

    /// `out = -H_FF^-1 g` on the free inputs, zero on the held ones.
    /// Returns `false` (and leaves `out` unspecified) if the metric cannot
    /// be factored.
    pub fn direction(
        &mut self,
        g: &[Vector4<T>; N],
        held: &[[bool; 4]; N],
        e: &mut [Vector4<T>; N],
        out: &mut [Vector4<T>; N],
    ) -> bool {
        if !self.factor(held) {
            return false;
        }
        let half = c::<T>(0.5);
        let mut p = SVector::<T, 12>::zeros();
        for k in (0..N).rev() {
            let mut ek = self.bd.tr_mul(&p) + g[k] * half;
            for i in 0..4 {
                if held[k][i] {
                    ek[i] = T::zero();
                }
            }
            e[k] = ek;
            if k > 0 {
                p = self.ad.tr_mul_vec(&p) - self.k[k].tr_mul(&(self.minv[k] * ek));
            }
        }
        let mut x = SVector::<T, 12>::zeros();
        for k in 0..N {
            let d = -(self.minv[k] * (self.k[k] * x + e[k]));
            out[k] = d;
            x = self.ad.mul_vec(&x) + self.bd * d;
        }
        out.iter().all(|d| d.iter().all(|v| v.is_finite()))
    }
}
