//! The stage-structured QP of one Gauss-Newton step and its solver: a
//! projected Newton method on the input box whose Newton steps are
//! Riccati recursions over the horizon.
//!
//! # The QP
//!
//! In the deviations `dx_k`, `du_k` from the linearization point:
//!
//! ```text
//! min  q(du) = sum_{k<N} [ du_k' R_k du_k + 2 r_k' du_k ]
//!            + sum_{i=1}^{N} [ dx_i' W_i dx_i + 2 w_i' dx_i ]
//! s.t. dx_{k+1} = A_k dx_k + B_k du_k + c_k,   dx_0 given,
//!      lo_k <= du_k <= hi_k
//! ```
//!
//! (`W_i`, `w_i` stored at index `i - 1`). For a fixed dx_0 the dynamics
//! eliminate the states, so `q` is a convex quadratic in `du` alone when
//! the `R_k` are positive definite and the `W_i` positive semidefinite.
//!
//! # Face solves by the Riccati recursion
//!
//! With a set `H` of inputs held at given values `delta` (zero for the
//! free ones), write `du = z + delta` with `z_H = 0`. The minimiser of `q`
//! over `z` follows from the cost-to-go `V_k(x) = x' P_k x + 2 p_k' x`
//! (Rao, Wright and Rawlings, "Application of interior-point methods to
//! model predictive control", J. Optim. Theory Appl. 99(3), 1998, sec. 3):
//!
//! ```text
//! P_N = W_N,  p_N = w_N
//! M_k = R_k + B_k' P_{k+1} B_k,   G_k = B_k' P_{k+1} A_k          (held rows/columns: unit, zero)
//! P_k = W_k + A_k' P_{k+1} A_k - G_k' M_k^-1 G_k
//! s_k = P_{k+1} (c_k + B_k delta_k) + p_{k+1}
//! e_k = r_k + R_k delta_k + B_k' s_k                               (held rows zero)
//! p_k = w_k + A_k' s_k - G_k' M_k^-1 e_k
//! forward: z_k = -M_k^-1 (G_k dx_k + e_k),  du_k = z_k + delta_k,
//!          dx_{k+1} = A_k dx_k + B_k du_k + c_k
//! ```
//!
//! The matrices (`factor`) depend on the held set only, the vectors
//! (`vectors`) on the held values and the QP's linear data, and only the
//! forward pass on `dx_0`: so the RTI solver factors and runs the vector
//! pass in its preparation phase and leaves the forward pass (and any
//! further projected Newton iteration) to the feedback phase.
//!
//! # Projected Newton iteration
//!
//! Bertsekas, "Projected Newton methods for optimization problems with
//! simple constraints", SIAM J. Control Optim. 20(2), 1982, specialised to
//! a quadratic: at the feasible iterate `du^j` with half-gradient `g`
//! (adjoint pass), hold `(k, i)` when it sits at a bound and `g` points
//! out of the box there; the face solve with the held inputs at their
//! values is the Newton step `d` on the free ones; accept the first `alpha`
//! of `1, 1/2, 1/4, ...` (at most `max_backtracks` halvings) for which the
//! projection `du(alpha) = P(du^j + alpha d)` satisfies the Armijo
//! condition `q(du(alpha)) <= q(du^j) + sigma 2 g'(du(alpha) - du^j)`.
//! The iteration stops, certified, when the held set is the one of the
//! previous iteration and that iteration took the full face step without
//! clipping: then `du` minimises `q` on the face (free half-gradient zero
//! to rounding) and every held input's multiplier has the right sign,
//! the KKT conditions of the QP. It identifies the active set in finitely
//! many iterations, so the exact QP solution is reached without a
//! tolerance; warm-started with the previous solution's held set it
//! usually certifies after one face solve.
//!
//! # Why not an interior point
//!
//! A primal-dual interior point (HPIPM: Frison and Diehl, "HPIPM: a
//! high-performance quadratic programming framework for model predictive
//! control", IFAC-PapersOnLine 53(2), 2020) needs a factorization per
//! iteration and 5 to 15 iterations from any start, and its iterates are
//! interior, never exactly optimal; its worst case is its typical case.
//! An active-set method's factorization depends on the active set only, so
//! a warm start that guesses it (the shifted previous solution's, as RTI
//! provides: Diehl, Bock and Schlöder, "A real-time iteration scheme for
//! nonlinear optimization in optimal feedback control", SIAM J. Control
//! Optim. 43(5), 2005) makes the typical update one factorization done
//! before the measurement, and the projected Newton variant changes many
//! bounds per iteration (a primal active-set method changes one). The cap
//! `max_iterations` bounds the worst case: at most that many factorizations
//! and `max_iterations * (max_backtracks + 3)` linear passes; a capped
//! solve returns the last iterate, which is feasible and no worse than the
//! warm start.

