//! The extraction's least squares: the graph `X` of the stable invariant
//! subspace from `[M, Y]` by Householder QR ([`lstsq`]).

use super::dense::{madd, sqrt, Baseline, Isa};
use nalgebra::RealField;

/// `x . y` with four partial sums, so that the additions do not form one
/// latency-bound chain.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn dot<T: RealField + Copy, I: Isa>(x: &[T], y: &[T]) -> T {
    if x.len() < 8 {
        // A loop, not a fold: a closure carrying a fused multiply-add may
        // be left out of line without the instance's target features
        // (`add_row_products` in `sign.rs`).
        let mut s = T::zero();
        for (&p, &q) in x.iter().zip(y) {
            s = madd::<T, I>(p, q, s);
        }
        return s;
    }
    let mut acc = [T::zero(); 4];
    let split = x.len() - x.len() % 4;
    for (xs, ys) in x[..split].chunks_exact(4).zip(y.chunks_exact(4)) {
        for ((a, &p), &q) in acc.iter_mut().zip(xs).zip(ys) {
            *a = madd::<T, I>(p, q, *a);
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&p, &q) in x[split..].iter().zip(y.get(split..).unwrap_or(&[])) {
        s = madd::<T, I>(p, q, s);
    }
    s
}

/// `tau v' C` for the rows `C` of a reflection (`v` the reflection's
/// vector over the same rows), every column's sum in the order of
/// [`dot`]: below 8 rows one sum in row order; from 8 on four sums over
/// the rows `4 t + r` of the first multiple of four, combined as
/// `(s0 + s1) + (s2 + s3)`, then the remaining rows in order. So the
/// row form of the least squares has the bits of a column form that
/// takes a [`dot`] per column, without its horizontal sums.
#[inline(always)]
fn row_dots<T: RealField + Copy, const H: usize, I: Isa>(c: &[[T; H]], v: &[T], tau: T) -> [T; H] {
    let len = v.len();
    let mut s = [T::zero(); H];
    let mut rest = 0;
    if len >= 8 {
        let split = len - len % 4;
        let mut part = [[T::zero(); H]; 4];
        // One pass per partial sum keeps one row of sums in registers.
        for (r, pr) in part.iter_mut().enumerate() {
            for (vs, rows) in v[..split].chunks_exact(4).zip(c[..split].chunks_exact(4)) {
                for (pj, &cij) in pr.iter_mut().zip(&rows[r]) {
                    *pj = madd::<T, I>(cij, vs[r], *pj);
                }
            }
        }
        for (j, sj) in s.iter_mut().enumerate() {
            *sj = (part[0][j] + part[1][j]) + (part[2][j] + part[3][j]);
        }
        rest = split;
    }
    for (&vi, row) in v[rest..].iter().zip(&c[rest..]) {
        for (sj, &cij) in s.iter_mut().zip(row) {
            *sj = madd::<T, I>(cij, vi, *sj);
        }
    }
    for sj in s.iter_mut() {
        *sj *= tau;
    }
    s
}

/// Least-squares solution of the `H x N` system `M X = Y` (`N` right-hand
/// sides, `H = 2 N`) by Householder QR (Golub & Van Loan, "Matrix
/// Computations", ch. 5).
///
/// `c` holds `[M, Y]` by rows (`c[i][..N]` is row `i` of `M`, `c[i][N..]`
/// that of `Y`) and is overwritten; `x` receives the `N x N` solution. A
/// diagonal entry of `R` not above `rank_tol` means numerical rank
/// deficiency (`None`); otherwise returns the Frobenius norm of the
/// residual `M X - Y`.
///
/// On x86-64 hosts with `std`, an instance compiled for AVX2 and FMA runs
/// where the processor has both (`isa.rs`).
pub(super) fn lstsq<T: RealField + Copy, const H: usize, const N: usize>(
    c: &mut [[T; H]; H],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if H >= super::isa::MIN_ORDER {
        if let Some(r) = super::isa::lstsq(c, x, rank_tol) {
            return r;
        }
    }
    lstsq_body::<T, H, N, Baseline>(c, x, rank_tol)
}

