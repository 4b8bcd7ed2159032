//! Steps 3-5 of the [`super`] documentation for one block: the balanced
//! Hamiltonian, its sign, and the graph of its stable invariant subspace;
//! and the certificate that the sign gives for the closed loop.

use super::block::Data;
use super::dense::{self, c, norm2, sqrt, symmetrize, Norm};
use super::lstsq::lstsq;
use super::sign::{hamiltonian_sign, SignCfg, SignFail};
use super::{CareError, CareOptions, Stage};
use nalgebra::RealField;

/// The stable invariant subspace of a Hamiltonian as the graph of `P`.
pub(super) struct Graph<T, const N: usize, const H: usize> {
    /// `J sign(H_s)` of the balanced Hamiltonian `H_s`, or where the sign
    /// iteration ended with `m` squarings, `J ((X + I)^(2^m) - I)` for its
    /// last iterate `X` ([`super::sign::SignEnd`]).
    pub(super) z: [[T; H]; H],
    /// The balancing factor `s`.
    pub(super) s: T,
    /// The symplectic state scaling `d` (powers of two; all ones unless
    /// [`state_scaling`] was needed): `z` is that of the Hamiltonian of
    /// `D^-1 A D`, `D^-1 G D^-1`, `D Q D` with `D = diag(d)`.
    pub(super) d: [T; N],
    /// `P = s X`, symmetrized.
    pub(super) p: [[T; N]; N],
    /// Newton steps of the sign iteration.
    pub(super) sign_iterations: u32,
}

impl<T: RealField + Copy, const N: usize, const H: usize> Graph<T, N, H> {
    /// An all-zero graph ([`stable_graph`] fills it).
    pub(super) fn zeroed() -> Self {
        Graph {
            z: [[T::zero(); H]; H],
            s: T::one(),
            d: [T::one(); N],
            p: [[T::zero(); N]; N],
            sign_iterations: 0,
        }
    }
}

/// The sign of the Hamiltonian balanced by `s` and the graph of its stable
/// invariant subspace, into `out`.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn graph_of_stable_subspace<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Blocks<'_, T, N>,
    s: T,
    cfg: &SignCfg<T>,
    out: &mut Graph<T, N, H>,
) -> Result<(), CareError> {
    // With squarings, the extraction must fit the graph to rounding level,
    // else the sign iteration is run again without them.
    let sign_iterations = match sign_and_graph::<T, N, H>(data, s, cfg, &mut out.z, &mut out.p)? {
        Some(steps) => steps,
        None => {
            let plain = SignCfg {
                square: false,
                ..*cfg
            };
            sign_and_graph::<T, N, H>(data, s, &plain, &mut out.z, &mut out.p)?
                .ok_or(CareError::NotStabilizable)?
        }
    };
    // P = s D^-1 X D^-1, exact for powers of two (`d` within 2^+-30, so
    // its reciprocals are exact too).
    let d_inv = data.d.map(|v| T::one() / v);
    for (row, &ri) in out.p.iter_mut().zip(&d_inv) {
        for (v, &rj) in row.iter_mut().zip(&d_inv) {
            *v = *v * s * ri * rj;
        }
    }
    out.s = s;
    out.d = data.d;
    out.sign_iterations = sign_iterations;
    Ok(())
}

/// Largest misfit of the graph extracted after squarings, in units of
/// `eps ||[M, Y]||_F (1 + ||X||_F)` (or `sign_tol^2` of them, if larger). A
/// converged extraction fits to 0.3 to 0.8 of them (numpy model of the
/// solver on random 12 x 4 problems, seeds 0-5, extraction after 2 to 8
/// Newton steps), one squaring short of convergence to 100 or more. Of
/// the 792 squared extractions in the crate's CARE tests, 766 fit within
/// 1, 10 within 16, and 16 did not and were solved again without
/// squarings.
const SQUARED_MISFIT: f64 = 16.0;

