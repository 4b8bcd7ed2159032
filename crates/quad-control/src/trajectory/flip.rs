//! A 360-degree roll from hover back to hover: [`Flip`], whose
//! documentation gives the equations and where the code departs from
//! "every trajectory is analytic".

use nalgebra::{RealField, Vector3};
use quad_model::scalar::sin_cos;

use super::profile::{
    c, checked, finite, finite3, positive, rest, smoothstep, to_reference, Jet, PhaseRamp,
};
use super::{Trajectory, TrajectoryError};
use crate::reference::Reference;

/// Equal cells of the flip phase's quadrature (16 Gauss-Legendre nodes
/// each).
pub const QUADRATURE_CELLS: usize = 2;

/// The positive nodes of 16-point Gauss-Legendre quadrature on [-1, 1]
/// with their weights (the negative nodes mirror them).
const GAUSS_16: [(f64, f64); 8] = [
    (0.095_012_509_837_637_44, 0.189_450_610_455_068_47),
    (0.281_603_550_779_258_9, 0.182_603_415_044_923_6),
    (0.458_016_777_657_227_37, 0.169_156_519_395_002_56),
    (0.617_876_244_402_643_8, 0.149_595_988_816_576_82),
    (0.755_404_408_355_003, 0.124_628_971_255_533_95),
    (0.865_631_202_387_831_8, 0.095_158_511_682_492_9),
    (0.944_575_023_073_232_6, 0.062_253_523_938_647_776),
    (0.989_400_934_991_649_9, 0.027_152_459_411_754_058),
];

/// `w(u) / s'(u)` = 64 / 140.
const W_OVER_SPRIME: f64 = 16.0 / 35.0;

/// The timing and throttle of a [`Flip`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlipShape<T> {
    /// Length of the roll itself, `T_f`, s (> 0).
    pub flip_time: T,
    /// Length of the climb before it and of the brake after it, `T_c`, s
    /// (> 0).
    pub climb_time: T,
    /// Relative thrust change at mid-flip, `beta` in (-1, 0]: the specific
    /// force is `g (1 + beta)` when inverted.
    pub beta: T,
    /// Heading psi, rad: the reference yaw, and the roll axis
    /// `[cos psi, sin psi, 0]` (0 rolls about world x, pi/2 about y).
    pub heading: T,
}

impl<T: RealField + Copy> Default for FlipShape<T> {
    /// A one-second roll about x between half-second climb and brake, with
    /// the throttle cut to 0.3 g while inverted.
    fn default() -> Self {
        Self {
            flip_time: T::one(),
            climb_time: c(0.5),
            beta: c(-0.7),
            heading: T::zero(),
        }
    }
}

