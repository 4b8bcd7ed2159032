use super::super::testing::{check_derivatives, check_f32_agrees};
use super::*;
use crate::flatness::reference_attitude;
use core::f64::consts::{PI, TAU};
use nalgebra::Matrix3;

const G: f64 = 9.81;

/// The default flip from hover at 2 m, starting at t = 1 s: climb on
/// [1, 1.5], roll on [1.5, 2.5], brake on [2.5, 3].
fn flip() -> Flip<f64> {
    Flip::new(Vector3::new(0.0, 0.0, 2.0), 1.0, FlipShape::default(), G).unwrap()
}

/// The roll angle of the default shape, written out independently of the
/// smoothstep tables.
fn phi(u: f64) -> f64 {
    TAU * u.powi(4) * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u.powi(3))
}

/// The default thrust magnitude over g during the roll.
fn thrust(u: f64) -> f64 {
    1.0 - 0.7 * 64.0 * (u * (1.0 - u)).powi(3)
}

/// Composite Simpson's rule on [0, 1] with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, n: usize) -> f64 {
    let h = 1.0 / n as f64;
    let inner: f64 = (1..n)
        .map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (f(0.0) + f(1.0) + inner) * h / 3.0
}

/// GIVEN the default shape WHEN it is built THEN the climb speed is half the
/// roll's loss of vertical speed, g T_f (1 - I) / 2 with I the mean of
/// cos phi, whatever beta; the thrust stays between 0.3 g and 2.12 g.
#[test]
fn climb_speed_is_half_the_rolls_loss_of_vertical_speed() {
    let i = simpson(|u| phi(u).cos(), 20_000);
    assert!((i - 0.48661).abs() < 1e-5, "{i}");
    let f = flip();
    let want = G * (1.0 - i) / 2.0;
    assert!(
        (f.climb_speed() - want).abs() < 1e-12,
        "{}",
        f.climb_speed()
    );
    assert!((f.climb_speed() - 2.518).abs() < 1e-3);
    for beta in [0.0, -0.3, -0.99] {
        let shape = FlipShape {
            beta,
            ..FlipShape::default()
        };
        let other = Flip::new(Vector3::zeros(), 0.0, shape, G).unwrap();
        assert!((other.climb_speed() - want).abs() < 1e-12, "{beta}");
    }
    assert!((f.peak_specific_force() / G - 2.123).abs() < 1e-3);
    assert!((f.least_specific_force() / G - 0.3).abs() < 1e-12);
    // Both against the sampled path.
    let (mut most, mut least) = (0.0_f64, f64::INFINITY);
    for k in 0..=2000 {
        let r = f.sample(1.0 + k as f64 * 1e-3).unwrap();
        let n = (r.acceleration + Vector3::new(0.0, 0.0, G)).norm();
        most = most.max(n);
        least = least.min(n);
    }
    assert!((most - f.peak_specific_force()).abs() < 1e-9, "{most}");
    assert!((least - f.least_specific_force()).abs() < 1e-9, "{least}");
}

/// GIVEN the default flip THEN it rests at its start before t = 1 s and at
/// its end from t = 3 s, back at 2 m, 0.35 m along -y (the lateral drift
/// T_f^2 int (1 - u) a_y du, by Simpson's rule).
#[test]
fn rests_at_both_ends_at_the_start_altitude() {
    let f = flip();
    assert_eq!(f.duration(), Some(3.0));
    for t in [-5.0, 0.0, 0.999_999] {
        let r = f.sample(t).unwrap();
        assert_eq!(r, Reference::hover_at(Vector3::new(0.0, 0.0, 2.0), 0.0));
    }
    let end = f.end_position();
    let drift = simpson(|u| -(1.0 - u) * G * thrust(u) * phi(u).sin(), 20_000);
    assert!((end.y - drift).abs() < 1e-10, "{} vs {drift}", end.y);
    assert!((drift + 0.3487).abs() < 1e-4, "{drift}");
    assert_eq!(end.x, 0.0);
    assert!((end.z - 2.0).abs() < 1e-12, "{}", end.z);
    for t in [3.0, 3.5, 100.0] {
        assert_eq!(f.sample(t).unwrap(), Reference::hover_at(end, 0.0));
    }
}

/// GIVEN the phase boundaries WHEN sampled just before and after THEN every
/// derivative up to snap is continuous, and the roll enters at +u_up and
/// leaves at -u_up.
#[test]
fn phases_join_continuously_up_to_snap() {
    let f = flip();
    for t in [1.0, 1.5, 2.5, 3.0] {
        let (a, b) = (f.sample(t - 1e-9).unwrap(), f.sample(t + 1e-9).unwrap());
        assert!((a.position - b.position).norm() < 1e-8, "{t}");
        assert!((a.velocity - b.velocity).norm() < 1e-7, "{t}");
        assert!((a.acceleration - b.acceleration).norm() < 1e-6, "{t}");
        assert!((a.jerk - b.jerk).norm() < 1e-5, "{t}");
        assert!((a.snap - b.snap).norm() < 1e-3, "{t}");
    }
    let up = Vector3::new(0.0, 0.0, f.climb_speed());
    assert!((f.sample(1.5).unwrap().velocity - up).norm() < 1e-12);
    assert!((f.sample(2.5 - 1e-12).unwrap().velocity + up).norm() < 1e-9);
    // Mid-roll: upside down, thrusting down at 0.3 g.
    let r = f.sample(2.0).unwrap();
    assert!((r.acceleration - Vector3::new(0.0, 0.0, -1.3 * G)).norm() < 1e-12);
}