use super::super::sensitivity::{congruence, phi_tr_mul, M12x4, M12};
use super::QpError;
use nalgebra::{Matrix4, SMatrix, SVector, Vector4};
use quad_model::scalar::{c, Real};

type X<T> = SVector<T, 12>;
type M4x12<T> = SMatrix<T, 4, 12>;

/// The data of the QP.
#[derive(Clone, Copy, Debug)]
pub(crate) struct QpData<T, const N: usize> {
    pub a: [M12<T>; N],
    pub b: [M12x4<T>; N],
    pub c: [X<T>; N],
    /// `W_{k+1}` is `wq` (`wf` for `k = N - 1`) plus `hinge[k]` on roll
    /// and pitch; `wv[k]` is `w_{k+1}`.
    pub wq: M12<T>,
    pub wf: M12<T>,
    pub hinge: [[T; 2]; N],
    pub wv: [X<T>; N],
    pub r: [Matrix4<T>; N],
    pub rv: [Vector4<T>; N],
    pub lo: [Vector4<T>; N],
    pub hi: [Vector4<T>; N],
}

/// Data, factors and iterates of the QP, in fixed memory.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Qp<T, const N: usize> {
    pub data: QpData<T, N>,
    /// `P_{k+1}` of the last factorization.
    pn: [M12<T>; N],
    minv: [Matrix4<T>; N],
    gain: [M4x12<T>; N],
    e: [Vector4<T>; N],
    /// Held set of the factorization (`factored`) and of the iteration.
    factored: [[bool; 4]; N],
    pub held: [[bool; 4]; N],
    valid: bool,
    /// Iterate, face solution / trial, half-gradient, held values.
    pub du: [Vector4<T>; N],
    trial: [Vector4<T>; N],
    grad: [Vector4<T>; N],
    delta: [Vector4<T>; N],
    /// States of the iterate `du` (`dx[k]` is `dx_{k+1}`).
    pub dx: [X<T>; N],
    dx_trial: [X<T>; N],
}

/// What a QP solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpReport<T> {
    /// Projected Newton iterations (face solves).
    pub iterations: u32,
    /// Riccati factorizations (one per change of the held set).
    pub factorizations: u32,
    /// Whether the KKT conditions were certified (else the cap stopped it,
    /// or no step decreased `q` to working precision).
    pub converged: bool,
    /// Inputs held at a bound in the solution.
    pub held: u32,
    /// `q(du) - q(0)`: the predicted change of the cost (twice the QP's
    /// objective convention is the cost's own scale; this is in it).
    pub decrease: T,
}

impl<T: Real> Default for QpReport<T> {
    fn default() -> Self {
        Self {
            iterations: 0,
            factorizations: 0,
            converged: false,
            held: 0,
            decrease: T::zero(),
        }
    }
}

/// `[v; N]`, written straight into the caller's slot: not inlined, so
/// that a buffer of the QP is not built in a temporary and copied.
#[inline(never)]
fn filled<A: Copy, const N: usize>(v: A) -> [A; N] {
    [v; N]
}

/// Whether every entry is finite, without early exit (a branch-free fold
/// the compiler vectorizes: the check runs on every update).
fn fin<T: Real>(parts: &[&[T]]) -> bool {
    let mut ok = true;
    for part in parts {
        for v in part.iter() {
            ok &= v.is_finite();
        }
    }
    ok
}

impl<T: Real, const N: usize> QpData<T, N> {
    /// Zeroed data, built in the caller's return slot ([`Qp::zeroed`]).
    #[inline(never)]
    fn zeroed() -> Self {
        Self {
            a: filled(M12::zeros()),
            b: filled(M12x4::zeros()),
            c: filled(X::zeros()),
            wq: M12::zeros(),
            wf: M12::zeros(),
            hinge: filled([T::zero(); 2]),
            wv: filled(X::zeros()),
            r: filled(Matrix4::zeros()),
            rv: filled(Vector4::zeros()),
            lo: filled(Vector4::zeros()),
            hi: filled(Vector4::zeros()),
        }
    }