impl<T: RealField + Copy> FlipShape<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`], [`TrajectoryError::NonPositive`] for
    /// the times, [`TrajectoryError::OutOfRange`] for `beta` outside
    /// (-1, 0].
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        positive(self.flip_time, "flip time")?;
        positive(self.climb_time, "climb time")?;
        finite(self.beta, "beta")?;
        finite(self.heading, "heading")?;
        if !(self.beta > -T::one() && self.beta <= T::zero()) {
            return Err(TrajectoryError::OutOfRange {
                what: "beta must lie in (-1, 0]",
            });
        }
        Ok(())
    }
}

/// A 360-degree roll ("flip") from hover back to hover, as a flat-output
/// trajectory that a flatness-based controller can track through the
/// inverted attitude.
///
/// A quadrotor's thrust axis is the direction of its specific force
/// `c = a + g e3` (Mellinger and Kumar, ICRA 2011, section III), so a flip
/// is a motion whose specific force turns once around the roll axis `e`
/// (horizontal, along the heading psi: `e = [cos psi, sin psi, 0]`):
///
/// ```text
/// c(t) = f(t) b3(phi(t)),   b3(phi) = cos(phi) e3 + sin(phi) l,   l = e x e3
/// a(t) = c(t) - g e3
/// ```
///
/// (for psi = 0, `b3 = [0, -sin phi, cos phi]`: a positive roll about x).
/// The manoeuvre starts at rest at `start_time` and has three phases, with
/// `u` the phase's own time over its length and the septic smoothstep
/// `s(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7`, whose derivative
/// `s'(u) = 140 u^3 (1 - u)^3` has unit integral and vanishes with its
/// first two derivatives at both ends:
///
/// 1. **Climb** (`T_c`, default 0.5 s): `phi = 0`,
///    `f = g + (u_up / T_c) s'(u)`, so the vertical speed rises from 0 to
///    `u_up` along `u_up s(u)`.
/// 2. **Flip** (`T_f`, default 1 s): `phi = 2 pi s(u)`,
///    `f = g (1 + beta w(u))` with `w(u) = 64 u^3 (1 - u)^3 = (16/35) s'(u)`
///    (1 at mid-flip) and `beta` in (-1, 0] (default -0.7: the throttle cut
///    to 0.3 g while inverted, which shortens the fall).
/// 3. **Brake** (`T_c`): the climb's profile again, `phi = 0`, taking the
///    vertical speed from `-u_up` back to 0.
///
/// The flip changes the vertical speed by
/// `dv = g (int_0^T_f (1 + beta w) cos phi dt - T_f) = g T_f (I - 1)`,
/// `I = int_0^1 cos(2 pi s(u)) du = 0.48661`: the `beta` term vanishes
/// because `w` is proportional to `s'`, so `int w cos(2 pi s) du` is
/// `(16/35) int_0^1 cos(2 pi s) ds = 0`. The climb speed is
/// `u_up = -dv / 2 = g T_f (1 - I) / 2` (2.52 m/s for `T_f = 1 s`), so the
/// flip enters at `+u_up` and leaves at `-u_up`. Its vertical acceleration
/// is symmetric about mid-flip (`s(1 - u) = 1 - s(u)`), so it ends at the
/// altitude it started at, and the brake undoes the climb: the manoeuvre
/// ends at its start altitude, at rest, displaced sideways along `l` by the
/// flip's lateral drift (-0.35 m along y for the defaults). The specific
/// force peaks in the climb and brake at `g + (35/16) u_up / T_c` (2.12 g
/// for the defaults) and is least at mid-flip, `g (1 + beta)`, pointing
/// down. Position is continuous up to snap at every phase boundary.
///
/// # Analytic derivatives, quadrature position
///
/// Unlike the other trajectories of [`crate::trajectory`], position and velocity
/// have no closed form in the flip phase (they are integrals of
/// `f sin phi` and `f cos phi`). Acceleration, jerk and snap are exact:
///
/// ```text
/// jerk = f' b3 + f phi' b3'
/// snap = (f'' - f phi'^2) b3 + (2 f' phi' + f phi'') b3',   b3' = d b3 / d phi
/// ```
///
/// and velocity and position are Gauss-Legendre quadratures of the
/// acceleration from the flip's start `t_k`:
/// `v(t) = v_k + int_{t_k}^t a`, `p(t) = p_k + v_k (t - t_k) +
/// int_{t_k}^t (t - s) a(s) ds`, over [`QUADRATURE_CELLS`] equal cells of
/// 16 nodes each: a fixed 32 evaluations of `c` per sample, no table, no
/// state. The quadrature error is below 1e-13 m for the default shape (the
/// tests check it against 256 cells); it scales with `g T_f^2`. The climb
/// and brake phases are polynomial and exact, and the phase-start values
/// are computed once, by the same quadrature, when the trajectory is built.
///
/// # Example
///
/// ```
/// use nalgebra::Vector3;
/// use quad_control::trajectory::{Flip, FlipShape, Trajectory, TrajectoryError};
///
/// let f = Flip::new(Vector3::new(0.0, 0.0, 2.0), 1.0, FlipShape::default(), 9.81_f64)?;
/// // Upside down at mid-roll (t = 2 s), thrusting down at 0.3 g.
/// let r = f.sample(2.0)?;
/// assert!((r.acceleration.z + 1.3 * 9.81).abs() < 1e-12);
/// // At rest at the start altitude from t = 3 s, 0.35 m to the right.
/// let end = f.sample(3.0)?;
/// assert!((end.position.z - 2.0).abs() < 1e-12 && end.velocity.norm() == 0.0);
/// assert!((end.position.y + 0.3487).abs() < 1e-4);
/// assert_eq!(
///     Flip::new(Vector3::zeros(), 0.0, FlipShape { beta: -1.0, ..FlipShape::default() }, 9.81),
///     Err(TrajectoryError::OutOfRange { what: "beta must lie in (-1, 0]" })
/// );
/// # Ok::<(), TrajectoryError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flip<T> {
    start: Vector3<T>,
    start_time: T,
    shape: FlipShape<T>,
    gravity: T,
    /// `l = e x e3`, the direction of `b3` a quarter turn into the roll.
    lateral: Vector3<T>,
    /// The climb's vertical motion: rate `u_up`, ramp `T_c`.
    climb: PhaseRamp<T>,
    flip_start: Vector3<T>,
    brake_start: Vector3<T>,
}

