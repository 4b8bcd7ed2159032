//! Airframe parameters: the raw description ([`Airframe`]) and its validated
//! form ([`Params`]), which is the only thing the dynamics accept.

use crate::aero::Aero;
use crate::error::{Field, ModelError};
use crate::mixer::Mixer;
use crate::rotor::Rotor;
use crate::scalar::{all_finite, c, to_f64, Real};
use crate::state::Wrench;
use nalgebra::{Matrix3, Vector3, Vector4};

/// A raw airframe description. Every field is public so presets can be
/// edited; turn it into [`Params`] with [`Params::new`] to use it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airframe<T> {
    /// Total mass, kg.
    pub mass: T,
    /// Inertia tensor about the centre of mass, body axes, kg m^2.
    pub inertia: Matrix3<T>,
    /// Centre of mass relative to the geometric centre, body frame, m. Rotor
    /// positions are given from the geometric centre; torques are taken about
    /// the centre of mass.
    pub com: Vector3<T>,
    /// Gravitational acceleration, m/s^2 (acts along world -z).
    pub gravity: T,
    /// The four rotors, in the airframe's own numbering.
    pub rotors: [Rotor<T>; 4],
    /// Drag coefficients.
    pub aero: Aero<T>,
}

/// Validated airframe parameters with the derived mixer and inverse inertia.
///
/// Built only by [`Params::new`] (or a preset), so holding a `Params` means
/// the numbers passed every check listed there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params<T> {
    frame: Airframe<T>,
    inertia_inv: Matrix3<T>,
    mixer: Mixer<T>,
}

impl<T: Real> Params<T> {
    /// Validates `frame`. Errors name the field and the reason:
    /// non-finite numbers anywhere; mass or gravity not positive; an inertia
    /// tensor that is not symmetric, not positive definite, or whose
    /// principal moments break the triangle inequality `I_1 + I_2 >= I_3`;
    /// a rotor with a non-positive thrust coefficient, a negative torque
    /// coefficient or inertia, speed limits not `0 <= min < max`, or a
    /// non-positive motor time constant; negative aerodynamic coefficients
    /// (`c_b` may have either sign); a rotor geometry whose mixer is
    /// singular; and rotors whose thrust or torque at top speed overflows the
    /// scalar type.
    pub fn new(frame: Airframe<T>) -> Result<Self, ModelError> {
        positive(frame.mass, Field::Mass)?;
        positive(frame.gravity, Field::Gravity)?;
        if !all_finite(&frame.com) {
            return Err(ModelError::NonFinite {
                field: Field::CenterOfMass,
            });
        }
        check_inertia(&frame.inertia)?;
        for (i, r) in frame.rotors.iter().enumerate() {
            if !all_finite(&r.position) {
                return Err(ModelError::NonFinite {
                    field: Field::RotorPosition(i),
                });
            }
            positive(r.k_thrust, Field::ThrustCoefficient(i))?;
            non_negative(r.k_torque, Field::TorqueCoefficient(i))?;
            non_negative(r.inertia, Field::RotorInertia(i))?;
            if !(r.speed_min.is_finite() && r.speed_max.is_finite()) {
                return Err(ModelError::NonFinite {
                    field: Field::SpeedLimits(i),
                });
            }
            if !(r.speed_min >= T::zero() && r.speed_min < r.speed_max) {
                return Err(ModelError::SpeedLimits {
                    rotor: i,
                    min: to_f64(r.speed_min),
                    max: to_f64(r.speed_max),
                });
            }
            if let Some(tau) = r.time_constant {
                positive(tau, Field::MotorTimeConstant(i))?;
            }
        }
        let a = &frame.aero;
        non_negative(a.c_a, Field::Aero("c_a"))?;
        if !a.c_b.is_finite() {
            return Err(ModelError::NonFinite {
                field: Field::Aero("c_b"),
            });
        }
        non_negative(a.c_dx, Field::Aero("c_dx"))?;
        non_negative(a.c_dy, Field::Aero("c_dy"))?;
        non_negative(a.rho, Field::Aero("rho"))?;
        non_negative(a.c_drag, Field::Aero("C_drag"))?;
        non_negative(a.area, Field::Aero("S"))?;
        for (k, name) in ["S_x", "S_y", "S_z"].iter().enumerate() {
            non_negative(a.quadratic[k], Field::Aero(name))?;
        }
        let mixer = Mixer::new(&frame.rotors, &frame.com)?;
        check_top_speed_wrench(&mixer, &frame.rotors)?;
        let inertia_inv = inertia_inverse(&frame.inertia)?;
        Ok(Self {
            frame,
            inertia_inv,
            mixer,
        })
    }