    /// `W_{k+1}`.
    #[inline]
    pub fn w_mat(&self, k: usize) -> M12<T> {
        let mut w = if k + 1 == N { self.wf } else { self.wq };
        w[(6, 6)] += self.hinge[k][0];
        w[(7, 7)] += self.hinge[k][1];
        w
    }

    /// `W_{k+1} x`.
    #[inline]
    pub fn w_mul(&self, k: usize, x: &X<T>) -> X<T> {
        let w = if k + 1 == N { &self.wf } else { &self.wq };
        let mut y = w * x;
        y[6] += self.hinge[k][0] * x[6];
        y[7] += self.hinge[k][1] * x[7];
        y
    }

    /// Checks that every datum is finite; the error names the first bad
    /// one and its stage.
    pub fn check(&self) -> Result<(), QpError> {
        for k in 0..N {
            let what = if !fin(&[self.a[k].as_slice(), self.b[k].as_slice()]) {
                Some("dynamics Jacobians")
            } else if !fin(&[self.c[k].as_slice()]) {
                Some("defect")
            } else if !fin(&[&self.hinge[k], self.wv[k].as_slice()]) {
                Some("state cost")
            } else if !fin(&[self.r[k].as_slice(), self.rv[k].as_slice()]) {
                Some("input cost")
            } else if !fin(&[self.lo[k].as_slice(), self.hi[k].as_slice()]) {
                Some("input box")
            } else {
                None
            };
            if let Some(what) = what {
                return Err(QpError::NonFinite { what, stage: k });
            }
        }
        Ok(())
    }

    /// `q` at `u`, its states into `xs`.
    pub fn objective(&self, dx0: &X<T>, u: &[Vector4<T>; N], xs: &mut [X<T>; N]) -> T {
        let two = c::<T>(2.0);
        let mut x = *dx0;
        let mut q = T::zero();
        for k in 0..N {
            let uk = &u[k];
            q += uk.dot(&(self.r[k] * uk + self.rv[k] * two));
            x = self.a[k] * x + self.b[k] * uk + self.c[k];
            q += x.dot(&(self.w_mul(k, &x) + self.wv[k] * two));
            xs[k] = x;
        }
        q
    }
}

impl<T: Real, const N: usize> Qp<T, N> {
    /// Zeroed buffers. Built in the caller's return slot: not inlined, and
    /// each array by [`filled`], so that no copy of the QP's 21 KB
    /// (f32, `N = 10`) is made on the way (the firmware's RTI NMPC builds
    /// in place on a 64 KiB part).
    #[inline(never)]
    pub fn zeroed() -> Self {
        Self {
            data: QpData::zeroed(),
            pn: filled(M12::zeros()),
            minv: filled(Matrix4::zeros()),
            gain: filled(M4x12::zeros()),
            e: filled(Vector4::zeros()),
            factored: filled([false; 4]),
            held: filled([false; 4]),
            valid: false,
            du: filled(Vector4::zeros()),
            trial: filled(Vector4::zeros()),
            grad: filled(Vector4::zeros()),
            delta: filled(Vector4::zeros()),
            dx: filled(X::zeros()),
            dx_trial: filled(X::zeros()),
        }
    }

