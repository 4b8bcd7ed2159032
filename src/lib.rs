//! facade
pub use quad_model as model;
pub use quad_control as control;
pub use quad_sim as sim;
