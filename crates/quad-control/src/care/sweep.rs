//! The symmetric sweep that inverts each iterate of the sign iteration.

use super::dense::{abs, c, madd, AbsDet, Isa};
use nalgebra::{ComplexField, RealField};

/// Overwrites the symmetric `a` with `-a^-1` and returns `|det a|`.
///
/// The symmetric Gauss-Jordan sweep (Goodnight 1979, "A tutorial on the
/// SWEEP operator"): sweeping pivot `k` maps `a_kk -> -1/a_kk`,
/// `a_ik, a_ki -> a_ik / a_kk` and `a_ij -> a_ij - a_ik a_kj / a_kk`, which
/// keeps the matrix symmetric. Sweeps commute, so pivots can be taken in any
/// order and no rows are swapped; they are chosen by the Bunch-Kaufman rule
/// (Bunch & Kaufman 1977, "Some stable methods for calculating inertia and
/// solving symmetric linear systems"), with a 2 x 2 pivot block where the
/// diagonal is small against the off-diagonal, as in the indefinite `J H`.
///
/// Both triangles are stored and updated: updating only one would halve the
/// multiply-adds, but rows of varying length cost more in loop overhead than
/// the saved arithmetic for these orders, while full rows of compile-time
/// length vectorize completely: on the 24 x 24 kernel full rows measured
/// faster than the upper triangle alone (`BENCHMARKS.md`, section "CARE
/// solve times", has what the solver takes). Issue 21 tried two upper
/// storages for orders from 16 on, on the dense 12-state, 4-input problem
/// of `benches/care.rs` (6 sweeps of order 24 per solve, about 54 % of the
/// solve's samples): the exact upper triangle in chunks of 4 columns (row
/// `i` from column `i - i % 4` on, runtime lengths) and three row groups
/// of `D / 3`, each row updated from its group's first column on
/// (compile-time lengths, 2/3 of the multiply-adds). Task clock of 3000
/// f64 solves, median of 30 interleaved runs: full rows 130.4 ms, chunks
/// 155.5 ms, groups 125.6 ms (-3.7 %); criterion medians on a loaded
/// machine, three runs each, groups over full rows: f64 0.97, f32 1.10,
/// with a spread of 7 % on kernels the change did not touch. The
/// multiply-adds are not all of a sweep's time (the pivot search, the row
/// copy and the multipliers stay), and a gain that small did not justify
/// a second storage, so the full rows stay. Issue 21 also tried sweeping
/// two 1 x 1 pivots in one pass over the rows (the second pivot's row
/// updated first, taken when the Bunch-Kaufman rule accepts it from that
/// row alone; same operations per entry, the same bits): task clock of
/// 3000 dense 12 x 4 solves, median of 21 interleaved runs, 43.4 us one
/// pivot per pass against 47.7 us two (the row copies it needs cost more
/// than the loads and stores it saves in SSE2), so it was not kept. The
/// whole solve as it stands, built for `x86-64-v3` (AVX2), took 27.3 us
/// against 36.1 us for the default `x86-64` target (SSE2). Issue 21's
/// third session kept rows of order >= 16 in groups of 4 (row `i` from
/// column `i - i % 4` on, entries left of it read from their mirror, one
/// compile-time length per group through a const-generic row kernel per
/// group, 58 % of the multiply-adds at order 24, the left parts mirrored
/// in at the end) and searched a gathered copy of the pivot row: dense
/// 12 x 4 about 4 % faster (3000-solve loop, 40 interleaved runs: median
/// 41.3 us against 43.0 us), but the undecoupled 12-state hover problem
/// (`care/hover12_f64_no_decoupling`, a sparse Hamiltonian of order 24
/// whose zero multipliers skip most row updates, so the gathers and the
/// mirroring dominate) 30 % slower (criterion medians of three
/// interleaved runs, 25.3 us against 32.8 us), so it was not kept.
/// Issue 21's fifth session tried the sign iteration's iterates without
/// the search: for `G, Q >= 0`, `Z_k = J X_k` is symmetric quasidefinite
/// from the second iterate on (`-Z_11` and `Z_22` definite; the Newton
/// step keeps them so), and every symmetric permutation of such a matrix
/// has an `L D L'` factorization with `D` diagonal (Vanderbei 1995,
/// "Symmetric quasidefinite matrices", SIAM J. Optim. 5(1)), so the
/// pivots can be taken in order, two per pass, with only their signs
/// checked. On the dense 12 x 4 problem, every step so: 13.4 us against
/// 15.1 (minima of 7 interleaved runs), but the residual 1.5e-16 against
/// 6.7e-18 (the first iterate, `J H` itself, had a backward error of
/// 4.2e-16 against 9.9e-17 with the search), and CAREX 2.6 with `eps =
/// 100` failed: through badly scaled blocks the pivots in order grow,
/// with backward errors of 1e-11 to 1e-5 against 4e-17 (stable only when
/// the blocks are well conditioned against `A`: Gill, Saunders and
/// Shinnerl 1996, SIAM J. Matrix Anal. Appl. 17(1)). With the first
/// iterate searched and each search-free inverse checked by two
/// matrix-vector products (`||Z W x + x||` against `||Z|| ||W|| ||x||`,
/// one unit roundoff) every test passed and the dense residual was
/// 6.3e-18, but the solve took 15.4 us: the checks cost what the search
/// saved. Not kept; the same structure is used by blocks instead, which
/// saves more than its check costs (`quasidef.rs`, the vector instance
/// only). Symmetry is kept to rounding level.
///
/// Inlined where the sign iteration has a vector instance (`isa.rs`), so
/// that the sweep is compiled for its target features there too.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn sweep_inverse<T: RealField + Copy, const D: usize, I: Isa>(
    a: &mut [[T; D]; D],
    piv_tol: T,
) -> Result<AbsDet<T>, ()> {
    let alpha: T = c((1.0 + ComplexField::sqrt(17f64)) / 8.0);
    // The unswept indices; sweeping one swap-removes it.
    let mut rem = [0usize; D];
    for (i, r) in rem.iter_mut().enumerate() {
        *r = i;
    }
    let mut nrem = D;
    let mut det = AbsDet::one();
    // The search of the next pass's row, where a pass that tried to sweep
    // it as its second pivot already made it (on that row as the next pass
    // sees it: nothing changes it in between).
    let mut searched = None;
    // Each pass sweeps one or two indices.
    for _ in 0..D {
        if nrem == 0 {
            break;
        }
        // Bunch-Kaufman: r is the next unswept index; lambda the largest
        // off-diagonal entry in its row of the unswept block, at s.
        let r = rem[0];
        let arr = abs(a[r][r]);
        // Usually r is the pivot: start the division now so that its
        // latency overlaps the search below.
        let fr = T::one() / a[r][r];
        let found = match searched.take() {
            Some(found) => found,
            None => largest_off_diagonal(a, r, &rem[..nrem]),
        };
        let (s, si, lambda) = found.unwrap_or((D, 0, T::zero()));
        let mut pivot2 = None;
        let mut k = r;
        let mut kpos = 0;
        if s != D && arr < alpha * lambda {
            let mut sigma = T::zero();
            for &i in &rem[..nrem] {
                if i != s {
                    sigma = sigma.max(abs(a[s][i]));
                }
            }
            if arr * sigma >= alpha * lambda * lambda {
                k = r;
            } else if abs(a[s][s]) >= alpha * sigma {
                k = s;
                kpos = si;
            } else {
                pivot2 = Some((r, s));
            }
        }
        match pivot2 {
            None => {
                let d = a[k][k];
                // Written so that NaN fails too.
                if !(abs(d) > piv_tol) {
                    return Err(());
                }
                det.mul(abs(d));
                let f = if k == r { fr } else { T::one() / d };
                let mut v = a[k];
                v[k] = T::zero();
                nrem -= 1;
                rem[kpos] = rem[nrem];
                // The next pass's pivot, if it can be swept in this pass.
                let mut second = None;
                if I::FUSE && nrem > 0 {
                    let l = rem[0];
                    sweep_row::<T, D, I>(&mut a[l], &v, k, v[l] * f);
                    let found = largest_off_diagonal(a, l, &rem[..nrem]);
                    if takes_diagonal(a[l][l], found, alpha) {
                        second = Some(l);
                    } else {
                        searched = Some(found);
                    }
                }
                match second {
                    Some(l) => {
                        let d2 = a[l][l];
                        if !(abs(d2) > piv_tol) {
                            return Err(());
                        }
                        det.mul(abs(d2));
                        let g = T::one() / d2;
                        let mut u = a[l];
                        u[l] = T::zero();
                        for (i, row) in a.iter_mut().enumerate() {
                            if i != k && i != l {
                                sweep_row2::<T, D, I>(row, (&v, k, v[i] * f), (&u, l, u[i] * g));
                            }
                        }
                        pivot_row(&mut a[k], &v, k, f);
                        sweep_row::<T, D, I>(&mut a[k], &u, l, u[k] * g);
                        pivot_row(&mut a[l], &u, l, g);
                        nrem -= 1;
                        rem[0] = rem[nrem];
                    }
                    None => {
                        // Row rem[0] is already done if it was tried.
                        let done = if I::FUSE && nrem > 0 { rem[0] } else { k };
                        for (i, row) in a.iter_mut().enumerate() {
                            if i != k && i != done {
                                sweep_row::<T, D, I>(row, &v, k, v[i] * f);
                            }
                        }
                        pivot_row(&mut a[k], &v, k, f);
                    }
                }
            }
            Some((k, l)) => {
                if !(lambda > piv_tol) {
                    return Err(());
                }
                let (e11, e12, e22) = (a[k][k], a[k][l], a[l][l]);
                // Bunch-Kaufman bounds |det E| below by (1 - alpha^2) lambda^2.
                let de = e11 * e22 - e12 * e12;
                if !(abs(de) > T::zero()) {
                    return Err(());
                }
                det.mul(abs(de));
                let (f11, f12, f22) = (e22 / de, -e12 / de, e11 / de);
                let (mut v1, mut v2) = (a[k], a[l]);
                for v in [&mut v1, &mut v2] {
                    v[k] = T::zero();
                    v[l] = T::zero();
                }
                for (i, row) in a.iter_mut().enumerate() {
                    if i == k || i == l {
                        continue;
                    }
                    let w1 = v1[i] * f11 + v2[i] * f12;
                    let w2 = v1[i] * f12 + v2[i] * f22;
                    for ((x, &p), &q) in row.iter_mut().zip(&v1).zip(&v2) {
                        *x -= madd::<T, I>(w1, p, w2 * q);
                    }
                    row[k] = w1;
                    row[l] = w2;
                }
                for j in 0..D {
                    let (p, q) = (v1[j], v2[j]);
                    a[k][j] = p * f11 + q * f12;
                    a[l][j] = p * f12 + q * f22;
                }
                a[k][k] = -f11;
                a[k][l] = -f12;
                a[l][k] = -f12;
                a[l][l] = -f22;
                // r = rem[0], s = rem[si] with si >= 1: remove the later one
                // first so that the earlier position stays valid.
                nrem -= 1;
                rem[si] = rem[nrem];
                nrem -= 1;
                rem[0] = rem[nrem];
            }
        }
    }
    if nrem == 0 {
        Ok(det)
    } else {
        Err(())
    }
}

