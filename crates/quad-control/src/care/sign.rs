//! Scaled Newton iterations for the matrix sign function.
//!
//! `X_{k+1} = (X_k / c_k + c_k X_k^-1) / 2` converges quadratically to
//! `sign(X_0)` when `X_0` has no eigenvalue on the imaginary axis (Roberts
//! 1980). The scale `c_k` is Byers' determinantal one,
//! `c_k = |det X_k|^(1/d)` (Byers 1987), read off the pivots of the
//! same elimination that forms `X_k^-1`, or the Frobenius-norm scale
//! `c_k = (||X_k||_F / ||X_k^-1||_F)^(1/2)` (Kenney & Laub 1992, "On scaling
//! Newton's method for polar decomposition and the matrix sign function").
//! Scaling is switched off once the iteration is in its quadratic phase,
//! where it has nothing left to gain (Higham 2008, ch. 5).
//!
//! Issue 21 looked for a scale that saves a step on dense problems
//! (numpy model of this iteration on the balanced Hamiltonians of
//! `random_care_problem(12, 4)`, seeds 0-5, `sign_tol = sqrt(eps)`):
//! determinantal 6, 7, 7, 7, 6, 7 steps; Frobenius 7, 8, 7, 7, 7, 7;
//! spectral-norm 8, 8, 7, 7, 8, 7; determinantal first, then Frobenius
//! 7, 7, 7, 7, 6, 7; the exact `sqrt(|lambda|_max |lambda|_min)` 6, 7, 7,
//! 7, 6, 7; keeping the determinantal scale on to a change of `1e-1`,
//! `1e-3`, `1e-5` or to the end changed no count. The quadratic phase
//! needs its last step (a change of `4e-5` leaves an error of about
//! `2e-9`), so the determinantal scale stays.
//!
//! Where the dense 12 x 4 solve's time goes (`examples/care_loop.rs`
//! under `perf record`, SSE2 baseline, 36 us a solve): the six sweeps of
//! order 24 55 %, the rest of the six Newton steps 9 %, the extraction's
//! least squares 9 %, the factor of `R` and `G` 5 %, evaluating the
//! residual 3 %, everything else (validation, unit scale, coupling
//! graph, certificate, gain, copies) under 2 % each; no refinement step,
//! no Lyapunov solve, no second balancing attempt and no fallback
//! certificate are taken. The sweep is bound by the instructions SSE2
//! needs per entry, which is why an instance compiled for AVX
//! (`isa.rs`) runs where the processor has it: 36 -> 28 us, the same
//! bits; with FMA as well (issue 21's fifth session, AMD EPYC, quiet
//! host) 16.2 -> 14.8 us (minimum of 9 interleaved 10000-solve runs of
//! `care_loop dense`; 10.5 % fewer instructions under callgrind). The
//! profile of that instance: the sweeps' row updates 19 %, their pivot
//! searches 10 % and their row loops and bookkeeping 10 %, the Newton
//! update 4 %, the least squares 7 %. Finding the Bunch-Kaufman `lambda`
//! by a branch-free maximum over the row before searching its position
//! made the solve 10 % slower: the diagonal pivot is rejected in 38 % of
//! the passes of this problem, and those then search twice. AVX-512
//! (`avx512f`, `avx512vl`) on top of FMA: a further 4 % (14.5 against
//! 15.1 us), not worth a third instance. From the second step on, that
//! instance inverts the iterates by blocks where they are quasidefinite
//! (`quasidef.rs`): two positive definite sweeps and four products of
//! order 12 instead of the pivoted sweep of order 24, each result probed
//! against the accuracy of the sweep (blocks of 6 states or more).
//! Dense 12 x 4, interleaved minima:
//! 14.9 -> 13.7 us (criterion medians 15.7 -> 14.6 us). With the
//! extraction's least squares by rows (`lstsq::lstsq`), norms without a
//! division per entry and the evaluation in the vector instance (issue
//! 21's seventh session), the profile of the dense solve (`perf record`,
//! samples): the five block inverses 37 %, the first iterate's pivoted
//! sweep 9 %, the Newton updates 9 %, the least squares 8 %, the
//! evaluation 5 %, the factor of `R` and `G` 6 %, everything else
//! (validation, unit scale, coupling graph, certificate, gain) under 4 %
//! each. Tried in issue 21's eighth session and not kept: computing the
//! block inverse's two symmetric products (the Schur complement and the
//! top left block) from the diagonal's group of four on and mirroring
//! the rest, a third of their multiply-adds, gave 0.5 % fewer
//! instructions and no time (interleaved medians 13.79 against 14.12 us):
//! the sweeps, not the products, bound the inverse. Inverting the first
//! iterate by blocks where `Q` is definite: on the dense problem its
//! probe refuses it, and the attempt costs 10 % more instructions. A
//! Newton-Schulz step `X (3 I - X^2) / 2` for the last Newton steps (the
//! error there is `2e-8`, inside its region of convergence) needs two
//! products of order 24, about 13,800 multiply-adds with their symmetry
//! used, against about 10,400 for the block inverse it would replace.
//!
//! Issue 21's ninth session ends the vector instance's iteration with
//! squarings instead ([`Stop::squarings`], [`square_iterate`]): from a
//! change of at most 0.15, the one to three Newton steps that remain
//! become squarings of `X + I`, one product of order 24 each and no
//! inversion. The dense 12 x 4 block takes three Newton steps (the first
//! by the pivoted sweep) and three squarings instead of six steps:
//! `care_loop dense`, minima of 15 interleaved runs, 14.34 -> 11.95 us.
//! Tried and not kept: squarings from a change of 0.4 (four, from the
//! dense block's second iterate), 12.36 -> 11.52 us, but the residuals of
//! the crate's CARE tests rose (median 4.3e-17 -> 4.8e-17, largest 2.0e-15
//! -> 3.3e-15, seven solves tenfold or more): an iterate that far from
//! the sign grows under four squarings. Forming a quarter less of the
//! first squaring's product, which is skew-symmetric: 11.53 against 11.52
//! us. Compiling for the host (`target-cpu=native`, AVX-512 on this AMD
//! EPYC): 13.52 against 12.14 us, slower.
//!
//! The profile with the squarings (`perf record`, issue 21's tenth
//! session): the two block inverses 18 % (their sweeps 6.5 %, their
//! probes 2.8 %, their products 6 %), the three squarings 13 % (at the
//! multiply-add throughput: a product of order 24 is 13,824 of them), the
//! first iterate's pivoted sweep 12 %, the least squares 9 %, the
//! evaluation 6 %, the factor of `R` and `W` 5 %, the Newton updates 4 %,
//! the rest in pieces of 2 % or less. Tried then and not kept, none
//! measurable against the noise of `care_loop dense` (medians of 101
//! interleaved runs of 3,000 solves: 13.77 us before): the extraction by
//! Gaussian elimination with row pivoting on the consistent 24 x 12
//! system instead of Householder's reflections, half their
//! multiply-adds (13.63 us; 181,000 against 182,500 instructions a solve
//! under callgrind: the pivot search and the division sit on its
//! critical path as the norm and the square root sit on the
//! reflections'); the block inverse's products two rows at a time
//! (13.68 us); no zeroing of arrays that are written whole and one
//! double-word division per column of `W` (13.81 us). Two ways to invert
//! the first iterate without the pivoted sweep fail its accuracy
//! (numpy model, the probe of `quasidef.rs` as the test): by blocks, with
//! `Q` definite, the probe reads 3.6 times its bound on the dense
//! problem (2.3 to 9.3 on seeds 0-5); through `A^-1` (`J H` is `[-Q, -A';
//! -A, 0]`, inverted in closed form, plus the rank-`m` term of `G` by
//! Woodbury's formula) 2.4e6 times on the dense problem, whose `A` has a
//! condition number of 4.2e4 (seeds 1-11: 0.4 to 36 where it is below
//! 100, 324 at 202, 2.2e4 at 5.9e3).
//!
//! Issue 21's eleventh session found a third of the dense solve outside
//! these kernels, in code compiled for SSE2 (validation, scaling,
//! decoupling, gathering a block, `G`, the Hamiltonian, the extraction's
//! system, the evaluation, the certificate, the gain). The whole solve
//! now runs in an AVX2 instance (`isa.rs`, the same bits), the squarings
//! alternate between two arrays instead of copying their operand and sum
//! the rows of `S` in two plain loops, and loops the compiler had made
//! scalar or half-register code were rewritten (squared norms over the
//! flattened entries, `G`, the certificate and the factor of `W` by
//! whole rows or columns, scalings by a power of two chosen once per
//! loop): `care_loop dense` 181,400 -> 146,600 instructions a solve under
//! callgrind; from Python, interleaved in one process, 11.29 -> 10.17 us.
//! `P` and `K` are the same in every bit on the dense, hover, Belkheiri
//! and double-integrator problems. No closure may carry a [`madd`] here:
//! a closure is not bound by its caller's `inline(always)`, and one the
//! wheel's fat-LTO build left out of line ran without the instance's
//! target features, each fused multiply-add a call into a software `fma`
//! (162 us a dense solve). Not kept: the least squares' updates from the
//! multiple of four below column `k + 1` instead of whole rows (a runtime
//! start: 12 % more instructions), and a branch-free path for products
//! of factors without zeros (no gain).

