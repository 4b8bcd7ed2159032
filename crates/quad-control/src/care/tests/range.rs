//! The ends of the floating-point range: data near underflow and
//! overflow, subnormal weights, power-of-two scalings.

use super::*;

/// The regression input fuzz/corpus/care/regress-care-tiny-scale: entries of
/// 1e-87 (A, B, R) and 1e-174 (Q), so that Q is negligible beside A and G.
#[allow(clippy::type_complexity)]
fn tiny_scale_problem() -> (Matrix2<f64>, Vector2<f64>, Matrix2<f64>, Matrix1<f64>) {
    (
        Matrix2::new(
            0.0,
            -1.9882812499999997e-87,
            -1.8632812499999997e-87,
            -1.8632812499999997e-87,
        ),
        Vector2::new(-1.2265624999999998e-87, -1.8632812499999997e-87),
        Matrix2::new(
            4.702529907226561e-174,
            5.5388946533203105e-174,
            5.5388946533203105e-174,
            6.943634033203122e-174,
        ),
        Matrix1::new(1.8632812499999997e-87),
    )
}

#[test]
fn negligible_state_weight_is_solved_at_every_scale() {
    // Q is 1e-87 times A and G: P is the minimum-energy solution, of size
    // ||A|| / ||G||, far above the balanced scale sqrt(||Q|| / ||G||), and
    // the extraction under that scale alone would refuse the problem as
    // unstabilizable at some scales and overflow at others (the unscaled
    // input is solved either way; what failed on it was the fuzz harness's
    // eigenvalue check, see its `spectral_abscissa`). By homogeneity,
    // (c A, c B, c Q, c R) has the same P. Expected P from
    // scipy.linalg.solve_continuous_are on the unscaled data (its answers at
    // scales 1, 1e87 and 1e174 agree to 1e-12 relative).
    let (a, b, q, r) = tiny_scale_problem();
    let scipy = Matrix2::new(
        11447.371470319373,
        -7413.817474326703,
        -7413.817474326703,
        4801.5118304795005,
    );
    for c in [1.0, 1e87, 1e174, 1e-100] {
        let sol = solve(&(a * c), &(b * c), &(q * c), &(r * c), &opts())
            .unwrap_or_else(|e| panic!("scale {c:e}: {e}"));
        assert!(
            (sol.p - scipy).norm() <= 1e-9 * scipy.norm(),
            "scale {c:e}: P = {}",
            sol.p
        );
        assert!(sol.residual <= 1e-15, "scale {c:e}: {:e}", sol.residual);
        // Eigenvalues of the closed loop, judged at unit scale (an
        // eigenvalue routine deflates against an absolute eps).
        let f = (a - b * sol.k) * c;
        let unit = f / f.amax();
        assert!(spectral_abscissa(&unit) < -1e-3, "scale {c:e}: F = {f:e}");
    }
}

#[test]
fn power_of_two_scalings_of_the_data_give_the_identical_solution() {
    // The solver brings the data to unit size by a power of two first, so a
    // copy scaled by another power of two (within the normal range) is the
    // same problem bit for bit: before that, the data of 1e-87 took 19 sign
    // steps (the determinant of Byers' scale underflowed) and data of
    // 1e-187 overflowed (squared norms of zero).
    let (a, b, q, r) = tiny_scale_problem();
    let base = solve(&a, &b, &q, &r, &opts()).unwrap();
    for e in [-400, -100, -1, 1, 100, 289, 578, 600] {
        let c = 2f64.powi(e);
        let sol = solve(&(a * c), &(b * c), &(q * c), &(r * c), &opts())
            .unwrap_or_else(|err| panic!("2^{e}: {err}"));
        assert_eq!(sol, base, "2^{e}");
    }
    assert!(base.sign_iterations <= 4, "{}", base.sign_iterations);
}

