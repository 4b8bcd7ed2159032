//! Fixed-capacity dense kernels on runtime-sized, row-major matrices.
//!
//! A matrix of dimension `r x c` lives in the first `r * c` entries of a stack
//! array with row stride `c`, so every row is a contiguous slice and the inner
//! loops are plain `zip`s over slices that the compiler vectorizes without
//! bounds checks. Capacities are the largest sizes the solver accepts, so
//! every loop is bounded by a compile-time constant.

use nalgebra::{ComplexField, RealField};

/// Largest number of states.
pub(super) const NMAX: usize = 12;
/// Largest number of inputs.
pub(super) const MMAX: usize = 4;
/// Largest Hamiltonian dimension.
pub(super) const HMAX: usize = 2 * NMAX;
/// Capacity of an `n x n` buffer.
pub(super) const SQ: usize = NMAX * NMAX;
/// Capacity of a Hamiltonian buffer.
pub(super) const HSQ: usize = HMAX * HMAX;

#[inline(always)]
pub(super) fn abs<T: RealField + Copy>(x: T) -> T {
    <T as ComplexField>::abs(x)
}

#[inline(always)]
pub(super) fn sqrt<T: RealField + Copy>(x: T) -> T {
    <T as ComplexField>::sqrt(x)
}

#[inline(always)]
pub(super) fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert::<f64, T>(x)
}

/// Squared Frobenius norm of a slice.
#[inline]
pub(super) fn norm2<T: RealField + Copy>(a: &[T]) -> T {
    a.iter().fold(T::zero(), |s, &v| s + v * v)
}

/// `|det|` of a factorized matrix as `mant * 2^(32 exp)`, so that the product
/// of up to 24 pivots cannot overflow or underflow before its root is taken.
#[derive(Clone, Copy)]
pub(super) struct AbsDet<T> {
    mant: T,
    exp: i32,
}

impl<T: RealField + Copy> AbsDet<T> {
    fn one() -> Self {
        AbsDet {
            mant: T::one(),
            exp: 0,
        }
    }

    #[inline]
    fn mul(&mut self, v: T) {
        let big: T = c(4_294_967_296.0);
        self.mant *= v;
        if self.mant > big {
            self.mant /= big;
            self.exp += 1;
        } else if self.mant < T::one() / big {
            self.mant *= big;
            self.exp -= 1;
        }
    }

    /// `|det|^(1/d)`, or `None` when it is not a usable positive number.
    pub(super) fn root(&self, d: usize) -> Option<T> {
        let ln_big: T = c(32.0 * core::f64::consts::LN_2);
        let e: T = c(f64::from(self.exp));
        let d: T = c(d as f64);
        let r = ((self.mant.ln() + e * ln_big) / d).exp();
        (r.is_finite() && r > T::zero()).then_some(r)
    }
}

/// Inverts the `d x d` matrix in `a[..d*d]` in place by Gauss-Jordan
/// elimination with partial pivoting and returns `|det a|`.
///
/// Gauss-Jordan rather than LU + two triangular solves: the same `d^3`
/// multiply-adds, but each as a contiguous row update, and one pass.
/// Fails when a pivot is not above `piv_tol` (numerically singular or NaN).
pub(super) fn invert<T: RealField + Copy>(
    a: &mut [T],
    d: usize,
    piv_tol: T,
) -> Result<AbsDet<T>, ()> {
    let a = &mut a[..d * d];
    let mut perm = [0usize; HMAX];
    let mut det = AbsDet::one();
    let mut prow = [T::zero(); HMAX];
    let prow = &mut prow[..d];
    for k in 0..d {
        let mut p = k;
        let mut best = abs(a[k * d + k]);
        for i in k + 1..d {
            let v = abs(a[i * d + k]);
            if v > best {
                best = v;
                p = i;
            }
        }
        // Written so that NaN fails too.
        if !(best > piv_tol) {
            return Err(());
        }
        if p != k {
            for j in 0..d {
                a.swap(k * d + j, p * d + j);
            }
        }
        perm[k] = p;
        det.mul(best);
        let row = &mut a[k * d..k * d + d];
        let inv = T::one() / row[k];
        row[k] = T::one();
        for v in row.iter_mut() {
            *v *= inv;
        }
        prow.copy_from_slice(row);
        for (i, row) in a.chunks_exact_mut(d).enumerate() {
            let f = row[k];
            // Hamiltonians of decoupled and hover-like systems are sparse in
            // the first iterations; skipping zero multipliers is exact.
            if i == k || f == T::zero() {
                continue;
            }
            row[k] = T::zero();
            for (r, &pv) in row.iter_mut().zip(prow.iter()) {
                *r -= f * pv;
            }
        }
    }
    for k in (0..d).rev() {
        let p = perm[k];
        if p != k {
            for row in a.chunks_exact_mut(d) {
                row.swap(k, p);
            }
        }
    }
    Ok(det)
}

