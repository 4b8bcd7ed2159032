//! Margins against closed forms: the sampled first-order loop, the
//! integrator with a motor lag, decoupled channels, the matrix exponential;
//! and the refusals.

use super::expm::expm;
use super::*;
use nalgebra::{Matrix1, Matrix2, SMatrix};

const PI: f64 = core::f64::consts::PI;

fn opts() -> MarginOptions {
    MarginOptions::default()
}

/// GIVEN x' = a x + b u, u = -k x sampled with period T (ZOH)
/// WHEN its margins are computed
/// THEN they are those of L(z) = k g / (z - p), p = e^(aT),
/// g = b (e^(aT) - 1) / a, in closed form: the crossover where
/// |e^(j theta) - p| = k g, PM = pi - arg(e^(j theta) - p), and the phase
/// crossover at z = -1 with GM = (1 + p) / (k g).
#[test]
fn sampled_first_order_loop_matches_its_closed_form() {
    let (a, b, k, t) = (1.0_f64, 1.0, 3.0, 0.1);
    let model = LoopModel::new(Matrix1::new(a), Matrix1::new(b));
    let m = loop_margins(&model, &Matrix1::new(k), 1.0 / t, &opts()).unwrap();
    let p = (a * t).exp();
    let g = b * ((a * t).exp() - 1.0) / a;
    let kg = k * g;
    let theta = ((1.0 + p * p - kg * kg) / (2.0 * p)).acos();
    let wc = theta / t;
    let pm = PI - theta.sin().atan2(theta.cos() - p);
    let ch = &m.channels[0];
    assert!((ch.crossover.unwrap() - wc).abs() < 1e-9 * wc, "{ch:?}");
    assert!((ch.phase_margin.unwrap() - pm).abs() < 1e-9, "{ch:?}");
    assert!((ch.delay_margin.unwrap() - pm / wc).abs() < 1e-9, "{ch:?}");
    let gm = (1.0 + p) / kg;
    assert!((ch.gain_margin.unwrap() - gm).abs() < 1e-9 * gm, "{ch:?}");
    assert!((ch.phase_crossover.unwrap() - PI / t).abs() < 1e-9 / t);
    assert!(ch.gain_reduction_margin.is_none());
    // The closed loop pole is p - k g.
    assert!((m.spectral_radius - (p - kg).abs()).abs() < 1e-12);
}

/// GIVEN the same loop sampled fast
/// WHEN its margins are computed
/// THEN they approach the continuous loop's, L(s) = k b / (s - a):
/// omega_c = sqrt((k b)^2 - a^2), PM = pi - atan2(omega_c, -a), no finite
/// gain margin left below the Nyquist frequency other than the ZOH's.
#[test]
fn fast_sampling_recovers_the_continuous_first_order_margins() {
    let (a, b, k) = (1.0_f64, 1.0, 3.0);
    let model = LoopModel::new(Matrix1::new(a), Matrix1::new(b));
    let m = loop_margins(&model, &Matrix1::new(k), 1e5, &opts()).unwrap();
    let wc = ((k * b).powi(2) - a * a).sqrt();
    let pm = PI - wc.atan2(-a);
    let ch = &m.channels[0];
    // The ZOH lags by omega T / 2 = 1.4e-5 rad at this rate.
    assert!((ch.phase_margin.unwrap() - pm).abs() < 1e-4, "{ch:?}");
    assert!((ch.delay_margin.unwrap() - pm / wc).abs() < 1e-4 * pm / wc);
}

/// GIVEN the sampled first-order loop and a pure delay of d samples,
/// x[n+1] = p x[n] - k g x[n-d]
/// WHEN d is 10 % below and above the predicted delay margin / T
/// THEN an initial offset decays, respectively grows: the margin is the
/// delay at which the sampled loop loses stability.
#[test]
fn delay_margin_separates_decaying_from_growing_delayed_loops() {
    let (a, b, k, t) = (1.0_f64, 1.0, 3.0, 1e-3);
    let model = LoopModel::new(Matrix1::new(a), Matrix1::new(b));
    let m = loop_margins(&model, &Matrix1::new(k), 1.0 / t, &opts()).unwrap();
    let dm = m.channels[0].delay_margin.unwrap() / t;
    let p = (a * t).exp();
    let kg = k * b * (p - 1.0) / a;
    // Largest |x| over the second and over the last quarter of 200 s.
    let peaks = |d: usize| {
        let n = 200_000;
        let mut x = std::vec![1.0_f64; d + 1];
        let (mut early, mut late) = (0.0_f64, 0.0_f64);
        for step in 0..n {
            let next = p * x[d] - kg * x[0];
            x.rotate_left(1);
            x[d] = next;
            if (n / 4..n / 2).contains(&step) {
                early = early.max(next.abs());
            } else if step >= 3 * n / 4 {
                late = late.max(next.abs());
            }
        }
        (early, late)
    };
    let (early, late) = peaks((0.9 * dm) as usize);
    assert!(late < 0.5 * early, "dm = {dm} samples: {early} -> {late}");
    let (early, late) = peaks((1.1 * dm) as usize);
    assert!(late > 2.0 * early, "dm = {dm} samples: {early} -> {late}");
}