    /// The airframe these parameters were built from (copy, edit, rebuild).
    #[inline]
    pub fn airframe(&self) -> &Airframe<T> {
        &self.frame
    }
    /// Total mass, kg.
    #[inline]
    pub fn mass(&self) -> T {
        self.frame.mass
    }
    /// Gravitational acceleration, m/s^2.
    #[inline]
    pub fn gravity(&self) -> T {
        self.frame.gravity
    }
    /// Inertia tensor about the centre of mass, kg m^2.
    #[inline]
    pub fn inertia(&self) -> &Matrix3<T> {
        &self.frame.inertia
    }
    /// Its inverse.
    #[inline]
    pub fn inertia_inv(&self) -> &Matrix3<T> {
        &self.inertia_inv
    }
    /// Centre-of-mass offset from the geometric centre, m.
    #[inline]
    pub fn com(&self) -> &Vector3<T> {
        &self.frame.com
    }
    /// The rotors.
    #[inline]
    pub fn rotors(&self) -> &[Rotor<T>; 4] {
        &self.frame.rotors
    }
    /// The drag coefficients.
    #[inline]
    pub fn aero(&self) -> &Aero<T> {
        &self.frame.aero
    }
    /// The mixer (effectiveness matrix) about the centre of mass.
    #[inline]
    pub fn mixer(&self) -> &Mixer<T> {
        &self.mixer
    }
    /// Lower speed limits, rad/s.
    pub fn speed_min(&self) -> Vector4<T> {
        Vector4::from_fn(|i, _| self.frame.rotors[i].speed_min)
    }
    /// Upper speed limits, rad/s.
    pub fn speed_max(&self) -> Vector4<T> {
        Vector4::from_fn(|i, _| self.frame.rotors[i].speed_max)
    }
    /// Net rotor angular momentum along body z at speeds `w`, kg m^2/s.
    #[inline]
    pub fn rotor_momentum(&self, w: &Vector4<T>) -> T {
        let r = &self.frame.rotors;
        r[0].momentum(w[0]) + r[1].momentum(w[1]) + r[2].momentum(w[2]) + r[3].momentum(w[3])
    }

    /// The hover wrench `[m g, 0, 0, 0]`.
    pub fn hover_wrench(&self) -> Wrench<T> {
        Wrench::new(
            self.frame.mass * self.frame.gravity,
            T::zero(),
            T::zero(),
            T::zero(),
        )
    }

