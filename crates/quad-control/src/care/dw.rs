//! Double-word arithmetic (Dekker 1971) and the Cholesky factor of the
//! input weight `R` it is used for: the few `m x m` operations of the
//! solver whose rounding errors the condition number of `R` amplifies,
//! and the precision-scaled bound on that condition number.

use super::dense::{abs, c, exp2_int, log2_approx, madd, sqrt, Isa, MMAX};
use nalgebra::RealField;

/// A double-word number `hi + lo` with `|lo| <= ulp(hi)`: about twice the
/// working precision from working-precision operations alone (Dekker
/// 1971, "A floating-point technique for extending the available
/// precision"; Knuth's TwoSum), for the few `m x m` operations whose
/// rounding errors would be amplified by the condition number of `R`.
#[derive(Clone, Copy)]
pub(super) struct Dw<T> {
    pub(super) hi: T,
    pub(super) lo: T,
}

/// `s + e = a + b` exactly (Knuth's TwoSum, no branch).
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), inline)]
fn two_sum<T: RealField + Copy>(a: T, b: T) -> (T, T) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Veltkamp's splitting constant `2^ceil(p/2) + 1` of a `p`-bit mantissa
/// (`T::default_epsilon() = 2^(1-p)`).
pub(super) fn splitter<T: RealField + Copy>() -> T {
    let eps = nalgebra::try_convert::<T, f64>(T::default_epsilon()).unwrap_or(f64::EPSILON);
    let p = (1.0 - log2_approx(eps) + 0.5) as i64;
    c::<T>(exp2_int((p + 1) / 2).unwrap_or(134_217_728.0) + 1.0)
}

