//! `f32` kernels that stay in `f32` on a single-precision FPU.
//!
//! On the Cortex-M4F (`thumbv7em-none-eabihf`) the `f32` methods of
//! `RealField` end in the `libm` crate, whose `sincosf` reduces its argument
//! and evaluates its polynomials in `f64` (FreeBSD's `s_sincosf.c` design):
//! the M4F's FPU has no `f64`, so every one of those operations is a
//! software routine, and one `sin_cos` cost 2,390 instructions on the device
//! (`firmware/budgets.tsv`, `kernel.sin-cos`). `libm` 0.2.16's `sqrtf` is
//! bit-by-bit integer code on this target (its `arch` module has hardware
//! paths for x86, aarch64 and wasm32 only): 126 instructions for what the
//! FPU's `vsqrt.f32` does in one.
//!
//! The workspace calls these through [`crate::scalar::sin_cos`] and
//! [`crate::scalar::sqrt`], which pick them for `f32` on every target (so
//! the host computes the same bits as the device) and leave `f64` on the
//! `RealField` methods (bit-identical to before).

/// `pi/2 = P1 + P2 + P3 + P4 + P5 + O(3e-24)`: a Cody-Waite split (W. J.
/// Cody and W. Waite, "Software Manual for the Elementary Functions", 1980,
/// ch. 8). `P1`..`P4` carry 12 significant bits each (`P1` fewer), so
/// `q * Pi` is exact for every `q < 2^12`; `P5` is the rest rounded to `f32`.
/// Computed from 80 digits of pi (bit patterns `0x3fc90000`, `0x39fda000`,
/// `0x33a22000`, `0x2c346000`, `0x248d3132`).
const P1: f32 = 1.570_312_5;
const P2: f32 = 0.0004837513;
const P3: f32 = 7.5495336e-8;
const P4: f32 = 2.563283e-12;
const P5: f32 = 6.123234e-17;

/// Largest `|x|` reduced here; beyond it [`sin_cos`] falls back to the
/// `RealField` method (`libm`'s `sincosf` on the device). `q = round(|x| 2/pi)`
/// stays below `2^12` (so every `q * Pi` above is exact) up to
/// `|x| < 4095.5 pi/2 = 6433`; the bound is a power of two below that, where
/// the reduction's error was measured (the tests and `sin_cos`'s doc).
pub const SIN_COS_REDUCED_MAX: f32 = 4096.0;

/// `sin r` for `|r| <= pi/4 (1 + 2^-20)`: Cephes's single-precision minimax
/// polynomial (S. L. Moshier, Cephes Math Library 2.2, `sinf.c`, 1989):
/// `r + r^3 (s1 + s2 r^2 + s3 r^4)`. The literals are the shortest
/// decimals of the `f32`s nearest Cephes's printed coefficients
/// (`-1.6666654611E-1`, `8.3321608736E-3`, `-1.9515295891E-4`; likewise
/// `cos_kernel`'s and the `Pi` above), the same bits.
#[inline(always)]
fn sin_kernel(r: f32, z: f32) -> f32 {
    const S1: f32 = -0.16666655;
    const S2: f32 = 0.008332161;
    const S3: f32 = -0.00019515296;
    ((S3 * z + S2) * z + S1) * z * r + r
}

/// `cos r` for `|r| <= pi/4 (1 + 2^-20)`: Cephes's `cosf.c` polynomial
/// (Moshier, as above): `1 - r^2/2 + r^4 (c1 + c2 r^2 + c3 r^4)`.
#[inline(always)]
fn cos_kernel(z: f32) -> f32 {
    const C1: f32 = 0.041666646;
    const C2: f32 = -0.0013887316;
    const C3: f32 = 2.4433157e-5;
    ((C3 * z + C2) * z + C1) * z * z - 0.5 * z + 1.0
}

