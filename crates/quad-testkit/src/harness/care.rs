//! The `care` target: quad-control's CARE solver on arbitrary matrices and
//! options, its answers checked independently of its own bookkeeping.
//!
//! The contract checked: no panic; an `Ok` solution is finite, symmetric,
//! within the residual it was asked for, and (for an accurate one) positive
//! semidefinite, solving the Riccati and gain equations and making the
//! closed loop Hurwitz; an `Err` names a non-finite input as such.

// `!(x <= tol)` is how these checks treat NaN as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::decode::Bytes;
use super::model::{all_finite, message};
use nalgebra::linalg::Schur;
use nalgebra::{DMatrix, DVector, SMatrix};
use quad_control::care::{self, CareError, CareOptions, SignScaling};

fn fro<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// One CARE problem.
#[derive(Clone, Copy, Debug)]
pub struct CareCase<const N: usize, const M: usize> {
    /// State matrix.
    pub a: SMatrix<f64, N, N>,
    /// Input matrix.
    pub b: SMatrix<f64, N, M>,
    /// State weight.
    pub q: SMatrix<f64, N, N>,
    /// Input weight.
    pub r: SMatrix<f64, M, M>,
    /// Options.
    pub opts: CareOptions<f64>,
}

fn matrix<const R: usize, const C: usize>(
    b: &mut Bytes,
    mut f: impl FnMut(&mut Bytes) -> f64,
) -> SMatrix<f64, R, C> {
    let mut m = SMatrix::<f64, R, C>::zeros();
    for x in m.iter_mut() {
        *x = f(b);
    }
    m
}

impl<const N: usize, const M: usize> CareCase<N, M> {
    /// Decodes a problem. Mode 0 takes every entry as it comes (mostly
    /// asymmetric or indefinite weights: the precondition checks); the
    /// others build `Q = L L'` and `R = S S' + d I` so that the solver's
    /// iterations are reached, with entries of moderate size (sometimes any
    /// size, so that scaling and overflow are reached too) and sparse
    /// patterns (for the decoupling).
    pub fn decode(b: &mut Bytes) -> Self {
        let mode = b.byte() % 4;
        let entry = |b: &mut Bytes| -> f64 {
            match mode {
                0 => b.any(),
                1 => b.near(0.0, 4.0),
                2 => {
                    if b.choose(3) == 0 {
                        b.near(1.0, 4.0)
                    } else {
                        0.0
                    }
                }
                _ => b.around(1.0),
            }
        };
        let a = matrix::<N, N>(b, entry);
        let bm = matrix::<N, M>(b, entry);
        let (q, r) = if mode == 0 {
            (matrix::<N, N>(b, entry), matrix::<M, M>(b, entry))
        } else {
            let l = matrix::<N, N>(b, entry);
            let s = matrix::<M, M>(b, entry);
            let d = b.around(1e-2);
            (
                l * l.transpose(),
                s * s.transpose() + SMatrix::<f64, M, M>::identity() * d,
            )
        };
        let mut opts = CareOptions::default();
        if b.byte() % 4 == 3 {
            opts.max_sign_iterations = b.count(40, 64);
            opts.sign_tol = b.around(opts.sign_tol);
            opts.scaling = [
                SignScaling::Determinant,
                SignScaling::Frobenius,
                SignScaling::None,
            ][b.choose(3)];
            opts.balance = !b.flag();
            opts.decouple = !b.flag();
            opts.max_refinement_steps = b.count(4, 8);
            opts.max_lyapunov_iterations = b.count(40, 64);
            opts.lyapunov_tol = b.around(opts.lyapunov_tol);
            opts.residual_target = b.around(opts.residual_target);
            opts.max_residual = b.around(opts.max_residual);
            opts.symmetry_tol = b.around(opts.symmetry_tol);
        }
        Self {
            a,
            b: bm,
            q,
            r,
            opts,
        }
    }
}

/// Largest relative error of the Riccati identities this harness accepts
/// when recomputing them independently of the solver: the solver's own test
/// is `sqrt(eps)` = 1.5e-8 on a differently normalized residual.
pub const CARE_RECHECK_TOL: f64 = 1e-6;

