//! The CARE of one decoupled block of `N` states (Hamiltonian order
//! `H = 2 N`) and `m <= 4` inputs.

use super::dense::{all_finite, c, matmul, relative_residual, sqrt, Norm, MMAX, NMAX};
use super::gain::Gain;
use super::graph::{
    divide_all, power_of_two_near, reciprocal_of_power_of_two, sign_certifies, stable_graph, Graph,
};
use super::lyapunov::lyapunov;
use super::sign::{SignCfg, SignFail};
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
    /// `||A'P + PA - PGP + Q||_F`, as a sum ([`Norm`]: it can overflow
    /// where the relative residual does not).
    pub res: Norm<T>,
    /// `||G||_F`.
    pub g: T,
    /// `||P||_F`, as a sum.
    pub p: Norm<T>,
    /// `||A||_F` and `||Q||_F` of the block: all nonzeros of `A` and `Q`
    /// lie inside blocks, so their squares add up to the whole problem's.
    pub a: T,
    pub q: T,
}

/// A candidate `P` with its Riccati residual and closed loop.
#[derive(Clone, Copy)]
pub(super) struct Eval<T, const N: usize> {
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
    /// `||res||_F` and `||P||_F`, as sums: `||P||_F` overflows when
    /// several entries of `P` are near the top of the range.
    rn: Norm<T>,
    pn: Norm<T>,
}

/// The block's data: `A`, `Q`, `G = W W'` with the factors behind it, and
/// their Frobenius norms.
pub(super) struct Data<T, const N: usize> {
    pub(super) a: [[T; N]; N],
    pub(super) q: [[T; N]; N],
    pub(super) g: [[T; N]; N],
    gain: Gain<T, N>,
    pub(super) na: T,
    pub(super) nq: T,
    pub(super) ng: T,
}

impl<T: RealField + Copy, const N: usize> Data<T, N> {
    /// An all-zero block ([`Self::gather`] fills it).
    fn zeroed() -> Self {
        let z = [[T::zero(); N]; N];
        Data {
            a: z,
            q: z,
            g: z,
            gain: Gain::zeroed(),
            na: T::zero(),
            nq: T::zero(),
            ng: T::zero(),
        }
    }

