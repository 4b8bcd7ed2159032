//! Reference trajectories: time -> [`Reference`].
//!
//! Every trajectory is analytic: velocity, acceleration, jerk and snap (and
//! yaw rate and yaw acceleration) are closed-form derivatives of the position
//! (and yaw), never finite differences, so a flatness-based or inverse-dynamics
//! controller gets exact feed-forward terms. The one exception is the roll of
//! a [`Flip`], whose position and velocity have no closed form: there the
//! acceleration, jerk and snap are closed-form and the velocity and position
//! are fixed-size Gauss-Legendre quadratures of that acceleration (error
//! below 1e-13 m, see [`Flip`]).
//!
//! # Contract of [`Trajectory::sample`]
//!
//! - t is in seconds from the trajectory's start. For t < 0 every trajectory
//!   rests at its initial point (all derivatives zero); after
//!   [`Trajectory::duration`] (if `Some`) it rests at its final point.
//! - A NaN or infinite t is refused with [`TrajectoryError::NonFiniteTime`],
//!   and a sample that overflowed (absurd but finite parameters) with
//!   [`TrajectoryError::NonFiniteOutput`]: a non-finite number never leaves
//!   silently. Bad parameters are refused when the trajectory is built.
//! - Sampling is O(K) for a K-entry schedule and O(1) otherwise, with no
//!   allocation and no state.
//!
//! # Shapes and their sources
//!
//! - [`Setpoint`], [`StepSchedule`]: piecewise-constant hover references.
//! - [`MinJerkWaypoints`]: rest-to-rest minimum-jerk quintics
//!   p = p_i + (p_{i+1} - p_i)(10u^3 - 15u^4 + 6u^5), u = (t - t_i) / (t_{i+1} - t_i)
//!   (Flash and Hogan 1985).
//! - [`Circle`]: p = c + r (cos phi e1 + sin phi e2), phi = phi0 +/- theta(t).
//! - [`Lemniscate`] (Gerono): p = c + a cos phi e1 + b sin 2phi e2.
//! - Both are Lissajous figures p = c + A cos(k1 phi) e1 + B sin(k2 phi) e2
//!   (frequency multiples 1 : 1 and 1 : 2) and share one implementation.
//! - Circle and lemniscate can ramp their phase rate up from rest along the
//!   septic smoothstep b(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7, which keeps
//!   position continuous up to snap.
//! - [`Flip`]: a 360-degree roll from hover back to hover; its specific force
//!   c = a + g e3 = f (cos phi e3 + sin phi l) turns once about the roll axis
//!   along phi = 2 pi b(u), between a climb and a brake that leave the
//!   altitude unchanged (Mellinger and Kumar 2011: the thrust axis is the
//!   direction of c).
//! - Presets ([`presets`]): the tracking task of Belkheiri et al., section V
//!   ([`belkheiri_steps`], [`belkheiri_smooth`]), and the three-stage "circle"
//!   and "eight-shaped" trajectories of Beniak and Gudzenko 2016, eq. (22)-(25),
//!   as published ([`beniak_circle`], [`beniak_eight`]: velocity jumps at
//!   t = 0.1 s and at t_s = 5/pi + 0.1 s) and smoothed
//!   ([`beniak_circle_smooth`], [`beniak_eight_smooth`]: continuous up to
//!   jerk, within 0.02 m and 0.06 m of the published path). The equations,
//!   the discontinuities and the smoothing are spelt out in [`presets`].
//!
//! # Example
//!
//! ```
//! use nalgebra::Vector3;
//! use quad_control::trajectory::{
//!     beniak_circle, beniak_circle_smooth, Beniak, Circle, Plane, Trajectory, TrajectoryError,
//! };
//!
//! // Beniak's circle as printed: the climb at pi/5 m/s meets the lap at
//! // 2 pi/5 m/s at t_s, a velocity jump that the smoothed variant removes.
//! let ts = Beniak::<f64>::switch_time();
//! let published = beniak_circle::<f64>();
//! let before = published.sample(ts - 1e-6)?.velocity.z;
//! let after = published.sample(ts)?.velocity.z;
//! assert!((after - 2.0 * before).abs() < 1e-9);
//!
//! let smooth = beniak_circle_smooth::<f64>();
//! let jump = smooth.sample(ts + 1e-6)?.velocity - smooth.sample(ts - 1e-6)?.velocity;
//! assert!(jump.norm() < 1e-4);
//!
//! // A horizontal 2 m circle at 1 m altitude, 0.5 rad/s, ramped up over 3 s.
//! let c = Circle::new(Vector3::new(0.0, 0.0, 1.0), 2.0, 0.5, Plane::XY)?.with_ramp(3.0)?;
//! let r = c.sample(10.0)?;
//! let speed: f64 = r.velocity.norm();
//! assert!((speed - 1.0).abs() < 1e-12);
//!
//! // Bad input is refused with a typed error.
//! assert_eq!(
//!     Circle::new(Vector3::zeros(), -1.0_f32, 0.5, Plane::XY),
//!     Err(TrajectoryError::NonPositive { what: "radius" })
//! );
//! assert_eq!(c.sample(f64::NAN), Err(TrajectoryError::NonFiniteTime));
//! # Ok::<(), TrajectoryError>(())
//! ```

use nalgebra::RealField;

use crate::reference::Reference;

mod circle;
mod error;
mod flip;
mod lemniscate;
mod lissajous;
mod min_jerk;
pub mod presets;
mod profile;
mod setpoint;
#[cfg(test)]
mod testing;
mod waypoint;

pub use circle::Circle;
pub use error::TrajectoryError;
pub use flip::{Flip, FlipShape, QUADRATURE_CELLS};
pub use lemniscate::Lemniscate;
pub use lissajous::Plane;
pub use min_jerk::MinJerkWaypoints;
pub use presets::{
    belkheiri_initial_position, belkheiri_smooth, belkheiri_steps, beniak_circle,
    beniak_circle_smooth, beniak_eight, beniak_eight_smooth, Beniak, BeniakShape, BeniakSmoothing,
};
pub use setpoint::{Setpoint, StepSchedule};
pub use waypoint::Waypoint;

/// A desired motion: time -> reference sample.
///
/// See the [module documentation](self) for the sampling contract.
pub trait Trajectory<T: RealField + Copy> {
    /// The reference at time `t` (s).
    ///
    /// # Errors
    /// [`TrajectoryError::NonFiniteTime`] for a NaN or infinite `t`,
    /// [`TrajectoryError::NonFiniteOutput`] if the sample overflowed.
    fn sample(&self, t: T) -> Result<Reference<T>, TrajectoryError>;

    /// `Some(t_end)` if the reference is at rest from `t_end` on (the natural
    /// length of a run), `None` if it moves forever (periodic shapes).
    fn duration(&self) -> Option<T>;

    /// A short human-readable name for logs and plots.
    fn name(&self) -> &'static str {
        "trajectory"
    }
}

impl<T: RealField + Copy, Tr: Trajectory<T> + ?Sized> Trajectory<T> for &Tr {
    fn sample(&self, t: T) -> Result<Reference<T>, TrajectoryError> {
        (**self).sample(t)
    }

    fn duration(&self) -> Option<T> {
        (**self).duration()
    }

    fn name(&self) -> &'static str {
        (**self).name()
    }
}
