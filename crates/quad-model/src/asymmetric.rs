//! The asymmetric airframe of Beniak and Gudzenko (2016): mass, centre of
//! mass and inertia tensor from the component table (their Tables 1 and 2).
//!
//! One arm is shifted along itself and rotated by `alpha` relative to the
//! other; `l_1 + l_2 = 2 l`, `l_s` is the hub inset from the arm's end.
//!
//! Where the code departs from the paper, and why:
//! - Table 2 gives the first arm's tensor without the parallel-axis term for
//!   its height `z_3 = (h_1 + h_3)/2`, while every other offset element gets
//!   one. We add it (a physical tensor about the geometric centre needs it).
//! - Table 2's product of inertia for the rotated second arm is
//!   `+M_3/24 (4 l^2 - Dl^2) sin 2 alpha`; with the tensor convention of the
//!   rest of the table (`-M x y` off the diagonal) rotating a box gives
//!   `-M_3/24 (4 l^2 - Dl^2) sin 2 alpha`. We rotate the box's principal
//!   tensor, which yields the latter.
//! - The text transfers the tensor to the centre of mass with
//!   `I = I_g + M (...)`; the parallel-axis theorem *subtracts* when moving
//!   to the centre of mass: `I = I_g - M (|c|^2 1 - c c')`.

use crate::error::{Field, ModelError};
use crate::params::Airframe;
use crate::rotor::{Rotor, Spin};
use crate::scalar::{all_finite, c, sin_cos, to_f64, Real};
use crate::Aero;
use nalgebra::{Matrix3, Vector3};

/// Beniak and Gudzenko's component table: dimensions in m, masses in kg,
/// motor inertias in kg m^2, `alpha` in rad.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)]
pub struct BeniakGeometry<T> {
    /// Platform length and width (`a`, `b`) and thickness `h_1`.
    pub a: T,
    pub b: T,
    pub h1: T,
    /// Equipment unit length, width (`c`, `d`) and thickness `h_2`.
    pub c: T,
    pub d: T,
    pub h2: T,
    /// Half arm length `l`, first-arm shift `l_1` (so `l_2 = 2 l - l_1`),
    /// hub inset `l_s`, arm width `Dl`, arm thickness `h_3`.
    pub l: T,
    pub l1: T,
    pub ls: T,
    pub dl: T,
    pub h3: T,
    /// Motor radius `r` and height `h_5`.
    pub r: T,
    pub h5: T,
    /// Angle between the arms.
    pub alpha: T,
    /// Masses: platform `M_1`, unit `M_2`, each arm `M_3`, each motor `M_5`.
    pub m1: T,
    pub m2: T,
    pub m3: T,
    pub m5: T,
    /// Motor inertia about its principal axes: `A_m` (transverse), `C_m` (spin).
    pub am: T,
    pub cm: T,
}

/// Mass properties of an airframe about its centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties<T> {
    /// Total mass, kg.
    pub mass: T,
    /// Centre of mass from the geometric centre, m.
    pub com: Vector3<T>,
    /// Inertia tensor about the geometric centre, kg m^2.
    pub inertia_geometric: Matrix3<T>,
    /// Inertia tensor about the centre of mass, kg m^2.
    pub inertia: Matrix3<T>,
}

impl<T: Real> BeniakGeometry<T> {
    /// The parameters of section 4 (AR.Drone 1.0 based): `a = b = 0.2`,
    /// `c = d = 0.1`, `l = 0.3`, `l_1 = 0.33`, `l_s = 0.03`, `Dl = 0.1`,
    /// `r = 0.05`, `h_1 = 0.02`, `h_2 = 0.05`, `h_3 = 0.02`, `h_5 = 0.02`,
    /// `alpha = 75 deg`, `M_1 = 0.2`, `M_2 = 0.1`, `M_3 = 0.1`, `M_5 = 0.05`,
    /// `A_m = 0.005`, `C_m = 0.001`.
    pub fn published() -> Self {
        Self {
            a: c(0.2),
            b: c(0.2),
            h1: c(0.02),
            c: c(0.1),
            d: c(0.1),
            h2: c(0.05),
            l: c(0.3),
            l1: c(0.33),
            ls: c(0.03),
            dl: c(0.1),
            h3: c(0.02),
            r: c(0.05),
            h5: c(0.02),
            alpha: c(75.0_f64.to_radians()),
            m1: c(0.2),
            m2: c(0.1),
            m3: c(0.1),
            m5: c(0.05),
            am: c(0.005),
            cm: c(0.001),
        }
    }