/// Solves the case and checks the solution or the error.
///
/// `Ok` => `P` and `K` finite, `P` symmetric; unless `max_residual` was
/// loosened, also positive semidefinite when `Q >= 0` (the solver takes
/// any symmetric `Q`), the reported residual within `max_residual`, and
/// independently of the solver's own bookkeeping `A'P + PA - PGP + Q = 0`
/// (`G = B R^-1 B'`) and `R K = B'P` to [`CARE_RECHECK_TOL`] relative. `Err` => a non-finite
/// input is reported as such.
pub fn check_care<const N: usize, const M: usize>(
    c: &CareCase<N, M>,
) -> Option<SMatrix<f64, N, N>> {
    let finite = all_finite(&c.a) && all_finite(&c.b) && all_finite(&c.q) && all_finite(&c.r);
    let sol = match care::solve(&c.a, &c.b, &c.q, &c.r, &c.opts) {
        Ok(s) => s,
        Err(e) => {
            // Options are checked before the matrices.
            if !finite && !matches!(e, CareError::InvalidOption(_)) {
                assert!(
                    matches!(e, CareError::NonFiniteInput(_)),
                    "non-finite input reported as {e:?}"
                );
            }
            message(&e);
            return None;
        }
    };
    assert!(finite, "care::solve accepted non-finite input");
    let (p, k) = (sol.p, sol.k);
    assert!(
        all_finite(&p) && all_finite(&k) && sol.residual.is_finite(),
        "non-finite solution {sol:?}"
    );
    // A negative or NaN tolerance is refused as `InvalidOption`, so an
    // accepted solution always meets the documented "above it, Inaccurate".
    assert!(
        sol.residual <= c.opts.max_residual,
        "residual {} above max_residual {}",
        sol.residual,
        c.opts.max_residual
    );
    let pmax = p.amax();
    assert!(
        (p - p.transpose()).amax() <= 1e-12 * pmax,
        "P is not symmetric: {p}"
    );
    // With a looser `max_residual` than the default the caller accepts an
    // inaccurate P; the checks below hold for an accurate one.
    if !(c.opts.max_residual <= CareOptions::<f64>::default().max_residual) {
        return Some(p);
    }
    // Every check below is made on matrices split into a power of two and
    // a part of unit size (`Split`), and each equation is divided by the
    // power of two of its largest term: the data may span the whole range
    // of f64, and products such as ||G|| ||P||^2 or B K overflow where the
    // solution is fine (regress-care-huge-closed-loop: A of 1.5e307, P of
    // 6e307, closed-loop eigenvalues -1.5e307, relative residual 1.1e-17 in
    // 50-digit arithmetic; unsplit, F = A - B K had infinite entries).
    let (sa, sb, sq, sr) = (
        Split::of(&c.a),
        Split::of(&c.b),
        Split::of(&((c.q + c.q.transpose()) * 0.5)),
        Split::of_even(&((c.r + c.r.transpose()) * 0.5)),
    );
    let (sp, sk) = (Split::of(&p), Split::of(&k));
    // Relative accuracy is only checked for solutions in the normal range
    // of f64: a subnormal entry of P or K carries fewer than 53 bits (the
    // fuzzer finds Q = 1e-320 with P = 3e-321), and a K whose exact value
    // lies below it rounds to zero (B of 1.8e-127, P of 3e-251: K of
    // 5e-378 returned as 0).
    let normal_results = !has_subnormal(&p) && !has_subnormal(&k);
    let k_representable = sb.e + sp.e - sr.e >= f64::MIN_EXP;
    // The closed loop A - B K is Hurwitz: the solver documents that it
    // certifies this in every case. The eigenvalues of a non-normal F are
    // computed with an error of order eps ||F|| (more for defective ones),
    // hence the margin. F / 2^d, d the larger of the two terms' exponents.
    let d = sa.e.max(sb.e + sk.e);
    let f = sa.m * pow2(sa.e - d) - sb.m * sk.m * pow2(sb.e + sk.e - d);
    let fnorm = fro(&f);
    let margin_c = 1e-9 * fnorm;
    let alpha = match closed_loop_abscissa(&f, margin_c) {
        // `AtMost(b)`: an upper bound, below `margin_c`; used below as
        // `alpha` it overstates the conditioning estimate, which only
        // loosens the PSD check.
        Abscissa::Computed(a) | Abscissa::AtMost(a) => Some(a),
        // Proved unstable beyond the margin: reported as an abscissa of
        // +inf by the assertion below.
        Abscissa::Above => Some(f64::INFINITY),
        // Neither the Schur form nor the Lyapunov test could tell: the
        // stability assertion is skipped, since it could only report the
        // test's failure, not the solver's; with `alpha` NaN the PSD check
        // below is skipped too (no conditioning estimate), while the
        // Riccati residual and the gain equation are still checked.
        Abscissa::Unknown => None,
    };
    if let Some(alpha) = alpha {
        assert!(
            alpha <= margin_c,
            "closed loop not Hurwitz: spectral abscissa {alpha:e} 2^{d} (||A - BK|| = {fnorm:e} 2^{d}), P = {p}"
        );
    }
    let alpha = alpha.unwrap_or(f64::NAN);
    // Positive semidefinite: Cholesky of P + delta I. For a Hurwitz F and
    // Q >= 0, P is the Gramian integral of Q + K'RK along e^(F t), exactly
    // PSD. Computed, P carries an error of about eps ||P|| times the
    // conditioning of the closed-loop Lyapunov operator, which is at least
    // ||F|| / |alpha| and far more when slow modes are nearly defective
    // (the fuzzer finds P indefinite at 1e-4 ||P|| with the residual at
    // eps); a wrong solution is off by order ||P||. So only gross
    // indefiniteness is asserted: beyond 1e-3 ||P||, or beyond the
    // |alpha|-based estimate when that is larger. The estimate is squared:
    // for a cluster of slow, nearly defective closed-loop modes the
    // Lyapunov operator's conditioning grows like (||F|| / |alpha|)^2, not
    // linearly (regress-care-near-defective: closed-loop eigenvalues -3e-6
    // and -1.6e-4 against ||F|| = 11, with (A, B) numerically
    // uncontrollable there; quad-control and scipy both return solutions
    // with relative residual 1e-16 that differ by an indefinite 0.05, and
    // the PSD projection of either has residual 1e-3, so at this precision
    // the CARE has no better-determined answer).
    let cond = if alpha < 0.0 {
        fnorm / -alpha
    } else {
        f64::INFINITY
    };
    let margin = (1e3 * f64::EPSILON * cond * cond).max(1e-3);
    // The Gramian argument needs Q >= 0: the solver takes any symmetric Q
    // (issue 21), and with an indefinite one P may be indefinite too.
    let q_psd = {
        let qs = sq.m;
        (qs + SMatrix::<f64, N, N>::identity() * (1e-12 * qs.amax() + f64::MIN_POSITIVE))
            .cholesky()
            .is_some()
    };
    if q_psd && margin < 1e-2 {
        let delta = margin * sp.m.amax() + f64::MIN_POSITIVE;
        assert!(
            (sp.m + SMatrix::<f64, N, N>::identity() * delta)
                .cholesky()
                .is_some(),
            "P is not positive semidefinite (margin {margin:e}): {p}"
        );
    }
    // The residual recomputed here, normalized as the solver documents
    // (CareSolution::residual): the usual backward-error measure. A
    // normalization without `||G|| ||P||^2` would flag ill-conditioned
    // problems whose large P is almost orthogonal to B; that is
    // cancellation, not a wrong solution. G = B X with X = R^-1 B' by
    // iterative refinement (`solve_refined`): the solver accepts an R of
    // condition number up to 1 / (16 m eps), where a working-precision
    // R^-1 would be off by a relative 1e-2 and the check could not confirm
    // an accurate answer (regress-care-ill-conditioned-r-unconfirmed).
    // With R = 2^er R~, G = 2^(2 eb - er) B~ R~^-1 B~'.
    let x_r = solve_refined(&sr.m, &sb.m.transpose());
    if let Some(x_r) = x_r.filter(|_| normal_results) {
        let g = sb.m * x_r;
        let g = (g + g.transpose()) * 0.5;
        let eg = 2 * sb.e - sr.e;
        // Term exponents: A'P + PA, P G P, Q.
        let (el, eq2, eq) = (sa.e + sp.e, 2 * sp.e + eg, sq.e);
        let d = el.max(eq2).max(eq);
        let (cl, cg, cq) = (pow2(el - d), pow2(eq2 - d), pow2(eq - d));
        let x = sp.m;
        let res = (sa.m.transpose() * x + x * sa.m) * cl - x * g * x * cg + sq.m * cq;
        let scale =
            fro(&sq.m) * cq + 2.0 * fro(&sa.m) * fro(&x) * cl + fro(&g) * fro(&x) * fro(&x) * cg;
        let rel = fro(&res) / scale;
        if all_finite(&g) && rel.is_finite() && scale.is_finite() && scale > 0.0 {
            assert!(
                rel <= CARE_RECHECK_TOL,
                "Riccati residual {rel:e} (solver reports {:e})",
                sol.residual
            );
        }
    }
    // R K = B'P, divided by the larger term's power of two.
    let (ek, eb) = (sr.e + sk.e, sb.e + sp.e);
    let d = ek.max(eb);
    let (ck, cb) = (pow2(ek - d), pow2(eb - d));
    let gain = sr.m * sk.m * ck - sb.m.transpose() * sp.m * cb;
    let gscale = fro(&sr.m) * fro(&sk.m) * ck + fro(&sb.m) * fro(&sp.m) * cb;
    if normal_results && k_representable && gscale.is_finite() && gscale > 0.0 {
        let rel = fro(&gain) / gscale;
        assert!(
            rel <= CARE_RECHECK_TOL || !all_finite(&gain),
            "gain equation R K = B'P off by {rel:e}"
        );
    }
    Some(p)
}

