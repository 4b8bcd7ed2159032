//! The CARE of one decoupled block of `N` states (Hamiltonian order
//! `H = 2 N`) and `m <= 4` inputs.

use super::dense::{
    c, cholesky, is_psd, lstsq, matmul, norm2, relative_residual, sqrt, symmetrize, Norm, MMAX,
    NMAX,
};
use super::sign::{hamiltonian_sign, lyapunov, SignCfg, SignFail};
use super::{CareError, CareOptions, Stage};
use nalgebra::RealField;

/// The whole problem as nalgebra stores it (column-major slices), so that
/// the kernels are generic over the block size only, not over the caller's
/// `N` and `M` as well.
pub(super) struct Source<'a, T> {
    pub a: &'a [T],
    pub b: &'a [T],
    pub q: &'a [T],
    pub r: &'a [T],
    /// Number of states of the whole problem (column stride of `a`, `b`, `q`).
    pub n: usize,
    /// Number of inputs of the whole problem (column stride of `r`).
    pub m: usize,
}

/// Where the block sits in the whole problem.
pub(super) struct Indices {
    pub states: [usize; NMAX],
    pub inputs: [usize; MMAX],
    pub m: usize,
}

/// The whole problem's solution, column-major, written block by block.
pub(super) struct Sink<'a, T> {
    pub p: &'a mut [T],
    pub k: &'a mut [T],
}

/// What a block reports for the statistics and the global residual.
pub(super) struct BlockStats<T> {
    pub sign_iterations: u32,
    pub refinement_steps: u32,
    /// `||A'P + PA - PGP + Q||_F`.
    pub res: T,
    /// `||G||_F`.
    pub g: T,
    /// `||P||_F`.
    pub p: T,
    /// `||A||_F` and `||Q||_F` of the block: all nonzeros of `A` and `Q`
    /// lie inside blocks, so their squares add up to the whole problem's.
    pub a: T,
    pub q: T,
}

/// `G = B R^-1 B'` through the Cholesky factor `R = L L'`: with
/// `W = B L^-T`, `G = W W'` is symmetric by construction, and
/// `K = L^-T (W' P)` reuses `W`.
struct Gain<T, const N: usize> {
    m: usize,
    l: [[T; MMAX]; MMAX],
    /// `W`, `N x m`.
    w: [[T; MMAX]; N],
}

impl<T: RealField + Copy, const N: usize> Gain<T, N> {
    fn new(b: &[[T; MMAX]; N], r: &[[T; MMAX]; MMAX], m: usize) -> Result<Self, CareError> {
        let l = cholesky(r, m).ok_or(CareError::RNotPositiveDefinite)?;
        let mut w = [[T::zero(); MMAX]; N];
        let mut dinv = [T::zero(); MMAX];
        for j in 0..m {
            dinv[j] = T::one() / l[j][j];
        }
        // Row i of W solves L w_i' = b_i' (forward substitution).
        for (wrow, brow) in w.iter_mut().zip(b) {
            for j in 0..m {
                let mut s = brow[j];
                for k in 0..j {
                    s -= l[j][k] * wrow[k];
                }
                wrow[j] = s * dinv[j];
            }
        }
        Ok(Gain { m, l, w })
    }

    /// `W' P` (`m x N`, rows beyond `m` zero).
    fn wtp(&self, p: &[[T; N]; N]) -> [[T; N]; MMAX] {
        let mut v = [[T::zero(); N]; MMAX];
        for (wrow, prow) in self.w.iter().zip(p) {
            for (vrow, &f) in v.iter_mut().zip(&wrow[..self.m]) {
                for (x, &pv) in vrow.iter_mut().zip(prow) {
                    *x += f * pv;
                }
            }
        }
        v
    }

    /// `K = L^-T V` by back substitution on `L'`.
    fn gain(&self, v: &[[T; N]; MMAX]) -> [[T; N]; MMAX] {
        let mut k = [[T::zero(); N]; MMAX];
        for i in (0..self.m).rev() {
            let mut row = v[i];
            for l in i + 1..self.m {
                let f = self.l[l][i];
                for (x, &kv) in row.iter_mut().zip(&k[l]) {
                    *x -= f * kv;
                }
            }
            let d = T::one() / self.l[i][i];
            for x in row.iter_mut() {
                *x *= d;
            }
            k[i] = row;
        }
        k
    }
}

