//! Why a controller (or its construction) refused: the error every
//! controller of the crate returns.

use crate::care::CareError;
use crate::nmpc::QpError;
use crate::setpoint::Level;
use core::fmt;
use quad_model::scalar::{to_f64, Real};
use quad_model::ModelError;

/// Why a controller refused to produce a command.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// An input (state, reference, wrench, option) contains NaN or infinity.
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The plant model refused its input (for example the Euler singularity).
    Model(ModelError),
    /// Gain synthesis failed.
    Care(CareError),
    /// A configuration value is out of range.
    Config {
        /// What is wrong.
        reason: &'static str,
    },
    /// A numeric parameter is out of its range (non-finite, or not
    /// positive where it must be).
    Parameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The command cannot be given at the setpoint level asked for (see
    /// [`crate::setpoint`]).
    LevelUnavailable {
        /// The level asked for.
        level: Level,
        /// Why not.
        reason: &'static str,
    },
    /// The QP of a Gauss-Newton step failed (see [`crate::nmpc::rti`]).
    Qp(QpError),
    /// The control law produced a non-finite or otherwise unusable command.
    Solver {
        /// What went wrong.
        reason: &'static str,
    },
}

/// The first of `fields` (name, value) that `ok` refuses, as the
/// [`ControlError::Parameter`] naming it and its value: the one check
/// every configuration's `validate` runs.
///
/// # Errors
/// [`ControlError::Parameter`] for the first refused field.
pub fn check_fields<T: Real>(
    fields: &[(&'static str, T)],
    ok: impl Fn(T) -> bool,
) -> Result<(), ControlError> {
    match fields.iter().find(|&&(_, v)| !ok(v)) {
        Some(&(name, value)) => Err(ControlError::Parameter {
            name,
            value: to_f64(value),
        }),
        None => Ok(()),
    }
}

/// The components of `v` paired with their `names`, for
/// [`check_fields`].
pub fn components<T: Real, const N: usize>(
    names: &[&'static str; N],
    v: &nalgebra::SVector<T, N>,
) -> [(&'static str, T); N] {
    core::array::from_fn(|i| (names[i], v[i]))
}

/// Finite and positive (NaN is not).
pub fn positive<T: Real>(x: T) -> bool {
    x.is_finite() && x > T::zero()
}

/// Finite and not negative (NaN is not).
pub fn non_negative<T: Real>(x: T) -> bool {
    x.is_finite() && x >= T::zero()
}

impl From<ModelError> for ControlError {
    fn from(e: ModelError) -> Self {
        ControlError::Model(e)
    }
}

impl From<CareError> for ControlError {
    fn from(e: CareError) -> Self {
        ControlError::Care(e)
    }
}

impl From<QpError> for ControlError {
    fn from(e: QpError) -> Self {
        ControlError::Qp(e)
    }
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            ControlError::Model(e) => write!(f, "model: {e}"),
            ControlError::Care(e) => write!(f, "gain synthesis: {e}"),
            ControlError::Config { reason } => write!(f, "configuration: {reason}"),
            ControlError::Parameter { name, value } => {
                write!(f, "parameter {name} = {value} is out of range")
            }
            ControlError::LevelUnavailable { level, reason } => {
                write!(f, "no {level} setpoint: {reason}")
            }
            ControlError::Qp(e) => write!(f, "QP: {e}"),
            ControlError::Solver { reason } => write!(f, "controller: {reason}"),
        }
    }
}

impl core::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ControlError::Model(e) => Some(e),
            ControlError::Care(e) => Some(e),
            ControlError::Qp(e) => Some(e),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::error::Error;

    #[test]
    fn wrapped_errors_are_the_source() {
        let model = ModelError::EulerSingularity { pitch: 1.5 };
        let e = ControlError::from(model);
        let source = e.source().expect("a wrapped model error is the source");
        assert_eq!(source.downcast_ref::<ModelError>(), Some(&model));

        let e = ControlError::from(CareError::NotStabilizable);
        let source = e.source().expect("a wrapped CARE error is the source");
        assert_eq!(
            source.downcast_ref::<CareError>(),
            Some(&CareError::NotStabilizable)
        );

        assert!(ControlError::NonFinite { what: "state" }.source().is_none());
    }
}