/// The sign of the balanced Hamiltonian into `z` and the graph `X` of its
/// stable invariant subspace into `x` (symmetrized, in the balanced and
/// state-scaled coordinates), returning the sign steps taken; `Ok(None)`
/// when the sign iteration ended with squarings and the graph does not fit
/// them to rounding level.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn sign_and_graph<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Blocks<'_, T, N>,
    s: T,
    cfg: &SignCfg<T>,
    z: &mut [[T; H]; H],
    x: &mut [[T; N]; N],
) -> Result<Option<u32>, CareError> {
    let eps = T::default_epsilon();
    // Z = J H = [-Q/s, -A'; -A, sG]; every entry is written.
    let s_inv = reciprocal_of_power_of_two(s);
    for i in 0..N {
        let mut qi = data.q[i];
        divide_all(&mut qi, s, s_inv);
        for j in 0..N {
            z[i][j] = -qi[j];
            z[N + i][N + j] = s * data.g[i][j];
            z[i][N + j] = -data.a[j][i];
            z[N + i][j] = -data.a[i][j];
        }
    }
    let end = hamiltonian_sign::<T, N, H>(z, cfg).map_err(|e| match e {
        SignFail::Singular => CareError::ImaginaryAxisEigenvalue,
        SignFail::NonFinite => CareError::NumericalOverflow,
        SignFail::NoConvergence => CareError::NoConvergence {
            stage: Stage::HamiltonianSign,
            iterations: cfg.max_iter,
        },
    })?;
    let squared = end.squarings > 0;

    // The stable invariant subspace is ker(S + I); if it is the graph of X,
    // (S + I) [I; X] = 0, i.e. [S12; S22 + I] X = -[S11 + I; S21]: 2N
    // equations for N unknowns per column, solved in the least-squares sense
    // (Roberts 1980; Byers 1987; Gardiner & Laub 1986). With S = -J Z:
    // S11 = -Z21, S12 = -Z22, S21 = Z11, S22 = Z12. After squarings, S + I
    // is a power of the last iterate plus I, with the same kernel.
    // By rows, [M, Y]: row i < N is [-Z22 row i, Z21 row i - e_i], row
    // N + i is [Z12 row i + e_i, -Z11 row i].
    let mut rows = [[T::zero(); H]; H];
    for i in 0..N {
        for j in 0..N {
            let id = if i == j { T::one() } else { T::zero() };
            rows[i][j] = -z[N + i][N + j];
            rows[i][N + j] = z[N + i][j] - id;
            rows[N + i][j] = z[i][N + j] + id;
            rows[N + i][N + j] = -z[i][j];
        }
    }
    let s_norm = sqrt(norm2(&rows));
    let Some(ls_res) = lstsq::<T, H, N>(&mut rows, x, s_norm * eps * c(H as f64)) else {
        return if squared {
            Ok(None)
        } else {
            Err(CareError::NotStabilizable)
        };
    };
    // A graph basis fits the null space as well as S is known (to rounding
    // level, or to the square of a loose sign_tol); a misfit of order one
    // means there is no graph basis. The decisive test is the closed-loop
    // certificate of the caller.
    let scale = s_norm * (T::one() + sqrt(norm2(x)));
    // What the Newton steps would have reached instead: rounding level, or
    // the square of a loose sign_tol.
    let fit = (c::<T>(SQUARED_MISFIT) * eps).max(cfg.tol * cfg.tol);
    if squared && !(ls_res <= fit * scale) {
        return Ok(None);
    }
    if !(ls_res <= c::<T>(1e-2) * scale) {
        return Err(CareError::NotStabilizable);
    }
    symmetrize(x);
    Ok(Some(end.steps + end.squarings))
}

