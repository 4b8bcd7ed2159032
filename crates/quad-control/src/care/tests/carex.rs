//! Problems of the CAREX collection (J. Abels and P. Benner, "CAREX - A
//! Collection of Benchmark Examples for Continuous-Time Algebraic Riccati
//! Equations (Version 2.0)", SLICOT Working Note 1999-14; an extension of
//! P. Benner, A. J. Laub and V. Mehrmann, "A Collection of Benchmark
//! Examples for the Numerical Solution of Algebraic Riccati Equations I:
//! Continuous-Time Case", TU Chemnitz-Zwickau SPC 95_22, 1995), transcribed
//! from the generator BB01AD and its data files BB01103.dat, BB01104.dat of
//! the SLICOT library. The CARE there is `0 = Q + A'X + XA - XGX`,
//! `G = B R^-1 B'`, the same as [`solve`]'s.

use super::*;
use nalgebra::{Matrix4, Vector3};

/// Example 1.3 (Beale & Shafai 1989, L-1011 aircraft): `n = 4`, `m = 2`,
/// `R = I`. Its `Q` is indefinite.
pub(super) fn carex_1_3() -> (Matrix4<f64>, SMatrix<f64, 4, 2>, Matrix4<f64>, Matrix2<f64>) {
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0, //
        0.0, -1.89, 0.39, -5.53, //
        0.0, -0.034, -2.98, 2.43, //
        0.034, -0.0011, -0.99, -0.21,
    );
    let b = SMatrix::<f64, 4, 2>::new(0.0, 0.0, 0.36, -1.6, -0.95, -0.032, 0.03, 0.0);
    let q = Matrix4::new(
        2.313, 2.727, 0.688, 0.023, //
        2.727, 4.271, 1.148, 0.323, //
        0.688, 1.148, 0.313, 0.102, //
        0.023, 0.323, 0.102, 0.083,
    );
    (a, b, q, Matrix2::identity())
}

/// Example 1.4 (Bhattacharyya et al. 1983, binary distillation column):
/// `n = 8`, `m = 2`, `R = I`. Its `Q` is indefinite.
pub(super) fn carex_1_4() -> (
    SMatrix<f64, 8, 8>,
    SMatrix<f64, 8, 2>,
    SMatrix<f64, 8, 8>,
    Matrix2<f64>,
) {
    #[rustfmt::skip]
    let a = SMatrix::<f64, 8, 8>::from_row_slice(&[
        -0.991, 0.529, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.522, -1.051, 0.596, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.522, -1.118, 0.596, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.522, -1.548, 0.718, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.922, -1.64, 0.799, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.922, -1.721, 0.901, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.922, -1.823, 1.021,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.922, -1.943,
    ]);
    #[rustfmt::skip]
    let b = SMatrix::<f64, 8, 2>::from_row_slice(&[
        3.84e-3, -2.88e-3,
        4.0e-3, -3.04e-3,
        3.76e-2, -2.8e-3,
        3.08e-3, -2.32e-3,
        2.36e-3, -3.32e-3,
        2.88e-3, -3.82e-3,
        3.08e-3, -4.12e-3,
        3.0e-3, -3.96e-3,
    ]);
    #[rustfmt::skip]
    let q = SMatrix::<f64, 8, 8>::from_row_slice(&[
        1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1,
        0.0, 1.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0,
        0.0, 0.0, 1.0, 0.0, 0.0, 0.5, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        0.5, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.5, 0.0, 0.0, 0.1, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0,
        0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1,
    ]);
    (a, b, q, Matrix2::identity())
}

/// Example 2.2 (Arnold & Laub 1984, Ex. 3): `R = [1 + eps, 1; 1, 1]`
/// becomes singular as `eps -> 0` (condition number about `4 / eps`).
pub(super) fn carex_2_2(eps: f64) -> (Matrix2<f64>, Matrix2<f64>, Matrix2<f64>, Matrix2<f64>) {
    let a = Matrix2::new(-0.1, 0.0, 0.0, -0.02);
    let b = Matrix2::new(0.1, 0.0, 0.001, 0.01);
    let c = nalgebra::RowVector2::new(10.0, 100.0);
    let r = Matrix2::new(1.0 + eps, 1.0, 1.0, 1.0);
    (a, b, c.transpose() * c, r)
}

/// Example 2.5 (Laub 1992, an H-infinity problem): Hamiltonian eigenvalues
/// `+-eps +- i`, `Q` indefinite, exact `X = [2, 1; 1, 1]` for every `eps`.
/// `(A, B, Q, R, X)` of CAREX 2.5.
type Carex25 = (
    Matrix2<f64>,
    Vector2<f64>,
    Matrix2<f64>,
    Matrix1<f64>,
    Matrix2<f64>,
);