/// `R^-1 Y` for a symmetric positive definite `R`: Cholesky, then
/// iterative refinement with the residual `Y - R X` accumulated in
/// double-word arithmetic (each product split exactly by a fused
/// multiply-add, each sum by TwoSum: Ogita, Rump and Oishi, "Accurate sum
/// and dot product", SIAM J. Sci. Comput. 26(6), 2005). With the residual
/// that accurate, each step gains `-log10(kappa(R) eps)` digits until `X`
/// is correct to working precision (Higham, "Accuracy and Stability of
/// Numerical Algorithms", 2002, ch. 12), for `kappa(R)` well below
/// `1 / eps`: 8 steps reach it from `kappa(R) eps = 1/4`. `None` when the
/// factorization fails.
fn solve_refined<const M: usize, const C: usize>(
    r: &SMatrix<f64, M, M>,
    y: &SMatrix<f64, M, C>,
) -> Option<SMatrix<f64, M, C>> {
    let ch = r.cholesky()?;
    let mut x = ch.solve(y);
    for _ in 0..8 {
        let res = SMatrix::<f64, M, C>::from_fn(|i, j| {
            let (mut s, mut comp) = (y[(i, j)], 0.0);
            for k in 0..M {
                let p = -r[(i, k)] * x[(k, j)];
                let e = (-r[(i, k)]).mul_add(x[(k, j)], -p);
                let t = s + p;
                let z = t - s;
                comp += (s - (t - z)) + (p - z) + e;
                s = t;
            }
            s + comp
        });
        x += ch.solve(&res);
    }
    Some(x)
}