/// The balancing factors of step 3 of the [`super`] documentation: the
/// balanced `s = sqrt(||Q|| / ||G||)` and the minimum-energy
/// `s = (||A|| + sqrt(||A||^2 + ||Q|| ||G||)) / ||G||`, both as powers of two
/// (1 and 1 without balancing or without `G`).
///
/// With `P = s X` the CARE becomes `A'X + XA - X (sG) X + Q/s = 0`, a
/// similarity of the Hamiltonian by `diag(I, s I)`: the same eigenvalues and
/// the same solution up to the factor, but different rounding. The balanced
/// `s` gives both constant blocks of the Hamiltonian the same norm, so that
/// neither is lost in rounding against the other. When `||Q|| ||G||` is far
/// below `||A||^2`, though, both blocks are lost against `A`, `P` is of the
/// size `||A|| / ||G||` of the minimum-energy solution, decades above `s`,
/// and `X = P / s` is so large that the graph `[I; X]` of the stable
/// subspace is nearly vertical: the least-squares extraction sees a
/// numerically rank-deficient system and calls the pair unstabilizable (with
/// `Q` 1e-87 times `A` and `G`, `X` reaches 1e47). The scalar CARE
/// `2aP - gP^2 + q = 0` has `P = (a + sqrt(a^2 + gq)) / g`, hence the second
/// candidate. It is not the first choice because `||A||` overstates the
/// unstable eigenvalues `a` stands for when `A` is far from normal (the
/// nilpotent chains of a hover linearization): there it makes `Q/s`
/// negligible where the balanced scaling works. Powers of two (from the
/// exponent bits; they need not be the nearest ones) keep the scaling exact.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn balancing_factors<T: RealField + Copy, const N: usize>(
    data: &Blocks<'_, T, N>,
    opts: &CareOptions<T>,
) -> (T, T) {
    if !(opts.balance && data.ng > T::zero()) {
        return (T::one(), T::one());
    }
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
}

/// The graph of the stable subspace, into `out`: under the balanced factor, or, when
/// that finds no graph and the minimum-energy factor differs from it by
/// more than `2^10`, under the minimum-energy one ([`balancing_factors`]).
/// If the second attempt fails too, the first answer
/// ([`CareError::NotStabilizable`]) stands. Either way the closed-loop
/// certificate decides.
///
/// When the sign iteration finds an iterate singular to working precision
/// ([`CareError::ImaginaryAxisEigenvalue`]) and balancing is on, the
/// attempt is repeated once on the problem scaled by the symplectic state
/// scaling of [`state_scaling`], if that is not the identity. The scaling
/// is a similarity of the Hamiltonian by `diag(D, D^-1)`: it moves no
/// eigenvalue, so a Hamiltonian with an eigenvalue on the imaginary axis is
/// refused again, while one that only looked singular because its fast and
/// slow states differ by decades (CAREX 2.7 at `eps = 1e-8`: `J H` of
/// condition number `1e17` before, `2e9` after) is solved. Only the failing
/// path pays for it, so well-scaled problems are solved exactly as before.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn stable_graph<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Data<T, N>,
    opts: &CareOptions<T>,
    out: &mut Graph<T, N, H>,
) -> Result<(), CareError> {
    let plain = Blocks {
        a: &data.a,
        q: &data.q,
        g: &data.g,
        na: data.na,
        nq: data.nq,
        ng: data.ng,
        d: [T::one(); N],
    };
    match graph_of_blocks(&plain, opts, out) {
        Err(CareError::ImaginaryAxisEigenvalue) if opts.balance => {
            state_scaled_graph(data, opts, out)
        }
        r => r,
    }
}

/// The retry of [`stable_graph`] under the state scaling of
/// [`state_scaling`]; kept out of line so that the common path's code is
/// not touched by it.
#[cold]
#[inline(never)]
fn state_scaled_graph<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Data<T, N>,
    opts: &CareOptions<T>,
    out: &mut Graph<T, N, H>,
) -> Result<(), CareError> {
    let d = state_scaling(data);
    if d.iter().all(|&v| v == T::one()) {
        return Err(CareError::ImaginaryAxisEigenvalue);
    }
    let (mut a, mut q, mut g) = (data.a, data.q, data.g);
    for i in 0..N {
        for j in 0..N {
            a[i][j] = a[i][j] * d[j] / d[i];
            q[i][j] = q[i][j] * d[i] * d[j];
            g[i][j] = g[i][j] / d[i] / d[j];
        }
    }
    let scaled = Blocks {
        a: &a,
        q: &q,
        g: &g,
        na: Norm::of(&a),
        nq: Norm::of(&q),
        ng: Norm::of(&g),
        d,
    };
    graph_of_blocks(&scaled, opts, out)
}