pub(super) fn carex_2_5(eps: f64) -> Carex25 {
    let a = Matrix2::new(3.0 - eps, 1.0, 4.0, 2.0 - eps);
    let b = Vector2::new(1.0, 1.0);
    let q = Matrix2::new(
        4.0 * eps - 11.0,
        2.0 * eps - 5.0,
        2.0 * eps - 5.0,
        2.0 * eps - 2.0,
    );
    (a, b, q, Matrix1::new(1.0), Matrix2::new(2.0, 1.0, 1.0, 1.0))
}

/// Example 2.6 (Petkov, Christov & Konstantinov 1987): a Hamiltonian
/// increasingly badly scaled as `eps -> oo`; `A = V diag(1, 2, 3) eps V`,
/// `B = I`, `R = eps I`, `Q = V diag(1 / eps, 1, eps) V` with the
/// Householder `V = I - (2/3) 1 1'`, and the exact solution `V diag(x) V`.
pub(super) fn carex_2_6(eps: f64) -> [Matrix3<f64>; 5] {
    let v = Matrix3::identity() - Matrix3::repeat(2.0 / 3.0);
    let a = v * Matrix3::from_diagonal(&Vector3::new(eps, 2.0 * eps, 3.0 * eps)) * v;
    let q = v * Matrix3::from_diagonal(&Vector3::new(1.0 / eps, 1.0, eps)) * v;
    let t = eps * eps;
    let x = Vector3::new(
        t + (t * t + 1.0).sqrt(),
        2.0 * t + (4.0 * t * t + eps).sqrt(),
        3.0 * t + eps * (9.0 * t + 1.0).sqrt(),
    );
    let x = v * Matrix3::from_diagonal(&x) * v;
    [a, Matrix3::identity(), q, Matrix3::identity() * eps, x]
}

/// Example 2.7 (Chow & Kokotovic 1976, magnetic tape control): a singularly
/// perturbed system with time scales `eps` apart, factors `1 / eps` in `A`
/// and `B`; `Q = C'C`, `C = [e1'; e3']`, `R = 1`.
pub(super) fn carex_2_7(
    eps: f64,
) -> (Matrix4<f64>, SMatrix<f64, 4, 1>, Matrix4<f64>, Matrix1<f64>) {
    let mut a = Matrix4::zeros();
    a[(0, 1)] = 0.4;
    a[(1, 2)] = 0.345;
    a[(2, 1)] = -0.524 / eps;
    a[(2, 2)] = -0.465 / eps;
    a[(2, 3)] = 0.262 / eps;
    a[(3, 3)] = -1.0 / eps;
    let mut b = SMatrix::<f64, 4, 1>::zeros();
    b[3] = 1.0 / eps;
    let q = Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, 0.0, 1.0, 0.0));
    (a, b, q, Matrix1::new(1.0))
}

/// Relative residual with `G = B adj(R) B' / det(R)` for a 2 x 2 `R`, the
/// determinant by Kahan's fused-multiply-add algorithm: accurate to a few
/// ulps whatever the condition number of `R`, unlike `B R^-1 B'` formed
/// through a working-precision inverse (relative error `cond(R) eps`).
pub(super) fn residual_exact_r2<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, 2>,
    q: &SMatrix<f64, N, N>,
    r: &Matrix2<f64>,
    p: &SMatrix<f64, N, N>,
) -> f64 {
    let w = r[(0, 1)] * r[(1, 0)];
    let e = r[(0, 1)].mul_add(r[(1, 0)], -w);
    let det = r[(0, 0)].mul_add(r[(1, 1)], -w) - e;
    let adj = Matrix2::new(r[(1, 1)], -r[(0, 1)], -r[(1, 0)], r[(0, 0)]);
    let g = b * adj * b.transpose() / det;
    let res = a.transpose() * p + p * a - p * g * p + q;
    res.norm() / (q.norm() + 2.0 * a.norm() * p.norm() + g.norm() * p.norm() * p.norm())
}