/// `out (r x c) = a (r x k) * b (k x c)`, all row-major with their own widths.
pub(super) fn matmul<T: RealField + Copy>(
    out: &mut [T],
    a: &[T],
    b: &[T],
    r: usize,
    k: usize,
    c: usize,
) {
    if c == 0 {
        return;
    }
    for (orow, arow) in out[..r * c]
        .chunks_exact_mut(c)
        .zip(a[..r * k].chunks_exact(k.max(1)))
    {
        orow.fill(T::zero());
        if k == 0 {
            continue;
        }
        for (&f, brow) in arow.iter().zip(b[..k * c].chunks_exact(c)) {
            if f == T::zero() {
                continue;
            }
            for (o, &bv) in orow.iter_mut().zip(brow) {
                *o += f * bv;
            }
        }
    }
}

/// `out (r x c) = a' * b` with `a (k x r)` and `b (k x c)`.
pub(super) fn matmul_tn<T: RealField + Copy>(
    out: &mut [T],
    a: &[T],
    b: &[T],
    r: usize,
    k: usize,
    c: usize,
) {
    if c == 0 || r == 0 {
        return;
    }
    let out = &mut out[..r * c];
    out.fill(T::zero());
    for (arow, brow) in a[..k * r].chunks_exact(r).zip(b[..k * c].chunks_exact(c)) {
        for (&f, orow) in arow.iter().zip(out.chunks_exact_mut(c)) {
            if f == T::zero() {
                continue;
            }
            for (o, &bv) in orow.iter_mut().zip(brow) {
                *o += f * bv;
            }
        }
    }
}

/// Replaces the square `a` by `(a + a') / 2`.
pub(super) fn symmetrize<T: RealField + Copy>(a: &mut [T], n: usize) {
    let half: T = c(0.5);
    for i in 0..n {
        for j in i + 1..n {
            let v = (a[i * n + j] + a[j * n + i]) * half;
            a[i * n + j] = v;
            a[j * n + i] = v;
        }
    }
}

/// Cholesky factor `L` (lower, row-major) of the `m x m` matrix `r`, or
/// `None` when `r` is not numerically positive definite: a pivot at or
/// below `m * eps * max|r_ii|` would make `R^-1` meaningless.
pub(super) fn cholesky<T: RealField + Copy>(r: &[T], m: usize) -> Option<[T; MMAX * MMAX]> {
    let mut l = [T::zero(); MMAX * MMAX];
    let dmax = (0..m).fold(T::zero(), |s, i| s.max(r[i * m + i]));
    let tol = dmax * T::default_epsilon() * c(m as f64);
    for j in 0..m {
        let mut s = r[j * m + j];
        for k in 0..j {
            s -= l[j * MMAX + k] * l[j * MMAX + k];
        }
        if !(s > tol) {
            return None;
        }
        let ljj = sqrt(s);
        l[j * MMAX + j] = ljj;
        for i in j + 1..m {
            let mut s = r[i * m + j];
            for k in 0..j {
                s -= l[i * MMAX + k] * l[j * MMAX + k];
            }
            l[i * MMAX + j] = s / ljj;
        }
    }
    Some(l)
}