/// `(sin x, cos x)` in `f32` arithmetic only.
///
/// Method: `q = round(|x| 2/pi)`, `r = |x| - q pi/2` by the five-term
/// Cody-Waite reduction above (`|x| - q P1` and the next step are exact;
/// the error of `r` is below `2^-24 |r| + 2e-15`), Cephes's minimax
/// polynomials for `sin r` and `cos r` on `[-pi/4, pi/4]`, and the
/// quadrant `q mod 4` picks and signs them (`sin(-x) = -sin x`).
///
/// Accuracy, against `f64` `sin`/`cos` rounded to the nearest `f32`, over
/// every one of the 1.17e9 `f32`s in `[0, 4096]` (measured exhaustively on
/// 2026-12-23; negative `x` is the same by symmetry): 96.9 % correctly
/// rounded, 3.1 % off by 1 ulp, 2,236 off by 2 ulp (the first at
/// `x = 3.6487868`), none worse. The tests check at most 2 ulp on a dense
/// sample of that range and at the `f32`s nearest to multiples of `pi/2`. Infinite, NaN and `|x| > SIN_COS_REDUCED_MAX` arguments go to
/// `fallback` (the `RealField` method: NaN for non-finite `x`). The
/// results are within `[-1, 1]`, and `sin(-0) = -0`.
///
/// All operations are single IEEE `f32` multiplies and adds, never fused
/// (Rust does not contract them), so the host and the device compute the
/// same bits.
#[inline]
pub fn sin_cos(x: f32, fallback: impl FnOnce(f32) -> (f32, f32)) -> (f32, f32) {
    let ax = x.abs();
    // `!(ax <= max)` also sends NaN to the fallback.
    if !(ax <= SIN_COS_REDUCED_MAX) {
        return fallback(x);
    }
    // ax < 2^12 here: the `as` conversion is exact and in range.
    let q = (ax * core::f32::consts::FRAC_2_PI + 0.5) as u32;
    let qf = q as f32;
    let r = (((ax - qf * P1) - qf * P2) - qf * P3 - qf * P4) - qf * P5;
    let z = r * r;
    let (s, co) = (sin_kernel(r, z), cos_kernel(z));
    let (s, co) = match q & 3 {
        0 => (s, co),
        1 => (co, -s),
        2 => (-s, -co),
        _ => (-co, s),
    };
    (if x.is_sign_negative() { -s } else { s }, co)
}

/// `sqrt x`, correctly rounded (IEEE 754), NaN for `x < 0`.
///
/// On an Arm hard-float target (`target_abi = "eabihf"`, an FPU with
/// single precision) one `vsqrt.f32`; elsewhere `fallback` (the
/// `RealField` method). Both are the correctly rounded square root, so
/// the result is the same bits as `libm`'s `sqrtf` and the host's
/// `sqrtss`: only a NaN's payload may differ.
#[inline(always)]
pub fn sqrt(x: f32, fallback: impl FnOnce(f32) -> f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let _ = fallback;
        vsqrt(x)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        fallback(x)
    }
}