/// GIVEN an integrator with a first-order actuator lag, L(s) = k / (s (tau s + 1))
/// WHEN sampled fast
/// THEN omega_c^2 = (sqrt(1 + 4 tau^2 k^2) - 1) / (2 tau^2),
/// PM = pi/2 - atan(tau omega_c), and the delay margin is PM / omega_c.
#[test]
fn motor_lag_enters_as_a_first_order_lag() {
    let (k, tau) = (20.0_f64, 0.02);
    let model = LoopModel::new(Matrix1::new(0.0), Matrix1::new(1.0))
        .with_time_constant(tau)
        .unwrap();
    let rate = 1e5;
    let m = loop_margins(&model, &Matrix1::new(k), rate, &opts()).unwrap();
    let wc2 = ((1.0 + 4.0 * tau * tau * k * k).sqrt() - 1.0) / (2.0 * tau * tau);
    let wc = wc2.sqrt();
    // The ZOH's half-sample lag, omega T / 2, is the only difference.
    let pm = PI / 2.0 - (tau * wc).atan() - wc / rate / 2.0;
    let ch = &m.channels[0];
    assert!((ch.crossover.unwrap() - wc).abs() < 1e-4 * wc, "{ch:?}");
    assert!(
        (ch.phase_margin.unwrap() - pm).abs() < 1e-5,
        "{ch:?} vs {pm}"
    );
    assert!((ch.delay_margin.unwrap() - pm / wc).abs() < 1e-4 * pm / wc);
}

/// GIVEN two decoupled first-order loops in one 2 x 2 system
/// WHEN their margins are computed loop at a time
/// THEN each channel has its own SISO margins.
#[test]
fn decoupled_channels_have_their_siso_margins() {
    let t = 0.01;
    let a = Matrix2::new(1.0_f64, 0.0, 0.0, -2.0);
    let b = Matrix2::identity();
    let k = Matrix2::new(3.0, 0.0, 0.0, 5.0);
    let m = loop_margins(&LoopModel::new(a, b), &k, 1.0 / t, &opts()).unwrap();
    for (i, (ai, ki)) in [(1.0, 3.0), (-2.0, 5.0)].into_iter().enumerate() {
        let s = loop_margins(
            &LoopModel::new(Matrix1::new(ai), Matrix1::new(1.0)),
            &Matrix1::new(ki),
            1.0 / t,
            &opts(),
        )
        .unwrap();
        let (x, y) = (m.channels[i], s.channels[0]);
        assert!((x.delay_margin.unwrap() - y.delay_margin.unwrap()).abs() < 1e-9);
        assert!((x.gain_margin.unwrap() - y.gain_margin.unwrap()).abs() < 1e-9);
    }
    // The smallest is channel 1's: L = 5 / (s + 2) crosses over at
    // sqrt(21) with PM = pi - atan2(sqrt(21), 2), 0.432 s against 0.435 s.
    assert_eq!(m.delay_margin().map(|d| d.0), Some(1));
}

/// GIVEN matrices with known exponentials (rotation generator, nilpotent,
/// a wide diagonal that needs scaling and squaring)
/// WHEN exponentiated
/// THEN the closed forms come out.
#[test]
fn matrix_exponential_matches_closed_forms() {
    let mut m = SMatrix::<f64, W, W>::zeros();
    m[(0, 1)] = -3.0;
    m[(1, 0)] = 3.0;
    m[(2, 3)] = 1.0;
    m[(4, 4)] = 10.0;
    m[(5, 5)] = -20.0;
    let e = expm(&m).unwrap();
    assert!((e[(0, 0)] - 3f64.cos()).abs() < 1e-14);
    assert!((e[(1, 0)] - 3f64.sin()).abs() < 1e-14);
    assert!((e[(2, 3)] - 1.0).abs() < 1e-15 && (e[(2, 2)] - 1.0).abs() < 1e-15);
    assert!((e[(4, 4)] / 10f64.exp() - 1.0).abs() < 1e-13);
    assert!((e[(5, 5)] / (-20f64).exp() - 1.0).abs() < 1e-12);
    assert!((e[(W - 1, W - 1)] - 1.0).abs() < 1e-15);
}

