#![doc = include_str!("../README.md")]

/// The controllers (`quad-control`).
pub use quad_control as control;
/// The state estimators (`quad-estimate`).
pub use quad_estimate as estimate;
/// The plant model (`quad-model`).
pub use quad_model as model;
/// The simulator (`quad-sim`).
pub use quad_sim as sim;
