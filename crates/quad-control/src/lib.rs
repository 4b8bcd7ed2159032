#![no_std]
// No `unsafe` anywhere, except for the calls of the CARE's AVX2/FMA instance
// on x86-64 hosts with `std` (`care/isa.rs`, which allows it for itself).
#![cfg_attr(not(all(feature = "std", target_arch = "x86_64")), forbid(unsafe_code))]
#![cfg_attr(all(feature = "std", target_arch = "x86_64"), deny(unsafe_code))]
//! quad-control: the `no_std`, allocation-free controller core of the quad
//! workspace.
//!
//! - [`care`]: the algebraic Riccati equation by Hamiltonian sign iteration.
//! - [`allocation`]: wrench to rotor speeds inside the motor limits.
//! - [`controller`]: the [`Controller`] trait every controller implements.
//! - [`geometric`]: Lee, Leok and McClamroch's SE(3) tracking control, with
//!   the flatness feed-forward of [`flatness`].
//! - [`pid_cascade`]: PX4's multicopter cascade (position P, velocity PID,
//!   [`tilt_priority`] attitude P, body-rate [`pid`]), each loop at its rate.
//! - [`disturbance`]: a momentum-based observer of the external force and
//!   torque, fed forward to the model-based laws by [`observed`]; and
//!   [`hover_thrust`], PX4's one-state Kalman filter on the hover thrust.
//! - [`setpoint`]: a controller's output at the level an autopilot takes
//!   (rotor speeds, normalized thrust and torque, collective thrust and
//!   body rates, thrust and attitude), and the adapter from a wrench;
//!   [`rate_loop`]: the body-rate PID that closes them; [`autopilot`]: any
//!   controller flown through a setpoint level.
//! - [`reference`](mod@reference), [`trajectory`]: what the vehicle should do, analytically.
//! - [`margins`]: gain, phase and delay margins of a sampled state feedback
//!   (LQR, decentralized LQR, any gain) with motor lag, and its lowest rate.
//! - [`metrics`]: the papers' evaluation criteria over a run.

#[cfg(feature = "std")]
extern crate std;

pub mod allocation;
pub mod autopilot;
pub mod care;
pub mod cascade;
pub mod controller;
pub mod disturbance;
pub mod error;
pub mod feedback_linearization;
pub mod flatness;
pub mod geometric;
pub mod hover_thrust;
pub mod inverse_dynamics;
pub mod lanes;
pub mod lqi;
pub mod lqr;
pub mod margins;
pub mod metrics;
pub mod nmpc;
pub mod observed;
pub mod pid;
pub mod pid_cascade;
#[cfg(feature = "reference-qp")]
pub mod qp_allocation;
pub mod rate_loop;
pub mod reference;
pub mod setpoint;
pub mod supervisor;
pub mod tilt_priority;
pub mod trajectory;
#[cfg(feature = "std")]
pub mod tvlqr;

pub use allocation::{Allocation, Allocator, Limits};
pub use controller::{Command, Controller, Diagnostics};
pub use error::ControlError;
pub use reference::Reference;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctest;
