//! Scalar timing laws shared by the trajectories: the minimum-jerk quintic,
//! the septic smoothstep used for blends and speed ramps, a phase variable
//! whose rate ramps up smoothly, and the chain rule that carries a phase's
//! derivatives through sin and cos. Crate-private: the public types wrap them.

use nalgebra::{RealField, Vector3};
use quad_model::scalar::sin_cos;

use super::TrajectoryError;
use crate::reference::Reference;

/// Value and first four time derivatives of a scalar (or of a vector, for
/// [`Jet`]): index k holds the k-th derivative.
pub(crate) type Derivs<T> = [T; 5];

/// Position, velocity, acceleration, jerk and snap.
pub(crate) type Jet<T> = [Vector3<T>; 5];

pub(crate) fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Horner evaluation of a polynomial with ascending coefficients. The loop is
/// bounded by the (constant) coefficient count.
fn poly<T: RealField + Copy, const N: usize>(coeffs: &[f64; N], u: T) -> T {
    let mut acc = T::zero();
    for k in (0..N).rev() {
        acc = acc * u + c::<T>(coeffs[k]);
    }
    acc
}

/// Minimum-jerk quintic s(u) = 10u^3 - 15u^4 + 6u^5 and its derivatives in u
/// (Flash and Hogan 1985): rest-to-rest with zero velocity and acceleration at
/// both ends.
/// Rows are zero-padded; row k holds the k-th derivative.
const QUINTIC: [[f64; 6]; 5] = [
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 0.0, 30.0, -60.0, 30.0, 0.0],
    [0.0, 60.0, -180.0, 120.0, 0.0, 0.0],
    [60.0, -360.0, 360.0, 0.0, 0.0, 0.0],
    [-360.0, 720.0, 0.0, 0.0, 0.0, 0.0],
];

/// Septic smoothstep b(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7 and its derivatives
/// in u: its first three derivatives vanish at both ends, so a blend with it is
/// continuous up to jerk.
const SEPTIC: [[f64; 8]; 5] = [
    [0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0],
    [0.0, 0.0, 0.0, 140.0, -420.0, 420.0, -140.0, 0.0],
    [0.0, 0.0, 420.0, -1680.0, 2100.0, -840.0, 0.0, 0.0],
    [0.0, 840.0, -5040.0, 8400.0, -4200.0, 0.0, 0.0, 0.0],
    [840.0, -10080.0, 25200.0, -16800.0, 0.0, 0.0, 0.0, 0.0],
];

/// Integral of the septic smoothstep from 0 to u; equals 1/2 at u = 1.
const SEPTIC_INTEGRAL: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0, -14.0, 10.0, -2.5];

/// Minimum-jerk profile and its u-derivatives, clamped to its end values
/// outside [0, 1].
pub(crate) fn min_jerk<T: RealField + Copy>(u: T) -> Derivs<T> {
    if u <= T::zero() {
        return [T::zero(); 5];
    }
    if u >= T::one() {
        return [T::one(), T::zero(), T::zero(), T::zero(), T::zero()];
    }
    QUINTIC.map(|row| poly(&row, u))
}

/// Septic smoothstep and its u-derivatives, clamped outside [0, 1].
pub(crate) fn smoothstep<T: RealField + Copy>(u: T) -> Derivs<T> {
    if u <= T::zero() {
        return [T::zero(); 5];
    }
    if u >= T::one() {
        return [T::one(), T::zero(), T::zero(), T::zero(), T::zero()];
    }
    SEPTIC.map(|row| poly(&row, u))
}

/// Rescales derivatives with respect to u = (t - t0) / span to derivatives
/// with respect to t.
pub(crate) fn rescale<T: RealField + Copy>(d: Derivs<T>, span: T) -> Derivs<T> {
    let inv = T::one() / span;
    let mut out = d;
    let mut f = T::one();
    for x in out.iter_mut() {
        *x *= f;
        f *= inv;
    }
    out
}

/// A phase theta(t) that is zero for t <= 0 and whose rate rises from zero to
/// `rate` along the septic smoothstep over `ramp` seconds, then stays at
/// `rate`:
///
/// theta'(t) = rate * b(t / ramp), so theta(t) = rate * ramp * B(t / ramp)
/// during the ramp (B = integral of b, B(1) = 1/2) and
/// theta(t) = rate * (t - ramp / 2) after it.
///
/// Because b', b'' and b''' vanish at both ends, theta is continuous up to its
/// fourth derivative, and so is any position built from it by smooth maps:
/// a ramped circle has continuous snap. With `ramp == 0` the rate jumps from
/// zero to `rate` at t = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PhaseRamp<T> {
    pub(crate) rate: T,
    pub(crate) ramp: T,
}

