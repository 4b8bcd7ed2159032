//! The rigid-body state, the wrench and the external disturbance.

use crate::scalar::{all_finite, Real};
use nalgebra::{SVector, Vector3, Vector4};

/// The rigid-body state in the order of the thesis, eq. 38:
/// `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`.
///
/// Position and velocity are of the centre of mass in the world frame (z up);
/// `euler` holds roll `phi`, pitch `theta`, yaw `psi` (Z-Y-X, `R = Rz Ry Rx`);
/// `rates` holds the body angular rates `p, q, r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<T> {
    /// Centre-of-mass position, world frame, m.
    pub position: Vector3<T>,
    /// Centre-of-mass velocity, world frame, m/s.
    pub velocity: Vector3<T>,
    /// Euler angles `[phi, theta, psi]`, rad.
    pub euler: Vector3<T>,
    /// Body angular rates `[p, q, r]`, rad/s.
    pub rates: Vector3<T>,
}

impl<T: Real> Default for State<T> {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            euler: Vector3::zeros(),
            rates: Vector3::zeros(),
        }
    }
}

impl<T: Real> State<T> {
    /// At rest at `position` with yaw `psi`.
    pub fn at_rest(position: Vector3<T>, psi: T) -> Self {
        Self {
            position,
            euler: Vector3::new(T::zero(), T::zero(), psi),
            ..Self::default()
        }
    }

    /// The state as the 12-vector of eq. 38.
    #[inline]
    pub fn to_vector(&self) -> SVector<T, 12> {
        let mut v = SVector::<T, 12>::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&self.position);
        v.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        v.fixed_rows_mut::<3>(6).copy_from(&self.euler);
        v.fixed_rows_mut::<3>(9).copy_from(&self.rates);
        v
    }

    /// The state from the 12-vector of eq. 38.
    #[inline]
    pub fn from_vector(v: &SVector<T, 12>) -> Self {
        Self {
            position: v.fixed_rows::<3>(0).into_owned(),
            velocity: v.fixed_rows::<3>(3).into_owned(),
            euler: v.fixed_rows::<3>(6).into_owned(),
            rates: v.fixed_rows::<3>(9).into_owned(),
        }
    }

    /// Roll angle `phi`, rad.
    #[inline]
    pub fn roll(&self) -> T {
        self.euler[0]
    }
    /// Pitch angle `theta`, rad.
    #[inline]
    pub fn pitch(&self) -> T {
        self.euler[1]
    }
    /// Yaw angle `psi`, rad.
    #[inline]
    pub fn yaw(&self) -> T {
        self.euler[2]
    }

    /// `true` when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.position)
            && all_finite(&self.velocity)
            && all_finite(&self.euler)
            && all_finite(&self.rates)
    }

    /// Tilt of the body z axis from the world z axis, `acos(cos phi cos theta)`, rad.
    pub fn tilt(&self) -> T {
        let ct = (self.euler[0].cos() * self.euler[1].cos()).clamp(-T::one(), T::one());
        ct.acos()
    }
}

impl<T: Real> From<SVector<T, 12>> for State<T> {
    fn from(v: SVector<T, 12>) -> Self {
        Self::from_vector(&v)
    }
}

impl<T: Real> From<State<T>> for SVector<T, 12> {
    fn from(s: State<T>) -> Self {
        s.to_vector()
    }
}

/// A wrench `[T, tau_x, tau_y, tau_z]`: total thrust along body z (N) and the
/// torque about the centre of mass in the body frame (N m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench<T> {
    /// Total thrust along body z, N.
    pub thrust: T,
    /// Torque about the centre of mass, body frame, N m.
    pub torque: Vector3<T>,
}

impl<T: Real> Wrench<T> {
    /// A wrench from thrust and torque components.
    pub fn new(thrust: T, tx: T, ty: T, tz: T) -> Self {
        Self {
            thrust,
            torque: Vector3::new(tx, ty, tz),
        }
    }
    /// As `[T, tau_x, tau_y, tau_z]`.
    #[inline]
    pub fn to_vector(&self) -> Vector4<T> {
        Vector4::new(self.thrust, self.torque[0], self.torque[1], self.torque[2])
    }
    /// From `[T, tau_x, tau_y, tau_z]`.
    #[inline]
    pub fn from_vector(v: &Vector4<T>) -> Self {
        Self::new(v[0], v[1], v[2], v[3])
    }
    /// `true` when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        self.thrust.is_finite() && all_finite(&self.torque)
    }
}

impl<T: Real> Default for Wrench<T> {
    fn default() -> Self {
        Self::new(T::zero(), T::zero(), T::zero(), T::zero())
    }
}

/// External influences on the plant.
///
/// Drag acts on the velocity relative to the air, `v - wind`, so a constant
/// wind is a disturbance the drag terms turn into a force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbance<T> {
    /// External force on the centre of mass, world frame, N.
    pub force: Vector3<T>,
    /// External torque about the centre of mass, body frame, N m.
    pub torque: Vector3<T>,
    /// Wind velocity, world frame, m/s.
    pub wind: Vector3<T>,
}

impl<T: Real> Disturbance<T> {
    /// No disturbance.
    pub fn none() -> Self {
        Self {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            wind: Vector3::zeros(),
        }
    }
    /// `true` when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.force) && all_finite(&self.torque) && all_finite(&self.wind)
    }
}

impl<T: Real> Default for Disturbance<T> {
    fn default() -> Self {
        Self::none()
    }
}
