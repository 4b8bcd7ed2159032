//! The matrix exponential by scaling and squaring with the degree-13 Padé
//! approximant (Higham 2005, Algorithm 2.3, without the lower degrees).
//!
//! nalgebra's `Matrix::exp` is behind its `std` feature and unwraps its LU
//! solve, so the crate has its own: `s = max(0, ceil(log2(||A||_1 / theta13)))`
//! halvings bring the norm under `theta13 = 5.37`, where the [13/13] Padé
//! approximant `r13 = (V - U)^-1 (V + U)` has a backward error below the
//! unit roundoff of f64; then `exp(A) = r13(A / 2^s)^(2^s)` by `s` squarings.
//! (Degree 13 is more than f32 needs, and costs only a few extra products.)
//!
//! N. J. Higham, "The scaling and squaring method for the matrix
//! exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 2005,
//! eq. 2.3-2.4 and Table 2.3.

use super::{MarginError, W};
use nalgebra::SMatrix;
use quad_model::scalar::{all_finite, c, Real};

/// Coefficients `b_0..b_13` of the [13/13] Padé approximant (Higham 2005,
/// eq. 2.4 for m = 13).
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// `theta_13` of Higham 2005, Table 2.3.
const THETA13: f64 = 5.371920351148152;

/// The most halvings: a norm beyond `theta13 2^64` (about 1e20) is no
/// sampled plant.
const MAX_SQUARINGS: u32 = 64;

/// `exp(a)`.
///
/// # Errors
/// [`MarginError::NonFinite`] for a non-finite `a` or result,
/// [`MarginError::Numerical`] if the norm needs more than 64 halvings or
/// the Padé denominator is singular.
pub(super) fn expm<T: Real>(a: &SMatrix<T, W, W>) -> Result<SMatrix<T, W, W>, MarginError> {
    if !all_finite(a) {
        return Err(MarginError::NonFinite {
            what: "sampled plant",
        });
    }
    // 1-norm: the largest column sum of magnitudes.
    let norm1 = a
        .column_iter()
        .map(|col| col.iter().fold(T::zero(), |s, &x| s + x.abs()))
        .fold(T::zero(), |m, s| m.max(s));
    let mut scaled = norm1;
    let mut s = 0u32;
    while scaled > c(THETA13) {
        if s == MAX_SQUARINGS {
            return Err(MarginError::Numerical {
                what: "matrix exponential of a plant too fast for its sampling period",
            });
        }
        scaled *= c(0.5);
        s += 1;
    }
    let mut factor = T::one();
    for _ in 0..s {
        factor *= c(0.5);
    }
    let a = a * factor;
    let b = |i: usize| -> T { c(B13[i]) };
    let id = SMatrix::<T, W, W>::identity();
    let a2 = a * a;
    let a4 = a2 * a2;
    let a6 = a4 * a2;
    let u = a
        * (a6 * (a6 * b(13) + a4 * b(11) + a2 * b(9))
            + a6 * b(7)
            + a4 * b(5)
            + a2 * b(3)
            + id * b(1));
    let v =
        a6 * (a6 * b(12) + a4 * b(10) + a2 * b(8)) + a6 * b(6) + a4 * b(4) + a2 * b(2) + id * b(0);
    let mut r = (v - u).lu().solve(&(v + u)).ok_or(MarginError::Numerical {
        what: "singular Padé denominator in the matrix exponential",
    })?;
    for _ in 0..s {
        r = r * r;
    }
    if !all_finite(&r) {
        return Err(MarginError::NonFinite {
            what: "matrix exponential",
        });
    }
    Ok(r)
}
