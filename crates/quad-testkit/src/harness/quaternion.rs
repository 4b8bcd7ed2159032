//! The `params` target's quaternion half: four raw components from the
//! fuzzer (zero, subnormal, huge, NaN, infinite, any bit pattern) through
//! every entry point of quad-model that reads a quaternion:
//! [`attitude`], [`RigidState::from_vector`], [`RigidState::to_euler`],
//! [`RigidState::to_euler_near`] and the SO(3) plant's dynamics and steps.
//!
//! The contract checked is the one [`attitude`] documents: a finite
//! quaternion whose largest component is at least epsilon gives the unit
//! quaternion of the same rotation (a positive multiple of the input);
//! any other is refused, NaN and infinity with
//! [`ModelError::NonFiniteInput`], the rest with
//! [`ModelError::DegenerateQuaternion`]. From a state so built, the Euler
//! angles rebuild its rotation, and the plant keeps the contract of
//! [`super::model::check_rigid_at`]. quad-model's tests/integration/properties.rs
//! replays the same checks on proptest-generated quaternions.

use super::decode::Bytes;
use super::model::{all_finite, check_rigid_at, message, ParamsCase};
use core::f64::consts::{FRAC_PI_2, PI};
use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};
use quad_model::rotation::rotation;
use quad_model::{attitude, ModelError, Params, RigidState};

const EPS: f64 = f64::EPSILON;

/// One quaternion case: the components and the angles to continue from.
#[derive(Clone, Copy, Debug)]
pub struct QuaternionCase {
    /// `[w, x, y, z]`, anything at all.
    pub components: [f64; 4],
    /// Euler angles for [`RigidState::to_euler_near`].
    pub near: Vector3<f64>,
}

impl QuaternionCase {
    /// Decodes a case; the empty input is the identity continued from zero.
    pub fn decode(b: &mut Bytes) -> Self {
        let components = [
            b.near(1.0, 1.0),
            b.near(0.0, 1.0),
            b.near(0.0, 1.0),
            b.near(0.0, 1.0),
        ];
        let near = Vector3::from_fn(|_, _| b.near(0.0, 4.0));
        Self { components, near }
    }

    fn quaternion(&self) -> Quaternion<f64> {
        let [w, x, y, z] = self.components;
        Quaternion::new(w, x, y, z)
    }
}

/// The rotation of a finite quaternion of any non-zero norm by the
/// homogeneous formula `R(q) / |q|^2`, after an exact scaling by a power of
/// two (so that neither huge nor tiny components overflow or underflow):
/// independent of the normalization under test.
fn rotation_of(q: &Quaternion<f64>) -> Matrix3<f64> {
    // Two factors, each a normal power of two, whatever the exponent.
    let e = q.coords.amax().log2().floor() as i32;
    let s = q.coords * 2f64.powi(-e / 2) * 2f64.powi(e / 2 - e);
    let (w, x, y, z) = (s[3], s[0], s[1], s[2]);
    let r = Matrix3::new(
        w * w + x * x - y * y - z * z,
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        w * w - x * x + y * y - z * z,
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        w * w - x * x - y * y + z * z,
    );
    r / s.norm_squared()
}

/// `attitude(q)` is the unit quaternion of `q`'s rotation, a positive
/// multiple of `q`.
fn check_unit(q: &Quaternion<f64>, u: &UnitQuaternion<f64>) {
    assert!(all_finite(&u.coords), "{q:?} -> {u:?}");
    let norm = u.coords.norm();
    assert!((norm - 1.0).abs() <= 4.0 * EPS, "{q:?} -> norm {norm}");
    let r = u.to_rotation_matrix().into_inner();
    let err = (r - rotation_of(q)).amax();
    assert!(err <= 8.0 * EPS, "{q:?}: rotation changed by {err:e}");
    let dot = u.coords.dot(&(q.coords / q.coords.amax()));
    assert!(dot > 0.0, "{q:?} -> {u:?}: sign flipped");
}