#[test]
fn norms_neither_underflow_nor_overflow() {
    use super::dense::Norm;
    for s in [1e-300_f64, 1e-160, 1.0, 1e160, 1e300] {
        let n = Norm::of(&[[3.0 * s, 0.0], [0.0, 4.0 * s]]);
        assert!(
            (n - 5.0 * s).abs() <= 4.0 * f64::EPSILON * 5.0 * s,
            "{s:e}: {n:e}"
        );
    }
    assert_eq!(Norm::<f64>::of(&[[0.0; 3]; 2]), 0.0);
    assert!(Norm::of(&[[1.0, f64::NAN]]).is_nan());
    assert!(Norm::of(&[[f64::NAN, 1.0]]).is_nan());
    // A norm beyond f64::MAX of finite entries: its value overflows, its
    // quotients do not (regress-care-norm-of-p-overflows).
    let big = Norm::sum_of(&[[1.5e308, 1.5e308], [1.5e308, 0.0]]);
    assert_eq!(big.value(), f64::INFINITY);
    let root3 = 3f64.sqrt();
    assert!((big.over(1.5e308) - root3).abs() <= 4.0 * f64::EPSILON);
    let mut both = Norm::sum_of(&[[1.5e308]]);
    both.merge(&Norm::sum_of(&[[1.5e308, 1.5e308]]));
    assert!((big.ratio(&both) - 1.0).abs() <= 4.0 * f64::EPSILON);
    let small = Norm::sum_of(&[[1.5e300]]).ratio(&big);
    assert!((small * 1e8 * root3 - 1.0).abs() <= 1e-15, "{small:e}");
    // A NaN poisons the largest magnitude too, on either side of the
    // largest entry.
    assert!(Norm::sum_of(&[[1.0, f64::NAN, 3.0]]).largest().is_nan());
}

/// `Norm::sum_of`'s quotients by the largest entry (data within `2^+-60`)
/// agree with the entry-by-entry scaled sum (`Norm::add`, LAPACK's
/// `dlassq`) to rounding level, at unit size and at both ends of that
/// range. Observed: 4.8e-16 relative at most (2.2 eps); the bound is 4
/// eps.
#[test]
fn norms_of_unit_size_data_match_the_scaled_sum() {
    use super::dense::Norm;
    let mut rng = quad_testkit::rng::Rng::new(0x4e0f_0000_0001);
    for s in [2f64.powi(-60), 1e-3, 1.0, 7.0, 2f64.powi(60)] {
        for _ in 0..20 {
            let a: [[f64; 12]; 12] =
                core::array::from_fn(|_| core::array::from_fn(|_| s * rng.signed()));
            let fast = Norm::sum_of(&a);
            let mut slow = Norm::new();
            let mut largest = 0.0_f64;
            for &v in a.iter().flatten() {
                slow.add(v);
                largest = largest.max(v.abs());
            }
            assert_eq!(fast.largest(), largest, "{s:e}");
            let rel = (fast.value() - slow.value()).abs() / slow.value();
            assert!(rel <= 4.0 * f64::EPSILON, "{s:e}: {rel:e}");
        }
    }
}

#[test]
fn solution_near_the_top_of_the_range_reports_its_true_residual() {
    // The regression input fuzz/corpus/care/regress-care-huge-closed-loop:
    // A of 1.5e307 gives P of 6e307, and ||G|| ||P||^2 overflows, so an
    // undivided residual denominator would be infinite and the residual
    // would read exactly 0. Evaluated in 50-digit arithmetic (mpmath) the
    // returned P has relative residual 1.1463e-17, closed-loop eigenvalues
    // -1.4883e307 +- 4.1e302 i and -1.4882e307, and R K = B'P to 5.8e-17.
    let h = -1.4882812500000007e307;
    let a = Matrix3::new(1.0, h, h, 1.0, h, 1.0, h, h, 1.05960693359375);
    let b = SMatrix::<f64, 3, 2>::new(0.0, 1.220703125e-4, 63.75, 1.0, 1.0, 1.0);
    let q = Matrix3::new(
        3.0,
        1.0,
        3.7578125,
        1.0,
        3.0,
        1.7578125,
        3.7578125,
        1.7578125,
        5.08990478515625,
    );
    let r = Matrix2::new(2.01, 2.0, 2.0, 2.01);
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    assert!(
        sol.residual > 1e-18 && sol.residual <= 1e-15,
        "{:e}",
        sol.residual
    );
    // The closed loop and the gain equation at unit scale: F / 2^1020.
    let s = 2f64.powi(-1020);
    let f = a * s - (b * s) * sol.k;
    // F itself has entries near 1e309, beyond f64: its eigenvalues are
    // -0.0151 times its largest entry.
    assert!(spectral_abscissa(&(f / f.amax())) < -0.01);
    let gain = r * (sol.k * s) - b.transpose() * (sol.p * s);
    assert!(gain.norm() <= 1e-12 * (b.transpose() * (sol.p * s)).norm());
}

#[test]
fn gain_is_accurate_when_its_intermediate_products_underflow() {
    // a = -115.45, b = q = r = 1.5e-290 (an input of the `care` fuzz
    // target). P = 6.7e-293 and K = R^-1 B'P = P, but W'P
    // (W = B / sqrt(R) = 1.2e-145) is 8e-438, which flushes to zero; K is
    // formed from P / 2^k so that it does not.
    let (a, b, q, r) = (-115.453125_f64, 1.546875e-290, 1.546875e-290, 1.546875e-290);
    let p = scalar_p_for_stable_a(a, b, q, r);
    let sol = solve_scalar(a, b, q, r).unwrap();
    assert_relative(sol.p[(0, 0)], p, 1e-14, "p");
    assert_relative(sol.k[(0, 0)], (b / r) * p, 1e-14, "k");
}

