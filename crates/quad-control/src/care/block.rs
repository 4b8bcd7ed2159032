//! The CARE of one decoupled block, on runtime sizes inside stack buffers.

use super::dense::{
    c, cholesky, is_psd, lstsq, matmul, matmul_tn, norm2, sqrt, symmetrize, Lstsq, HMAX, HSQ, MMAX,
    NMAX, SQ,
};
use super::sign::{lyapunov, sign, SignCfg, SignFail};
use super::{CareError, CareOptions, Stage};
use nalgebra::RealField;

/// One block of the problem: `n <= 12` states, `m <= 4` inputs, row-major.
pub(super) struct BlockIn<T> {
    pub n: usize,
    pub m: usize,
    pub a: [T; SQ],
    pub b: [T; NMAX * MMAX],
    pub q: [T; SQ],
    pub r: [T; MMAX * MMAX],
}

impl<T: RealField + Copy> BlockIn<T> {
    pub fn zeroed(n: usize, m: usize) -> Self {
        BlockIn {
            n,
            m,
            a: [T::zero(); SQ],
            b: [T::zero(); NMAX * MMAX],
            q: [T::zero(); SQ],
            r: [T::zero(); MMAX * MMAX],
        }
    }
}

/// The solution of one block and the squared norms the caller needs to
/// assemble the relative residual of the whole problem.
pub(super) struct BlockOut<T> {
    /// `P`, `n x n` row-major.
    pub p: [T; SQ],
    /// `K = R^-1 B' P`, `m x n` row-major.
    pub k: [T; MMAX * NMAX],
    pub sign_iterations: u32,
    pub refinement_steps: u32,
    /// `||A'P + PA - PGP + Q||_F^2`.
    pub res2: T,
    /// `||G||_F^2`.
    pub g2: T,
    /// `||P||_F^2`.
    pub p2: T,
}

/// `G = B R^-1 B'` through the Cholesky factor `R = L L'`: with
/// `W = B L^-T`, `G = W W'`, symmetric by construction, and
/// `K = L^-T (W' P)` later reuses `W`.
struct Gain<T> {
    l: [T; MMAX * MMAX],
    /// `W`, `n x m` row-major.
    w: [T; NMAX * MMAX],
}

impl<T: RealField + Copy> Gain<T> {
    fn new(inp: &BlockIn<T>) -> Result<Self, CareError> {
        let (n, m) = (inp.n, inp.m);
        let l = cholesky(&inp.r, m).ok_or(CareError::RNotPositiveDefinite)?;
        let mut w = [T::zero(); NMAX * MMAX];
        // Row i of W solves L w_i' = b_i' (forward substitution).
        for i in 0..n {
            for j in 0..m {
                let mut s = inp.b[i * m + j];
                for k in 0..j {
                    s -= l[j * MMAX + k] * w[i * m + k];
                }
                w[i * m + j] = s / l[j * MMAX + j];
            }
        }
        Ok(Gain { l, w })
    }

    /// `out = W' P` (`m x n`).
    fn wtp(&self, p: &[T], out: &mut [T], n: usize, m: usize) {
        matmul_tn(out, &self.w, p, m, n, n);
    }

    /// `K = L^-T V` with `V = W' P` (`m x n`), by back substitution on `L'`.
    fn gain(&self, v: &[T], n: usize, m: usize) -> [T; MMAX * NMAX] {
        let mut k = [T::zero(); MMAX * NMAX];
        for j in 0..n {
            for i in (0..m).rev() {
                let mut s = v[i * n + j];
                for l in i + 1..m {
                    s -= self.l[l * MMAX + i] * k[l * n + j];
                }
                k[i * n + j] = s / self.l[i * MMAX + i];
            }
        }
        k
    }
}

/// The Riccati residual of a candidate `P` and the closed loop it gives.
struct Eval<T> {
    /// `A'P + PA - PGP + Q`.
    res: [T; SQ],
    /// `A - G P`.
    ac: [T; SQ],
    /// `||res||_F / (||Q||_F + 2 ||A||_F ||P||_F + ||G||_F ||P||_F^2)`.
    rel: T,
    res2: T,
    p2: T,
}

struct Norms<T> {
    a: T,
    q: T,
    g: T,
}

