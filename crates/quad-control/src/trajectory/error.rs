//! Why a trajectory could not be built or sampled.

use core::fmt;

/// Why a trajectory could not be built or sampled.
///
/// Construction errors name the offending parameter so that a scenario file or
/// a Python caller can report it without knowing the type that rejected it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A parameter is NaN or infinite.
    NonFinite {
        /// Which parameter.
        what: &'static str,
    },
    /// A duration, speed, period or size that must be strictly positive is not.
    NonPositive {
        /// Which parameter.
        what: &'static str,
    },
    /// A parameter is finite and positive but outside the range it must lie in
    /// (for instance a smoothing window that does not fit between two events).
    OutOfRange {
        /// Which parameter, and the range it must lie in.
        what: &'static str,
    },
    /// A schedule was given no steps or waypoints.
    Empty,
    /// More steps or waypoints than the fixed capacity of the type.
    TooMany {
        /// How many were given.
        given: usize,
        /// The capacity (the const generic `K`).
        capacity: usize,
    },
    /// The times of a schedule do not increase strictly.
    TimesNotIncreasing {
        /// Index of the first entry whose time is not later than its
        /// predecessor's.
        index: usize,
    },
    /// `sample` was called with a NaN or infinite time.
    NonFiniteTime,
    /// The sample overflowed to a non-finite number (parameters so large that
    /// a derivative exceeds the range of the scalar type).
    NonFiniteOutput,
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { what } => write!(f, "trajectory parameter `{what}` is not finite"),
            Self::NonPositive { what } => {
                write!(f, "trajectory parameter `{what}` must be strictly positive")
            }
            Self::OutOfRange { what } => write!(f, "trajectory parameter out of range: {what}"),
            Self::Empty => write!(f, "trajectory schedule has no entries"),
            Self::TooMany { given, capacity } => write!(
                f,
                "trajectory schedule has {given} entries but its capacity is {capacity}"
            ),
            Self::TimesNotIncreasing { index } => write!(
                f,
                "trajectory schedule times must increase strictly (entry {index} does not)"
            ),
            Self::NonFiniteTime => write!(f, "trajectory sampled at a non-finite time"),
            Self::NonFiniteOutput => {
                write!(f, "trajectory sample overflowed to a non-finite value")
            }
        }
    }
}

impl core::error::Error for TrajectoryError {}