/// One `vsqrt.f32`. The `s` register classes of `asm!` require the Rust
/// target feature `vfp2` (single and double precision), which
/// `thumbv7em-none-eabihf` (single-precision FPv4) does not have on rustc
/// 1.95 (rust-lang/rust#159976, fixed by #159988 in later releases), so the
/// operand travels in a core register and `s0` is saved and restored
/// around the instruction: the block leaves every FPU register as it found
/// it. Not `preserves_flags`: `vsqrt` sets FPSCR's cumulative exception
/// flags (inexact, invalid), as `libm` does.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[allow(unsafe_code)]
#[inline(always)]
fn vsqrt(x: f32) -> f32 {
    let r: u32;
    // SAFETY: the instructions touch only the two declared core registers
    // and s0, which is restored before the block ends; no memory, no stack.
    // Every `eabihf` Arm target has a VFP (v2 or later) with `vsqrt.f32`.
    unsafe {
        core::arch::asm!(
            "vmov {t}, s0",
            "vmov s0, {x}",
            "vsqrt.f32 s0, s0",
            "vmov {x}, s0",
            "vmov s0, {t}",
            x = inout(reg) x.to_bits() => r,
            t = out(reg) _,
            options(pure, nomem, nostack),
        );
    }
    f32::from_bits(r)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// Distance in units in the last place between `got` and the `f64`
    /// value `want` rounded to `f32` (0 when equal, both NaN counted equal).
    fn ulps(got: f32, want: f64) -> u32 {
        let w = want as f32;
        if got.is_nan() && w.is_nan() {
            return 0;
        }
        // Map the sign-magnitude bit patterns onto a monotone integer line.
        let key = |v: f32| {
            let b = v.to_bits() as i64;
            if b & 0x8000_0000 != 0 {
                0x8000_0000 - b
            } else {
                b
            }
        };
        (key(got) - key(w)).unsigned_abs() as u32
    }

    fn worst(xs: impl Iterator<Item = f32>) -> (u32, f32) {
        let mut worst = (0, 0.0);
        for x in xs {
            let (s, co) = sin_cos(x, |v| (v.sin(), v.cos()));
            let xd = f64::from(x);
            let e = ulps(s, xd.sin()).max(ulps(co, xd.cos()));
            if e > worst.0 {
                worst = (e, x);
            }
        }
        worst
    }

    /// The exhaustive maximum over `[0, 4096]` ([`sin_cos`]'s doc).
    const MAX_ULPS: u32 = 2;

    #[test]
    fn dense_sample_up_to_4_within_2_ulp() {
        // Every 17th bit pattern of the 1.08e9 floats in [0, 4] (6.3e7
        // points, each binade densely): the exhaustive run takes minutes.
        let top = 4.0f32.to_bits();
        let (e, x) = worst((0..=top).step_by(17).map(f32::from_bits));
        assert!(e <= MAX_ULPS, "{e} ulp at x = {x:e}");
        let (e, x) = worst((0..=top).step_by(17).map(|b| -f32::from_bits(b)));
        assert!(e <= MAX_ULPS, "{e} ulp at x = {x:e}");
    }

    #[test]
    fn dense_grid_up_to_the_reduction_bound_within_2_ulp() {
        let lo = 4.0f32.to_bits();
        let hi = SIN_COS_REDUCED_MAX.to_bits();
        let (e, x) = worst((lo..=hi).step_by(13).map(f32::from_bits));
        assert!(e <= MAX_ULPS, "{e} ulp at x = {x:e}");
    }

    #[test]
    fn nearest_floats_to_multiples_of_half_pi_within_2_ulp() {
        // Where |r| is smallest and the reduction's cancellation worst: the
        // float nearest k pi/2 and its 64 neighbours either side.
        let mut xs = Vec::new();
        for k in 1..=4096u32 {
            let x = (f64::from(k) * core::f64::consts::FRAC_PI_2) as f32;
            if x > SIN_COS_REDUCED_MAX {
                break;
            }
            let b = x.to_bits();
            xs.extend((b - 64..=b + 64).map(f32::from_bits));
        }
        let (e, x) = worst(xs.iter().copied().chain(xs.iter().map(|x| -x)));
        assert!(e <= MAX_ULPS, "{e} ulp at x = {x:e}");
    }

    #[test]
    fn edge_cases() {
        let f = |v: f32| (v.sin(), v.cos());
        let (s, co) = sin_cos(0.0, f);
        assert_eq!((s.to_bits(), co), (0.0f32.to_bits(), 1.0));
        let (s, co) = sin_cos(-0.0, f);
        assert_eq!((s.to_bits(), co), ((-0.0f32).to_bits(), 1.0));
        let tiny = f32::from_bits(1); // smallest subnormal
        assert_eq!(sin_cos(tiny, f), (tiny, 1.0));
        assert_eq!(sin_cos(-f32::MIN_POSITIVE, f), (-f32::MIN_POSITIVE, 1.0));
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, co) = sin_cos(x, f);
            assert!(s.is_nan() && co.is_nan(), "{x}");
        }
        // Past the bound: the fallback's answer, exactly.
        for x in [4096.001f32, -5000.0, 1e6, f32::MAX, -f32::MAX] {
            assert_eq!(sin_cos(x, f), f(x), "{x}");
        }
        // The bound itself is reduced here.
        let (s, co) = sin_cos(SIN_COS_REDUCED_MAX, |_| (f32::NAN, f32::NAN));
        let xd = f64::from(SIN_COS_REDUCED_MAX);
        assert!(ulps(s, xd.sin()) <= MAX_ULPS && ulps(co, xd.cos()) <= MAX_ULPS);
        // Results never leave [-1, 1].
        for b in (0..=SIN_COS_REDUCED_MAX.to_bits()).step_by(1009) {
            let (s, co) = sin_cos(f32::from_bits(b), f);
            assert!(s.abs() <= 1.0 && co.abs() <= 1.0);
        }
    }

    #[test]
    fn sqrt_is_the_fallback_off_arm_and_correctly_rounded() {
        // On the host the fallback is used (its result is returned as is);
        // the Arm path is exercised by the firmware (kernel.sqrt).
        #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
        assert_eq!(sqrt(2.0, |_| 7.0), 7.0);
        for b in (0..0x7f80_0000u32).step_by(4093) {
            let x = f32::from_bits(b);
            let r = sqrt(x, f32::sqrt);
            assert_eq!(r, f64::from(x).sqrt() as f32, "{x:e}");
        }
        assert!(sqrt(-1.0, f32::sqrt).is_nan());
        assert_eq!(sqrt(f32::INFINITY, f32::sqrt), f32::INFINITY);
        assert_eq!(sqrt(-0.0, f32::sqrt).to_bits(), (-0.0f32).to_bits());
    }
}