/// The pivot's own row after the sweep of the 1 x 1 pivot `k` with `f =
/// 1 / a_kk`: `row = f v` and `row[k] = -f`, for `v` the row before it.
#[inline(always)]
pub(super) fn pivot_row<T: RealField + Copy, const D: usize>(
    row: &mut [T; D],
    v: &[T; D],
    k: usize,
    f: T,
) {
    for (x, &vv) in row.iter_mut().zip(v) {
        *x = vv * f;
    }
    row[k] = -f;
}

/// Row `row` of a sweep of the 1 x 1 pivot `k`: `row -= w v`, `row[k] = w`
/// with `w = row[k] / a_kk` the row's multiplier and `v` the pivot row
/// (the `a_ij -> a_ij - a_ik a_kj / a_kk` of [`sweep_inverse`]); `v[k]`
/// does not matter, entry `k` being set afterwards.
/// A zero multiplier leaves the row as it is: exact, and Hamiltonians of
/// hover-like systems are sparse in the first steps.
#[inline(always)]
pub(super) fn sweep_row<T: RealField + Copy, const D: usize, I: Isa>(
    row: &mut [T; D],
    v: &[T; D],
    k: usize,
    w: T,
) {
    if w == T::zero() {
        return;
    }
    for (x, &vv) in row.iter_mut().zip(v) {
        *x = madd::<T, I>(-w, vv, *x);
    }
    row[k] = w;
}

