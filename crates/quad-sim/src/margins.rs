//! Stability margins of a scenario's linear controllers
//! ([`quad_control::margins`]): the registry's `lqr` and `dlqr` gains on the
//! hover loop of the scenario's plant (its motor lag included) at the
//! controller rate the scenario flies them at, and their tables (`quad-sim
//! margins`, and `quad-sim compare --margins` beside the criteria).

use crate::error::SimError;
use crate::registry::{lqr_weights, Registry};
use crate::scenario::Scenario;
use quad_control::lqr::{DecentralizedLqr, Lqr};
use quad_control::margins::{
    loop_margins, min_rate, ChannelMargins, LoopModel, MarginError, MarginOptions, Margins,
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

/// The legend under the [`text`] and [`markdown`] tables.
const LEGEND: &str =
    "Loop-at-a-time margins at the plant input (one wrench channel broken, the others \
closed),\nsampled with a zero-order hold at the controller rate, motor lag included. \
GM: gain margin\n(factor), GM low: gain reduction margin, PM: phase margin, wc: its \
crossover, DM: delay\nmargin, min Hz: lowest controller rate with a stable loop.\n";

/// A margin scaled to its display unit; `inf` where none exists (the
/// loop never reaches the critical point).
fn shown(v: Option<f64>, scale: f64, digits: usize) -> String {
    match v {
        Some(v) => format!("{:.digits$}", v * scale),
        None => "inf".to_string(),
    }
}

/// The cells of one channel's line: scenario, controller, rate, input,
/// GM, GM low, PM (deg), crossover (rad/s), DM (ms), lowest rate (Hz).
fn cells(r: &LinearMargins, i: usize) -> [String; 10] {
    let ch = &r.margins.channels[i];
    [
        r.scenario.clone(),
        r.controller.clone(),
        r.margins.rate.to_string(),
        CHANNELS[i].to_string(),
        shown(ch.gain_margin, 1.0, 2),
        ch.gain_reduction_margin
            .map_or("-".to_string(), |g| format!("{g:.2}")),
        shown(ch.phase_margin, 180.0 / std::f64::consts::PI, 1),
        shown(ch.crossover, 1.0, 2),
        shown(ch.delay_margin, 1e3, 1),
        r.min_rate.map_or("-".to_string(), |f| format!("{f:.1}")),
    ]
}

const HEADER: [&str; 10] = [
    "scenario", "ctrl", "Hz", "input", "GM", "GM low", "PM deg", "wc rad/s", "DM ms", "min Hz",
];

/// One line per controller and input channel, 96 columns, and a legend.
pub fn text(rows: &[LinearMargins]) -> String {
    let line = |c: &[String]| {
        format!(
            "{:<22} {:<6} {:>6} {:<6} {:>7} {:>7} {:>7} {:>9} {:>8} {:>9}\n",
            c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9]
        )
    };
    let mut s = line(&HEADER.map(String::from));
    for r in rows {
        for i in 0..CHANNELS.len() {
            s.push_str(&line(&cells(r, i)));
        }
    }
    if rows.is_empty() {
        s.push_str(&format!(
            "(no linear controller here; margins exist for: {})\n",
            LINEAR_CONTROLLERS.join(", ")
        ));
    }
    format!("{s}\n{LEGEND}")
}

/// The [`text`] table as GitHub-flavoured Markdown, legend below.
pub fn markdown(rows: &[LinearMargins]) -> String {
    let mut s = format!(
        "| {} |\n|{}\n",
        HEADER.join(" | "),
        "---|".repeat(HEADER.len())
    );
    for r in rows {
        for i in 0..CHANNELS.len() {
            s.push_str(&format!("| {} |\n", cells(r, i).join(" | ")));
        }
    }
    format!("{s}\n{}", LEGEND.replace('\n', " ").trim_end())
}

/// The quantities of one channel in [`csv_header`] and [`json`], SI units
/// (rad, rad/s, s): key and value.
fn channel_fields(ch: &ChannelMargins<f64>) -> [(&'static str, Option<f64>); 6] {
    [
        ("gain_margin", ch.gain_margin),
        ("gain_reduction_margin", ch.gain_reduction_margin),
        ("phase_crossover", ch.phase_crossover),
        ("phase_margin", ch.phase_margin),
        ("crossover", ch.crossover),
        ("delay_margin", ch.delay_margin),
    ]
}

/// The CSV columns of one controller's margins in one row: the rate, the
/// lowest stable rate, the smallest delay margin, then each channel's
/// quantities as `<quantity>_<input>` (`gain_margin_T`, ...), SI units.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = ["margin_rate", "min_rate", "delay_margin"]
        .map(String::from)
        .to_vec();
    let blank = ChannelMargins::default();
    for input in CHANNELS {
        h.extend(channel_fields(&blank).map(|(k, _)| format!("{k}_{input}")));
    }
    h
}

/// The values under [`csv_header`] (full precision, empty where a margin
/// does not exist or `m` is `None`: a controller without margins).
pub fn csv_record(m: Option<&LinearMargins>) -> Vec<String> {
    let f = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
    let Some(m) = m else {
        return vec![String::new(); csv_header().len()];
    };
    let mut r = vec![
        m.margins.rate.to_string(),
        f(m.min_rate),
        f(m.margins.delay_margin().map(|d| d.1)),
    ];
    for ch in &m.margins.channels {
        r.extend(channel_fields(ch).map(|(_, v)| f(v)));
    }
    r
}

/// One controller's margins as a JSON object (SI units).
pub fn json(m: &LinearMargins) -> serde_json::Value {
    let channels: Vec<serde_json::Value> = m
        .margins
        .channels
        .iter()
        .zip(CHANNELS)
        .map(|(ch, input)| {
            let mut o = serde_json::Map::new();
            o.insert("input".into(), input.into());
            for (k, v) in channel_fields(ch) {
                o.insert(k.into(), serde_json::json!(v));
            }
            serde_json::Value::Object(o)
        })
        .collect();
    serde_json::json!({
        "scenario": m.scenario,
        "controller": m.controller,
        "rate": m.margins.rate,
        "spectral_radius": m.margins.spectral_radius,
        "min_rate": m.min_rate,
        "delay_margin": m.margins.delay_margin().map(|d| d.1),
        "channels": channels,
    })
}