/// A candidate `P` with its Riccati residual and closed loop.
#[derive(Clone, Copy)]
struct Eval<T, const N: usize> {
    p: [[T; N]; N],
    /// `A'P + PA - PGP + Q`.
    res: [[T; N]; N],
    /// `A - G P`.
    ac: [[T; N]; N],
    /// `||res||_F / (||Q||_F + 2 ||A||_F ||P||_F + ||G||_F ||P||_F^2)`.
    rel: T,
    /// `||res||_F / (||Q||_F + ||A'P + PA||_F + ||PGP||_F)`: the residual
    /// against the terms actually summed. The norm-product bound of `rel`
    /// can exceed the terms by many orders of magnitude when `P` is huge
    /// along a direction `G` does not see (`P G P` tiny, `||G|| ||P||^2`
    /// huge), which is how a non-solution of a non-stabilizable problem
    /// can look accurate by `rel`.
    rel_terms: T,
    /// `||res||_F` and `||P||_F`.
    rn: T,
    pn: T,
}

struct Data<T, const N: usize> {
    a: [[T; N]; N],
    q: [[T; N]; N],
    gain: Gain<T, N>,
    na: T,
    nq: T,
    ng: T,
}

impl<T: RealField + Copy, const N: usize> Data<T, N> {
    fn evaluate(&self, p: [[T; N]; N]) -> Eval<T, N> {
        let m = self.gain.m;
        let v = self.gain.wtp(&p);
        // G P = W (W' P) and P G P = V' V: 2 N^2 m multiply-adds each
        // instead of N^3.
        let mut ac = self.a;
        for (acrow, wrow) in ac.iter_mut().zip(&self.gain.w) {
            for (&f, vrow) in wrow[..m].iter().zip(&v) {
                for (x, &vv) in acrow.iter_mut().zip(vrow) {
                    *x -= f * vv;
                }
            }
        }
        let mut pa = [[T::zero(); N]; N];
        matmul(&mut pa, &p, &self.a);
        let mut res = [[T::zero(); N]; N];
        // Norms accumulated without squaring: the entries of a block whose
        // Q is far below its A (1e-162 after unit scaling, found by
        // fuzzing) have squares that underflow, and a sum of squares of zero
        // would report an exact solution.
        let (mut lin_n, mut quad_n) = (Norm::new(), Norm::new());
        for i in 0..N {
            for j in i..N {
                let mut pgp = T::zero();
                for vrow in &v[..m] {
                    pgp += vrow[i] * vrow[j];
                }
                let lin = pa[i][j] + pa[j][i];
                let x = lin + self.q[i][j] - pgp;
                res[i][j] = x;
                res[j][i] = x;
                lin_n.add(lin);
                quad_n.add(pgp);
                if i != j {
                    lin_n.add(lin);
                    quad_n.add(pgp);
                }
            }
        }
        let rn = Norm::of(&res);
        let pn = Norm::of(&p);
        let rel = relative_residual(rn, self.nq, self.na, self.ng, pn);
        let den_terms = self.nq + lin_n.value() + quad_n.value();
        let rel_terms = if rn == T::zero() {
            T::zero()
        } else {
            rn / den_terms
        };
        Eval {
            p,
            res,
            ac,
            rel,
            rel_terms,
            rn,
            pn,
        }
    }
}

