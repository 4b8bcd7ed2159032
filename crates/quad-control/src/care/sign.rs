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

use super::dense::{c, invert, norm2, sqrt, HMAX, NMAX, SQ};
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

/// Parameters shared by both sign iterations.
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
/// never fire although the iterate is as good as it gets.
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
}

/// The scale factor `c_k` for the current iterate `x` with inverse `y`.
fn scale<T: RealField + Copy>(
    on: bool,
    how: SignScaling,
    det: super::dense::AbsDet<T>,
    x: &[T],
    y: &[T],
    d: usize,
) -> T {
    if !on {
        return T::one();
    }
    let s = match how {
        SignScaling::None => None,
        SignScaling::Determinant => det.root(d),
        SignScaling::Frobenius => {
            let r = sqrt(sqrt(norm2(x) / norm2(y)));
            (r.is_finite() && r > T::zero()).then_some(r)
        }
    };
    // A failed scale only costs speed, never correctness.
    s.unwrap_or(T::one())
}

/// Pivot threshold for a matrix of Frobenius norm `sqrt(nx2)`.
fn piv_tol<T: RealField + Copy>(nx2: T, d: usize) -> T {
    sqrt(nx2) * T::default_epsilon() * c(d as f64)
}

/// Overwrites the `d x d` matrix `x` with `sign(x)`; returns the number of
/// Newton steps taken.
pub(super) fn sign<T: RealField + Copy>(
    x: &mut [T],
    d: usize,
    cfg: &SignCfg<T>,
) -> Result<u32, SignFail> {
    let mut y = [T::zero(); HMAX * HMAX];
    let x = &mut x[..d * d];
    let y = &mut y[..d * d];
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nx2 = norm2(x);
    for k in 0..cfg.max_iter {
        y.copy_from_slice(x);
        let det = invert(y, d, piv_tol(nx2, d)).map_err(|()| SignFail::Singular)?;
        let ck = scale(stop.scaling_on, cfg.scaling, det, x, y, d);
        let (fx, fy) = (half / ck, half * ck);
        let mut diff2 = T::zero();
        nx2 = T::zero();
        for (xv, &yv) in x.iter_mut().zip(y.iter()) {
            let xn = fx * *xv + fy * yv;
            let dv = xn - *xv;
            diff2 += dv * dv;
            nx2 += xn * xn;
            *xv = xn;
        }
        if stop.done(sqrt(diff2 / nx2))? {
            return Ok(k + 1);
        }
    }
    Err(SignFail::NoConvergence)
}

/// Solves `F' X + X F + C = 0` for a Hurwitz `F` (`n x n`) by the sign
/// iteration of Roberts (1980): with `E_k = F_k^-1`,
/// `F_{k+1} = (F_k / c_k + c_k E_k) / 2`,
/// `C_{k+1} = (C_k / c_k + c_k E_k' C_k E_k) / 2`;
/// `F_k -> sign(F) = -I` and `C_k -> 2 X`.
///
/// On success `cm` holds `X` (symmetrized) and the result is the number of
/// steps. `Ok(None)` means the iteration converged to a sign other than `-I`:
/// `F` is not Hurwitz.
pub(super) fn lyapunov<T: RealField + Copy>(
    f: &mut [T],
    cm: &mut [T],
    n: usize,
    cfg: &SignCfg<T>,
) -> Result<Option<u32>, SignFail> {
    let mut e = [T::zero(); SQ];
    let mut w = [T::zero(); SQ];
    let mut row = [T::zero(); NMAX];
    let f = &mut f[..n * n];
    let cm = &mut cm[..n * n];
    let e = &mut e[..n * n];
    let w = &mut w[..n * n];
    let row = &mut row[..n];
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nf2 = norm2(f);
    for k in 0..cfg.max_iter {
        e.copy_from_slice(f);
        let det = invert(e, n, piv_tol(nf2, n)).map_err(|()| SignFail::Singular)?;
        let ck = scale(stop.scaling_on, cfg.scaling, det, f, e, n);
        let (fx, fy) = (half / ck, half * ck);
        super::dense::matmul(w, cm, e, n, n, n);
        // Row i of E' W is sum_l E[l][i] W[l][:]; it depends on W and E only,
        // so C can be overwritten row by row.
        for i in 0..n {
            row.fill(T::zero());
            for (erow, wrow) in e.chunks_exact(n).zip(w.chunks_exact(n)) {
                let s = erow[i];
                if s == T::zero() {
                    continue;
                }
                for (r, &wv) in row.iter_mut().zip(wrow) {
                    *r += s * wv;
                }
            }
            for (cv, &rv) in cm[i * n..i * n + n].iter_mut().zip(row.iter()) {
                *cv = fx * *cv + fy * rv;
            }
        }
        let mut diff2 = T::zero();
        nf2 = T::zero();
        for (fv, &ev) in f.iter_mut().zip(e.iter()) {
            let xn = fx * *fv + fy * ev;
            let dv = xn - *fv;
            diff2 += dv * dv;
            nf2 += xn * xn;
            *fv = xn;
        }
        if stop.done(sqrt(diff2 / nf2))? {
            // sign(F) = -I exactly when F is Hurwitz.
            let mut dev2 = T::zero();
            for (i, frow) in f.chunks_exact(n).enumerate() {
                for (j, &v) in frow.iter().enumerate() {
                    let t = if i == j { v + T::one() } else { v };
                    dev2 += t * t;
                }
            }
            let hurwitz = sqrt(dev2) <= sqrt(T::default_epsilon()) * c(n as f64);
            if !hurwitz {
                return Ok(None);
            }
            for v in cm.iter_mut() {
                *v *= half;
            }
            super::dense::symmetrize(cm, n);
            if cm.iter().any(|v| !v.is_finite()) {
                return Err(SignFail::NonFinite);
            }
            return Ok(Some(k + 1));
        }
    }
    Err(SignFail::NoConvergence)
}