/// [`sweep_row`] for the pivot `(v, k, w)` and then for `(u, l, y)`, in one
/// pass over the row: each entry sees the same two operations in the same
/// order, so the bits are those of two calls, with half the loads and
/// stores. `u` is pivot `l`'s row after the sweep of `k`, and `y` the
/// multiplier of the row after it.
#[inline(always)]
pub(super) fn sweep_row2<T: RealField + Copy, const D: usize, I: Isa>(
    row: &mut [T; D],
    (v, k, w): (&[T; D], usize, T),
    (u, l, y): (&[T; D], usize, T),
) {
    if w == T::zero() || y == T::zero() {
        sweep_row::<T, D, I>(row, v, k, w);
        sweep_row::<T, D, I>(row, u, l, y);
        return;
    }
    for ((x, &vv), &uu) in row.iter_mut().zip(v).zip(u) {
        *x = madd::<T, I>(-y, uu, madd::<T, I>(-w, vv, *x));
    }
    // Entry k was set to w by the first sweep before the second one
    // subtracted from it; entry l is set by the second.
    row[k] = madd::<T, I>(-y, u[k], w);
    row[l] = y;
}

/// Whether the Bunch-Kaufman rule of [`sweep_inverse`] takes the next
/// unswept index `l` (first of `rem`) as a 1 x 1 pivot from its own,
/// already updated, row alone, given its diagonal `all` and the search of
/// that row: the diagonal is not small against the largest off-diagonal
/// entry of the unswept block. Otherwise the rule needs another row, which
/// is not updated yet, and the pass sweeps one pivot. The same comparisons
/// as the rule itself, NaN included.
#[inline(always)]
fn takes_diagonal<T: RealField + Copy>(all: T, found: Option<(usize, usize, T)>, alpha: T) -> bool {
    match found {
        Some((_, _, lambda)) => !(abs(all) < alpha * lambda),
        None => true,
    }
}

