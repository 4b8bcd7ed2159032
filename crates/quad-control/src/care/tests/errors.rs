//! Every error, named by the operand or option at fault, and inputs that
//! must give an error or a finite answer, never a panic.

use super::*;

#[test]
fn error_r_not_symmetric_positive_definite() {
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = SMatrix::<f64, 2, 2>::identity();
    let q = Matrix2::identity();
    for r in [
        Matrix2::new(1.0, 2.0, 2.0, 1.0),
        Matrix2::new(1.0, 0.0, 0.0, 0.0),
        Matrix2::new(-1.0, 0.0, 0.0, -1.0),
        Matrix2::new(1.0, 1.0, 1.0, 1.0),
    ] {
        let e = solve(&a, &b, &q, &r, &opts()).unwrap_err();
        assert_eq!(e, CareError::RNotPositiveDefinite);
        assert!(e
            .to_string()
            .contains("R is not symmetric positive definite"));
    }
    let r = Matrix2::new(1.0, 0.5, 0.0, 1.0);
    let e = solve(&a, &b, &q, &r, &opts()).unwrap_err();
    assert_eq!(e, CareError::NotSymmetric(Operand::R));
    assert_eq!(e.to_string(), "weight matrix R is not symmetric");
}

/// An indefinite `Q` is refused by the LQR design and taken by the
/// equation solver, whose answer follows from the mathematics of the
/// double integrator `A = [0, 1; 0, 0]`, `B = e2`, `R = 1`.
///
/// Its Hamiltonian's eigenvalues solve `1 + G(-s)' Q G(s) = 0` with
/// `G(s) = (sI - A)^-1 B = (1/s^2, 1/s)`: `s^4 - q22 s^2 + q11 = 0`
/// (`q12` drops out), so `det H = q11`. The CARE's entries
/// `p12^2 = q11`, `p11 = p12 p22 - q12`, `p22^2 = q22 + 2 p12` and the
/// closed loop `s^2 + p22 s + p12` give the stabilizing solution
/// `p12 = sqrt(q11)`, `p22 = sqrt(q22 + 2 sqrt(q11))` whenever `q11 > 0`
/// and `q22 + 2 sqrt(q11) > 0`; otherwise an eigenvalue is on the axis.
///
/// - `Q = [1, 2; 2, 1]` (eigenvalues 3 and -1): `P = [sqrt(3) - 2, 1; 1,
///   sqrt(3)]`, `K = (1, sqrt(3))`, Hamiltonian eigenvalues
///   `+-e^(+-i pi/6)`, none near the axis.
/// - `Q = [0, 1; 1, 0]`: `det H = q11 = 0`, and `J H` has two equal rows:
///   the first iterate is exactly singular.
/// - `Q = diag(-1, 0)`: eigenvalues `+-1` and `+-i`; `H` is a signed
///   permutation, `|det H| = 1`, so Byers' scale is exactly 1 and the
///   first Newton step maps `+-i` to `(i + 1/i) / 2 = 0` exactly: the next
///   iterate is singular.
///
/// `Q = diag(-1e-6, 1)` (eigenvalues `+-1e-3 i` on the axis) is refused
/// by the LQR design only: the scaled Newton map keeps its eigenvalues on
/// the axis without sending them to zero, so whether an iterate turns
/// singular or the cap is reached depends on rounding; no expectation is
/// pinned for it.
#[test]
fn error_q_not_symmetric_positive_semidefinite() {
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    let r = Matrix1::new(1.0);
    for q in [
        Matrix2::new(1.0, 2.0, 2.0, 1.0),
        Matrix2::new(0.0, 1.0, 1.0, 0.0),
        Matrix2::new(-1.0, 0.0, 0.0, 0.0),
        Matrix2::new(-1e-6, 0.0, 0.0, 1.0),
    ] {
        let e = solve_lqr(&a, &b, &q, &r, &opts()).unwrap_err();
        assert_eq!(e, CareError::QNotPositiveSemidefinite, "Q = {q}");
        assert!(e
            .to_string()
            .contains("Q is not symmetric positive semidefinite"));
    }
    let s3 = 3f64.sqrt();
    let sol = solve(&a, &b, &Matrix2::new(1.0, 2.0, 2.0, 1.0), &r, &opts()).unwrap();
    let p = Matrix2::new(s3 - 2.0, 1.0, 1.0, s3);
    assert!((sol.p - p).norm() <= 1e-14 * p.norm(), "P = {}", sol.p);
    assert!((sol.k - nalgebra::RowVector2::new(1.0, s3)).norm() <= 1e-14);
    assert!(sol.residual <= 1e-15, "{:e}", sol.residual);
    for q in [
        Matrix2::new(0.0, 1.0, 1.0, 0.0),
        Matrix2::new(-1.0, 0.0, 0.0, 0.0),
    ] {
        assert_eq!(
            solve(&a, &b, &q, &r, &opts()),
            Err(CareError::ImaginaryAxisEigenvalue),
            "Q = {q}"
        );
    }
    let q = Matrix2::new(1.0, 0.0, 1e-3, 1.0);
    for f in [solve::<f64, 2, 1>, solve_lqr::<f64, 2, 1>] {
        assert_eq!(
            f(&a, &b, &q, &r, &opts()),
            Err(CareError::NotSymmetric(Operand::Q))
        );
    }
    let mut q_nan = Matrix2::identity();
    q_nan[(1, 1)] = f64::NAN;
    assert_eq!(
        solve_lqr(&a, &b, &q_nan, &r, &opts()),
        Err(CareError::NonFiniteInput(Operand::Q))
    );
    // Rounding-level negativity of a singular Q is accepted.
    let v = Vector2::new(0.1, 0.3);
    let q = v * v.transpose();
    assert!(solve_lqr(&a, &b, &q, &r, &opts()).is_ok());
}