    /// `l_2 = 2 l - l_1`.
    pub fn l2(&self) -> T {
        c::<T>(2.0) * self.l - self.l1
    }

    fn check(&self) -> Result<(), ModelError> {
        let named = [
            (self.a, "a"),
            (self.b, "b"),
            (self.h1, "h1"),
            (self.c, "c"),
            (self.d, "d"),
            (self.h2, "h2"),
            (self.l, "l"),
            (self.l1, "l1"),
            (self.ls, "ls"),
            (self.dl, "dl"),
            (self.h3, "h3"),
            (self.r, "r"),
            (self.h5, "h5"),
            (self.m1, "M1"),
            (self.m2, "M2"),
            (self.m3, "M3"),
            (self.m5, "M5"),
            (self.am, "Am"),
            (self.cm, "Cm"),
        ];
        for (v, name) in named {
            if !v.is_finite() {
                return Err(ModelError::NonFinite {
                    field: Field::Geometry(name),
                });
            }
            if v < T::zero() {
                return Err(ModelError::Negative {
                    field: Field::Geometry(name),
                    value: to_f64(v),
                });
            }
        }
        if !self.alpha.is_finite() {
            return Err(ModelError::NonFinite {
                field: Field::Geometry("alpha"),
            });
        }
        let s = self.alpha.sin();
        if s.abs() < c(1e-3) {
            return Err(ModelError::Geometry {
                reason: "the arms are parallel (sin alpha = 0)",
            });
        }
        if !(self.ls < self.l && self.ls < self.l1 && self.ls < self.l2()) {
            return Err(ModelError::Geometry {
                reason: "hub inset l_s must be shorter than l, l_1 and l_2 = 2 l - l_1",
            });
        }
        Ok(())
    }

    /// Hub height above the platform centre, `h* = (h_1 + 2 h_3 + h_5) / 2`.
    fn hub_height(&self) -> T {
        c::<T>(0.5) * (self.h1 + c::<T>(2.0) * self.h3 + self.h5)
    }

    /// Rotor hub positions from the geometric centre in the paper's
    /// numbering (Table 1, motors 1 to 4 = elements 5 to 8).
    pub fn rotor_positions(&self) -> [Vector3<T>; 4] {
        let (sa, ca) = sin_cos(self.alpha);
        let h = self.hub_height();
        let e1 = self.l - self.ls;
        let e3 = self.l2() - self.ls;
        let e4 = self.l1 - self.ls;
        [
            Vector3::new(e1, T::zero(), h),
            Vector3::new(-e1, T::zero(), h),
            Vector3::new(-e3 * ca, -e3 * sa, h),
            Vector3::new(e4 * ca, e4 * sa, h),
        ]
    }