/// Whether `sign(H)` certifies that `F = A - G P` is Hurwitz.
///
/// When `P` solves the CARE, `H [I; X] = [I; X] F` for the balanced
/// `X = P / s`, hence `sign(H) [I; X] = [I; X] sign(F)` and
/// `sign(F) + I = S11 + I + S12 X`, which with `S = -J Z` is
/// `I - Z21 - Z22 X`. `sign(F) + I` is zero for a Hurwitz `F` and has an
/// eigenvalue 2 otherwise; so a norm below 1/2 certifies `F`, with a wide
/// margin for the rounding errors in `S` and `P` (a tiny residual makes `P`
/// the exact solution of a nearby CARE). This costs one `N x N` product,
/// instead of a sign iteration of `F`.
fn sign_certifies<T: RealField + Copy, const N: usize, const H: usize>(
    z: &[[T; H]; H],
    p: &[[T; N]; N],
    s: T,
) -> bool {
    let mut t2 = T::zero();
    for i in 0..N {
        let zrow = &z[N + i];
        let mut row = [T::zero(); N];
        for (l, prow) in p.iter().enumerate() {
            let f = zrow[N + l] / s;
            for (x, &pv) in row.iter_mut().zip(prow) {
                *x += f * pv;
            }
        }
        for j in 0..N {
            let id = if i == j { T::one() } else { T::zero() };
            let t = id - zrow[j] - row[j];
            t2 += t * t;
        }
    }
    t2 < c(0.25)
}

/// The power of two near a positive finite `t` (from its exponent bits; it
/// need not be the nearest one), or 1.
fn power_of_two_near<T: RealField + Copy>(t: T) -> T {
    nalgebra::try_convert::<T, f64>(t)
        .filter(|t| t.is_finite() && *t > 0.0)
        .and_then(|t| {
            let l = super::dense::log2_approx(t) + 0.5;
            let mut e = l as i64;
            if e as f64 > l {
                e -= 1;
            }
            super::dense::exp2_int(e)
        })
        .map(c::<T>)
        .filter(|t| t.is_finite() && *t > T::zero())
        .unwrap_or(T::one())
}

/// The stable invariant subspace of a Hamiltonian as the graph of `P`.
struct Graph<T, const N: usize, const H: usize> {
    /// `J sign(H_s)` of the balanced Hamiltonian `H_s`.
    z: [[T; H]; H],
    /// The balancing factor `s`.
    s: T,
    /// `P = s X`, symmetrized.
    p: [[T; N]; N],
    sign_iterations: u32,
}

/// The sign of the Hamiltonian balanced by `s` and the graph of its stable
/// invariant subspace.
fn graph_of_stable_subspace<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Data<T, N>,
    g: &[[T; N]; N],
    s: T,
    cfg: &SignCfg<T>,
) -> Result<Graph<T, N, H>, CareError> {
    let eps = T::default_epsilon();
    // Z = J H = [-Q/s, -A'; -A, sG].
    let mut z = [[T::zero(); H]; H];
    for i in 0..N {
        for j in 0..N {
            z[i][j] = -(data.q[i][j] / s);
            z[N + i][N + j] = s * g[i][j];
            z[i][N + j] = -data.a[j][i];
            z[N + i][j] = -data.a[i][j];
        }
    }
    let sign_iterations = hamiltonian_sign::<T, N, H>(&mut z, cfg).map_err(|e| match e {
        SignFail::Singular => CareError::ImaginaryAxisEigenvalue,
        SignFail::NonFinite => CareError::NumericalOverflow,
        SignFail::NoConvergence => CareError::NoConvergence {
            stage: Stage::HamiltonianSign,
            iterations: cfg.max_iter,
        },
    })?;

    // The stable invariant subspace is ker(S + I); if it is the graph of X,
    // (S + I) [I; X] = 0, i.e. [S12; S22 + I] X = -[S11 + I; S21]: 2N
    // equations for N unknowns per column, solved in the least-squares sense
    // (Roberts 1980; Byers 1987; Gardiner & Laub 1986). With S = -J Z:
    // S11 = -Z21, S12 = -Z22, S21 = Z11, S22 = Z12.
    let mut mcol = [[T::zero(); H]; N];
    let mut ycol = [[T::zero(); H]; N];
    for j in 0..N {
        for i in 0..N {
            let id = if i == j { T::one() } else { T::zero() };
            mcol[j][i] = -z[N + i][N + j];
            mcol[j][N + i] = z[i][N + j] + id;
            ycol[j][i] = z[N + i][j] - id;
            ycol[j][N + i] = -z[i][j];
        }
    }
    let y_norm = sqrt(norm2(&ycol));
    let s_norm = sqrt(norm2(&mcol) + y_norm * y_norm);
    let mut x = [[T::zero(); N]; N];
    let ls_res = lstsq(&mut mcol, &mut ycol, &mut x, s_norm * eps * c(H as f64))
        .ok_or(CareError::NotStabilizable)?;
    // A graph basis fits the null space as well as S is known (to rounding
    // level, or to the square of a loose sign_tol); a misfit of order one
    // means there is no graph basis. The decisive test is the closed-loop
    // certificate of the caller.
    if !(ls_res <= c::<T>(1e-2) * s_norm * (T::one() + sqrt(norm2(&x)))) {
        return Err(CareError::NotStabilizable);
    }
    symmetrize(&mut x);
    for v in x.iter_mut().flatten() {
        *v *= s;
    }
    Ok(Graph {
        z,
        s,
        p: x,
        sign_iterations,
    })
}