    /// Gathers the block's rows and columns of `A`, `B`, `Q` and `R` from
    /// the whole problem, checks that `R` is positive definite (Cholesky),
    /// and forms `G`.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    fn gather(&mut self, src: &Source<'_, T>, idx: &Indices) -> Result<(), CareError> {
        let m = idx.m.min(MMAX);
        let st = &idx.states[..N];
        let inp = &idx.inputs[..m];
        let (sn, sm) = (src.n, src.m);
        let mut b = [[T::zero(); MMAX]; N];
        let mut r = [[T::zero(); MMAX]; MMAX];
        for (x, &i) in st.iter().enumerate() {
            for (y, &j) in st.iter().enumerate() {
                self.a[x][y] = src.a[j * sn + i];
                self.q[x][y] = src.q[j * sn + i];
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
        // `Q` need only be symmetric: definiteness is a property of an LQR
        // cost, not of the equation (`solve_lqr` checks it).
        self.gain.factor(&b, &r, m)?;
        self.gain.g_into(&mut self.g);
        self.na = Norm::of(&self.a);
        self.nq = Norm::of(&self.q);
        self.ng = Norm::of(&self.g);
        Ok(())
    }

    /// The candidate `p` with its residual, closed loop and norms.
    ///
    /// Inlined into the vector instance of the block's solve where there
    /// is one (`isa.rs`): twice the vector width for the products, and the
    /// same bits (nothing here asks for a fused multiply-add, and Rust
    /// contracts none on its own).
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    fn evaluate(&self, p: &[[T; N]; N]) -> Eval<T, N> {
        let m = self.gain.m;
        let v = self.gain.wtp(p);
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
        matmul(&mut pa, p, &self.a);
        let mut res = [[T::zero(); N]; N];
        // Norms as scaled sums (`Norm::sum_of`), not sums of squares: the
        // entries of a block whose Q is far below its A (1e-162 after unit
        // scaling, say) have squares that underflow, and a sum of squares of
        // zero would report an exact solution.
        let (mut lin, mut quad) = ([[T::zero(); N]; N], [[T::zero(); N]; N]);
        for i in 0..N {
            for j in i..N {
                let mut pgp = T::zero();
                for vrow in &v[..m] {
                    pgp += vrow[i] * vrow[j];
                }
                let l = pa[i][j] + pa[j][i];
                let x = l + self.q[i][j] - pgp;
                res[i][j] = x;
                res[j][i] = x;
                (lin[i][j], lin[j][i]) = (l, l);
                (quad[i][j], quad[j][i]) = (pgp, pgp);
            }
        }
        let (lin_n, quad_n) = (Norm::sum_of(&lin), Norm::sum_of(&quad));
        let rn = Norm::sum_of(&res);
        let pn = Norm::sum_of(p);
        let rel = relative_residual(&rn, self.nq, self.na, self.ng, &pn);
        // Each norm over the largest term's scale, so that the sum is
        // finite where the terms' norms overflow (A'P + PA of 2e308 with P
        // near the top of the range read as a `rel_terms` of 0).
        let top = lin_n.largest().max(quad_n.largest()).max(self.nq);
        let rel_terms = if rn.is_zero() {
            T::zero()
        } else {
            rn.over(top) / (self.nq / top + lin_n.over(top) + quad_n.over(top))
        };
        Eval {
            p: *p,
            res,
            ac,
            rel,
            rel_terms,
            rn,
            pn,
        }
    }
}

/// Solves the CARE of one block, phase by phase: gather and validate
/// ([`Data::gather`]), the exact answer of a block without state weight
/// ([`zero_q_shortcut`]), the sign of the balanced Hamiltonian and the graph
/// of its stable subspace ([`stable_graph`]), Newton-Kleinman refinement
/// ([`refine`]), the closed-loop certificate and the accuracy check
/// ([`certify`]), the gain ([`gain_of`]) and the scatter into the whole
/// problem's `P` and `K`.
///
/// The phases fill and refine the block's data, graph and candidate in
/// place: passing these arrays out by value (through a `Result`) copies them
/// in every block, which costs time on the host and Thumb-2 code in each of
/// the twelve instances (firmware flash has no room for it).
// A build with `care-blocks-only` that names no order (a firmware linking
// the crate without solving a CARE) has no kernel that calls this; the
// allow keeps it, and what it calls, from being reported as dead there.
#[cfg_attr(
    all(
        feature = "care-blocks-only",
        not(any(
            feature = "care-blocks-all",
            feature = "care-block-1",
            feature = "care-block-2",
            feature = "care-block-3",
            feature = "care-block-4",
            feature = "care-block-5",
            feature = "care-block-6",
            feature = "care-block-7",
            feature = "care-block-8",
            feature = "care-block-9",
            feature = "care-block-10",
            feature = "care-block-11",
            feature = "care-block-12",
        ))
    ),
    allow(dead_code)
)]
pub(super) fn solve_block<T: RealField + Copy, const N: usize, const H: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    out: &mut Sink<'_, T>,
    opts: &CareOptions<T>,
) -> Result<BlockStats<T>, CareError> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if H >= super::isa::MIN_ORDER {
        if let Some(r) = super::isa::solve_block::<T, N, H>(src, idx, out, opts) {
            return r;
        }
    }
    solve_block_body::<T, N, H>(src, idx, out, opts)
}

