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
    /// (`quasidef.rs`) instead of by the pivoted sweep, and end the
    /// iteration with squarings instead of its last Newton steps
    /// (`sign.rs`): products, which pay where they vectorize. On the
    /// firmware's scalar FPU a squaring of order 8 costs what the sweep it
    /// replaces does, and the extraction from the denser power cost the
    /// hover CARE 1,742 more instructions (252,337 against 250,595).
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
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), inline)]
pub(super) fn largest_abs<T: RealField + Copy>(x: &[T]) -> T {
    if x.len() < 16 {
        return x.iter().fold(T::zero(), |m, &v| m.max(abs(v)));
    }
    let mut acc = [T::zero(); 8];
    let mut chunks = x.chunks_exact(8);
    let take = |acc: &mut [T; 8], ch: &[T]| {
        for (m, &v) in acc.iter_mut().zip(ch) {
            // A select, not a conditional store: it compiles to `maxpd`
            // (whose operand order passes a NaN `v` over).
            let v = abs(v);
            *m = if v > *m { v } else { *m };
        }
    };
    for ch in &mut chunks {
        take(&mut acc, ch);
    }
    take(&mut acc, chunks.remainder());
    acc.iter()
        .fold(T::zero(), |m, &v| if v > m { v } else { m })
}

/// Whether every entry of `x` is finite; not short-circuiting, so that the
/// test vectorizes.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn all_finite<T: RealField + Copy>(x: &[T]) -> bool {
    x.iter().fold(true, |ok, v| ok & v.is_finite())
}

