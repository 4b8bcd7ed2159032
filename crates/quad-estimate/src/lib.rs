#![no_std]
#![forbid(unsafe_code)]
//! quad-estimate: the `no_std`, allocation-free state estimators of the
//! quad workspace.

pub mod config;
pub mod delayed;
pub mod error;
pub mod eskf;
pub mod mahony;
pub mod measurement;
pub mod nominal;

pub use config::{Config, Gate, Health, ImuNoise, MeasurementNoise, CHI2_999};
pub use delayed::Delayed;
pub use error::EstimateError;
pub use eskf::{Eskf, FilterState, Fusion, ResetReason, Uncertainty};
pub use mahony::{Mahony, MahonyGains};
pub use measurement::{Measurement, Source};
pub use nominal::{index, Covariance, ErrorState, ImuSample, Nominal, ERROR_DIM};