/// Whether the symmetric `n x n` matrix `q` is positive semidefinite up to
/// rounding: a Cholesky factorization with diagonal pivoting (the pivoted
/// Cholesky of Higham, "Accuracy and Stability of Numerical Algorithms",
/// sec. 10.3) that stops when the remaining diagonal is at rounding level and
/// then requires the whole remaining Schur complement to be at rounding level.
pub(super) fn is_psd<T: RealField + Copy>(q: &[T], n: usize) -> bool {
    let mut w = [T::zero(); SQ];
    w[..n * n].copy_from_slice(&q[..n * n]);
    let qmax = w[..n * n].iter().fold(T::zero(), |s, &v| s.max(abs(v)));
    let tol = qmax * T::default_epsilon() * c(100.0 * n as f64);
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if w[i * n + i] > w[p * n + p] {
                p = i;
            }
        }
        let piv = w[p * n + p];
        if piv <= tol {
            for i in k..n {
                for j in k..n {
                    if !(abs(w[i * n + j]) <= tol) {
                        return false;
                    }
                }
            }
            return true;
        }
        if p != k {
            for j in 0..n {
                w.swap(k * n + j, p * n + j);
            }
            for i in 0..n {
                w.swap(i * n + k, i * n + p);
            }
        }
        for i in k + 1..n {
            let f = w[i * n + k] / piv;
            for j in k + 1..n {
                w[i * n + j] -= f * w[k * n + j];
            }
        }
    }
    true
}

/// Outcome of [`lstsq`].
pub(super) enum Lstsq {
    Ok,
    /// The coefficient matrix is numerically rank deficient.
    RankDeficient,
}

/// Least-squares solution of the `h x n` system `M X = Y` (`n` right-hand
/// sides) by Householder QR (Golub & Van Loan, "Matrix Computations", 5.3).
///
/// `m` and `y` are column-major with column stride `h` and are overwritten;
/// `x` receives the `n x n` solution row-major. `rank_tol` is the absolute
/// size below which a diagonal entry of `R` counts as zero. Returns the
/// Frobenius norm of the residual `M X - Y`.
pub(super) fn lstsq<T: RealField + Copy>(
    m: &mut [T],
    y: &mut [T],
    x: &mut [T],
    h: usize,
    n: usize,
    rank_tol: T,
) -> (Lstsq, T) {
    let mut rdiag = [T::zero(); NMAX];
    for k in 0..n {
        let (done, rest) = m.split_at_mut((k + 1) * h);
        let v = &mut done[k * h + k..k * h + h];
        let nrm = sqrt(norm2(v));
        if !(nrm > rank_tol) {
            return (Lstsq::RankDeficient, T::zero());
        }
        let alpha = if v[0] > T::zero() { -nrm } else { nrm };
        v[0] -= alpha;
        // H = I - tau v v' with tau = 2 / v'v = -1 / (alpha v0).
        let tau = -T::one() / (alpha * v[0]);
        rdiag[k] = alpha;
        let apply = |col: &mut [T]| {
            let col = &mut col[k..h];
            let s = col
                .iter()
                .zip(v.iter())
                .fold(T::zero(), |s, (&a, &b)| s + a * b)
                * tau;
            for (cv, &vv) in col.iter_mut().zip(v.iter()) {
                *cv -= s * vv;
            }
        };
        for col in rest[..(n - k - 1) * h].chunks_exact_mut(h) {
            apply(col);
        }
        for col in y[..n * h].chunks_exact_mut(h) {
            apply(col);
        }
    }
    let mut res2 = T::zero();
    for (j, col) in y[..n * h].chunks_exact(h).enumerate() {
        res2 += norm2(&col[n..h]);
        for i in (0..n).rev() {
            let mut s = col[i];
            for l in i + 1..n {
                s -= m[l * h + i] * x[l * n + j];
            }
            x[i * n + j] = s / rdiag[i];
        }
    }
    (Lstsq::Ok, sqrt(res2))
}