/// Squared Frobenius norm.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), inline)]
pub(super) fn norm2<T: RealField + Copy, const R: usize, const C: usize>(a: &[[T; C]; R]) -> T {
    // Sixteen sums over the flattened entries, so that the additions form
    // short independent chains (one sum per column of a wide array was
    // compiled into a shuffle of half-registers per row).
    let flat = a.as_flattened();
    let mut acc = [T::zero(); 16];
    let mut chunks = flat.chunks_exact(16);
    for ch in &mut chunks {
        for (s, &v) in acc.iter_mut().zip(ch) {
            *s += v * v;
        }
    }
    for (s, &v) in acc.iter_mut().zip(chunks.remainder()) {
        *s += v * v;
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
    ///
    /// Where the largest magnitude `l` lies in `[2^-60, 2^60]` (data at unit
    /// size, inside the range of `f32` and `f64` with room), the sum is
    /// `sum (x_i / l)^2`, each quotient taken as a product with `1 / l`:
    /// no term overflows (each is at most about 1), a term that underflows
    /// is below `eps^2` of the largest, and one division replaces one per
    /// entry. Elsewhere (tiny or huge data, an infinity) and for a NaN,
    /// the entries are added one by one ([`Self::add`]).
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn sum_of<const R: usize, const C: usize>(a: &[[T; C]; R]) -> Self {
        let flat = a.as_flattened();
        let l = largest_abs(flat);
        let hi = c::<T>((1u64 << 60) as f64);
        if l >= T::one() / hi && l <= hi {
            let inv = T::one() / l;
            // Four sums, so that the additions are not one chain.
            let mut acc = [T::zero(); 4];
            let mut chunks = flat.chunks_exact(4);
            for ch in &mut chunks {
                for (s, &v) in acc.iter_mut().zip(ch) {
                    let r = v * inv;
                    *s += r * r;
                }
            }
            for (s, &v) in acc.iter_mut().zip(chunks.remainder()) {
                let r = v * inv;
                *s += r * r;
            }
            let ssq = (acc[0] + acc[1]) + (acc[2] + acc[3]);
            if ssq.is_finite() {
                return Norm { scale: l, ssq };
            }
        }
        let mut n = Self::new();
        for v in flat {
            n.add(*v);
        }
        n
    }

    /// The Frobenius norm of `a`.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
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
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn log2_approx(x: f64) -> f64 {
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let t = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000) - 1.0;
    e as f64 + t * (1.3465 - 0.3465 * t)
}

/// Exact `2^e` for an integer exponent in the normal range.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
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
///
/// Each pair off the diagonal is set to `(a[i][j] + a[j][i]) / 2`; the
/// diagonal is left as it is. The pairs of two different 4 x 4 tiles are
/// taken a tile at a time, so that a tile's rows and its mirror's are read
/// and written as whole vectors, then the diagonal tiles' and the last
/// columns' pairs one by one. (Only on x86-64 hosts: the firmware's
/// Cortex-M4F has no vector unit, and the tiles would only cost it flash.)
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn symmetrize<T: RealField + Copy, const D: usize>(a: &mut [[T; D]; D]) {
    const B: usize = 4;
    let half: T = c(0.5);
    let tiles = if cfg!(all(feature = "std", target_arch = "x86_64")) {
        D / B
    } else {
        0
    };
    for bi in 0..tiles {
        for bj in bi + 1..tiles {
            let (i0, j0) = (bi * B, bj * B);
            let mut t = [[T::zero(); B]; B];
            for (r, trow) in t.iter_mut().enumerate() {
                for (q, v) in trow.iter_mut().enumerate() {
                    *v = (a[i0 + r][j0 + q] + a[j0 + q][i0 + r]) * half;
                }
            }
            for (r, trow) in t.iter().enumerate() {
                for (q, &v) in trow.iter().enumerate() {
                    a[i0 + r][j0 + q] = v;
                    a[j0 + q][i0 + r] = v;
                }
            }
        }
    }
    let mut pair = |i: usize, j: usize| {
        let v = (a[i][j] + a[j][i]) * half;
        a[i][j] = v;
        a[j][i] = v;
    };
    for bi in 0..tiles {
        for r in 0..B {
            for q in r + 1..B {
                pair(bi * B + r, bi * B + q);
            }
        }
    }
    let edge = tiles * B;
    for j in edge..D {
        for i in 0..j {
            pair(i, j);
        }
    }
}

/// `out = a * b`.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn matmul<T: RealField + Copy, const R: usize, const K: usize, const C: usize>(
    out: &mut [[T; C]; R],
    a: &[[T; K]; R],
    b: &[[T; C]; K],
) {
    // On x86-64 hosts two rows at a time: each row's sums are one
    // dependent chain of additions per entry, and two chains overlap in
    // the vector registers. A zero factor is skipped in its own row only,
    // so each entry sums the same products in the same order as one row
    // at a time would. (The firmware's Cortex-M4F has no vector unit: the
    // pairs only cost it flash.)
    let paired = cfg!(all(feature = "std", target_arch = "x86_64"));
    let rows = if paired { R - R % 2 } else { 0 };
    let mut pairs = out[..rows]
        .chunks_exact_mut(2)
        .zip(a[..rows].chunks_exact(2));
    for (opair, apair) in &mut pairs {
        let (mut o0, mut o1) = ([T::zero(); C], [T::zero(); C]);
        for ((&f0, &f1), brow) in apair[0].iter().zip(&apair[1]).zip(b) {
            match (f0 == T::zero(), f1 == T::zero()) {
                (false, false) => {
                    for ((x0, x1), &bv) in o0.iter_mut().zip(o1.iter_mut()).zip(brow) {
                        *x0 += f0 * bv;
                        *x1 += f1 * bv;
                    }
                }
                (false, true) => o0.iter_mut().zip(brow).for_each(|(x, &bv)| *x += f0 * bv),
                (true, false) => o1.iter_mut().zip(brow).for_each(|(x, &bv)| *x += f1 * bv),
                (true, true) => {}
            }
        }
        opair[0] = o0;
        opair[1] = o1;
    }
    for (orow, arow) in out[rows..].iter_mut().zip(&a[rows..]) {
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

    /// `symmetrize` sets every pair off the diagonal to `(a[i][j] +
    /// a[j][i]) / 2` in every bit and leaves the diagonal, whether the
    /// order is a multiple of its tiles' or not.
    fn symmetrizes<const D: usize>(seed: u64) {
        let mut rng = quad_testkit::rng::Rng::new(seed);
        let mut a = [[0.0; D]; D];
        for v in a.iter_mut().flatten() {
            *v = rng.signed() * 10f64.powi((rng.signed() * 8.0) as i32);
        }
        let mut got = a;
        symmetrize(&mut got);
        for i in 0..D {
            for j in 0..D {
                let want = if i == j {
                    a[i][i]
                } else {
                    (a[i][j] + a[j][i]) * 0.5
                };
                assert_eq!(got[i][j].to_bits(), want.to_bits(), "D {D} ({i}, {j})");
            }
        }
    }

    #[test]
    fn symmetrize_averages_each_pair() {
        symmetrizes::<3>(0x5e_0003);
        symmetrizes::<8>(0x5e_0008);
        symmetrizes::<18>(0x5e_0012);
        symmetrizes::<24>(0x5e_0018);
    }
}