    /// The rotor speeds that hold the airframe still: thrust `m g` and zero
    /// torque about the centre of mass, `w_i = sqrt((E^-1 [m g, 0, 0, 0])_i)`.
    ///
    /// With four rotors and a non-singular mixer the trim is unique, so an
    /// asymmetric airframe simply gets unequal speeds. Fails with
    /// [`ModelError::HoverInfeasible`] naming the first rotor that would need
    /// negative thrust or a speed outside its limits, and by how much. A
    /// weight `m g` that overflows (finite mass and gravity whose product is
    /// not) is infeasible too, reported as rotor 0 needing an infinite speed:
    /// without this check a zero entry of `E^-1` times the infinite weight
    /// would give a NaN speed and a NaN trim.
    pub fn hover(&self) -> Result<Vector4<T>, ModelError> {
        let weight = self.frame.mass * self.frame.gravity;
        if !weight.is_finite() {
            let r = &self.frame.rotors[0];
            return Err(ModelError::HoverInfeasible {
                rotor: 0,
                required: f64::INFINITY,
                min: to_f64(r.speed_min),
                max: to_f64(r.speed_max),
            });
        }
        let u = self.mixer.squared_speeds(&self.hover_wrench());
        let mut w = Vector4::zeros();
        for i in 0..4 {
            let r = &self.frame.rotors[i];
            // Negated comparisons so that a NaN (an overflow inside E^-1 w)
            // is refused rather than passed through as a trim; a NaN squared
            // speed is reported as an infinite required speed.
            if !(u[i] >= T::zero()) {
                return Err(ModelError::HoverInfeasible {
                    rotor: i,
                    required: if u[i] < T::zero() {
                        f64::NAN
                    } else {
                        f64::INFINITY
                    },
                    min: to_f64(r.speed_min),
                    max: to_f64(r.speed_max),
                });
            }
            w[i] = u[i].sqrt();
            if !(w[i] >= r.speed_min && w[i] <= r.speed_max) {
                return Err(ModelError::HoverInfeasible {
                    rotor: i,
                    required: if w[i].is_finite() {
                        to_f64(w[i])
                    } else {
                        f64::INFINITY
                    },
                    min: to_f64(r.speed_min),
                    max: to_f64(r.speed_max),
                });
            }
        }
        Ok(w)
    }
}

fn positive<T: Real>(x: T, field: Field) -> Result<(), ModelError> {
    if !x.is_finite() {
        Err(ModelError::NonFinite { field })
    } else if x <= T::zero() {
        Err(ModelError::NotPositive {
            field,
            value: to_f64(x),
        })
    } else {
        Ok(())
    }
}

fn non_negative<T: Real>(x: T, field: Field) -> Result<(), ModelError> {
    if !x.is_finite() {
        Err(ModelError::NonFinite { field })
    } else if x < T::zero() {
        Err(ModelError::Negative {
            field,
            value: to_f64(x),
        })
    } else {
        Ok(())
    }
}

/// Every wrench the rotors can make inside their limits must be finite:
/// `sum_i |E_ri| w_max,i^2` is finite for every row `r`, which bounds
/// `|E u|` for all `0 <= u <= w_max^2`. Otherwise a command inside the
/// limits would give an infinite thrust or torque downstream.
fn check_top_speed_wrench<T: Real>(
    mixer: &Mixer<T>,
    rotors: &[Rotor<T>; 4],
) -> Result<(), ModelError> {
    let e = mixer.effectiveness();
    let mut bound = Vector4::<T>::zeros();
    for (i, r) in rotors.iter().enumerate() {
        let u = r.speed_max * r.speed_max;
        for row in 0..4 {
            bound[row] += e[(row, i)].abs() * u;
        }
        if !all_finite(&bound) {
            return Err(ModelError::RotorOverflow {
                rotor: i,
                max: to_f64(r.speed_max),
            });
        }
    }
    Ok(())
}

