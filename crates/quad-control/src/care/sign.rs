//! Scaled Newton iterations for the matrix sign function.
//!
//! `X_{k+1} = (X_k / c_k + c_k X_k^-1) / 2` converges quadratically to
//! `sign(X_0)` when `X_0` has no eigenvalue on the imaginary axis (Roberts
//! 1980). The scale `c_k` is Byers' determinantal one,
//! `c_k = |det X_k|^(1/d)` (Byers 1987, sec. 3), read off the pivots of the
//! same elimination that forms `X_k^-1`, or the Frobenius-norm scale
//! `c_k = (||X_k||_F / ||X_k^-1||_F)^(1/2)` (Kenney & Laub 1992, "On scaling
//! Newton's method for polar decomposition and the matrix sign function").
//! Scaling is switched off once the iteration is in its quadratic phase,
//! where it can only slow the last steps down (Kenney & Laub 1991).

use super::dense::{c, invert, matmul, norm2, sqrt, sweep_inverse, AbsDet};
use super::SignScaling;
use nalgebra::RealField;

/// Why a sign iteration stopped without a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SignFail {
    /// An iterate was numerically singular: an eigenvalue is (numerically)
    /// on the imaginary axis.
    Singular,
    /// The stopping test did not fire within the cap.
    NoConvergence,
    /// An iterate overflowed.
    NonFinite,
}

/// Parameters of one sign iteration.
#[derive(Clone, Copy)]
pub(super) struct SignCfg<T> {
    pub max_iter: u32,
    pub tol: T,
    pub scaling: SignScaling,
}

/// Relative change below which scaling is switched off.
const SCALING_OFF: f64 = 1e-2;
/// Relative change below which a non-decreasing change is read as
/// stagnation at rounding level rather than slow progress.
const STAGNATION: f64 = 1e-3;

/// Decides after each step whether the iteration has finished.
///
/// Two tests (Higham, "Functions of Matrices", 2008, sec. 5.8): the relative
/// change `delta_k = ||X_{k+1} - X_k||_F / ||X_{k+1}||_F` falls below
/// `tol`, or it is already small and stopped decreasing. The second test
/// catches stagnation: when an eigenvalue is close to the imaginary axis the
/// sign function is ill-conditioned and rounding errors keep `delta_k` at a
/// level above any fixed tolerance, so a pure relative-change test would
/// never fire although the iterate is as good as it gets. In the linear
/// phase (an eigenvalue far from `+-1` being halved) `delta_k` still
/// decreases, so the second test does not fire there.
struct Stop<T> {
    prev: T,
    tol: T,
    scaling_on: bool,
}

impl<T: RealField + Copy> Stop<T> {
    fn new(cfg: &SignCfg<T>) -> Self {
        Stop {
            prev: c(f64::INFINITY),
            tol: cfg.tol,
            scaling_on: cfg.scaling != SignScaling::None,
        }
    }

    /// `Ok(true)` when converged, `Ok(false)` to go on.
    fn done(&mut self, delta: T) -> Result<bool, SignFail> {
        if !delta.is_finite() {
            return Err(SignFail::NonFinite);
        }
        if delta < c(SCALING_OFF) {
            self.scaling_on = false;
        }
        let stagnated = delta < c(STAGNATION) && delta >= self.prev;
        self.prev = delta;
        Ok(delta <= self.tol || stagnated)
    }

    /// The scale `c_k`; `nx2`, `ny2` are the squared Frobenius norms of the
    /// iterate and its inverse.
    fn scale(&self, how: SignScaling, det: AbsDet<T>, nx2: T, ny2: T, d: usize) -> T {
        if !self.scaling_on {
            return T::one();
        }
        let s = match how {
            SignScaling::None => None,
            SignScaling::Determinant => det.root(d),
            SignScaling::Frobenius => {
                let r = sqrt(sqrt(nx2 / ny2));
                (r.is_finite() && r > T::zero()).then_some(r)
            }
        };
        // A failed scale only costs speed, never correctness.
        s.unwrap_or(T::one())
    }
}

/// Pivot threshold for a matrix of squared Frobenius norm `nx2`.
fn piv_tol<T: RealField + Copy>(nx2: T, d: usize) -> T {
    sqrt(nx2) * T::default_epsilon() * c(d as f64)
}

/// Squared Frobenius norm of a symmetric matrix stored as its upper
/// triangle.
fn sym_norm2<T: RealField + Copy, const D: usize>(a: &[[T; D]; D]) -> T {
    let mut s = T::zero();
    for (i, row) in a.iter().enumerate() {
        s += row[i] * row[i];
        let off = row[i + 1..].iter().fold(T::zero(), |s, &v| s + v * v);
        s += off + off;
    }
    s
}

