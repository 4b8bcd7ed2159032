//! The status code every function of the ABI returns, and the guard that
//! turns a Rust panic into one.

use quad_control::care::CareError;
use quad_control::ControlError;
use quad_estimate::EstimateError;
use quad_model::ModelError;

/// What a call of the C ABI did. `QUAD_STATUS_OK` (zero) is success; every
/// other value is a refusal, and the call then wrote nothing through its
/// output pointers (an init function that fails also marks its object as
/// not initialized). `quad_status_str` names each code.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument is NULL.
    NullPointer = 1,
    /// A pointer argument is not aligned for its type (opaque objects:
    /// `QUAD_ALIGN`).
    Misaligned = 2,
    /// The size passed to an init function is smaller than the object
    /// (use `sizeof` of the opaque struct).
    BufferTooSmall = 3,
    /// The object was not initialized by its init function (or its init
    /// failed, or it is another kind of object).
    NotInitialized = 4,
    /// An input contains NaN or infinity.
    NonFinite = 5,
    /// An argument is out of its range (an enum value, a size, a parameter).
    InvalidArgument = 6,
    /// The airframe model refused (invalid airframe, Euler singularity,
    /// bad time step, a zero quaternion).
    Model = 7,
    /// The airframe cannot hover within its rotor speed limits.
    HoverInfeasible = 8,
    /// The CARE solver (gain synthesis) refused or failed.
    Care = 9,
    /// A controller's configuration is inconsistent.
    Config = 10,
    /// A controller's solver failed or produced an unusable command.
    Solver = 11,
    /// The problem size is not one the library was built for.
    Unsupported = 12,
    /// A Rust panic was caught (a bug in quad; host builds only: on
    /// bare-metal targets a panic is a permanent undefined instruction).
    Panic = 13,
    /// The state estimator's update failed: its innovation covariance is
    /// not positive definite, or the step would leave a non-finite state
    /// or covariance (the filter is unchanged).
    Estimator = 14,
}

/// `Result` of the ABI's internals: the error is the status to return.
pub(crate) type AbiResult<T = ()> = Result<T, QuadStatus>;

impl From<ModelError> for QuadStatus {
    fn from(e: ModelError) -> Self {
        match e {
            ModelError::HoverInfeasible { .. } => QuadStatus::HoverInfeasible,
            ModelError::NonFinite { .. } | ModelError::NonFiniteInput { .. } => {
                QuadStatus::NonFinite
            }
            _ => QuadStatus::Model,
        }
    }
}

impl From<CareError> for QuadStatus {
    fn from(e: CareError) -> Self {
        match e {
            CareError::NonFiniteInput(_) => QuadStatus::NonFinite,
            _ => QuadStatus::Care,
        }
    }
}

impl From<ControlError> for QuadStatus {
    fn from(e: ControlError) -> Self {
        match e {
            ControlError::NonFinite { .. } => QuadStatus::NonFinite,
            ControlError::Model(m) => m.into(),
            ControlError::Care(c) => c.into(),
            ControlError::Parameter { .. } => QuadStatus::InvalidArgument,
            ControlError::Config { .. } | ControlError::LevelUnavailable { .. } => {
                QuadStatus::Config
            }
            _ => QuadStatus::Solver,
        }
    }
}

impl From<EstimateError> for QuadStatus {
    fn from(e: EstimateError) -> Self {
        match e {
            EstimateError::NonFinite { .. } => QuadStatus::NonFinite,
            EstimateError::Model(m) => m.into(),
            EstimateError::Parameter { .. }
            | EstimateError::OutOfRange { .. }
            | EstimateError::TooOld { .. }
            | EstimateError::FromTheFuture { .. }
            | EstimateError::NotMonotonic { .. } => QuadStatus::InvalidArgument,
            _ => QuadStatus::Estimator,
        }
    }
}

/// A static, NUL-terminated English description of `status` (never NULL;
/// an unknown value gives "unknown status").
#[no_mangle]
pub extern "C" fn quad_status_str(status: i32) -> *const core::ffi::c_char {
    let s: &'static core::ffi::CStr = match status {
        0 => c"ok",
        1 => c"a pointer argument is NULL",
        2 => c"a pointer argument is misaligned",
        3 => c"the buffer is smaller than the object",
        4 => c"the object is not initialized",
        5 => c"an input contains NaN or infinity",
        6 => c"an argument is out of range",
        7 => c"the airframe model refused",
        8 => c"the airframe cannot hover within its rotor limits",
        9 => c"the CARE solver failed",
        10 => c"the controller configuration is inconsistent",
        11 => c"the controller's solver failed",
        12 => c"unsupported problem size",
        13 => c"a Rust panic was caught (a bug in quad)",
        14 => c"the state estimator's update failed",
        _ => c"unknown status",
    };
    s.as_ptr()
}

/// Runs an ABI body and turns its result into a status. On hosts (with
/// `std`) a panic is caught and becomes [`QuadStatus::Panic`]: unwinding
/// out of an `extern "C"` function would abort the process. On bare-metal
/// targets there is no unwinding (`panic = "abort"` is the only strategy
/// of `thumbv7em-none-eabihf`), so the panic handler runs instead (see the
/// crate documentation).
#[inline]
pub(crate) fn guard(body: impl FnOnce() -> AbiResult) -> QuadStatus {
    #[cfg(not(target_os = "none"))]
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(body))
        .unwrap_or(Err(QuadStatus::Panic));
    #[cfg(target_os = "none")]
    let result = body();
    match result {
        Ok(()) => QuadStatus::Ok,
        Err(s) => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_status() {
        let s = guard(|| panic!("a bug"));
        assert_eq!(s, QuadStatus::Panic);
        assert_eq!(guard(|| Ok(())), QuadStatus::Ok);
        assert_eq!(guard(|| Err(QuadStatus::NonFinite)), QuadStatus::NonFinite);
    }

    #[test]
    fn every_status_has_a_description() {
        for code in 0..=14 {
            // SAFETY: quad_status_str returns a static C string.
            let s = unsafe { core::ffi::CStr::from_ptr(quad_status_str(code)) };
            assert_ne!(s.to_str().unwrap(), "unknown status", "{code}");
        }
        let s = unsafe { core::ffi::CStr::from_ptr(quad_status_str(99)) };
        assert_eq!(s.to_str().unwrap(), "unknown status");
    }
}
