//! The inverse of a quasidefinite iterate of the sign iteration, by blocks.
//!
//! For `G, Q >= 0`, every iterate of the sign iteration in Byers'
//! symmetric form after the first, `Z_k = J X_k = [-E, F'; F, G]`, has `E`
//! and `G` positive definite where the equation has its stabilizing
//! solution (the Newton step keeps them so; the first iterate `J H =
//! [-Q, -A'; -A, G]` has them only semidefinite). Such a matrix needs no
//! pivot search to be inverted, which the vector instance of the sign
//! iteration (`isa.rs`) uses from its second step on, for blocks of 6
//! states or more (`sign.rs` has the figures and why not below): on the
//! dense 12 x 4 problem the solve takes 8 % less, on the undecoupled
//! hover problem 4 %. The baseline instance, which the
//! firmware builds, keeps the pivoted sweep: its products would not
//! vectorize.

use super::dense::{c, madd, AbsDet, Isa};
use super::sweep::{pivot_row, sweep_row, sweep_row2};
use nalgebra::RealField;

/// Sweeps every pivot of the symmetric positive definite `a` in order,
/// `a := -a^-1`, multiplying `det` by each pivot; `Err` at the first pivot
/// that is not above `tol` (NaN included).
///
/// The sweep of [`super::sweep::sweep_inverse`] without its search: a
/// positive definite matrix needs none, every pivot of it in any order
/// being positive and the elimination backward stable (Higham,
/// "Accuracy and Stability of Numerical Algorithms", 2002, ch. 10). The
/// pivots are taken two per pass over the rows (`sweep_row2`).
#[inline(always)]
fn spd_sweep<T: RealField + Copy, const N: usize, I: Isa>(
    a: &mut [[T; N]; N],
    tol: T,
    det: &mut AbsDet<T>,
) -> Result<(), ()> {
    // 1 / d for an accepted pivot d.
    let mut accept = |d: T| {
        // Written so that NaN fails too.
        if !(d > tol) {
            return Err(());
        }
        det.mul(d);
        Ok(T::one() / d)
    };
    let mut k = 0;
    while k < N {
        let f = accept(a[k][k])?;
        let v = a[k];
        let l = k + 1;
        if l == N {
            for (i, row) in a.iter_mut().enumerate().take(k) {
                sweep_row::<T, N, I>(row, &v, k, v[i] * f);
            }
            pivot_row(&mut a[k], &v, k, f);
            break;
        }
        sweep_row::<T, N, I>(&mut a[l], &v, k, v[l] * f);
        let g = accept(a[l][l])?;
        let u = a[l];
        for (i, row) in a.iter_mut().enumerate() {
            if i != k && i != l {
                sweep_row2::<T, N, I>(row, (&v, k, v[i] * f), (&u, l, u[i] * g));
            }
        }
        pivot_row(&mut a[k], &v, k, f);
        sweep_row::<T, N, I>(&mut a[k], &u, l, u[k] * g);
        pivot_row(&mut a[l], &u, l, g);
        k += 2;
    }
    Ok(())
}

/// `out = s * (a b)` row by row (`out[i] = s sum_k a[i][k] b[k]`), with
/// `a`'s rows read from its first `N` columns and `b`'s from column `off`,
/// either of a wider array.
#[inline(always)]
fn product<T: RealField + Copy, const N: usize, const V: usize, const W: usize, I: Isa>(
    out: &mut [[T; N]; N],
    a: &[[T; V]],
    b: &[[T; W]],
    off: usize,
    s: T,
) {
    const { assert!(V >= N) };
    for (orow, arow) in out.iter_mut().zip(a) {
        let mut acc = [T::zero(); N];
        for (&aik, brow) in arow[..N].iter().zip(b) {
            // Exact, and the early iterates of hover-like systems are sparse.
            if aik == T::zero() {
                continue;
            }
            for (r, &bv) in acc.iter_mut().zip(&brow[off..off + N]) {
                *r = madd::<T, I>(aik, bv, *r);
            }
        }
        for (o, r) in orow.iter_mut().zip(acc) {
            *o = s * r;
        }
    }
}