/// [`solve_block`] itself.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn solve_block_body<T: RealField + Copy, const N: usize, const H: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    out: &mut Sink<'_, T>,
    opts: &CareOptions<T>,
) -> Result<BlockStats<T>, CareError> {
    const { assert!(H == 2 * N && N <= NMAX) };
    let mut data = Data::<T, N>::zeroed();
    data.gather(src, idx)?;
    let lcfg = SignCfg {
        max_iter: opts.max_lyapunov_iterations,
        tol: opts.lyapunov_tol,
        scaling: opts.scaling,
        square: false,
    };
    if let Some(stats) = zero_q_shortcut(&data, &lcfg) {
        return Ok(stats);
    }
    let mut graph = Graph::<T, N, H>::zeroed();
    stable_graph(&data, opts, &mut graph)?;
    let mut refined = Refined {
        ev: data.evaluate(&graph.p),
        certified: false,
        last_certified: None,
        steps: 0,
    };
    refine(&data, &mut refined, opts, &lcfg)?;
    certify(&graph, &mut refined, opts, &lcfg)?;
    let ev = &refined.ev;
    let k = gain_of(&data, ev)?;
    scatter(src, idx, &ev.p, &k, out);
    Ok(BlockStats {
        sign_iterations: graph.sign_iterations,
        refinement_steps: refined.steps,
        res: ev.rn,
        g: data.ng,
        p: ev.pn,
        a: data.na,
        q: data.nq,
    })
}

/// A block with `Q = 0` and a Hurwitz `A`: `P = 0` exactly, or `None` to
/// solve it like any other.
///
/// `Res(0) = Q = 0`, so `P = 0` solves the CARE, and it is the stabilizing
/// solution exactly when `A` is Hurwitz. Returning it exactly matters: any
/// rounding-level `P != 0` would have a relative residual of order one,
/// because with `Q = 0` that measure is invariant under scaling `P`.
fn zero_q_shortcut<T: RealField + Copy, const N: usize>(
    data: &Data<T, N>,
    lcfg: &SignCfg<T>,
) -> Option<BlockStats<T>> {
    if data.nq != T::zero() {
        return None;
    }
    let mut f = data.a;
    match lyapunov(&mut f, None, lcfg) {
        Ok(Some(_)) => Some(BlockStats {
            sign_iterations: 0,
            refinement_steps: 0,
            res: Norm::new(),
            g: data.ng,
            p: Norm::new(),
            a: data.na,
            q: T::zero(),
        }),
        _ => None,
    }
}

/// The error of a failed Lyapunov sign iteration of a closed loop.
fn lyapunov_failure<T>(e: SignFail, opts: &CareOptions<T>) -> CareError {
    match e {
        SignFail::Singular => CareError::NotStabilizable,
        SignFail::NonFinite => CareError::NumericalOverflow,
        SignFail::NoConvergence => CareError::NoConvergence {
            stage: Stage::Lyapunov,
            iterations: opts.max_lyapunov_iterations,
        },
    }
}

/// The candidate of the refinement and what is known of its closed loop.
struct Refined<T, const N: usize> {
    /// The candidate.
    ev: Eval<T, N>,
    /// Whether the closed loop of `ev` has been certified Hurwitz.
    certified: bool,
    /// The last candidate whose closed loop was certified, if any.
    last_certified: Option<Eval<T, N>>,
    /// Steps kept.
    steps: u32,
}