#[test]
fn error_non_finite_input() {
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    let q = Matrix2::identity();
    let r = Matrix1::new(1.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut x = a;
        x[(1, 0)] = bad;
        assert_eq!(
            solve(&x, &b, &q, &r, &opts()),
            Err(CareError::NonFiniteInput(Operand::A))
        );
        let mut x = b;
        x[0] = bad;
        assert_eq!(
            solve(&a, &x, &q, &r, &opts()),
            Err(CareError::NonFiniteInput(Operand::B))
        );
        let mut x = q;
        x[(1, 1)] = bad;
        assert_eq!(
            solve(&a, &b, &x, &r, &opts()),
            Err(CareError::NonFiniteInput(Operand::Q))
        );
        let x = Matrix1::new(bad);
        let e = solve(&a, &b, &q, &x, &opts()).unwrap_err();
        assert_eq!(e, CareError::NonFiniteInput(Operand::R));
        assert_eq!(
            e.to_string(),
            "input matrix R contains a NaN or infinite entry"
        );
    }
}

#[test]
fn error_not_stabilizable() {
    // Mode +1 is observable but not controllable.
    let a = Matrix2::new(1.0, 0.0, 0.0, -1.0);
    let b = Vector2::new(0.0, 1.0);
    let q = Matrix2::identity();
    let r = Matrix1::new(1.0);
    let e = solve(&a, &b, &q, &r, &opts()).unwrap_err();
    assert_eq!(e, CareError::NotStabilizable);
    assert!(e.to_string().contains("not stabilizable"));
    // The same, hidden by a dense change of coordinates (no decoupling).
    let t = Matrix2::new(1.0, 0.3, -0.7, 2.0);
    let ti = t.try_inverse().unwrap();
    let (a2, b2, q2) = (t * a * ti, t * b, ti.transpose() * q * ti);
    let e = solve(&a2, &b2, &q2, &r, &opts()).unwrap_err();
    assert_eq!(e, CareError::NotStabilizable);
    // In a 12-state system with other, healthy modes.
    let mut rng = Rng::new(5);
    let (mut a, mut b, q, r) = random_care_problem::<12, 3>(&mut rng);
    for j in 0..12 {
        a[(0, j)] = 0.0;
        a[(j, 0)] = 0.0;
    }
    a[(0, 0)] = 0.5;
    for k in 0..3 {
        b[(0, k)] = 0.0;
    }
    assert_eq!(
        solve(&a, &b, &q, &r, &opts()),
        Err(CareError::NotStabilizable)
    );
}