/// Writes `-z^-1` into `w` and returns `|det z|` for a symmetric `z =
/// [-E, F'; F, G]` of order `D = 2 N` with `E` and `G` positive definite
/// (quasidefinite), or `Err` when a pivot of `E` or of the Schur
/// complement is not positive or the result fails its backward-error
/// probe; `z` is left as it was.
///
/// With `M = F E^-1` and the Schur complement `S = G + F E^-1 F'` (a sum of
/// positive semidefinite terms, so positive definite), block elimination
/// gives `z^-1 = [-E^-1 + M' S^-1 M, M' S^-1; S^-1 M, S^-1]` (Vanderbei
/// 1995, "Symmetric quasidefinite matrices", SIAM J. Optim. 5(1): every
/// symmetric permutation of such a matrix has an `L D L'` factorization).
/// Two positive definite sweeps of order `N` and four products of order
/// `N` replace the pivoted sweep of order `2 N`: no search, and a store per
/// entry of a row per pivot at order `N` instead of `2 N`.
///
/// Elimination without pivoting is stable only when the blocks are well
/// conditioned against `F` (Gill, Saunders and Shinnerl 1996, SIAM J.
/// Matrix Anal. Appl. 17(1)), so every result is probed (see [`probe`]):
/// one accepted is as accurate as the pivoted sweep's, to what the probe
/// sees.
#[inline(always)]
pub(super) fn quasidefinite_inverse<T: RealField + Copy, const N: usize, const D: usize, I: Isa>(
    z: &[[T; D]; D],
    w: &mut [[T; D]; D],
    nz2: T,
    piv_tol: T,
) -> Result<AbsDet<T>, ()> {
    let (top, bottom) = z.split_at(N);
    let mut det = AbsDet::one();
    // e = E = -Z11, swept to -E^-1.
    let mut e = [[T::zero(); N]; N];
    for (erow, zrow) in e.iter_mut().zip(top) {
        for (ev, &zv) in erow.iter_mut().zip(&zrow[..N]) {
            *ev = -zv;
        }
    }
    spd_sweep::<T, N, I>(&mut e, piv_tol, &mut det)?;
    // M = F E^-1 = -F e, F = Z21 (the bottom rows' first N columns).
    let mut m = [[T::zero(); N]; N];
    product::<T, N, D, N, I>(&mut m, bottom, &e, 0, -T::one());
    // S = G + M F', with F' = Z12 (rows of the top, from column N).
    let mut s = [[T::zero(); N]; N];
    product::<T, N, N, D, I>(&mut s, &m, top, N, T::one());
    for (srow, zrow) in s.iter_mut().zip(bottom) {
        for (sv, &g) in srow.iter_mut().zip(&zrow[N..]) {
            *sv += g;
        }
    }
    spd_sweep::<T, N, I>(&mut s, piv_tol, &mut det)?;
    // Nm = S^-1 M = -s M.
    let mut nm = [[T::zero(); N]; N];
    product::<T, N, N, N, I>(&mut nm, &s, &m, 0, -T::one());
    // w = -z^-1 = [E^-1 - M' Nm, -Nm'; -Nm, -S^-1] = [-e - M' Nm, -Nm'; -Nm, s],
    // with the squares of its entries summed for the probe.
    let mut n11 = [T::zero(); N];
    let mut n21 = [T::zero(); N];
    let mut n22 = [T::zero(); N];
    for i in 0..N {
        let mut acc = [T::zero(); N];
        for (mrow, nrow) in m.iter().zip(&nm) {
            let mki = mrow[i];
            if mki == T::zero() {
                continue;
            }
            for (r, &nv) in acc.iter_mut().zip(nrow) {
                *r = madd::<T, I>(mki, nv, *r);
            }
        }
        let (wl, wr) = w[i].split_at_mut(N);
        for (((wv, &ev), r), na) in wl.iter_mut().zip(&e[i]).zip(acc).zip(&mut n11) {
            let v = -ev - r;
            *wv = v;
            *na = madd::<T, I>(v, v, *na);
        }
        for (wv, nrow) in wr.iter_mut().zip(&nm) {
            *wv = -nrow[i];
        }
        let (wl, wr) = w[N + i].split_at_mut(N);
        for ((wv, &nv), na) in wl.iter_mut().zip(&nm[i]).zip(&mut n21) {
            *wv = -nv;
            *na = madd::<T, I>(nv, nv, *na);
        }
        for ((wv, &sv), na) in wr.iter_mut().zip(&s[i]).zip(&mut n22) {
            *wv = sv;
            *na = madd::<T, I>(sv, sv, *na);
        }
    }
    let mut nw2 = T::zero();
    for ((&a, &b), &d) in n11.iter().zip(&n21).zip(&n22) {
        nw2 += a + b + b + d;
    }
    if probe::<T, D, I>(z, w, nz2, nw2) {
        Ok(det)
    } else {
        Err(())
    }
}