/// Newton-Kleinman refinement (Kleinman 1968) of the candidate in `r`, in
/// defect-correction form, while the relative residual is above
/// [`CareOptions::residual_target`] or the residual against the terms
/// summed (`rel_terms`) above `sqrt(eps)`.
///
/// With `F = A - G P_k`, `F' D + D F = -Res(P_k)` and `P_{k+1} = P_k + D` is
/// the same step as `F' P_{k+1} + P_{k+1} F = -(Q + P_k G P_k)`, but solves
/// for the small correction, so rounding errors scale with the residual,
/// and the Lyapunov solve only needs a few correct digits. Its sign
/// iteration also certifies that `F` is Hurwitz. Kleinman's guarantee that
/// the later iterates stay stabilizing holds in exact arithmetic only: a
/// Lyapunov solve with a few correct digits on an ill-conditioned problem
/// can step out of the stabilizing set (a step may lower the residual and
/// put a closed-loop eigenvalue far in the right half-plane), so when a
/// closed loop fails its certificate, the refinement goes back to the last
/// certified candidate. A step is kept only if it lowers `rel`, or lowers
/// `rel_terms` with `rel` at most the target (or where it was); one
/// cannot lower a residual that is already at rounding level.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn refine<T: RealField + Copy, const N: usize>(
    data: &Data<T, N>,
    r: &mut Refined<T, N>,
    opts: &CareOptions<T>,
    lcfg: &SignCfg<T>,
) -> Result<(), CareError> {
    // The norm-product residual `rel` alone can be at rounding level for a
    // `P` with few correct digits: in a stiff problem `||G|| ||P||^2`
    // dwarfs the terms actually summed (CAREX 2.7 at eps = 1e-6: `rel`
    // 1.2e-17 for a `P` off by 1e-3, whose `rel_terms` is 1e-3), so the
    // refinement also goes on while the residual against those terms is
    // above `sqrt(eps)`, the level at which `certify` trusts a solution.
    let terms_target = sqrt(T::default_epsilon());
    for _ in 0..opts.max_refinement_steps {
        if r.ev.rel <= opts.residual_target && r.ev.rel_terms <= terms_target {
            break;
        }
        let mut f = r.ev.ac;
        // The correction equation is linear in its right-hand side: it is
        // solved for Res / pi, pi a power of two near Res's largest entry,
        // and D scaled back, exactly. Unscaled, the sign iteration's
        // C_k = (C / c + c F^-T C F^-1) / 2 overflows on the way to 2 D
        // when Res is near the top of the range although D is not
        // (regress-care-norm-of-p-overflows, at unit scale: P of 7e307,
        // Res of 2e303, ||F^-1|| of 1.5e5, D of 2e303).
        let pi = power_of_two_near(r.ev.rn.largest());
        let mut corr = r.ev.res;
        let pi_inv = reciprocal_of_power_of_two(pi);
        divide_all(corr.as_flattened_mut(), pi, pi_inv);
        let lr = lyapunov(&mut f, Some(&mut corr), lcfg);
        for v in corr.iter_mut().flatten() {
            *v *= pi;
        }
        match lr {
            Ok(Some(_)) => {
                r.certified = true;
                r.last_certified = Some(r.ev);
            }
            Ok(None) | Err(_) if r.last_certified.is_some() => {
                // The last step left the stabilizing set: go back to it.
                if let Some(prev) = r.last_certified {
                    r.ev = prev;
                    r.certified = true;
                    r.steps -= 1;
                }
                break;
            }
            Ok(None) => return Err(CareError::NotStabilizable),
            Err(e) => return Err(lyapunov_failure(e, opts)),
        }
        let mut pn = r.ev.p;
        for (x, &dlt) in pn.iter_mut().flatten().zip(corr.iter().flatten()) {
            *x += dlt;
        }
        let evn = data.evaluate(&pn);
        // Better: a lower `rel`, or a lower `rel_terms` with `rel` still
        // at most the target (or the current one, if that is larger).
        let better = evn.rel < r.ev.rel
            || (evn.rel <= opts.residual_target.max(r.ev.rel) && evn.rel_terms < r.ev.rel_terms);
        if !better {
            break;
        }
        r.ev = evn;
        r.certified = false;
        r.steps += 1;
    }
    Ok(())
}