#[test]
fn error_hamiltonian_eigenvalue_on_the_imaginary_axis() {
    let r = Matrix1::new(1.0);
    // An undamped oscillator the input cannot reach: +-i is uncontrollable.
    let a = SMatrix::<f64, 3, 3>::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let b = SMatrix::<f64, 3, 1>::new(0.0, 0.0, 1.0);
    let q = SMatrix::<f64, 3, 3>::identity();
    let e = solve(&a, &b, &q, &r, &opts()).unwrap_err();
    assert_eq!(e, CareError::ImaginaryAxisEigenvalue);
    assert!(e.to_string().contains("imaginary axis"));
    // An integrator that Q does not see: 0 is unobservable.
    let e = solve(
        &Matrix1::new(0.0),
        &Matrix1::new(1.0),
        &Matrix1::new(0.0),
        &r,
        &opts(),
    )
    .unwrap_err();
    assert_eq!(e, CareError::ImaginaryAxisEigenvalue);
    // The oscillator hidden in a dense 4-state system with other modes.
    let a0 = SMatrix::<f64, 4, 4>::new(
        0.0, 2.0, 0.0, 0.0, //
        -2.0, 0.0, 0.0, 0.0, //
        0.0, 0.0, 1.0, 1.0, //
        0.0, 0.0, 0.0, -3.0,
    );
    let b0 = SMatrix::<f64, 4, 1>::new(0.0, 0.0, 1.0, 1.0);
    let mut rng = Rng::new(11);
    let t = SMatrix::<f64, 4, 4>::identity() + rng.matrix::<4, 4>() * 0.3;
    let ti = t.try_inverse().unwrap();
    let e = solve(
        &(t * a0 * ti),
        &(t * b0),
        &SMatrix::<f64, 4, 4>::identity(),
        &r,
        &opts(),
    )
    .unwrap_err();
    assert_eq!(e, CareError::ImaginaryAxisEigenvalue);
    // An oscillator that neither the input nor the weight reaches, beside
    // a controlled stable mode: its decoupled block has Q = G = 0 and the
    // sign iteration's first step sends +-i to exactly zero. (Reported as
    // an overflow before the zero iterate was recognised as singular.)
    let q = SMatrix::<f64, 3, 3>::from_diagonal(&nalgebra::Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(
        solve(&a, &b, &q, &r, &opts()),
        Err(CareError::ImaginaryAxisEigenvalue)
    );
    // The same oscillator alone, with neither input nor weight.
    let a2 = SMatrix::<f64, 2, 2>::new(0.0, 1.0, -1.0, 0.0);
    assert_eq!(
        solve(
            &a2,
            &SMatrix::<f64, 2, 1>::zeros(),
            &SMatrix::<f64, 2, 2>::zeros(),
            &r,
            &opts()
        ),
        Err(CareError::ImaginaryAxisEigenvalue)
    );
}

/// `(A, B)` with an uncontrollable mode at +2 and a badly scaled `Q` (an
/// input of the `care` fuzz target). The sign function's stable subspace is
/// no graph; least squares gives `P ~ -1.5e14 [1 1; 1 1]`, huge along the
/// direction `G` cannot see, so `P G P` is tiny while `||G|| ||P||^2` is
/// 1e31 and the norm-bound relative residual reads 6.6e-17 although the
/// true residual is half the size of `A'P + PA`: only the residual against
/// the terms summed and the closed-loop certificate (eigenvalue +2) refuse
/// it.
#[test]
fn regression_unstabilizable_pair_with_badly_scaled_q_is_refused() {
    let a = Matrix2::new(1.0, 1.0, 1.0, 1.0);
    let b = SMatrix::<f64, 2, 1>::new(1.0, -1.0);
    let q = Matrix2::new(0.0625, 15.0625, 15.0625, 3631.0625);
    let r = Matrix1::new(0.01);
    assert_eq!(
        solve(&a, &b, &q, &r, &opts()).map(|s| s.k),
        Err(CareError::NotStabilizable)
    );
    assert_eq!(
        solve(&a, &b, &Matrix2::identity(), &r, &opts()).map(|s| s.k),
        Err(CareError::NotStabilizable)
    );
}

/// Two inputs that act as one (equal columns of B) with an R whose rows
/// agree to 1.2e-15 relative (an input of the `care` fuzz target): R is
/// singular to working precision and refused. (Through a working-precision
/// Cholesky factor, G carried a relative error of 0.1, and a residual
/// computed with that G read 5e-17 against a true 5e-4.) The solver's
/// condition estimate is `(2 - d)^2 / d = 1.7e15` for rows `d` apart,
/// above its bound `1 / (16 m eps) = 1.4e14` (`dw::max_r_condition`).
/// With rows 5.5e-12 apart (condition number 7.3e11, below the bound) it
/// is solved, with the residual measured with an exactly formed `G`.
#[test]
fn regression_numerically_singular_r_is_refused() {
    let a = SMatrix::<f64, 3, 3>::new(0.0, 7512.1, 1.09, 7512.1, 7512.1, 1.0, 7512.1, 7512.1, 0.92);
    let b = SMatrix::<f64, 3, 2>::from_element(1.0);
    let q = SMatrix::<f64, 3, 3>::identity();
    let d = 112_863_206.338_699_43;
    let r = Matrix2::new(d, d * (1.0 - 1.2e-15), d * (1.0 - 1.2e-15), d);
    assert_eq!(
        solve(&a, &b, &q, &r, &opts()).map(|s| s.k),
        Err(CareError::RNotPositiveDefinite)
    );
    let r = Matrix2::new(d, d * (1.0 - 5.5e-12), d * (1.0 - 5.5e-12), d);
    let sol = solve(&a, &b, &q, &r, &opts()).unwrap();
    let exact = super::carex::residual_exact_r2(&a, &b, &q, &r, &sol.p);
    assert!(exact <= 1e-12, "residual with exact G {exact:e}");
    assert!(spectral_abscissa(&(a - b * sol.k)) < 0.0);
    // Widely different but independent input weights stay fine.
    let r = Matrix2::new(1e-12, 0.0, 0.0, 1.0);
    let b = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let a = SMatrix::<f64, 3, 3>::from_diagonal_element(-1.0);
    check(&a, &b, &q, &r, &opts(), 1e-13);
}

#[test]
fn invalid_options_are_refused_by_name() {
    let a = Matrix1::new(-1.0);
    let one = Matrix1::new(1.0);
    for (name, o) in [
        (
            "max_residual",
            CareOptions {
                max_residual: -1.0,
                ..opts()
            },
        ),
        (
            "sign_tol",
            CareOptions {
                sign_tol: f64::NAN,
                ..opts()
            },
        ),
        (
            "symmetry_tol",
            CareOptions {
                symmetry_tol: f64::INFINITY,
                ..opts()
            },
        ),
    ] {
        assert_eq!(
            solve(&a, &one, &one, &one, &o).map(|s| s.k),
            Err(CareError::InvalidOption(name))
        );
    }
}

#[test]
fn error_no_convergence_within_the_cap() {
    let mut rng = Rng::new(3);
    let (a, b, q, r) = random_care_problem::<6, 2>(&mut rng);
    let capped = CareOptions {
        max_sign_iterations: 2,
        ..CareOptions::default()
    };
    let e = solve(&a, &b, &q, &r, &capped).unwrap_err();
    assert_eq!(
        e,
        CareError::NoConvergence {
            stage: Stage::HamiltonianSign,
            iterations: 2
        }
    );
    assert_eq!(
        e.to_string(),
        "the Newton iteration for the sign of the Hamiltonian did not converge within 2 iterations"
    );
    // residual_target = 0 makes the solver attempt a refinement step.
    let capped = CareOptions {
        max_lyapunov_iterations: 1,
        residual_target: 0.0,
        ..CareOptions::default()
    };
    assert_eq!(
        solve(&a, &b, &q, &r, &capped),
        Err(CareError::NoConvergence {
            stage: Stage::Lyapunov,
            iterations: 1
        })
    );
}

#[test]
fn huge_data_never_leak_non_finite_numbers() {
    let mut rng = Rng::new(13);
    for &s in &[1e150, 1e300, 1e-300] {
        let (a, b, q, r) = random_care_problem::<4, 2>(&mut rng);
        match solve(&(a * s), &b, &(q * s), &r, &opts()) {
            Ok(sol) => {
                assert!(sol.p.iter().chain(sol.k.iter()).all(|x| x.is_finite()));
                assert!(sol.residual.is_finite());
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}

#[test]
fn odd_options_and_scales_never_panic_or_leak_non_finite_numbers() {
    let mut rng = Rng::new(77);
    let tols = [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300, 0.5];
    for case in 0..200 {
        let (a, b, q, r) = random_care_problem::<5, 2>(&mut rng);
        let sa = [1e-8, 1.0, 1e8][case % 3];
        let sr = [1e-12, 1.0, 1e12][(case / 3) % 3];
        let opts = CareOptions {
            max_sign_iterations: (case % 7) as u32 * 3,
            sign_tol: tols[case % tols.len()],
            lyapunov_tol: tols[(case / 2) % tols.len()],
            residual_target: tols[(case / 3) % tols.len()],
            max_residual: if case % 5 == 0 { f64::NAN } else { 1e-8 },
            max_refinement_steps: (case % 3) as u32,
            max_lyapunov_iterations: (case % 4) as u32 * 5,
            scaling: [
                SignScaling::Determinant,
                SignScaling::Frobenius,
                SignScaling::None,
            ][case % 3],
            balance: case % 2 == 0,
            decouple: case % 4 < 2,
            symmetry_tol: 1e-12,
        };
        match solve(&(a * sa), &b, &q, &(r * sr), &opts) {
            Ok(s) => {
                assert!(s.p.iter().chain(s.k.iter()).all(|x| x.is_finite()));
                assert!(s.residual.is_finite() && s.residual <= 1e-8);
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}

/// One coupled block of `N` states: the integrator chain
/// `x1' = x2, ..., xN' = u` with `Q = I`, `R = 1`.
fn chain_block<const N: usize>() -> Result<CareSolution<f64, N, 1>, CareError> {
    let mut a = SMatrix::<f64, N, N>::zeros();
    for i in 0..N - 1 {
        a[(i, i + 1)] = 1.0;
    }
    let mut b = SMatrix::<f64, N, 1>::zeros();
    b[N - 1] = 1.0;
    solve(&a, &b, &SMatrix::identity(), &Matrix1::new(1.0), &opts())
}

/// Issue 19: a block whose kernel the build leaves out is refused with a
/// typed error naming its order; the orders it contains solve. On a full
/// build every order solves; the refusals are exercised by a restricted
/// build, e.g. `cargo test -p quad-control --lib --features
/// care-blocks-only,care-block-2,care-block-4 block_orders` (the other
/// tests need the full build).
#[test]
fn block_orders_left_out_of_the_build_are_refused_by_order() {
    macro_rules! check {
        ($($n:literal),*) => {$(
            let got = chain_block::<$n>();
            if block_size_compiled($n) {
                let sol = got.unwrap();
                assert_eq!(sol.blocks, 1);
                assert!(sol.residual < 1e-12, "order {}: {}", $n, sol.residual);
            } else {
                let e = got.unwrap_err();
                assert_eq!(e, CareError::BlockSizeNotCompiled($n));
                assert_eq!(e.kind(), "block_size_not_compiled");
                assert!(e.to_string().contains(&format!("care-block-{}", $n)));
            }
        )*};
    }
    check!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12);
    #[cfg(not(feature = "care-blocks-only"))]
    assert!((1..=MAX_BLOCK_STATES).all(block_size_compiled));
    #[cfg(all(feature = "care-blocks-only", not(feature = "care-blocks-all")))]
    assert!(!(1..=MAX_BLOCK_STATES).all(block_size_compiled));
    // Larger than any kernel: still `BlockTooLarge`, whatever the build.
    assert!(!block_size_compiled(MAX_BLOCK_STATES + 1));
}

/// `A = 0`, `B = [1; 1]`, `Q = -I` (the Python bindings' former
/// "Q not semidefinite" case): the mode along `[1, -1]` is uncontrollable
/// with eigenvalue 0, so no stabilizing solution exists, whatever `Q`.
#[test]
fn negative_definite_q_with_an_uncontrollable_mode_on_the_axis() {
    let a = Matrix2::zeros();
    let b = Vector2::new(1.0, 1.0);
    let q = -Matrix2::identity();
    let r = Matrix1::new(1.0);
    let e = solve(&a, &b, &q, &r, &opts()).unwrap_err();
    assert_eq!(e, CareError::ImaginaryAxisEigenvalue);
    assert_eq!(
        solve_lqr(&a, &b, &q, &r, &opts()).unwrap_err(),
        CareError::QNotPositiveSemidefinite
    );
}
