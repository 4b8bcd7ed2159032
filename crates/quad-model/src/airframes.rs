//! Airframe presets and symmetric constructors. Each paper's rotor numbering
//! and torque signs are kept as data here; nothing downstream special-cases
//! a paper.

use crate::aero::Aero;
use crate::asymmetric::BeniakGeometry;
use crate::error::ModelError;
use crate::params::{Airframe, Params};
use crate::rotor::{Rotor, Spin};
use crate::scalar::{c, Real};
use nalgebra::{Matrix3, Vector3};

/// Coefficients and limits shared by the four rotors of a symmetric frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorSpec<T> {
    /// Thrust coefficient, N s^2.
    pub k_thrust: T,
    /// Drag-torque coefficient, N m s^2.
    pub k_torque: T,
    /// Lowest speed, rad/s.
    pub speed_min: T,
    /// Highest speed, rad/s.
    pub speed_max: T,
    /// Rotor plus motor inertia, kg m^2.
    pub inertia: T,
    /// Optional first-order motor time constant, s.
    pub time_constant: Option<T>,
}

impl<T: Real> RotorSpec<T> {
    fn at(&self, x: T, y: T, spin: Spin) -> Rotor<T> {
        Rotor {
            position: Vector3::new(x, y, T::zero()),
            spin,
            k_thrust: self.k_thrust,
            k_torque: self.k_torque,
            speed_min: self.speed_min,
            speed_max: self.speed_max,
            inertia: self.inertia,
            time_constant: self.time_constant,
        }
    }
}

impl<T: Real> Airframe<T> {
    /// A symmetric "+" frame with arm length `arm` and diagonal inertia.
    ///
    /// Numbering: 1 front (+x), 2 right (-y), 3 rear (-x), 4 left (+y);
    /// 1 and 3 spin counter-clockwise, 2 and 4 clockwise. This is the layout
    /// of Belkheiri eq. 25 in our z-up frame (roll torque `l b (w4^2 - w2^2)`,
    /// pitch torque `l b (w3^2 - w1^2)`, yaw `d (-w1^2 + w2^2 - w3^2 + w4^2)`).
    pub fn symmetric_plus(mass: T, inertia: Vector3<T>, arm: T, rotor: RotorSpec<T>) -> Self {
        let z = T::zero();
        Self {
            mass,
            inertia: Matrix3::from_diagonal(&inertia),
            com: Vector3::zeros(),
            gravity: c(9.81),
            rotors: [
                rotor.at(arm, z, Spin::Ccw),
                rotor.at(z, -arm, Spin::Cw),
                rotor.at(-arm, z, Spin::Ccw),
                rotor.at(z, arm, Spin::Cw),
            ],
            aero: Aero::none(),
        }
    }

    /// A symmetric "x" frame with arm length `arm` (hub to centre).
    ///
    /// Numbering follows PX4's "quadrotor x" geometry: 1 front-right (CCW),
    /// 2 rear-left (CCW), 3 front-left (CW), 4 rear-right (CW).
    pub fn symmetric_x(mass: T, inertia: Vector3<T>, arm: T, rotor: RotorSpec<T>) -> Self {
        let a = arm * c::<T>(core::f64::consts::FRAC_1_SQRT_2);
        Self {
            mass,
            inertia: Matrix3::from_diagonal(&inertia),
            com: Vector3::zeros(),
            gravity: c(9.81),
            rotors: [
                rotor.at(a, -a, Spin::Ccw),
                rotor.at(-a, a, Spin::Ccw),
                rotor.at(a, a, Spin::Cw),
                rotor.at(-a, -a, Spin::Cw),
            ],
            aero: Aero::none(),
        }
    }
}

impl<T: Real> Params<T> {
    /// Belkheiri, Rabhi, El Hajjaji and Pégard, Table I: `m = 1 kg`,
    /// `Ix = Iy = 8.1e-3`, `Iz = 14.2e-3 kg m^2`, `b = 54.2e-6`,
    /// `d = 4.1e-6`, `l = 0.24 m`, "+" layout of eq. 25
    /// (see [`Airframe::symmetric_plus`]).
    ///
    /// The paper states no gravity, speed limits or rotor inertia. Ours:
    /// `g = 9.81`, speeds `0..=400 rad/s` (hover at 212.7 rad/s, so up to
    /// 3.5 m g of thrust), and rotor inertia `J_r = 6e-5 kg m^2`, the value
    /// of Bouabdallah's OS4 (Bouabdallah, "Design and control of quadrotors
    /// with application to autonomous flying", EPFL thesis 2007), the
    /// paper's reference \[1\]. Eq. 4 and eq. 25 of the paper disagree on the
    /// pitch and yaw signs; we follow eq. 25, the one that produces rotor
    /// speeds.
    pub fn belkheiri2012() -> Self {
        let frame = Airframe::symmetric_plus(
            c(1.0),
            Vector3::new(c(8.1e-3), c(8.1e-3), c(14.2e-3)),
            c(0.24),
            RotorSpec {
                k_thrust: c(54.2e-6),
                k_torque: c(4.1e-6),
                speed_min: T::zero(),
                speed_max: c(400.0),
                inertia: c(6e-5),
                time_constant: None,
            },
        );
        Self::preset("belkheiri2012", Ok(frame))
    }

