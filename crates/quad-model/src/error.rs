//! The crate's error type: every way a public function of quad-model can
//! refuse its input.

use core::fmt;

/// Which parameter an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Field {
    /// Total mass.
    Mass,
    /// Gravitational acceleration.
    Gravity,
    /// The 3x3 inertia tensor about the centre of mass.
    Inertia,
    /// Centre-of-mass offset from the geometric centre.
    CenterOfMass,
    /// Position of rotor `i` (0-based).
    RotorPosition(usize),
    /// Thrust coefficient of rotor `i`.
    ThrustCoefficient(usize),
    /// Drag-torque coefficient of rotor `i`.
    TorqueCoefficient(usize),
    /// Speed limits of rotor `i`.
    SpeedLimits(usize),
    /// Rotor plus motor inertia of rotor `i`.
    RotorInertia(usize),
    /// First-order motor time constant of rotor `i`.
    MotorTimeConstant(usize),
    /// An aerodynamic coefficient, by name (`"c_a"`, `"rho"`, ...).
    Aero(&'static str),
    /// A dimension or mass of the asymmetric airframe's component table.
    Geometry(&'static str),
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Mass => write!(f, "mass"),
            Field::Gravity => write!(f, "gravity"),
            Field::Inertia => write!(f, "inertia tensor"),
            Field::CenterOfMass => write!(f, "centre-of-mass offset"),
            Field::RotorPosition(i) => write!(f, "rotor {} position", i + 1),
            Field::ThrustCoefficient(i) => write!(f, "rotor {} thrust coefficient", i + 1),
            Field::TorqueCoefficient(i) => write!(f, "rotor {} torque coefficient", i + 1),
            Field::SpeedLimits(i) => write!(f, "rotor {} speed limits", i + 1),
            Field::RotorInertia(i) => write!(f, "rotor {} inertia", i + 1),
            Field::MotorTimeConstant(i) => write!(f, "rotor {} motor time constant", i + 1),
            Field::Aero(name) => write!(f, "aerodynamic coefficient {name}"),
            Field::Geometry(name) => write!(f, "airframe geometry {name}"),
        }
    }
}

