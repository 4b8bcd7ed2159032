//! One rotor: where it sits, which way it spins, and its coefficients.

use crate::scalar::Real;
use nalgebra::Vector3;

/// Spin direction of a rotor seen from above (looking down the body -z axis).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spin {
    /// Counter-clockwise: angular velocity along body +z; its drag reaction
    /// torque on the body points along -z.
    Ccw,
    /// Clockwise: angular velocity along body -z; reaction torque along +z.
    Cw,
}

impl Spin {
    /// `+1` for [`Spin::Ccw`], `-1` for [`Spin::Cw`]: the sign of the rotor's
    /// angular momentum along body z.
    #[inline]
    pub fn sign<T: Real>(self) -> T {
        match self {
            Spin::Ccw => T::one(),
            Spin::Cw => -T::one(),
        }
    }
}

/// A rotor and its motor.
///
/// Thrust `F = k_thrust sign(w) w^2` along body +z and a drag reaction torque
/// `-spin k_torque sign(w) w^2` about body z (thesis eq. 11; Belkheiri eq. 2;
/// Beniak eq. 9). Speeds are in rad/s and are magnitudes: the spin direction
/// is data, so a command never needs a sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotor<T> {
    /// Rotor hub position from the geometric centre, body frame, m.
    pub position: Vector3<T>,
    /// Spin direction.
    pub spin: Spin,
    /// Thrust coefficient, N s^2.
    pub k_thrust: T,
    /// Drag-torque coefficient, N m s^2.
    pub k_torque: T,
    /// Lowest commandable speed, rad/s.
    pub speed_min: T,
    /// Highest commandable speed, rad/s.
    pub speed_max: T,
    /// Rotor plus motor inertia about the spin axis, kg m^2 (gyroscopic term).
    pub inertia: T,
    /// First-order motor time constant, s; `None` means speeds follow the
    /// command instantly.
    pub time_constant: Option<T>,
}

impl<T: Real> Rotor<T> {
    /// Angular momentum of the spinning rotor along body z at speed `w`.
    #[inline]
    pub fn momentum(&self, w: T) -> T {
        self.spin.sign::<T>() * self.inertia * w
    }
}