/// Solves the CARE of one block: gather, validation, balancing, sign of the
/// Hamiltonian, least-squares extraction, Newton-Kleinman refinement, gain,
/// scatter.
pub(super) fn solve_block<T: RealField + Copy, const N: usize, const H: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    out: &mut Sink<'_, T>,
    opts: &CareOptions<T>,
) -> Result<BlockStats<T>, CareError> {
    const { assert!(H == 2 * N && N <= NMAX) };
    let eps = T::default_epsilon();
    let m = idx.m.min(MMAX);
    let st = &idx.states[..N];
    let inp = &idx.inputs[..m];
    let (sn, sm) = (src.n, src.m);
    let mut a = [[T::zero(); N]; N];
    let mut q = [[T::zero(); N]; N];
    let mut b = [[T::zero(); MMAX]; N];
    let mut r = [[T::zero(); MMAX]; MMAX];
    for (x, &i) in st.iter().enumerate() {
        for (y, &j) in st.iter().enumerate() {
            a[x][y] = src.a[j * sn + i];
            q[x][y] = src.q[j * sn + i];
        }
        for (y, &k) in inp.iter().enumerate() {
            b[x][y] = src.b[k * sn + i];
        }
    }
    for (x, &k) in inp.iter().enumerate() {
        for (y, &l) in inp.iter().enumerate() {
            r[x][y] = src.r[l * sm + k];
        }
    }

    let gain = Gain::new(&b, &r, m)?;
    if !is_psd(&q) {
        return Err(CareError::QNotPositiveSemidefinite);
    }
    let mut g = [[T::zero(); N]; N];
    for i in 0..N {
        for j in i..N {
            let s = gain.w[i][..m]
                .iter()
                .zip(&gain.w[j][..m])
                .fold(T::zero(), |s, (&x, &y)| s + x * y);
            g[i][j] = s;
            g[j][i] = s;
        }
    }
    let data = Data {
        na: Norm::of(&a),
        nq: Norm::of(&q),
        ng: Norm::of(&g),
        a,
        q,
        gain,
    };

    let lcfg = SignCfg {
        max_iter: opts.max_lyapunov_iterations,
        tol: opts.lyapunov_tol,
        scaling: opts.scaling,
    };
    if data.nq == T::zero() {
        // Res(0) = Q = 0: P = 0 solves the CARE, and it is the stabilizing
        // solution exactly when A is Hurwitz. Returning it exactly matters:
        // any rounding-level P != 0 would have a relative residual of order
        // one, because with Q = 0 that measure is invariant under scaling P.
        let mut f = data.a;
        if let Ok(Some(_)) = lyapunov(&mut f, None, &lcfg) {
            return Ok(BlockStats {
                sign_iterations: 0,
                refinement_steps: 0,
                res: T::zero(),
                g: data.ng,
                p: T::zero(),
                a: data.na,
                q: T::zero(),
            });
        }
    }

    // With P = s X the CARE becomes A'X + XA - X (sG) X + Q/s = 0, a
    // similarity of the Hamiltonian by diag(I, s I): the same eigenvalues
    // and the same solution up to the factor, but different rounding.
    // s = sqrt(||Q|| / ||G||) gives both constant blocks of the Hamiltonian
    // the same norm, so that neither is lost in rounding against the other.
    // When ||Q|| ||G|| is far below ||A||^2, though, both blocks are lost
    // against A, P is of the size ||A|| / ||G|| of the minimum-energy
    // solution, decades above s, and X = P / s is so large that the graph
    // [I; X] of the stable subspace is nearly vertical: the least-squares
    // extraction sees a numerically rank-deficient system and calls the
    // pair unstabilizable (found by a scaled copy of a fuzz input: Q 1e-87
    // times A and G, X 1e47). The scalar CARE 2aP - gP^2 + q = 0 has
    // P = (a + sqrt(a^2 + gq)) / g, which suggests the second candidate
    // s = (||A|| + sqrt(||A||^2 + ||Q|| ||G||)) / ||G||. It is not the first
    // choice because ||A|| overstates the unstable eigenvalues a stands for
    // when A is far from normal (the nilpotent chains of a hover
    // linearization): there it makes Q/s negligible where the balanced
    // scaling works. So the balanced s goes first and the second is tried
    // when the extraction finds no graph and the two differ by more than
    // 2^10. Either way the closed-loop certificate below decides. Powers of
    // two (from the exponent bits; they need not be the nearest ones) keep
    // the scaling exact.
    let (s_balanced, s_minimum) = if opts.balance && data.ng > T::zero() {
        let (na, nq, ng) = (data.na, data.nq, data.ng);
        // sqrt(na^2 + nq ng) without squaring a huge or tiny norm.
        let (u, v) = (na / ng, sqrt(nq / ng));
        let big = u.max(v);
        let est = if big > T::zero() {
            u + big * sqrt((u / big) * (u / big) + (v / big) * (v / big))
        } else {
            T::zero()
        };
        (power_of_two_near(v), power_of_two_near(est))
    } else {
        (T::one(), T::one())
    };
    let sign_cfg = SignCfg {
        max_iter: opts.max_sign_iterations,
        tol: opts.sign_tol,
        scaling: opts.scaling,
    };
    let Graph {
        z,
        s,
        p: x,
        sign_iterations,
    } = match graph_of_stable_subspace::<T, N, H>(&data, &g, s_balanced, &sign_cfg) {
        Err(CareError::NotStabilizable)
            if !(s_minimum <= s_balanced * c(1024.0) && s_balanced <= s_minimum * c(1024.0)) =>
        {
            // If this fails too, the first answer stands.
            graph_of_stable_subspace::<T, N, H>(&data, &g, s_minimum, &sign_cfg)
                .map_err(|_| CareError::NotStabilizable)?
        }
        r => r?,
    };
    // Newton-Kleinman (Kleinman 1968) in defect-correction form: with
    // F = A - G P_k, F' D + D F = -Res(P_k) and P_{k+1} = P_k + D is the
    // same step as F' P_{k+1} + P_{k+1} F = -(Q + P_k G P_k), but solves
    // for the small correction, so rounding errors scale with the residual,
    // and the Lyapunov solve only needs a few correct digits. Its sign
    // iteration also certifies that F is Hurwitz; Kleinman (1968) shows that
    // the later iterates stay stabilizing.
    let mut ev = data.evaluate(x);
    let mut refinement_steps = 0;
    // Whether the closed loop of the current `ev` has been certified
    // Hurwitz, and the last candidate whose closed loop was. Kleinman's
    // guarantee that the iterates stay stabilizing holds in exact
    // arithmetic; a Lyapunov solve with a few correct digits on an
    // ill-conditioned problem can step out of the stabilizing set (found by
    // fuzzing: a step that lowered the residual and gave a closed-loop
    // eigenvalue at +1.2e4), so the returned P itself is always certified.
    let mut ev_certified = false;
    let mut last_certified: Option<Eval<T, N>> = None;
    let fail = |step_fail: SignFail| match step_fail {
        SignFail::Singular => CareError::NotStabilizable,
        SignFail::NonFinite => CareError::NumericalOverflow,
        SignFail::NoConvergence => CareError::NoConvergence {
            stage: Stage::Lyapunov,
            iterations: opts.max_lyapunov_iterations,
        },
    };
    // A step cannot lower a residual that is already at rounding level.
    for _ in 0..opts.max_refinement_steps {
        if ev.rel <= opts.residual_target {
            break;
        }
        let mut f = ev.ac;
        let mut corr = ev.res;
        match lyapunov(&mut f, Some(&mut corr), &lcfg) {
            Ok(Some(_)) => {
                ev_certified = true;
                last_certified = Some(ev);
            }
            Ok(None) | Err(_) if last_certified.is_some() => {
                // The last step left the stabilizing set: go back to it.
                if let Some(prev) = last_certified {
                    ev = prev;
                    ev_certified = true;
                    refinement_steps -= 1;
                }
                break;
            }
            Ok(None) => return Err(CareError::NotStabilizable),
            Err(e) => return Err(fail(e)),
        }
        let mut pn = ev.p;
        for (x, &dlt) in pn.iter_mut().flatten().zip(corr.iter().flatten()) {
            *x += dlt;
        }
        let evn = data.evaluate(pn);
        if !(evn.rel < ev.rel) {
            break;
        }
        ev = evn;
        ev_certified = false;
        refinement_steps += 1;
    }
    // The cheap certificate assumes that P solves the CARE; trust it only
    // when the residual is small against the terms themselves.
    let solves = ev.rel_terms <= sqrt(eps);
    let cheap = solves && sign_certifies(&z, &ev.p, s);
    if !(ev_certified || cheap) {
        // The cheap certificate was inconclusive: decide with the sign
        // iteration of the closed loop itself.
        let mut f = ev.ac;
        match lyapunov(&mut f, None, &lcfg) {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) if last_certified.is_some() => {
                if let Some(prev) = last_certified {
                    ev = prev;
                    refinement_steps -= 1;
                }
            }
            Ok(None) => return Err(CareError::NotStabilizable),
            Err(e) => return Err(fail(e)),
        }
    }
    // A residual that is not small against the terms actually summed means
    // P solves no nearby CARE, however small the norm-product `rel` is
    // (found by fuzzing: with sign_tol 783 and no refinement, a P with
    // eigenvalues -5756 and -0.02 for a PSD answer had rel 3.9e-9 and
    // rel_terms 3e-3; it was accepted while this bound was 1e-2). Accurate
    // solutions of badly scaled problems reach rel_terms of 3e-7 to 1e-6
    // (q_and_g_norms_differing_by_1e10: terms cancelling to eps of the
    // largest), so the bound is 1e-4, unless the caller accepts residuals
    // that large anyway.
    let terms_max = opts.max_residual.max(c(1e-4));
    if !(ev.rel <= opts.max_residual && ev.rel_terms <= terms_max) {
        return Err(CareError::Inaccurate);
    }
    // K = pi L^-T (W' (P / pi)) with pi a power of two near ||P||: the
    // intermediate W'P can underflow or overflow where K itself is in range
    // (found by fuzzing: B = R = 1.5e-290 and P = 6.7e-293 gave
    // W'P = 1e-438 and K = 0 for K = 6.7e-293), while L^-T W' X is of the
    // size of R^-1 B'.
    let pi = power_of_two_near(ev.pn);
    let mut x = ev.p;
    for v in x.iter_mut().flatten() {
        *v /= pi;
    }
    let mut k = data.gain.gain(&data.gain.wtp(&x));
    for v in k.iter_mut().flatten() {
        *v *= pi;
    }
    if ev.p.iter().flatten().any(|v| !v.is_finite())
        || k[..m].iter().flatten().any(|v| !v.is_finite())
        || !ev.rel.is_finite()
    {
        return Err(CareError::NumericalOverflow);
    }
    for (x, &i) in st.iter().enumerate() {
        for (y, &j) in st.iter().enumerate() {
            out.p[j * sn + i] = ev.p[x][y];
        }
    }
    for (x, &kk) in inp.iter().enumerate() {
        for (y, &j) in st.iter().enumerate() {
            out.k[j * sm + kk] = k[x][y];
        }
    }
    Ok(BlockStats {
        sign_iterations,
        refinement_steps,
        res: ev.rn,
        g: data.ng,
        p: ev.pn,
        a: data.na,
        q: data.nq,
    })
}
