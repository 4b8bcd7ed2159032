//! The Hamiltonian sign iteration, the least-squares extraction and the
//! double-word factor of `R` compiled a second time for AVX2 with FMA, and
//! the rest of the solve (validation, scaling and decoupling; per block
//! the gathering of its data, `G`, the Hamiltonian, the extraction's
//! system, the evaluation of a candidate, the certificate and the gain)
//! for AVX2, chosen at run time (x86-64 hosts with the `std` feature: the
//! Python module, the benches; never the firmware). The AVX2 instances
//! ask for no fused operation, so they have the baseline's bits: they only
//! gain the wider vectors, and call the fused instances of the sign
//! iteration, the least squares and the factor of `R` as the baseline
//! calls its own.
//!
//! The baseline x86-64 target has only SSE2: two-operand, 128-bit
//! instructions. The symmetric sweep of order 24 that dominates a dense
//! 12-state solve updates each row with a load, a copy, a multiply, a
//! subtraction and a store per two entries, and is bound by how many of
//! these the core can issue. AVX does the same four entries at a time with
//! three-operand instructions (no copy), and FMA does the multiply and the
//! subtraction in one instruction ([`Avx2Fma`]).
//!
//! Rust never contracts `x - w v` into a fused multiply-add on its own, so
//! the fused operations are the ones [`super::dense::madd`] asks for. They
//! round once where the baseline rounds twice, so this instance's bits
//! differ from the baseline's in the last places; both are held to the
//! same residual and certificate by the solver, and the tests compare them
//! to rounding level (`sign.rs`, `sweep.rs`). The same machine always
//! takes the same instance, so a process's answers are reproducible.
//!
//! `std::is_x86_feature_detected!` reads a cached bit after its first call.

// The one place of the crate that needs `unsafe`: calling a function
// compiled for a target feature the baseline does not promise.
#![allow(unsafe_code)]

use super::block::{solve_block_body, BlockStats, Indices, Sink, Source};
use super::dense::{Isa, MMAX};
use super::gain::Gain;
use super::lstsq::lstsq_body;
use super::sign::{hamiltonian_sign_body, SignCfg, SignEnd, SignFail};
use super::CareError;
use super::{CareOptions, CareSolution};
use nalgebra::RealField;
use nalgebra::SMatrix;

/// Smallest Hamiltonian order given to the vector instances. A 2 x 2 block
/// of rows (order 4, a 2-state block) fills one AVX register and gains
/// nothing, and the feature test and the extra call cost it time:
/// criterion `care/n2_double_integrator_f64`, three interleaved runs,
/// 0.93 us without the AVX instance, 0.98 us with it.
pub(super) const MIN_ORDER: usize = 8;

/// The instance compiled for AVX2 and FMA. With 16 vector registers of
/// four entries, the rows of two pivots of order 24 stay in registers, so
/// the sweep takes two 1 x 1 pivots per pass where the Bunch-Kaufman rule
/// allows; with SSE2's 16 registers of two entries they do not, and a pass
/// per pivot measured faster there (`sweep_inverse`).
pub(super) struct Avx2Fma;

impl Isa for Avx2Fma {
    const FUSE: bool = true;
    const FMA: bool = true;
    const BLOCKS: bool = true;
}

/// Whether the processor has AVX2 and FMA (and the OS saves the vector
/// registers, which the detection checks).
#[inline]
pub(super) fn avx2_fma() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

/// [`hamiltonian_sign_body`] in its [`Avx2Fma`] instance when the
/// processor has both, else `None` (the caller runs the baseline instance).
#[inline]
pub(super) fn hamiltonian_sign<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Option<Result<SignEnd, SignFail>> {
    // SAFETY: `hamiltonian_sign_avx2_fma` only needs AVX2 and FMA, which
    // `avx2_fma()` found.
    avx2_fma().then(|| unsafe { hamiltonian_sign_avx2_fma::<T, N, D>(z, cfg) })
}

