//! quadctl: the Python module of the quad workspace (built by maturin).
//!
//! The module is a thin layer over the Rust crates: numpy arrays in and
//! out, Rust errors as Python exceptions (module `errors`), and no Rust
//! panic reaches Python (every entry point that runs library code does so
//! under `convert::guarded`). The Python package `quadctl` re-exports
//! this extension module (`quadctl._quadctl`) and ships the type stubs.

mod care;
mod control;
mod controller;
mod convert;
mod errors;
mod estimate;
mod gym;
mod lqi;
mod margins;
mod model;
mod nmpc;
mod nmpc_dyn;
mod se3;
mod setpoint;
mod sim;
mod sweep;
mod trajectory;
mod tvlqr;

use pyo3::prelude::*;

/// Quadrotor models, Riccati solver, controllers, trajectories and
/// closed-loop simulation (Rust core, numpy interface).
#[pymodule(name = "_quadctl")]
fn quadctl_ext(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CareError", py.get_type::<errors::CareError>())?;
    m.add("QuaternionError", py.get_type::<errors::QuaternionError>())?;
    m.add("DelayError", py.get_type::<errors::DelayError>())?;
    m.add("MarginError", py.get_type::<errors::MarginError>())?;
    m.add("ParameterError", py.get_type::<errors::ParameterError>())?;
    m.add("QpError", py.get_type::<nmpc_dyn::QpError>())?;
    m.add("NMPC_HORIZONS", nmpc::HORIZONS.to_vec())?;
    m.add("SCHEDULE_CAPACITY", trajectory::SCHEDULE_CAPACITY)?;
    // Model.
    m.add_class::<model::Rotor>()?;
    m.add_class::<model::Aero>()?;
    m.add_class::<model::Params>()?;
    m.add_function(wrap_pyfunction!(model::_params_restore, m)?)?;
    m.add_class::<model::Disturbance>()?;
    m.add_function(wrap_pyfunction!(model::dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(model::dynamics_wrench, m)?)?;
    m.add_function(wrap_pyfunction!(model::rk4_step, m)?)?;
    m.add_function(wrap_pyfunction!(model::rk4_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(model::plant_step, m)?)?;
    m.add_function(wrap_pyfunction!(model::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(model::hover, m)?)?;
    m.add_function(wrap_pyfunction!(model::hover_linearization, m)?)?;
    m.add_function(wrap_pyfunction!(model::state_at_rest, m)?)?;
    // The rigid body on SO(3).
    m.add_function(wrap_pyfunction!(model::rigid_from_euler, m)?)?;
    m.add_function(wrap_pyfunction!(model::rigid_to_euler, m)?)?;
    m.add_function(wrap_pyfunction!(model::quaternion_from_euler, m)?)?;
    m.add_function(wrap_pyfunction!(model::euler_from_quaternion, m)?)?;
    m.add_function(wrap_pyfunction!(model::unit_quaternion, m)?)?;
    m.add_function(wrap_pyfunction!(model::rigid_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(model::rigid_rk4_step, m)?)?;
    m.add_function(wrap_pyfunction!(model::rigid_plant_step, m)?)?;
    // Riccati.
    m.add_class::<care::CareResult>()?;
    m.add_function(wrap_pyfunction!(care::care, m)?)?;
    m.add_function(wrap_pyfunction!(care::lqr, m)?)?;
    // References and trajectories.
    m.add_class::<trajectory::Reference>()?;
    m.add_class::<trajectory::Trajectory>()?;
    m.add_function(wrap_pyfunction!(trajectory::_trajectory_restore, m)?)?;
    // Control.
    m.add_class::<controller::Limits>()?;
    m.add_class::<controller::Command>()?;
    m.add_class::<control::Allocation>()?;
    m.add_class::<control::Allocator>()?;
    m.add_function(wrap_pyfunction!(control::allocate, m)?)?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<control::Lqr>()?;
    m.add_class::<control::DecentralizedLqr>()?;
    m.add_class::<lqi::Lqi>()?;
    m.add_class::<lqi::DecentralizedLqi>()?;
    m.add_class::<control::FlLqr>()?;
    m.add_class::<control::InverseDynamics>()?;
    m.add_class::<tvlqr::TvLqr>()?;
    m.add_class::<nmpc::Nmpc>()?;
    m.add_class::<control::Supervisor>()?;
    m.add_class::<se3::Geometric>()?;
    m.add_class::<se3::PidCascade>()?;
    m.add_class::<setpoint::Autopilot>()?;
    // Estimators, setpoint levels and the rate loop.
    m.add_class::<estimate::DisturbanceObserver>()?;
    m.add_class::<estimate::HoverThrustEstimator>()?;
    m.add_class::<setpoint::Adapter>()?;
    m.add_class::<setpoint::RateLoop>()?;
    // Simulation.
    m.add_class::<sim::Scenario>()?;
    m.add_function(wrap_pyfunction!(sim::_scenario_restore, m)?)?;
    m.add_class::<sim::SimResult>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    // Vectorized plants for the Gymnasium environments.
    m.add_class::<gym::VecPlant>()?;
    // Monte Carlo sweeps (the Rust half of quadctl.sweep).
    m.add("SWEEP_METRIC_FIELDS", sweep::METRIC_FIELDS.to_vec())?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_check, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_chunk, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_chunk_series, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_summary, m)?)?;
    // Stability margins.
    m.add_function(wrap_pyfunction!(margins::loop_margins, m)?)?;
    m.add_function(wrap_pyfunction!(margins::min_rate, m)?)?;
    m.add_function(wrap_pyfunction!(margins::hover_margins, m)?)?;
    m.add_function(wrap_pyfunction!(margins::scenario_margins, m)?)?;
    Ok(())
}
