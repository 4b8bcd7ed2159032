//! quadctl: the Python module of the quad workspace (built by maturin).
//!
//! The module is a thin layer over the Rust crates: numpy arrays in and
//! out, Rust errors as Python exceptions (see [`errors`]), and no Rust
//! panic reaches Python (every entry point runs under [`convert::guarded`]).
//! The Python package `quadctl` re-exports this extension module
//! (`quadctl._quadctl`) and ships the type stubs.

mod convert;
mod errors;
mod model;

use pyo3::prelude::*;

/// Quadrotor models, Riccati solver, controllers, trajectories and
/// closed-loop simulation (Rust core, numpy interface).
#[pymodule(name = "_quadctl")]
fn quadctl_ext(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CareError", py.get_type::<errors::CareError>())?;
    m.add_class::<model::Rotor>()?;
    m.add_class::<model::Aero>()?;
    m.add_class::<model::Params>()?;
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
    Ok(())
}