/// Whether a nonzero entry of `m` is subnormal.
fn has_subnormal<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().any(|x| x.is_subnormal())
}

/// `2^e`, exactly, for any integer exponent: 0 below the subnormal range
/// and infinity above the top.
fn pow2(e: i32) -> f64 {
    // Two factors, each in the normal range, so that exponents down to
    // -2044 still reach the subnormals.
    let e = e.clamp(-2 * 1100, 2 * 1100);
    let half = e / 2;
    let one = |k: i32| f64::from_bits(((k.clamp(-1022, 1023) + 1023) as u64) << 52);
    one(half) * one(e - half)
}

/// Exponent of the zero matrix: far below any other, so that a zero term
/// never decides which term of an equation is the largest.
const ZERO_EXPONENT: i32 = -100_000;

/// A matrix as `2^e m` with `max |m_ij|` in `[1, 2)` (`m = 0`,
/// `e = ZERO_EXPONENT` for the zero matrix). Exact: only exponents change
/// (subnormal entries far below the largest one may lose bits, which no
/// check here can see).
struct Split<const R: usize, const C: usize> {
    m: SMatrix<f64, R, C>,
    e: i32,
}

impl<const R: usize, const C: usize> Split<R, C> {
    fn of(x: &SMatrix<f64, R, C>) -> Self {
        Self::with(x, false)
    }

