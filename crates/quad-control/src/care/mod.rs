//! Continuous-time algebraic Riccati equation (CARE).
//!
//! [`solve`] finds the stabilizing solution `P = P'` of
//!
//! ```text
//! A'P + PA - P G P + Q = 0,      G = B R^-1 B',
//! ```
//!
//! for `n = 1..=16` states and `m = 1..=4` inputs (in decoupled blocks of
//! at most 12 states, see step 2), together with the LQR gain
//! `K = R^-1 B' P` for which the closed loop `A - B K` is Hurwitz. It needs
//! `R = R' > 0`, `Q = Q'`, and a stabilizing solution to exist: no
//! eigenvalue of the Hamiltonian
//!
//! ```text
//!     H = [  A   -G  ]
//!         [ -Q   -A' ]
//! ```
//!
//! on the imaginary axis and its stable invariant subspace the graph of a
//! matrix (for `Q >= 0`: `(A, B)` stabilizable and no mode on the
//! imaginary axis unobservable through `Q`; then `P >= 0`); otherwise it
//! says which condition fails instead of returning a `P`. `Q` may be
//! indefinite, as in H-infinity problems and in some models of the
//! benchmark collections; the LQR designs of this crate, whose cost needs
//! `Q >= 0`, call [`solve_lqr`], which checks it.
//!
//! # Supported problems and accuracy
//!
//! Every solution returned has a Hurwitz closed loop (certified, step 7)
//! and a relative residual (step 8) at most [`CareOptions::max_residual`]
//! (`sqrt(eps)`); the refinement aims at [`CareOptions::residual_target`]
//! (`16 eps`). In `f64` the tests (`care/tests/carex.rs` and the others)
//! show, for the classes below, residuals of at most `1e-12` and, where
//! the collection gives the exact solution, `P` to the stated relative
//! error; `crates/quad-py/tests/test_care.py` checks the same classes and
//! dense 12-state, 4-input systems against scipy's
//! `solve_continuous_are`, within the first-order forward-error bounds of
//! the two solutions (residual over `sep` of the closed loop):
//!
//! - well-conditioned problems, the quadrotor hover and LQI problems,
//!   random dense systems of every size: residual near `eps`;
//! - indefinite `Q` (CAREX 1.3, 1.4, 2.5): residual near `eps`, the exact
//!   `X` of 2.5 to `1e-12`; at the collection's default `eps = 0` of 2.5
//!   the Hamiltonian's eigenvalues are `+-i` and no stabilizing solution
//!   exists: [`CareError::ImaginaryAxisEigenvalue`];
//! - badly scaled Hamiltonians (CAREX 2.6 up to `eps = 1e6`): exact `X` to
//!   `1e-14`;
//! - nearly singular `R` (CAREX 2.2, two inputs acting almost alike):
//!   `R` is equilibrated by powers of two and factored in double-word
//!   arithmetic, and accepted while a bound on the condition number of
//!   the equilibrated `R` is at most `1 / (16 m eps)` (`m` inputs):
//!   `1.4e14` for two inputs in `f64`, `2.6e5` in `f32` (the derivation
//!   is at `dw::max_r_condition`: below it `G = B R^-1 B'` is formed to
//!   working precision, so the residual reported is that of the caller's
//!   equation). In `f64` CAREX 2.2 is solved up to condition numbers of
//!   `8e13` with residuals of at most `2.2e-18` measured with an exactly
//!   formed `G`; an `R` beyond the bound is refused
//!   ([`CareError::RNotPositiveDefinite`]);
//! - stiff systems (CAREX 2.7, time scales `1 / eps` apart): solved for
//!   `eps` from `1e-2` to `1e-8` (at `1e-6`: residual `1.6e-27`, `P`
//!   within `4.2e-14` of a reference refined in extended precision, after
//!   two refinement steps; at `1e-8`, through the state scaling of
//!   step 3: residual `1.5e-33`, `P` within `1e-16` of a reference
//!   refined in exact arithmetic, without refinement).
//!
//! # Algorithm
//!
//! 1. **Validation.** Non-finite entries, asymmetric `Q` or `R` and `R`
//!    not positive definite (Cholesky `R = L L'`) are reported as
//!    [`CareError`]s. `G = W W'` with `W = B L^-T` is
//!    symmetric by construction. The CARE is homogeneous, `(A, B, Q, R)` and
//!    `(f A, f B, f Q, f R)` having the same `P` and `K`, so the data are
//!    first multiplied by the power of two `f` that brings
//!    `max(||A||, sqrt(||Q|| ||G||))` near one: exact, and the squared
//!    norms and determinants below then neither under- nor overflow.
//! 2. **Decoupling.** States and inputs are split into the connected
//!    components of their coupling graph (`A[i][j]`, `A[j][i]` or `Q[i][j]`
//!    nonzero joins states `i, j`; `B[i][k]` joins state `i` and input `k`;
//!    `R[k][l]` joins inputs `k, l`). After the permutation all four matrices
//!    are block diagonal with the same blocks; the stabilizing solution is
//!    unique, so it is block diagonal too, and each block is solved alone.
//!    This is exact, and zero blocks of `P` and `K` are exactly zero. The
//!    hover linearization of a quadrotor splits into two 4-state and two
//!    2-state blocks: Hamiltonians of order 8, 8, 4, 4 instead of 24; with
//!    the integrals of the position and yaw errors appended (LQI), 16
//!    states split into 5, 5, 3 and 3. A block has at
//!    most [`MAX_BLOCK_STATES`] = 12 states; a problem of 13 to 16 states
//!    is accepted only if it decouples into such blocks, otherwise
//!    [`CareError::BlockTooLarge`] is returned.
//! 3. **Balancing.** With `P = s X` the equation becomes
//!    `A'X + XA - X (sG) X + Q/s = 0`; `s`, a power of two near
//!    `sqrt(||Q||_F / ||G||_F)`, gives both constant blocks of the
//!    Hamiltonian the same norm without any rounding error, so problems
//!    whose `Q` and `G` differ by many decades behave like balanced ones.
//!    When `||Q|| ||G||` is negligible beside `||A||^2`, `P` is the
//!    minimum-energy solution of size `||A|| / ||G||` and `X` would be
//!    huge; if step 5 then finds no graph, steps 4-5 are repeated with `s`
//!    near `(||A|| + sqrt(||A||^2 + ||Q|| ||G||)) / ||G||`, the size of `P`
//!    in the scalar CARE. Should the sign iteration find an iterate
//!    singular to working precision, the attempt is repeated once after a
//!    symplectic diagonal scaling of the states by powers of two,
//!    `A -> D^-1 A D`, `G -> D^-1 G D^-1`, `Q -> D Q D`, `P = D^-1 P~ D^-1`
//!    (a similarity of `H` by `diag(D, D^-1)`, Benner 2000; `D` chosen as
//!    in Parlett & Reinsch's balancing), which brings fast and slow states
//!    of a stiff system to one size without moving an eigenvalue: a
//!    Hamiltonian with an eigenvalue on the imaginary axis is refused
//!    again.
//! 4. **Sign of the Hamiltonian** by the scaled Newton iteration
//!    `X_{k+1} = (X_k / c_k + c_k X_k^-1) / 2`, `X_0 = H`, which converges
//!    quadratically to `S = sign(H)` (Roberts 1980; Byers 1987). It runs in
//!    Byers' symmetric form: `Z = J H` with `J = [0, I; -I, 0]` is symmetric
//!    because `H` is Hamiltonian, and the step becomes
//!    `Z_{k+1} = (Z_k / c_k + c_k J Z_k^-1 J) / 2`, so every iterate stays
//!    Hamiltonian and `Z_k^-1` comes from a symmetric Gauss-Jordan sweep
//!    (Goodnight 1979) with Bunch-Kaufman pivoting (1977), which needs no
//!    row interchanges. The scale is Byers' determinantal
//!    `c_k = |det X_k|^(1/2n)`, read off the pivots of that sweep, or
//!    optionally the Frobenius-norm scale of Kenney & Laub (1992); it is
//!    switched off once the iteration is in its quadratic phase (Higham
//!    2008, ch. 5). The iteration stops when the relative change
//!    `||X_{k+1} - X_k||_F / ||X_{k+1}||_F` is at most
//!    [`CareOptions::sign_tol`] or, once below `1e-3`, stops decreasing:
//!    near the imaginary axis `sign(H)` is ill-conditioned, rounding keeps
//!    the change above any fixed tolerance, and a pure relative-change test
//!    would run into the cap. For orders up to 8 it also stops as soon as
//!    `X_k^2 = I` to rounding level, which saves a step when Byers' scale
//!    lands on the sign exactly (all eigenvalues of one modulus, as for
//!    integrator chains). Where one to three more steps would end the
//!    iteration, they are replaced by squarings (from a change of at most
//!    0.15; `Stop::squarings` in `sign.rs` has the rule): the unscaled step
//!    gives `X_{k+1} + I = X_k^-1 (X_k + I)^2 / 2`, so `ker(X_{k+1} + I) =
//!    ker((X_k + I)^2)`, and step 5 reads the subspace from `(X_k + I)^(2^m)`
//!    as accurately as from `X_{k+m}`, for one product of order `2n` per
//!    squaring instead of an inversion (the dense 12 x 4 block: three Newton
//!    steps and three squarings instead of six steps; the vector instance
//!    below only). An iterate that is singular to working precision means an
//!    eigenvalue on the imaginary axis. On x86-64 hosts with the `std`
//!    feature, the iteration and the extraction's least squares run in an
//!    instance compiled for AVX2 and FMA where the processor has both, with
//!    two pivots per sweep pass where the pivoting rule allows and fused
//!    multiply-adds (`isa.rs`): about a quarter less time than the baseline
//!    instance on a dense 12-state block, answers that differ from the
//!    baseline's in the last bits only, held to the same residual and
//!    certificate. From its second step on, that instance inverts the iterates
//!    of blocks of 6 states or more by blocks where they are quasidefinite
//!    (`-Z_11` and `Z_22` positive definite, as they are for `Q >= 0`), each
//!    block inverse probed against the sweep's accuracy (`quasidef.rs`): a
//!    further 8 % on the dense block. The rest of the solve runs in an
//!    instance compiled for AVX2 there, with the baseline's bits.
//! 5. **Extraction.** The stable invariant subspace of `H` is
//!    `ker(S + I)`; when it is the graph of `X`, `(S + I) [I; X] = 0`, i.e.
//!
//!    ```text
//!    [ S12     ]       [ S11 + I ]
//!    [ S22 + I ] X = - [ S21     ]
//!    ```
//!
//!    `2n` equations per column for `n` unknowns (Roberts 1980; Byers 1987;
//!    Gardiner & Laub 1986), solved in the least-squares sense by Householder
//!    QR, symmetrized, and scaled back to `P = s X`. A numerically
//!    rank-deficient coefficient matrix or a gross misfit means the stable
//!    subspace is no graph: `(A, B)` is not stabilizable. After squarings,
//!    `(X_k + I)^(2^m)` takes the place of `S + I`, and the fit must be at
//!    rounding level; otherwise steps 4-5 are repeated without squarings.
//! 6. **Newton-Kleinman refinement** (Kleinman 1968), while the relative
//!    residual is above [`CareOptions::residual_target`] or the residual
//!    against the terms actually summed,
//!    `||Res|| / (||Q|| + ||A'P + PA|| + ||PGP||)`, is above `sqrt(eps)`:
//!    in a stiff problem `||G|| ||P||^2` can dwarf those terms, and the
//!    first measure reads rounding level for a `P` with three correct
//!    digits (CAREX 2.7 at `eps = 1e-6`). With the closed
//!    loop `F = A - G P_k`, solve `F' D + D F = -(A'P_k + P_k A - P_k G P_k + Q)`
//!    and set `P_{k+1} = P_k + D`: Kleinman's step
//!    `F' P_{k+1} + P_{k+1} F = -(Q + P_k G P_k)` written for the
//!    correction, so its rounding errors scale with the residual and the
//!    Lyapunov solve needs only a few correct digits. Each Lyapunov equation
//!    is solved by the sign iteration of Roberts (1980):
//!    `F_{k+1} = (F_k / c_k + c_k F_k^-1) / 2`,
//!    `C_{k+1} = (C_k / c_k + c_k F_k^-T C_k F_k^-1) / 2`, `F_k -> -I`,
//!    `C_k -> 2 D`. A step is kept only if it lowers the relative residual,
//!    or lowers the residual against the terms while the relative one
//!    stays at most the target (or where it was); with the
//!    sign function's accuracy the first one usually reaches rounding level,
//!    and on well-conditioned problems none is needed.
//! 7. **Certificate.** The closed loop is verified Hurwitz before anything
//!    is returned. A Lyapunov solve of step 6 does that on the way
//!    (`F_k -> -I`); otherwise one product suffices: `H [I; X] = [I; X] F`
//!    gives `sign(F) + I = S11 + I + S12 X`, which vanishes for a Hurwitz
//!    `F` and has an eigenvalue 2 otherwise, so a norm below 1/2 certifies
//!    `F`. Only if that test is inconclusive is the sign iteration of `F`
//!    run.
//! 8. **Gain and residual.** `K = L^-T (W' P)` and the relative residual
//!
//!    ```text
//!    ||A'P + PA - PGP + Q||_F / (||Q||_F + 2 ||A||_F ||P||_F + ||G||_F ||P||_F^2)
//!    ```
//!
//!    of the whole problem. A block with `Q = 0` and a Hurwitz `A` has
//!    `P = 0` exactly; it is recognized first, because any rounding-level
//!    `P != 0` would have a relative residual of order one there.
//!
//! # Sizes: the `2n` problem
//!
//! The Hamiltonian has order `2n`, which stable Rust cannot write as a const
//! generic expression (`SMatrix<T, {2 * N}, {2 * N}>` needs
//! `generic_const_exprs`). The public API is typed (`SMatrix<T, N, N>` and
//! friends). Behind it, the decoupling produces blocks whose sizes are only
//! known at run time, so the block solver is **monomorphized per block
//! order with a second const parameter**: `solve_block::<T, NB, HB>` works
//! on `[[T; NB]; NB]` and `[[T; HB]; HB]` arrays, `HB = 2 NB` being checked
//! at compile time by an inline `const { assert!(HB == 2 * NB) }`, and a
//! `match` on the block size picks one of the twelve instances (or of the
//! orders the build contains, see "Choosing the block sizes"). Every loop
//! then has a compile-time trip count, the compiler unrolls and vectorizes
//! it without bounds checks, and a 2-state block touches 4 x 4 arrays, not
//! 24 x 24 ones (a runtime-sized kernel would work in fixed 24 x 24 buffers
//! and spend much of a small block's solve clearing and copying them).
//! The kernels depend only on the block order, not on the caller's `N` and
//! `M`, so each scalar type gets twelve instances in all (the flash they
//! take on a Cortex-M4F is measured in `firmware/README.md`, "Where the
//! bytes go"). The limits `1 <= N <= 16`
//! and `1 <= M <= 4` are checked at compile time:
//!
//! ```compile_fail
//! use nalgebra::SMatrix;
//! use quad_control::care::{self, CareOptions};
//! let a = SMatrix::<f64, 17, 17>::zeros();
//! let b = SMatrix::<f64, 17, 1>::zeros();
//! let q = SMatrix::<f64, 17, 17>::identity();
//! let r = SMatrix::<f64, 1, 1>::identity();
//! let _ = care::solve(&a, &b, &q, &r, &CareOptions::default()); // 17 > 16 states
//! ```
//!
//! ```compile_fail
//! use nalgebra::SMatrix;
//! use quad_control::care::{self, CareOptions};
//! let a = SMatrix::<f64, 2, 2>::zeros();
//! let b = SMatrix::<f64, 2, 5>::zeros();
//! let q = SMatrix::<f64, 2, 2>::identity();
//! let r = SMatrix::<f64, 5, 5>::identity();
//! let _ = care::solve(&a, &b, &q, &r, &CareOptions::default()); // 5 > 4 inputs
//! ```
//!
//! A coupled block of more than 12 states is refused at run time:
//!
//! ```
//! use nalgebra::SMatrix;
//! use quad_control::care::{self, CareError, CareOptions};
//! let a = SMatrix::<f64, 13, 13>::identity();
//! let b = SMatrix::<f64, 13, 1>::repeat(1.0);
//! let q = SMatrix::<f64, 13, 13>::repeat(1.0);
//! let r = SMatrix::<f64, 1, 1>::identity();
//! let err = care::solve(&a, &b, &q, &r, &CareOptions::default()).unwrap_err();
//! assert_eq!(err, CareError::BlockTooLarge(13));
//! ```
//!
//! All work is bounded: the Hamiltonian iteration by
//! [`CareOptions::max_sign_iterations`], each Lyapunov solve by
//! [`CareOptions::max_lyapunov_iterations`], the refinement by
//! [`CareOptions::max_refinement_steps`], everything else by the block
//! order. There is no heap; the largest block (12 states) keeps about
//! 20 KB of arrays on the stack in `f64`, half that in `f32`.
//!
//! # Choosing the block sizes
//!
//! Each block order a build contains costs flash: on a Cortex-M4F
//! (`opt-level = "z"`, fat LTO, `f32`) the twelve instances are most of the
//! solver's code, while a hover LQR only ever solves blocks of 2 and 4
//! states (and an LQI on the hover model 3 and 5). Cargo features of
//! `quad-control` choose them:
//!
//! - By default every order `1..=12` is compiled: nothing to do on a host.
//! - `care-blocks-only` keeps only the orders named by `care-block-N`
//!   features (`N = 1..=12`). A hover-LQR firmware writes
//!
//!   ```toml
//!   quad-control = { version = "0.1", default-features = false, features = [
//!       "care-blocks-only", "care-block-2", "care-block-4",
//!   ] }
//!   ```
//!
//!   and a block of any other order is refused at run time with
//!   [`CareError::BlockSizeNotCompiled`] naming the order, never a panic;
//!   [`block_size_compiled`] says beforehand whether a build has an order.
//! - `care-blocks-all` brings every order back whatever else is enabled.
//!
//! Cargo unifies features over the dependency graph, and
//! `care-blocks-only` is the one feature that removes code: it belongs in
//! the manifest of the final binary (the firmware), never in a library's,
//! where it would take the orders away from every other user of the
//! crate. The orders a problem needs are the sizes of the components of
//! its coupling graph (step 2), which depend on the sparsity of `A`, `B`,
//! `Q` and `R`: a `Q` or `R` with off-diagonal weights can join blocks
//! that a diagonal one keeps apart.
//!
//! # Example
//!
//! The per-axis double integrator of Belkheiri et al. (2012), Table II:
//! `Q = diag(100, 100)`, `R = 1` gives `K = (sqrt(q1), sqrt(q2 + 2 sqrt(q1)))
//! = (10, 10.95)`.
//!
//! ```
//! use nalgebra::{Matrix1, Matrix2, Vector2};
//! use quad_control::care::{self, CareOptions};
//!
//! let a = Matrix2::new(0.0_f64, 1.0, 0.0, 0.0);
//! let b = Vector2::new(0.0, 1.0);
//! let q = Matrix2::new(100.0, 0.0, 0.0, 100.0);
//! let r = Matrix1::new(1.0);
//! let sol = care::solve(&a, &b, &q, &r, &CareOptions::default())?;
//! assert!((sol.k[(0, 0)] - 10.0).abs() < 1e-12);
//! assert!((sol.k[(0, 1)] - 120.0_f64.sqrt()).abs() < 1e-12);
//! assert!(sol.residual < 1e-13);
//! assert!(sol.sign_iterations <= 12);
//!
//! // An uncontrollable unstable mode is reported, not papered over.
//! let a = Matrix2::new(1.0, 0.0, 0.0, -1.0);
//! let b = Vector2::new(0.0, 1.0);
//! let err = care::solve(&a, &b, &Matrix2::identity(), &r, &CareOptions::default());
//! assert_eq!(err.unwrap_err(), care::CareError::NotStabilizable);
//! # Ok::<(), care::CareError>(())
//! ```
//!
//! # References
//!
//! - J. D. Roberts, "Linear model reduction and solution of the algebraic
//!   Riccati equation by use of the sign function", Int. J. Control 32(4),
//!   1980 (report 1971).
//! - R. Byers, "Solving the algebraic Riccati equation with the matrix sign
//!   function", Linear Algebra Appl. 85, 1987.
//! - J. D. Gardiner and A. J. Laub, "A generalization of the matrix-sign-
//!   function solution for algebraic Riccati equations", Int. J. Control
//!   44(3), 1986.
//! - C. Kenney and A. J. Laub, "Rational iterative methods for the matrix
//!   sign function", SIAM J. Matrix Anal. Appl. 12(2), 1991; "On scaling
//!   Newton's method for polar decomposition and the matrix sign function",
//!   SIAM J. Matrix Anal. Appl. 13(3), 1992.
//! - D. L. Kleinman, "On an iterative technique for Riccati equation
//!   computations", IEEE Trans. Automat. Control 13(1), 1968.
//! - N. J. Higham, "Functions of Matrices", SIAM 2008, ch. 5;
//!   "Accuracy and Stability of Numerical Algorithms", SIAM 2002.
//! - M. Belkheiri, A. Rabhi, A. El Hajjaji, C. Pégard, "Different
//!   linearization control techniques for a quadrotor system", 2012.

