//! The Hamiltonian sign iteration and the least-squares extraction compiled
//! a second time for AVX, chosen at run time (x86-64 hosts with the `std` feature: the Python module, the
//! benches; never the firmware).
//!
//! The baseline x86-64 target has only SSE2: two-operand, 128-bit
//! instructions. The symmetric sweep of order 24 that dominates a dense
//! 12-state solve updates each row with a load, a copy, a multiply, a
//! subtraction and a store per two entries, and is bound by how many of
//! these the core can issue. AVX does the same four entries at a time with
//! three-operand instructions (no copy): half the instructions per entry.
//! The operations per entry and their order are the same, and Rust does not
//! contract `x - w v` into a fused multiply-add, so the AVX copy computes
//! the same bits as the SSE2 one; it only issues fewer instructions.
//!
//! `std::is_x86_feature_detected!` reads a cached bit after its first call.

// The one place of the crate that needs `unsafe`: calling a function
// compiled for a target feature the baseline does not promise.
#![allow(unsafe_code)]

use super::dense::lstsq_body;
use super::sign::{hamiltonian_sign_body, SignCfg, SignFail};
use nalgebra::RealField;

/// Smallest Hamiltonian order given to the AVX instances. A 2 x 2 block
/// of rows (order 4, a 2-state block) fills one AVX register and gains
/// nothing, and the feature test and the extra call cost it time:
/// criterion `care/n2_double_integrator_f64`, three interleaved runs,
/// 0.93 us without the AVX instance, 0.98 us with it.
pub(super) const MIN_ORDER: usize = 8;

/// Whether the processor has AVX (and the OS saves its registers).
#[inline]
fn avx() -> bool {
    std::is_x86_feature_detected!("avx")
}

/// [`hamiltonian_sign_body`] in its AVX instance when the processor has
/// AVX, else `None` (the caller runs the baseline instance).
#[inline]
pub(super) fn hamiltonian_sign<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Option<Result<u32, SignFail>> {
    // SAFETY: `hamiltonian_sign_avx` only needs AVX, which `avx()` found.
    avx().then(|| unsafe { hamiltonian_sign_avx::<T, N, D>(z, cfg) })
}

/// The sign iteration and the sweep it inlines, compiled for AVX. With 16
/// vector registers of four entries, the rows of two pivots of order 24
/// stay in registers, so the sweep takes two 1 x 1 pivots per pass where
/// the Bunch-Kaufman rule allows (`sweep::sweep_row2`: half the loads and
/// stores, the same bits); with SSE2's 16 registers of two entries they do
/// not, and a pass per pivot measured faster there (`sweep_inverse`).
#[target_feature(enable = "avx")]
fn hamiltonian_sign_avx<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Result<u32, SignFail> {
    hamiltonian_sign_body::<T, N, D, true>(z, cfg)
}

/// [`lstsq_body`] in its AVX instance when the processor has AVX, else
/// `None`.
#[inline]
pub(super) fn lstsq<T: RealField + Copy, const H: usize, const N: usize>(
    m: &mut [[T; H]; N],
    y: &mut [[T; H]; N],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<Option<T>> {
    // SAFETY: `lstsq_avx` only needs AVX, which `avx()` found.
    avx().then(|| unsafe { lstsq_avx(m, y, x, rank_tol) })
}

/// The Householder least squares of the extraction, compiled for AVX.
#[target_feature(enable = "avx")]
fn lstsq_avx<T: RealField + Copy, const H: usize, const N: usize>(
    m: &mut [[T; H]; N],
    y: &mut [[T; H]; N],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    lstsq_body(m, y, x, rank_tol)
}
