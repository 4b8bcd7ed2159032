//! Settings of the synthesis.

use nalgebra::{SVector, Vector4};
use quad_model::Params;

use crate::error::ControlError;
use crate::metrics::MetricWeights;

/// Settings of the synthesis (see the [module documentation](super) for
/// what each one does in the iteration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TvLqrConfig {
    /// `Q`, `P` and `W0` of eq. 18, used both to synthesise and to evaluate.
    pub weights: MetricWeights<f64>,
    /// Controller period `h`, s (default 0.005: 200 Hz).
    pub control_period: f64,
    /// Plant steps per controller period (default 5: 1 kHz).
    pub plant_substeps: usize,
    /// Cap on iLQR iterations after the first guess (default 50).
    pub max_iterations: usize,
    /// Cap on step halvings in one line search (default 6: the smallest
    /// step tried is `1/64`).
    pub max_backtracks: usize,
    /// Initial Levenberg-Marquardt regularization `mu`, added to the
    /// Riccati matrix as `S + mu I` when the step and gain are computed
    /// (default 1).
    pub regularization: f64,
    /// Cap on raising `mu` within one iteration when the line search fails
    /// (default 8).
    pub max_regularization_increases: usize,
    /// Fraction of each rotor's speed range the plan leaves free for
    /// feedback: feed-forward steps keep the speeds in
    /// `[w_min + m, w_max - m]`, `m = speed_margin (w_max - w_min)`
    /// (default 0.05).
    pub speed_margin: f64,
    /// Stop when an iteration lowers the functional by less than this
    /// fraction (default `1e-4`).
    pub tolerance: f64,
}

impl TvLqrConfig {
    /// Defaults for an airframe, with the weights of eq. 18 chosen as
    ///
    /// - `Q = diag(100, 100, 100, 10, 10, 10, 0, 0, 10, 0, 0, 0)`: position
    ///   (1/m^2), velocity and yaw errors. Roll, pitch and the body rates
    ///   have no reference to be compared with (a [`crate::Reference`]
    ///   carries position and yaw; the attitude follows from the
    ///   acceleration), so they are free;
    /// - `P = I_4` on `W - W0`, `W0 = [m g, 0, 0, 0]`: the wrench beyond
    ///   hover, in N and N m, as in [`MetricWeights::hover_deviation`].
    ///
    /// The paper does not print its `Q` and `P`. With
    /// [`MetricWeights::default`]'s `Q = 1` on position and velocity a
    /// centimetre of error costs as much as a hundredth of a newton of
    /// thrust, and the optimum cuts the one-metre circle by about 18 cm
    /// RMS to save thrust (the paper's LQR, too, has a larger deviation
    /// than its inverse dynamics on the circle); a hundred times that
    /// weight on position keeps the circle within centimetres at a small
    /// cost in thrust.
    ///
    /// # Errors
    /// [`ControlError::Config`] if the weights cannot be built (they can for
    /// any validated airframe).
    pub fn new(params: &Params<f64>) -> Result<Self, ControlError> {
        let q = [
            100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0,
        ];
        let weights = MetricWeights::from_diagonals(
            SVector::from_column_slice(&q),
            Vector4::repeat(1.0),
            params.hover_wrench().to_vector(),
        )
        .map_err(|_| ControlError::Config {
            reason: "eq. 18 weights could not be built",
        })?;
        Ok(Self {
            weights,
            control_period: 0.005,
            plant_substeps: 5,
            max_iterations: 50,
            max_backtracks: 6,
            regularization: 1.0,
            max_regularization_increases: 8,
            speed_margin: 0.05,
            tolerance: 1e-4,
        })
    }

    /// These settings with other weights.
    #[must_use]
    pub fn with_weights(mut self, weights: MetricWeights<f64>) -> Self {
        self.weights = weights;
        self
    }

    /// These settings with another iteration cap.
    #[must_use]
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    pub(crate) fn validate(&self) -> Result<(), ControlError> {
        let bad = |reason| Err(ControlError::Config { reason });
        if !(self.control_period.is_finite() && self.control_period > 0.0) {
            return bad("control period must be finite and positive");
        }
        if self.plant_substeps == 0 || self.plant_substeps > 1000 {
            return bad("plant substeps must be in 1..=1000");
        }
        if self.max_iterations > 1000
            || self.max_backtracks > 60
            || self.max_regularization_increases > 60
        {
            return bad(
                "iteration caps must be at most 1000 (iterations) and 60 (backtracks, increases)",
            );
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return bad("regularization must be finite and non-negative");
        }
        if !(self.speed_margin >= 0.0 && self.speed_margin < 0.5) {
            return bad("speed margin must be in [0, 0.5)");
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return bad("tolerance must be finite and non-negative");
        }
        if self.weights.p().cholesky().is_none() {
            return bad("control weight P must be positive definite");
        }
        Ok(())
    }
}