// NaN must fail every acceptance test, so comparisons are written as
// `!(x <= tol)` rather than `x > tol`; and index loops that mirror the
// matrix formulas read better than iterator chains over several arrays.
#![allow(clippy::needless_range_loop)]

mod block;
mod dense;
mod dw;
mod error;
mod gain;
mod graph;
#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod isa;
mod lstsq;
mod lyapunov;
mod partition;
mod quasidef;
mod sign;
mod sweep;

#[cfg(test)]
mod tests;

pub use error::{CareError, Operand, Stage};

use block::{BlockStats, Indices, Sink, Source};
use dense::{c, sqrt, MMAX, NMAX, NTOTAL};
use nalgebra::{RealField, SMatrix};

/// Largest number of states [`solve`] accepts.
pub const MAX_STATES: usize = NTOTAL;
/// Largest number of states of one decoupled block (step 2 of the
/// [module documentation](self)).
pub const MAX_BLOCK_STATES: usize = NMAX;
/// Largest number of inputs [`solve`] accepts.
pub const MAX_INPUTS: usize = MMAX;

/// How the Newton sign iteration is scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SignScaling {
    /// Byers' determinantal scaling `c = |det Z|^(1/d)` (Byers 1987),
    /// computed from the pivots of the inversion.
    #[default]
    Determinant,
    /// `c = sqrt(||Z||_F / ||Z^-1||_F)` (Kenney & Laub 1992), where the
    /// iterate is `(Z / c + c Z^-1) / 2`.
    Frobenius,
    /// Unscaled Newton: converges, but an eigenvalue of modulus `r` costs
    /// about `log2(r)` extra steps.
    None,
}