/// [`lstsq`] itself, inlined into the vector instance where there is one.
///
/// The reflections work on rows: `s' = v' C` is accumulated row by row and
/// `C -= (tau v) s'` applied row by row, so every inner loop runs along a
/// row of fixed length `H` with independent lanes, with no sum across a
/// vector (a column form takes one dot product, with its horizontal sum
/// on the critical path, per column and reflection). The rows are updated
/// over their whole length: the entries left of column `k + 1` in rows
/// `k..` are never read again (the reflection's own column becomes
/// `alpha e_k`, which `rdiag` keeps), and a fixed length vectorizes.
/// The sums are taken in the order of a column form with one [`dot`] per
/// column ([`row_dots`]), so the result has its bits: a first version
/// summed each column's rows in one chain, and the last bits of `P` it
/// changed moved one of the 200 dispersed `nmpc-obs` runs of
/// `observer::every_dispersed_run_settles_within_2_cm` from 2e-5 to
/// 0.024 m.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn lstsq_body<T: RealField + Copy, const H: usize, const N: usize, I: Isa>(
    c: &mut [[T; H]; H],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    const { assert!(H == 2 * N) };
    let mut rdiag = [T::zero(); N];
    for k in 0..N {
        let mut v = [T::zero(); H];
        for (vi, row) in v[k..].iter_mut().zip(&c[k..]) {
            *vi = row[k];
        }
        let nrm = sqrt(dot::<T, I>(&v[k..], &v[k..]));
        if !(nrm > rank_tol) {
            return None;
        }
        let alpha = if v[k] > T::zero() { -nrm } else { nrm };
        v[k] -= alpha;
        // H = I - tau v v' with tau = 2 / v'v = -1 / (alpha v_k).
        let tau = -T::one() / (alpha * v[k]);
        rdiag[k] = alpha;
        let s = row_dots::<T, H, I>(&c[k..], &v[k..], tau);
        for (&vi, row) in v[k..].iter().zip(&mut c[k..]) {
            for (cij, &sj) in row.iter_mut().zip(&s) {
                *cij = madd::<T, I>(-vi, sj, *cij);
            }
        }
    }
    // Per column of the misfit, then over the columns: the order of the
    // column form's sums.
    let mut cs = [T::zero(); N];
    for row in &c[N..] {
        for (s, &v) in cs.iter_mut().zip(&row[N..]) {
            *s += v * v;
        }
    }
    let res2 = cs.iter().fold(T::zero(), |r, &s| r + s);
    // Back substitution by rows: x_i = (y_i - sum_{l > i} R_il x_l) / R_ii,
    // with the column form's operations (no fused multiply-add).
    for i in (0..N).rev() {
        let mut xi: [T; N] = core::array::from_fn(|j| c[i][N + j]);
        for l in i + 1..N {
            let f = c[i][l];
            for (a, &b) in xi.iter_mut().zip(&x[l]) {
                *a -= f * b;
            }
        }
        let r = T::one() / rdiag[i];
        for a in xi.iter_mut() {
            *a *= r;
        }
        x[i] = xi;
    }
    Some(sqrt(res2))
}

#[cfg(test)]
mod tests {
    use super::super::dense::Fused;
    use super::*;

    /// `[M, Y]` by rows with random entries, `M` of `H x N`.
    fn random_rows<const H: usize>(rng: &mut quad_testkit::rng::Rng) -> [[f64; H]; H] {
        let mut c = [[0.0; H]; H];
        for v in c.iter_mut().flatten() {
            *v = rng.signed();
        }
        c
    }

