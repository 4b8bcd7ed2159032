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