/// Caps and tolerances of [`solve`]. `Default` suits both `f32` and `f64`:
/// the tolerances are multiples of the type's machine epsilon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareOptions<T> {
    /// Cap on the Newton steps for the sign of each Hamiltonian (default 40;
    /// well-conditioned problems need 5-10).
    pub max_sign_iterations: u32,
    /// Relative change of a sign iterate at which it is accepted. Newton
    /// converges quadratically, so a change of `delta` leaves an error of
    /// about `delta^2`; the default `sqrt(eps)` gives full accuracy, so
    /// that well-conditioned problems need no refinement step.
    pub sign_tol: T,
    /// Scaling of both sign iterations.
    pub scaling: SignScaling,
    /// Scale `Q` and `G` to equal norms before the sign iteration, or to
    /// the size of `P` when that finds no graph (step 3 of the module
    /// documentation; default true). The unit scaling of the whole problem
    /// (step 1) is always on: it is exact.
    pub balance: bool,
    /// Solve the independent blocks of the coupling graph separately
    /// (default true). Exact; turning it off only costs time, and refuses
    /// problems of more than [`MAX_BLOCK_STATES`] states
    /// ([`CareError::BlockTooLarge`]).
    pub decouple: bool,
    /// Cap on Newton-Kleinman refinement steps (default 4). Steps are only
    /// taken while the residual is above `residual_target` and kept only if
    /// they lower it. The closed loop is certified Hurwitz in every case;
    /// with 0 the sign-function solution is returned unrefined.
    pub max_refinement_steps: u32,
    /// Cap on the sign steps of each Lyapunov solve (default 40).
    pub max_lyapunov_iterations: u32,
    /// Relative change at which a Lyapunov sign iterate is accepted
    /// (default `eps^(1/4)`). A refinement step only needs a correction with
    /// a few correct digits: an error `eta` in the correction leaves a
    /// residual about `eta` times the previous one.
    pub lyapunov_tol: T,
    /// Relative residual at which refinement stops (default `16 eps`); 0
    /// tries a refinement step on every problem.
    pub residual_target: T,
    /// Largest relative residual accepted as a solution (default
    /// `sqrt(eps)`); above it [`CareError::Inaccurate`] is returned.
    pub max_residual: T,
    /// Largest `|X[i][j] - X[j][i]|` accepted for `Q` and `R`, relative to
    /// their largest entry (default `100 eps`). The solver uses
    /// `(X + X') / 2`.
    pub symmetry_tol: T,
}

