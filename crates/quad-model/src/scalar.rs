//! Small scalar helpers shared by the model: constants in the generic scalar
//! type, lossy conversion to `f64` for error messages, and the `sin_cos` and
//! `sqrt` the workspace's hot paths call ([`sin_cos`], [`sqrt`]: `f32` kernels
//! of [`crate::f32math`] for `f32`, the `RealField` methods otherwise).

use core::any::Any;
use nalgebra::RealField;

/// The generic scalar every quad crate is written against: `f32` on firmware,
/// `f64` for analysis.
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// A literal in the scalar type (`c(0.5)`); exact for `f64`, rounded for `f32`.
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// The value as `f64`, for error messages and diagnostics (NaN if the scalar
/// type cannot be represented, which does not happen for `f32`/`f64`).
#[inline]
pub fn to_f64<T: Real>(x: T) -> f64 {
    nalgebra::try_convert(x).unwrap_or(f64::NAN)
}

/// `true` when the value is neither NaN nor infinite.
#[inline(always)]
pub fn finite<T: Real>(x: T) -> bool {
    x.is_finite()
}

/// `true` when every entry of the matrix is finite.
///
/// Over the contiguous storage as a slice: nalgebra's matrix iterator
/// (strides, two indices) is not inlined at `opt-level = "z"` and cost the
/// firmware about 30 instructions per entry.
#[inline]
pub fn all_finite<T: Real, const R: usize, const C: usize>(m: &nalgebra::SMatrix<T, R, C>) -> bool {
    m.as_slice().iter().all(|&x| finite(x))
}

/// `m x`, summed column by column (`y = m[:, 0] x_0`, then
/// `y += m[:, j] x_j` for `j = 1, 2, ...`): the operations of nalgebra's
/// `m * x` (its `gemv`, one `axpy` per column) in the same order, so the
/// same bits, as plain loops over the column-major storage. At
/// `opt-level = "z"` the firmware ran nalgebra's generic version through
/// calls for every column; a hot path that wants the product cheap on the
/// device calls this.
#[inline]
pub fn mat_vec<T: Real, const R: usize, const C: usize>(
    m: &nalgebra::SMatrix<T, R, C>,
    x: &nalgebra::SVector<T, C>,
) -> nalgebra::SVector<T, R> {
    let mut y = [T::zero(); R];
    let columns = m.as_slice().chunks_exact(R.max(1)).zip(x.as_slice());
    for (j, (col, &xj)) in columns.enumerate() {
        for (yi, &a) in y.iter_mut().zip(col) {
            *yi = if j == 0 { a * xj } else { a * xj + *yi };
        }
    }
    nalgebra::SVector::from(y)
}

/// `sign(x) * x^2`, the signed square used for rotor thrust (Beniak eq. 9):
/// a rotor spun backwards pushes the other way.
#[inline(always)]
pub fn signed_square<T: Real>(x: T) -> T {
    x * x.abs()
}

/// `x` as `f32` when `T` is `f32` (a type test the compiler folds away).
#[inline(always)]
fn as_f32<T: Real>(x: T) -> Option<f32> {
    (&x as &dyn Any).downcast_ref::<f32>().copied()
}

/// An `f32` as `T` when `T` is `f32`.
#[inline(always)]
fn from_f32<T: Real>(x: f32) -> Option<T> {
    (&x as &dyn Any).downcast_ref::<T>().copied()
}

/// `(sin x, cos x)`. For `f32`, [`crate::f32math::sin_cos`] (`f32`
/// arithmetic only, at most 2 ulp; the `RealField` method beyond
/// `|x| = 4096` and for non-finite `x`) on every target, so the host and
/// the Cortex-M4F compute the same bits; for any other scalar (`f64`) the
/// `RealField` method, unchanged.
#[inline]
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    if let Some(v) = as_f32(x) {
        let (s, co) = crate::f32math::sin_cos(v, <f32 as nalgebra::ComplexField>::sin_cos);
        if let (Some(s), Some(co)) = (from_f32(s), from_f32(co)) {
            return (s, co);
        }
    }
    x.sin_cos()
}

/// `sqrt x` (NaN for `x < 0`). For `f32` on an Arm hard-float target one
/// `vsqrt.f32` ([`crate::f32math::sqrt`]), elsewhere the `RealField`
/// method; both are correctly rounded, so the bits are the same.
#[inline(always)]
pub fn sqrt<T: Real>(x: T) -> T {
    if let Some(v) = as_f32(x) {
        if let Some(r) = from_f32(crate::f32math::sqrt(
            v,
            <f32 as nalgebra::ComplexField>::sqrt,
        )) {
            return r;
        }
    }
    x.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mat_vec_is_nalgebras_product_bit_for_bit() {
        // A fixed pseudo-random sequence (xorshift) of mixed magnitudes and
        // signs, so that a different summation order would round differently.
        let mut st = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            let m = (st >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            m * 10f64.powi((st % 7) as i32 - 3)
        };
        let mut differs_from_row_dots = false;
        for _ in 0..2000 {
            let k = nalgebra::SMatrix::<f64, 4, 12>::from_fn(|_, _| next());
            let e = nalgebra::SVector::<f64, 12>::from_fn(|_, _| next());
            let y = mat_vec(&k, &e);
            assert_eq!(y, k * e);
            let (k32, e32) = (k.map(|v| v as f32), e.map(|v| v as f32));
            assert_eq!(mat_vec(&k32, &e32), k32 * e32);
            let m = nalgebra::Matrix4::<f64>::from_fn(|_, _| next());
            let v = nalgebra::Vector4::<f64>::from_fn(|_, _| next());
            assert_eq!(mat_vec(&m, &v), m * v);
            // The check can fail: another order gives other bits.
            let rev = (0..4).map(|i| (0..12).rev().fold(0.0, |a, j| a + k[(i, j)] * e[j]));
            differs_from_row_dots |= rev.zip(y.iter()).any(|(a, &b)| a != b);
        }
        assert!(differs_from_row_dots);
        let z = nalgebra::SMatrix::<f64, 3, 0>::zeros();
        assert_eq!(
            mat_vec(&z, &nalgebra::SVector::<f64, 0>::zeros()),
            nalgebra::Vector3::zeros()
        );
    }

    #[test]
    fn f32_takes_the_kernels_and_f64_the_realfield_methods() {
        let fallback = |v: f32| (v.sin(), v.cos());
        for x in [0.3f32, -2.5, 100.0, 4000.0, 1e5] {
            assert_eq!(sin_cos(x), crate::f32math::sin_cos(x, fallback));
            let xd = f64::from(x);
            assert_eq!(sin_cos(xd), (xd.sin(), xd.cos()));
            assert_eq!(sqrt(xd.abs()), xd.abs().sqrt());
            assert_eq!(sqrt(x.abs()), x.abs().sqrt());
        }
        // Where the kernel and the host's sinf differ, the kernel is used.
        let differs = (0..200_000u32)
            .map(|i| i as f32 * 1e-3)
            .find(|&x| crate::f32math::sin_cos(x, fallback) != fallback(x));
        if let Some(x) = differs {
            assert_eq!(sin_cos(x), crate::f32math::sin_cos(x, fallback));
            assert_ne!(sin_cos(x), fallback(x));
        }
    }
}
