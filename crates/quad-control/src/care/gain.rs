//! `G = B R^-1 B'` and the gain `K = R^-1 B' P` of one block, through the
//! Cholesky factor of `R`.

use super::dense::{Baseline, Isa, MMAX};
use super::dw::{cholesky_dw, splitter, Dw};
use super::graph::power_of_two_near;
use super::CareError;
use nalgebra::RealField;

/// The diagonal of `D` and the factor `L` of `D R D` ([`factor_r`]).
type Factor<T> = ([T; MMAX], [[Dw<T>; MMAX]; MMAX]);

/// The equilibration `D` of the leading `m x m` block of `r` (powers of
/// two near `r_jj^(-1/2)`, exact) and the double-word Cholesky factor `L`
/// of `D R D` ([`cholesky_dw`]), or [`CareError::RNotPositiveDefinite`]
/// for an `R` that is not positive definite or whose `D R D` may have a
/// condition number above
/// [`max_r_condition`](super::dw::max_r_condition). Scaling the inputs
/// by `D` (`B -> B D`, `R -> D R D`) changes neither `G` nor `P`, so the
/// bound is on the condition number that the inputs' units do not make.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn factor_r<T: RealField + Copy, I: Isa>(
    r: &[[T; MMAX]; MMAX],
    m: usize,
) -> Result<Factor<T>, CareError> {
    let m = m.min(MMAX);
    let mut d = [T::one(); MMAX];
    for j in 0..m {
        if !(r[j][j] > T::zero()) {
            return Err(CareError::RNotPositiveDefinite);
        }
        d[j] = power_of_two_near(T::one() / super::dense::sqrt(r[j][j]));
    }
    let mut rs = [[T::zero(); MMAX]; MMAX];
    for i in 0..m {
        for j in 0..m {
            rs[i][j] = d[i] * r[i][j] * d[j];
        }
    }
    let l = cholesky_dw::<T, I>(&rs, m).ok_or(CareError::RNotPositiveDefinite)?;
    Ok((d, l))
}

/// `G = B R^-1 B'` through the Cholesky factor of the equilibrated
/// `D R D = L L'` (`D` diagonal, powers of two near `r_jj^(-1/2)`, exact):
/// with `W = B D L^-T`, `G = W W'` is symmetric by construction, and
/// `K = D L^-T (W' P)` reuses `W`. `L` and `W` are computed in
/// double-word arithmetic ([`cholesky_dw`]), so that `G` stays accurate
/// to working precision for an equilibrated `D R D` of condition number up
/// to [`max_r_condition`](super::dw::max_r_condition) `= 1 / (16 m eps)`
/// (`1.4e14` for two inputs in `f64`, `2.6e5` in `f32`); a worse
/// conditioned `R` is refused ([`factor_r`]).
pub(super) struct Gain<T, const N: usize> {
    /// Number of inputs of the block.
    pub(super) m: usize,
    /// `L` rounded to working precision, lower triangular.
    l: [[T; MMAX]; MMAX],
    /// The diagonal of `D`.
    d: [T; MMAX],
    /// `W`, `N x m`.
    pub(super) w: [[T; MMAX]; N],
}

impl<T: RealField + Copy, const N: usize> Gain<T, N> {
    /// No inputs yet ([`Self::factor`] fills it).
    pub(super) fn zeroed() -> Self {
        Gain {
            m: 0,
            l: [[T::zero(); MMAX]; MMAX],
            d: [T::one(); MMAX],
            w: [[T::zero(); MMAX]; N],
        }
    }

    /// `L` (Cholesky of `D R D`, or [`CareError::RNotPositiveDefinite`])
    /// and `W = B D L^-T` for the `m` inputs of `b` and `r`, in place.
    ///
    /// On x86-64 hosts with the `std` feature an instance compiled for AVX2
    /// and FMA runs where the processor has both (`isa.rs`): its
    /// double-word products take one fused multiply-add each instead of
    /// Dekker's splitting, with the same bits.
    pub(super) fn factor(
        &mut self,
        b: &[[T; MMAX]; N],
        r: &[[T; MMAX]; MMAX],
        m: usize,
    ) -> Result<(), CareError> {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if N >= super::isa::MIN_ORDER / 2 {
            if let Some(res) = super::isa::gain_factor(self, b, r, m) {
                return res;
            }
        }
        self.factor_body::<Baseline>(b, r, m)
    }