impl<T: RealField + Copy> Default for CareOptions<T> {
    fn default() -> Self {
        let eps = T::default_epsilon();
        CareOptions {
            max_sign_iterations: 40,
            sign_tol: sqrt(eps),
            scaling: SignScaling::Determinant,
            balance: true,
            decouple: true,
            max_refinement_steps: 4,
            max_lyapunov_iterations: 40,
            lyapunov_tol: sqrt(sqrt(eps)),
            residual_target: eps * c(16.0),
            max_residual: sqrt(eps),
            symmetry_tol: eps * c(100.0),
        }
    }
}

/// The stabilizing solution of a CARE and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareSolution<T, const N: usize, const M: usize> {
    /// The stabilizing solution `P = P'`.
    pub p: SMatrix<T, N, N>,
    /// The optimal gain `K = R^-1 B' P`; `u = -K x` makes `A - B K` Hurwitz.
    pub k: SMatrix<T, M, N>,
    /// Newton steps of the Hamiltonian sign iteration, each squaring of
    /// step 4 of the module's algorithm counted as the step it
    /// stands for (the largest over the independent blocks; 0 for a
    /// problem whose `P` is exactly zero; for a block solved under the
    /// second balancing of step 3, the steps of that attempt).
    pub sign_iterations: u32,
    /// Newton-Kleinman refinement steps that were kept (the largest over the
    /// blocks); 0 when the sign-function solution was already at
    /// [`CareOptions::residual_target`].
    pub refinement_steps: u32,
    /// Number of independent blocks the problem was split into.
    pub blocks: usize,
    /// `||A'P + PA - PGP + Q||_F / (||Q||_F + 2 ||A||_F ||P||_F + ||G||_F ||P||_F^2)`.
    pub residual: T,
}