fn evaluate<T: RealField + Copy>(
    inp: &BlockIn<T>,
    gain: &Gain<T>,
    nrm: &Norms<T>,
    p: &[T],
) -> Eval<T> {
    let (n, m) = (inp.n, inp.m);
    let mut v = [T::zero(); MMAX * NMAX];
    gain.wtp(p, &mut v, n, m);
    let mut ac = [T::zero(); SQ];
    // G P = W (W' P): 2 n^2 m multiply-adds instead of n^3.
    matmul(&mut ac, &gain.w, &v, n, m, n);
    for (x, &a) in ac[..n * n].iter_mut().zip(&inp.a[..n * n]) {
        *x = a - *x;
    }
    let mut pa = [T::zero(); SQ];
    matmul(&mut pa, p, &inp.a, n, n, n);
    let mut pgp = [T::zero(); SQ];
    // P G P = V' V.
    matmul_tn(&mut pgp, &v, &v, n, m, n);
    let mut res = [T::zero(); SQ];
    for i in 0..n {
        for j in i..n {
            let x = pa[i * n + j] + pa[j * n + i] + inp.q[i * n + j] - pgp[i * n + j];
            res[i * n + j] = x;
            res[j * n + i] = x;
        }
    }
    let res2 = norm2(&res[..n * n]);
    let p2 = norm2(&p[..n * n]);
    let pn = sqrt(p2);
    let den = nrm.q + c::<T>(2.0) * nrm.a * pn + nrm.g * pn * pn;
    let rn = sqrt(res2);
    let rel = if rn == T::zero() { T::zero() } else { rn / den };
    Eval {
        res,
        ac,
        rel,
        res2,
        p2,
    }
}