    /// With an even exponent (`max |m_ij|` in `[1, 4)`), so that the
    /// square root of `2^e` is a power of two.
    fn of_even(x: &SMatrix<f64, R, C>) -> Self {
        Self::with(x, true)
    }

    fn with(x: &SMatrix<f64, R, C>, even: bool) -> Self {
        let amax = x.amax();
        if !(amax > 0.0 && amax.is_finite()) {
            return Split {
                m: *x,
                e: ZERO_EXPONENT,
            };
        }
        // floor(log2 amax) from the exponent bits (after lifting a
        // subnormal into the normal range).
        let (v, lift) = if amax < f64::MIN_POSITIVE {
            (amax * pow2(64), 64)
        } else {
            (amax, 0)
        };
        let mut e = ((v.to_bits() >> 52) & 0x7ff) as i32 - 1023 - lift;
        if even && e % 2 != 0 {
            e -= 1;
        }
        // 2^-e in two factors: for a subnormal amax, 2^-e itself overflows.
        let h = -e / 2;
        Split {
            m: x * pow2(h) * pow2(-e - h),
            e,
        }
    }
}

/// What is known of the spectral abscissa `alpha(F)` (the largest real
/// part of an eigenvalue of `F`), from [`closed_loop_abscissa`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Abscissa {
    /// The Schur form converged: `alpha(F)` itself, to the QR iteration's
    /// backward error (NaN for a non-finite `F`).
    Computed(f64),
    /// The Schur form stalled, and the Lyapunov test (see
    /// [`closed_loop_abscissa`]) proved `alpha(F) <=` this bound, which is
    /// below the shift `c`.
    AtMost(f64),
    /// The Schur form stalled, and the Lyapunov test proved an eigenvalue
    /// of `F` with real part above the shift `c`.
    Above,
    /// The Schur form stalled and the Lyapunov test was inconclusive
    /// (singular or inaccurate Kronecker solve, `X` neither clearly
    /// definite nor clearly indefinite).
    Unknown,
}

/// The largest real part of the eigenvalues of `f` (`N <= 12`): the Schur
/// form when it converges, else a bound from the Lyapunov test at shift 0
/// ([`closed_loop_abscissa`]): an upper bound below 0 when `f` is proved
/// Hurwitz, `+inf` when it is proved not to be, NaN when neither; so
/// `spectral_abscissa(f) < 0.0` is true only for a Hurwitz `f`.
pub fn spectral_abscissa<const N: usize>(f: &SMatrix<f64, N, N>) -> f64 {
    match closed_loop_abscissa(f, 0.0) {
        Abscissa::Computed(a) | Abscissa::AtMost(a) => a,
        Abscissa::Above => f64::INFINITY,
        Abscissa::Unknown => f64::NAN,
    }
}