/// The blocks of the Hamiltonian a graph is computed from: the block's
/// data, or the data scaled by `D = diag(d)` ([`stable_graph`]).
struct Blocks<'a, T, const N: usize> {
    a: &'a [[T; N]; N],
    q: &'a [[T; N]; N],
    g: &'a [[T; N]; N],
    na: T,
    nq: T,
    ng: T,
    d: [T; N],
}

/// [`stable_graph`] for one set of blocks: balanced, then minimum-energy.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn graph_of_blocks<T: RealField + Copy, const N: usize, const H: usize>(
    data: &Blocks<'_, T, N>,
    opts: &CareOptions<T>,
    out: &mut Graph<T, N, H>,
) -> Result<(), CareError> {
    let (s_balanced, s_minimum) = balancing_factors(data, opts);
    let cfg = SignCfg {
        max_iter: opts.max_sign_iterations,
        tol: opts.sign_tol,
        scaling: opts.scaling,
        square: true,
    };
    let near = s_minimum <= s_balanced * c(1024.0) && s_balanced <= s_minimum * c(1024.0);
    match graph_of_stable_subspace::<T, N, H>(data, s_balanced, &cfg, out) {
        Err(CareError::NotStabilizable) if !near => {
            graph_of_stable_subspace::<T, N, H>(data, s_minimum, &cfg, out)
                .map_err(|_| CareError::NotStabilizable)
        }
        r => r,
    }
}

/// Largest exponent `e` of a state scale `2^e` of [`state_scaling`]
/// (steps that would leave `2^+-30` are not taken): products `d_i d_j`
/// stay within `2^+-60`, far inside the range of `f32`.
const STATE_SCALE_MAX_EXP: i64 = 30;

/// Sweeps of [`state_scaling`].
const STATE_SCALE_SWEEPS: usize = 8;

/// A symplectic diagonal scaling of the states, `x = D x~` with
/// `D = diag(d)`, `d_i` powers of two, that equilibrates the Hamiltonian.
///
/// The scaled problem has `A~ = D^-1 A D`, `G~ = D^-1 G D^-1`,
/// `Q~ = D Q D` and solution `P~ = D P D`; its Hamiltonian is
/// `diag(D^-1, D) H diag(D, D^-1)`, a symplectic similarity (Benner 2000,
/// "Symplectic balancing of Hamiltonian matrices", SIAM J. Sci. Comput.
/// 22(5)), exact in floating point for powers of two. State `i` is scaled
/// as in the balancing of Parlett & Reinsch (1969): multiplying `d_i` by
/// `f` divides the off-diagonal row `i` of `A` and row `i` of `G` (the sum
/// `r` of their magnitudes) by `f` and multiplies the off-diagonal column
/// `i` of `A` and column `i` of `Q` (the sum `c`) by `f`, so
/// `f ~ sqrt(r / c)` equalizes them; a step is taken when it lowers
/// `r + c` by at least 5 %. Bounded by [`STATE_SCALE_SWEEPS`] sweeps and
/// [`STATE_SCALE_MAX_EXP`].
fn state_scaling<T: RealField + Copy, const N: usize>(data: &Data<T, N>) -> [T; N] {
    let top = dense::exp2_int(STATE_SCALE_MAX_EXP).map_or(T::one(), c::<T>);
    let mut d = [T::one(); N];
    for _ in 0..STATE_SCALE_SWEEPS {
        let mut changed = false;
        for i in 0..N {
            let (mut r, mut cs) = (T::zero(), T::zero());
            for j in 0..N {
                // Entries of the currently scaled problem.
                let (di, dj) = (d[i], d[j]);
                if j != i {
                    r += dense::abs(data.a[i][j]) * dj / di;
                    cs += dense::abs(data.a[j][i]) * di / dj;
                }
                r += dense::abs(data.g[i][j]) / di / dj;
                cs += dense::abs(data.q[j][i]) * di * dj;
            }
            if !(r > T::zero() && cs > T::zero() && (r / cs).is_finite()) {
                continue;
            }
            let f = power_of_two_near(sqrt(r / cs));
            let nd = d[i] * f;
            if f == T::one()
                || !(r / f + cs * f < c::<T>(0.95) * (r + cs))
                || !(nd <= top && nd * top >= T::one())
            {
                continue;
            }
            d[i] = nd;
            changed = true;
        }
        if !changed {
            break;
        }
    }
    d
}