    /// Marks the factorization stale (after new data).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Factors the face of `self.held` unless already factored. The
    /// recursion runs backwards and `P_k` depends on the held sets of the
    /// stages `k..N` only, so after a change of the held set it restarts at
    /// the last stage that changed, from the stored `P_{k+1}`: the active
    /// set of a step response changes early in the horizon, where a
    /// refactorization is then a few stages, not `N`.
    ///
    /// Errors: [`QpError::NotPositiveDefinite`] when a block `M_k` has no
    /// Cholesky factor, [`QpError::NonFinite`] when the recursion
    /// overflows.
    pub fn factor(&mut self, count: &mut u32) -> Result<(), QpError> {
        if self.valid && self.factored == self.held {
            return Ok(());
        }
        let top = if self.valid {
            (0..N)
                .rev()
                .find(|&k| self.factored[k] != self.held[k])
                .unwrap_or(N - 1)
        } else {
            N - 1
        };
        let mut p = if self.valid {
            self.pn[top]
        } else {
            self.data.w_mat(N - 1)
        };
        self.valid = false;
        *count += 1;
        for k in (0..=top).rev() {
            let (a, b) = (&self.data.a[k], &self.data.b[k]);
            let pb = p * b;
            let mut m = self.data.r[k] + b.tr_mul(&pb);
            // `B' P A = (A' P B)'`, by the pattern of `A`.
            let mut g = phi_tr_mul(a, &pb).transpose();
            for i in 0..4 {
                if self.held[k][i] {
                    for j in 0..4 {
                        m[(i, j)] = T::zero();
                        m[(j, i)] = T::zero();
                    }
                    m[(i, i)] = T::one();
                    g.row_mut(i).fill(T::zero());
                }
            }
            let Some(ch) = m.cholesky() else {
                return Err(QpError::NotPositiveDefinite { stage: k });
            };
            let minv = ch.inverse();
            self.pn[k] = p;
            self.minv[k] = minv;
            self.gain[k] = g;
            if k > 0 {
                let mg = minv * g;
                // `G' M^-1 G` is symmetric: its upper triangle, mirrored.
                let mut next = self.data.w_mat(k - 1) + congruence(&p, a);
                for j in 0..12 {
                    for i in 0..=j {
                        let v = g.column(i).dot(&mg.column(j));
                        next[(i, j)] -= v;
                        if i != j {
                            next[(j, i)] -= v;
                        }
                    }
                }
                p = (next + next.transpose()) * c::<T>(0.5);
                if !p.iter().all(|v| v.is_finite()) {
                    return Err(QpError::NonFinite {
                        what: "Riccati recursion",
                        stage: k,
                    });
                }
            }
        }
        self.factored = self.held;
        self.valid = true;
        Ok(())
    }

    /// The vector pass for held values `self.delta`.
    pub fn vectors(&mut self) {
        let mut p = self.data.wv[N - 1];
        for k in (0..N).rev() {
            let (a, b) = (&self.data.a[k], &self.data.b[k]);
            let d = self.delta[k];
            let s = self.pn[k] * (self.data.c[k] + b * d) + p;
            let mut e = self.data.rv[k] + self.data.r[k] * d + b.tr_mul(&s);
            for i in 0..4 {
                if self.factored[k][i] {
                    e[i] = T::zero();
                }
            }
            self.e[k] = e;
            if k > 0 {
                p = self.data.wv[k - 1] + a.tr_mul(&s) - self.gain[k].tr_mul(&(self.minv[k] * e));
            }
        }
    }

    /// The face solution from `dx0` into `trial` (states `dx_trial`).
    fn forward(&mut self, dx0: &X<T>) {
        let mut x = *dx0;
        for k in 0..N {
            let z = -(self.minv[k] * (self.gain[k] * x + self.e[k]));
            let mut u = z + self.delta[k];
            for i in 0..4 {
                if self.factored[k][i] {
                    u[i] = self.delta[k][i];
                }
            }
            self.trial[k] = u;
            x = self.data.a[k] * x + self.data.b[k] * u + self.data.c[k];
            self.dx_trial[k] = x;
        }
    }

    /// Half-gradient of `q` at `du` (states `dx`) into `grad`.
    fn gradient(&mut self) {
        let mut lam = self.data.w_mul(N - 1, &self.dx[N - 1]) + self.data.wv[N - 1];
        for k in (0..N).rev() {
            self.grad[k] =
                self.data.r[k] * self.du[k] + self.data.rv[k] + self.data.b[k].tr_mul(&lam);
            if k > 0 {
                lam = self.data.w_mul(k - 1, &self.dx[k - 1])
                    + self.data.wv[k - 1]
                    + self.data.a[k].tr_mul(&lam);
            }
        }
    }

    /// The held set at `du` for the gradient `grad`; whether it changed.
    fn update_held(&mut self) -> bool {
        let mut changed = false;
        for k in 0..N {
            for i in 0..4 {
                let (u, g) = (self.du[k][i], self.grad[k][i]);
                let h = (u <= self.data.lo[k][i] && g >= T::zero())
                    || (u >= self.data.hi[k][i] && g <= T::zero());
                changed |= h != self.held[k][i];
                self.held[k][i] = h;
            }
        }
        changed
    }

