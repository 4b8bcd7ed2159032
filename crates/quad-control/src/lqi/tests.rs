//! Unit tests of the LQIs: gains, integrators, anti-windup, reset and
//! align, bad weights.

extern crate std;
use super::*;
use crate::lqr::{Lqr, LqrWeights};
use nalgebra::Vector3;
use std::string::ToString;

fn f64_weights(w: &LqiWeights<f32>) -> LqiWeights<f64> {
    LqiWeights {
        lqr: LqrWeights {
            q: w.lqr.q.map(f64::from),
            r: w.lqr.r.map(f64::from),
        },
        integral: w.integral.map(f64::from),
        integral_limit: w.integral_limit.map(f64::from),
    }
}

fn belkheiri() -> Params<f64> {
    Params::belkheiri2012()
}

/// Largest real part of the eigenvalues of `A_a - B_a K`.
fn abscissa<S: IntegralSynthesis>(p: &Params<f64>, w: &LqiWeights<f64>) -> f64 {
    let lqi = HoverLqi::<f64, S>::new(p, w).unwrap();
    let (lin, _) = hover_linearization(p).unwrap();
    let (a, b) = augmented(&lin);
    (a - b * lqi.gain())
        .complex_eigenvalues()
        .iter()
        .fold(f64::NEG_INFINITY, |m, z| m.max(z.re))
}

#[test]
fn gains_stabilize_the_augmented_linearization() {
    for w in [LqiWeights::thesis(), LqiWeights::belkheiri()] {
        let [symmetric, asymmetric] = quad_testkit::fixtures::airframes();
        let s = abscissa::<Centralized>(&symmetric, &w);
        assert!(s < -1e-3, "lqi abscissa {s}");
        for p in [symmetric, asymmetric] {
            let s = abscissa::<Decentralized>(&p, &w);
            assert!(s < -1e-3, "dlqi abscissa {s}");
        }
        // The asymmetric frame couples the hover blocks: one block of
        // more than 12 states, refused by the CARE.
        assert!(matches!(
            Lqi::new(&asymmetric, &w),
            Err(ControlError::Care(care::CareError::BlockTooLarge(_)))
        ));
    }
}

#[test]
fn decentralized_equals_centralized_on_a_symmetric_airframe() {
    // Diagonal weights and a symmetric frame: the centralized CARE
    // splits into exactly the decentralized subsystems.
    let w = LqiWeights::thesis();
    let lqi = Lqi::new(&belkheiri(), &w).unwrap();
    let dlqi = DecentralizedLqi::new(&belkheiri(), &w).unwrap();
    let d = (lqi.gain() - dlqi.gain()).amax();
    assert!(d <= 1e-9 * lqi.gain().amax(), "{d}");
    assert!(lqi.care_residual() < 1e-12 && dlqi.care_residual() < 1e-12);
}

#[test]
fn at_hover_the_integrals_stay_zero_and_the_command_is_hover() {
    // GIVEN a hovering vehicle on its set point
    let p = belkheiri();
    let mut lqi = DecentralizedLqi::new(&p, &LqiWeights::thesis()).unwrap();
    let r = Reference {
        position: Vector3::new(1.0, -2.0, 3.0),
        yaw: 0.5,
        ..Reference::default()
    };
    let s = State::at_rest(r.position, 0.5);
    // WHEN it is updated for a second
    for k in 0..100 {
        let cmd = lqi.update(0.01 * f64::from(k), &s, &r).unwrap();
        // THEN it asks for the hover wrench and the integrals stay zero
        assert!((cmd.wrench.to_vector() - p.hover_wrench().to_vector()).amax() < 1e-12);
    }
    assert_eq!(lqi.integrals(), &Vector4::zeros());
    for w in [LqiWeights::<f32>::thesis(), LqiWeights::belkheiri()] {
        let mut f = Lqi::<f32>::new(&Params::belkheiri2012(), &w).unwrap();
        let cmd = f
            .update(0.0, &State::default(), &Reference::default())
            .unwrap();
        assert!((cmd.achieved.thrust - 9.81).abs() < 1e-4);
        // The f32 gain is the f64 one to single precision.
        let d = DecentralizedLqi::<f64>::new(&p, &f64_weights(&w)).unwrap();
        let g = f.gain().map(f64::from);
        assert!(
            (g - d.gain()).amax() <= 1e-5 * d.gain().amax(),
            "{g} {}",
            d.gain()
        );
    }
}