/// The spectral abscissa of `f` (`N <= 12`), or, where nalgebra's Schur
/// iteration stalls on every try, whether it lies below the shift `c >= 0`
/// (the margin the caller allows) by the Lyapunov test: `F - c I` is
/// Hurwitz if and only if `(F - c I)' X + X (F - c I) = -I` has a
/// symmetric positive definite solution (Zhou, Doyle and Glover, "Robust
/// and Optimal Control", 1996, Lemmas 3.18 and 3.19), solved as a
/// Kronecker system and verified by its residual and a Cholesky
/// factorization (the private `lyapunov_shifted` states the argument).
///
/// The Schur form is computed on a 12 x 12 matrix with `f / s` in its
/// leading block (`s = max |f_ij|`) and `-(1 + ||f / s||)` on the rest of
/// the diagonal, below every eigenvalue of `f / s`, then scaled back by `s`
/// (nalgebra's eigenvalue routines need a size known as a type). The scaling is exact in binary floating
/// point up to the rounding of the division, and it matters: the QR
/// iteration deflates against `eps` times the size of the whole matrix, so
/// with an unscaled `f` of size 1e-85 beside a fill of -1 every subdiagonal
/// entry of `f` counted as zero and its diagonal was read as its
/// eigenvalues (fuzz/corpus/care/regress-care-tiny-scale: abscissa
/// +1.5e-85 reported for a closed loop whose eigenvalues are -3.1e-87 and
/// -1.2e-87).
pub fn closed_loop_abscissa<const N: usize>(f: &SMatrix<f64, N, N>, c: f64) -> Abscissa {
    let s = f.amax();
    let s = if s > 0.0 && s.is_finite() { s } else { 1.0 };
    let g = balanced(&(f / s));
    let fill = -(1.0 + fro(&g));
    let m = SMatrix::<f64, 12, 12>::from_fn(|i, j| {
        if i < N && j < N {
            g[(i, j)]
        } else if i == j {
            fill
        } else {
            0.0
        }
    });
    if !all_finite(&m) {
        return Abscissa::Computed(f64::NAN);
    }
    // nalgebra's `complex_eigenvalues` iterates without a cap and never
    // returns on some matrices (a NaN one hung the fuzzer); capped, with the
    // transpose (same eigenvalues) as a second try. Its QR iteration has no
    // exceptional shifts, and it stalls on some nearly defective clusters
    // from either side (regress-care-qr-stall: a triple eigenvalue at
    // -1.19e-7 beside a pair at -1.1e-3, neither `m` nor its transpose
    // converged in 10,000 steps, nor did other fills or a balanced copy).
    // Then a few Householder similarities `H m H` are tried. Forming one is
    // a backward error of O(eps ||m||), the size of the QR iteration's own,
    // so its eigenvalues are as trustworthy as a converged first try would
    // have been (a nearly defective cluster amplifies either error alike);
    // on that input all seven converge and agree to 2e-15 ||F||, far
    // inside the 1e-9 ||F|| the caller allows. When all of them stall
    // too (regress-care-qr-stall-2: F = -0.5 I plus a strictly upper
    // entry of 0.17 and entries of 1e-16: eigenvalues -0.5 and
    // -0.5 +- 3.8e-9 i by numpy, a nearly defective triple), the Lyapunov
    // test answers what the caller needs.
    let cap = 10_000;
    let schur = Schur::try_new(m, f64::EPSILON, cap)
        .or_else(|| Schur::try_new(m.transpose(), f64::EPSILON, cap))
        .or_else(|| {
            (1..8).find_map(|t| {
                let v = SMatrix::<f64, 12, 1>::from_fn(|i, _| ((i + 1) * t % 7 + 1) as f64);
                let h = SMatrix::<f64, 12, 12>::identity()
                    - v * v.transpose() * (2.0 / v.norm_squared());
                Schur::try_new(h * m * h, f64::EPSILON, cap)
            })
        });
    match schur {
        Some(schur) => Abscissa::Computed(
            s * schur
                .complex_eigenvalues()
                .iter()
                .map(|z| z.re)
                .fold(f64::NEG_INFINITY, f64::max),
        ),
        // `m` is similar to `f / s` (plus the fill, whose eigenvalue
        // `fill` is below `-1`, so below any shift `c / s >= 0`): its
        // eigenvalues are those of `F` divided by `s`.
        None => match lyapunov_shifted(&m, c / s) {
            Some(Lyapunov::Below(b)) => Abscissa::AtMost(s * b),
            Some(Lyapunov::Above) => Abscissa::Above,
            None => Abscissa::Unknown,
        },
    }
}

/// The Lyapunov test's verdict ([`lyapunov_shifted`]).
enum Lyapunov {
    /// Every eigenvalue has real part at most this bound (`< c`).
    Below(f64),
    /// Some eigenvalue has real part above `c`.
    Above,
}