/// The Euler angles of a valid state rebuild its rotation: on the
/// canonical ranges without `near`, and continued from a finite `near` to
/// within the precision of angles of its size (`eps |near|` each: an
/// angle shifted by whole turns to 1e8 rad keeps 8 digits, one at 1e17
/// none, and then only finiteness is promised).
fn check_euler(x: &RigidState<f64>, near: &Vector3<f64>) {
    let r = x.rotation();
    let e = x.to_euler().expect("a valid state converts").euler;
    assert!(
        all_finite(&e) && e[1].abs() <= FRAC_PI_2 && e[0].abs() <= PI && e[2].abs() <= PI,
        "{x:?}: to_euler {e:?}"
    );
    let err = (rotation(e[0], e[1], e[2]) - r).amax();
    assert!(err <= 1e-14, "{x:?}: to_euler rebuilds to {err:e}");
    match x.to_euler_near(near) {
        Ok(s) => {
            assert!(all_finite(near), "to_euler_near accepted {near:?}");
            let e = s.euler;
            assert!(all_finite(&e), "{x:?} near {near:?}: {e:?}");
            let tol = 1e-14 + 16.0 * EPS * (near.amax() + 2.0 * PI);
            let err = (rotation(e[0], e[1], e[2]) - r).amax();
            assert!(err <= tol, "{x:?} near {near:?}: rebuilds to {err:e}");
        }
        Err(e) => {
            assert!(
                !all_finite(near) && matches!(e, ModelError::NonFiniteInput { .. }),
                "to_euler_near({near:?}): {e:?}"
            );
            message(&e);
        }
    }
}

/// A refusal of `q` (alone, or inside a state whose other numbers are
/// `rest_finite`) must be the documented one.
fn check_refusal(q: &Quaternion<f64>, rest_finite: bool, e: &ModelError) {
    let finite = all_finite(&q.coords);
    match e {
        ModelError::NonFiniteInput { .. } => assert!(!(finite && rest_finite), "{q:?}: {e:?}"),
        ModelError::DegenerateQuaternion { norm } => {
            assert!(finite && q.coords.amax() < EPS, "{q:?} refused: {e:?}");
            assert!(norm.is_finite() && *norm < 2.0 * EPS, "{q:?}: {e:?}");
        }
        _ => panic!("{q:?}: unexpected {e:?}"),
    }
    message(e);
}

/// Runs the quaternion case; the state's other numbers and the plant's
/// arguments come from `case`, the airframe is `p` (no plant step when
/// the case's airframe was refused).
///
/// # Panics
/// When the contract is broken.
pub fn check_quaternion(p: Option<&Params<f64>>, case: &ParamsCase, qc: &QuaternionCase) {
    let q = qc.quaternion();
    let unit = match attitude(q) {
        Ok(u) => {
            assert!(
                all_finite(&q.coords) && q.coords.amax() >= EPS,
                "{q:?} -> {u:?}"
            );
            check_unit(&q, &u);
            Some(u)
        }
        Err(e) => {
            check_refusal(&q, true, &e);
            None
        }
    };
    let s = &case.state;
    let mut v = SVector::<f64, 13>::zeros();
    v.fixed_rows_mut::<3>(0).copy_from(&s.position);
    v.fixed_rows_mut::<3>(3).copy_from(&s.velocity);
    v.fixed_rows_mut::<4>(6).copy_from_slice(&qc.components);
    v.fixed_rows_mut::<3>(10).copy_from(&s.rates);
    let rest_finite = all_finite(&s.position) && all_finite(&s.velocity) && all_finite(&s.rates);
    match RigidState::from_vector(&v) {
        Ok(x) => {
            assert!(rest_finite, "from_vector accepted {v:?}");
            assert_eq!(Some(x.attitude), unit, "from_vector and attitude differ");
            assert_eq!(x.to_vector().fixed_rows::<3>(10), v.fixed_rows::<3>(10));
            check_euler(&x, &qc.near);
            if let Some(p) = p {
                check_rigid_at(p, &x, case);
            }
        }
        Err(e) => check_refusal(&q, rest_finite, &e),
    }
}
