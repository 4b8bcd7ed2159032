//! Why an estimator refused an input: the error every function of the
//! crate returns. A refused input leaves the filter exactly as it was.

use core::fmt;
use quad_model::ModelError;

/// Why an estimator refused an input or a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum EstimateError {
    /// An input (sample, measurement, pose) contains NaN or infinity.
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A numeric parameter is out of its range (non-finite, or not
    /// positive where it must be).
    Parameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A sample lies outside the range the filter accepts (beyond any
    /// IMU's full scale: a corrupted sample, not a measurement).
    OutOfRange {
        /// Which input.
        what: &'static str,
        /// Its largest absolute component.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// A quaternion was refused by the model (zero or degenerate).
    Model(ModelError),
    /// The innovation covariance `S = H P H^T + R` is not numerically
    /// positive definite, so no gain exists.
    InnovationNotPositive {
        /// Which measurement.
        what: &'static str,
    },
    /// The step produced a non-finite state or covariance (the inputs were
    /// finite but too large); nothing was changed.
    Diverged {
        /// Which step.
        what: &'static str,
    },
    /// A measurement is stamped before the oldest state the buffer holds.
    TooOld {
        /// The measurement's stamp, us.
        stamp: u64,
        /// The oldest stamp a measurement may carry (exclusive), us.
        oldest: u64,
    },
    /// A stamp lies after the filter's present.
    FromTheFuture {
        /// The stamp, us.
        stamp: u64,
        /// The filter's present, us.
        now: u64,
    },
    /// An IMU sample is not stamped after the previous one.
    NotMonotonic {
        /// The sample's stamp, us.
        stamp: u64,
        /// The previous stamp, us.
        last: u64,
    },
}

impl From<ModelError> for EstimateError {
    fn from(e: ModelError) -> Self {
        EstimateError::Model(e)
    }
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EstimateError::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            EstimateError::Parameter { name, value } => {
                write!(f, "parameter {name} = {value} is out of range")
            }
            EstimateError::OutOfRange { what, value, limit } => {
                write!(f, "{what} of magnitude {value} exceeds {limit}")
            }
            EstimateError::Model(e) => write!(f, "model: {e}"),
            EstimateError::InnovationNotPositive { what } => {
                write!(f, "{what}: innovation covariance is not positive definite")
            }
            EstimateError::Diverged { what } => {
                write!(f, "{what} would leave a non-finite state or covariance")
            }
            EstimateError::TooOld { stamp, oldest } => write!(
                f,
                "measurement stamped {stamp} us is older than the buffer (oldest {oldest} us)"
            ),
            EstimateError::FromTheFuture { stamp, now } => {
                write!(f, "stamp {stamp} us is after the present {now} us")
            }
            EstimateError::NotMonotonic { stamp, last } => {
                write!(f, "IMU stamp {stamp} us does not follow {last} us")
            }
        }
    }
}

impl core::error::Error for EstimateError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            EstimateError::Model(e) => Some(e),
            _ => None,
        }
    }
}

/// `Ok(x)` if `x` is finite and positive, else the [`EstimateError::Parameter`]
/// naming it.
pub(crate) fn positive<T: quad_model::Real>(name: &'static str, x: T) -> Result<T, EstimateError> {
    if x.is_finite() && x > T::zero() {
        Ok(x)
    } else {
        Err(EstimateError::Parameter {
            name,
            value: quad_model::scalar::to_f64(x),
        })
    }
}

/// `Ok(x)` if `x` is finite and not negative, else the
/// [`EstimateError::Parameter`] naming it.
pub(crate) fn non_negative<T: quad_model::Real>(
    name: &'static str,
    x: T,
) -> Result<T, EstimateError> {
    if x.is_finite() && x >= T::zero() {
        Ok(x)
    } else {
        Err(EstimateError::Parameter {
            name,
            value: quad_model::scalar::to_f64(x),
        })
    }
}

/// `Ok(())` if every entry of `m` is finite, else [`EstimateError::NonFinite`].
pub(crate) fn finite<T: quad_model::Real, const R: usize, const C: usize>(
    what: &'static str,
    m: &nalgebra::SMatrix<T, R, C>,
) -> Result<(), EstimateError> {
    if quad_model::scalar::all_finite(m) {
        Ok(())
    } else {
        Err(EstimateError::NonFinite { what })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::error::Error;

    #[test]
    fn model_errors_are_the_source() {
        let m = ModelError::NonFiniteInput { what: "quaternion" };
        let e = EstimateError::from(m);
        assert_eq!(e.source().and_then(|s| s.downcast_ref()), Some(&m));
        assert!(EstimateError::NonFinite { what: "gyro" }.source().is_none());
    }

    #[test]
    fn parameter_checks_name_the_value() {
        assert_eq!(
            positive("dt", -1.0_f64),
            Err(EstimateError::Parameter {
                name: "dt",
                value: -1.0
            })
        );
        assert!(positive("dt", f64::NAN).is_err());
        assert!(non_negative("sigma", 0.0_f32).is_ok());
        assert!(non_negative("sigma", f32::INFINITY).is_err());
    }
}