/// Whether every eigenvalue of `m` has real part below `c`, decided
/// without eigenvalues: `M = m - c I` is Hurwitz if and only if the
/// Lyapunov equation
///
/// `M' X + X M = -I`
///
/// has a symmetric positive definite solution (the Lyapunov stability
/// theorem: Zhou, Doyle and Glover, "Robust and Optimal Control", 1996,
/// Lemmas 3.18 and 3.19). Solved as the 144 x 144 Kronecker system
/// `(I (x) M' + M' (x) I) vec(X) = -vec(I)` by LU with partial pivoting.
///
/// The verdict does not trust the solve: with `Xs` the symmetric part of
/// the computed `X`, the residual `E = M' Xs + Xs M + I` is formed directly
/// and the test is conclusive only if `||E||_F` (plus a bound on its own
/// rounding) is at most 1/2. Then `M' Xs + Xs M = -(I - E)` with
/// `I - E > 0`, exactly, and
/// - `Xs > 0` (Cholesky of `Xs - delta I`) proves `M` Hurwitz (the lemma);
///   moreover for a unit eigenvector `v`, `M v = lambda v`,
///   `2 Re(lambda) v* Xs v = -v* (I - E) v <= -1/2`, so
///   `Re(lambda) <= -1 / (4 ||Xs||_F)`: the bound returned is
///   `c - 1 / (4 ||Xs||_F)`;
/// - `Xs` with a negative eigenvalue (Cholesky of `Xs + delta I` fails)
///   proves an eigenvalue of `M` with positive real part (the inertia
///   theorem: Ostrowski and Schneider, "Some theorems on the inertia of
///   general matrices", J. Math. Anal. Appl. 4, 1962: `M` has as many
///   eigenvalues in the open left half plane as `Xs` has positive ones).
///
/// `delta = 64 n eps ||Xs||_F` covers Cholesky's own backward error.
/// `None`: singular system, residual too large, or `Xs` within `delta` of
/// singular: inconclusive.
fn lyapunov_shifted(m: &SMatrix<f64, 12, 12>, c: f64) -> Option<Lyapunov> {
    const N: usize = 12;
    let mm = m - SMatrix::<f64, N, N>::identity() * c;
    // vec(M' X) = (I (x) M') vec(X), vec(X M) = (M' (x) I) vec(X),
    // column-major: row i + N j, column k + N l.
    let k = DMatrix::<f64>::from_fn(N * N, N * N, |r, col| {
        let (i, j, k, l) = (r % N, r / N, col % N, col / N);
        let mut v = 0.0;
        if j == l {
            v += mm[(k, i)];
        }
        if i == k {
            v += mm[(l, j)];
        }
        v
    });
    let rhs = DVector::<f64>::from_fn(N * N, |r, _| if r % N == r / N { -1.0 } else { 0.0 });
    let x = k.lu().solve(&rhs)?;
    let x = SMatrix::<f64, N, N>::from_fn(|i, j| x[i + N * j]);
    let xs = (x + x.transpose()) * 0.5;
    let xn = fro(&xs);
    if !(xn.is_finite() && xn > 0.0) {
        return None;
    }
    let e = mm.transpose() * xs + xs * mm + SMatrix::<f64, N, N>::identity();
    // Rounding of the products: at most 2 n eps ||M|| ||Xs|| per entry
    // (Higham, "Accuracy and Stability of Numerical Algorithms", 2002,
    // section 3.5), counted generously.
    let rounding = 4.0 * (N as f64) * f64::EPSILON * fro(&mm) * xn * (N as f64);
    if !(fro(&e) + rounding <= 0.5) {
        return None;
    }
    let delta = 64.0 * (N as f64) * f64::EPSILON * xn;
    let id = SMatrix::<f64, N, N>::identity();
    if (xs - id * delta).cholesky().is_some() {
        Some(Lyapunov::Below(c - 0.25 / xn))
    } else if (xs + id * delta).cholesky().is_none() {
        Some(Lyapunov::Above)
    } else {
        None
    }
}