/// `p + e = a b` exactly for `|a|, |b|` well inside the range: with one
/// fused multiply-add, `e = fl(a b - p)`, where the instance has FMA
/// ([`Isa::FMA`]); otherwise Dekker's TwoProduct with Veltkamp's splitting.
/// Both give the exact error of the product, so the same bits.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
#[cfg_attr(not(all(feature = "std", target_arch = "x86_64")), inline)]
fn two_prod<T: RealField + Copy, I: Isa>(a: T, b: T, split: T) -> (T, T) {
    let p = a * b;
    if I::FMA {
        return (p, madd::<T, I>(a, b, -p));
    }
    let sp = |x: T| {
        let t = split * x;
        let hi = t - (t - x);
        (hi, x - hi)
    };
    let ((ah, al), (bh, bl)) = (sp(a), sp(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

impl<T: RealField + Copy> Dw<T> {
    pub(super) fn of(x: T) -> Self {
        Dw {
            hi: x,
            lo: T::zero(),
        }
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    fn norm(hi: T, lo: T) -> Self {
        let s = hi + lo;
        Dw {
            hi: s,
            lo: lo - (s - hi),
        }
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn add(self, o: Self) -> Self {
        let (s, e) = two_sum(self.hi, o.hi);
        Self::norm(s, e + (self.lo + o.lo))
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn neg(self) -> Self {
        Dw {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn mul<I: Isa>(self, o: Self, split: T) -> Self {
        let (p, e) = two_prod::<T, I>(self.hi, o.hi, split);
        Self::norm(p, e + (self.hi * o.lo + self.lo * o.hi))
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn div<I: Isa>(self, o: Self, split: T) -> Self {
        let q1 = self.hi / o.hi;
        let r = self.add(o.mul::<I>(Dw::of(q1), split).neg());
        Self::norm(q1, r.hi / o.hi)
    }

    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn sqrt<I: Isa>(self, split: T) -> Self {
        let r = sqrt(self.hi);
        if !(r > T::zero()) {
            return Dw::of(r);
        }
        let (p, e) = two_prod::<T, I>(r, r, split);
        Self::norm(r, (((self.hi - p) - e) + self.lo) / (r + r))
    }
}

/// Largest condition number `kappa_2(R)` that [`cholesky_dw`] accepts for
/// an `m x m` `R` in the precision of `T`: `1 / (16 m eps)`, about `1.4e14`
/// (`m = 2`) and `7.0e13` (`m = 4`) in `f64`, `2.6e5` and `1.3e5` in `f32`.
///
/// `G = B R^-1 B'` is formed from a double-word factor: `L L' = R + E`
/// with `|E| <= c m eps^2 |R|` (Higham 2002, Thm. 10.3, in a unit roundoff
/// of order `eps^2`), so the relative error of `G` is about
///
/// ```text
/// kappa(R) m eps^2  +  m eps        (factor, then the rounding of W = B L^-T)
/// ```
///
/// and `kappa(R) <= 1 / (16 m eps)` keeps the first term at most `eps / 16`,
/// below the residual target `16 eps`
/// ([`residual_target`](super::CareOptions::residual_target)) that the
/// reported residual is measured against: the `G` the solver certifies its `P` for is `B R^-1 B'`
/// to working precision, so the reported residual is the residual of the
/// caller's equation. It is also the point where `R` is singular to working
/// precision: a relative change of `16 m eps` in its entries can make an
/// `R` of that condition number singular, so beyond it `R^-1` is not
/// determined by the data as stored.
pub(super) fn max_r_condition<T: RealField + Copy>(m: usize) -> T {
    T::one() / (T::default_epsilon() * c(16.0 * m.max(1) as f64))
}

/// Cholesky factor `L` (lower) of the leading `m x m` block of `r`, in
/// double-word arithmetic ([`Dw`]), or `None` when `r` is not positive
/// definite or its condition number may exceed [`max_r_condition`].
///
/// A working-precision factor is the exact factor of `R + E` with
/// `|E| <= m eps |R|`, which moves `R^-1` (and `G = B R^-1 B'`) by a
/// relative `cond(R) eps`: `1e-6` at a condition number of `1e10` (two
/// inputs that act almost alike), far above the residual the solver
/// certifies. In double-word arithmetic that error is `cond(R) eps^2`.
///
/// The condition number is bounded from the pivots `d_j = l_jj^2`,
/// without an eigenvalue computation: with `rho = ||R||_inf` (the largest
/// absolute row sum, at least `lambda_max`) and
/// `det R = prod d_j = prod lambda_i >= lambda_min lambda_max^(m-1)`,
///
/// ```text
/// kappa_2(R) = lambda_max / lambda_min <= rho^m / det R = prod_j (rho / d_j),
/// ```
///
/// each factor at least 1. The bound exceeds `kappa` by
/// `(rho / lambda_max)^m <= m^(m/2)` times `lambda_max / lambda_i` over
/// the other eigenvalues: for CAREX 2.2's `R = [1 + e, 1; 1, 1]` it is
/// `(2 + e)^2 / e`, `kappa (1 + O(e))`; for a diagonal `R` it is at most
/// `(max r_jj / min r_jj)^m`.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn cholesky_dw<T: RealField + Copy, I: Isa>(
    r: &[[T; MMAX]; MMAX],
    m: usize,
) -> Option<[[Dw<T>; MMAX]; MMAX]> {
    let split = splitter::<T>();
    let mut l = [[Dw::of(T::zero()); MMAX]; MMAX];
    let m = m.min(MMAX);
    let mut rho = T::zero();
    for row in r.iter().take(m) {
        rho = rho.max(row[..m].iter().fold(T::zero(), |s, &v| s + abs(v)));
    }
    let kmax = max_r_condition::<T>(m);
    let mut kappa = T::one();
    for j in 0..m {
        let mut s = Dw::of(r[j][j]);
        for k in 0..j {
            s = s.add(l[j][k].mul::<I>(l[j][k], split).neg());
        }
        // Written so that NaN fails too; an infinite factor fails the bound.
        kappa *= rho / s.hi;
        if !(s.hi > T::zero() && s.hi.is_finite() && kappa <= kmax) {
            return None;
        }
        let ljj = s.sqrt::<I>(split);
        l[j][j] = ljj;
        for i in j + 1..m {
            let mut s = Dw::of(r[i][j]);
            for k in 0..j {
                s = s.add(l[i][k].mul::<I>(l[j][k], split).neg());
            }
            l[i][j] = s.div::<I>(ljj, split);
        }
    }
    Some(l)
}
