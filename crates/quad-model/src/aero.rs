//! Aerodynamic coefficients of the drag terms.

use crate::scalar::{c, Real};
use nalgebra::{Matrix3, Vector3};

/// The drag terms of the thesis (eq. 12-15) and of Beniak and Gudzenko
/// (eq. 7). Every coefficient may be zero, which switches its term off.
///
/// With `v` the velocity of the centre of mass relative to the air in the
/// world frame, `T` the total thrust and `R` the attitude, the force is
///
/// ```text
/// F = -T R (A_flap + A_ind) R' v  -  1/2 rho C_drag S |v| v  -  S_q (.) sign(v) v^2
/// A_flap = [[c_a, -c_b, 0], [c_b, c_a, 0], [0, 0, 0]]      (eq. 13)
/// A_ind  = diag(c_dx, c_dy, 0)                              (eq. 14)
/// ```
///
/// Eq. 12 writes `-T A_flap v` with `v` in the body frame; eq. 17 writes the
/// world-frame form used here. The last term is Beniak's per-axis quadratic
/// resistance in world axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aero<T> {
    /// Longitudinal blade-flapping coefficient `c_a`, s/m.
    pub c_a: T,
    /// Lateral blade-flapping coefficient `c_b`, s/m.
    pub c_b: T,
    /// Induced-drag coefficient along body x, `c_dx`, s/m.
    pub c_dx: T,
    /// Induced-drag coefficient along body y, `c_dy`, s/m.
    pub c_dy: T,
    /// Air density `rho`, kg/m^3.
    pub rho: T,
    /// Parasitic drag coefficient `C_drag` (dimensionless).
    pub c_drag: T,
    /// Reference area `S` for parasitic drag, m^2.
    pub area: T,
    /// Beniak's per-axis quadratic resistance `S_x, S_y, S_z`, kg/m.
    pub quadratic: Vector3<T>,
}

impl<T: Real> Aero<T> {
    /// No drag at all.
    pub fn none() -> Self {
        Self {
            c_a: T::zero(),
            c_b: T::zero(),
            c_dx: T::zero(),
            c_dy: T::zero(),
            rho: T::zero(),
            c_drag: T::zero(),
            area: T::zero(),
            quadratic: Vector3::zeros(),
        }
    }

    /// Beniak and Gudzenko's resistance `S = (0.0024, 0.0072, 0.0072)` kg/m
    /// (section 4), nothing else.
    pub fn beniak2016() -> Self {
        Self {
            quadratic: Vector3::new(c(0.0024), c(0.0072), c(0.0072)),
            ..Self::none()
        }
    }

    /// Representative values for a 1 kg, 0.5 m quadrotor with every thesis term on.
    ///
    /// The thesis gives the drag terms but no numbers, so these are ours:
    /// - rotor drag (flapping plus induced) `c_a + c_dx = 0.04 s/m`, split evenly,
    ///   `c_b = 0.004 s/m`: at hover thrust of a 1 kg vehicle this is a linear
    ///   drag of `g * 0.04 = 0.39 1/s` per unit mass, the order identified for
    ///   small quadrotors in the rotor-drag literature (Faessler, Franchi and
    ///   Scaramuzza, "Differential flatness of quadrotor dynamics subject to
    ///   rotor drag", IEEE RA-L 2018, report coefficients of a few tenths of 1/s);
    /// - `rho = 1.225 kg/m^3` (ISA sea level), `C_drag = 1.0` (a bluff body;
    ///   Hoerner, "Fluid-Dynamic Drag", gives about 1 for flat plates and
    ///   blocks), `S = 0.03 m^2` (frame and battery seen edge-on).
    pub fn thesis_typical() -> Self {
        Self {
            c_a: c(0.02),
            c_b: c(0.004),
            c_dx: c(0.02),
            c_dy: c(0.02),
            rho: c(1.225),
            c_drag: c(1.0),
            area: c(0.03),
            quadratic: Vector3::zeros(),
        }
    }

    /// `A_flap + A_ind` (thesis eq. 13-14), body frame.
    #[inline]
    pub fn rotor_drag_matrix(&self) -> Matrix3<T> {
        let z = T::zero();
        Matrix3::new(
            self.c_a + self.c_dx,
            -self.c_b,
            z,
            self.c_b,
            self.c_a + self.c_dy,
            z,
            z,
            z,
            z,
        )
    }

    /// `1/2 rho C_drag S`, the parasitic-drag gain of eq. 15, kg/m.
    #[inline]
    pub fn parasitic_gain(&self) -> T {
        c::<T>(0.5) * self.rho * self.c_drag * self.area
    }

    /// `true` when every term is zero.
    pub fn is_zero(&self) -> bool {
        self.rotor_drag_matrix().iter().all(|&x| x == T::zero())
            && self.parasitic_gain() == T::zero()
            && self.quadratic.iter().all(|&x| x == T::zero())
    }
}

impl<T: Real> Default for Aero<T> {
    fn default() -> Self {
        Self::none()
    }
}