#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn check_finite<T: RealField + Copy, const R: usize, const C: usize>(
    x: &SMatrix<T, R, C>,
    op: Operand,
) -> Result<(), CareError> {
    if dense::all_finite(x.as_slice()) {
        Ok(())
    } else {
        Err(CareError::NonFiniteInput(op))
    }
}

#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn symmetrized<T: RealField + Copy, const D: usize>(
    x: &SMatrix<T, D, D>,
    tol: T,
    op: Operand,
) -> Result<SMatrix<T, D, D>, CareError> {
    let xt = x.transpose();
    let (mut amax, mut dmax) = (T::zero(), T::zero());
    for (&u, &v) in x.as_slice().iter().zip(xt.as_slice()) {
        amax = amax.max(dense::abs(u));
        dmax = dmax.max(dense::abs(u - v));
    }
    if dmax <= tol * amax {
        Ok((x + xt) * c::<T>(0.5))
    } else {
        Err(CareError::NotSymmetric(op))
    }
}

/// The power of two `f` that brings the data to unit size, or 1.
///
/// The CARE is homogeneous: `(A, B, Q, R)` and `(f A, f B, f Q, f R)` have
/// the same `P` and the same `K = R^-1 B'P`, and with `f` a power of two the
/// scaled copies are exact. The kernels square norms and multiply `2n`
/// pivots into a determinant, which under- or overflow for data far from
/// unit size: entries of 1e-187 have squared norms of zero (a spurious
/// `NumericalOverflow`), and with entries of 1e-87 the determinant
/// underflows, Byers' scale is lost and the sign iteration needs 19 steps
/// where the same problem at unit size needs 2. The size is that of the
/// balanced Hamiltonian, `max(||A||, sqrt(||Q|| ||G||))`, with the largest
/// entries standing in for the norms and `max|B|^2 / max|R|` for `||G||`;
/// it only needs to be right to within many decades.
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn unit_scale<T: RealField + Copy, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
) -> T {
    // The largest entries, once each (their order of comparison does not
    // matter: a maximum is exact).
    let largest = |x: &[T]| nalgebra::try_convert::<T, f64>(dense::largest_abs(x));
    let largest_of = [
        largest(a.as_slice()),
        largest(b.as_slice()),
        largest(q.as_slice()),
        largest(r.as_slice()),
    ];
    let log2_amax = |m: Option<f64>| -> f64 {
        match m {
            Some(v) if v > 0.0 && v.is_finite() => dense::log2_approx(v),
            _ => f64::NEG_INFINITY,
        }
    };
    let floor = |x: f64| {
        // A cast truncates toward zero.
        let mut e = x as i64;
        if e as f64 > x {
            e -= 1;
        }
        e
    };
    let [ma, mb, mq, mr] = largest_of;
    let la = log2_amax(ma);
    let lg = 2.0 * log2_amax(mb) - log2_amax(mr);
    let lq = log2_amax(mq);
    let size = la.max(0.5 * (lq + lg));
    if !size.is_finite() {
        return T::one();
    }
    // floor(size), so that data scaled by 2^k get exactly k added.
    let mut e = floor(size);
    // Never scale the largest entry of A, B, Q or R into the subnormal
    // range, where it would lose bits (an R of 2e-319 beside a G of 1e11,
    // moved further down, would lose bits, and K, which goes with 1 / R,
    // would be off by 1e-5; entries far below their own matrix's largest
    // may become subnormal, they are below eps of it), nor near overflow.
    // Data that span more than the range then stay large or small and may
    // overflow: a typed error instead of a silently inexact answer. T's
    // exponent range from log2(T::MAX): 1024 for f64, 128 for f32; the
    // smallest normal exponent is 2 minus that.
    let l_max = T::max_value()
        .and_then(|m| nalgebra::try_convert::<T, f64>(m))
        .map(|m| floor(dense::log2_approx(m) + 0.5))
        .unwrap_or(1024);
    let (mut smallest, mut largest) = (f64::INFINITY, 0.0_f64);
    for v in largest_of.into_iter().flatten() {
        if v > 0.0 {
            smallest = smallest.min(v);
            largest = largest.max(v);
        }
    }
    if smallest.is_finite() && largest.is_finite() {
        // f * smallest >= 2^(2 - l_max), f * largest <= 2^(l_max - 8), with
        // a step of margin for the approximate logarithm; the first wins.
        let keep_small = floor(dense::log2_approx(smallest)) - (2 - l_max) - 1;
        let keep_large = floor(dense::log2_approx(largest)) + 1 - (l_max - 8);
        e = e.min(keep_small).max(keep_large.min(keep_small));
    }
    let f = dense::exp2_int(-e).map(c::<T>);
    match f {
        Some(f) if f > T::zero() && f.is_finite() && (T::one() / f).is_finite() => f,
        _ => T::one(),
    }
}