/// Issue 21: an indefinite `Q` (CAREX 1.3 and 1.4, whose `Q` have a
/// negative eigenvalue) is no obstacle for the equation; the LQR design
/// still refuses it.
#[test]
fn carex_indefinite_q_aircraft_and_distillation_column() {
    let (a, b, q, r) = carex_1_3();
    assert!(q.min_sym_eig() < -1e-4, "{}", q.min_sym_eig());
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    assert!(sol.residual <= 1e-15, "{:e}", sol.residual);
    assert!(residual_f64(&a, &b, &q, &r, &sol.p) <= 1e-15);
    assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
    assert_eq!(
        solve_lqr(&a, &b, &q, &r, &opts()).unwrap_err(),
        CareError::QNotPositiveSemidefinite
    );
    let (a, b, q, r) = carex_1_4();
    assert!(q.min_sym_eig() < -1e-2, "{}", q.min_sym_eig());
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    assert!(sol.residual <= 1e-15, "{:e}", sol.residual);
    assert!(residual_f64(&a, &b, &q, &r, &sol.p) <= 1e-15);
    assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
}

/// CAREX 2.5: indefinite `Q`, exact `X = [2, 1; 1, 1]`, Hamiltonian
/// eigenvalues `+-eps +- i` (Abels & Benner, "CAREX - A collection of
/// benchmark examples for continuous-time algebraic Riccati equations
/// (Version 2.0)", SLICOT Working Note 1999-14, Example 2.5, after Laub
/// 1992; SLICOT's generator `BB01AD` gives it the default `eps = 0`).
///
/// At `eps = 0` the one answer is [`CareError::ImaginaryAxisEigenvalue`],
/// derived from the problem, not from the solver: the collection's `X`
/// still satisfies the equation, but its closed loop
/// `A - B B' X = [-eps, -1; 1, -eps]` has the eigenvalues `-eps +- i`,
/// `+-i` at `eps = 0`, so no stabilizing solution exists, and what fails
/// is the Hamiltonian's spectrum (on the axis), not stabilizability. The
/// sign iteration cannot run out of steps there instead: `|det H| = 1`
/// (eigenvalues `+-i`, each twice, for every unit scaling `f H` the
/// determinantal scale is `c_0 = f`), and the first Newton iterate is
/// `(H + H^-1) / 2`, whose eigenvalues `(l + 1/l) / 2` are all zero for
/// `l = +-i`: it is singular up to rounding, which the pivot tolerance of
/// the first sweep reports.
#[test]
fn carex_indefinite_q_h_infinity_exact_solution() {
    for (eps, tol) in [(1.0, 1e-14), (0.1, 1e-13), (1e-3, 1e-12)] {
        let (a, b, q, r, x) = carex_2_5(eps);
        let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
        assert!(sol.residual <= 1e-15, "eps {eps}: {:e}", sol.residual);
        let err = (sol.p - x).norm() / x.norm();
        assert!(err <= tol, "eps {eps}: X off by {err:e}");
        assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
    }
    let (a, b, q, r, _) = carex_2_5(0.0);
    // The collection's X solves the equation with a closed loop on the axis.
    let x = Matrix2::new(2.0, 1.0, 1.0, 1.0);
    assert!(residual_f64(&a, &b, &q, &r, &x) == 0.0);
    let f = a - b * b.transpose() * x;
    assert_eq!(f, Matrix2::new(0.0, -1.0, 1.0, 0.0));
    assert_eq!(
        solve(&a, &b, &q, &r, &opts()).unwrap_err(),
        CareError::ImaginaryAxisEigenvalue
    );
    assert_eq!(
        solve_lqr(&a, &b, &q, &r, &opts()).unwrap_err(),
        CareError::QNotPositiveSemidefinite
    );
}

/// CAREX 2.2 (Abels & Benner, CAREX, SLICOT Working Note 1999-14,
/// Example 2.2; Arnold & Laub 1984, Ex. 3): `R = [1 + e, 1; 1, 1]` of
/// condition number about `4 / e`, two inputs acting almost alike. The
/// collection gives no closed-form `X`; the residual is measured with an
/// accurately formed `G` (`residual_exact_r2`), where a working-precision
/// `R^-1` would be off by `cond(R) eps`. Issue 21 asks for condition
/// numbers of `1e10` at a residual of `1e-12`: met up to `e = 5e-14`
/// (condition number `8e13`), with residuals of at most `2.2e-18`
/// measured with the exact `G` (`1.5e-18` at `e = 5e-14`); from
/// `e = 1e-10` on one or two refinement steps are taken (the residual
/// against the terms summed is above `sqrt(eps)` before them). The bound
/// on the condition number of `R` in `f64` is `1 / (16 m eps) = 1.4e14`
/// (`dw::max_r_condition`; its estimate is `(2 + e)^2 / e` here), so
/// `e = 1e-14` (`4e14`) and `1e-15` are
/// refused as singular to working precision.
#[test]
fn carex_nearly_singular_r() {
    for e in [1e-6, 1e-8, 4e-9, 1e-10, 2.5e-11, 1e-12, 1e-13, 5e-14] {
        let (a, b, q, r) = carex_2_2(e);
        let sol = solve(&a, &b, &q, &r, &opts()).unwrap_or_else(|err| panic!("e {e}: {err}"));
        let exact = residual_exact_r2(&a, &b, &q, &r, &sol.p);
        std::println!(
            "e {e:e}: reported {:e}, with exact G {exact:e}, refinement steps {}",
            sol.residual,
            sol.refinement_steps
        );
        assert!(sol.residual <= 1e-15, "e {e}: {:e}", sol.residual);
        assert!(exact <= 1e-12, "e {e}: residual with exact G {exact:e}");
        assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
    }
    for e in [1e-14, 1e-15] {
        let (a, b, q, r) = carex_2_2(e);
        assert_eq!(
            solve(&a, &b, &q, &r, &opts()).unwrap_err(),
            CareError::RNotPositiveDefinite,
            "e {e}"
        );
    }
}