    /// `M X - Y` of the system held by rows in `c`.
    fn misfit<const H: usize, const N: usize>(
        c: &[[f64; H]; H],
        x: &[[f64; N]; N],
    ) -> [[f64; N]; H] {
        let mut r = [[0.0; N]; H];
        for (rrow, crow) in r.iter_mut().zip(c) {
            for (j, rv) in rrow.iter_mut().enumerate() {
                *rv = (0..N).map(|l| crow[l] * x[l][j]).sum::<f64>() - crow[N + j];
            }
        }
        r
    }

    /// The least squares in each instance meet the normal equations
    /// `M' (M X - Y) = 0` to rounding level (relative to `||M|| (||M||
    /// ||X|| + ||Y||)`), return the norm of the misfit, and recover an exact
    /// solution of a consistent system. Observed: normal equations to
    /// 5.9e-17 relative (bound 1e-15, about 4 eps), consistent systems to
    /// 1.9e-15 (residual 6.5e-16 `||Y||`; bounds 1e-13); reflections off
    /// by 2e-10 already fail the first check.
    fn least_squares_of<const H: usize, const N: usize, I: Isa>(seed: u64) {
        let mut rng = quad_testkit::rng::Rng::new(seed);
        for case in 0..20 {
            let c0 = random_rows::<H>(&mut rng);
            let norm = |x: &mut dyn Iterator<Item = &f64>| x.map(|v| v * v).sum::<f64>().sqrt();
            let (mut c, mut x) = (c0, [[0.0; N]; N]);
            let res = lstsq_body::<f64, H, N, I>(&mut c, &mut x, 1e-12).expect("full rank");
            let r = misfit(&c0, &x);
            let (nm, ny, nx) = (
                norm(&mut c0.iter().flat_map(|row| &row[..N])),
                norm(&mut c0.iter().flat_map(|row| &row[N..])),
                norm(&mut x.as_flattened().iter()),
            );
            let mut ne = 0.0_f64;
            for i in 0..N {
                for j in 0..N {
                    let v: f64 = (0..H).map(|l| c0[l][i] * r[l][j]).sum();
                    ne = ne.max(v.abs());
                }
            }
            let scale = nm * (nm * nx + ny);
            assert!(
                ne <= 1e-15 * scale,
                "case {case}: normal equations {:e}",
                ne / scale
            );
            let nr = norm(&mut r.as_flattened().iter());
            assert!(
                (res - nr).abs() <= 1e-10 * nr,
                "case {case}: residual {res} against {nr}"
            );

            // Consistent: Y = M X0.
            let x0: [[f64; N]; N] =
                core::array::from_fn(|_| core::array::from_fn(|_| rng.signed()));
            let mut c = c0;
            for row in c.iter_mut() {
                for j in 0..N {
                    row[N + j] = (0..N).map(|l| row[l] * x0[l][j]).sum();
                }
            }
            let mut x = [[0.0; N]; N];
            let res = lstsq_body::<f64, H, N, I>(&mut c, &mut x, 1e-12).expect("full rank");
            let err = x
                .as_flattened()
                .iter()
                .zip(x0.as_flattened())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                err <= 1e-13 && res <= 1e-13 * ny,
                "case {case}: error {err:e}, residual {res:e}"
            );
        }
    }

    #[test]
    fn least_squares_meet_the_normal_equations() {
        least_squares_of::<8, 4, Baseline>(0x15_0000_0004);
        least_squares_of::<24, 12, Baseline>(0x15_0000_000c);
        least_squares_of::<8, 4, Fused<true, false>>(0x15_0001_0004);
        least_squares_of::<24, 12, Fused<true, false>>(0x15_0001_000c);
    }

    /// A rank-deficient `M` (a column repeated) is refused.
    #[test]
    fn rank_deficient_least_squares_are_refused() {
        let mut rng = quad_testkit::rng::Rng::new(0x15_0002_0000);
        let mut c = random_rows::<24>(&mut rng);
        for row in c.iter_mut() {
            row[7] = row[2];
        }
        let mut x = [[0.0; 12]; 12];
        assert!(lstsq::<f64, 24, 12>(&mut c, &mut x, 1e-12).is_none());
    }
}
