//! Small scalar helpers shared by the model: constants in the generic scalar
//! type and lossy conversion to `f64` for error messages.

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
#[inline]
pub fn all_finite<T: Real, const R: usize, const C: usize>(m: &nalgebra::SMatrix<T, R, C>) -> bool {
    m.iter().all(|&x| finite(x))
}

/// `sign(x) * x^2`, the signed square used for rotor thrust (Beniak eq. 9):
/// a rotor spun backwards pushes the other way.
#[inline(always)]
pub fn signed_square<T: Real>(x: T) -> T {
    x * x.abs()
}