impl<T: RealField + Copy> PhaseRamp<T> {
    /// Validates a rate (> 0) and a ramp duration (>= 0, finite).
    pub(crate) fn new(rate: T, ramp: T, rate_name: &'static str) -> Result<Self, TrajectoryError> {
        positive(rate, rate_name)?;
        if !ramp.is_finite() {
            return Err(TrajectoryError::NonFinite { what: "ramp" });
        }
        if ramp < T::zero() {
            return Err(TrajectoryError::OutOfRange {
                what: "ramp must be >= 0 (0 means no ramp)",
            });
        }
        Ok(Self { rate, ramp })
    }

    pub(crate) fn eval(&self, t: T) -> Derivs<T> {
        let z = T::zero();
        if t < z {
            return [z; 5];
        }
        if t >= self.ramp {
            let half = self.ramp * c::<T>(0.5);
            return [self.rate * (t - half), self.rate, z, z, z];
        }
        let u = t / self.ramp;
        let b = smoothstep(u);
        let inv = T::one() / self.ramp;
        [
            self.rate * self.ramp * poly(&SEPTIC_INTEGRAL, u),
            self.rate * b[0],
            self.rate * b[1] * inv,
            self.rate * b[2] * inv * inv,
            self.rate * b[3] * inv * inv * inv,
        ]
    }
}

/// Chain rule (Faa di Bruno) up to the fourth derivative: given the
/// derivatives `f` of an outer function with respect to its argument, evaluated
/// at theta(t), and the time derivatives `th` of theta, returns the time
/// derivatives of f(theta(t)).
pub(crate) fn compose<T: RealField + Copy>(f: Derivs<T>, th: Derivs<T>) -> Derivs<T> {
    let (t1, t2, t3, t4) = (th[1], th[2], th[3], th[4]);
    let three: T = c(3.0);
    let four: T = c(4.0);
    let six: T = c(6.0);
    [
        f[0],
        f[1] * t1,
        f[2] * t1 * t1 + f[1] * t2,
        f[3] * t1 * t1 * t1 + three * f[2] * t1 * t2 + f[1] * t3,
        f[4] * t1 * t1 * t1 * t1
            + six * f[3] * t1 * t1 * t2
            + f[2] * (three * t2 * t2 + four * t1 * t3)
            + f[1] * t4,
    ]
}

/// cos(k x) and its first four derivatives in x.
pub(crate) fn cos_derivs<T: RealField + Copy>(k: T, x: T) -> Derivs<T> {
    let (s, co) = sin_cos(k * x);
    let k2 = k * k;
    [co, -k * s, -k2 * co, k2 * k * s, k2 * k2 * co]
}

/// sin(k x) and its first four derivatives in x.
pub(crate) fn sin_derivs<T: RealField + Copy>(k: T, x: T) -> Derivs<T> {
    let (s, co) = sin_cos(k * x);
    let k2 = k * k;
    [s, k * co, -k2 * s, -k2 * k * co, k2 * k2 * s]
}

/// Adds `scale * d` to the jet along `axis`.
pub(crate) fn add_along<T: RealField + Copy>(
    jet: &mut Jet<T>,
    axis: &Vector3<T>,
    scale: T,
    d: &Derivs<T>,
) {
    for k in 0..5 {
        jet[k] += axis * (scale * d[k]);
    }
}

/// A jet at rest at `p`.
pub(crate) fn rest<T: RealField + Copy>(p: Vector3<T>) -> Jet<T> {
    let z = Vector3::zeros();
    [p, z, z, z, z]
}

/// Builds a reference sample from a translational jet and a yaw jet
/// (yaw, yaw rate, yaw acceleration).
pub(crate) fn to_reference<T: RealField + Copy>(jet: &Jet<T>, yaw: [T; 3]) -> Reference<T> {
    Reference {
        position: jet[0],
        velocity: jet[1],
        acceleration: jet[2],
        jerk: jet[3],
        snap: jet[4],
        yaw: yaw[0],
        yaw_rate: yaw[1],
        yaw_acceleration: yaw[2],
    }
}

/// The checked exit of every `sample`: refuses a non-finite time before any
/// work and a non-finite result after it.
pub(crate) fn checked<T: RealField + Copy>(
    t: T,
    eval: impl FnOnce(T) -> Reference<T>,
) -> Result<Reference<T>, TrajectoryError> {
    if !t.is_finite() {
        return Err(TrajectoryError::NonFiniteTime);
    }
    let r = eval(t);
    if r.is_finite() {
        Ok(r)
    } else {
        Err(TrajectoryError::NonFiniteOutput)
    }
}

pub(crate) fn finite<T: RealField + Copy>(x: T, what: &'static str) -> Result<T, TrajectoryError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(TrajectoryError::NonFinite { what })
    }
}

pub(crate) fn finite3<T: RealField + Copy>(
    v: &Vector3<T>,
    what: &'static str,
) -> Result<Vector3<T>, TrajectoryError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(*v)
    } else {
        Err(TrajectoryError::NonFinite { what })
    }
}

