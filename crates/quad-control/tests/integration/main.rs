//! The crate's integration tests, one module per subject, in one test
//! binary: each binary links the whole crate and monomorphizes its
//! generic controllers again, so one binary instead of one per file
//! saves most of the test build. Run one subject with
//! `cargo test -p quad-control --test integration <module>::`.

mod autopilot;
mod closed_loop_lqr;
mod geometric;
mod lanes;
mod lqi_anti_windup;
mod lqi_closed_loop;
mod nmpc_closed_loop;
mod nmpc_rti;
mod observer;
mod pid_cascade;
#[cfg(feature = "std")]
mod properties;
mod thesis_gains;
mod tracking;
mod trajectories;
