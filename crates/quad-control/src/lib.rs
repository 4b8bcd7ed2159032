#![no_std]
//! quad-control: the `no_std` controller core of the quad workspace.

pub mod care;
pub mod metrics;
pub mod reference;
pub mod trajectory;