/// Solves the block CARE: validation, balancing, sign of the Hamiltonian,
/// least-squares extraction, Newton-Kleinman refinement, gain.
pub(super) fn solve_block<T: RealField + Copy>(
    inp: &BlockIn<T>,
    opts: &CareOptions<T>,
) -> Result<BlockOut<T>, CareError> {
    let (n, m) = (inp.n, inp.m);
    let eps = T::default_epsilon();
    let gain = Gain::new(inp)?;
    if !is_psd(&inp.q, n) {
        return Err(CareError::QNotPositiveSemidefinite);
    }
    let mut g = [T::zero(); SQ];
    for i in 0..n {
        for j in i..n {
            let wi = &gain.w[i * m..i * m + m];
            let wj = &gain.w[j * m..j * m + m];
            let s = wi.iter().zip(wj).fold(T::zero(), |s, (&x, &y)| s + x * y);
            g[i * n + j] = s;
            g[j * n + i] = s;
        }
    }
    let g2 = norm2(&g[..n * n]);
    let nrm = Norms {
        a: sqrt(norm2(&inp.a[..n * n])),
        q: sqrt(norm2(&inp.q[..n * n])),
        g: sqrt(g2),
    };

    // With P = s X the CARE becomes A'X + XA - X (sG) X + Q/s = 0; choosing
    // s = sqrt(||Q|| / ||G||) gives both quadratic-form terms the norm
    // sqrt(||Q|| ||G||), which keeps the Hamiltonian's off-diagonal blocks
    // commensurate (Gardiner & Laub 1986, sec. 4 balance the same blocks).
    // A power of two makes the scaling exact.
    let s = if opts.balance && nrm.q > T::zero() && nrm.g > T::zero() {
        let t = sqrt(nrm.q / nrm.g);
        let s = t.log2().round().exp2();
        if s.is_finite() && s > T::zero() {
            s
        } else {
            T::one()
        }
    } else {
        T::one()
    };

    // H = [A, -sG; -Q/s, -A'].
    let d = 2 * n;
    let mut h = [T::zero(); HSQ];
    for i in 0..n {
        for j in 0..n {
            h[i * d + j] = inp.a[i * n + j];
            h[i * d + n + j] = -(s * g[i * n + j]);
            h[(n + i) * d + j] = -(inp.q[i * n + j] / s);
            h[(n + i) * d + n + j] = -inp.a[j * n + i];
        }
    }
    let cfg = SignCfg {
        max_iter: opts.max_sign_iterations,
        tol: opts.sign_tol,
        scaling: opts.scaling,
    };
    let sign_iterations = sign(&mut h, d, &cfg).map_err(|e| match e {
        SignFail::Singular => CareError::ImaginaryAxisEigenvalue,
        SignFail::NonFinite => CareError::NumericalOverflow,
        SignFail::NoConvergence => CareError::NoConvergence {
            stage: Stage::HamiltonianSign,
            iterations: opts.max_sign_iterations,
        },
    })?;

    // The stable invariant subspace is ker(S + I); if it is the graph of P,
    // (S + I) [I; P] = 0, i.e. [S12; S22 + I] P = -[S11 + I; S21]: 2n
    // equations for n unknowns per column, solved in the least-squares sense
    // (Roberts 1980, eq. 32; Byers 1987, sec. 4; Gardiner & Laub 1986).
    let mut mcol = [T::zero(); HMAX * NMAX];
    let mut ycol = [T::zero(); HMAX * NMAX];
    for j in 0..n {
        for i in 0..d {
            let id = if i == n + j { T::one() } else { T::zero() };
            mcol[j * d + i] = h[i * d + n + j] + id;
            let id = if i == j { T::one() } else { T::zero() };
            ycol[j * d + i] = -(h[i * d + j] + id);
        }
    }
    let y_norm = sqrt(norm2(&ycol[..n * d]));
    let s_norm = sqrt(norm2(&mcol[..n * d]) + y_norm * y_norm);
    let rank_tol = s_norm * eps * c(d as f64);
    let mut p = [T::zero(); SQ];
    let (status, ls_res) = lstsq(&mut mcol, &mut ycol, &mut p, d, n, rank_tol);
    if matches!(status, Lstsq::RankDeficient) {
        return Err(CareError::NotStabilizable);
    }
    // A graph basis fits the null space to rounding level; a gross misfit
    // means there is no graph basis. The decisive test is the closed-loop
    // Lyapunov solve below.
    if !(ls_res <= sqrt(sqrt(eps)) * y_norm) {
        return Err(CareError::NotStabilizable);
    }
    symmetrize(&mut p, n);
    for v in p[..n * n].iter_mut() {
        *v *= s;
    }

    // Newton-Kleinman (Kleinman 1968) in defect-correction form: with
    // F = A - G P_k, F' D + D F = -Res(P_k) and P_{k+1} = P_k + D is the
    // same step as F' P_{k+1} + P_{k+1} F = -(Q + P_k G P_k), but solves
    // for the small correction, so rounding errors scale with the residual.
    // The first Lyapunov solve also certifies that F is Hurwitz.
    let lcfg = SignCfg {
        max_iter: opts.max_lyapunov_iterations,
        tol: opts.sign_tol,
        scaling: opts.scaling,
    };
    let mut ev = evaluate(inp, &gain, &nrm, &p);
    let mut refinement_steps = 0;
    for step in 0..opts.max_refinement_steps.max(1) {
        if step > 0 && ev.rel <= opts.residual_target {
            break;
        }
        let mut f = ev.ac;
        let mut corr = ev.res;
        match lyapunov(&mut f, &mut corr, n, &lcfg) {
            Ok(Some(_)) => {}
            Ok(None) | Err(SignFail::Singular) => {
                if step == 0 {
                    return Err(CareError::NotStabilizable);
                }
                break;
            }
            Err(SignFail::NoConvergence) => {
                if step == 0 {
                    return Err(CareError::NoConvergence {
                        stage: Stage::Lyapunov,
                        iterations: opts.max_lyapunov_iterations,
                    });
                }
                break;
            }
            Err(SignFail::NonFinite) => return Err(CareError::NumericalOverflow),
        }
        if opts.max_refinement_steps == 0 {
            break;
        }
        let mut pn = p;
        for (x, &dlt) in pn[..n * n].iter_mut().zip(&corr[..n * n]) {
            *x += dlt;
        }
        let evn = evaluate(inp, &gain, &nrm, &pn);
        if !(evn.rel < ev.rel) {
            break;
        }
        p = pn;
        ev = evn;
        refinement_steps += 1;
    }
    if !(ev.rel <= opts.max_residual) {
        return Err(CareError::Inaccurate);
    }
    let mut v = [T::zero(); MMAX * NMAX];
    gain.wtp(&p, &mut v, n, m);
    let k = gain.gain(&v, n, m);
    if p[..n * n].iter().chain(&k[..m * n]).any(|x| !x.is_finite()) || !ev.rel.is_finite() {
        return Err(CareError::NumericalOverflow);
    }
    Ok(BlockOut {
        p,
        k,
        sign_iterations,
        refinement_steps,
        res2: ev.res2,
        g2,
        p2: ev.p2,
    })
}