/// The block kernels of this build: [`block_size_compiled`] and the
/// dispatch on the block order, from one list, so that the two cannot
/// disagree. An order is compiled unless `care-blocks-only` is on without
/// `care-blocks-all` or its own `care-block-N`.
macro_rules! block_kernels {
    ($($n:literal => $h:literal, $feat:tt;)*) => {
        /// Whether this build contains the kernel for decoupled blocks of
        /// `states` states (step 2 of the [module documentation](self);
        /// "Choosing the block sizes"). A block of an order it leaves out
        /// is refused with [`CareError::BlockSizeNotCompiled`].
        ///
        /// ```
        /// use quad_control::care;
        /// assert!(!care::block_size_compiled(0));
        /// assert!(!care::block_size_compiled(care::MAX_BLOCK_STATES + 1));
        /// # #[cfg(not(feature = "care-blocks-only"))]
        /// assert!((1..=care::MAX_BLOCK_STATES).all(care::block_size_compiled));
        /// ```
        pub const fn block_size_compiled(states: usize) -> bool {
            match states {
                $($n => cfg!(any(
                    not(feature = "care-blocks-only"),
                    feature = "care-blocks-all",
                    feature = $feat
                )),)*
                _ => false,
            }
        }

        /// [`block::solve_block`] for a block of `ns >= 1` states,
        /// monomorphized for the orders this build contains.
        // With no order compiled, every arm that uses the block is gone.
        #[cfg_attr(
            all(
                feature = "care-blocks-only",
                not(any(feature = "care-blocks-all", $(feature = $feat),*))
            ),
            allow(unused_variables)
        )]
        fn solve_block_of<T: RealField + Copy>(
            ns: usize,
            src: &Source<'_, T>,
            idx: &Indices,
            sink: &mut Sink<'_, T>,
            opts: &CareOptions<T>,
        ) -> Result<BlockStats<T>, CareError> {
            match ns {
                $(
                    #[cfg(any(
                        not(feature = "care-blocks-only"),
                        feature = "care-blocks-all",
                        feature = $feat
                    ))]
                    $n => block::solve_block::<T, $n, $h>(src, idx, sink, opts),
                )*
                // Guarded, so that it is no unreachable pattern when every
                // order is compiled.
                ns if ns <= NMAX => Err(CareError::BlockSizeNotCompiled(ns)),
                _ => Err(CareError::BlockTooLarge(ns)),
            }
        }
    };
}