/// Why quad-model refused an input. Values are carried as `f64` whatever the
/// scalar type, so that messages can show them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is NaN or infinite.
    NonFinite {
        /// The offending parameter.
        field: Field,
    },
    /// A parameter that must be strictly positive is not.
    NotPositive {
        /// The offending parameter.
        field: Field,
        /// Its value.
        value: f64,
    },
    /// A parameter that must be zero or positive is negative.
    Negative {
        /// The offending parameter.
        field: Field,
        /// Its value.
        value: f64,
    },
    /// The inertia tensor differs from its transpose.
    InertiaNotSymmetric {
        /// Largest `|I_ij - I_ji|`.
        asymmetry: f64,
    },
    /// The inertia tensor has a non-positive principal moment.
    InertiaNotPositiveDefinite {
        /// Its smallest eigenvalue.
        min_principal: f64,
    },
    /// A principal moment exceeds the sum of the other two, which no real
    /// mass distribution can give.
    InertiaTriangle {
        /// The principal moments, ascending.
        principal: [f64; 3],
    },
    /// Speed limits are not `0 <= min < max`.
    SpeedLimits {
        /// Rotor index (0-based).
        rotor: usize,
        /// Lower limit, rad/s.
        min: f64,
        /// Upper limit, rad/s.
        max: f64,
    },
    /// The rotor geometry cannot produce every wrench: the effectiveness
    /// matrix is singular or nearly so.
    SingularMixer {
        /// Reciprocal condition estimate (1-norm) of the effectiveness matrix.
        rcond: f64,
    },
    /// The rotors at their top speeds would produce a thrust or torque
    /// beyond the range of the scalar type (coefficients, moment arms or
    /// speed limits absurdly large), so no wrench they make is finite.
    RotorOverflow {
        /// The first rotor whose contribution overflows (0-based).
        rotor: usize,
        /// Its upper speed limit, rad/s.
        max: f64,
    },
    /// The asymmetric airframe's dimensions are inconsistent.
    Geometry {
        /// What is wrong.
        reason: &'static str,
    },
    /// Hover needs a rotor outside its speed range.
    HoverInfeasible {
        /// Rotor index (0-based).
        rotor: usize,
        /// The speed hover needs, rad/s (NaN if it would need negative thrust,
        /// infinite if the weight or the mixer solve overflows).
        required: f64,
        /// Lower limit, rad/s.
        min: f64,
        /// Upper limit, rad/s.
        max: f64,
    },
    /// |pitch| is so close to pi/2 that the Euler-angle kinematics blow up.
    EulerSingularity {
        /// The pitch angle, rad.
        pitch: f64,
    },
    /// A quaternion too small to carry an attitude: zero, subnormal, or its
    /// largest component below the scalar's epsilon.
    DegenerateQuaternion {
        /// Its norm.
        norm: f64,
    },
    /// The attitude of a [`crate::RigidState`] is not a unit quaternion
    /// (its norm differs from one by more than `sqrt(eps)`).
    NotUnitQuaternion {
        /// Its norm.
        norm: f64,
    },
    /// A state, input or disturbance contains NaN or infinity.
    NonFiniteInput {
        /// Which argument.
        what: &'static str,
    },
    /// A time step or duration is not positive and finite.
    BadTimeStep {
        /// Its value, s.
        dt: f64,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ModelError::NonFinite { field } => write!(f, "{field} must be finite"),
            ModelError::NotPositive { field, value } => {
                write!(f, "{field} must be positive, got {value}")
            }
            ModelError::Negative { field, value } => {
                write!(f, "{field} must not be negative, got {value}")
            }
            ModelError::InertiaNotSymmetric { asymmetry } => write!(
                f,
                "inertia tensor must be symmetric, largest |I_ij - I_ji| is {asymmetry}"
            ),
            ModelError::InertiaNotPositiveDefinite { min_principal } => write!(
                f,
                "inertia tensor must be positive definite, smallest principal moment is {min_principal}"
            ),
            ModelError::InertiaTriangle { principal } => write!(
                f,
                "inertia tensor breaks the triangle inequality: principal moments {} + {} < {}",
                principal[0], principal[1], principal[2]
            ),
            ModelError::SpeedLimits { rotor, min, max } => write!(
                f,
                "rotor {} speed limits must satisfy 0 <= min < max, got min {min}, max {max} rad/s",
                rotor + 1
            ),
            ModelError::SingularMixer { rcond } => write!(
                f,
                "rotor geometry gives a singular effectiveness matrix (rcond {rcond:e}): \
                 thrust, roll, pitch and yaw torque cannot be set independently"
            ),
            ModelError::RotorOverflow { rotor, max } => write!(
                f,
                "rotor {} at its maximum speed {max} rad/s gives a thrust or torque \
                 beyond the range of the number type",
                rotor + 1
            ),
            ModelError::Geometry { reason } => write!(f, "airframe geometry: {reason}"),
            ModelError::HoverInfeasible {
                rotor,
                required,
                min,
                max,
            } => {
                if required.is_nan() {
                    write!(
                        f,
                        "hover infeasible: rotor {} would need negative thrust",
                        rotor + 1
                    )
                } else if required > max {
                    write!(
                        f,
                        "hover infeasible: rotor {} needs {required:.1} rad/s, {:.1} above its maximum {max}",
                        rotor + 1,
                        required - max
                    )
                } else {
                    write!(
                        f,
                        "hover infeasible: rotor {} needs {required:.1} rad/s, {:.1} below its minimum {min}",
                        rotor + 1,
                        min - required
                    )
                }
            }
            ModelError::EulerSingularity { pitch } => write!(
                f,
                "Euler-angle singularity: pitch {pitch} rad is too close to +-pi/2"
            ),
            ModelError::DegenerateQuaternion { norm } => write!(
                f,
                "quaternion of norm {norm:e} is too small to give an attitude"
            ),
            ModelError::NotUnitQuaternion { norm } => write!(
                f,
                "attitude quaternion must have unit norm, got {norm} \
                 (renormalize it with quad_model::attitude)"
            ),
            ModelError::NonFiniteInput { what } => write!(f, "{what} contains NaN or infinity"),
            ModelError::BadTimeStep { dt } => {
                write!(f, "time step must be positive and finite, got {dt}")
            }
        }
    }
}

impl core::error::Error for ModelError {}
