//! Dense kernels on fixed-size arrays.
//!
//! The kernels are generic over the exact matrix order (`[[T; D]; D]`), so
//! after monomorphization every loop has a compile-time trip count and the
//! compiler unrolls and vectorizes it without bounds checks, and a small
//! block touches only as much memory as it needs.

use nalgebra::{ComplexField, RealField};

/// Largest number of states of one decoupled block.
pub(super) const NMAX: usize = 12;
/// Largest number of states of the whole problem: its blocks must still
/// have at most [`NMAX`] states each.
pub(super) const NTOTAL: usize = 16;
/// Largest number of inputs.
pub(super) const MMAX: usize = 4;

/// How an instance of the hot kernels (the sign iteration with its sweep,
/// the least squares) is compiled: [`Baseline`] everywhere, and on x86-64
/// hosts with `std` a vector instance chosen at run time (`isa.rs`).
pub(super) trait Isa {
    /// Sweep two 1 x 1 pivots per pass where the pivoting rule allows
    /// (`sweep::sweep_row2`): the same bits, half the loads and stores,
    /// which pays only with registers wide enough to hold two pivot rows.
    const FUSE: bool;
    /// Fuse `a b + c` into one rounding ([`madd`]): fewer instructions and
    /// a different last bit, so only for instances compiled for FMA.
    const FMA: bool;
    /// Invert the sign iteration's quasidefinite iterates by blocks
    /// (`quasidef.rs`) instead of by the pivoted sweep: products of half
    /// the order, which pay where they vectorize.
    const BLOCKS: bool;
}

/// The instance for the build's own target.
pub(super) struct Baseline;

impl Isa for Baseline {
    const FUSE: bool = false;
    const FMA: bool = false;
    const BLOCKS: bool = false;
}

/// Test instances: [`Baseline`] with two pivots per sweep pass, which must
/// give its bits, and with FMA and the block inverse of the quasidefinite
/// iterates too, which the [`Isa`] instance compiled for AVX2 and FMA
/// must give bit for bit (a fused multiply-add rounds the same in software
/// and in hardware), on any host.
#[cfg(test)]
pub(super) struct Fused<const FMA: bool, const BLOCKS: bool>;

#[cfg(test)]
impl<const FMA_: bool, const BLOCKS_: bool> Isa for Fused<FMA_, BLOCKS_> {
    const FUSE: bool = true;
    const FMA: bool = FMA_;
    const BLOCKS: bool = BLOCKS_;
}