#[test]
fn a_constant_error_integrates_in_the_world_frame_and_reset_forgets_it() {
    let p = belkheiri();
    let w = LqiWeights::thesis();
    let mut lqi = Lqi::new(&p, &w).unwrap();
    // 2 cm below and 1 cm beside the set point, yawed by 90 degrees.
    let s = State::at_rest(Vector3::new(0.01, 0.0, -0.02), core::f64::consts::FRAC_PI_2);
    let r = Reference {
        yaw: core::f64::consts::FRAC_PI_2,
        ..Reference::default()
    };
    for k in 0..=10 {
        lqi.update(0.01 * f64::from(k), &s, &r).unwrap();
    }
    let xi = lqi.integrals();
    assert!(
        (xi - Vector4::new(0.001, 0.0, -0.002, 0.0)).amax() < 1e-12,
        "{xi}"
    );
    // Below the set point, the integral raises the thrust.
    let lqr_like = lqi.update(0.11, &s, &r).unwrap().wrench.thrust;
    lqi.reset();
    assert_eq!(lqi.integrals(), &Vector4::zeros());
    let fresh = lqi.update(0.12, &s, &r).unwrap().wrench.thrust;
    assert!(lqr_like > fresh);
    assert_eq!(lqi.integrals(), &Vector4::zeros());
}

#[test]
fn integrals_are_clamped_and_time_must_not_run_backwards() {
    let mut lqi = Lqi::new(&belkheiri(), &LqiWeights::thesis()).unwrap();
    let s = State::at_rest(Vector3::new(0.0, 0.0, -0.1), 0.0);
    let r = Reference::default();
    lqi.update(0.0, &s, &r).unwrap();
    lqi.update(1e3, &s, &r).unwrap();
    assert_eq!(lqi.integrals().z, -2.0);
    assert!(matches!(
        lqi.update(1.0, &s, &r),
        Err(ControlError::Config { .. })
    ));
    assert!(matches!(
        lqi.update(f64::NAN, &s, &r),
        Err(ControlError::NonFinite { what: "time" })
    ));
}

#[test]
fn align_reproduces_a_wrench_bumplessly() {
    let p = belkheiri();
    let mut lqi = Lqi::new(&p, &LqiWeights::thesis()).unwrap();
    let s = State::at_rest(Vector3::new(0.1, 0.0, 0.0), 0.3);
    let r = Reference::default();
    let mut other = Lqr::new(&p, &LqrWeights::thesis()).unwrap();
    let want = other.update(0.0, &s, &r).unwrap().wrench;
    lqi.align(&s, &r, &want).unwrap();
    let got = lqi.update(0.0, &s, &r).unwrap().wrench;
    assert!(
        (got.to_vector() - want.to_vector()).amax() < 1e-9,
        "{got:?}"
    );
}

#[test]
fn bad_integral_weights_and_limits_are_typed_errors() {
    let p = belkheiri();
    type Spoil = fn(&mut LqiWeights<f64>);
    let cases: [(Spoil, &str, f64); 6] = [
        (|w| w.integral.x = -1.0, "integral.x", -1.0),
        (|w| w.integral.z = f64::NAN, "integral.z", f64::NAN),
        (|w| w.integral_limit.y = 0.0, "integral_limit.y", 0.0),
        (|w| w.integral_limit.w = -2.0, "integral_limit.psi", -2.0),
        (
            |w| w.integral_limit.x = f64::INFINITY,
            "integral_limit.x",
            f64::INFINITY,
        ),
        // Weights are checked before limits.
        (
            |w| {
                w.integral_limit.x = 0.0;
                w.integral.w = -3.0;
            },
            "integral.psi",
            -3.0,
        ),
    ];
    for (spoil, name, value) in cases {
        let mut w = LqiWeights::thesis();
        spoil(&mut w);
        match Lqi::new(&p, &w).unwrap_err() {
            ControlError::Parameter { name: n, value: v } => {
                assert_eq!(n, name);
                assert!(v == value || (v.is_nan() && value.is_nan()), "{v}");
            }
            e => panic!("{e:?}"),
        }
    }
    // The message names the value.
    let mut w = LqiWeights::thesis();
    w.integral_limit.y = 0.0;
    assert_eq!(
        Lqi::new(&p, &w).unwrap_err().to_string(),
        "parameter integral_limit.y = 0 is out of range"
    );
    let mut w = LqiWeights::thesis();
    w.lqr.r[(0, 0)] = -1.0;
    assert!(matches!(
        DecentralizedLqi::new(&p, &w),
        Err(ControlError::Care(_))
    ));
}