/// CAREX 2.2 in `f32` (review of issue 21): the bound on the condition
/// number of `R` is precision-scaled, `1 / (16 m eps) = 2.6e5` for two
/// inputs in `f32` (`dw::max_r_condition`), so that the `G` the solver
/// certifies its residual for is the caller's `B R^-1 B'` to working
/// precision. `e = 2^-13` (condition number `3.3e4`) is solved, and the
/// residual reported is that of the caller's equation: recomputed in
/// `f64` with an exact `G` for the `f32` data it was given, it is at
/// most the reported one plus the rounding of `P` to `f32`. `e = 2^-20`
/// (`4.2e6`) and `2^-23` (`3.4e7`; both exact in `f32`) are refused in
/// `f32` and solved in `f64`, where the bound is `1.4e14`. Measured at
/// `e = 2^-13`: residual `7.0e-10` reported and `7.0e-10` recomputed; `P`
/// and `K` differ from the `f64` solution of the same data by `4.5e-4`
/// and `1.6e-3` relative (the sensitivity of this CARE, not the solver's
/// bookkeeping: the residual is at rounding level).
#[test]
fn carex_nearly_singular_r_f32() {
    let to32 = |m: &Matrix2<f64>| m.map(|v| v as f32);
    let to64 = |m: &Matrix2<f32>| m.map(f64::from);
    let eps32 = f64::from(f32::EPSILON);
    let e = 2f64.powi(-13);
    let (a, b, q, r) = carex_2_2(e);
    let (a32, b32, q32, r32) = (to32(&a), to32(&b), to32(&q), to32(&r));
    let sol = solve(&a32, &b32, &q32, &r32, &CareOptions::<f32>::default())
        .unwrap_or_else(|err| panic!("f32, e {e}: {err}"));
    let (a1, b1, q1, r1) = (to64(&a32), to64(&b32), to64(&q32), to64(&r32));
    let p = to64(&sol.p);
    let exact = residual_exact_r2(&a1, &b1, &q1, &r1, &p);
    let reference = solve(&a1, &b1, &q1, &r1, &opts()).unwrap();
    let p_err = (p - reference.p).norm() / reference.p.norm();
    let k_err = (sol.k.map(f64::from) - reference.k).norm() / reference.k.norm();
    std::println!(
        "f32 e {e:e}: reported {:e}, with exact G {exact:e}, P off by {p_err:e}, K off by {k_err:e}",
        sol.residual
    );
    assert!(
        exact <= f64::from(sol.residual) + 4.0 * eps32,
        "f32: residual with exact G {exact:e}, reported {:e}",
        sol.residual
    );
    assert!(spectral_abscissa(&(a1 - b1 * sol.k.map(f64::from))) < 0.0);
    for e in [2f64.powi(-20), 2f64.powi(-23)] {
        let (a, b, q, r) = carex_2_2(e);
        assert_eq!(
            solve(
                &to32(&a),
                &to32(&b),
                &to32(&q),
                &to32(&r),
                &CareOptions::<f32>::default()
            )
            .unwrap_err(),
            CareError::RNotPositiveDefinite,
            "f32, e {e}"
        );
        let sol = solve(&a, &b, &q, &r, &opts()).unwrap_or_else(|err| panic!("e {e}: {err}"));
        assert!(residual_exact_r2(&a, &b, &q, &r, &sol.p) <= 1e-12, "e {e}");
    }
}

/// CAREX 2.6: a Hamiltonian increasingly badly scaled as `eps` grows
/// (`Q` from `1 / eps` to `eps`, `P` of `eps^2`), against the exact `X`.
#[test]
fn carex_badly_scaled_hamiltonian_exact_solution() {
    for eps in [1.0, 1e2, 1e4, 1e6] {
        let [a, b, q, r, x] = carex_2_6(eps);
        let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
        assert!(sol.residual <= 1e-15, "eps {eps}: {:e}", sol.residual);
        let err = (sol.p - x).norm() / x.norm();
        assert!(err <= 1e-14, "eps {eps}: X off by {err:e}");
    }
}

