//! Stability margins of a scenario's linear controllers
//! ([`quad_control::margins`]): the registry's `lqr` and `dlqr` gains on the
//! hover loop of the scenario's plant (its motor lag included) at the
//! controller rate the scenario flies them at.

use crate::error::SimError;
use crate::registry::{lqr_weights, Registry};
use crate::scenario::Scenario;
use quad_control::lqr::{DecentralizedLqr, Lqr};
use quad_control::margins::{
    loop_margins, min_rate, LoopModel, MarginError, MarginOptions, Margins,
};

/// The registry's controllers that are a static state feedback on the
/// hover linearization, in table order.
pub const LINEAR_CONTROLLERS: [&str; 2] = ["lqr", "dlqr"];

/// The input channels of the hover loop, in wrench order.
pub const CHANNELS: [&str; 4] = ["T", "tau_x", "tau_y", "tau_z"];

/// A linear controller's margins in one scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearMargins {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Loop-at-a-time margins per wrench channel at the controller rate.
    pub margins: Margins<f64, 4>,
    /// The lowest controller rate at which the sampled loop is stable, Hz
    /// (`None`: stable however slowly it runs).
    pub min_rate: Option<f64>,
}

/// The margins of `controller` in `scenario`, or `None` if it is not one
/// of the [`LINEAR_CONTROLLERS`]. The gain is the one the registry builds
/// (the believed airframe, the scenario's tuning); the loop is the plant
/// airframe's hover linearization with its motor lag; the rate is the
/// scenario's controller rate or the controller's default.
///
/// # Errors
/// [`SimError::UnknownController`], [`SimError::ControllerSetup`] if the
/// gain cannot be synthesised, [`SimError::Margins`] if the margins cannot
/// be computed (an unstable sampled loop, for example).
pub fn linear_margins(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
) -> Result<Option<LinearMargins>, SimError> {
    let entry = registry.get(controller)?;
    let setup = |error| SimError::ControllerSetup {
        controller: controller.to_string(),
        error,
    };
    let weights = lqr_weights(scenario.tuning);
    let k = match controller {
        "lqr" => *Lqr::new(&scenario.believed, &weights)
            .map_err(setup)?
            .gain(),
        "dlqr" => *DecentralizedLqr::new(&scenario.believed, &weights)
            .map_err(setup)?
            .gain(),
        _ => return Ok(None),
    };
    let rate = scenario.controller_rate.unwrap_or(entry.default_rate);
    let err = |error: MarginError| SimError::Margins {
        controller: controller.to_string(),
        error,
    };
    let (plant, _) = scenario.plant_airframes()?;
    let model = LoopModel::hover(&plant).map_err(err)?;
    let margins = loop_margins(&model, &k, rate, &MarginOptions::default()).map_err(err)?;
    let min_rate = min_rate(&model, &k, rate).map_err(err)?;
    Ok(Some(LinearMargins {
        scenario: scenario.name.clone(),
        controller: controller.to_string(),
        margins,
        min_rate,
    }))
}
