#![no_std]
// `deny`, not `forbid`: the one exception is `f32math::vsqrt`, an
// `asm!` block compiled only for Arm hard-float targets (its SAFETY note).
#![deny(unsafe_code)]
//! quad-model: the `no_std`, allocation-free quadrotor plant of the quad
//! workspace.
//!
//! - [`Params`]: validated airframe parameters with presets
//!   ([`Params::belkheiri2012`], [`Params::beniak2016`],
//!   [`Params::beniak2016_hoverable`]), symmetric "+"/"x" constructors
//!   ([`Airframe::symmetric_plus`], [`Airframe::symmetric_x`]) and the
//!   asymmetric builder [`BeniakGeometry`]; [`Params::hover`] gives the trim.
//! - [`dynamics`]: the 6-DOF nonlinear model with blade flapping, induced
//!   and parasitic drag (thesis eq. 12-18, 23, 32-35) and Beniak's
//!   quadratic resistance (eq. 7-11).
//! - [`rk4`], [`rk4_step`], [`plant_step`]: fixed-step integration.
//! - [`RigidState`], [`rigid_dynamics`], [`rigid_rk4_step`],
//!   [`rigid_plant_step`]: the same physics with the attitude on SO(3) (a
//!   unit quaternion), free of the Euler singularity, and conversions both
//!   ways with [`State`].
//! - [`linearize`]: analytic Jacobians with respect to state and input.
//! - [`Mixer`]: the effectiveness matrix computed from rotor geometry.
//!
//! Conventions: SI units, radians; world z up, body x forward, y left, z up;
//! `R = Rz(psi) Ry(theta) Rx(phi)` maps body to world; the state is
//! `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]` (see [`State`]).
//! Everything is generic over the scalar (`f32` on firmware, `f64` for
//! analysis).
//!
//! ```
//! use quad_model::{rk4_step, Disturbance, Params, State};
//!
//! let params = Params::<f64>::belkheiri2012();
//! let trim = params.hover()?;                 // ~212.7 rad/s on each rotor
//! let mut x = State::default();
//! x.euler[0] = 0.1;                           // tilted by 0.1 rad in roll
//! for _ in 0..1000 {
//!     x = rk4_step(&params, &x, &trim, &Disturbance::none(), 1e-3)?;
//! }
//! // Tilted thrust pushes the vehicle sideways (-y for positive roll) and it sinks.
//! assert!(x.position.y < -0.4 && x.position.z < 0.0);
//! # Ok::<(), quad_model::ModelError>(())
//! ```

mod aero;
mod airframes;
mod asymmetric;
mod dynamics;
mod error;
pub mod f32math;
mod integrate;
pub mod lanes;
mod linearize;
mod mixer;
mod params;
mod rigid;
pub mod rotation;
mod rotor;
pub mod scalar;
mod state;

pub use aero::Aero;
#[doc(hidden)]
pub use airframes::validate_presets;
pub use airframes::RotorSpec;
pub use asymmetric::{BeniakGeometry, MassProperties};
pub use dynamics::{drag_force, dynamics, dynamics_wrench, Input, EULER_COS_MIN};
pub use error::{Field, ModelError};
pub use integrate::{plant_step, rk4, rk4_step};
pub use lanes::{rigid_plant_step_lanes, LaneState, LaneStep, PlantLane, PlantLanes};
pub use linearize::{linearize, Linearization};
pub use mixer::Mixer;
pub use params::{symmetric_eigenvalues_3x3, Airframe, Params};
pub use rigid::{attitude, rigid_dynamics, rigid_plant_step, rigid_rk4_step, RigidState};
pub use rotor::{Rotor, Spin};
pub use scalar::Real;
pub use state::{Disturbance, State, Wrench};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctest;
