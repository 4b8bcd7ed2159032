use super::*;
use nalgebra::{Matrix1, Matrix2, Vector2};

#[test]
fn belkheiri_smoke() {
    let a = Matrix2::new(0.0_f64, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    let q = Matrix2::new(100.0, 0.0, 0.0, 100.0);
    let r = Matrix1::new(1.0);
    let sol = solve(&a, &b, &q, &r, &CareOptions::default()).unwrap();
    assert!((sol.k[(0, 0)] - 10.0).abs() < 1e-12, "{:?}", sol);
}