    /// Mass, centre of mass and inertia tensor from Tables 1 and 2 (with
    /// the corrections listed in the module documentation).
    ///
    /// Fails on a negative or non-finite entry, parallel arms, a hub inset
    /// longer than an arm, a zero total mass, and numbers so large that the
    /// moments overflow.
    pub fn mass_properties(&self) -> Result<MassProperties<T>, ModelError> {
        self.check()?;
        let half = c::<T>(0.5);
        let twelfth = T::one() / c(12.0);
        let (sa, ca) = sin_cos(self.alpha);
        let z2 = -(self.h1 + self.h2) * half;
        let z3 = (self.h1 + self.h3) * half;
        let shift = (self.l1 - self.l2()) * half;
        let box_inertia = |m: T, x: T, y: T, z: T| {
            Matrix3::from_diagonal(&Vector3::new(
                m * twelfth * (y * y + z * z),
                m * twelfth * (x * x + z * z),
                m * twelfth * (x * x + y * y),
            ))
        };
        let two_l = c::<T>(2.0) * self.l;
        let rot = Matrix3::new(
            ca,
            -sa,
            T::zero(),
            sa,
            ca,
            T::zero(),
            T::zero(),
            T::zero(),
            T::one(),
        );
        let motor = Matrix3::from_diagonal(&Vector3::new(self.am, self.am, self.cm));
        let hubs = self.rotor_positions();
        // (mass, centre, tensor about own centre in body axes)
        let parts: [(T, Vector3<T>, Matrix3<T>); 8] = [
            (
                self.m1,
                Vector3::zeros(),
                box_inertia(self.m1, self.a, self.b, self.h1),
            ),
            (
                self.m2,
                Vector3::new(T::zero(), T::zero(), z2),
                box_inertia(self.m2, self.c, self.d, self.h2),
            ),
            (
                self.m3,
                Vector3::new(T::zero(), T::zero(), z3),
                box_inertia(self.m3, two_l, self.dl, self.h3),
            ),
            (
                self.m3,
                Vector3::new(shift * ca, shift * sa, z3),
                rot * box_inertia(self.m3, two_l, self.dl, self.h3) * rot.transpose(),
            ),
            (self.m5, hubs[0], motor),
            (self.m5, hubs[1], motor),
            (self.m5, hubs[2], motor),
            (self.m5, hubs[3], motor),
        ];
        let mass = parts.iter().fold(T::zero(), |s, p| s + p.0);
        if !(mass > T::zero()) {
            return Err(ModelError::NotPositive {
                field: Field::Mass,
                value: to_f64(mass),
            });
        }
        let com = parts.iter().fold(Vector3::zeros(), |s, p| s + p.1 * p.0) / mass;
        let inertia_geometric = parts
            .iter()
            .fold(Matrix3::zeros(), |s, p| s + p.2 + steiner(p.0, &p.1));
        let inertia = inertia_geometric - steiner(mass, &com);
        // Finite but huge dimensions or masses (1e200 m) overflow the
        // second moments; say so instead of returning infinities.
        if !(mass.is_finite()
            && all_finite(&com)
            && all_finite(&inertia_geometric)
            && all_finite(&inertia))
        {
            return Err(ModelError::Geometry {
                reason: "dimensions or masses so large that the mass properties overflow",
            });
        }
        Ok(MassProperties {
            mass,
            com,
            inertia_geometric,
            inertia,
        })
    }

    /// The airframe with the given rotor coefficients. Numbering and spin
    /// follow eq. 9: yaw torque `k_1 (-w_1^2 - w_2^2 + w_3^2 + w_4^2)`, so
    /// rotors 1 and 2 (the first arm) spin counter-clockwise and 3 and 4
    /// clockwise. Gravity 9.81 and no drag; the presets override both.
    pub fn airframe(
        &self,
        k_thrust: T,
        k_torque: T,
        speed_min: T,
        speed_max: T,
        rotor_inertia: T,
    ) -> Result<Airframe<T>, ModelError> {
        let mp = self.mass_properties()?;
        let hubs = self.rotor_positions();
        let spins = [Spin::Ccw, Spin::Ccw, Spin::Cw, Spin::Cw];
        let rotor = |i: usize| Rotor {
            position: hubs[i],
            spin: spins[i],
            k_thrust,
            k_torque,
            speed_min,
            speed_max,
            inertia: rotor_inertia,
            time_constant: None,
        };
        Ok(Airframe {
            mass: mp.mass,
            inertia: mp.inertia,
            com: mp.com,
            gravity: c(9.81),
            rotors: [rotor(0), rotor(1), rotor(2), rotor(3)],
            aero: Aero::none(),
        })
    }
}

/// Parallel-axis term `m (|p|^2 1 - p p')`.
fn steiner<T: Real>(m: T, p: &Vector3<T>) -> Matrix3<T> {
    (Matrix3::identity() * p.norm_squared() - p * p.transpose()) * m
}
