//! quad-sim: scenarios, closed-loop runs, MCAP logs.
//!
//! [`Scenario`] (the experiment, its keyword arguments parsed by `args`),
//! [`simulate`] (the run, with a Python object as controller through
//! `callback`) and [`SimResult`] (its series as numpy arrays).

mod args;
mod callback;
mod result;
mod run;
mod scenario;

pub use result::SimResult;
pub use run::simulate;
pub use scenario::{_scenario_restore, Scenario};