/// GIVEN bad rates, gains, time constants and an unstable nominal loop
/// WHEN margins or the minimum rate are asked for
/// THEN a typed error names the culprit and its value.
#[test]
fn bad_input_is_refused_by_name() {
    let model = LoopModel::new(Matrix1::new(1.0_f64), Matrix1::new(1.0));
    let k = Matrix1::new(3.0);
    for rate in [0.0, -10.0, f64::NAN, f64::INFINITY] {
        let e = loop_margins(&model, &k, rate, &opts()).unwrap_err();
        assert!(
            matches!(e, MarginError::BadRate { value } if value.to_bits() == rate.to_bits()),
            "{e:?}"
        );
        assert!(matches!(
            min_rate(&model, &k, rate),
            Err(MarginError::BadRate { .. })
        ));
    }
    assert_eq!(
        loop_margins(&model, &Matrix1::new(f64::NAN), 100.0, &opts()),
        Err(MarginError::NonFinite { what: "gain" })
    );
    for tau in [0.0, -0.1, f64::NAN] {
        let e = model.with_time_constant(tau).unwrap_err();
        assert!(
            matches!(e, MarginError::BadTimeConstant { value } if value.to_bits() == tau.to_bits())
        );
    }
    // k = 0.5 < a: the loop is unstable at any rate.
    let e = loop_margins(&model, &Matrix1::new(0.5), 100.0, &opts()).unwrap_err();
    assert!(
        matches!(e, MarginError::Unstable { rate, spectral_radius } if rate == 100.0 && spectral_radius > 1.0)
    );
    let bad = MarginOptions {
        points_per_decade: 0,
        ..opts()
    };
    assert_eq!(
        loop_margins(&model, &k, 100.0, &bad),
        Err(MarginError::BadOptions)
    );
}

/// GIVEN the minimum-rate closed form of the doc example and a stable plant
/// WHEN scanned
/// THEN the rate is 1 / ln 2, and a stable plant has none.
#[test]
fn minimum_rate_of_a_first_order_loop() {
    let model = LoopModel::new(Matrix1::new(1.0_f64), Matrix1::new(1.0));
    let f = min_rate(&model, &Matrix1::new(3.0), 1000.0)
        .unwrap()
        .unwrap();
    assert!((f - 1.0 / 2f64.ln()).abs() < 1e-9 * f);
    let stable = LoopModel::new(Matrix1::new(-1.0_f64), Matrix1::new(1.0));
    // Phi - Gamma k = e^-T - 0.5 (1 - e^-T) stays inside the unit circle.
    assert_eq!(min_rate(&stable, &Matrix1::new(0.5), 1000.0), Ok(None));
}

/// GIVEN the f32 first-order loop
/// WHEN its margins are computed
/// THEN they agree with the f64 ones to f32 precision.
#[test]
fn f32_margins_agree_with_f64() {
    let m64 = loop_margins(
        &LoopModel::new(Matrix1::new(1.0_f64), Matrix1::new(1.0)),
        &Matrix1::new(3.0),
        10.0,
        &opts(),
    )
    .unwrap();
    let m32 = loop_margins(
        &LoopModel::new(Matrix1::new(1.0_f32), Matrix1::new(1.0)),
        &Matrix1::new(3.0),
        10.0,
        &opts(),
    )
    .unwrap();
    let (a, b) = (
        m64.channels[0].delay_margin.unwrap(),
        m32.channels[0].delay_margin.unwrap() as f64,
    );
    assert!((a - b).abs() < 1e-4 * a, "{a} vs {b}");
}

/// GIVEN the centralized LQR of the Belkheiri airframe with a diagonal R
/// (the thesis's R = I), no motor lag, sampled at 10 kHz
/// WHEN its loop-at-a-time margins are computed
/// THEN they keep the LQR's guaranteed margins (Safonov & Athans 1977,
/// "Gain and phase margin for multiloop LQG regulators", IEEE TAC 22(2)):
/// at least 60 degrees of phase and a gain reduction margin of at most
/// 1/2 in every channel, less the ZOH's half-sample lag at the crossover.
#[test]
fn continuous_lqr_keeps_its_guaranteed_margins() {
    use crate::lqr::{Lqr, LqrWeights};
    let p = quad_model::Params::<f64>::belkheiri2012();
    let lqr = Lqr::new(&p, &LqrWeights::thesis()).unwrap();
    let rate = 1e4;
    let m = loop_margins(&LoopModel::hover(&p).unwrap(), lqr.gain(), rate, &opts()).unwrap();
    for ch in &m.channels {
        let wc = ch.crossover.unwrap();
        let zoh = wc / rate / 2.0;
        assert!(ch.phase_margin.unwrap() >= PI / 3.0 - zoh - 1e-9, "{ch:?}");
        assert!(ch.gain_reduction_margin.is_none_or(|g| g <= 0.5), "{ch:?}");
    }
}