use super::dense::{c, madd, norm2, sqrt, symmetrize, AbsDet, Baseline, Isa};
use super::quasidef::quasidefinite_inverse;
use super::sweep::sweep_inverse;
use super::SignScaling;
use nalgebra::RealField;

/// Why a sign iteration stopped without a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SignFail {
    /// An iterate was numerically singular: an eigenvalue is (numerically)
    /// on the imaginary axis.
    Singular,
    /// The stopping test did not fire within the cap.
    NoConvergence,
    /// An iterate overflowed.
    NonFinite,
}

/// Parameters of one sign iteration.
#[derive(Clone, Copy)]
pub(super) struct SignCfg<T> {
    pub max_iter: u32,
    pub tol: T,
    pub scaling: SignScaling,
    /// Whether [`hamiltonian_sign`] may end with squarings
    /// ([`Stop::squarings`]); the Lyapunov iteration ignores it.
    pub square: bool,
}

/// How a sign iteration ended: `z` holds `J ((X + I)^(2^squarings) - I)`
/// for the last Newton iterate `X` (`J sign(H)` itself when `squarings`
/// is 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct SignEnd {
    /// Newton steps taken.
    pub steps: u32,
    /// Squarings that stand for the last Newton steps ([`square_iterate`]).
    pub squarings: u32,
}