/// `a b + c`, with one rounding in an instance compiled for FMA
/// ([`Isa::FMA`]) and two otherwise. `madd(-w, v, x)` without FMA has the
/// bits of `x - w v`: negation is exact and addition commutes.
#[inline(always)]
pub(super) fn madd<T: RealField + Copy, I: Isa>(a: T, b: T, c: T) -> T {
    if I::FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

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

/// The largest `|x_i|`, NaN entries passed over (as by `max`), with eight
/// running maxima so that the comparisons do not form one chain of
/// dependent instructions (a short slice in one chain: the eight cost it
/// more than they save).
#[inline]
pub(super) fn largest_abs<T: RealField + Copy>(x: &[T]) -> T {
    if x.len() < 16 {
        return x.iter().fold(T::zero(), |m, &v| m.max(abs(v)));
    }
    let mut acc = [T::zero(); 8];
    let mut chunks = x.chunks_exact(8);
    let take = |acc: &mut [T; 8], ch: &[T]| {
        for (m, &v) in acc.iter_mut().zip(ch) {
            let v = abs(v);
            if v > *m {
                *m = v;
            }
        }
    };
    for ch in &mut chunks {
        take(&mut acc, ch);
    }
    take(&mut acc, chunks.remainder());
    acc.iter()
        .fold(T::zero(), |m, &v| if v > m { v } else { m })
}

/// Squared Frobenius norm.
#[inline]
pub(super) fn norm2<T: RealField + Copy, const R: usize, const C: usize>(a: &[[T; C]; R]) -> T {
    // One accumulator per column keeps the sum from being latency-bound.
    let mut acc = [T::zero(); C];
    for row in a {
        for (s, &v) in acc.iter_mut().zip(row) {
            *s += v * v;
        }
    }
    acc.iter().fold(T::zero(), |s, &v| s + v)
}

/// A Frobenius norm accumulated without squaring: the sum of squares is
/// kept as `scale^2 * ssq` with `scale` the largest magnitude so far, so
/// entries far below `sqrt(MIN_POSITIVE)` (1.5e-154 in f64, 1.1e-19 in f32)
/// or far above `sqrt(MAX)` neither vanish nor overflow when squared (the
/// scaled sum of squares of LAPACK's `dlassq`, after Hammarling). Slower
/// than [`norm2`] by a division per entry, so it is used where a norm
/// decides (residuals, balancing, the `Q = 0` test), not inside iterations
/// on data of unit size.
#[derive(Clone, Copy)]
pub(super) struct Norm<T> {
    scale: T,
    ssq: T,
}

impl<T: RealField + Copy> Norm<T> {
    pub(super) fn new() -> Self {
        Norm {
            scale: T::zero(),
            ssq: T::one(),
        }
    }

    /// Adds `x^2` to the sum.
    #[inline]
    pub(super) fn add(&mut self, x: T) {
        let a = abs(x);
        if a > self.scale {
            let r = self.scale / a;
            self.ssq = T::one() + self.ssq * r * r;
            self.scale = a;
        } else if a > T::zero() {
            let r = a / self.scale;
            self.ssq += r * r;
        } else if !(a == T::zero()) {
            // NaN: poison the sum.
            self.scale = a;
        }
    }

    /// Adds the terms of `other` to the sum (the norm of two disjoint sets
    /// of entries, such as the blocks of a block-diagonal matrix).
    #[inline]
    pub(super) fn merge(&mut self, other: &Self) {
        if other.scale > self.scale {
            let r = self.scale / other.scale;
            self.ssq = other.ssq + self.ssq * r * r;
            self.scale = other.scale;
        } else if other.scale > T::zero() {
            let r = other.scale / self.scale;
            self.ssq += other.ssq * r * r;
        } else if !(other.scale == T::zero()) {
            self.scale = other.scale;
        }
    }

    /// The norm of the single term `x`.
    pub(super) fn single(x: T) -> Self {
        let mut n = Self::new();
        n.add(x);
        n
    }

    /// `sqrt` of the sum: 0 exactly when every term was 0. It can overflow
    /// where every term is finite (the norm of `d` entries is up to
    /// `sqrt(d)` times the largest); [`Self::ratio`] and [`Self::over`]
    /// do not.
    pub(super) fn value(&self) -> T {
        self.scale * sqrt(self.ssq)
    }

    /// Whether every term was 0 (false for NaN).
    pub(super) fn is_zero(&self) -> bool {
        self.scale == T::zero()
    }

    /// The largest magnitude added (NaN if a NaN was).
    pub(super) fn largest(&self) -> T {
        self.scale
    }

    /// `value() / d`, as `(scale / d) sqrt(ssq)`: finite for a finite
    /// quotient even where `value()` itself overflows.
    pub(super) fn over(&self, d: T) -> T {
        (self.scale / d) * sqrt(self.ssq)
    }

    /// `self.value() / den.value()` without forming either value: the
    /// quotient of the scales times `sqrt(ssq / den.ssq)`, whose factors
    /// lie in `[1, d]` for `d` terms.
    pub(super) fn ratio(&self, den: &Self) -> T {
        self.over(den.scale) / sqrt(den.ssq)
    }

    /// The norm of the entries of `a`, as a sum.
    pub(super) fn sum_of<const R: usize, const C: usize>(a: &[[T; C]; R]) -> Self {
        let mut n = Self::new();
        for v in a.iter().flatten() {
            n.add(*v);
        }
        n
    }

    /// The Frobenius norm of `a`.
    pub(super) fn of<const R: usize, const C: usize>(a: &[[T; C]; R]) -> T {
        Self::sum_of(a).value()
    }
}

/// The relative residual `rn / (nq + 2 na pn + ng pn^2)` of a CARE from
/// the Frobenius norms of the residual, `Q`, `A`, `G` and `P`; 0 for a zero
/// residual, NaN if a norm is NaN or a norm of the data infinite.
///
/// Divided through by `pn`, so that `ng pn^2` cannot overflow when `P` is
/// near the top of the range (with `P` of 6e307 the undivided denominator
/// is infinite and a residual of 1e-11 would read as 0). `rn` and `pn` are
/// kept as scaled sums and only their quotients are formed
/// ([`Norm::ratio`]): `pn` itself overflows when several entries of `P`
/// are near the top (fuzz/corpus/care/regress-care-norm-of-p-overflows:
/// entries up to 6.96e307, `||P||_F` = 1.99e308 > `f64::MAX`), and
/// dividing by the infinite norm reported an inexact `P` (residual 2.1e-6
/// in 60-digit arithmetic) as exact, so it was neither refined nor
/// refused. Should `ng pn` overflow, the quotient is divided by `pn` once
/// more: `(rn / pn^2) / (nq / pn^2 + 2 na / pn + ng)`.
pub(super) fn relative_residual<T: RealField + Copy>(
    rn: &Norm<T>,
    nq: T,
    na: T,
    ng: T,
    pn: &Norm<T>,
) -> T {
    if rn.is_zero() {
        return T::zero();
    }
    if !(nq.is_finite() && na.is_finite() && ng.is_finite()) {
        // An infinite norm of the data would make any residual look small.
        return T::zero() / T::zero();
    }
    let nq = Norm::single(nq);
    if pn.is_zero() {
        rn.ratio(&nq)
    } else {
        let two = c::<T>(2.0);
        let (r1, q1) = (rn.ratio(pn), nq.ratio(pn));
        let den = q1 + two * na + ng * pn.value();
        if den.is_finite() {
            r1 / den
        } else {
            let over_p = |x: T| Norm::single(x).ratio(pn);
            over_p(r1) / (over_p(q1) + two * over_p(na) + ng)
        }
    }
}

/// `|det|` of a factorized matrix as `mant * 2^(32 exp)`, so that a product
/// of up to 24 pivots cannot overflow or underflow before its root is taken.
#[derive(Clone, Copy)]
pub(super) struct AbsDet<T> {
    mant: T,
    exp: i32,
}

impl<T: RealField + Copy> AbsDet<T> {
    pub(super) fn one() -> Self {
        AbsDet {
            mant: T::one(),
            exp: 0,
        }
    }

    #[inline]
    pub(super) fn mul(&mut self, v: T) {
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
    ///
    /// Any positive scale keeps the iteration exact, but the root is taken
    /// in full precision all the same: when all eigenvalues share one
    /// modulus (Butterworth patterns, common in LQR) Byers' exact scale makes
    /// the iteration land on the sign in a few steps, and a scale off by
    /// even 1e-6 costs a whole extra step.
    pub(super) fn root(&self, d: usize) -> Option<T> {
        let ln_big: T = c(32.0 * core::f64::consts::LN_2);
        let e: T = c(f64::from(self.exp));
        let d: T = c(d as f64);
        let r = ((self.mant.ln() + e * ln_big) / d).exp();
        (r.is_finite() && r > T::zero()).then_some(r)
    }
}

/// `log2 x` for a positive normal `x`, within 0.01: the exponent field plus
/// a quadratic in the mantissa `1 + t` that is exact at `t = 0, 1`.
pub(super) fn log2_approx(x: f64) -> f64 {
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let t = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000) - 1.0;
    e as f64 + t * (1.3465 - 0.3465 * t)
}

/// Exact `2^e` for an integer exponent in the normal range.
pub(super) fn exp2_int(e: i64) -> Option<f64> {
    (-1022..=1023)
        .contains(&e)
        .then(|| f64::from_bits(((e + 1023) as u64) << 52))
}

/// Inverts `a` in place by Gauss-Jordan elimination with partial pivoting
/// and returns `|det a|`.
///
/// Gauss-Jordan rather than LU and two triangular solves: the same `d^3`
/// multiply-adds, but each as a contiguous row update, in one pass. Fails
/// when a pivot is not above `piv_tol` (numerically singular, or NaN).
pub(super) fn invert<T: RealField + Copy, const D: usize>(
    a: &mut [[T; D]; D],
    piv_tol: T,
) -> Result<AbsDet<T>, ()> {
    let mut perm = [0usize; D];
    let mut det = AbsDet::one();
    for k in 0..D {
        let mut p = k;
        let mut best = abs(a[k][k]);
        for (i, row) in a.iter().enumerate().skip(k + 1) {
            let v = abs(row[k]);
            if v > best {
                best = v;
                p = i;
            }
        }
        // Written so that NaN fails too.
        if !(best > piv_tol) {
            return Err(());
        }
        a.swap(k, p);
        perm[k] = p;
        det.mul(best);
        let inv = T::one() / a[k][k];
        a[k][k] = T::one();
        for v in a[k].iter_mut() {
            *v *= inv;
        }
        let prow = a[k];
        for (i, row) in a.iter_mut().enumerate() {
            let f = row[k];
            // Hamiltonians of hover-like systems are sparse in the first
            // iterations; skipping zero multipliers is exact.
            if i == k || f == T::zero() {
                continue;
            }
            row[k] = T::zero();
            for (r, &pv) in row.iter_mut().zip(prow.iter()) {
                *r -= f * pv;
            }
        }
    }
    for k in (0..D).rev() {
        let p = perm[k];
        if p != k {
            for row in a.iter_mut() {
                row.swap(k, p);
            }
        }
    }
    Ok(det)
}

/// Copies the upper triangle of `a` into its lower triangle.
pub(super) fn mirror_upper<T: Copy, const D: usize>(a: &mut [[T; D]; D]) {
    for i in 0..D {
        for j in 0..i {
            a[i][j] = a[j][i];
        }
    }
}

/// A random symmetric matrix of [`quad_testkit::rng::Rng::signed`]
/// entries, drawn row by row over the upper triangle.
#[cfg(test)]
pub(super) fn random_symmetric<const D: usize>(rng: &mut quad_testkit::rng::Rng) -> [[f64; D]; D] {
    let mut a = [[0.0; D]; D];
    for i in 0..D {
        for j in i..D {
            let v = rng.signed();
            a[i][j] = v;
            a[j][i] = v;
        }
    }
    a
}

/// Replaces the square `a` by `(a + a') / 2`.
pub(super) fn symmetrize<T: RealField + Copy, const D: usize>(a: &mut [[T; D]; D]) {
    let half: T = c(0.5);
    for i in 0..D {
        for j in i + 1..D {
            let v = (a[i][j] + a[j][i]) * half;
            a[i][j] = v;
            a[j][i] = v;
        }
    }
}

/// `out = a * b`.
pub(super) fn matmul<T: RealField + Copy, const R: usize, const K: usize, const C: usize>(
    out: &mut [[T; C]; R],
    a: &[[T; K]; R],
    b: &[[T; C]; K],
) {
    for (orow, arow) in out.iter_mut().zip(a) {
        *orow = [T::zero(); C];
        for (&f, brow) in arow.iter().zip(b) {
            if f == T::zero() {
                continue;
            }
            for (o, &bv) in orow.iter_mut().zip(brow) {
                *o += f * bv;
            }
        }
    }
}

/// Whether the unpivoted Cholesky factorization of `q` finds every pivot
/// above `tol` (then `q` is positive definite).
fn is_pd_plain<T: RealField + Copy, const N: usize>(q: &[[T; N]; N], tol: T) -> bool {
    let mut w = *q;
    for k in 0..N {
        let piv = w[k][k];
        if !(piv > tol) {
            return false;
        }
        let inv = T::one() / piv;
        let prow = w[k];
        for row in w[k + 1..].iter_mut() {
            let f = row[k] * inv;
            for (x, &pv) in row[k + 1..].iter_mut().zip(&prow[k + 1..]) {
                *x -= f * pv;
            }
        }
    }
    true
}

/// Whether the symmetric `q` is positive semidefinite up to rounding: a
/// Cholesky factorization with diagonal pivoting (Higham, "Accuracy and
/// Stability of Numerical Algorithms", 2002, ch. 10) that stops when the
/// remaining diagonal is at rounding level and then requires the whole
/// remaining Schur complement to be at rounding level.
pub(super) fn is_psd<T: RealField + Copy, const N: usize>(q: &[[T; N]; N]) -> bool {
    let qmax = q.iter().flatten().fold(T::zero(), |s, &v| s.max(abs(v)));
    let tol = qmax * T::default_epsilon() * c(100.0 * N as f64);
    // A definite Q (the common case) passes a plain Cholesky factorization,
    // which needs neither the pivot search nor the interchanges.
    if is_pd_plain(q, tol) {
        return true;
    }
    let mut w = *q;
    for k in 0..N {
        let mut p = k;
        for i in k + 1..N {
            if w[i][i] > w[p][p] {
                p = i;
            }
        }
        let piv = w[p][p];
        if piv <= tol {
            return w[k..]
                .iter()
                .all(|row| row[k..].iter().all(|&v| abs(v) <= tol));
        }
        w.swap(k, p);
        for row in w.iter_mut() {
            row.swap(k, p);
        }
        let prow = w[k];
        for row in w[k + 1..].iter_mut() {
            let f = row[k] / piv;
            for (x, &pv) in row[k + 1..].iter_mut().zip(&prow[k + 1..]) {
                *x -= f * pv;
            }
        }
    }
    true
}

/// `x . y` with four partial sums, so that the additions do not form one
/// latency-bound chain.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn dot<T: RealField + Copy, I: Isa>(x: &[T], y: &[T]) -> T {
    if x.len() < 8 {
        return x
            .iter()
            .zip(y)
            .fold(T::zero(), |s, (&p, &q)| madd::<T, I>(p, q, s));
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

/// Least-squares solution of the `H x N` system `M X = Y` (`N` right-hand
/// sides) by Householder QR (Golub & Van Loan, "Matrix Computations",
/// ch. 5).
///
/// `m` and `y` hold the columns (`m[j]` is column `j`) and are overwritten;
/// `x` receives the `N x N` solution. A diagonal entry of `R` not above
/// `rank_tol` means numerical rank deficiency (`None`); otherwise returns
/// the Frobenius norm of the residual `M X - Y`.
///
/// On x86-64 hosts with `std`, an instance compiled for AVX2 and FMA runs
/// where the processor has both (`isa.rs`).
pub(super) fn lstsq<T: RealField + Copy, const H: usize, const N: usize>(
    m: &mut [[T; H]; N],
    y: &mut [[T; H]; N],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if H >= super::isa::MIN_ORDER {
        if let Some(r) = super::isa::lstsq(m, y, x, rank_tol) {
            return r;
        }
    }
    lstsq_body::<T, H, N, Baseline>(m, y, x, rank_tol)
}

/// [`lstsq`] itself, inlined into the vector instance where there is one.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn lstsq_body<T: RealField + Copy, const H: usize, const N: usize, I: Isa>(
    m: &mut [[T; H]; N],
    y: &mut [[T; H]; N],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    let mut rdiag = [T::zero(); N];
    for k in 0..N {
        let (done, rest) = m.split_at_mut(k + 1);
        let v = &mut done[k][k..];
        let nrm = sqrt(dot::<T, I>(v, v));
        if !(nrm > rank_tol) {
            return None;
        }
        let alpha = if v[0] > T::zero() { -nrm } else { nrm };
        v[0] -= alpha;
        // H = I - tau v v' with tau = 2 / v'v = -1 / (alpha v0).
        let tau = -T::one() / (alpha * v[0]);
        rdiag[k] = alpha;
        let v: &[T] = v;
        // A function inlined where there is a vector instance (`isa.rs`),
        // which must contain this, its hot part; a closure passed to
        // `for_each` was not inlined.
        #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
        fn reflect<T: RealField + Copy, const H: usize, I: Isa>(
            col: &mut [T; H],
            k: usize,
            v: &[T],
            tau: T,
        ) {
            let col = &mut col[k..];
            let s = dot::<T, I>(col, v) * tau;
            for (cv, &vv) in col.iter_mut().zip(v) {
                *cv = madd::<T, I>(-s, vv, *cv);
            }
        }
        for col in rest.iter_mut() {
            reflect::<T, H, I>(col, k, v, tau);
        }
        for col in y.iter_mut() {
            reflect::<T, H, I>(col, k, v, tau);
        }
    }
    let mut rinv = [T::zero(); N];
    for (ri, &d) in rinv.iter_mut().zip(&rdiag) {
        *ri = T::one() / d;
    }
    let mut res2 = T::zero();
    for (j, col) in y.iter().enumerate() {
        res2 += col[N..].iter().fold(T::zero(), |s, &a| s + a * a);
        for i in (0..N).rev() {
            let mut s = col[i];
            for l in i + 1..N {
                s -= m[l][i] * x[l][j];
            }
            x[i][j] = s * rinv[i];
        }
    }
    Some(sqrt(res2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_matrices_are_refused() {
        let mut a = [[1.0f64, 2.0], [2.0, 4.0]];
        assert!(invert(&mut a, 1e-14).is_err());
        let mut a = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(invert(&mut a, 1e-14).is_err());
    }
}