    /// [`Self::factor`] itself, for the instance `I`.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn factor_body<I: Isa>(
        &mut self,
        b: &[[T; MMAX]; N],
        r: &[[T; MMAX]; MMAX],
        m: usize,
    ) -> Result<(), CareError> {
        let m = m.min(MMAX);
        let (d, l) = factor_r::<T, I>(r, m)?;
        let split = splitter::<T>();
        // Row i of W solves L w_i' = D b_i' (forward substitution), each
        // row scaled by a power of two so that the splitting of Dekker's
        // product cannot overflow. The rows are independent: they are
        // substituted in lockstep (column j of every row, then column
        // j + 1), held by columns (`hi[j][i]`, `lo[j][i]` for row i), so
        // that the double-word operations of all rows are one vector loop
        // over the rows; each row sees the same operations in the same
        // order as alone.
        let mut sigma = [T::one(); N];
        let mut hi = [[T::zero(); N]; MMAX];
        let mut lo = [[T::zero(); N]; MMAX];
        for (i, (s, brow)) in sigma.iter_mut().zip(b).enumerate() {
            let bmax = brow[..m]
                .iter()
                .fold(T::zero(), |s, &v| s.max(super::dense::abs(v)));
            *s = power_of_two_near(bmax);
            for j in 0..m {
                hi[j][i] = brow[j] / *s * d[j];
            }
        }
        for j in 0..m {
            let ljj = l[j][j];
            let (done, rest) = hi.split_at_mut(j);
            let (done_lo, rest_lo) = lo.split_at_mut(j);
            let (xh, xl) = (&mut rest[0], &mut rest_lo[0]);
            for (k, (kh, kl)) in done.iter().zip(done_lo.iter()).enumerate() {
                let ljk = l[j][k];
                for (((h, lw), &ph), &pl) in xh.iter_mut().zip(xl.iter_mut()).zip(kh).zip(kl) {
                    let s = Dw { hi: *h, lo: *lw };
                    let t = s.add(ljk.mul::<I>(Dw { hi: ph, lo: pl }, split).neg());
                    (*h, *lw) = (t.hi, t.lo);
                }
            }
            for (h, lw) in xh.iter_mut().zip(xl.iter_mut()) {
                let t = Dw { hi: *h, lo: *lw }.div::<I>(ljj, split);
                (*h, *lw) = (t.hi, t.lo);
            }
        }
        for (i, (wrow, &s)) in self.w.iter_mut().zip(&sigma).enumerate() {
            for j in 0..m {
                wrow[j] = hi[j][i] * s;
            }
        }
        self.m = m;
        for i in 0..MMAX {
            for j in 0..MMAX {
                self.l[i][j] = l[i][j].hi;
            }
        }
        self.d = d;
        Ok(())
    }

    /// `G = W W'` into `g`, symmetric by construction.
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn g_into(&self, g: &mut [[T; N]; N]) {
        // Entry (i, j) is the sum over k of w[i][k] w[j][k] in the order of
        // k, accumulated for a whole row at a time so that the loop over j
        // vectorizes; (j, i) sums the same products in the same order, so
        // `g` is symmetric in every bit.
        // The columns of W as rows, so that the loop over j reads them
        // contiguously.
        let m = self.m;
        let mut wt = [[T::zero(); N]; MMAX];
        for (j, wj) in self.w.iter().enumerate() {
            for (col, &v) in wt.iter_mut().zip(wj) {
                col[j] = v;
            }
        }
        for (grow, wi) in g.iter_mut().zip(&self.w) {
            *grow = [T::zero(); N];
            for (&f, col) in wi[..m].iter().zip(&wt) {
                for (x, &v) in grow.iter_mut().zip(col) {
                    *x += f * v;
                }
            }
        }
    }

    /// `W' P` (`m x N`, rows beyond `m` zero).
    #[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
    pub(super) fn wtp(&self, p: &[[T; N]; N]) -> [[T; N]; MMAX] {
        let mut v = [[T::zero(); N]; MMAX];
        for (wrow, prow) in self.w.iter().zip(p) {
            for (vrow, &f) in v.iter_mut().zip(&wrow[..self.m]) {
                for (x, &pv) in vrow.iter_mut().zip(prow) {
                    *x += f * pv;
                }
            }
        }
        v
    }

    /// `K = D L^-T V` by back substitution on `L'`.
    pub(super) fn gain(&self, v: &[[T; N]; MMAX]) -> [[T; N]; MMAX] {
        let mut k = [[T::zero(); N]; MMAX];
        for i in (0..self.m).rev() {
            let mut row = v[i];
            for l in i + 1..self.m {
                let f = self.l[l][i];
                for (x, &kv) in row.iter_mut().zip(&k[l]) {
                    *x -= f * kv;
                }
            }
            let d = T::one() / self.l[i][i];
            for x in row.iter_mut() {
                *x *= d;
            }
            k[i] = row;
        }
        for (row, &d) in k.iter_mut().zip(&self.d) {
            for x in row.iter_mut() {
                *x *= d;
            }
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::super::dense::Fused;
    use super::*;
    use quad_testkit::rng::Rng;

    /// A random `B` and an `R = C C' + e I` of condition number up to about
    /// `1 / e`, in `T`.
    fn problem<T: RealField + Copy, const N: usize>(
        rng: &mut Rng,
        m: usize,
        e: f64,
    ) -> ([[T; MMAX]; N], [[T; MMAX]; MMAX]) {
        let mut b = [[T::zero(); MMAX]; N];
        for row in b.iter_mut() {
            for v in row[..m].iter_mut() {
                *v = nalgebra::convert(rng.signed() * 10f64.powf(rng.range(-3.0, 3.0)));
            }
        }
        let mut cm = [[0.0; MMAX]; MMAX];
        for v in cm.iter_mut().flatten() {
            *v = rng.signed();
        }
        let mut r = [[T::zero(); MMAX]; MMAX];
        for i in 0..m {
            for j in 0..m {
                let s: f64 = (0..m).map(|k| cm[i][k] * cm[j][k]).sum();
                r[i][j] = nalgebra::convert(s + if i == j { e } else { 0.0 });
            }
        }
        (b, r)
    }

    fn same_bits<T: RealField + Copy, const N: usize>(seed: u64) {
        let mut rng = Rng::new(seed);
        let mut factored = 0;
        for case in 0..40 {
            let m = 1 + case % MMAX;
            let e = [1.0, 1e-4, 1e-8][case % 3];
            let (b, r) = problem::<T, N>(&mut rng, m, e);
            let mut base = Gain::<T, N>::zeroed();
            let mut fma = Gain::<T, N>::zeroed();
            let rb = base.factor_body::<Baseline>(&b, &r, m);
            let rf = fma.factor_body::<Fused<true, false>>(&b, &r, m);
            assert_eq!(rb, rf, "case {case}");
            if rb.is_ok() {
                factored += 1;
                assert!(
                    base.w == fma.w && base.l == fma.l && base.d == fma.d,
                    "case {case}"
                );
            }
        }
        assert!(factored >= 20, "{factored} of 40 factored");
    }

    /// The double-word factor of `R` and `W = B D L^-T` give the same bits
    /// with Dekker's products and with fused multiply-adds: both products
    /// are exact.
    #[test]
    fn fused_double_word_products_give_the_same_bits() {
        same_bits::<f64, 12>(0x6a17_0000_0000_f64c);
        same_bits::<f64, 4>(0x6a17_0000_0000_f644);
        same_bits::<f32, 12>(0x6a17_0000_0000_f32c);
    }
}