/// Whether `w` passes as `-z^-1`: `r = z (w x) + x` for a fixed `x` of
/// mixed signs and magnitudes must satisfy `||r|| <= (eps / 4) ||z||_F
/// ||w||_F ||x||`, given the squared norms `nz2`, `nw2`.
///
/// The bound is what the pivoted sweep achieves: on 60 random
/// quasidefinite matrices of orders 8 and 18 (`E, G = R R' + I / 10`,
/// `F` of entries up to 3; the tests' `block_inverse_matches_the_sweep`)
/// its inverses probe at 0.04 to 0.21 of `eps ||z|| ||w|| ||x||`, the
/// block inverses at 0.08 to 9.4, with `z w + I` up to 250 times the
/// sweep's. The sign iterates of the dense 12 x 4 and the undecoupled
/// hover problems all pass it (and those of the hover's 4-state blocks,
/// which keep the sweep: `sign.rs`).
#[inline(always)]
fn probe<T: RealField + Copy, const D: usize, I: Isa>(
    z: &[[T; D]; D],
    w: &[[T; D]; D],
    nz2: T,
    nw2: T,
) -> bool {
    let mut x = [T::zero(); D];
    let mut nx2 = T::zero();
    for (j, xv) in x.iter_mut().enumerate() {
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        let v: T = c(sign * (1.0 + j as f64 / D as f64));
        *xv = v;
        nx2 += v * v;
    }
    // y = w x, row by row (w is symmetric to rounding level, so its rows
    // stand for its columns).
    // Two sums over alternate rows: half the length of each dependent chain.
    let mut y = [[T::zero(); D]; 2];
    for (i, (&xj, wrow)) in x.iter().zip(w).enumerate() {
        for (yv, &wv) in y[i % 2].iter_mut().zip(wrow) {
            *yv = madd::<T, I>(xj, wv, *yv);
        }
    }
    let mut r = [x, [T::zero(); D]];
    for (i, ((&y0, &y1), zrow)) in y[0].iter().zip(&y[1]).zip(z).enumerate() {
        for (rv, &zv) in r[i % 2].iter_mut().zip(zrow) {
            *rv = madd::<T, I>(y0 + y1, zv, *rv);
        }
    }
    let r2 = r[0]
        .iter()
        .zip(&r[1])
        .fold(T::zero(), |a, (&u, &v)| a + (u + v) * (u + v));
    let tol: T = c::<T>(0.25) * T::default_epsilon();
    r2 <= tol * tol * nz2 * nw2 * nx2
}

#[cfg(test)]
mod tests {
    use super::super::dense::{matmul, random_symmetric, Baseline, Fused};
    use super::super::sweep::sweep_inverse;
    use super::*;
    use quad_testkit::rng::Rng;

