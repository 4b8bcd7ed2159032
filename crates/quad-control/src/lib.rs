#![no_std]
#![forbid(unsafe_code)]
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
//! - [`reference`](mod@reference), [`trajectory`]: what the vehicle should do, analytically.
//! - [`margins`]: gain, phase and delay margins of a sampled state feedback
//!   (LQR, decentralized LQR, any gain) with motor lag, and its lowest rate.
//! - [`metrics`]: the papers' evaluation criteria over a run.

#[cfg(feature = "std")]
extern crate std;

pub mod allocation;
pub mod care;
pub mod cascade;
pub mod controller;
pub mod error;
pub mod feedback_linearization;
pub mod flatness;
pub mod geometric;
pub mod inverse_dynamics;
pub mod lqr;
pub mod margins;
pub mod metrics;
pub mod nmpc;
pub mod pid;
pub mod pid_cascade;
#[cfg(feature = "reference-qp")]
pub mod qp_allocation;
pub mod reference;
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