/// Relative change below which scaling is switched off.
const SCALING_OFF: f64 = 1e-2;
/// Largest relative change after which the sign iteration may end with
/// squarings ([`Stop::squarings`]).
const SQUARE_FROM: f64 = 0.15;
/// Relative change below which a non-decreasing change is read as
/// stagnation at rounding level rather than slow progress.
const STAGNATION: f64 = 1e-3;

/// Decides after each step whether the iteration has finished.
///
/// Two tests (after Higham, "Functions of Matrices", 2008, ch. 5): the relative
/// change `delta_k = ||X_{k+1} - X_k||_F / ||X_{k+1}||_F` falls below
/// `tol`, or it is already small and stopped decreasing. The second test
/// catches stagnation: when an eigenvalue is close to the imaginary axis the
/// sign function is ill-conditioned and rounding errors keep `delta_k` at a
/// level above any fixed tolerance, so a pure relative-change test would
/// never fire although the iterate is as good as it gets. In the linear
/// phase (an eigenvalue far from `+-1` being halved) `delta_k` still
/// decreases, so the second test does not fire there.
pub(super) struct Stop<T> {
    prev: T,
    tol: T,
    scaling_on: bool,
}

impl<T: RealField + Copy> Stop<T> {
    pub(super) fn new(cfg: &SignCfg<T>) -> Self {
        Stop {
            prev: c(f64::INFINITY),
            tol: cfg.tol,
            scaling_on: cfg.scaling != SignScaling::None,
        }
    }

    /// `Ok(true)` when converged, `Ok(false)` to go on, given the squared
    /// norms of the change and of the new iterate. Squared quantities are
    /// compared so that no square root sits on the critical path.
    pub(super) fn done(&mut self, diff2: T, new2: T) -> Result<bool, SignFail> {
        // The Newton map sends an eigenvalue `+-i w` scaled by `c = w` to
        // exactly zero: an iterate that vanished is singular, the mark of an
        // eigenvalue on the imaginary axis (not an overflow).
        if new2 == T::zero() {
            return Err(SignFail::Singular);
        }
        let d2 = diff2 / new2;
        if !d2.is_finite() {
            return Err(SignFail::NonFinite);
        }
        if d2 < c(SCALING_OFF * SCALING_OFF) {
            self.scaling_on = false;
        }
        let stagnated = d2 < c(STAGNATION * STAGNATION) && d2 >= self.prev;
        self.prev = d2;
        Ok(d2 <= self.tol * self.tol || stagnated)
    }

    /// After a step that [`Stop::done`] did not end: the squarings that
    /// stand for the remaining Newton steps, if at most three suffice.
    ///
    /// In the quadratic phase a step of relative change `delta` leaves an
    /// iterate about `e = delta^2` from the sign. `m` squarings of `X + I`
    /// ([`square_iterate`]) take the eigenvalues near `-1` to about
    /// `e^(2^m)` and those near `+1` to `2^(2^m)`, a ratio of
    /// `(e / 2)^(2^m)`; the test of [`Stop::done`] ends at `delta <= tol`,
    /// a ratio of about `tol^2`, so the smallest `m` with `(e / 2)^(2^m)
    /// <= tol^2` is taken, from a change of at most [`SQUARE_FROM`].
    fn squarings(&self) -> Option<u32> {
        let d2 = self.prev;
        if !(d2 <= c(SQUARE_FROM * SQUARE_FROM)) {
            return None;
        }
        let tol2 = self.tol * self.tol;
        let r2 = (d2 * c(0.5)) * (d2 * c(0.5));
        let r4 = r2 * r2;
        if r2 <= tol2 {
            Some(1)
        } else if r4 <= tol2 {
            Some(2)
        } else if r4 * r4 <= tol2 {
            Some(3)
        } else {
            None
        }
    }

    /// The scale `c_k`; `nx2` is the squared Frobenius norm of the iterate,
    /// `ny2` gives that of its inverse (called only for the Frobenius
    /// scale while scaling is on).
    pub(super) fn scale(
        &self,
        how: SignScaling,
        det: AbsDet<T>,
        nx2: T,
        ny2: impl FnOnce() -> T,
        d: usize,
    ) -> T {
        if !self.scaling_on {
            return T::one();
        }
        let s = match how {
            SignScaling::None => None,
            SignScaling::Determinant => det.root(d),
            SignScaling::Frobenius => {
                let r = sqrt(sqrt(nx2 / ny2()));
                (r.is_finite() && r > T::zero()).then_some(r)
            }
        };
        // A failed scale only costs speed, never correctness.
        s.unwrap_or(T::one())
    }
}

/// Pivot threshold for a matrix of squared Frobenius norm `nx2`.
pub(super) fn piv_tol<T: RealField + Copy>(nx2: T, d: usize) -> T {
    sqrt(nx2) * T::default_epsilon() * c(d as f64)
}