    /// A random symmetric positive definite `R R' + delta I` of order `N`.
    fn spd<const N: usize>(rng: &mut Rng, delta: f64) -> [[f64; N]; N] {
        let mut r = [[0.0; N]; N];
        for v in r.iter_mut().flatten() {
            *v = rng.signed();
        }
        let mut a = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                a[i][j] = (0..N).map(|k| r[i][k] * r[j][k]).sum::<f64>();
            }
            a[i][i] += delta;
        }
        a
    }

    /// `[-E, F'; F, G]` from its blocks.
    fn assemble<const N: usize, const D: usize>(
        e: &[[f64; N]; N],
        f: &[[f64; N]; N],
        g: &[[f64; N]; N],
    ) -> [[f64; D]; D] {
        let mut z = [[0.0; D]; D];
        for i in 0..N {
            for j in 0..N {
                z[i][j] = -e[i][j];
                z[N + i][j] = f[i][j];
                z[j][N + i] = f[i][j];
                z[N + i][N + j] = g[i][j];
            }
        }
        z
    }

    fn norm2<const D: usize>(a: &[[f64; D]; D]) -> f64 {
        a.iter().flatten().map(|v| v * v).sum()
    }

    /// Largest entry of `z w + I`: `w = -z^-1` makes it zero.
    fn inverse_error<const D: usize>(z: &[[f64; D]; D], w: &[[f64; D]; D]) -> f64 {
        let mut p = [[0.0; D]; D];
        matmul(&mut p, z, w);
        let mut worst: f64 = 0.0;
        for (i, row) in p.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                worst = worst.max((v + if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        worst
    }

    /// Random quasidefinite matrices, `E, G = R R' + delta I` and `F` of
    /// entries up to `coupling`: at least `least` of 20 block inverses are
    /// accepted, each with the sweep's `|det|` and a largest entry of `z w
    /// + I` within `factor` of the sweep's.
    fn matches_the_sweep<const N: usize, const D: usize, I: Isa>(
        seed: u64,
        (coupling, delta, least, factor): (f64, f64, usize, f64),
    ) {
        let mut rng = Rng::new(seed);
        let mut accepted = 0;
        for case in 0..20 {
            let e = spd::<N>(&mut rng, delta);
            let g = spd::<N>(&mut rng, delta);
            let mut f = [[0.0; N]; N];
            for v in f.iter_mut().flatten() {
                *v = coupling * rng.signed();
            }
            let z = assemble::<N, D>(&e, &f, &g);
            let nz2 = norm2(&z);
            let mut ws = z;
            let dets = sweep_inverse::<f64, D, Baseline>(&mut ws, 1e-14).unwrap();
            let errs = inverse_error(&z, &ws);
            let mut w = [[f64::NAN; D]; D];
            let Ok(det) = quasidefinite_inverse::<f64, N, D, I>(&z, &mut w, nz2, 1e-14) else {
                continue;
            };
            accepted += 1;
            let (r, rs) = (det.root(D).unwrap(), dets.root(D).unwrap());
            assert!((r - rs).abs() <= 1e-12 * rs, "N {N} case {case}: {r} {rs}");
            let err = inverse_error(&z, &w);
            assert!(
                err <= factor * errs,
                "N {N} case {case}: {err:e} against {errs:e}"
            );
        }
        assert!(accepted >= least, "N {N}: {accepted} of 20 accepted");
    }

    /// The block inverse of random quasidefinite matrices agrees with the
    /// pivoted sweep, with and without FMA. Well conditioned (`F` up to 1,
    /// `delta` 1): all accepted, errors at most 2.0 times the sweep's.
    /// Strongly coupled (`F` up to 3, `delta` 0.1), where elimination
    /// without pivoting loses up to 250 times the sweep's accuracy: 0 to 3
    /// of 20 accepted, at most 12.5 times the sweep's error.
    #[test]
    fn block_inverse_matches_the_sweep() {
        for cond in [(1.0, 1.0, 20, 4.0), (3.0, 0.1, 0, 20.0)] {
            matches_the_sweep::<4, 8, Baseline>(0x9d1f_0000_0000_0004, cond);
            matches_the_sweep::<4, 8, Fused<true, true>>(0x9d1f_0000_0001_0004, cond);
            matches_the_sweep::<9, 18, Fused<true, true>>(0x9d1f_0000_0001_0009, cond);
            matches_the_sweep::<12, 24, Baseline>(0x9d1f_0000_0000_000c, cond);
            matches_the_sweep::<12, 24, Fused<true, true>>(0x9d1f_0000_0001_000c, cond);
        }
    }

    /// A matrix that is not quasidefinite is refused, whichever block is
    /// indefinite, and so is a NaN.
    #[test]
    fn matrices_that_are_not_quasidefinite_are_refused() {
        const N: usize = 6;
        const D: usize = 12;
        let mut rng = Rng::new(0x9d1f_0000_0002_0006);
        let e = spd::<N>(&mut rng, 0.1);
        let g = spd::<N>(&mut rng, 0.1);
        let mut f = [[0.0; N]; N];
        for v in f.iter_mut().flatten() {
            *v = rng.signed();
        }
        let mut w = [[0.0; D]; D];
        let mut bad_e = e;
        bad_e[3][3] = -bad_e[3][3];
        // G indefinite enough that S = G + F E^-1 F' is too.
        let mut bad_g = g;
        bad_g[2][2] -= 1e6;
        let mut nan = assemble::<N, D>(&e, &f, &g);
        nan[N + 1][N + 1] = f64::NAN;
        for z in [
            assemble::<N, D>(&bad_e, &f, &g),
            assemble::<N, D>(&e, &f, &bad_g),
            nan,
        ] {
            let nz2 = norm2(&z);
            assert!(quasidefinite_inverse::<f64, N, D, Baseline>(&z, &mut w, nz2, 1e-14).is_err());
        }
    }

    /// Elimination through a tiny `E` loses the inverse to cancellation in
    /// `E^-1 - M' S^-1 M` (both terms near `1e10`, the block near 1): the
    /// probe refuses it, where the pivoted sweep inverts the matrix to
    /// rounding level.
    #[test]
    fn elimination_through_a_tiny_block_is_refused_by_the_probe() {
        const N: usize = 6;
        const D: usize = 12;
        let mut rng = Rng::new(0x9d1f_0000_0003_0006);
        let mut e = spd::<N>(&mut rng, 0.1);
        for v in e.iter_mut().flatten() {
            *v *= 1e-10;
        }
        let g = spd::<N>(&mut rng, 0.1);
        let mut f = [[0.0; N]; N];
        for v in f.iter_mut().flatten() {
            *v = rng.signed();
        }
        let z = assemble::<N, D>(&e, &f, &g);
        let nz2 = norm2(&z);
        let mut w = [[0.0; D]; D];
        assert!(quasidefinite_inverse::<f64, N, D, Baseline>(&z, &mut w, nz2, 1e-14).is_err());
        let mut ws = z;
        sweep_inverse::<f64, D, Baseline>(&mut ws, 1e-14).unwrap();
        assert!(
            inverse_error(&z, &ws) < 1e-12,
            "{:e}",
            inverse_error(&z, &ws)
        );
    }

    /// The probe passes the sweep's inverse and fails it with one entry off
    /// by a relative `1e-9`, far above rounding and far below what a norm
    /// test would see.
    #[test]
    fn probe_sees_an_inverse_off_in_one_entry() {
        const D: usize = 10;
        let mut rng = Rng::new(0x9d1f_0000_0004_000a);
        let z = random_symmetric::<D>(&mut rng);
        let mut w = z;
        sweep_inverse::<f64, D, Baseline>(&mut w, 1e-14).unwrap();
        let (nz2, nw2) = (norm2(&z), norm2(&w));
        assert!(probe::<f64, D, Baseline>(&z, &w, nz2, nw2));
        for (i, j) in [(0, 0), (3, 7), (9, 2)] {
            let mut bad = w;
            bad[i][j] *= 1.0 + 1e-9;
            assert!(
                !probe::<f64, D, Baseline>(&z, &bad, nz2, nw2),
                "entry {i},{j}"
            );
        }
    }
}