impl<T: RealField + Copy> Flip<T> {
    /// A flip from rest at `start` (m) beginning at `start_time` (s, >= 0)
    /// under gravity `gravity` (m/s^2).
    ///
    /// # Errors
    /// As [`FlipShape::validate`]; [`TrajectoryError::NonFinite`] for the
    /// start, start time or gravity, or if the derived speeds overflow;
    /// [`TrajectoryError::OutOfRange`] for a negative start time and
    /// [`TrajectoryError::NonPositive`] for gravity.
    pub fn new(
        start: Vector3<T>,
        start_time: T,
        shape: FlipShape<T>,
        gravity: T,
    ) -> Result<Self, TrajectoryError> {
        let start = finite3(&start, "start")?;
        finite(start_time, "start time")?;
        if start_time < T::zero() {
            return Err(TrajectoryError::OutOfRange {
                what: "start time must be >= 0",
            });
        }
        shape.validate()?;
        let gravity = positive(gravity, "gravity")?;
        let (s, co) = sin_cos(shape.heading);
        let mut flip = Self {
            start,
            start_time,
            shape,
            gravity,
            lateral: Vector3::new(s, -co, T::zero()),
            climb: PhaseRamp {
                rate: T::zero(),
                ramp: shape.climb_time,
            },
            flip_start: start,
            brake_start: start,
        };
        let tf = shape.flip_time;
        let (dv, dp) = flip.integrals::<QUADRATURE_CELLS>(tf);
        let up = (gravity * tf - dv.z) * c::<T>(0.5);
        flip.climb = PhaseRamp::new(up, shape.climb_time, "climb speed")?;
        flip.flip_start = start + Vector3::z() * flip.climb.eval(shape.climb_time)[0];
        flip.brake_start =
            flip.flip_start + dp + Vector3::z() * (up * tf - gravity * tf * tf * c::<T>(0.5));
        let end = flip.end_position();
        let peak = flip.peak_specific_force();
        if !(finite3(&flip.brake_start, "").is_ok()
            && finite3(&end, "").is_ok()
            && peak.is_finite())
        {
            return Err(TrajectoryError::NonFinite {
                what: "flip parameters (the derived path overflows)",
            });
        }
        Ok(flip)
    }

    /// The shape.
    pub fn shape(&self) -> &FlipShape<T> {
        &self.shape
    }

    /// The hover point before the manoeuvre, m.
    pub fn start(&self) -> Vector3<T> {
        self.start
    }

    /// The hover point after it (the start moved sideways by the flip's
    /// drift), m.
    pub fn end_position(&self) -> Vector3<T> {
        self.brake_jet(self.shape.climb_time)[0]
    }

    /// `u_up`, the vertical speed at the start of the roll (and its
    /// opposite at the end), m/s.
    pub fn climb_speed(&self) -> T {
        self.climb.rate
    }

    /// The largest specific force along the path, `g + (35/16) u_up / T_c`
    /// (mid-climb and mid-brake), m/s^2.
    pub fn peak_specific_force(&self) -> T {
        self.gravity + c::<T>(35.0 / 16.0) * self.climb.rate / self.shape.climb_time
    }

    /// The least, `g (1 + beta)` (mid-flip, pointing down), m/s^2.
    pub fn least_specific_force(&self) -> T {
        self.gravity * (T::one() + self.shape.beta)
    }

    /// Roll angle and thrust magnitude (`phi`, `f`) with their first two
    /// time derivatives at time `sigma` into the roll phase.
    fn roll(&self, sigma: T) -> ([T; 3], [T; 3]) {
        let tf = self.shape.flip_time;
        let d = smoothstep(sigma / tf);
        let (tau, k) = (
            T::two_pi(),
            self.gravity * self.shape.beta * c(W_OVER_SPRIME),
        );
        let inv = T::one() / tf;
        (
            [tau * d[0], tau * d[1] * inv, tau * d[2] * inv * inv],
            [
                self.gravity + k * d[1],
                k * d[2] * inv,
                k * d[3] * inv * inv,
            ],
        )
    }