/// Whether `sign(H)` certifies that `F = A - G P` is Hurwitz.
///
/// When `P` solves the CARE, `H [I; X] = [I; X] F` for the balanced and
/// state-scaled `X = D P D / s` and `F = D^-1 (A - G P) D` (`D` the state
/// scaling of the graph, a similarity that leaves the test's verdict on
/// `A - G P` unchanged), hence `sign(H) [I; X] = [I; X] sign(F)` and
/// `sign(F) + I = S11 + I + S12 X`, which with `S = -J Z` is
/// `I - Z21 - Z22 X`. `sign(F) + I` is zero for a Hurwitz `F` and has an
/// eigenvalue 2 otherwise; so a norm below 1/2 certifies `F`, with a wide
/// margin for the rounding errors in `S` and `P` (a tiny residual makes `P`
/// the exact solution of a nearby CARE). After `m` squarings, `S + I` is
/// `(X + I)^(2^m)` for the last iterate `X`, and the same expression is
/// `(F_X + I)^(2^m)`, with `F_X` the iterate restricted to the graph, whose
/// eigenvalues are those of `sign(F)` to the iterate's accuracy: zero for a
/// Hurwitz `F`, an eigenvalue near `2^(2^m)` otherwise, so the test and its
/// margin stand. This costs one `N x N` product,
/// instead of a sign iteration of `F`.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn sign_certifies<T: RealField + Copy, const N: usize, const H: usize>(
    graph: &Graph<T, N, H>,
    p: &[[T; N]; N],
) -> bool {
    let (z, s, d) = (&graph.z, graph.s, &graph.d);
    // D P D, the solution in the coordinates of z (exact: powers of two).
    let mut pd = *p;
    for (prow, &di) in pd.iter_mut().zip(d) {
        for (v, &dj) in prow.iter_mut().zip(d) {
            *v = *v * di * dj;
        }
    }
    let s_inv = reciprocal_of_power_of_two(s);
    let mut t2 = T::zero();
    for i in 0..N {
        let zrow = &z[N + i];
        // Row i of Z22 / s, scaled before the product so that its loop
        // holds nothing but multiply-adds.
        let mut f = [T::zero(); N];
        f.copy_from_slice(&zrow[N..]);
        divide_all(&mut f, s, s_inv);
        let mut row = [T::zero(); N];
        for (&fl, prow) in f.iter().zip(&pd) {
            for (x, &pv) in row.iter_mut().zip(prow) {
                *x += fl * pv;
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

/// `1 / s` for a power of two `s` (a balancing factor, a scale of
/// [`power_of_two_near`]) where it is finite: then it is exact, and
/// `x * (1 / s)` has the bits of `x / s` (both are the exact scaling,
/// rounded once if it underflows) without a division per entry.
pub(super) fn reciprocal_of_power_of_two<T: RealField + Copy>(s: T) -> Option<T> {
    let r = T::one() / s;
    r.is_finite().then_some(r)
}

/// Every entry of `a` divided by `s`, in place: by the exact reciprocal of
/// [`reciprocal_of_power_of_two`] where there is one (the bits of `x / s`,
/// without a division per entry), else by `s` itself; the choice is made
/// once, so that the loop vectorizes.
#[inline(always)]
pub(super) fn divide_all<T: RealField + Copy>(a: &mut [T], s: T, s_inv: Option<T>) {
    match s_inv {
        Some(r) => a.iter_mut().for_each(|v| *v *= r),
        None => a.iter_mut().for_each(|v| *v /= s),
    }
}

/// The power of two near a positive finite `t` (from its exponent bits; it
/// need not be the nearest one), or 1.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn power_of_two_near<T: RealField + Copy>(t: T) -> T {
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