/// `D^-1 g D` for a diagonal `D` of powers of two (an exact similarity)
/// that makes the off-diagonal norms of each row and column alike:
/// Parlett and Reinsch's balancing ("Balancing a matrix for calculation of
/// eigenvalues and eigenvectors", Numer. Math. 13, 1969), the step LAPACK's
/// `dgeev` takes first. The QR iteration's backward error is `eps` times
/// the norm of the matrix it runs on; for a badly scaled closed loop
/// (fuzz/corpus/care/regress-marginal-closed-loop: gains of 3e9 against
/// dynamics of 1e2, `||F||` = 4.6e7) the unbalanced error moved the
/// slowest pair, at -0.081, to +0.077, while the balanced matrix gives
/// -0.081 as LAPACK does.
fn balanced<const N: usize>(g: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let mut g = *g;
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..N {
            let off = |v: &mut dyn Iterator<Item = f64>| v.map(f64::abs).sum::<f64>();
            let c = off(&mut (0..N).filter(|&j| j != i).map(|j| g[(j, i)]));
            let r = off(&mut (0..N).filter(|&j| j != i).map(|j| g[(i, j)]));
            if !(c > 0.0 && r > 0.0 && c.is_finite() && r.is_finite()) {
                continue;
            }
            let (mut f, mut cf, mut rf) = (1.0, c, r);
            for _ in 0..1000 {
                if cf < 0.5 * rf {
                    (f, cf, rf) = (2.0 * f, 2.0 * cf, 0.5 * rf);
                } else if cf >= 2.0 * rf {
                    (f, cf, rf) = (0.5 * f, 0.5 * cf, 2.0 * rf);
                } else {
                    break;
                }
            }
            if cf + rf < 0.95 * (c + r) {
                converged = false;
                for j in 0..N {
                    g[(j, i)] *= f;
                    g[(i, j)] /= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    g
}

/// Decodes and runs one `care` input: sizes (n, m) in (1, 1), (2, 1),
/// (4, 1), (3, 2), (6, 2), (12, 4).
pub fn fuzz_care(data: &[u8]) {
    let mut b = Bytes::new(data);
    match b.byte() % 6 {
        0 => {
            check_care(&CareCase::<1, 1>::decode(&mut b));
        }
        1 => {
            check_care(&CareCase::<2, 1>::decode(&mut b));
        }
        2 => {
            check_care(&CareCase::<4, 1>::decode(&mut b));
        }
        3 => {
            check_care(&CareCase::<3, 2>::decode(&mut b));
        }
        4 => {
            check_care(&CareCase::<6, 2>::decode(&mut b));
        }
        _ => {
            check_care(&CareCase::<12, 4>::decode(&mut b));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GIVEN the closed loop of fuzz/corpus/care/regress-care-qr-stall-2
    /// (a triple eigenvalue at -0.5 split by about 3e-6, on which all nine
    /// Schur tries stall) WHEN its abscissa is asked for at the caller's
    /// margin THEN the Lyapunov fallback proves it below the margin, with
    /// a bound below 0 (not `Unknown`, which would skip the check).
    #[test]
    fn stalled_schur_is_answered_by_the_lyapunov_test() {
        let f = SMatrix::<f64, 3, 3>::new(
            -5.000000000000001e-1,
            1.1102230246251565e-16,
            1.6655823031880282e-1,
            -1.1102230246251565e-16,
            -4.9999999999999994e-1,
            -1.6655823031880293e-1,
            -1.2948551696519801e-16,
            -1.2948551696519801e-16,
            -5e-1,
        );
        let c = 1e-9 * fro(&f);
        match closed_loop_abscissa(&f, c) {
            Abscissa::AtMost(b) => assert!(b < 0.0, "bound {b:e}"),
            other => panic!("expected the Lyapunov bound, got {other:?}"),
        }
        assert!(spectral_abscissa(&f) < 0.0);
    }

    /// GIVEN diagonal matrices with known eigenvalues WHEN the Lyapunov
    /// test is run directly THEN it proves a stable one below the shift
    /// (with a bound above its true abscissa), an unstable one above, and
    /// calls an eigenvalue exactly at the shift inconclusive.
    #[test]
    fn lyapunov_test_tells_stable_unstable_and_marginal_apart() {
        let diag = |last: f64| {
            SMatrix::<f64, 12, 12>::from_fn(|i, j| match (i == j, i) {
                (true, 11) => last,
                (true, _) => -2.0 - i as f64,
                _ => 0.0,
            })
        };
        match lyapunov_shifted(&diag(-1.0), 0.0) {
            Some(Lyapunov::Below(b)) => assert!((-1.0..0.0).contains(&b), "bound {b:e}"),
            _ => panic!("stable matrix not proved stable"),
        }
        // A negative shift: every eigenvalue (-1 .. -12) still below it.
        assert!(matches!(
            lyapunov_shifted(&diag(-1.0), -0.5),
            Some(Lyapunov::Below(_))
        ));
        assert!(matches!(
            lyapunov_shifted(&diag(0.5), 0.0),
            Some(Lyapunov::Above)
        ));
        assert!(lyapunov_shifted(&diag(0.0), 0.0).is_none());
    }
}