/// GIVEN the roll phase WHEN its integrals are taken over the shipped
/// cells and over 256 THEN they agree to 1e-12 (m and m/s), and with
/// Simpson's rule at the end of the roll to 1e-10.
#[test]
fn quadrature_error_is_below_a_picometre() {
    for shape in [
        FlipShape::default(),
        FlipShape {
            beta: -0.99,
            ..FlipShape::default()
        },
        FlipShape {
            beta: 0.0,
            flip_time: 0.6,
            ..FlipShape::default()
        },
    ] {
        let f = Flip::new(Vector3::zeros(), 0.0, shape, G).unwrap();
        for k in 1..=20 {
            let sigma = shape.flip_time * k as f64 / 20.0;
            let (v, p) = f.integrals::<QUADRATURE_CELLS>(sigma);
            let (v_fine, p_fine) = f.integrals::<256>(sigma);
            assert!((v - v_fine).norm() < 1e-12, "{shape:?} {sigma}");
            assert!((p - p_fine).norm() < 1e-12, "{shape:?} {sigma}");
        }
    }
    let f = flip();
    let (v, p) = f.integrals::<QUADRATURE_CELLS>(1.0);
    let vz = simpson(|u| G * thrust(u) * phi(u).cos(), 20_000);
    let pz = simpson(|u| (1.0 - u) * G * thrust(u) * phi(u).cos(), 20_000);
    assert!((v.z - vz).abs() < 1e-10 && (p.z - pz).abs() < 1e-10);
    assert!(v.y.abs() < 1e-12, "the roll ends without lateral speed");
}

/// Velocity, acceleration, jerk and snap against finite differences of the
/// sampled position, in each phase (the bounds on the third to sixth
/// derivatives are from sampling them: 80, 1100, 2e4, 7e5 in the climb
/// and brake, 60, 550, 7e3, 1.2e5 in the roll); and acceleration, jerk
/// and snap against differences of the sampled velocity, acceleration and
/// jerk (step 1e-4, truncation below 2e-9 of the next derivatives' bounds).
#[test]
fn derivatives_match_finite_differences() {
    let f = flip();
    let ends = [1.05, 1.25, 1.45, 2.55, 2.75, 2.95];
    check_derivatives(&f, &ends, 1e-3, [80.0, 1100.0, 2e4, 7e5]);
    let roll = [1.55, 1.7, 1.9, 2.0, 2.1, 2.3, 2.45];
    check_derivatives(&f, &roll, 1e-3, [60.0, 550.0, 7e3, 1.2e5]);
    let h = 1e-4;
    for &t in ends.iter().chain(roll.iter()) {
        let (p, m, r) = (
            f.sample(t + h).unwrap(),
            f.sample(t - h).unwrap(),
            f.sample(t).unwrap(),
        );
        let d = |a: Vector3<f64>, b: Vector3<f64>| (a - b) / (2.0 * h);
        assert!(
            (d(p.velocity, m.velocity) - r.acceleration).norm() < 1e-5,
            "{t}"
        );
        assert!(
            (d(p.acceleration, m.acceleration) - r.jerk).norm() < 1e-4,
            "{t}"
        );
        assert!((d(p.jerk, m.jerk) - r.snap).norm() < 1e-2, "{t}");
    }
}

/// GIVEN the reference attitude of the flat outputs (the geometric
/// controller's feed-forward) THEN it turns once about x: the tilt reaches
/// pi, the roll rate integrates to 2 pi, there is no pitch or yaw rate, and
/// rates and angular acceleration are continuous.
#[test]
fn reference_attitude_rolls_once_with_continuous_rates() {
    let f = flip();
    let dt = 1e-3;
    let (mut turned, mut tilt) = (0.0, 0.0_f64);
    let mut last: Option<crate::flatness::DesiredAttitude<f64>> = None;
    for k in 0..=2200 {
        let t = 0.9 + k as f64 * dt;
        let r = f.sample(t).unwrap();
        let d = reference_attitude(&r, G, &Matrix3::identity());
        assert!(!d.degenerate, "{t}");
        tilt = tilt.max(d.rotation[(2, 2)].clamp(-1.0, 1.0).acos());
        assert!(d.rate.y.abs() < 1e-9 && d.rate.z.abs() < 1e-9, "{t}");
        assert!((d.rotation.column(0) - Vector3::x()).norm() < 1e-12, "{t}");
        if let Some(p) = last {
            turned += 0.5 * (p.rate.x + d.rate.x) * dt;
            // |W'| <= 2 pi max |s''| / T_f^2 = 47 rad/s^2, |W''| < 1e3.
            assert!((d.rate - p.rate).norm() < 0.05, "{t}");
            assert!((d.acceleration - p.acceleration).norm() < 1.0, "{t}");
        }
        last = Some(d);
    }
    assert!((tilt - PI).abs() < 1e-6, "{tilt}");
    assert!((turned - TAU).abs() < 1e-5, "{turned}");
    // Upside down at mid-roll, rolling at 2 pi s'(1/2) = 13.7 rad/s.
    let d = reference_attitude(&f.sample(2.0).unwrap(), G, &Matrix3::identity());
    assert!((d.rotation - Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))).norm() < 1e-12);
    assert!((d.rate.x - TAU * 35.0 / 16.0).abs() < 1e-9);
}

