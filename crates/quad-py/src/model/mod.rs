//! quad-model: airframes, dynamics, integration, linearization.

mod params;
mod plant;
mod rotor;

pub use params::Params;
pub use plant::*;
pub use rotor::{Aero, Rotor};