/// Smallest number of states for which the vector instance inverts the
/// iterates by blocks (`quasidef.rs`). On the hover's 4-state blocks the
/// block inverse made the thesis weights' solve 10 % slower (criterion
/// `care/hover12_f64`, 4.19 -> 4.60 us, four interleaved runs) while
/// Belkheiri et al.'s weights gained 6 % (`care_loop belkheiri`); the
/// quadrotor problems must not slow down, so blocks of 4 states keep the
/// sweep.
const BLOCKS_MIN: usize = 6;

/// Largest order for which [`is_involution`] is tried.
const INVOLUTION_MAX: usize = 8;

/// Whether `X = J^-1 Z` already satisfies `X^2 = I` to rounding level, tried
/// once the change is below 1/2.
///
/// An `X_k` with `X_k^2 = I` is `sign(H)`: it is a function of `H` that maps
/// each eigenvalue to `+-1` with the sign of its real part (the Newton map
/// keeps each half-plane). Newton's test sees this only one step later, and
/// for small orders the product costs a fraction of that step. It pays off
/// where convergence is faster than quadratic: when all eigenvalues of `H`
/// have one modulus, as for LQR of integrator chains with a position weight
/// (Butterworth closed-loop poles), the scaled iteration lands on the sign
/// exactly after a few steps. The test stops at the first row that fails,
/// so trying it early costs little: on the thesis weights' 2-state hover
/// blocks the iterate lands on the sign at a change of 0.29, which a
/// bound of 1/4 missed (a third step; care_loop hover 5.25 -> 4.99 us
/// with the bound at 1/2).
fn is_involution<T: RealField + Copy, const N: usize, const D: usize>(
    z: &[[T; D]; D],
    nz2: T,
    diff2: T,
) -> bool {
    if !(diff2 < nz2 * c(1.0 / 4.0)) {
        return false;
    }
    // Y = J Z = [Z21, Z22; -Z11, -Z12] and Y^2 = X^2.
    let mut y = [[T::zero(); D]; D];
    for i in 0..N {
        y[i] = z[N + i];
        for j in 0..D {
            y[N + i][j] = -z[i][j];
        }
    }
    let tol = T::default_epsilon() * c(4.0 * D as f64);
    let bound = tol * tol * nz2 * nz2;
    // Row by row, stopping at the first row that already exceeds the
    // bound: the squared error only grows, and an iterate that is not yet
    // the sign is far from it in its first row as much as anywhere, so a
    // failed test costs one row of the product, not the whole of it.
    let mut e2 = T::zero();
    for (i, yi) in y.iter().enumerate() {
        let mut row = [T::zero(); D];
        for (&yil, yl) in yi.iter().zip(&y) {
            if yil == T::zero() {
                continue;
            }
            for (r, &v) in row.iter_mut().zip(yl) {
                *r += yil * v;
            }
        }
        row[i] -= T::one();
        for &t in &row {
            e2 += t * t;
        }
        // Written so that NaN fails too.
        if !(e2 <= bound) {
            return false;
        }
    }
    true
}

/// Sign of a Hamiltonian `H` (order `D = 2 N`), iterated in Byers'
/// symmetric form.
///
/// For `J = [0, I; -I, 0]`, `Z = J H` is symmetric exactly when `H` is
/// Hamiltonian, and the Newton step becomes
/// `Z_{k+1} = (Z_k / c_k + c_k J Z_k^-1 J) / 2` (Byers 1987): the
/// iterates stay symmetric, i.e. every `J^-1 Z_k` stays Hamiltonian, and
/// `Z_k^-1` comes from the pivoted symmetric sweep, which needs no row
/// interchanges. `J Y J` only moves blocks: with `Y = Z^-1`,
/// `J Y J = [-Y22, Y21; Y12, -Y11]`.
///
/// On entry `z` holds `J H`; on success it holds `J sign(H)` (symmetrized),
/// or where `cfg.square` lets the last steps be squarings
/// ([`Stop::squarings`]), `J ((X + I)^(2^m) - I)` for the last iterate `X`
/// (symmetrized before it is squared): the matrix whose kernel the
/// extraction reads ([`square_iterate`]).
///
/// On x86-64 hosts with the `std` feature an instance compiled for AVX2
/// and FMA is run where the processor has both (`isa.rs`).
pub(super) fn hamiltonian_sign<T: RealField + Copy, const N: usize, const D: usize>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Result<SignEnd, SignFail> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if D >= super::isa::MIN_ORDER {
        if let Some(r) = super::isa::hamiltonian_sign::<T, N, D>(z, cfg) {
            return r;
        }
    }
    hamiltonian_sign_body::<T, N, D, Baseline>(z, cfg)
}