block_kernels! {
    1 => 2, "care-block-1";
    2 => 4, "care-block-2";
    3 => 6, "care-block-3";
    4 => 8, "care-block-4";
    5 => 10, "care-block-5";
    6 => 12, "care-block-6";
    7 => 14, "care-block-7";
    8 => 16, "care-block-8";
    9 => 18, "care-block-9";
    10 => 20, "care-block-10";
    11 => 22, "care-block-11";
    12 => 24, "care-block-12";
}

/// [`solve`] for an LQR design: the cost `integral x'Qx + u'Ru` needs
/// `Q = Q' >= 0`, which the equation itself does not, so it is checked
/// here (Cholesky with diagonal pivoting, Higham 2002, ch. 10) before the
/// equation is solved.
///
/// # Errors
///
/// [`CareError::NonFiniteInput`] or [`CareError::NotSymmetric`] for `Q` as
/// in [`solve`], [`CareError::QNotPositiveSemidefinite`] for a `Q` with a
/// negative eigenvalue beyond rounding level, then every error of
/// [`solve`].
///
/// ```
/// use nalgebra::{Matrix1, Matrix2, Vector2};
/// use quad_control::care::{self, CareError, CareOptions};
/// let a = Matrix2::new(0.0_f64, 1.0, 0.0, 0.0);
/// let b = Vector2::new(0.0, 1.0);
/// let r = Matrix1::new(1.0);
/// // Indefinite, but the CARE has a stabilizing solution.
/// let q = Matrix2::new(1.0, 0.0, 0.0, -0.5);
/// let opts = CareOptions::default();
/// assert!(care::solve(&a, &b, &q, &r, &opts).is_ok());
/// assert_eq!(
///     care::solve_lqr(&a, &b, &q, &r, &opts).unwrap_err(),
///     CareError::QNotPositiveSemidefinite
/// );
/// ```
pub fn solve_lqr<T, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    opts: &CareOptions<T>,
) -> Result<CareSolution<T, N, M>, CareError>
where
    T: RealField + Copy,
{
    if !(opts.symmetry_tol.is_finite() && opts.symmetry_tol >= T::zero()) {
        return Err(CareError::InvalidOption("symmetry_tol"));
    }
    check_finite(q, Operand::Q)?;
    let qs = symmetrized(q, opts.symmetry_tol, Operand::Q)?;
    let mut arr = [[T::zero(); N]; N];
    for (i, row) in arr.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = qs[(i, j)];
        }
    }
    if !dense::is_psd(&arr) {
        return Err(CareError::QNotPositiveSemidefinite);
    }
    solve(a, b, q, r, opts)
}