/// Bunch-Kaufman's `lambda` for the next unswept index `r = rem[0]`: the
/// largest `|a[r][i]|` over the other unswept indices `i = rem[t]`,
/// `t >= 1`, as `(i, t, lambda)`, the first on ties (and a NaN first
/// entry kept, so that the pivot test fails on it); `None` when `r` is the
/// last one.
#[inline(always)]
fn largest_off_diagonal<T: RealField + Copy, const D: usize>(
    a: &[[T; D]; D],
    r: usize,
    rem: &[usize],
) -> Option<(usize, usize, T)> {
    let mut best: Option<(usize, usize, T)> = None;
    for (t, &i) in rem.iter().enumerate().skip(1) {
        let v = abs(a[r][i]);
        match best {
            Some((_, _, lambda)) if !(v > lambda) => {}
            _ => best = Some((i, t, v)),
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::super::dense::{invert, matmul, random_symmetric, Baseline, Fused};
    use super::*;
    use quad_testkit::rng::Rng;

    fn check_sweep<const D: usize>(seed: u64) {
        // Zero diagonal forces 2 x 2 pivots; the rest is a generic
        // indefinite matrix.
        let mut rng = Rng::new(seed);
        for case in 0..20 {
            let mut a = random_symmetric::<D>(&mut rng);
            if case % 2 == 0 {
                for (i, row) in a.iter_mut().enumerate() {
                    row[i] = 0.0;
                }
            }
            let mut w = a;
            let det = sweep_inverse::<_, D, Baseline>(&mut w, 1e-14).unwrap();
            let mut w2 = a;
            let det2 = sweep_inverse::<_, D, Fused<false, false>>(&mut w2, 1e-14).unwrap();
            // Two pivots per pass where possible: the same bits.
            assert_eq!(w, w2, "D {D} case {case}");
            assert_eq!(det.root(D), det2.root(D));
            // With FMA as well: other bits, as accurate an inverse.
            let mut w3 = a;
            let det3 = sweep_inverse::<_, D, Fused<true, false>>(&mut w3, 1e-14).unwrap();
            assert!(
                (det3.root(D).unwrap() - det.root(D).unwrap()).abs() < 1e-12 * det.root(D).unwrap()
            );
            for (name, w) in [("baseline", &w), ("fma", &w3)] {
                let mut prod = [[0.0; D]; D];
                matmul(&mut prod, &a, w);
                for (i, row) in prod.iter().enumerate() {
                    for (j, &v) in row.iter().enumerate() {
                        let want = if i == j { -1.0 } else { 0.0 };
                        assert!(
                            (v - want).abs() < 1e-10,
                            "{name} D {D} case {case}: {v} at {i},{j}"
                        );
                    }
                }
            }
            let mut g = a;
            let det_gj = invert(&mut g, 1e-14).unwrap();
            let (r1, r2) = (det.root(D).unwrap(), det_gj.root(D).unwrap());
            assert!((r1 - r2).abs() < 1e-12 * r2);
        }
    }

    #[test]
    fn sweep_inverts_symmetric_indefinite_matrices() {
        check_sweep::<8>(0x1234_5678_9abc_def1);
        // The order of a dense 12-state block, and one that is not a
        // multiple of 4.
        check_sweep::<24>(0x0bad_cafe_1234_5678);
        check_sweep::<18>(0x5eed_0f18_0000_0001);
    }

    #[test]
    fn singular_matrices_are_refused() {
        let mut a = [[1.0f64, 2.0], [2.0, 4.0]];
        assert!(sweep_inverse::<_, 2, Baseline>(&mut a, 1e-14).is_err());
        let mut a = [[0.0f64, 0.0], [0.0, 0.0]];
        assert!(sweep_inverse::<_, 2, Baseline>(&mut a, 1e-14).is_err());
    }
}