/// GIVEN a heading of pi/2 THEN the flip is the heading-0 flip turned a
/// quarter about z (a roll about y), with the yaw at pi/2.
#[test]
fn heading_turns_the_roll_axis() {
    let shape = FlipShape {
        heading: PI / 2.0,
        ..FlipShape::default()
    };
    let turned = Flip::new(Vector3::new(0.0, 0.0, 2.0), 1.0, shape, G).unwrap();
    let f = flip();
    let rz = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    for k in 0..40 {
        let t = 0.95 + 0.055 * k as f64;
        let (a, b) = (turned.sample(t).unwrap(), f.sample(t).unwrap());
        assert!((a.position - rz * b.position).norm() < 1e-12, "{t}");
        assert!((a.velocity - rz * b.velocity).norm() < 1e-12, "{t}");
        assert!((a.snap - rz * b.snap).norm() < 1e-9, "{t}");
        assert_eq!(a.yaw, PI / 2.0);
        let d = reference_attitude(&a, G, &Matrix3::identity());
        assert!((d.rotation.column(0) - Vector3::y()).norm() < 1e-12, "{t}");
    }
}

#[test]
fn validation() {
    let p = Vector3::new(0.0, 0.0, 2.0);
    let ok = FlipShape::<f64>::default();
    let with = |edit: fn(&mut FlipShape<f64>)| {
        let mut s = ok;
        edit(&mut s);
        Flip::new(p, 0.0, s, G)
    };
    assert_eq!(
        with(|s| s.flip_time = 0.0),
        Err(TrajectoryError::NonPositive { what: "flip time" })
    );
    assert_eq!(
        with(|s| s.climb_time = -1.0),
        Err(TrajectoryError::NonPositive { what: "climb time" })
    );
    for beta in [-1.0, 0.1, -2.0] {
        let mut s = ok;
        s.beta = beta;
        assert!(matches!(
            Flip::new(p, 0.0, s, G),
            Err(TrajectoryError::OutOfRange { .. })
        ));
    }
    assert_eq!(
        with(|s| s.beta = f64::NAN),
        Err(TrajectoryError::NonFinite { what: "beta" })
    );
    assert_eq!(
        with(|s| s.heading = f64::INFINITY),
        Err(TrajectoryError::NonFinite { what: "heading" })
    );
    assert!(matches!(
        Flip::new(Vector3::new(f64::NAN, 0.0, 0.0), 0.0, ok, G),
        Err(TrajectoryError::NonFinite { what: "start" })
    ));
    assert!(matches!(
        Flip::new(p, -1.0, ok, G),
        Err(TrajectoryError::OutOfRange { .. })
    ));
    assert!(matches!(
        Flip::new(p, f64::NAN, ok, G),
        Err(TrajectoryError::NonFinite { .. })
    ));
    assert_eq!(
        Flip::new(p, 0.0, ok, 0.0),
        Err(TrajectoryError::NonPositive { what: "gravity" })
    );
    assert_eq!(flip().sample(f64::NAN), Err(TrajectoryError::NonFiniteTime));
    // Finite but absurd: the peak specific force overflows f32 ...
    assert!(matches!(
        Flip::new(Vector3::<f32>::zeros(), 0.0, FlipShape::default(), 3e38),
        Err(TrajectoryError::NonFinite { .. })
    ));
    // ... or the climb's snap, u_up s''' / T_c^3, does when sampled.
    let short = FlipShape {
        climb_time: 1e-5,
        ..FlipShape::default()
    };
    let absurd = Flip::new(Vector3::<f32>::zeros(), 0.0, short, 1e30).unwrap();
    assert_eq!(absurd.sample(3e-6), Err(TrajectoryError::NonFiniteOutput));
}

/// The smoothstep's terms reach 50 near the end of the roll while its value
/// is 1, so f32 loses 50 ulp of phi there: 2e-5 rad, times |c| = 10 m/s^2
/// in the acceleration, hence the tolerance.
#[test]
fn f32_agrees_with_f64() {
    let a = Flip::new(
        Vector3::new(0.0_f32, 0.0, 2.0),
        1.0,
        FlipShape::default(),
        9.81,
    )
    .unwrap();
    let times = [0.5, 1.2, 1.5, 1.8, 2.0, 2.4, 2.7, 3.0, 4.0];
    check_f32_agrees(&a, &flip(), &times, 1e-4);
}