    /// `b3(phi)` and `d b3 / d phi`.
    fn axes(&self, phi: T) -> (Vector3<T>, Vector3<T>) {
        let (s, co) = sin_cos(phi);
        let up = Vector3::z();
        (up * co + self.lateral * s, self.lateral * co - up * s)
    }

    /// The specific force `c` at time `sigma` into the roll phase.
    fn specific_force(&self, sigma: T) -> Vector3<T> {
        let tf = self.shape.flip_time;
        let d = smoothstep(sigma / tf);
        let f = self.gravity * (T::one() + self.shape.beta * c::<T>(W_OVER_SPRIME) * d[1]);
        self.axes(T::two_pi() * d[0]).0 * f
    }

    /// `int_0^sigma c` and `int_0^sigma (sigma - s) c(s) ds` over `N`
    /// cells of 16-point Gauss-Legendre quadrature.
    fn integrals<const N: usize>(&self, sigma: T) -> (Vector3<T>, Vector3<T>) {
        let h = sigma / c(N as f64);
        let half = h * c::<T>(0.5);
        let (mut dv, mut dp) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..N {
            let mid = h * c::<T>(k as f64 + 0.5);
            for &(x, w) in GAUSS_16.iter() {
                let (x, w) = (half * c::<T>(x), half * c::<T>(w));
                for s in [mid - x, mid + x] {
                    let cs = self.specific_force(s);
                    dv += cs * w;
                    dp += cs * (w * (sigma - s));
                }
            }
        }
        (dv, dp)
    }

    /// The climb at time `tau` into the manoeuvre (rest for `tau < 0`).
    fn climb_jet(&self, tau: T) -> Jet<T> {
        let v = self.climb.eval(tau);
        let mut jet = rest(self.start);
        for (j, x) in jet.iter_mut().zip(v) {
            j.z += x;
        }
        jet
    }

    /// The roll at time `sigma` into its phase.
    fn roll_jet(&self, sigma: T) -> Jet<T> {
        let ([phi, phi1, phi2], [f, f1, f2]) = self.roll(sigma);
        let (b3, db3) = self.axes(phi);
        let (dv, dp) = self.integrals::<QUADRATURE_CELLS>(sigma);
        let (g, up) = (self.gravity, self.climb.rate);
        let e3 = Vector3::z();
        let two = c::<T>(2.0);
        [
            self.flip_start + dp + e3 * (up * sigma - g * sigma * sigma / two),
            dv + e3 * (up - g * sigma),
            b3 * f - e3 * g,
            b3 * f1 + db3 * (f * phi1),
            b3 * (f2 - f * phi1 * phi1) + db3 * (two * f1 * phi1 + f * phi2),
        ]
    }

    /// The brake at time `sigma` into its phase (rest at the end from
    /// `sigma = T_c` on).
    fn brake_jet(&self, sigma: T) -> Jet<T> {
        let up = self.climb.rate;
        let mut jet = rest(self.brake_start);
        let v = self.climb.eval(sigma);
        for (j, x) in jet.iter_mut().zip(v) {
            j.z += x;
        }
        jet[0].z -= up * sigma;
        jet[1].z -= up;
        jet
    }

    fn eval(&self, t: T) -> Reference<T> {
        let (tc, tf) = (self.shape.climb_time, self.shape.flip_time);
        let tau = t - self.start_time;
        let jet = if tau < tc {
            self.climb_jet(tau)
        } else if tau < tc + tf {
            self.roll_jet(tau - tc)
        } else {
            self.brake_jet((tau - tc - tf).min(tc))
        };
        to_reference(&jet, [self.shape.heading, T::zero(), T::zero()])
    }
}

impl<T: RealField + Copy> Trajectory<T> for Flip<T> {
    fn sample(&self, t: T) -> Result<Reference<T>, TrajectoryError> {
        checked(t, |t| self.eval(t))
    }

    /// The start time plus `2 T_c + T_f`.
    fn duration(&self) -> Option<T> {
        let s = &self.shape;
        Some(self.start_time + s.climb_time + s.climb_time + s.flip_time)
    }

    fn name(&self) -> &'static str {
        "flip"
    }
}

#[cfg(test)]
mod tests;