/// [`hamiltonian_sign`] itself. Inlined (with the sweep) into the
/// vector instance where there is one (`isa.rs`): a function compiled for a
/// target feature passes it on only to what it inlines.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
pub(super) fn hamiltonian_sign_body<T: RealField + Copy, const N: usize, const D: usize, I: Isa>(
    z: &mut [[T; D]; D],
    cfg: &SignCfg<T>,
) -> Result<SignEnd, SignFail> {
    const { assert!(D == 2 * N) };
    let half: T = c(0.5);
    let mut stop = Stop::new(cfg);
    let mut nz2 = norm2(z);
    let mut blocks = true;
    // w = -Z^-1, in place by the sweep (which needs a copy of Z first) or
    // written whole by the block inverse (which does not).
    let mut w = *z;
    for k in 0..cfg.max_iter {
        let mut det = None;
        // The first iterate, `J H` itself, is swept: its `-Q` and `G` are
        // often singular, and the search keeps its inverse accurate where
        // they are badly scaled.
        if I::BLOCKS && N >= BLOCKS_MIN && blocks && k > 0 {
            match quasidefinite_inverse::<T, N, D, I>(z, &mut w, nz2, piv_tol(nz2, D)) {
                Ok(d) => det = Some(d),
                // Not quasidefinite (an indefinite `Q`), or not accurately
                // so: the sweep for the rest of the solve.
                Err(()) => blocks = false,
            }
        }
        let det = match det {
            Some(d) => d,
            None => {
                // At the first step `w` is still the copy of `Z` it was
                // made as: zeroing it instead and copying here always cost
                // the M4 1,436 more instructions per hover CARE.
                if k > 0 {
                    w = *z;
                }
                sweep_inverse::<T, D, I>(&mut w, piv_tol(nz2, D))
                    .map_err(|()| SignFail::Singular)?
            }
        };
        let ck = stop.scale(cfg.scaling, det, nz2, || norm2(&w), D);
        let (fz, fw) = (half / ck, half * ck);
        // J Y J with Y = -W is [W22, -W21; -W12, W11]: row i < N of it is
        // [W[N+i][N..], -W[N+i][..N]], row N+i is [-W[i][N..], W[i][..N]].
        // One accumulator per column: a single running sum would make the
        // update latency-bound on its additions.
        let mut dacc = [T::zero(); N];
        let mut nacc = [T::zero(); N];
        for i in 0..N {
            let (top, bottom) = w.split_at(N);
            let (zl, zr) = z[i].split_at_mut(N);
            newton_update::<T, N, I>(zl, &bottom[i][N..], fz, fw, &mut dacc, &mut nacc);
            newton_update::<T, N, I>(zr, &bottom[i][..N], fz, -fw, &mut dacc, &mut nacc);
            let (zl, zr) = z[N + i].split_at_mut(N);
            newton_update::<T, N, I>(zl, &top[i][N..], fz, -fw, &mut dacc, &mut nacc);
            newton_update::<T, N, I>(zr, &top[i][..N], fz, fw, &mut dacc, &mut nacc);
        }
        let diff2 = dacc.iter().fold(T::zero(), |s, &v| s + v);
        nz2 = nacc.iter().fold(T::zero(), |s, &v| s + v);
        if stop.done(diff2, nz2)?
            || (D <= INVOLUTION_MAX && is_involution::<T, N, D>(z, nz2, diff2))
        {
            symmetrize(z);
            return Ok(SignEnd {
                steps: k + 1,
                squarings: 0,
            });
        }
        if let Some(m) = (I::BLOCKS && cfg.square)
            .then(|| stop.squarings())
            .flatten()
        {
            symmetrize(z);
            // Each squaring reads the whole of its operand while it writes
            // the result, so the two alternate between `z` and `w` (free
            // now: it held the last inverse).
            for k in 0..m {
                if k % 2 == 0 {
                    square_iterate::<T, N, D, I>(z, &mut w);
                } else {
                    square_iterate::<T, N, D, I>(&w, z);
                }
            }
            if m % 2 == 1 {
                *z = w;
            }
            return Ok(SignEnd {
                steps: k + 1,
                squarings: m,
            });
        }
    }
    Err(SignFail::NoConvergence)
}

/// Writes `J ((S + I)^2 - I)` into `out` for `z = J S`.
///
/// The Newton step `X+ = (X + X^-1) / 2` gives `X+ + I = X^-1 (X + I)^2 /
/// 2`, so `ker(X+ + I) = ker((X + I)^2)`: the stable invariant subspace,
/// which is all the extraction reads, comes from `(X + I)^2` as
/// accurately as from the next iterate, at the price of one product
/// instead of an inversion, and `m` squarings give that of `m` steps
/// (`(X + I)^(2^m)` has the eigenvalues `(lambda + 1)^(2^m)`: those near
/// `-1` go to zero, those near `+1` to `2^(2^m)`). With `S = -J z`,
/// `J ((S + I)^2 - I) = J S^2 + 2 z = z S + 2 z`, and the rows of `S` are
/// those of `z` moved and negated: row `l < N` of `S` is `-z[N + l]`,
/// row `N + l` is `z[l]` (read in place, the sign carried by the factor,
/// which rounds the same). Two rows at a time, so that each row of `S`
/// read serves two rows of the product.
#[inline(always)]
fn square_iterate<T: RealField + Copy, const N: usize, const D: usize, I: Isa>(
    z: &[[T; D]; D],
    out: &mut [[T; D]; D],
) {
    let two: T = c(2.0);
    for (pair, opair) in z.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
        let (r0, r1) = (&pair[0], &pair[1]);
        // Copied and scaled in place (`array::map` went through memory).
        let (mut a0, mut a1) = (*r0, *r1);
        for (x0, x1) in a0.iter_mut().zip(a1.iter_mut()) {
            (*x0, *x1) = (two * *x0, two * *x1);
        }
        // Rows l < N of S, then rows N + l: the order of l = 0..D.
        for l in 0..N {
            add_row_products::<T, D, I>(&mut a0, &mut a1, -r0[l], -r1[l], &z[N + l]);
        }
        for l in 0..N {
            add_row_products::<T, D, I>(&mut a0, &mut a1, r0[N + l], r1[N + l], &z[l]);
        }
        opair[0] = a0;
        opair[1] = a1;
    }
}

