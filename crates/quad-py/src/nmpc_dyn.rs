//! The horizon-independent face of the NMPC: `quad_control::nmpc::Nmpc`
//! takes its horizon as a const generic, Python picks it at run time, so the
//! controller base ([`crate::controller::Ctl`]) holds a `Box<dyn NmpcDyn>`
//! and `nmpc` implements it for each supported horizon.

use nalgebra::{SMatrix, SVector, Vector4};
use quad_control::nmpc::{NmpcConfig, SolveReport};
use quad_control::reference::Reference as RRef;
use quad_control::{ControlError, Controller as RController};
use quad_model::State;

/// The horizon-independent face of `Nmpc<f64, N, PyHorizon>`.
pub trait NmpcDyn: Send + Sync {
    fn controller(&mut self) -> &mut (dyn RController<f64> + Send + Sync);
    fn controller_ref(&self) -> &dyn RController<f64>;
    fn horizon(&self) -> usize;
    fn config(&self) -> NmpcConfig<f64>;
    fn set_problem(&mut self, x0: &State<f64>, refs: &[RRef<f64>]) -> Result<(), ControlError>;
    fn solve_current(&mut self) -> Result<SolveReport<f64>, ControlError>;
    fn cost(
        &mut self,
        u: &[Vector4<f64>],
        grad: bool,
    ) -> Result<(f64, Vec<Vector4<f64>>), ControlError>;
    fn inputs(&self) -> Vec<Vector4<f64>>;
    fn set_inputs(&mut self, u: &[Vector4<f64>]);
    fn predicted(&self) -> Vec<SVector<f64, 12>>;
    fn report(&self) -> SolveReport<f64>;
    fn terminal_weight(&self) -> SMatrix<f64, 12, 12>;
    fn bounds(&self) -> (Vector4<f64>, Vector4<f64>);
    fn hover_input(&self) -> Vector4<f64>;
    fn scaling(&self) -> Vec<Vector4<f64>>;
    fn reset_solver(&mut self);
}