/// Solves `A'P + PA - P B R^-1 B' P + Q = 0` for the stabilizing `P`.
///
/// See the [module documentation](self) for the method and its sources.
/// `N` (states) must be in `1..=16` and `M` (inputs) in `1..=4`; other sizes
/// do not compile. Each block of the coupling graph must have at most
/// [`MAX_BLOCK_STATES`] states.
///
/// # Errors
///
/// [`CareError`] says which precondition fails (non-finite input, `Q` or `R`
/// asymmetric, `R` not definite, not stabilizable, a Hamiltonian
/// eigenvalue on the imaginary axis, a coupled block of more than
/// [`MAX_BLOCK_STATES`] states) or which iteration ran out of its cap.
pub fn solve<T, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    opts: &CareOptions<T>,
) -> Result<CareSolution<T, N, M>, CareError>
where
    T: RealField + Copy,
{
    const { assert!(N >= 1 && N <= MAX_STATES, "care::solve needs 1..=16 states") };
    const { assert!(M >= 1 && M <= MAX_INPUTS, "care::solve needs 1..=4 inputs") };
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if 2 * N >= isa::MIN_ORDER {
        if let Some(res) = isa::solve(a, b, q, r, opts) {
            return res;
        }
    }
    solve_body(a, b, q, r, opts)
}

/// [`solve`] itself, inlined into the vector instance where there is one
/// (`isa.rs`).
#[cfg_attr(all(feature = "std", target_arch = "x86_64"), inline(always))]
fn solve_body<T, const N: usize, const M: usize>(
    a: &SMatrix<T, N, N>,
    b: &SMatrix<T, N, M>,
    q: &SMatrix<T, N, N>,
    r: &SMatrix<T, M, M>,
    opts: &CareOptions<T>,
) -> Result<CareSolution<T, N, M>, CareError>
where
    T: RealField + Copy,
{
    for (what, v) in [
        ("sign_tol", opts.sign_tol),
        ("lyapunov_tol", opts.lyapunov_tol),
        ("residual_target", opts.residual_target),
        ("max_residual", opts.max_residual),
        ("symmetry_tol", opts.symmetry_tol),
    ] {
        if !(v.is_finite() && v >= T::zero()) {
            return Err(CareError::InvalidOption(what));
        }
    }
    check_finite(a, Operand::A)?;
    check_finite(b, Operand::B)?;
    check_finite(q, Operand::Q)?;
    check_finite(r, Operand::R)?;
    let q = symmetrized(q, opts.symmetry_tol, Operand::Q)?;
    let r = symmetrized(r, opts.symmetry_tol, Operand::R)?;
    // Homogeneity: (A, B, Q, R) / f leaves P and K = R^-1 B'P unchanged.
    let f = unit_scale(a, b, &q, &r);
    let (a, b, q, r) = (a * f, b * f, q * f, r * f);
    let (a, b) = (&a, &b);

    let part = partition::partition(a, b, &q, &r, opts.decouple);
    let mut p = SMatrix::<T, N, N>::zeros();
    let mut k = SMatrix::<T, M, N>::zeros();
    let src = Source {
        a: a.as_slice(),
        b: b.as_slice(),
        q: q.as_slice(),
        r: r.as_slice(),
        n: N,
        m: M,
    };
    let mut sink = Sink {
        p: p.as_mut_slice(),
        k: k.as_mut_slice(),
    };
    let (mut sign_iterations, mut refinement_steps) = (0, 0);
    // The whole problem's norms from the blocks', without squaring.
    let [mut res_n, mut g_n, mut p_n, mut a_n, mut q_n] = [dense::Norm::<T>::new(); 5];
    for blk in 0..part.count {
        let mut idx = Indices {
            states: [0; NMAX],
            inputs: [0; MMAX],
            m: 0,
        };
        let mut ns = 0;
        for (i, &l) in part.state[..N].iter().enumerate() {
            if usize::from(l) == blk {
                // A block beyond NMAX states is refused below.
                if let Some(slot) = idx.states.get_mut(ns) {
                    *slot = i;
                }
                ns += 1;
            }
        }
        for (i, &l) in part.input[..M].iter().enumerate() {
            if usize::from(l) == blk {
                idx.inputs[idx.m] = i;
                idx.m += 1;
            }
        }
        let stats = match ns {
            // An input that moves no state adds nothing to P or K, but its
            // weight must still be valid.
            0 => {
                let mut rb = [[T::zero(); MMAX]; MMAX];
                for (x, &i) in idx.inputs[..idx.m].iter().enumerate() {
                    for (y, &j) in idx.inputs[..idx.m].iter().enumerate() {
                        rb[x][y] = r[(i, j)];
                    }
                }
                gain::factor_r::<T, dense::Baseline>(&rb, idx.m)?;
                continue;
            }
            ns => solve_block_of(ns, &src, &idx, &mut sink, opts),
        }?;
        sign_iterations = stats.sign_iterations.max(sign_iterations);
        refinement_steps = stats.refinement_steps.max(refinement_steps);
        res_n.merge(&stats.res);
        g_n.add(stats.g);
        p_n.merge(&stats.p);
        a_n.add(stats.a);
        q_n.add(stats.q);
    }
    let residual = dense::relative_residual(&res_n, q_n.value(), a_n.value(), g_n.value(), &p_n);
    if !residual.is_finite() {
        return Err(CareError::NumericalOverflow);
    }
    Ok(CareSolution {
        p,
        k,
        sign_iterations,
        refinement_steps,
        blocks: part.count,
        residual,
    })
}