/// One half row of the Newton step: `x := fz x + g t` entry by entry,
/// with the squares of the change and of the new entries added to the
/// per-column sums `dacc` and `nacc` (a function, not a closure: see
/// [`add_row_products`]).
#[inline(always)]
fn newton_update<T: RealField + Copy, const N: usize, I: Isa>(
    zrow: &mut [T],
    wrow: &[T],
    fz: T,
    g: T,
    dacc: &mut [T; N],
    nacc: &mut [T; N],
) {
    for (((x, &t), da), na) in zrow
        .iter_mut()
        .zip(wrow)
        .zip(dacc.iter_mut())
        .zip(nacc.iter_mut())
    {
        let new = madd::<T, I>(fz, *x, g * t);
        let dv = new - *x;
        *da = madd::<T, I>(dv, dv, *da);
        *na = madd::<T, I>(new, new, *na);
        *x = new;
    }
}

/// `a0 += f0 s`, `a1 += f1 s` entry by entry, fused as the instance asks.
///
/// A function rather than a closure: a closure is not bound by the
/// caller's `inline(always)`, and one left out of line in the vector
/// instance (the wheel's fat-LTO build did so) is compiled without its
/// target features, where each fused multiply-add becomes a call into a
/// software `fma` (the dense solve took 160 us instead of 12).
#[inline(always)]
fn add_row_products<T: RealField + Copy, const D: usize, I: Isa>(
    a0: &mut [T; D],
    a1: &mut [T; D],
    f0: T,
    f1: T,
    s: &[T; D],
) {
    for ((x0, x1), &sv) in a0.iter_mut().zip(a1.iter_mut()).zip(s) {
        *x0 = madd::<T, I>(f0, sv, *x0);
        *x1 = madd::<T, I>(f1, sv, *x1);
    }
}

#[cfg(test)]
mod tests {
    use super::super::dense::{random_symmetric, Fused};
    use super::*;

    /// Replaces the diagonal blocks of the symmetric `z` by `-(C C' + I /
    /// 10)` and `C C' + I / 10`, `C` the block's own rows: `[-Q, -A'; -A,
    /// G]` with `Q` and `G` positive definite.
    fn make_quasidefinite<const N: usize, const D: usize>(z: &mut [[f64; D]; D]) {
        for (lo, sign) in [(0, -1.0), (N, 1.0)] {
            let mut b = [[0.0; N]; N];
            for i in 0..N {
                for j in 0..N {
                    b[i][j] = (0..N).map(|k| z[lo + i][k] * z[lo + j][k]).sum::<f64>();
                }
                b[i][i] += 0.1;
            }
            for i in 0..N {
                for j in 0..N {
                    z[lo + i][lo + j] = sign * b[i][j];
                }
            }
        }
    }

    fn stop(tol: f64) -> Stop<f64> {
        Stop::new(&SignCfg {
            max_iter: 50,
            tol,
            scaling: SignScaling::Determinant,
            square: true,
        })
    }

    /// Feeds relative changes `delta` and returns the step at which the
    /// test fires.
    fn fires_at(tol: f64, deltas: &[f64]) -> Option<usize> {
        let mut s = stop(tol);
        deltas.iter().position(|&d| s.done(d * d, 1.0).unwrap())
    }

    #[test]
    fn stagnation_at_rounding_level_stops_the_iteration() {
        // Near the imaginary axis the change settles at ~1e-10, far above
        // the tolerance: a pure relative-change test never fires.
        let deltas = [1.0, 0.3, 2e-2, 4e-5, 3e-10, 5e-10, 2e-10];
        assert!(deltas.iter().all(|&d| d > 1e-14));
        assert_eq!(fires_at(1e-14, &deltas), Some(5));
    }

    #[test]
    fn linear_phase_is_not_mistaken_for_stagnation() {
        // An unscaled iteration halving a large eigenvalue: the change is
        // large and decreasing, so neither test may fire.
        let deltas = [0.9999, 0.9998, 0.9996, 0.9992, 0.998];
        assert_eq!(fires_at(1e-8, &deltas), None);
        // Small but still decreasing changes do not fire either.
        let deltas = [1e-4, 5e-5, 2.5e-5, 1.2e-5];
        assert_eq!(fires_at(1e-12, &deltas), None);
    }

    /// The fewest squarings whose ratio `(delta^2 / 2)^(2^m)` is within
    /// `tol^2`: for `tol = 1.5e-8`, one from a change of `1.7e-4`, two
    /// from `1.6e-2`, three from [`SQUARE_FROM`]; none above it or when
    /// the test of [`Stop::done`] has fired.
    #[test]
    fn the_last_steps_become_squarings_near_the_sign() {
        let tol = 1.5e-8;
        for (delta, want) in [
            (0.3, None),
            (0.16, None),
            (0.12, Some(3)),
            (2e-2, Some(3)),
            (1e-2, Some(2)),
            (1e-3, Some(2)),
            (2e-4, Some(2)),
            (1.5e-4, Some(1)),
            (1e-6, Some(1)),
        ] {
            let mut s = stop(tol);
            for d in [1.0, 0.5, delta] {
                assert!(!s.done(d * d, 1.0).unwrap(), "{delta}");
            }
            assert_eq!(s.squarings(), want, "{delta}");
        }
        let mut s = stop(tol);
        assert!(s.done(1e-9 * 1e-9, 1.0).unwrap());
    }

