//! quad-sim: closed-loop simulation of the quad workspace's controllers on
//! the seed papers' scenarios.
#![warn(missing_docs)]
// `!(x > 0)` is how this crate rejects NaN together with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod catalog;
pub mod disturbance;
pub mod engine;
mod error;
pub mod log;
pub mod registry;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod series;

pub use engine::{simulate, simulate_logged, simulate_with, RunInfo, Sink};
pub use error::SimError;
pub use registry::{ControllerEntry, ControllerSetup, Registry};
pub use run::{End, Metrics, Run, CRITERIA};
pub use scenario::{Envelope, Scenario, Timing, Tuning};
pub use series::{Sample, Series};