/// Sign of a Hamiltonian `H` (order `D = 2 N`), iterated in Byers'
/// symmetric form.
///
/// For `J = [0, I; -I, 0]`, `Z = J H` is symmetric exactly when `H` is
/// Hamiltonian, and the Newton step becomes
/// `Z_{k+1} = (Z_k / c_k + c_k J Z_k^-1 J) / 2` (Byers 1987, sec. 3), which
/// stays symmetric: only the upper triangle is carried, and `Z_k^-1` comes
/// from the symmetric sweep at half the cost of a general inverse. `J Y J`
/// only permutes blocks: with `Y = Z^-1`,
/// `J Y J = [-Y22, Y21; Y12, -Y11]`.
///
/// On entry `z` holds `J H` (upper triangle read); on success it holds
/// `J sign(H)` in full and the result is the number of Newton steps.
pub(super) fn hamiltonian_sign<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Result<u32, SignFail> {
    const { assert!(D == 2 * N) };
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nz2 = sym_norm2(z);
    for k in 0..cfg.max_iter {
        // w = -Z^-1 (upper triangle).
        let mut w = *z;
        let det = sweep_inverse(&mut w, piv_tol(nz2, D)).map_err(|()| SignFail::Singular)?;
        let nw2 = if stop.scaling_on && cfg.scaling == SignScaling::Frobenius {
            sym_norm2(&w)
        } else {
            T::one()
        };
        let ck = stop.scale(cfg.scaling, det, nz2, nw2, D);
        let (fz, fw) = (half / ck, half * ck);
        // J Y J with Y = -W is [W22, -W21; -W12, W11]; in the upper
        // triangle of W, W21[i][j] = W[N + i][j] = W[j][N + i].
        let (mut dd, mut dn, mut od, mut on) = (T::zero(), T::zero(), T::zero(), T::zero());
        let mut upd = |x: &mut T, t: T, diag: bool| {
            let new = fz * *x + fw * t;
            let dv = new - *x;
            if diag {
                dd += dv * dv;
                dn += new * new;
            } else {
                od += dv * dv;
                on += new * new;
            }
            *x = new;
        };
        for i in 0..N {
            let (zi, wi) = (&mut z[i], &w[N + i]);
            for j in i..N {
                upd(&mut zi[j], wi[N + j], i == j);
            }
            for (j, wrow) in w[..N].iter().enumerate() {
                upd(&mut zi[N + j], -wrow[N + i], false);
            }
        }
        for i in N..D {
            let (zi, wi) = (&mut z[i], &w[i - N]);
            for j in i..D {
                upd(&mut zi[j], wi[j - N], i == j);
            }
        }
        let diff2 = dd + od + od;
        nz2 = dn + on + on;
        if stop.done(sqrt(diff2 / nz2))? {
            super::dense::mirror_upper(z);
            return Ok(k + 1);
        }
    }
    Err(SignFail::NoConvergence)
}

/// Solves `F' X + X F + C = 0` for a Hurwitz `F` by the sign iteration of
/// Roberts (1980): with `E_k = F_k^-1`,
/// `F_{k+1} = (F_k / c_k + c_k E_k) / 2`,
/// `C_{k+1} = (C_k / c_k + c_k E_k' C_k E_k) / 2`;
/// `F_k -> sign(F)` and `C_k -> 2 X`.
///
/// Every iterate satisfies `F_k' X + X F_k + C_k = 0`, so once
/// `F_k = -I + E` the estimate `C_k / 2` is off by `O(||E||) ||X||`: a loose
/// `tol` still gives a correction accurate enough for a refinement step.
/// `||F_k + I||_F < 1/2` puts every eigenvalue of `F_k` inside the disc of
/// radius 1/2 about `-1`; the iteration maps each open half-plane to itself,
/// so this certifies that `F` is Hurwitz.
///
/// With `cm = None` only that certificate is computed (a third of the work).
/// On success `cm` holds `X` (symmetrized) and the result is the number of
/// steps. `Ok(None)` means the iteration settled without reaching `-I`:
/// `F` is not Hurwitz.
pub(super) fn lyapunov<T: RealField + Copy, const N: usize>(
    f: &mut [[T; N]; N],
    mut cm: Option<&mut [[T; N]; N]>,
    cfg: &SignCfg<T>,
) -> Result<Option<u32>, SignFail> {
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nf2 = norm2(f);
    let mut w = [[T::zero(); N]; N];
    for k in 0..cfg.max_iter {
        let mut e = *f;
        let det = invert(&mut e, piv_tol(nf2, N)).map_err(|()| SignFail::Singular)?;
        let ne2 = if stop.scaling_on && cfg.scaling == SignScaling::Frobenius {
            norm2(&e)
        } else {
            T::one()
        };
        let ck = stop.scale(cfg.scaling, det, nf2, ne2, N);
        let (fx, fy) = (half / ck, half * ck);
        if let Some(cm) = cm.as_deref_mut() {
            matmul(&mut w, cm, &e);
            // Row i of E' W is sum_l E[l][i] W[l][:]. It depends on W and
            // E only, so C is overwritten row by row; E' C E is symmetric,
            // so only its upper triangle is formed.
            for i in 0..N {
                let mut row = [T::zero(); N];
                for (erow, wrow) in e.iter().zip(w.iter()) {
                    let s = erow[i];
                    if s == T::zero() {
                        continue;
                    }
                    for (r, &wv) in row[i..].iter_mut().zip(&wrow[i..]) {
                        *r += s * wv;
                    }
                }
                for (cv, &rv) in cm[i][i..].iter_mut().zip(&row[i..]) {
                    *cv = fx * *cv + fy * rv;
                }
            }
            super::dense::mirror_upper(cm);
        }
        let mut diff2 = T::zero();
        nf2 = T::zero();
        for (frow, erow) in f.iter_mut().zip(e.iter()) {
            for (fv, &ev) in frow.iter_mut().zip(erow) {
                let xn = fx * *fv + fy * ev;
                let dv = xn - *fv;
                diff2 += dv * dv;
                nf2 += xn * xn;
                *fv = xn;
            }
        }
        if stop.done(sqrt(diff2 / nf2))? {
            let mut dev2 = T::zero();
            for (i, frow) in f.iter().enumerate() {
                for (j, &v) in frow.iter().enumerate() {
                    let t = if i == j { v + T::one() } else { v };
                    dev2 += t * t;
                }
            }
            if !(dev2 < c(0.25)) {
                return Ok(None);
            }
            if let Some(cm) = cm {
                for v in cm.iter_mut().flatten() {
                    *v *= half;
                }
                if cm.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(SignFail::NonFinite);
                }
            }
            return Ok(Some(k + 1));
        }
    }
    Err(SignFail::NoConvergence)
}