    /// `square_iterate` is `J ((X + I)^2 - I)` for `X = -J z`, formed
    /// here by explicit products.
    #[test]
    fn a_squaring_is_the_square_of_the_iterate_plus_the_identity() {
        const N: usize = 4;
        const D: usize = 8;
        let mut rng = quad_testkit::rng::Rng::new(0x5157_0002_0000_0008);
        let mut j = [[0.0; D]; D];
        for i in 0..N {
            j[i][N + i] = 1.0;
            j[N + i][i] = -1.0;
        }
        let mul = |a: &[[f64; D]; D], b: &[[f64; D]; D]| {
            let mut p = [[0.0; D]; D];
            for i in 0..D {
                for k in 0..D {
                    for l in 0..D {
                        p[i][k] += a[i][l] * b[l][k];
                    }
                }
            }
            p
        };
        for _ in 0..5 {
            let z = random_symmetric::<D>(&mut rng);
            // X + I = I - J z.
            let mut x1 = mul(&j, &z);
            for (i, row) in x1.iter_mut().enumerate() {
                for v in row.iter_mut() {
                    *v = -*v;
                }
                row[i] += 1.0;
            }
            let mut k = mul(&x1, &x1);
            for (i, row) in k.iter_mut().enumerate() {
                row[i] -= 1.0;
            }
            let want = mul(&j, &k);
            for squared in [
                {
                    let mut got = [[0.0; D]; D];
                    square_iterate::<f64, N, D, Baseline>(&z, &mut got);
                    got
                },
                {
                    let mut got = [[0.0; D]; D];
                    square_iterate::<f64, N, D, Fused<true, true>>(&z, &mut got);
                    got
                },
            ] {
                for (g, w) in squared.iter().flatten().zip(want.iter().flatten()) {
                    assert!((g - w).abs() <= 1e-13 * (1.0 + w.abs()), "{g} {w}");
                }
            }
        }
    }

    /// On Hamiltonians with `Q, G` positive definite of order 24 and 18,
    /// the vector instances' iteration ends with squarings (the
    /// baseline's does not), and their power of the last iterate
    /// annihilates the stable invariant subspace, `range(I - S)` for the
    /// `S` of the iteration run to its end without them:
    /// `||K (I - S)||_F <= 1e-13 ||K||_F ||I - S||_F`, about what the
    /// rounding of the products leaves.
    fn squarings_keep_the_kernel<const N: usize, const D: usize>(seed: u64) {
        let mut rng = quad_testkit::rng::Rng::new(seed);
        let mut cfg = SignCfg {
            max_iter: 40,
            tol: f64::EPSILON.sqrt(),
            scaling: SignScaling::Determinant,
            square: true,
        };
        let mut squared = 0;
        for case in 0..10 {
            let mut z = random_symmetric::<D>(&mut rng);
            make_quasidefinite::<N, D>(&mut z);
            let (mut zk, mut zs, mut zb) = (z, z, z);
            cfg.square = true;
            let end = hamiltonian_sign_body::<f64, N, D, Fused<true, true>>(&mut zk, &cfg).unwrap();
            // The baseline instance keeps its Newton steps.
            let base = hamiltonian_sign_body::<f64, N, D, Baseline>(&mut zb, &cfg).unwrap();
            assert_eq!(base.squarings, 0);
            cfg.square = false;
            let plain =
                hamiltonian_sign_body::<f64, N, D, Fused<true, true>>(&mut zs, &cfg).unwrap();
            assert_eq!(plain.squarings, 0);
            if end.squarings == 0 {
                assert_eq!((end, zk), (plain, zs), "D {D} case {case}");
                continue;
            }
            squared += 1;
            assert!(
                end.steps + end.squarings <= plain.steps + 1,
                "D {D} case {case}"
            );
            // K = I - J zk, I - S = I + J zs (S = -J z for both).
            let (mut k, mut u) = ([[0.0; D]; D], [[0.0; D]; D]);
            for i in 0..N {
                for c in 0..D {
                    k[i][c] = -zk[N + i][c];
                    k[N + i][c] = zk[i][c];
                    u[i][c] = zs[N + i][c];
                    u[N + i][c] = -zs[i][c];
                }
            }
            for i in 0..D {
                k[i][i] += 1.0;
                u[i][i] += 1.0;
            }
            let (mut r2, mut k2, mut u2) = (0.0, 0.0, 0.0);
            for i in 0..D {
                for c in 0..D {
                    let r: f64 = (0..D).map(|l| k[i][l] * u[l][c]).sum();
                    r2 += r * r;
                    k2 += k[i][c] * k[i][c];
                    u2 += u[i][c] * u[i][c];
                }
            }
            assert!(
                r2 <= 1e-26 * k2 * u2,
                "D {D} case {case}: {:e}",
                (r2 / (k2 * u2)).sqrt()
            );
        }
        assert!(squared >= 5, "D {D}: {squared} of 10 squared");
    }

