//! The `allocator` target: the closed-form allocator on either preset for
//! any wrench, and the allocation check the other targets share.
//!
//! The contract checked: an `Ok` allocation only for a finite wrench, with
//! rotor speeds finite and within their limits that produce the wrench
//! reported as achieved, scales in `[0, 1]`, and the demand met when no
//! limit was hit; `Err` (`NonFinite`) only for a non-finite wrench.

use super::decode::Bytes;
use super::model::message;
use crate::fixtures::airframes;
use nalgebra::Vector4;
use quad_control::allocation::{within_limits, Allocator};
use quad_control::ControlError;
use quad_model::{Params, Wrench};

/// Rounding scale of each wrench component made by speeds `w`:
/// `sum_i |E_ri| w_i^2`. Rows differ in units and size (N against N m, and
/// a fuzzed airframe may have a yaw row 1e60 times its thrust row), so
/// errors are judged per row against this.
fn row_scale(p: &Params<f64>, w: &Vector4<f64>) -> Vector4<f64> {
    p.mixer().effectiveness().abs() * w.component_mul(w)
}

/// `|a - b| <= 1e-9 (scale + |b|)` per component.
fn close(a: &Vector4<f64>, b: &Vector4<f64>, scale: &Vector4<f64>) -> bool {
    (0..4).all(|r| (a[r] - b[r]).abs() <= 1e-9 * (scale[r] + b[r].abs()))
}

/// The achieved wrench must be what the speeds produce: `E w^2`.
pub(crate) fn check_achieved(
    p: &Params<f64>,
    w: &Vector4<f64>,
    achieved: &Wrench<f64>,
    what: &str,
) {
    let produced = p.mixer().wrench(w).to_vector();
    assert!(
        close(&achieved.to_vector(), &produced, &row_scale(p, w)),
        "{what}: achieved wrench {:?} is not what the rotor speeds {w:?} produce ({produced:?})",
        achieved.to_vector()
    );
}

/// Allocates `wrench` on `p` and checks the result.
///
/// `Ok` only for a finite wrench, with speeds finite and within limits, the
/// achieved wrench produced by them, the scales in `[0, 1]`, and, when no
/// limit was hit, the demand met. `Err` only for a non-finite wrench.
pub fn check_allocation(p: &Params<f64>, a: &Allocator<f64>, wrench: &Wrench<f64>) {
    match a.allocate(wrench) {
        Ok(out) => {
            assert!(wrench.is_finite(), "allocated a non-finite wrench");
            assert!(
                within_limits(p, &out.rotor_speeds),
                "allocation outside the limits: {:?}",
                out.rotor_speeds
            );
            assert!(out.achieved.is_finite());
            check_achieved(p, &out.rotor_speeds, &out.achieved, "allocation");
            for s in [out.roll_pitch_scale, out.yaw_scale] {
                assert!((0.0..=1.0).contains(&s), "scale {s} outside [0, 1]");
            }
            let e = p.mixer().effectiveness();
            let norm1 = |m: &nalgebra::Matrix4<f64>| {
                (0..4).map(|j| m.column(j).abs().sum()).fold(0.0, f64::max)
            };
            let cond = norm1(e) * norm1(p.mixer().inverse());
            // When cond(E) overflows (thrust and torque coefficients some
            // 1e300 apart), eps cond(E) bounds nothing: no check.
            if !out.limits.any() && cond.is_finite() {
                // The exact path computes u = E^-1 b and achieves E u: the
                // relative error of u is about eps cond(E), spread over the
                // largest u_j (a rotor near zero speed on a lopsided frame
                // carries the rounding of the others), so a row r is judged
                // against eps cond(E) sum_i |E_ri| max_j u_j besides the
                // usual 1e-9 relative.
                let u_max = out.rotor_speeds.component_mul(&out.rotor_speeds).amax();
                let spread = e.abs() * Vector4::repeat(u_max) * (64.0 * f64::EPSILON * cond);
                let scale = row_scale(p, &out.rotor_speeds) + spread * 1e9;
                assert!(
                    close(&out.achieved.to_vector(), &wrench.to_vector(), &scale),
                    "no limit reported but the wrench was not met: {:?} vs {:?}",
                    out.achieved,
                    wrench
                );
            }
        }
        Err(e) => {
            assert!(
                !wrench.is_finite(),
                "finite wrench {wrench:?} refused: {e:?}"
            );
            assert!(matches!(e, ControlError::NonFinite { .. }), "{e:?}");
            message(&e);
        }
    }
}

/// A wrench around hover: thrust near `m g`, torques near zero, each
/// component possibly anything.
pub fn wrench(b: &mut Bytes, mg: f64) -> Wrench<f64> {
    Wrench::new(
        b.near(mg, 2.0 * mg),
        b.near(0.0, 1.0),
        b.near(0.0, 1.0),
        b.near(0.0, 0.3),
    )
}

/// Decodes and runs one `allocator` input: an airframe, then up to 16
/// wrenches (each a separate allocation; the allocator is stateless).
pub fn fuzz_allocator(data: &[u8]) {
    let mut b = Bytes::new(data);
    let frames = airframes();
    let p = &frames[b.choose(frames.len())];
    let a = Allocator::new(p);
    let mg = p.mass() * p.gravity();
    for i in 0..16 {
        if i > 0 && b.is_empty() {
            break;
        }
        check_allocation(p, &a, &wrench(&mut b, mg));
    }
}
