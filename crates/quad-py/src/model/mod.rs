//! quad-model: airframes, dynamics, integration, linearization, and the
//! rigid body on SO(3).

mod params;
mod plant;
mod rigid;
mod rotor;

pub use params::{_params_restore, Params};
pub use plant::*;
pub use rigid::*;
pub use rotor::{Aero, Rotor};