/// The inverse of a validated (symmetric positive definite) inertia tensor.
///
/// The closed-form 3x3 inverse forms products of three entries, which
/// overflow or underflow for moments far apart in magnitude (1e-200 and
/// 1e200 kg m^2) although the inverse is representable; then the tensor is
/// equilibrated symmetrically first, `I = D M D` with `D = diag(sqrt(I_ii))`
/// (`M` has a unit diagonal), and `I^-1 = D^-1 M^-1 D^-1`. A moment whose
/// reciprocal overflows (5e-324) is zero in the working precision: the
/// tensor is refused as not positive definite, as an f32 tensor whose
/// cofactors underflow is.
fn inertia_inverse<T: Real>(i: &Matrix3<T>) -> Result<Matrix3<T>, ModelError> {
    if let Some(inv) = i.try_inverse() {
        if all_finite(&inv) {
            return Ok(inv);
        }
    }
    let refuse = || ModelError::InertiaNotPositiveDefinite {
        min_principal: to_f64(symmetric_eigenvalues_3x3(i)[0]),
    };
    let d = Vector3::from_fn(|k, _| i[(k, k)].sqrt());
    // Divide one factor at a time: d_i d_j itself may overflow.
    let m = Matrix3::from_fn(|r, col| i[(r, col)] / d[r] / d[col]);
    let m_inv = m.try_inverse().ok_or_else(refuse)?;
    let inv = Matrix3::from_fn(|r, col| m_inv[(r, col)] / d[r] / d[col]);
    if all_finite(&inv) {
        Ok(inv)
    } else {
        Err(refuse())
    }
}

fn check_inertia<T: Real>(i: &Matrix3<T>) -> Result<(), ModelError> {
    if !all_finite(i) {
        return Err(ModelError::NonFinite {
            field: Field::Inertia,
        });
    }
    let scale = i.amax();
    let asym = (i - i.transpose()).amax();
    if asym > c::<T>(1e-9) * scale {
        return Err(ModelError::InertiaNotSymmetric {
            asymmetry: to_f64(asym),
        });
    }
    let l = symmetric_eigenvalues_3x3(&((i + i.transpose()) * c::<T>(0.5)));
    if !(l[0] > T::zero()) {
        return Err(ModelError::InertiaNotPositiveDefinite {
            min_principal: to_f64(l[0]),
        });
    }
    // A principal moment is an integral of squared distances from its axis;
    // I_1 + I_2 - I_3 = 2 * integral of the squared distance along the third
    // axis, which cannot be negative. Allow rounding.
    if l[0] + l[1] < l[2] * (T::one() - c::<T>(1e-9)) {
        return Err(ModelError::InertiaTriangle {
            principal: [to_f64(l[0]), to_f64(l[1]), to_f64(l[2])],
        });
    }
    Ok(())
}

/// Eigenvalues of a symmetric 3x3 matrix in ascending order, in closed form
/// (the trigonometric solution of the characteristic cubic, O. K. Smith,
/// "Eigenvalues of a symmetric 3x3 matrix", CACM 4(4), 1961). Closed form
/// keeps this loop-free, unlike an iterative eigensolver.
pub fn symmetric_eigenvalues_3x3<T: Real>(a: &Matrix3<T>) -> [T; 3] {
    let p1 = a[(0, 1)] * a[(0, 1)] + a[(0, 2)] * a[(0, 2)] + a[(1, 2)] * a[(1, 2)];
    let q = a.trace() / c(3.0);
    let mut l = if p1 == T::zero() {
        [a[(0, 0)], a[(1, 1)], a[(2, 2)]]
    } else {
        let d0 = a[(0, 0)] - q;
        let d1 = a[(1, 1)] - q;
        let d2 = a[(2, 2)] - q;
        let p2 = d0 * d0 + d1 * d1 + d2 * d2 + c::<T>(2.0) * p1;
        let p = (p2 / c(6.0)).sqrt();
        let b = (a - Matrix3::identity() * q) / p;
        let r = (b.determinant() / c(2.0)).clamp(-T::one(), T::one());
        let phi = r.acos() / c(3.0);
        let l0 = q + c::<T>(2.0) * p * phi.cos();
        let l2 = q + c::<T>(2.0) * p * (phi + c::<T>(2.0) * T::pi() / c(3.0)).cos();
        [l0, c::<T>(3.0) * q - l0 - l2, l2]
    };
    // Sort three values without a loop.
    if l[0] > l[1] {
        l.swap(0, 1);
    }
    if l[1] > l[2] {
        l.swap(1, 2);
    }
    if l[0] > l[1] {
        l.swap(0, 1);
    }
    l
}