    /// The Belkheiri airframe with [`Aero::thesis_typical`] drag: the
    /// thesis's model with every drag term on.
    pub fn belkheiri2012_with_drag() -> Self {
        let mut frame = *Self::belkheiri2012().airframe();
        frame.aero = Aero::thesis_typical();
        Self::preset("belkheiri2012_with_drag", Ok(frame))
    }

    /// Beniak and Gudzenko, section 4, exactly as published: the asymmetric
    /// AR.Drone-based airframe of [`BeniakGeometry::published`]
    /// (total mass 0.7 kg, alpha = 75 deg), thrust coefficient `k_2 =
    /// 0.1485e-6`, torque coefficient `k_1 = 0.7426e-6` (eq. 9 uses `k_2` for
    /// thrust and `k_1` for yaw torque), speeds `150 < w < 500 rad/s`,
    /// `g = 9.8`, resistance `S = (0.0024, 0.0072, 0.0072)` and rotor inertia
    /// `C_m = 0.001 kg m^2` in the gyroscopic term (eq. 10).
    ///
    /// **This airframe cannot hover.** Four rotors at 500 rad/s give
    /// `4 k_2 500^2 = 0.149 N` against a weight of `0.7 * 9.8 = 6.86 N`:
    /// hover would need about 3400 rad/s, so [`Params::hover`] returns
    /// [`ModelError::HoverInfeasible`]. Use [`Params::beniak2016_hoverable`]
    /// to fly it.
    ///
    /// Eq. 10 sums the rotor speeds without their spin signs; we sum the
    /// signed angular momenta, since two rotors spin each way.
    pub fn beniak2016() -> Self {
        Self::beniak_with("beniak2016", c(0.1485e-6), c(0.7426e-6))
    }

    /// [`Params::beniak2016`] with rotor coefficients that can hover inside
    /// the published speed limits.
    ///
    /// Changed: the thrust coefficient is `1.6e-5 N s^2`, which puts the
    /// root-mean-square hover speed near 325 rad/s, the middle of
    /// `150..500`; the torque coefficient is `0.2` times that, the ratio of
    /// the published pair read as swapped (`k_2 / k_1 = 0.2 m`; the printed
    /// ratio `k_1 / k_2 = 5 m` would make yaw torque five times the thrust
    /// moment of a one-metre arm). Geometry, mass, limits, drag and
    /// inertia are as published. Hover speeds are about 300 to 350 rad/s.
    pub fn beniak2016_hoverable() -> Self {
        Self::beniak_with("beniak2016_hoverable", c(1.6e-5), c(0.2 * 1.6e-5))
    }

    fn beniak_with(name: &'static str, k_thrust: T, k_torque: T) -> Self {
        let frame = BeniakGeometry::<T>::published()
            .airframe(k_thrust, k_torque, c(150.0), c(500.0), c(0.001))
            .map(|mut f| {
                f.gravity = c(9.8);
                f.aero = Aero::beniak2016();
                f
            });
        Self::preset(name, frame)
    }

    /// Validates a preset's airframe.
    ///
    /// # Panics
    ///
    /// Never for the shipped numbers: `validate_presets` checks every preset
    /// in `f32` and `f64` in the test suite. A preset that did not validate
    /// would be a bug in this crate's data, and it panics, naming the preset,
    /// rather than hand back a different or unvalidated airframe.
    fn preset(name: &'static str, frame: Result<Airframe<T>, ModelError>) -> Self {
        match frame.and_then(Self::new) {
            Ok(params) => params,
            Err(_) => panic!("quad-model bug: the {name} preset does not validate"),
        }
    }
}

/// Check used by tests: a preset must validate on its own.
#[doc(hidden)]
pub fn validate_presets<T: Real>() -> Result<(), ModelError> {
    Params::new(*Params::<T>::belkheiri2012().airframe())?;
    Params::new(*Params::<T>::belkheiri2012_with_drag().airframe())?;
    Params::new(*Params::<T>::beniak2016().airframe())?;
    Params::new(*Params::<T>::beniak2016_hoverable().airframe())?;
    Ok(())
}