pub(crate) fn positive<T: RealField + Copy>(
    x: T,
    what: &'static str,
) -> Result<T, TrajectoryError> {
    finite(x, what)?;
    if x > T::zero() {
        Ok(x)
    } else {
        Err(TrajectoryError::NonPositive { what })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_hit_their_end_conditions() {
        let a = min_jerk(0.0_f64);
        let b = min_jerk(1.0_f64);
        assert_eq!(a, [0.0; 5]);
        assert_eq!(b[0], 1.0);
        // The polynomial itself (just inside the ends) must agree with the clamps.
        let e = 1e-9_f64;
        let a = min_jerk(e);
        let b = min_jerk(1.0 - e);
        assert!(a[0].abs() < 1e-12 && a[1].abs() < 1e-12 && a[2].abs() < 1e-6);
        assert!((b[0] - 1.0).abs() < 1e-12 && b[1].abs() < 1e-12 && b[2].abs() < 1e-6);
        let a = smoothstep(e);
        let b = smoothstep(1.0 - e);
        for k in 0..4 {
            assert!(a[k].abs() < 1e-6, "{k}");
            assert!((b[k] - if k == 0 { 1.0 } else { 0.0 }).abs() < 1e-6, "{k}");
        }
        assert!((poly(&SEPTIC_INTEGRAL, 1.0_f64) - 0.5).abs() < 1e-15);
        assert!((smoothstep(0.5_f64)[0] - 0.5).abs() < 1e-15);
        assert!((min_jerk(0.5_f64)[0] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn derivative_tables_are_consistent() {
        // Each row is the derivative of the one before: check by central
        // differences (step 1e-4, polynomial of degree <= 8 with coefficients
        // below 3e4, so truncation is below 1e-3 and roundoff below 1e-7).
        let h = 1e-4;
        for i in 1..10 {
            let u = i as f64 / 10.0;
            for (f, name) in [
                (min_jerk::<f64> as fn(f64) -> Derivs<f64>, "quintic"),
                (smoothstep, "septic"),
            ] {
                let (p, m, x) = (f(u + h), f(u - h), f(u));
                for k in 0..4 {
                    let fd = (p[k] - m[k]) / (2.0 * h);
                    assert!(
                        (fd - x[k + 1]).abs() < 1e-3,
                        "{name} u={u} k={k}: {fd} vs {}",
                        x[k + 1]
                    );
                }
            }
        }
    }

    #[test]
    fn phase_ramp_is_smooth_and_reaches_rate() {
        let r = PhaseRamp::new(2.0_f64, 1.5, "rate").unwrap();
        let a = r.eval(1.5);
        assert_eq!(a, [2.0 * (1.5 - 0.75), 2.0, 0.0, 0.0, 0.0]);
        let b = r.eval(1.5 - 1e-9);
        for k in 0..5 {
            assert!((a[k] - b[k]).abs() < 1e-6, "{k}");
        }
        assert_eq!(r.eval(-1.0), [0.0; 5]);
        let h = 1e-4;
        for i in 1..15 {
            let t = i as f64 / 10.0;
            let (p, m, x) = (r.eval(t + h), r.eval(t - h), r.eval(t));
            for k in 0..4 {
                let fd = (p[k] - m[k]) / (2.0 * h);
                assert!((fd - x[k + 1]).abs() < 1e-4, "t={t} k={k}");
            }
        }
        let no_ramp = PhaseRamp::new(2.0_f64, 0.0, "rate").unwrap();
        assert_eq!(no_ramp.eval(0.0)[1], 2.0);
        assert_eq!(no_ramp.eval(-1e-9), [0.0; 5]);
        assert!(PhaseRamp::new(0.0_f64, 1.0, "rate").is_err());
        assert!(PhaseRamp::new(1.0_f64, -1.0, "rate").is_err());
        assert!(PhaseRamp::new(1.0_f64, f64::NAN, "rate").is_err());
    }

    #[test]
    fn compose_matches_closed_form() {
        // sin(theta(t)) with theta = t^2: derivatives by hand.
        let t = 0.7_f64;
        let th = [t * t, 2.0 * t, 2.0, 0.0, 0.0];
        let d = compose(sin_derivs(1.0, th[0]), th);
        let (s, co) = (t * t).sin_cos();
        assert!((d[1] - 2.0 * t * co).abs() < 1e-14);
        assert!((d[2] - (2.0 * co - 4.0 * t * t * s)).abs() < 1e-14);
        assert!((d[3] - (-12.0 * t * s - 8.0 * t * t * t * co)).abs() < 1e-13);
        let d4 = -12.0 * s - 48.0 * t * t * co + 16.0 * t.powi(4) * s;
        assert!((d[4] - d4).abs() < 1e-12);
    }
}