#[test]
fn subnormal_weight_keeps_its_bits() {
    // r = 2.2e-319 (subnormal, 15 significant bits; an input of the `care`
    // fuzz target) and b = 1.5e-154 make g = b^2 / r = 1e11. Scaling the
    // data to unit size would move r further down the subnormals, where it
    // loses bits and K (which goes with 1 / r) is off by 1e-5; the unit
    // scaling never moves an entry into the subnormal range. Closed form of
    // the scalar CARE with g formed as (b / r) b, which neither underflows
    // nor overflows.
    let (a, b, q, r) = (
        0.15625_f64,
        1.4916707255338933e-154,
        28.85546875,
        2.1673e-319,
    );
    let g = (b / r) * b;
    let p = (a + f64::sqrt(a * a + g * q)) / g;
    let sol = solve_scalar(a, b, q, r).unwrap();
    assert_relative(sol.p[(0, 0)], p, 1e-13, "p");
    assert_relative(sol.k[(0, 0)], (b / r) * p, 1e-13, "k");
}

/// The regression input fuzz/corpus/care/regress-care-norm-of-p-overflows
/// (3 states, 2 inputs): `A` with entries of 1.5e307 beside 1 and 5e4
/// (`cond(A)` = 2e5), `B` all ones, `Q = 3 * ones` (rank 1),
/// `R = [2.01, 2; 2, 2.01]` (`cond(R)` = 401). The stabilizing `P` has
/// entries up to 6.96e307 (scipy's `solve_continuous_are`, at the scale
/// `2^-1021`), so `||P||_F` = 1.99e308 overflows although every entry is
/// finite.
fn norm_of_p_overflows_problem() -> (Matrix3<f64>, SMatrix<f64, 3, 2>, Matrix3<f64>, Matrix2<f64>) {
    let h = 1.4882812500000007e307;
    let a = Matrix3::new(
        1.0,
        h,
        -h,
        1.0,
        -1.4882812500000006e302,
        -1.1757812499999993e-300,
        -1.0937500000000005e307,
        50535.1643269674,
        1.0,
    );
    let b = SMatrix::<f64, 3, 2>::from_element(1.0);
    let q = Matrix3::from_element(3.0);
    let r = Matrix2::new(2.01, 2.0, 2.0, 2.01);
    (a, b, q, r)
}

#[test]
fn residual_is_not_lost_when_the_norm_of_p_overflows() {
    // Dividing the residual by the infinite ||P||_F reported 0: the
    // sign-function P, whose relative residual is 2.098e-6 in 60-digit
    // arithmetic (mpmath) and which differs from scipy's by 2.5e-5, was
    // returned unrefined as exact. Reported truly, it is refined, and the
    // correction equation then needs its right-hand side scaled: unscaled,
    // its sign iteration overflowed (NumericalOverflow). The refined P (two
    // steps) has relative residual 1.82e-17 in 60-digit arithmetic (3.2e-17
    // reported) and agrees with scipy's to 5.3e-11 relative (scipy's own
    // residual is 1.2e-16; the slowest closed-loop mode, -6.6e-6 against
    // ||A - BK|| of 0.66 at this scale, costs digits in both).
    let (a, b, q, r) = norm_of_p_overflows_problem();
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    assert!(
        sol.residual > 1e-18 && sol.residual <= 1e-15,
        "{:e}",
        sol.residual
    );
    // At the scale 2^-1021 (time and P scaled by f, the equation by f^2;
    // f^2 Q underflows to 0, negligible beside terms of 1e615 f^2), where
    // nalgebra's products do not overflow.
    let f = 2f64.powi(-1021);
    let pf = sol.p * f;
    let indep = residual_f64(&(a * f), &b, &(q * (f * f)), &r, &pf);
    assert!(indep <= 1e-15, "independent residual {indep:e}");
    let scipy = Matrix3::new(
        5.116320355652813e307,
        5.968100611299945e307,
        -5.968170228989561e307,
        5.968100611299945e307,
        6.961687781580165e307,
        -6.961768989430295e307,
        -5.968170228989561e307,
        -6.961768989430295e307,
        6.961850198227573e307,
    ) * f;
    let diff = (pf - scipy).norm() / scipy.norm();
    assert!(diff <= 1e-9, "P differs from scipy's by {diff:e}");
    assert!(spectral_abscissa(&(a * f - b * (sol.k * f))) < 0.0);
}