    /// Starts an iteration at `du = 0` with the held set `self.held`
    /// restricted to inputs at a bound: factors and runs the vector pass
    /// (everything that does not depend on `dx_0`).
    pub fn prepare(&mut self, rep: &mut QpReport<T>) -> Result<(), QpError> {
        for k in 0..N {
            for i in 0..4 {
                let at = self.data.lo[k][i] >= T::zero() || self.data.hi[k][i] <= T::zero();
                self.held[k][i] &= at;
            }
            self.du[k] = Vector4::zeros();
            self.delta[k] = Vector4::zeros();
        }
        self.factor(&mut rep.factorizations)?;
        self.vectors();
        Ok(())
    }

    /// The projected Newton iteration from `du = 0` after [`Self::prepare`],
    /// at most `max_iterations` face solves of at most `max_backtracks`
    /// halvings each. The solution is in `du`, its states in `dx`.
    ///
    /// Errors: as [`Self::factor`], and [`QpError::NonFinite`] for a
    /// non-finite `dx0` or a solution that overflows.
    pub fn solve(
        &mut self,
        dx0: &X<T>,
        max_iterations: u32,
        max_backtracks: u32,
        armijo: T,
        rep: &mut QpReport<T>,
    ) -> Result<(), QpError> {
        if !dx0.iter().all(|v| v.is_finite()) {
            return Err(QpError::NonFinite {
                what: "initial state deviation",
                stage: 0,
            });
        }
        let two = c::<T>(2.0);
        let q0 = self.data.objective(dx0, &self.du, &mut self.dx);
        let mut q = q0;
        // Whether `grad` belongs to the current `du` (not needed by the
        // first face step when it lands inside the box).
        let mut have_grad = false;
        let mut clean = false;
        for it in 0..max_iterations {
            if it > 0 {
                // Held set and certification at the new iterate.
                if !have_grad {
                    self.gradient();
                }
                let changed = self.update_held();
                if !changed && clean {
                    rep.converged = true;
                    break;
                }
                self.factor(&mut rep.factorizations)?;
                for k in 0..N {
                    for i in 0..4 {
                        self.delta[k][i] = if self.held[k][i] {
                            self.du[k][i]
                        } else {
                            T::zero()
                        };
                    }
                }
                self.vectors();
                have_grad = true;
            }
            rep.iterations += 1;
            self.forward(dx0);
            let inside = (0..N).all(|k| {
                (0..4).all(|i| {
                    let v = self.trial[k][i];
                    self.data.lo[k][i] <= v && v <= self.data.hi[k][i]
                })
            });
            if inside {
                // The exact minimiser on a face containing `du`: no
                // search needed.
                let qt = self.data.objective(dx0, &self.trial, &mut self.dx_trial);
                if qt.is_finite() {
                    self.du = self.trial;
                    self.dx = self.dx_trial;
                    q = qt;
                    clean = true;
                    have_grad = false;
                    continue;
                }
            }
            clean = false;
            if !have_grad {
                self.gradient();
            }
            let face = self.trial;
            let mut alpha = T::one();
            let mut accepted = false;
            for _ in 0..=max_backtracks {
                let mut slope = T::zero();
                for k in 0..N {
                    let step = self.du[k] + (face[k] - self.du[k]) * alpha;
                    let p = step
                        .zip_zip_map(&self.data.lo[k], &self.data.hi[k], |v, l, h| v.clamp(l, h));
                    slope += self.grad[k].dot(&(p - self.du[k]));
                    self.trial[k] = p;
                }
                let qt = self.data.objective(dx0, &self.trial, &mut self.dx_trial);
                if qt.is_finite() && qt <= q + armijo * two * slope && slope < T::zero() {
                    self.du = self.trial;
                    self.dx = self.dx_trial;
                    q = qt;
                    accepted = true;
                    break;
                }
                alpha *= c::<T>(0.5);
            }
            if !accepted {
                // Stationary to working precision on this held set.
                self.gradient();
                self.update_held();
                rep.converged = false;
                break;
            }
            have_grad = false;
        }
        if !rep.converged && clean && rep.iterations >= max_iterations {
            // The cap fell right after a clean face step: certify it
            // without another face solve.
            self.gradient();
            rep.converged = !self.update_held();
        }
        rep.held = self.held.iter().flatten().filter(|&&h| h).count() as u32;
        rep.decrease = q - q0;
        let ok = self.du.iter().all(|u| u.iter().all(|v| v.is_finite()))
            && self.dx.iter().all(|x| x.iter().all(|v| v.is_finite()));
        if ok {
            Ok(())
        } else {
            Err(QpError::NonFinite {
                what: "QP solution",
                stage: 0,
            })
        }
    }
}