/// Certifies the refined candidate's closed loop Hurwitz and its residual
/// small, falling back to the last certified candidate (and one step
/// fewer) where the closed loop fails.
///
/// A closed loop not certified by the refinement gets the cheap certificate
/// of [`sign_certifies`], trusted only when the residual is small against
/// the terms themselves (it assumes that `P` solves the CARE), and if that is
/// inconclusive, the sign iteration of the closed loop itself; a candidate
/// that fails falls back to the last certified one. Then the residual must
/// be small by both measures: a residual small by the norm-product bound
/// `rel` but not against the terms actually summed (`rel_terms`) means `P`
/// solves no nearby CARE (with a loose `sign_tol` and no refinement, a `P`
/// that is not even semidefinite reaches `rel` 4e-9 with `rel_terms` 3e-3).
/// Accurate solutions of badly scaled problems reach `rel_terms` of 3e-7 to
/// 1e-6 (`q_and_g_norms_differing_by_1e10`: terms cancelling to eps of the
/// largest), so the bound on it is 1e-4, unless the caller accepts
/// residuals that large anyway.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn certify<T: RealField + Copy, const N: usize, const H: usize>(
    graph: &Graph<T, N, H>,
    r: &mut Refined<T, N>,
    opts: &CareOptions<T>,
    lcfg: &SignCfg<T>,
) -> Result<(), CareError> {
    let solves = r.ev.rel_terms <= sqrt(T::default_epsilon());
    let cheap = solves && sign_certifies(graph, &r.ev.p);
    if !(r.certified || cheap) {
        let mut f = r.ev.ac;
        match lyapunov(&mut f, None, lcfg) {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) if r.last_certified.is_some() => {
                if let Some(prev) = r.last_certified {
                    r.ev = prev;
                    r.steps -= 1;
                }
            }
            Ok(None) => return Err(CareError::NotStabilizable),
            Err(e) => return Err(lyapunov_failure(e, opts)),
        }
    }
    let terms_max = opts.max_residual.max(c(1e-4));
    if !(r.ev.rel <= opts.max_residual && r.ev.rel_terms <= terms_max) {
        return Err(CareError::Inaccurate);
    }
    Ok(())
}

/// `K = pi L^-T (W' (P / pi))` with `pi` a power of two near `||P||`, or
/// [`CareError::NumericalOverflow`] if `P`, `K` or the residual is not
/// finite.
///
/// The intermediate `W'P` can underflow or overflow where `K` itself is in
/// range (`B = R = 1.5e-290` and `P = 6.7e-293` give `W'P = 1e-438`, which
/// flushes to zero, for `K = 6.7e-293`), while `L^-T W' X` is of the size
/// of `R^-1 B'`.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn gain_of<T: RealField + Copy, const N: usize>(
    data: &Data<T, N>,
    ev: &Eval<T, N>,
) -> Result<[[T; N]; MMAX], CareError> {
    let pi = power_of_two_near(ev.pn.largest());
    let mut x = ev.p;
    let pi_inv = reciprocal_of_power_of_two(pi);
    divide_all(x.as_flattened_mut(), pi, pi_inv);
    let mut k = data.gain.gain(&data.gain.wtp(&x));
    for v in k.iter_mut().flatten() {
        *v *= pi;
    }
    if !all_finite(ev.p.as_flattened())
        || !all_finite(k[..data.gain.m].as_flattened())
        || !ev.rel.is_finite()
    {
        return Err(CareError::NumericalOverflow);
    }
    Ok(k)
}

/// Writes the block's `P` and `K` into the whole problem's (column-major).
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn scatter<T: RealField + Copy, const N: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    p: &[[T; N]; N],
    k: &[[T; N]; MMAX],
    out: &mut Sink<'_, T>,
) {
    let st = &idx.states[..N];
    let inp = &idx.inputs[..idx.m.min(MMAX)];
    let (sn, sm) = (src.n, src.m);
    for (x, &i) in st.iter().enumerate() {
        for (y, &j) in st.iter().enumerate() {
            out.p[j * sn + i] = p[x][y];
        }
    }
    for (x, &kk) in inp.iter().enumerate() {
        for (y, &j) in st.iter().enumerate() {
            out.k[j * sm + kk] = k[x][y];
        }
    }
}