    #[test]
    fn squarings_keep_the_stable_subspace() {
        squarings_keep_the_kernel::<12, 24>(0x5157_0003_0000_0024);
        squarings_keep_the_kernel::<9, 18>(0x5157_0003_0000_0018);
    }

    #[test]
    fn convergence_and_overflow() {
        assert_eq!(fires_at(1e-8, &[1.0, 0.1, 1e-3, 1e-9]), Some(3));
        let mut s = stop(1e-8);
        assert_eq!(s.done(f64::INFINITY, 1.0), Err(SignFail::NonFinite));
        assert_eq!(s.done(1.0, f64::NAN), Err(SignFail::NonFinite));
        // A vanished iterate is singular, not an overflow.
        assert_eq!(s.done(1.0, 0.0), Err(SignFail::Singular));
    }

    /// The instance for the build's baseline target (one pivot per sweep
    /// pass) and the one with two pivots per pass give the same bits; with
    /// FMA as well, and with the block inverse of the quasidefinite
    /// iterates, they agree to rounding level; and the dispatch gives the
    /// bits of the instance with both where the processor has AVX2 and FMA
    /// (a fused multiply-add rounds alike in software and hardware) and the
    /// baseline's elsewhere. Host tests run with `std`, so the dispatch
    /// alone would leave the baseline untested on such machines.
    ///
    /// Half the cases are random symmetric matrices, which are not
    /// quasidefinite (the sweep throughout); the other half `J H` of a
    /// Hamiltonian with `Q, G` positive definite, whose iterates from the
    /// second on are, so that the block inverse runs.
    fn sign_instances_agree<const N: usize, const D: usize>(seed: u64) {
        let mut rng = quad_testkit::rng::Rng::new(seed);
        // The Newton steps only: squarings are the vector instances' own
        // (`squarings_keep_the_stable_subspace`).
        let cfg = SignCfg {
            max_iter: 40,
            tol: f64::EPSILON.sqrt(),
            scaling: SignScaling::Determinant,
            square: false,
        };
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        let vector = D >= super::super::isa::MIN_ORDER && super::super::isa::avx2_fma();
        #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
        let vector = false;
        let (mut solved, mut blocked) = (0, 0);
        for case in 0..20 {
            let mut z = random_symmetric::<D>(&mut rng);
            if case % 2 == 1 {
                // [-Q, -A'; -A, G] with Q = C C' + I / 10, G likewise.
                make_quasidefinite::<N, D>(&mut z);
            }
            let (mut one, mut two, mut fma, mut blk, mut disp) = (z, z, z, z, z);
            let r1 = hamiltonian_sign_body::<f64, N, D, Baseline>(&mut one, &cfg);
            let r2 = hamiltonian_sign_body::<f64, N, D, Fused<false, false>>(&mut two, &cfg);
            let r4 = hamiltonian_sign_body::<f64, N, D, Fused<true, false>>(&mut fma, &cfg);
            let r5 = hamiltonian_sign_body::<f64, N, D, Fused<true, true>>(&mut blk, &cfg);
            let r3 = hamiltonian_sign::<f64, N, D>(&mut disp, &cfg);
            solved += usize::from(r1.is_ok());
            blocked += usize::from(r5.is_ok() && blk != fma);
            assert_eq!((r1, one), (r2, two), "D {D} case {case}");
            let want = if vector { (r5, blk) } else { (r1, one) };
            assert_eq!(want, (r3, disp), "D {D} case {case}");
            // Rounding differences, amplified by the sign function's
            // conditioning: FMA at most 9.1e-14 over these cases (D 24
            // case 8, 11 steps; the others 3e-16 to 4.3e-15); with the
            // block inverse as well, on the quasidefinite cases, at most
            // 1.7e-15 (D 18 case 9).
            assert_eq!(r1, r4, "D {D} case {case}");
            assert_eq!(r1, r5, "D {D} case {case}");
            if r1.is_ok() {
                for (name, other) in [("fma", &fma), ("blocks", &blk)] {
                    let (mut d2, mut n2) = (0.0, 0.0);
                    for (p, q) in one.iter().flatten().zip(other.iter().flatten()) {
                        d2 += (p - q) * (p - q);
                        n2 += p * p;
                    }
                    assert!(
                        d2 <= 1e-24 * n2,
                        "{name} D {D} case {case}: {:e}",
                        (d2 / n2).sqrt()
                    );
                }
            }
        }
        // Not a comparison of failures only, nor of the sweep only.
        assert!(solved >= 10, "D {D}: {solved} of 20 solved");
        if N >= BLOCKS_MIN {
            assert!(
                blocked >= 5,
                "D {D}: the block inverse ran in {blocked} of 20"
            );
        } else {
            assert_eq!(blocked, 0, "D {D}: blocks below BLOCKS_MIN");
        }
    }

    #[test]
    fn sign_iteration_instances_agree() {
        sign_instances_agree::<12, 24>(0x5157_0001_0000_0024);
        sign_instances_agree::<4, 8>(0x5157_0001_0000_0008);
        sign_instances_agree::<9, 18>(0x5157_0001_0000_0018);
    }
}
