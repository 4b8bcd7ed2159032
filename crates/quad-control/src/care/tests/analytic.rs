//! Cases with a closed form: Belkheiri's per-axis double integrators
//! (Table II) and the scalar CARE.

use super::*;

/// Belkheiri et al. (2012), Table II: per-axis double integrators.
fn double_integrator(q1: f64, q2: f64) -> CareSolution<f64, 2, 1> {
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    let q = Matrix2::new(q1, 0.0, 0.0, q2);
    let r = Matrix1::new(1.0);
    check(&a, &b, &q, &r, &CareOptions::default(), 1e-13)
}

fn assert_double_integrator_analytic(q1: f64, q2: f64, sol: &CareSolution<f64, 2, 1>) {
    let k1 = q1.sqrt();
    let k2 = (q2 + 2.0 * q1.sqrt()).sqrt();
    assert!(
        (sol.k[(0, 0)] - k1).abs() <= 1e-13 * k1,
        "k1 {}",
        sol.k[(0, 0)]
    );
    assert!(
        (sol.k[(0, 1)] - k2).abs() <= 1e-13 * k2,
        "k2 {}",
        sol.k[(0, 1)]
    );
    // P = [[k1 k2, k1], [k1, k2]] for R = 1.
    let p = Matrix2::new(k1 * k2, k1, k1, k2);
    assert!((sol.p - p).norm() <= 1e-13 * p.norm());
}

#[test]
fn belkheiri_table2_q100_gives_10_and_10_95() {
    let sol = double_integrator(100.0, 100.0);
    assert_double_integrator_analytic(100.0, 100.0, &sol);
    assert_eq!(format!("{:.2}", sol.k[(0, 0)]), "10.00");
    assert_eq!(format!("{:.2}", sol.k[(0, 1)]), "10.95");
    assert!(sol.sign_iterations <= 12);
}

#[test]
fn belkheiri_table2_q10_gives_3_16_and_4_04() {
    let sol = double_integrator(10.0, 10.0);
    assert_double_integrator_analytic(10.0, 10.0, &sol);
    assert_eq!(format!("{:.2}", sol.k[(0, 0)]), "3.16");
    assert_eq!(format!("{:.2}", sol.k[(0, 1)]), "4.04");
}

#[test]
fn double_integrator_matches_closed_form_over_a_grid() {
    for &q1 in &[1e-4, 0.5, 1.0, 37.0, 1e4] {
        for &q2 in &[0.0, 1e-3, 2.0, 1e3] {
            let sol = double_integrator(q1, q2);
            assert_double_integrator_analytic(q1, q2, &sol);
        }
    }
}

#[test]
fn scalar_care_matches_closed_form() {
    // a p + p a - p^2 b^2 / r + q = 0  =>  p = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
    for &(a, b, q, r) in &[
        (1.0_f64, 1.0_f64, 1.0_f64, 1.0_f64),
        (1.0, 1.0, 1.0, 1.0),
        (-3.0, 0.5, 2.0, 7.0),
        (2.0, 1e-3, 1e3, 1e-2),
        (0.0, 2.0, 5.0, 1.0),
        (-1.0, 1.0, 0.0, 1.0),
        (4.0, 1.0, 0.0, 1.0),
    ] {
        let p = r * (a + f64::sqrt(a * a + b * b * q / r)) / (b * b);
        let sol = check(
            &Matrix1::new(a),
            &Matrix1::new(b),
            &Matrix1::new(q),
            &Matrix1::new(r),
            &CareOptions::default(),
            1e-13,
        );
        assert!(
            (sol.p[(0, 0)] - p).abs() <= 1e-12 * p.abs().max(1e-300),
            "{} vs {p}",
            sol.p[(0, 0)]
        );
    }
}

#[test]
fn tiny_state_weight_beside_a_stable_mode_is_not_rounded_to_zero() {
    // The regression input fuzz/corpus/care/regress-care-tiny-q-beside-a:
    // a = -104.7, q = 1e-160. After the unit scaling q is 1.5e-162, whose
    // square underflows: a sum-of-squares norm of zero would send the block
    // to the Q = 0 shortcut (P = 0, a relative residual of 1 read as 0), so
    // the norms that decide are accumulated without squaring.
    let (a, b, r) = (-104.71875_f64, 1.0_f64, 9.75_f64);
    // The regression input's weight, then the same in the middle of the
    // range and at the bottom of it.
    for q in [1e-160, 1e-100, 1e-200, 1e-300] {
        let sol = solve_scalar(a, b, q, r).unwrap_or_else(|e| panic!("q = {q:e}: {e}"));
        let p = scalar_p_for_stable_a(a, b, q, r);
        assert_relative(sol.p[(0, 0)], p, 1e-14, &format!("p at q = {q:e}"));
    }
}

#[test]
fn zero_state_weight_on_a_stable_plant_gives_zero() {
    let a = Matrix2::new(-1.0, 1.0, 0.0, -2.0);
    let b = Vector2::new(0.0, 1.0);
    let sol = check(
        &a,
        &b,
        &Matrix2::zeros(),
        &Matrix1::new(1.0),
        &opts(),
        1e-13,
    );
    assert!(sol.p.norm() < 1e-14);
    assert_eq!(sol.residual, 0.0);
}

/// Four interleaved chains of four integrators (state `i` in chain
/// `i % 4`, driven by input `i % 4`): 16 states that decouple into four
/// 4-state blocks, each the problem solved alone.
#[test]
fn sixteen_states_in_four_blocks_match_the_blocks_solved_alone() {
    let mut a = SMatrix::<f64, 16, 16>::zeros();
    let mut b = SMatrix::<f64, 16, 4>::zeros();
    for chain in 0..4 {
        for link in 0..3 {
            a[(chain + 4 * link, chain + 4 * (link + 1))] = 1.0 + chain as f64;
        }
        b[(chain + 12, chain)] = 1.0;
    }
    let q = SMatrix::<f64, 16, 16>::identity();
    let r = SMatrix::<f64, 4, 4>::from_diagonal(&nalgebra::Vector4::new(1.0, 2.0, 0.5, 4.0));
    let whole = check(&a, &b, &q, &r, &CareOptions::default(), 1e-13);
    assert_eq!(whole.blocks, 4);
    for chain in 0..4 {
        let idx = [chain, chain + 4, chain + 8, chain + 12];
        let ab = SMatrix::<f64, 4, 4>::from_fn(|i, j| a[(idx[i], idx[j])]);
        let bb = SMatrix::<f64, 4, 1>::from_fn(|i, _| b[(idx[i], chain)]);
        let rb = Matrix1::new(r[(chain, chain)]);
        let alone = check(&ab, &bb, &SMatrix::identity(), &rb, &opts(), 1e-13);
        for (x, &i) in idx.iter().enumerate() {
            let want = alone.k[(0, x)];
            assert!((whole.k[(chain, i)] - want).abs() <= 1e-12 * want.abs());
        }
    }
    // Undecoupled, the same problem is one block of 16 states: refused.
    let coupled = CareOptions {
        decouple: false,
        ..CareOptions::default()
    };
    assert_eq!(
        solve(&a, &b, &q, &r, &coupled),
        Err(CareError::BlockTooLarge(16))
    );
}