/// CAREX 2.7: singularly perturbed, time scales `1 / eps` apart.
#[test]
fn carex_stiff_magnetic_tape() {
    for eps in [1e-2, 1e-4] {
        let (a, b, q, r) = carex_2_7(eps);
        let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
        assert!(sol.residual <= 1e-12, "eps {eps}: {:e}", sol.residual);
        assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
    }
}

/// CAREX 2.7 at its default `eps = 1e-6` (Abels & Benner, CAREX, SLICOT
/// Working Note 1999-14, Example 2.7; issue 21's stiff class). The
/// collection gives no closed-form solution; the reference `P` is
/// scipy 1.17.1's `solve_continuous_are` refined by three Newton steps
/// with the residual in `x87` extended precision (the two differ by
/// `2.1e-11` relative; scipy's own residual against the terms summed is
/// `1.7e-11`). The sign-function `P` has a norm-product residual of
/// `1.2e-17` but is off by `1e-3` (`||G|| ||P||^2` is `1e12` times the
/// terms actually summed), which the refinement now sees through the
/// residual against the terms: two Newton-Kleinman steps give a residual
/// of `1.6e-27` and `P` within `1e-13` of the reference (measured
/// `4.2e-14`).
#[test]
fn carex_stiff_magnetic_tape_default_eps() {
    #[rustfmt::skip]
    let reference = Matrix4::new(
        7.384024666562047, 5.904762055279349, 3.993082344195148e-6, 1e-6,
        5.904762055279349, 7.151606301271756, 3.799698859041791e-6, 8.612347182665607e-7,
        3.993082344195148e-6, 3.799698859041791e-6, 1.0402935802354252e-6, 1.8035961902063097e-7,
        1e-6, 8.612347182665607e-7, 1.8035961902063097e-7, 4.6187574179129045e-8,
    );
    assert_stiff_tape_solution(1e-6, &reference);
}

/// CAREX 2.7 at `eps = 1e-8` (time scales `1e8` apart; Abels & Benner,
/// SLICOT Working Note 1999-14, Example 2.7). Without a state scaling the
/// very first sweep, of `Z_0 = J H` itself, found a pivot below its
/// tolerance (`J H` of condition number `1e17` after unit scaling and
/// balancing) and the solver answered `ImaginaryAxisEigenvalue`; the
/// symplectic state scaling by powers of two (`graph::state_scaling`,
/// `d = (1/2, 1/2, 2^13, 2^14)` there) brings it to `2e9`. The collection
/// gives no closed-form solution: the reference `P` is scipy 1.17.1's
/// `solve_continuous_are` (off by `5.3e-9` relative) refined by five
/// Newton steps with the residual in exact rational arithmetic (the last
/// correction `6e-51` relative), rounded to `f64`. Measured: 4 sign
/// steps, no refinement, residual `1.5e-33`, `P` within `1e-16` of the
/// reference.
#[test]
fn carex_stiff_magnetic_tape_1e_8() {
    #[rustfmt::skip]
    let reference = Matrix4::new(
        7.3840231195112915, 5.904759465895453, 3.9930817530458407e-8, 1e-8,
        5.904759465895453, 7.151603325037988, 3.799697390373717e-8, 8.612344092084964e-9,
        3.9930817530458407e-8, 3.799697390373717e-8, 1.0402910291743687e-8, 1.8035900056761555e-9,
        1e-8, 8.612344092084964e-9, 1.8035900056761555e-9, 4.618741929801017e-10,
    );
    assert_stiff_tape_solution(1e-8, &reference);
}

/// CAREX 2.7 at `eps` solved to a relative residual of `1e-12` with a
/// Hurwitz closed loop, and `P` within `1e-13` of `reference` as a whole
/// and `1e-10` entry by entry, so that the small entries of the fast
/// states count.
fn assert_stiff_tape_solution(eps: f64, reference: &Matrix4<f64>) {
    let (a, b, q, r) = carex_2_7(eps);
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    assert!(sol.residual <= 1e-12, "{:e}", sol.residual);
    let err = (sol.p - reference).norm() / reference.norm();
    assert!(err <= 1e-13, "P off by {err:e}");
    for (got, want) in sol.p.iter().zip(reference.iter()) {
        assert_relative(*got, *want, 1e-10, "P entry");
    }
    assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
}