/// The sign iteration and the sweep it inlines, compiled for AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
fn hamiltonian_sign_avx2_fma<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Result<SignEnd, SignFail> {
    hamiltonian_sign_body::<T, N, D, Avx2Fma>(z, cfg)
}

/// [`lstsq_body`] in its [`Avx2Fma`] instance when the processor has both,
/// else `None`.
#[inline]
pub(super) fn lstsq<T: RealField + Copy, const H: usize, const N: usize>(
    c: &mut [[T; H]; H],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<Option<T>> {
    // SAFETY: `lstsq_avx2_fma` only needs AVX2 and FMA, which `avx2_fma()`
    // found.
    avx2_fma().then(|| unsafe { lstsq_avx2_fma(c, x, rank_tol) })
}

/// The Householder least squares of the extraction, compiled for AVX2 and
/// FMA.
#[target_feature(enable = "avx2,fma")]
fn lstsq_avx2_fma<T: RealField + Copy, const H: usize, const N: usize>(
    c: &mut [[T; H]; H],
    x: &mut [[T; N]; N],
    rank_tol: T,
) -> Option<T> {
    lstsq_body::<T, H, N, Avx2Fma>(c, x, rank_tol)
}

/// [`Gain::factor`] in its [`Avx2Fma`] instance when the processor has
/// both, else `None`.
#[inline]
pub(super) fn gain_factor<T: RealField + Copy, const N: usize>(
    g: &mut Gain<T, N>,
    b: &[[T; MMAX]; N],
    r: &[[T; MMAX]; MMAX],
    m: usize,
) -> Option<Result<(), CareError>> {
    // SAFETY: `gain_factor_avx2_fma` only needs AVX2 and FMA, which
    // `avx2_fma()` found.
    avx2_fma().then(|| unsafe { gain_factor_avx2_fma(g, b, r, m) })
}

/// The factor of `R` and `W = B D L^-T` in double-word arithmetic,
/// compiled for AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
fn gain_factor_avx2_fma<T: RealField + Copy, const N: usize>(
    g: &mut Gain<T, N>,
    b: &[[T; MMAX]; N],
    r: &[[T; MMAX]; MMAX],
    m: usize,
) -> Result<(), CareError> {
    g.factor_body::<Avx2Fma>(b, r, m)
}

/// [`solve_block_body`] compiled for AVX2 when the processor has it (and
/// FMA), else `None`.
#[inline]
pub(super) fn solve_block<T: RealField + Copy, const N: usize, const H: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    out: &mut Sink<'_, T>,
    opts: &CareOptions<T>,
) -> Option<Result<BlockStats<T>, CareError>> {
    // SAFETY: `solve_block_avx2` only needs AVX2, which `avx2_fma()` found.
    avx2_fma().then(|| unsafe { solve_block_avx2::<T, N, H>(src, idx, out, opts) })
}

/// One block's solve, compiled for AVX2.
#[target_feature(enable = "avx2")]
fn solve_block_avx2<T: RealField + Copy, const N: usize, const H: usize>(
    src: &Source<'_, T>,
    idx: &Indices,
    out: &mut Sink<'_, T>,
    opts: &CareOptions<T>,
) -> Result<BlockStats<T>, CareError> {
    solve_block_body::<T, N, H>(src, idx, out, opts)
}

/// [`super::solve`] compiled for AVX2 when the processor has it (and FMA),
/// else `None`.
#[inline]
pub(super) fn solve<T: RealField + Copy, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    opts: &CareOptions<T>,
) -> Option<Result<CareSolution<T, N, M>, CareError>> {
    // SAFETY: `solve_avx2` only needs AVX2, which `avx2_fma()` found.
    avx2_fma().then(|| unsafe { solve_avx2(a, b, q, r, opts) })
}

/// The validation, scaling and decoupling of a CARE and the assembly of
/// its blocks' answers, compiled for AVX2.
#[target_feature(enable = "avx2")]
fn solve_avx2<T: RealField + Copy, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    opts: &CareOptions<T>,
) -> Result<CareSolution<T, N, M>, CareError> {
    super::solve_body(a, b, q, r, opts)
}
